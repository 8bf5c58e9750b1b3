"""Start the viewer from Python on the bundled demo, print its address, and serve until
Ctrl-C (or for ``--seconds N``).

Run: ``python examples/04_drive_the_viewer_from_python.py [--port 8080] [--seconds N]``
"""

from __future__ import annotations

import argparse
import time

from dhscope.app.viewer.app import ServeConfig, ViewerApp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=8080, help="0: any free port")
    parser.add_argument("--seconds", type=float, default=None, help="stop after this long")
    args = parser.parse_args()
    app = ViewerApp(ServeConfig(source="ur3", port=args.port))
    app.start()
    print("viewer at", app.url, flush=True)
    try:
        deadline = None if args.seconds is None else time.monotonic() + args.seconds
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()


if __name__ == "__main__":
    main()

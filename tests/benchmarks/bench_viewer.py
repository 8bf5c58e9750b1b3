"""Milliseconds from a convention change to the redraw sent, on the paper's UR3 recording.

Run from the repository root (needs ``../shared/data/faria2019/UR3``)::

    python tests/benchmarks/bench_viewer.py            # 40 changes per case
    python tests/benchmarks/bench_viewer.py --changes 10

It serves the viewer on a free port with the paper's UR3 recording, opens one headless
tab (a real viser client over the websocket: ``tests/viewer_clients.py``), and changes
conventions the way a browser does: by assigning the panel's dropdown value, which runs
the callback and the controller's update synchronously. For each change it prints:

* **redraw**: from the assignment to the redraw (scene, DH/comparison/fit/relation
  tables, change summary) flushed to the websocket (the target: under 50 ms);
* **1st bytes**: until the first bytes of the change arrive at the headless tab;
* **complete**: until the parallel-axis diagnosis, computed just after the redraw,
  is flushed too.

Cases: the recording alone, and with the bundled UR3 selected (a nominal table: the
comparison and the ``nominal`` rules add work). Each change is measured cold (the
identification under those conventions was never computed: the fits are reused, the
rest is recomputed) and warm (switching back to conventions seen before, from the
tab's small result cache). Nothing is asserted; the figures are printed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from viewer_clients import HeadlessClient, wait_for  # noqa: E402

from dhscope.app.viewer.app import ClientSession, ServeConfig, ViewerApp  # noqa: E402

UR3 = REPO.parent / "shared" / "data" / "faria2019" / "UR3"
"""The paper's UR3 recording (six files, 237-370 samples each)."""

CHANGES: tuple[tuple[str, str], ...] = (
    ("parallel_origin", "paper"),
    ("parallel_origin", "previous-origin"),
    ("sign_rule", "paper"),
    ("sign_rule", "continuity"),
)
"""Convention changes cycled through (none changes the fits' key: no refit)."""

POLL_S = 0.0002
"""Polling interval for the first bytes at the client (s)."""

TARGET_MS = 50.0
"""The issue's target for a change to the redraw being sent."""


def _stats(label: str, values: list[float]) -> str:
    ordered = sorted(values)
    p90 = ordered[min(len(ordered) - 1, int(0.9 * len(ordered)))]
    return (
        f"  {label:<11} median {statistics.median(values):6.1f} ms   p90 {p90:6.1f} ms   "
        f"max {max(values):6.1f} ms"
    )


def _measure(session: ClientSession, tab: HeadlessClient, changes: int, cold: bool) -> None:
    panels, controller = session.panels, session.controller
    redraw, at_client, complete = [], [], []
    for k in range(changes):
        name, value = CHANGES[k % len(CHANGES)]
        if cold:
            controller.computer.results.clear()  # nothing cached but the fits
        received = tab.received_bytes
        widget = panels.conventions.inputs[name]
        worker = threading.Thread(target=lambda w=widget, v=value: setattr(w, "value", v))
        start = time.perf_counter()
        worker.start()  # the change, as a browser's callback would run it
        wait_for(lambda r=received: tab.received_bytes > r, timeout=5, interval=POLL_S)
        at_client.append((time.perf_counter() - start) * 1e3)
        worker.join()
        complete.append((time.perf_counter() - start) * 1e3)
        redraw.append(controller.last_redraw_seconds * 1e3)
    print(_stats("redraw", redraw))
    print(_stats("1st bytes", at_client) + "   (first message of the change at the tab)")
    print(_stats("complete", complete))
    share = sum(v < TARGET_MS for v in redraw) / len(redraw)
    print(f"  redraw under {TARGET_MS:.0f} ms: {share:.0%} of {len(redraw)} changes")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--changes", type=int, default=40, help="changes per case")
    args = parser.parse_args()
    if not UR3.is_dir():
        print(f"needs {UR3} (the paper's recordings, in ../shared/ beside the repo)")
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        app = ViewerApp(ServeConfig(source=str(UR3), port=0, sessions_dir=Path(tmp)))
        app.start()
        tab = HeadlessClient(app.server)
        try:
            assert wait_for(lambda: (s := app.session(tab.client_id)) and s.controller.computed)
            session = app.session(tab.client_id)
            assert session is not None
            for robot in (None, "ur3"):
                if robot:
                    session.panels.source.robot.value = robot
                what = "with the bundled ur3 (nominal)" if robot else "recording alone"
                n = session.controller.computed.loaded.n
                print(f"UR3 recording ({n} joints), {what}:")
                for cold in (True, False):
                    print(
                        f" {'cold' if cold else 'warm'} (conventions {'new' if cold else 'seen'}):"
                    )
                    _measure(session, tab, args.changes, cold)
        finally:
            tab.close()
            app.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())

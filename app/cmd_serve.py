"""``dhscope serve [SOURCE]``: the viewer, in a browser.

SOURCE is a bundled robot name, a URDF, a folder (or files) of recordings, or a
saved session; without it, the demo: the UR3 simulated by the paper's protocol,
whose parallel axes show the parallel-axis ambiguity of d at once. Listens on
127.0.0.1 only unless ``--host`` says otherwise; no share link, no outside contact.
"""

from __future__ import annotations

import argparse
import threading
from pathlib import Path

from dhscope.app.options import number
from dhscope.identify.conventions import DH_CONVENTIONS

DEFAULT_MAX_UPLOAD_MB = 50
"""Default upload cap (MB): see :data:`app.viewer.sources.DEFAULT_MAX_UPLOAD_BYTES`."""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the subcommand."""
    p = subparsers.add_parser(
        "serve",
        help="inspect an identification in the 3D web viewer",
        description="Serve the viewer: identification, conventions, diagnostics, step by step.",
    )
    p.add_argument(
        "source",
        nargs="?",
        metavar="SOURCE",
        help="bundled robot, URDF, recordings folder/file, or session: a file, or the name of "
        "an example or saved session (see --list-sessions); default: the UR3 demo",
    )
    p.add_argument(
        "--host",
        metavar="ADDRESS",
        default="127.0.0.1",
        help="interface to listen on (default 127.0.0.1)",
    )
    p.add_argument(
        "--port",
        metavar="N",
        type=number(integer=True, minimum=0, maximum=65535),
        default=8080,
        help="port (default 8080; 0: any free port)",
    )
    p.add_argument(
        "--sessions-dir",
        metavar="DIR",
        type=Path,
        default=None,
        help="folder of saved sessions (default: $XDG_DATA_HOME/dhscope/sessions, "
        "else ~/.local/share/dhscope/sessions)",
    )
    p.add_argument(
        "--list-sessions",
        action="store_true",
        help="print the example sessions and the saved ones, then exit",
    )
    p.add_argument(
        "--max-upload-mb",
        metavar="MB",
        type=number("MB", positive=True),
        default=DEFAULT_MAX_UPLOAD_MB,
        help=f"largest accepted upload in MB (default {DEFAULT_MAX_UPLOAD_MB})",
    )
    p.add_argument(
        "--robot",
        metavar="NAME",
        default=None,
        help="bundled robot whose protocol goes with the recordings in SOURCE (one tracker "
        "take with --robot is split into the robot's joints, as by `dhscope identify`)",
    )
    p.add_argument(
        "--dh",
        choices=list(DH_CONVENTIONS),
        default=None,
        help="DH convention the Tables and Step tabs open in (each tab can switch; "
        "default: the one a SOURCE session was saved in, else standard)",
    )
    p.add_argument("--verbose", action="store_true", help="print viser's connection messages")
    p.set_defaults(run=run)


def _session_or_source(source: str | None, sessions_dir: Path) -> str | None:
    """SOURCE as given, or the session it names when it is no file, folder or robot
    (``ur3-paper``, ``examples/ur3-paper.yaml``, ``sessions/ur3-paper.yaml`` from any
    folder: the example sessions are package data)."""
    from dhscope.app.session_dirs import find_session
    from dhscope.identify.robots import bundled_robot_names

    if source is None or Path(source).exists() or source in bundled_robot_names():
        return source
    found = find_session(source, sessions_dir)
    return source if found is None else str(found)


def run(
    args: argparse.Namespace,
    *,
    ready: threading.Event | None = None,
    stop: threading.Event | None = None,
) -> int:
    """Serve until interrupted (Ctrl-C). InputError on a bad SOURCE, before listening.

    Args:
        args: Parsed options.
        ready: Set once the server listens (tests).
        stop: Serve until this is set (tests); default: until Ctrl-C.
    """
    from dhscope.app import session_dirs

    sessions_dir = args.sessions_dir or session_dirs.user_sessions_dir()
    if args.list_sessions:
        print(session_dirs.format_listing(sessions_dir), end="")
        return 0
    source = _session_or_source(args.source, sessions_dir)

    from dhscope.app.viewer.app import ServeConfig, ViewerApp
    from dhscope.identify.errors import InputError

    if not 0 <= args.port <= 65535:
        raise InputError(f"{args.port} is not a port number (0-65535)", "--port")
    if not args.max_upload_mb > 0:
        raise InputError(f"must be positive, got {args.max_upload_mb}", "--max-upload-mb")
    config = ServeConfig(
        source=source,
        host=args.host,
        port=args.port,
        sessions_dir=sessions_dir,
        max_upload_bytes=int(args.max_upload_mb * 2**20),
        verbose=args.verbose,
        robot=args.robot,
        dh=args.dh,
    )
    viewer = ViewerApp(config)
    viewer.start()
    print(f"dhscope viewer: {viewer.url}  (Ctrl-C to stop)", flush=True)
    stop = stop or threading.Event()
    if ready is not None:
        ready.set()
    try:
        stop.wait()
    finally:
        viewer.stop()
    return 0

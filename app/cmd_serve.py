"""``dhscope serve [SOURCE]``: the viewer, in a browser.

SOURCE is a bundled robot name, a URDF, a folder (or files) of recordings, or a
saved session; without it, the demo: the UR3 simulated by the paper's protocol,
whose parallel axes show the parallel-axis ambiguity of d at once. Listens on
127.0.0.1 only unless ``--host`` says otherwise; no share link, no outside contact.
"""

from __future__ import annotations

import argparse
import ipaddress
import re
import sys
import threading
from pathlib import Path

from dhscope.app.options import number
from dhscope.identify.geometry.conventions import DH_CONVENTIONS

DEFAULT_MAX_UPLOAD_MB = 50
"""Default upload cap (MB): see :data:`app.viewer.sources.DEFAULT_MAX_UPLOAD_BYTES`."""

RESOLVE_SECONDS = 5.0
"""How long a ``--host`` name may take to resolve before it is refused (a name no DNS
answers for would otherwise hold ``serve`` for minutes)."""

_HOSTNAME_RE = re.compile(
    r"^(?=.{1,253}$)[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
    r"(?:\.[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?)*\.?$"
)
"""A DNS host name (RFC 1123 labels)."""


def check_host(host: str) -> bool:
    """Refuse a ``--host`` this machine cannot listen on; whether it is loopback only.

    An IP literal or a host name (resolved within :data:`RESOLVE_SECONDS`), which must
    be an address of this machine: each resolved address is bound once (port 0) here,
    so a typo is one line now rather than a server retrying ports for ever.

    Raises:
        InputError: naming ``--host``.
    """
    import socket  # here: `dhscope identify` builds this parser too, and needs no socket

    from dhscope.identify.errors import InputError

    text = host.strip()
    try:
        addresses = [str(ipaddress.ip_address(text.strip("[]")))]
    except ValueError:
        if not _HOSTNAME_RE.match(text):
            raise InputError(f"{host!r} is not an IP address or a host name", "--host") from None
        addresses = _resolve(text)
    problems = []
    bound = []
    for address in addresses:
        family = socket.AF_INET6 if ":" in address else socket.AF_INET
        try:
            with socket.socket(family, socket.SOCK_STREAM) as probe:
                probe.bind((address, 0))
            bound.append(address)
        except OSError as exc:
            problems.append(f"{address}: {exc.strerror or exc}")
    if not bound:
        raise InputError(
            f"cannot listen on {host} ({'; '.join(problems)}): not an address of this machine?",
            "--host",
        )
    return all(ipaddress.ip_address(a).is_loopback for a in bound)


def _resolve(name: str) -> list[str]:
    """The addresses a host name resolves to, or InputError after RESOLVE_SECONDS."""
    import socket

    from dhscope.identify.errors import InputError

    found: list[str] = []
    failure: list[str] = []

    def lookup() -> None:
        try:
            infos = socket.getaddrinfo(name, None, proto=socket.IPPROTO_TCP)
            found.extend(dict.fromkeys(str(info[4][0]) for info in infos))
        except (OSError, UnicodeError) as exc:
            failure.append(str(exc))

    worker = threading.Thread(target=lookup, daemon=True)  # getaddrinfo has no timeout
    worker.start()
    worker.join(RESOLVE_SECONDS)
    if worker.is_alive():
        raise InputError(f"{name!r} did not resolve within {RESOLVE_SECONDS:g} s", "--host")
    if not found:
        raise InputError(
            f"{name!r} does not resolve ({failure[0] if failure else 'no address'})", "--host"
        )
    return found


def listening_lines(host: str, port: int, *, loopback: bool, shared_sessions: bool) -> list[str]:
    """What ``serve`` prints: where it listens, and for a network host the warning."""
    shown = f"[{host}]" if ":" in host else host
    lines = [f"dhscope viewer: listening on http://{shown}:{port}  (Ctrl-C to stop)"]
    if host in ("0.0.0.0", "::"):
        lines.append(f"  every interface of this machine; here: http://127.0.0.1:{port}")
    if not loopback:
        sessions = (
            "saved sessions are shared by every browser (--shared-sessions)"
            if shared_sessions
            else "saving sessions is off (--shared-sessions turns it on, for every browser)"
        )
        lines.append(
            f"dhscope: warning: --host {host} is reachable from the network: anyone who can "
            f"reach it can use the viewer and upload files (no login, no encryption); {sessions}"
        )
    return lines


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
    p.add_argument(
        "--shared-sessions",
        action="store_true",
        help="with a --host other than loopback: let every browser list, open and save the "
        "sessions folder (default there: saving is off)",
    )
    p.add_argument("--verbose", action="store_true", help="print viser's connection messages")
    p.set_defaults(run=run)


def _session_or_source(source: str | None, sessions_dir: Path) -> str | None:
    """SOURCE as given, or the session it names when it is no file, folder or robot
    (``ur3-paper``, ``examples/ur3-paper.yaml``, ``sessions/ur3-paper.yaml`` from any
    folder: the example sessions are package data)."""
    from dhscope.app.session_dirs import find_session
    from dhscope.identify.io.robots import bundled_robot_names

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
    loopback = check_host(args.host)  # first: a typo is said before anything loads
    source = _session_or_source(args.source, sessions_dir)
    stale = session_dirs.remove_stale_saves(sessions_dir)
    if stale:
        print(
            f"dhscope: removed {len(stale)} temporary file{'s' if len(stale) > 1 else ''} of "
            f"interrupted saves from {sessions_dir}",
            file=sys.stderr,
        )

    from dhscope.app.viewer.app import ServeConfig, ViewerApp
    from dhscope.identify.errors import InputError

    if not 0 <= args.port <= 65535:
        raise InputError(f"{args.port} is not a port number (0-65535)", "--port")
    if not args.max_upload_mb > 0:
        raise InputError(f"must be positive, got {args.max_upload_mb}", "--max-upload-mb")
    shared_sessions = bool(getattr(args, "shared_sessions", False))
    config = ServeConfig(
        source=source,
        host=args.host.strip().strip("[]"),
        port=args.port,
        sessions_dir=sessions_dir,
        saved_sessions=loopback or shared_sessions,
        max_upload_bytes=int(args.max_upload_mb * 2**20),
        verbose=args.verbose,
        robot=args.robot,
        dh=args.dh,
    )
    viewer = ViewerApp(config)
    server = viewer.start()
    if loopback:
        print(f"dhscope viewer: {viewer.url}  (Ctrl-C to stop)", flush=True)
    else:
        first, *rest = listening_lines(
            config.host, server.get_port(), loopback=False, shared_sessions=shared_sessions
        )
        print(first, flush=True)
        for line in rest:
            print(line, file=sys.stderr if "warning" in line else sys.stdout, flush=True)
    stop = stop or threading.Event()
    if ready is not None:
        ready.set()
    try:
        stop.wait()
    finally:
        viewer.stop()
    return 0

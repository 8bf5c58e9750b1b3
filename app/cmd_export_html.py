"""``dhscope export-html [SOURCE] -o FILE``: the step-by-step construction as one HTML file.

SOURCE is what ``dhscope serve`` takes (a bundled robot name, a URDF, a folder or
files of recordings, a saved session; default the UR3 demo), identified as the viewer
identifies it (:class:`~app.viewer.compute.Computer`), and recorded by
:func:`app.viewer.lecture_export.record_lecture`: a file that plays offline, with
no server and no network request.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dhscope.identify.geometry.conventions import DH_CONVENTIONS


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the subcommand."""
    p = subparsers.add_parser(
        "export-html",
        help="write the step-by-step construction as one offline HTML file",
        description="Record the DH frames being built, step by step, as one self-contained "
        "HTML file that plays in a browser with no server (a lecture, a course page).",
    )
    p.add_argument(
        "source",
        nargs="?",
        metavar="SOURCE",
        help="bundled robot, URDF, recordings folder/file, or session, as for `dhscope serve`; "
        "default: the UR3 demo",
    )
    p.add_argument("-o", "--out", metavar="FILE", type=Path, required=True, help="HTML file")
    p.add_argument(
        "--robot",
        metavar="NAME",
        default=None,
        help="bundled robot whose protocol goes with the recordings in SOURCE (as for serve)",
    )
    p.add_argument(
        "--dh",
        choices=list(DH_CONVENTIONS),
        default=None,
        help="construction to record (default: a SOURCE session's, else standard)",
    )
    p.add_argument(
        "--sessions-dir",
        metavar="DIR",
        type=Path,
        default=None,
        help="folder of saved sessions SOURCE may name (as for serve)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Identify SOURCE, record its construction, write FILE; print what was written."""
    from dataclasses import replace

    from dhscope.app import session_dirs
    from dhscope.app.cmd_serve import _session_or_source
    from dhscope.app.viewer.compute import Computer
    from dhscope.app.viewer.lecture_export import lecture_title, record_lecture
    from dhscope.app.viewer.sources import resolve_source

    sessions_dir = args.sessions_dir or session_dirs.user_sessions_dir()
    startup = resolve_source(_session_or_source(args.source, sessions_dir))
    inputs = startup.inputs
    if args.robot is not None:
        inputs = replace(inputs, robot=args.robot)
    computed = Computer().compute(inputs, startup.conventions, None)
    dh = args.dh or startup.dh or "standard"
    title = lecture_title(computed.loaded.label, computed.conventions.preset)
    lecture = record_lecture(computed.ident, title=title, dh=dh)
    args.out.write_text(lecture.html, encoding="utf-8")
    size = args.out.stat().st_size / 2**20
    print(
        f"{args.out}: {lecture.steps} steps, {lecture.seconds:.1f} s of playback, "
        f"{size:.1f} MB; opens offline in a browser"
    )
    return 0

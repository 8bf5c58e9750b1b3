"""``dhscope compare A [B]``: two identifications of one arm side by side.

The repeat test of the uncertainty: two recordings of the arm (``A B``), one split in
two (``A --split N``), or one against a nominal (``A --nominal NAME``). Prints each
DH parameter's difference in combined standard deviations, the tracked point's FK
difference over the workspace against what the reports predict, and the verdict
(identify.compare owns them; this module only reads the arguments and prints, in mm
and degrees).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING

from dhscope.identify.errors import InputError

if TYPE_CHECKING:  # the parser is built for --help without numpy: import on use
    from dhscope.identify.calibrate.compare import Comparison

MM_PER_M = 1e3


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the subcommand."""
    p = subparsers.add_parser(
        "compare",
        help="two identifications of one arm side by side: is their uncertainty believable?",
        description="Identify two recordings of one arm (or one recording split in two, or "
        "one against a nominal) and compare: per-parameter differences in standard "
        "deviations, the tracked point's FK difference over the workspace against what the "
        "two reports predict, and a verdict.",
    )
    p.add_argument("first", metavar="A", help="a recording (folder, recording.yaml)")
    p.add_argument("second", metavar="B", nargs="?", help="a second recording of the arm")
    p.add_argument("--robot", metavar="NAME", help="bundled robot or robot YAML (as identify)")
    p.add_argument(
        "--nominal",
        metavar="NAME|FILE",
        help="without B: compare A with this nominal table (a datasheet has no std)",
    )
    p.add_argument(
        "--split",
        metavar="N",
        type=int,
        help="without B: split A's sweeps into N segments, alternate ones to each half",
    )
    p.add_argument(
        "--format",
        choices=["text", "json"],
        default="text",
        help="text (mm, deg) for people; json (SI) for tools",
    )
    p.set_defaults(run=run)


def _document(cmp: Comparison) -> dict:
    return {
        "units": {"length": "m", "angle": "rad"},
        "verdict": cmp.verdict,
        "summary": cmp.summary,
        "fk_difference": {"rms": cmp.fk_difference_rms, "max": cmp.fk_difference_max},
        "predicted_rms": cmp.predicted_rms,
        "ratio": cmp.ratio,
        "parameters": [
            {
                "name": p.name,
                "first": p.first,
                "second": p.second,
                "difference": p.difference,
                "std": p.std,
                "sigmas": None if math.isnan(p.sigmas) else p.sigmas,
            }
            for p in cmp.parameters
        ],
    }


def _shown(name: str, value: float) -> str:
    if name.startswith(("alpha", "theta")):
        return f"{math.degrees(value):12.4f} deg"
    return f"{value * MM_PER_M:12.4f} mm "


def _text(cmp: Comparison) -> str:
    lines = [
        "  param           first            second        difference   sigmas",
    ]
    for p in cmp.parameters:
        sig = "     -" if math.isnan(p.sigmas) else f"{p.sigmas:6.1f}"
        lines.append(
            f"  {p.name:<8}{_shown(p.name, p.first)}  {_shown(p.name, p.second)}  "
            f"{_shown(p.name, p.difference)}  {sig}"
        )
    lines += [
        "",
        f"tracked point over random configurations: RMS {cmp.fk_difference_rms * MM_PER_M:.4f} "
        f"mm, max {cmp.fk_difference_max * MM_PER_M:.4f} mm apart",
        f"verdict: {cmp.verdict}: {cmp.summary}",
    ]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    """Compare; bad input raises InputError (the CLI prints one line, exit 2)."""
    from dhscope.identify.api import identify_recording
    from dhscope.identify.calibrate.compare import compare_identifications, split_recording
    from dhscope.identify.io.readers import read_recording
    from dhscope.identify.io.robots import load_robot

    given = [x for x in (args.second, args.nominal, args.split) if x is not None]
    if len(given) != 1:
        raise InputError("give exactly one of B, --nominal or --split", "compare")
    if args.second is not None:
        first = identify_recording(args.first, robot=args.robot)
        second = identify_recording(args.second, robot=args.robot)
        cmp = compare_identifications(first, second)
    elif args.split is not None:
        halves = split_recording(read_recording([args.first]), args.split)
        a, b = (identify_recording(h, robot=args.robot) for h in halves)
        cmp = compare_identifications(a, b, shared_poses=True)
    else:
        nominal = load_robot(args.nominal).dh
        first = identify_recording(args.first, robot=args.robot, nominal=nominal)
        cmp = compare_identifications(first, nominal)
    out = json.dumps(_document(cmp), indent=2) + "\n" if args.format == "json" else _text(cmp)
    sys.stdout.write(out)
    return 0

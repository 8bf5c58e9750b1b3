"""``dhscope plan SOURCE``: how well a recording protocol would identify a robot, without data.

Prints the predicted standard deviation of every DH parameter and the predicted
forward-kinematics error of the tracked point for the robot's protocol (or its
joint limits) at a tracker noise and sample count, and which joint's sweep to
lengthen first. Noise is typed in mm here and converted to SI at this edge.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING

from dhscope.app.cmd_simulate import SHOWN_DEFAULT_SAMPLES
from dhscope.app.options import add_convention_arguments, conventions_from_args

if TYPE_CHECKING:  # the parser is built for --help without numpy: import on use
    from dhscope.identify.calibrate.plan import Plan

MM = 1e-3
"""Metres per millimetre."""

DEFAULT_NOISE_MM = 0.05
"""A good optical tracker's noise per coordinate (mm)."""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the subcommand."""
    p = subparsers.add_parser(
        "plan",
        help="predict a recording protocol's parameter errors and FK error, without data",
        description="Simulate the protocol without noise, then predict from the refinement's "
        "Jacobian how well each DH parameter and the tracked point's forward kinematics would "
        "be known at a tracker noise, and which joint's sweep to lengthen first.",
    )
    p.add_argument("source", metavar="SOURCE", help="bundled robot name, URDF file or robot YAML")
    p.add_argument(
        "--noise-mm",
        type=float,
        default=DEFAULT_NOISE_MM,
        help=f"tracker noise per coordinate (mm, default {DEFAULT_NOISE_MM})",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=SHOWN_DEFAULT_SAMPLES,
        help=f"samples per joint (default {SHOWN_DEFAULT_SAMPLES})",
    )
    p.add_argument(
        "--ranges",
        choices=["protocol", "limits"],
        default="protocol",
        help="sweeps from the robot's protocol (Table I) or its joint limits",
    )
    p.add_argument("--base-link", help="URDF source: base link of the chain")
    p.add_argument("--end-link", help="URDF source: end link of the chain")
    p.add_argument(
        "--format",
        choices=["text", "json"],
        default="text",
        help="text (mm, deg) for people; json (SI) for tools",
    )
    add_convention_arguments(p)
    p.set_defaults(run=run)


def _document(result: Plan) -> dict:
    unc = result.uncertainty
    return {
        "units": {"length": "m", "angle": "rad"},
        "noise": result.noise,
        "samples": result.samples,
        "joints": [
            {"name": j.name, "type": j.type, "home": j.home, "start": j.start, "end": j.end}
            for j in result.joints
        ],
        "dh": [
            {
                "a": r.a,
                "alpha": r.alpha,
                "d": r.d,
                "theta": r.theta,
                "std": {k: unc.std_of(f"{k}{i}") for k in ("a", "alpha", "d", "theta")},
            }
            for i, r in enumerate(result.table.rows, start=1)
        ],
        "predicted_fk_error": {"rms": unc.fk_rms, "p95": unc.fk_p95},
        "condition_number": unc.condition_number,
        "flags": list(unc.flags),
        "lengthen": [
            {
                "joint": o.joint,
                "start": o.start,
                "end": o.end,
                "fk_rms": o.fk_rms,
                "lengthened": o.lengthened,
            }
            for o in result.options
        ],
        "lengthen_first": result.lengthen_first,
    }


def _sweep(value: float, joint_type: str) -> str:
    return f"{math.degrees(value):8.1f} deg" if joint_type == "R" else f"{value * 1e3:8.1f} mm"


def _text(result: Plan) -> str:
    from dhscope.identify.calibrate.plan import LENGTHEN

    unc = result.uncertainty
    lines = [
        f"Predicted for {result.samples} samples per joint at {result.noise * 1e3:g} mm "
        "tracker noise (one standard deviation; 0 where the conventions hold it):",
        "",
        "  i  T   ± a (mm)  ± alpha (deg)   ± d (mm)  ± theta (deg)",
    ]
    for i, jt in enumerate(result.table.joint_types, start=1):
        s = {k: unc.std_of(f"{k}{i}") for k in ("a", "alpha", "d", "theta")}
        lines.append(
            f"{i:>3} {jt:>2} {s['a'] * 1e3:10.4f} {math.degrees(s['alpha']):14.5f} "
            f"{s['d'] * 1e3:10.4f} {math.degrees(s['theta']):14.5f}"
        )
    lines += [
        "",
        f"predicted FK error of the tracked point: RMS {unc.fk_rms * 1e3:.4f} mm, "
        f"95 % {unc.fk_p95 * 1e3:.4f} mm (condition number {unc.condition_number:.1f})",
        "",
        f"each sweep {LENGTHEN:.0%} longer (within its limits):",
    ]
    for o, j in zip(result.options, result.joints, strict=True):
        sweep = f"  joint {o.joint}: {_sweep(j.start, j.type)} .. {_sweep(j.end, j.type)}"
        if not o.lengthened:
            lines.append(
                f"{sweep}: cannot be lengthened (its limits: {_sweep(j.lower, j.type).strip()}"
                f" .. {_sweep(j.upper, j.type).strip()})"
            )
            continue
        lines.append(
            f"{sweep} -> {_sweep(o.start, j.type)} .. {_sweep(o.end, j.type)}: FK RMS "
            f"{o.fk_rms * 1e3:.4f} mm"
        )
    lines.append(
        f"lengthen joint {result.lengthen_first}'s sweep first"
        if result.lengthen_first
        else "no longer sweep helps (at the limits, or the noise dominates)"
    )
    if unc.flags:
        lines += ["", "barely determined:"] + [f"  {f}" for f in unc.flags]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    """Plan; bad input raises InputError (the CLI prints one line, exit 2)."""
    from dhscope.identify.calibrate.plan import check_plan_settings, plan
    from dhscope.identify.simulate.recordings import resolve_source

    check_plan_settings(args.samples, args.noise_mm * MM)  # before loading the source
    source = resolve_source(args.source, base_link=args.base_link, end_link=args.end_link)
    conv = conventions_from_args(args, has_nominal=False)
    result = plan(
        source, noise=args.noise_mm * MM, samples=args.samples, ranges=args.ranges, conv=conv
    )
    out = json.dumps(_document(result), indent=2) + "\n" if args.format == "json" else _text(result)
    sys.stdout.write(out)
    return 0

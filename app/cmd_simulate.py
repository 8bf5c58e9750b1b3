"""``dhscope simulate SOURCE OUTDIR``: a recording of the paper's protocol, simulated.

SOURCE is a bundled robot (``dhscope simulate ur3 out/``), a URDF file or a robot
YAML file. OUTDIR receives ``j1.csv .. jN.csv`` (``t,x,y,z``) and a
``recording.yaml`` that ``dhscope identify OUTDIR`` reads on its own. Noise and
jitter are typed in mm and degrees here and converted to SI at this edge.

The top level is imported to build the parser (``dhscope --help``): no numpy here.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from dhscope.app.options import number
from dhscope.identify.errors import InputError

if TYPE_CHECKING:
    import numpy as np

MM = 1e-3
"""Metres per millimetre."""

SHOWN_DEFAULT_SAMPLES = 200
"""The default of ``--samples`` as the help shows it: ``identify.simulate.DEFAULT_SAMPLES``
(importing it would import numpy for ``--help``; a test checks the two agree)."""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the subcommand."""
    p = subparsers.add_parser(
        "simulate",
        help="simulate recordings of the paper's protocol on a robot or a URDF",
        description="Simulate one recording per joint (each joint swept alone from its start "
        "to its end position, the others at their initial positions) and write them with a "
        "recording.yaml that `dhscope identify OUTDIR` reads.",
    )
    p.add_argument("source", metavar="SOURCE", help="bundled robot name, URDF file or robot YAML")
    p.add_argument("outdir", metavar="OUTDIR", type=Path, help="folder to write the recording to")
    p.add_argument(
        "--samples",
        metavar="N",
        type=number(integer=True, positive=True),
        default=None,
        help=f"samples per joint (default {SHOWN_DEFAULT_SAMPLES})",
    )
    p.add_argument(
        "--noise-mm",
        metavar="MM",
        type=number("mm", minimum=0.0),
        default=0.0,
        help="standard deviation of isotropic Gaussian noise on the points, per coordinate (mm)",
    )
    p.add_argument(
        "--jitter-deg",
        metavar="DEG",
        type=number("deg", minimum=0.0),
        default=0.0,
        help="standard deviation of revolute joint-value noise on every sample (degrees)",
    )
    p.add_argument(
        "--jitter-mm",
        metavar="MM",
        type=number("mm", minimum=0.0),
        default=0.0,
        help="standard deviation of prismatic joint-value noise on every sample (mm)",
    )
    p.add_argument(
        "--outliers",
        type=number(minimum=0.0, maximum=1.0),
        default=0.0,
        metavar="FRACTION",
        help="fraction of samples moved 10-50 mm by a gross error (default 0)",
    )
    p.add_argument(
        "--seed",
        metavar="N",
        type=number(integer=True, minimum=0),
        default=0,
        help="random seed (default 0)",
    )
    p.add_argument(
        "--tracked-point",
        metavar="x,y,z",
        help="the recorded point, in the end link's frame (m); default: the robot's, or "
        "0.1 m off the last axis in the plane through the end link origin",
    )
    p.add_argument(
        "--ranges",
        choices=["protocol", "limits"],
        default="protocol",
        help="sweeps from the robot's protocol (Table I) or its joint limits; "
        "a URDF has no protocol unless --robot gives one",
    )
    p.add_argument(
        "--robot",
        metavar="NAME|FILE",
        help="bundled robot (or robot YAML) whose protocol (initial, start, end) to run on SOURCE",
    )
    p.add_argument(
        "--base-link",
        metavar="LINK",
        help="URDF source: base link of the chain (default: the root)",
    )
    p.add_argument(
        "--end-link",
        metavar="LINK",
        help="URDF source: end link of the chain (default: the tool point)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace a recording already in OUTDIR (default: refuse, nothing is written)",
    )
    p.set_defaults(run=run)


def _tracked_point(text: str | None) -> np.ndarray | None:
    import numpy as np

    if text is None:
        return None
    try:
        values = [float(v) for v in text.replace(",", " ").split()]
    except ValueError:
        raise InputError(f"expected x,y,z in metres, got {text!r}", "--tracked-point") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise InputError(
            f"expected three finite numbers x,y,z (m), got {text!r}", "--tracked-point"
        )
    return np.array(values)


def _identify_hint(outdir: Path, offsets: dict[int, np.ndarray], nominal: str | None) -> str:
    parts = ["dhscope", "identify", str(outdir)]
    if nominal:
        parts += ["--nominal", nominal]
    for joint, vec in sorted(offsets.items()):
        parts += ["--tracked-offset", f"{joint}:" + ",".join(f"{v:.6g}" for v in vec)]
    return " ".join(parts)


def run(args: argparse.Namespace) -> int:
    """Simulate and write; bad input raises InputError (the CLI prints one line, exit 2)."""
    from dhscope.identify.io.robots import RobotModel, load_robot
    from dhscope.identify.simulate.recordings import (
        DEFAULT_SAMPLES,
        resolve_source,
        simulate,
        write_recording,
    )

    source = resolve_source(args.source, base_link=args.base_link, end_link=args.end_link)
    protocol = load_robot(args.robot).joints if args.robot else None
    recording = simulate(
        source,
        samples=DEFAULT_SAMPLES if args.samples is None else args.samples,
        noise=args.noise_mm * MM,
        jitter=(math.radians(args.jitter_deg), args.jitter_mm * MM),
        outlier_fraction=args.outliers,
        seed=args.seed,
        tracked_point=_tracked_point(args.tracked_point),
        ranges=args.ranges,
        protocol=protocol,
    )
    files = write_recording(recording, args.outdir, overwrite=args.force)

    tracked = recording.tracked_point
    assert tracked is not None  # a simulation says the point it tracked
    point = ", ".join(f"{v:.6g}" for v in tracked)
    print(
        f"wrote {len(files) - 1} joint recordings and recording.yaml to {args.outdir} "
        f"(source {recording.robot}, end link {recording.end_link}, tracked point [{point}] m)"
    )
    for note in recording.notes:
        print(f"  {note}")
    nominal = args.robot or (recording.robot if isinstance(source, RobotModel) else None)
    print(f"identify it with: {_identify_hint(args.outdir, recording.tracked_offsets, nominal)}")
    return 0

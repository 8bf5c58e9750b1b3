"""``dhscope identify SOURCE...``: the identification on the command line.

Prints the DH table (text, JSON, YAML, CSV or Markdown). Everything it needs
besides the points comes from options, from a ``recording.yaml`` or from a
bundled robot (``--robot``); options win over both.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Literal

import numpy as np
import yaml

from dhscope.app.options import (
    add_convention_arguments,
    conventions_from_args,
    parse_home,
    parse_joint_types,
    parse_tracked_offsets,
)
from dhscope.identify.conventions import (
    DH_CONVENTIONS,
    TABLE_FORMS,
    DHConvention,
    TableForm,
    choices,
)
from dhscope.identify.dh import DHTable
from dhscope.identify.errors import InputError
from dhscope.identify.export import table_csv, table_markdown
from dhscope.identify.pipeline import Identification, identify
from dhscope.identify.readers import read_recording
from dhscope.identify.recording import Recording
from dhscope.identify.report import format_text, to_document
from dhscope.identify.robots import RobotModel, load_robot
from dhscope.identify.urdf import load_chain, model_identification

OutputFormat = Literal["text", "json", "yaml", "csv", "markdown"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the subcommand."""
    p = subparsers.add_parser(
        "identify",
        help="identify DH parameters from recordings",
        description="Identify standard DH parameters from one recording per joint.",
    )
    p.add_argument(
        "sources",
        nargs="+",
        metavar="SOURCE",
        help="a folder of recordings, a recording.yaml, or files in joint order",
    )
    p.add_argument(
        "--robot",
        help="bundled robot: joint types, initial positions, tracked offsets and nominal from it",
    )
    p.add_argument("--nominal", metavar="NAME|FILE", help="nominal DH: bundled robot or YAML file")
    p.add_argument("--joint-types", help="R/P per joint, e.g. RRPR (default all R)")
    p.add_argument(
        "--home", help="initial joint positions: degrees (R), metres (P), e.g. 0,0,-90,0,90,0"
    )
    p.add_argument(
        "--units",
        choices=["auto", "m", "mm"],
        default="auto",
        help="length unit of the files (auto decides and says so)",
    )
    p.add_argument(
        "--tracked-offset",
        action="append",
        metavar="J:x,y,z",
        help="subtract x,y,z (m, base frame) from joint J's points; repeatable",
    )
    p.add_argument("--base-link", help="URDF source: first link of the chain")
    p.add_argument("--end-link", help="URDF source: last link of the chain")
    p.add_argument("--format", choices=["text", "json", "yaml", "csv", "markdown"], default="text")
    p.add_argument("-o", "--output", type=Path, help="write to this file instead of stdout")
    add_convention_arguments(p)
    add_refinement_arguments(p)
    add_form_arguments(p)
    p.set_defaults(run=run)


def add_refinement_arguments(parser: argparse.ArgumentParser) -> None:
    """--refine/--no-refine and --robust (defaults from --preset: paper has no refinement)."""
    group = parser.add_argument_group("refinement (maximum likelihood on every sample)")
    group.add_argument(
        "--refine",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="refine the whole chain on every sample after the geometric identification "
        "(default: on; off under --preset paper)",
    )
    group.add_argument(
        "--robust",
        choices=choices("robust_loss"),
        help="loss on each sample's residual (scale: 3 x the noise estimate; default linear)",
    )


def add_form_arguments(p: argparse.ArgumentParser) -> None:
    """How the table is written: --dh and --also (their own group)."""
    group = p.add_argument_group(
        "table forms", "the same identified axes written in other conventions"
    )
    group.add_argument(
        "--dh",
        choices=list(DH_CONVENTIONS),
        default=None,
        help="DH convention of the table, the nominal differences and csv/markdown output: "
        "standard, or modified (Craig) (default: the nominal's, else standard)",
    )
    group.add_argument(
        "--also",
        type=parse_sections,
        default=(),
        metavar="LIST",
        help=f"text report: also these sections, comma-separated ({', '.join(TABLE_FORMS)})",
    )


def parse_sections(text: str) -> tuple[TableForm, ...]:
    """``modified,poe`` -> the sections; an unknown name is a one-line error."""
    names = [t.strip().lower() for t in text.split(",") if t.strip()]
    bad = [t for t in names if t not in TABLE_FORMS]
    if bad:
        raise argparse.ArgumentTypeError(
            f"unknown section {bad[0]!r} (choose from {', '.join(TABLE_FORMS)})"
        )
    return tuple(names)  # type: ignore[return-value]


def dh_convention_of(args: argparse.Namespace) -> DHConvention:
    """--dh, else the convention the nominal (or robot) file writes, else standard."""
    if getattr(args, "dh", None):
        return args.dh
    source = args.nominal or args.robot
    return _load_robot(source).dh_convention if source else "standard"


def _load_robot(name: str) -> RobotModel:
    return load_robot(name)


def prepare(
    args: argparse.Namespace,
) -> tuple[Recording, str, np.ndarray | None, DHTable | None, dict]:
    """Read the recording and settle joint types, home (None: not given), nominal, offsets."""
    recording = read_recording(args.sources, units=args.units)
    robot = _load_robot(args.robot) if args.robot else None
    nominal = _load_robot(args.nominal).dh if args.nominal else (robot.dh if robot else None)

    # Where the joint types come from, to name it when they do not fit the recording.
    if args.joint_types:
        joint_types, origin = parse_joint_types(args.joint_types), "--joint-types"
    elif recording.meta:
        joint_types, origin = "".join(m.type for m in recording.meta), "recording.yaml"
    elif robot is not None:
        joint_types, origin = robot.joint_types, f"--robot {args.robot}"
    else:
        joint_types, origin = "R" * recording.n_joints, "--joint-types"
    if len(joint_types) != recording.n_joints:
        raise InputError(
            f"{len(joint_types)} joint types ({joint_types}) for {recording.n_joints} recordings",
            origin,
        )
    if nominal is not None and nominal.joint_types != joint_types:
        raise InputError(
            f"the nominal has joints {nominal.joint_types}, the recording {joint_types}",
            f"--nominal {args.nominal}" if args.nominal else f"--robot {args.robot}",
        )

    if args.home:
        home = parse_home(args.home, joint_types)
    elif recording.meta:
        home = np.array([m.home for m in recording.meta])
    elif robot is not None:
        home = np.asarray(robot.home, dtype=float)
    else:
        home = None  # the identification takes 0 and warns

    offsets = parse_tracked_offsets(args.tracked_offset)
    if not offsets:
        offsets = dict(recording.tracked_offsets or (robot.tracked_offsets if robot else {}))
    return recording, joint_types, home, nominal, offsets


def render(
    ident: Identification,
    fmt: OutputFormat,
    *,
    dh_convention: DHConvention = "standard",
    also: tuple[TableForm, ...] = (),
) -> str:
    """The identification in the chosen format, its table in ``dh_convention``."""
    from dhscope.identify.forms import kinematic_forms, modified_comparison

    if fmt == "text":
        return format_text(ident, dh_convention=dh_convention, also=also)
    if fmt == "json":
        return json.dumps(to_document(ident, dh_convention=dh_convention), indent=2) + "\n"
    if fmt == "yaml":
        return yaml.safe_dump(to_document(ident, dh_convention=dh_convention), sort_keys=False)
    if dh_convention == "modified":
        forms = kinematic_forms(ident)
        if fmt == "csv":
            return table_csv(forms.modified)
        return table_markdown(forms.modified, comparison=modified_comparison(ident)) + "\n"
    if fmt == "csv":
        return table_csv(ident.table)
    return table_markdown(ident.table, comparison=ident.comparison) + "\n"


def is_urdf(sources: list[str]) -> bool:
    """A single ``.urdf`` source asks for the model's DH table, not a recording's."""
    return len(sources) == 1 and sources[0].lower().endswith(".urdf")


def model_dh(args: argparse.Namespace) -> Identification:
    """The exact DH table of a URDF chain, through the same line geometry."""
    ignored = [
        flag
        for flag, given in (
            ("--joint-types", args.joint_types),
            ("--tracked-offset", args.tracked_offset),
            ("--units", args.units != "auto"),
        )
        if given
    ]
    if ignored:
        raise InputError(
            f"{', '.join(ignored)} applies to recordings; a URDF has exact axes and types",
            args.sources[0],
        )
    chain = load_chain(Path(args.sources[0]), base_link=args.base_link, end_link=args.end_link)
    robot = _load_robot(args.robot) if args.robot else None
    nominal = _load_robot(args.nominal).dh if args.nominal else (robot.dh if robot else None)
    home = parse_home(args.home, chain.joint_types) if args.home else None
    conv = conventions_from_args(args, has_nominal=nominal is not None)
    return model_identification(chain, conv, home=home, nominal=nominal)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; InputError propagates to the CLI's one-line handler."""
    if is_urdf(args.sources):
        ident = model_dh(args)
    else:
        recording, joint_types, home, nominal, offsets = prepare(args)
        conv = conventions_from_args(args, has_nominal=nominal is not None)
        ident = identify(
            recording, joint_types, conv, home=home, nominal=nominal, tracked_offsets=offsets
        )
    text = render(ident, args.format, dh_convention=dh_convention_of(args), also=args.also)
    if args.output:
        args.output.write_text(text)
    else:
        sys.stdout.write(text)
    return 0

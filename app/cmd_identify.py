"""``dhscope identify SOURCE...``: the identification on the command line.

Prints the DH table (text, JSON, YAML, CSV or Markdown). Everything it needs
besides the points comes from options, from a ``recording.yaml`` or from a
bundled robot (``--robot``); options win over both.

The module's top level is imported to build the parser (``dhscope --help``): keep it
free of numpy, scipy, pyarrow and yaml (``tests/test_cli.py`` checks it); ``run`` and
its helpers import what the chosen path needs. Options are added group by group
(:data:`ARGUMENT_GROUPS`): a feature adds its flags to a group, or a group of its own.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from dhscope.app.options import (
    add_convention_arguments,
    add_topic_argument,
    conventions_from_args,
    number,
    parse_home,
    parse_take_order,
    parse_tracked_offsets,
)
from dhscope.identify.errors import InputError
from dhscope.identify.geometry.conventions import (
    DH_CONVENTIONS,
    TABLE_FORMS,
    DHConvention,
    TableForm,
    choices,
)

if TYPE_CHECKING:
    from dhscope.identify.identification import Identification
    from dhscope.identify.inputs import InputNames, SettledInputs
    from dhscope.identify.io.robots import RobotModel

OutputFormat = Literal["text", "json", "yaml", "csv", "markdown", "latex"]

FORMAT_HELP = (
    "text: the report for people (mm, deg; default); json, yaml: the whole identification "
    "for tools (SI units, a units block); csv, markdown, latex: the DH table alone "
    "(--table hayati: the Hayati model in yaml, csv, markdown or latex)"
)

TableChoice = Literal["dh", "hayati"]
"""What ``--table`` exports: the DH table (in ``--dh``'s convention) or the Hayati model."""

TABLE_EXPORT_FORMATS: tuple[OutputFormat, ...] = ("yaml", "csv", "markdown", "latex")
"""The formats ``--table hayati`` writes (the text report has ``--also hayati``, the JSON
its ``hayati`` blocks)."""


def add_source_arguments(p: argparse.ArgumentParser) -> None:
    """SOURCE and how to read it."""
    p.add_argument(
        "sources",
        nargs="+",
        metavar="SOURCE",
        help="a folder of recordings (j1.csv..jN.csv), a recording.yaml, point files in "
        "joint order, or one .urdf file (its exact model DH table)",
    )
    group = p.add_argument_group("reading the source")
    group.add_argument(
        "--units",
        choices=["auto", "m", "mm"],
        default="auto",
        help="length unit of the files (auto decides from the magnitudes and says so)",
    )
    group.add_argument(
        "--base-link",
        metavar="LINK",
        help="URDF source: first link of the chain (default: the root)",
    )
    group.add_argument(
        "--end-link",
        metavar="LINK",
        help="URDF source: last link of the chain (default: the arm's tool end)",
    )


def add_robot_arguments(p: argparse.ArgumentParser) -> None:
    """What the recording does not say: joint types, the recording pose, offsets, nominal."""
    group = p.add_argument_group("the robot and its recording pose")
    group.add_argument(
        "--robot",
        metavar="NAME",
        help="bundled robot: joint types, initial positions, tracked offsets and nominal from it",
    )
    group.add_argument(
        "--nominal",
        metavar="NAME|FILE",
        help="nominal DH (bundled robot or robot YAML): differences and kinematics deviation",
    )
    group.add_argument(
        "--joint-types",
        metavar="RRPR",
        help="R/P per joint (default: recording.yaml or --robot, else all R)",
    )
    group.add_argument(
        "--home",
        metavar="Q1,Q2,...",
        help="initial joint positions: degrees (R), metres (P), e.g. -23,31,-90,0,90,0",
    )
    group.add_argument(
        "--tracked-offset",
        action="append",
        metavar="J:x,y,z",
        help="subtract x,y,z (m, base frame) from joint J's points, e.g. 3:-0.1,0,0; repeatable",
    )


def add_output_arguments(p: argparse.ArgumentParser) -> None:
    """What is printed, and where."""
    group = p.add_argument_group("output")
    group.add_argument(
        "--format",
        choices=["text", "json", "yaml", "csv", "markdown", "latex"],
        default="text",
        help=FORMAT_HELP,
    )
    group.add_argument(
        "-o", "--output", type=Path, metavar="FILE", help="write to FILE instead of stdout"
    )


def add_batch_arguments(p: argparse.ArgumentParser) -> None:
    """Many recordings at once (a fleet, a test campaign): see :mod:`app.batch`."""
    group = p.add_argument_group("many recordings at once")
    group.add_argument(
        "--batch",
        action="store_true",
        help="each SOURCE is a recording of its own: one JSON document per line, a failure "
        'as {"source": ..., "error": ...}; exit status: the number of failures (at most 125)',
    )
    group.add_argument(
        "--jobs",
        type=number(integer=True, minimum=1),
        default=1,
        metavar="N",
        help="--batch: identify on N processes (default 1)",
    )


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the subcommand."""
    p = subparsers.add_parser(
        "identify",
        help="identify DH parameters from recordings (or a URDF's model DH)",
        description="Identify standard DH parameters from one recording per joint, "
        "or print the exact DH table of a URDF chain.",
    )
    for add_group in ARGUMENT_GROUPS:
        add_group(p)
    p.set_defaults(run=run)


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
    group.add_argument(
        "--table",
        choices=["dh", "hayati"],
        default="dh",
        help="what --format yaml/csv/markdown/latex exports: the DH table (default; yaml: "
        "the whole identification), or the Hayati model (near-parallel pairs as Hayati "
        "rows; the refined one when refinement ran, else the geometric one; yaml in SI)",
    )


def parse_sections(text: str) -> tuple[TableForm, ...]:
    """``modified,poe`` -> the sections; an unknown name is a one-line error."""
    names = [t.strip().lower() for t in text.split(",") if t.strip()]
    bad = [t for t in names if t not in TABLE_FORMS]
    if bad:
        raise argparse.ArgumentTypeError(
            f"unknown section {bad[0]!r} (choose from {', '.join(TABLE_FORMS)})"
        )
    by_name: dict[str, TableForm] = {form: form for form in TABLE_FORMS}  # typed names
    return tuple(by_name[t] for t in names)


def add_tracker_arguments(p: argparse.ArgumentParser) -> None:
    """Tracker exports and continuous takes (:mod:`identify.formats`, :mod:`identify.segment`)."""
    group = p.add_argument_group(
        "tracker files (Motive, Vicon, QTM, TRC, C3D, Parquet, .npy) and ROS bags"
    )
    group.add_argument(
        "--marker",
        metavar="NAME",
        help="the marker or rigid body tracked (when several move); a bag's /tf: the child frame",
    )
    group.add_argument(
        "--joint-log",
        metavar="FILE",
        type=Path,
        help="time-stamped joint values (UR RTDE, ROS joint_states CSV) to split a take by "
        "(a bag's JointState topic is its joint log already)",
    )
    group.add_argument(
        "--take-order",
        type=parse_take_order,
        metavar="J,J,...",
        help="one continuous take: the joint each sweep belongs to, in time order, e.g. "
        "6,5,4,3,2,1 (default: sweep k is joint k)",
    )
    group.add_argument(
        "--accept-unsigned-axes",
        action="store_true",
        help="keep the guessed sign of axes nothing settles (out-and-back sweeps without a "
        "joint log or nominal); the output then warns at the top",
    )
    add_topic_argument(group)


def add_refinement_arguments(p: argparse.ArgumentParser) -> None:
    """--refine/--no-refine and --robust (defaults from --preset: paper has no refinement)."""
    group = p.add_argument_group("refinement (maximum likelihood on every sample)")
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


ARGUMENT_GROUPS: list[Callable[[argparse.ArgumentParser], None]] = [
    add_source_arguments,
    add_tracker_arguments,
    add_robot_arguments,
    add_output_arguments,
    add_batch_arguments,
    add_convention_arguments,
    add_refinement_arguments,
    add_form_arguments,
]
"""The option groups of ``identify``, in help order."""


def dh_convention_of(args: argparse.Namespace) -> DHConvention:
    """--dh, else the convention the nominal (or robot) file writes, else standard."""
    if getattr(args, "dh", None):
        return args.dh
    source = args.nominal or args.robot
    return _load_robot(source).dh_convention if source else "standard"


def _load_robot(name: str) -> RobotModel:
    from dhscope.identify.io.robots import load_robot

    return load_robot(name)


def command_line_names() -> InputNames:
    """The options as ``dhscope identify`` spells them, for the library's refusals."""
    from dhscope.identify.inputs import InputNames

    return InputNames(
        joint_types="--joint-types",
        home="--home",
        tracked_offsets="--tracked-offset",
        take_order="--take-order",
        joint_log="--joint-log",
        robot="--robot",
        nominal="--nominal",
        accept_unsigned_axes="--accept-unsigned-axes",
    )


def prepare(args: argparse.Namespace) -> SettledInputs:
    """Read the recording and settle everything else by the library's one rule
    (:func:`identify.inputs.settle_inputs`); the options only change their spelling."""
    from dhscope.identify.inputs import StatedInputs, settle_inputs
    from dhscope.identify.io.readers import read_recording

    recording = read_recording(
        args.sources, units=args.units, marker=args.marker, topic=getattr(args, "topic", None)
    )
    home = args.home
    stated = StatedInputs(
        joint_types=args.joint_types,
        # Degrees (R) and metres (P): the conversion needs the settled joint types.
        home=None if home is None else (lambda types: parse_home(home, types)),
        tracked_offsets=parse_tracked_offsets(args.tracked_offset) or None,
        take_order=getattr(args, "take_order", None),
        joint_log=args.joint_log,
        robot=args.robot,
        nominal=args.nominal,
        accept_unsigned_axes=getattr(args, "accept_unsigned_axes", False),
    )
    return settle_inputs(recording, stated, command_line_names())


def render(
    ident: Identification,
    fmt: OutputFormat,
    *,
    dh_convention: DHConvention = "standard",
    also: tuple[TableForm, ...] = (),
    table: TableChoice = "dh",
) -> str:
    """The identification in the chosen format, its table in ``dh_convention``.

    ``table="hayati"`` writes the Hayati model instead (:mod:`identify.hayati_export`).
    """
    from dhscope.identify.forms.all_forms import kinematic_forms, modified_comparison

    if table == "hayati":
        return render_hayati(ident, fmt)

    if fmt == "text":
        from dhscope.identify.report import format_text

        return format_text(ident, dh_convention=dh_convention, also=also)
    if fmt in ("json", "yaml"):
        from dhscope.identify.report import to_document

        doc = to_document(ident, dh_convention=dh_convention)
        if fmt == "json":
            import json

            return json.dumps(doc, indent=2) + "\n"
        import yaml

        return yaml.safe_dump(doc, sort_keys=False)
    from dhscope.identify.forms.export import table_csv, table_latex, table_markdown

    if dh_convention == "modified":
        forms = kinematic_forms(ident)
        if fmt == "csv":
            return table_csv(forms.modified)
        if fmt == "latex":
            return table_latex(forms.modified)
        return table_markdown(forms.modified, comparison=modified_comparison(ident)) + "\n"
    if fmt == "csv":
        return table_csv(ident.table)
    if fmt == "latex":
        return table_latex(ident.table)
    return table_markdown(ident.table, comparison=ident.comparison) + "\n"


def render_hayati(ident: Identification, fmt: OutputFormat) -> str:
    """The Hayati model (refined when refinement fitted one) in ``fmt``.

    Raises:
        InputError: ``fmt`` is text or json, which carry the Hayati model already.
    """
    from dhscope.identify.forms import hayati_export as hx

    if fmt not in TABLE_EXPORT_FORMATS:
        raise InputError(
            f"--table hayati writes {', '.join(TABLE_EXPORT_FORMATS)}; the {fmt} output "
            "has the Hayati model already (text: --also hayati; json: hayati, "
            "refinement.hayati)",
            "--format",
        )
    export = hx.hayati_for_export(ident)
    writers = {
        "yaml": hx.hayati_yaml,
        "csv": hx.hayati_csv,
        "markdown": hx.hayati_markdown,
        "latex": hx.hayati_latex,
    }
    return writers[fmt](export)


def is_urdf(sources: list[str]) -> bool:
    """A single ``.urdf`` source asks for the model's DH table, not a recording's."""
    return len(sources) == 1 and sources[0].lower().endswith(".urdf")


def model_dh(args: argparse.Namespace) -> Identification:
    """The exact DH table of a URDF chain, through the same line geometry."""
    from dhscope.identify.io.urdf import load_chain, model_identification

    ignored = [
        flag
        for flag, given in (
            ("--joint-types", args.joint_types),
            ("--tracked-offset", args.tracked_offset),
            ("--units", args.units != "auto"),
            ("--marker", args.marker),
            ("--joint-log", args.joint_log),
            ("--take-order", getattr(args, "take_order", None)),
            ("--accept-unsigned-axes", getattr(args, "accept_unsigned_axes", False)),
            ("--topic", getattr(args, "topic", None)),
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


def identify_args(args: argparse.Namespace) -> Identification:
    """The identification the options ask for (a URDF's model DH, or a recording's)."""
    if is_urdf(args.sources):
        return model_dh(args)
    from dhscope.identify.inputs import identify_settled

    settled = prepare(args)
    conv = conventions_from_args(args, has_nominal=settled.nominal.value is not None)
    return identify_settled(settled, conv)


def json_document(args: argparse.Namespace) -> dict[str, Any]:
    """The JSON document of the identification the options ask for (``--batch``'s line)."""
    from dhscope.identify.report import to_document

    return to_document(identify_args(args), dh_convention=dh_convention_of(args))


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; InputError propagates to the CLI's one-line handler."""
    if args.batch:
        from dhscope.app.batch import run_batch

        return run_batch(args, json_document)
    ident = identify_args(args)
    text = render(
        ident,
        args.format,
        dh_convention=dh_convention_of(args),
        also=args.also,
        table=getattr(args, "table", "dh"),
    )
    if args.output:
        args.output.write_text(text)
    else:
        sys.stdout.write(text)
    return 0

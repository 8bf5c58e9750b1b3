"""Command-line options shared by subcommands: conventions, joints, units.

Values typed by people are in degrees and millimetres; they are converted to SI
here, at the edge, and nowhere else. Numbers typed as options are checked by
:func:`number` while arguments are parsed, so that the error names the flag and
speaks the user's unit (``--angle-tol must be positive, got -5 deg``).

This module is imported to build the parser (``dhscope --help``), so it imports no
numpy at module level (``tests/test_cli.py`` checks it).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Literal

from dhscope.identify.errors import InputError
from dhscope.identify.geometry.conventions import Conventions, Preset, choices, resolve_conventions

if TYPE_CHECKING:
    import numpy as np


def number(
    unit: str = "",
    *,
    positive: bool = False,
    minimum: float | None = None,
    maximum: float | None = None,
    integer: bool = False,
) -> Callable[[str], float]:
    """An argparse ``type=`` for a number typed in ``unit``, checked as it is parsed.

    Errors are said in the user's terms: the text they typed and the unit of the flag
    (:class:`app.cli.DhscopeParser` puts the flag's name in front).

    Args:
        unit: The unit the flag is typed in (``deg``, ``mm``, ``MB``; "" for none).
        positive: Refuse zero and negative values.
        minimum: Smallest value accepted (inclusive).
        maximum: Largest value accepted (inclusive).
        integer: Whole numbers only (returns an int).
    """
    shown = f" {unit}" if unit else ""

    def parse(text: str) -> float:
        try:
            value: float = int(text) if integer else float(text)
        except ValueError:
            kind = "a whole number" if integer else "a number"
            raise argparse.ArgumentTypeError(
                f"must be {kind}{(' in ' + unit) if unit else ''}, got {text!r}"
            ) from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text}{shown}")
        if positive and not value > 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text}{shown}")
        if minimum is not None and value < minimum:
            raise argparse.ArgumentTypeError(
                f"must be at least {minimum:g}{shown}, got {text}{shown}"
            )
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(
                f"must be at most {maximum:g}{shown}, got {text}{shown}"
            )
        return value

    parse.__name__ = f"number in {unit}" if unit else "number"  # argparse's fallback message
    return parse


def add_convention_arguments(parser: argparse.ArgumentParser) -> None:
    """--preset and one flag per convention (defaults come from the preset)."""
    group = parser.add_argument_group("conventions (defaults from --preset)")
    group.add_argument(
        "--preset",
        choices=["recommended", "paper"],
        default="recommended",
        help="paper: the paper's public code (Table II); recommended: default",
    )
    group.add_argument(
        "--sign-rule",
        choices=choices("sign_rule"),
        help="sign of common normals where both are valid",
    )
    group.add_argument(
        "--parallel-origin",
        choices=choices("parallel_origin"),
        help="where a parallel pair's common normal sits (sets its d)",
    )
    group.add_argument(
        "--fit",
        choices=choices("circle_fit"),
        dest="circle_fit",
        help="circle fit of revolute joints",
    )
    group.add_argument(
        "--direction-rule",
        choices=choices("direction_rule"),
        help="orientation rule of revolute axes",
    )
    group.add_argument(
        "--tolerance-mode",
        choices=choices("tolerance_mode"),
        help="raw: the paper's 1e-3 on dual numbers; metric: angle + distance",
    )
    group.add_argument(
        "--raw-tol",
        type=number(positive=True),
        dest="raw_tolerance",
        metavar="TOL",
        help="raw mode tolerance on the dual numbers (default 1e-3)",
    )
    group.add_argument(
        "--angle-tol",
        type=number("deg", positive=True, maximum=90.0),
        metavar="DEG",
        help="metric mode: axes within this angle are parallel (degrees)",
    )
    group.add_argument(
        "--distance-tol",
        type=number("mm", positive=True),
        metavar="MM",
        help="metric mode: axes closer than this meet (millimetres)",
    )
    group.add_argument(
        "--intersection",
        choices=choices("intersection"),
        help="origin of intersecting axes that do not quite meet",
    )
    group.add_argument(
        "--base-frame",
        choices=choices("base_frame"),
        help="frame 0: identity, or computed from axis 1",
    )
    group.add_argument(
        "--prismatic-axis",
        choices=choices("prismatic_axis"),
        help="where prismatic axes sit: measured, or through the next axis",
    )


def conventions_from_args(args: argparse.Namespace, *, has_nominal: bool) -> Conventions:
    """The conventions the options ask for (InputError on a bad value)."""
    preset: Preset = args.preset
    try:
        return resolve_conventions(
            preset,
            has_nominal=has_nominal,
            sign_rule=args.sign_rule,
            parallel_origin=args.parallel_origin,
            circle_fit=args.circle_fit,
            direction_rule=args.direction_rule,
            tolerance_mode=args.tolerance_mode,
            raw_tolerance=args.raw_tolerance,
            angle_tolerance=None if args.angle_tol is None else math.radians(args.angle_tol),
            distance_tolerance=None if args.distance_tol is None else args.distance_tol * 1e-3,
            intersection=args.intersection,
            base_frame=args.base_frame,
            prismatic_axis=args.prismatic_axis,
            # Refinement flags exist on the subcommands that refine (cmd_identify).
            refine=getattr(args, "refine", None),
            robust_loss=getattr(args, "robust", None),
        )
    except ValueError as exc:
        raise InputError(str(exc), "conventions") from None


def parse_floats(text: str, option: str) -> list[float]:
    """``"0,0,-90"`` (commas or spaces) to floats, or InputError naming the option."""
    try:
        values = [float(v) for v in text.replace(",", " ").split()]
    except ValueError:
        raise InputError(f"expected numbers separated by commas, got {text!r}", option) from None
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"numbers must be finite, got {text!r}", option)
    return values


TypedLength = Literal["m", "mm"]
"""Unit people type lengths in: the CLI's ``--home`` and ``--tracked-offset`` take
metres (as the issue's examples), the viewer's panel millimetres."""

_PER_METRE: dict[str, float] = {"m": 1.0, "mm": 1e3}


def parse_home(
    text: str, joint_types: str, *, option: str = "--home", length: TypedLength = "m"
) -> np.ndarray:
    """Initial positions as typed (degrees for revolute joints, ``length`` for
    prismatic ones) to SI."""
    values = parse_floats(text, option)
    if len(values) != len(joint_types):
        raise InputError(
            f"{len(values)} values for {len(joint_types)} joints ({joint_types})", option
        )
    import numpy as np

    from dhscope.identify.io.value_bounds import check_home

    scale = _PER_METRE[length]
    home = np.array(
        [
            math.radians(v) if t == "R" else v / scale
            for v, t in zip(values, joint_types, strict=True)
        ]
    )
    check_home(home, joint_types, option, length=length)
    return home


def parse_tracked_offsets(
    items: list[str] | None, *, option: str = "--tracked-offset", length: TypedLength = "m"
) -> dict[int, np.ndarray]:
    """Tracked offsets as typed, ``J:x,y,z`` each (base frame, ``length``), to SI."""
    import numpy as np

    from dhscope.identify.io.value_bounds import check_tracked_offset

    out: dict[int, np.ndarray] = {}
    for item in items or []:
        joint, sep, vec = item.partition(":")
        values = parse_floats(vec, option)
        if not sep or not joint.strip().isdigit() or len(values) != 3:
            example = "3:0.1,0,0" if length == "m" else "3: 100, 0, 0"
            raise InputError(
                f"expected J:x,y,z in {length} (e.g. {example}), got {item.strip()!r}", option
            )
        out[int(joint)] = np.array(values) / _PER_METRE[length]
        check_tracked_offset(int(joint), out[int(joint)], option, length=length)
    return out


def add_topic_argument(group: argparse._ArgumentGroup) -> None:
    """``--topic``: the pose topic of a ROS bag (:mod:`identify.formats.rosbag`)."""
    group.add_argument(
        "--topic",
        metavar="TOPIC",
        help="ROS bag: the pose topic (PoseStamped, TransformStamped, Odometry, or /tf with "
        "--marker CHILD); default: the bag's only pose topic",
    )


def parse_joint_types(text: str, *, option: str = "--joint-types") -> str:
    """Joint types as typed: ``RRPR`` (spaces and commas ignored); the library's rule."""
    from dhscope.identify.inputs import parse_joint_types as library_rule

    return library_rule(text, option)


def parse_take_order(text: str) -> tuple[int, ...]:
    """``--take-order 6,5,4,3,2,1`` (an argparse ``type=``): the library's rule, said as
    an argument error; whether they are the joints each once is the library's too."""
    from dhscope.identify.inputs import parse_take_order as library_rule

    try:
        order = library_rule(text, "--take-order")
    except InputError as exc:
        raise argparse.ArgumentTypeError(exc.problem) from None
    if order is None:
        raise argparse.ArgumentTypeError("must name the joint of each sweep, e.g. 6,5,4,3,2,1")
    return order

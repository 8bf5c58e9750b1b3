"""What the user said, settled once: :func:`settle_inputs`.

The command line (``dhscope identify``), the Python API (:func:`identify.api.identify_recording`)
and the viewer all identify a recording from the same kinds of input: joint types,
initial positions, tracked offsets, a nominal, a robot or a URDF, a continuous take
with its order or a joint log. Each value is taken from the first of

1. the argument (what the user typed or passed),
2. the recording's ``recording.yaml``,
3. the robot (``--robot``: its protocol and nominal),
4. the URDF (the viewer's model, when it has the recording's joint count),
5. the default (all revolute, zero initial positions with a warning, no offsets, no
   nominal, sweeps in time order),

and :class:`SettledInputs` says where each came from. Every refusal of these inputs is
worded here; a front door only passes its own spelling of the options
(:class:`InputNames`), so the same bad input reads the same through all three.

Then :func:`fit_settled` fits the axes and settles the signs the positions cannot
(:mod:`identify.axis_signs`), and :func:`identify_settled` runs the identification.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Generic, Literal, TypeVar, Union

import numpy as np

from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.geometry.axis_signs import (
    SignNames,
    reference_axes_of_poses,
    settle_axis_signs,
)
from dhscope.identify.geometry.conventions import Conventions
from dhscope.identify.geometry.fits import AxisFit, JointAxis
from dhscope.identify.identification import Identification
from dhscope.identify.io.recording import Recording
from dhscope.identify.io.regular_files import check_regular
from dhscope.identify.pipeline import fit_axes, identify

if TYPE_CHECKING:  # robots (yaml, msgspec: ~50 ms) is imported when a robot is named
    from dhscope.identify.io.robots import RobotModel
    from dhscope.identify.io.segment import TakeSplit
    from dhscope.identify.io.urdf import UrdfChain

InputSource = Literal["argument", "recording.yaml", "robot", "urdf", "joint log", "default"]
"""Where a settled value came from, first to last in precedence."""

T = TypeVar("T")

HomeArgument = np.ndarray | Sequence[float] | Callable[[str], np.ndarray]
"""Initial positions as given: SI values (rad, m), or a function from the settled joint
types to them (values typed in degrees and millimetres need the types to convert)."""

NominalArgument = Union[DHTable, "RobotModel", str, Path]
"""A nominal table, a robot (its table), or a bundled robot name or robot YAML."""


@dataclass(frozen=True)
class Settled(Generic[T]):
    """A settled value and where it came from."""

    value: T
    """The value (SI)."""
    source: InputSource
    """Where it came from."""


@dataclass(frozen=True)
class InputNames:
    """How a front door spells each input (its option or argument), for refusals."""

    joint_types: str
    """Joint types (``--joint-types``)."""
    home: str
    """Initial positions (``--home``)."""
    tracked_offsets: str
    """Tracked offsets (``--tracked-offset``)."""
    take_order: str
    """The take order (``--take-order``)."""
    joint_log: str
    """The joint log (``--joint-log``)."""
    robot: str
    """The robot (``--robot``)."""
    nominal: str
    """The nominal (``--nominal``)."""
    accept_unsigned_axes: str
    """Accepting axis signs nothing settles (``--accept-unsigned-axes``)."""

    @property
    def signs(self) -> SignNames:
        """The names :mod:`identify.axis_signs` words its refusal with."""
        return SignNames(self.joint_log, self.nominal, self.robot, self.accept_unsigned_axes)

    @property
    def order_hint(self) -> str:
        """What settles a take whose sweeps do not fit the joints in time order."""
        return f"give {self.take_order} or {self.joint_log}, or one file per joint"


@dataclass(frozen=True)
class StatedInputs:
    """What the user said besides the recording (None: not said)."""

    joint_types: str | None = None
    """R/P per joint, as typed (spaces and commas ignored)."""
    home: HomeArgument | None = None
    """Initial positions during the recording."""
    tracked_offsets: Mapping[int, Sequence[float] | np.ndarray] | None = None
    """Per joint (1-based), the tracked point's offset (m, base frame) to subtract."""
    take_order: Sequence[int] | None = None
    """The joint each sweep of a continuous take belongs to, in time order."""
    joint_log: str | Path | None = None
    """Time-stamped joint values to split a take by (and sign its axes)."""
    robot: RobotModel | str | Path | None = None
    """A robot: its joint types, protocol, tracked offsets and nominal."""
    nominal: NominalArgument | None = None
    """The nominal table to follow and compare with (over the robot's)."""
    urdf: UrdfChain | None = None
    """A URDF chain (the viewer's model): joint types, initial positions and axis
    signs when it has the recording's joint count."""
    take_needs_types: bool = False
    """The recording is known to be one take of several joints (an uploaded tracker
    export): without joint types, a robot or a URDF it is refused, not fitted as one
    joint."""
    accept_unsigned_axes: bool = False
    """Keep guessed axis signs that nothing settles (with a top-level warning)."""


@dataclass(frozen=True)
class SettledInputs:
    """Everything the identification needs besides the conventions, with its origin."""

    recording: Recording
    """One recording per joint (a continuous take cut into its sweeps)."""
    joint_types: Settled[str]
    """R/P per joint."""
    initial_positions: Settled[np.ndarray]
    """Joint values during the recording (rad, m); zeros when ``default``."""
    tracked_offsets: Settled[dict[int, np.ndarray]]
    """Per joint (1-based), the offset (m, base frame) subtracted from its points."""
    nominal: Settled[DHTable | None]
    """The nominal table (None with ``default``)."""
    take: TakeSplit | None
    """How a continuous take was split (None: one recording per joint was given)."""
    take_order: Settled[tuple[int, ...]] | None
    """The joint of each sweep in time order (a take only; ``default``: time order)."""
    take_recording: Recording | None
    """The take as read, before the split (for re-cutting at edited boundaries)."""
    robot: RobotModel | None
    """The robot, when one was given."""
    urdf: UrdfChain | None
    """The URDF chain, when one was given and fits the recording's joints."""
    accept_unsigned_axes: bool
    """Guessed axis signs are kept (with a warning) rather than refused."""
    names: InputNames
    """The front door's option names (its later refusals use them too)."""

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_types.value)

    @property
    def home(self) -> np.ndarray | None:
        """The initial positions for the pipeline: None when nothing gave them (it then
        takes zeros and says so)."""
        if self.initial_positions.source == "default":
            return None
        return self.initial_positions.value

    def reference_axes(self) -> tuple[JointAxis, ...] | None:
        """The nominal's (else the URDF's) joint axes at the recording pose: what
        settles the axis signs the positions cannot."""
        q = self.initial_positions.value
        if self.nominal.value is not None:
            table = self.nominal.value
            return reference_axes_of_poses(frame_poses(table, q), table.joint_types)
        if self.urdf is not None:
            return tuple(self.urdf.joint_axes(q))
        return None


def parse_joint_types(text: str, option: str) -> str:
    """Joint types as typed: ``RRPR`` (case, spaces and commas ignored), or refused."""
    types = text.strip().upper().replace(" ", "").replace(",", "")
    if not types or set(types) - {"R", "P"}:
        raise InputError(f"joint types are letters R and P (e.g. RRPR), got {text!r}", option)
    return types


def parse_take_order(text: str, option: str) -> tuple[int, ...] | None:
    """A take order as typed: joint numbers separated by commas or spaces (empty: None,
    time order). Whether they are the joints each once is :func:`settle_inputs`' to say."""
    items = text.replace(",", " ").split()
    if not items:
        return None
    if not all(item.isdigit() for item in items):
        raise InputError(
            f"joint numbers separated by commas (e.g. 6,5,4,3,2,1), got {text.strip()!r}",
            option,
        )
    return tuple(int(item) for item in items)


def _robots_with(n: int) -> list[str]:
    """Bundled robots of ``n`` joints (named when another robot's count does not fit)."""
    from dhscope.identify.io.robots import bundled_robot_names, load_robot

    return [name for name in bundled_robot_names() if load_robot(name).n == n]


def _robot(robot: RobotModel | str | Path | None) -> RobotModel | None:
    if robot is None:
        return None
    from dhscope.identify.io.robots import RobotModel, load_robot

    return robot if isinstance(robot, RobotModel) else load_robot(robot)


def _nominal(
    stated: StatedInputs, robot: RobotModel | None, names: InputNames
) -> tuple[Settled[DHTable | None], str]:
    """The nominal and the words naming where it came from."""
    given = stated.nominal
    if isinstance(given, DHTable):
        return Settled(given, "argument"), names.nominal
    if given is not None:
        from dhscope.identify.io.robots import RobotModel, load_robot

        if isinstance(given, RobotModel):
            return Settled(given.dh, "argument"), f"{names.nominal} {given.name}"
        return Settled(load_robot(given).dh, "argument"), f"{names.nominal} {given}"
    if robot is not None:
        return Settled(robot.dh, "robot"), f"{names.robot} {robot.name}"
    return Settled(None, "default"), ""


def is_one_take(recording: Recording) -> bool:
    """One file with sample times: a continuous take, when several joints are expected."""
    return recording.n_joints == 1 and recording.joints[0].times is not None


def _settle_types(
    recording: Recording,
    stated: StatedInputs,
    robot: RobotModel | None,
    names: InputNames,
) -> tuple[Settled[str], str]:
    """The joint types and the words naming where they came from."""
    if stated.joint_types is not None:
        return Settled(parse_joint_types(stated.joint_types, names.joint_types), "argument"), (
            names.joint_types
        )
    if recording.meta:
        return Settled("".join(m.type for m in recording.meta), "recording.yaml"), (
            "recording.yaml"
        )
    if robot is not None:
        return Settled(robot.joint_types, "robot"), f"{names.robot} {robot.name}"
    chain = stated.urdf
    if chain is not None and (chain.n == recording.n_joints or is_one_take(recording)):
        return Settled(chain.joint_types, "urdf"), chain.source
    log = recording.joint_log
    if log is not None and recording.n_joints == 1:
        # A take recorded with its joint values (a bag's joint states): a revolute
        # joint per logged column, as nothing else says otherwise.
        return Settled("R" * log.values.shape[1], "joint log"), f"the joint log {log.source}"
    if stated.take_needs_types and is_one_take(recording):
        # An upload the readers know as a take (a tracker export): fitted as one joint,
        # it would be refused for a reason that is not the user's.
        raise InputError(
            "one continuous take: give its joint types (R/P per joint), a robot or a URDF "
            "to split it into one sweep per joint",
            names.joint_types,
        )
    return Settled("R" * recording.n_joints, "default"), names.joint_types


def _joint_names(
    robot: RobotModel | None, chain: UrdfChain | None, n: int
) -> tuple[str, ...] | None:
    """The joints' names, to match a named joint log's columns (a ROS JointState)."""
    if chain is not None and chain.n == n:
        return tuple(chain.joint_names)
    if robot is not None and robot.n == n:
        return tuple(robot.joint_names)
    return None


def _settle_order(
    recording: Recording, stated: StatedInputs, n: int, names: InputNames
) -> Settled[tuple[int, ...]]:
    if stated.take_order is not None:
        order = tuple(int(j) for j in stated.take_order)
        source: InputSource = "argument"
        where = names.take_order
    elif recording.take_order is not None:
        order, source, where = tuple(recording.take_order), "recording.yaml", "recording.yaml"
    else:
        return Settled(tuple(range(1, n + 1)), "default")
    from dhscope.identify.io.segment import check_take_order

    return Settled(check_take_order(order, n, where), source)


def settle_inputs(recording: Recording, stated: StatedInputs, names: InputNames) -> SettledInputs:
    """Settle what the identification of ``recording`` needs, each value with its origin.

    A continuous take (one file with sample times, several joints expected, or a joint
    log given) is cut into one sweep per joint here, in the take order.

    Args:
        recording: The recording as read.
        stated: What the user said.
        names: The front door's spelling of each option, for refusals.

    Raises:
        InputError: Inputs that contradict each other or the recording, in one line.
    """
    if stated.joint_log is not None:
        check_regular(stated.joint_log, what="joint log")
    robot = _robot(stated.robot)
    types, types_from = _settle_types(recording, stated, robot, names)
    take: TakeSplit | None = None
    take_order: Settled[tuple[int, ...]] | None = None
    take_recording: Recording | None = None
    n_types = len(types.value)
    logged = stated.joint_log is not None or recording.joint_log is not None
    if logged or (is_one_take(recording) and n_types > 1):
        # Imported here: scipy's filters are for takes only (a plain recording needs none).
        from dhscope.identify.io.segment import is_take, split_recording

        if not is_take(recording, types.value, stated.joint_log):
            raise InputError(
                f"a joint log splits one continuous take (one file with sample times); "
                f"{recording.n_joints} recordings were given",
                names.joint_log,
            )
        take_order = _settle_order(recording, stated, n_types, names)
        given_order = take_order.value if take_order.source != "default" else None
        take_recording = recording
        recording, take = split_recording(
            recording,
            types.value,
            stated.joint_log,
            order=None if logged else given_order,
            order_hint=names.order_hint,
            joint_names=_joint_names(robot, stated.urdf, n_types),
        )
        logged_order = take.time_order if logged else None
        if given_order is not None and logged_order not in (None, given_order):
            log_order = ",".join(str(j) for j in take.time_order)
            said = ",".join(str(j) for j in given_order)
            raise InputError(
                f"the joint log moves the joints in the order {log_order}, the take order "
                f"says {said}: give one of them",
                names.take_order,
            )
    elif stated.take_order is not None:
        raise InputError(
            f"a take order applies to one continuous take (one file with sample times); "
            f"{recording.n_joints} recordings were given",
            names.take_order,
        )
    n = recording.n_joints
    if n_types != n:
        problem = f"{n_types} joint types ({types.value}) for {n} recordings"
        if types.source == "robot" and robot is not None:
            problem = (
                f"{n} recordings, but {robot.name} has {robot.n} joints ({types.value}): its "
                f"protocol and nominal do not apply; record every joint, or pick a robot "
                f"with {n} joints ({', '.join(_robots_with(n)) or 'none bundled'}) or none"
            )
        raise InputError(problem, types_from)
    nominal, nominal_from = _nominal(stated, robot, names)
    if nominal.value is not None and nominal.value.joint_types != types.value:
        raise InputError(
            f"the nominal has joints {nominal.value.joint_types}, the recording {types.value}",
            nominal_from,
        )
    chain = stated.urdf if stated.urdf is not None and stated.urdf.n == n else None
    return SettledInputs(
        recording=recording,
        joint_types=types,
        initial_positions=_settle_home(recording, stated, robot, chain, types.value, names),
        tracked_offsets=_settle_offsets(recording, stated, robot, n, names),
        nominal=nominal,
        take=take,
        take_order=take_order,
        take_recording=take_recording,
        robot=robot,
        urdf=chain,
        accept_unsigned_axes=stated.accept_unsigned_axes,
        names=names,
    )


def _settle_home(
    recording: Recording,
    stated: StatedInputs,
    robot: RobotModel | None,
    chain: UrdfChain | None,
    types: str,
    names: InputNames,
) -> Settled[np.ndarray]:
    n = len(types)
    if stated.home is not None:
        given = stated.home
        home = given(types) if callable(given) else np.asarray(given, dtype=float)
        if home.shape != (n,):
            raise InputError(f"{home.size} values for {n} joints ({types})", names.home)
        if not np.isfinite(home).all():
            raise InputError("initial positions must be finite numbers", names.home)
        return Settled(home, "argument")
    if recording.meta:
        return Settled(np.array([m.home for m in recording.meta], dtype=float), "recording.yaml")
    if robot is not None and robot.n == n:
        return Settled(np.asarray(robot.home, dtype=float), "robot")
    if chain is not None:
        return Settled(chain.home(), "urdf")
    return Settled(np.zeros(n), "default")


def _settle_offsets(
    recording: Recording,
    stated: StatedInputs,
    robot: RobotModel | None,
    n: int,
    names: InputNames,
) -> Settled[dict[int, np.ndarray]]:
    if stated.tracked_offsets is not None:
        offsets = {int(j): np.asarray(v, dtype=float) for j, v in stated.tracked_offsets.items()}
        for j, off in offsets.items():
            if not 1 <= j <= n:
                raise InputError(
                    f"offset for joint {j}, but there are {n} joints", names.tracked_offsets
                )
            if off.shape != (3,) or not np.isfinite(off).all():
                raise InputError(
                    f"joint {j}: an offset is three finite numbers x, y, z (m)",
                    names.tracked_offsets,
                )
        return Settled(offsets, "argument")
    if recording.tracked_offsets:
        return Settled(dict(recording.tracked_offsets), "recording.yaml")
    if robot is not None and robot.n == n and robot.tracked_offsets:
        return Settled(dict(robot.tracked_offsets), "robot")
    return Settled({}, "default")


def settle_signs(
    settled: SettledInputs, fits: Sequence[AxisFit]
) -> tuple[tuple[AxisFit, ...], tuple[str, ...]]:
    """The fits with every axis sign settled (by the nominal or URDF) or refused.

    Returns:
        The fits, and the top-level warnings (guessed signs accepted).

    Raises:
        InputError: Signs nothing settles, and not accepted.
    """
    return settle_axis_signs(
        fits,
        settled.reference_axes(),
        reference_name="the nominal" if settled.nominal.value is not None else "the URDF",
        accept=settled.accept_unsigned_axes,
        names=settled.names.signs,
        sources=[j.source for j in settled.recording.joints],
    )


def fit_settled(
    settled: SettledInputs, conv: Conventions
) -> tuple[tuple[AxisFit, ...], tuple[str, ...]]:
    """The axis fits of a settled recording, every sign settled or refused
    (:func:`settle_signs`). A joint whose arc is too short for its noise is seeded from
    the nominal (else the URDF) and flagged when the conventions refine
    (:func:`identify.pipeline.fit_axes`), else refused.

    Raises:
        InputError: A fit that fails, or signs nothing settles (and not accepted).
    """
    fits = fit_axes(
        settled.recording,
        settled.joint_types.value,
        conv,
        settled.tracked_offsets.value,
        reference=settled.reference_axes(),
        nominal_names=nominal_words(settled.names),
    )
    return settle_signs(settled, fits)


def nominal_words(names: InputNames) -> str:
    """What gives a nominal, in a front door's words (a refusal that needs one says it)."""
    return f"{names.robot}, {names.nominal}, a URDF"


def identify_settled(
    settled: SettledInputs,
    conv: Conventions,
    *,
    fits: tuple[tuple[AxisFit, ...], tuple[str, ...]] | None = None,
) -> Identification:
    """The identification of settled inputs (what ``dhscope identify`` prints).

    Args:
        settled: From :func:`settle_inputs`.
        conv: The conventions.
        fits: :func:`fit_settled`'s result, when already made under ``conv.fit_key()``.
    """
    signed, warnings = fits if fits is not None else fit_settled(settled, conv)
    ident = identify(
        settled.recording,
        settled.joint_types.value,
        conv,
        home=settled.home,
        nominal=settled.nominal.value,
        tracked_offsets=settled.tracked_offsets.value,
        fits=signed,
    )
    if not warnings:
        return ident
    return replace(ident, warnings=(*warnings, *ident.warnings))


__all__ = [
    "HomeArgument",
    "InputNames",
    "InputSource",
    "NominalArgument",
    "Settled",
    "SettledInputs",
    "StatedInputs",
    "fit_settled",
    "identify_settled",
    "is_one_take",
    "nominal_words",
    "parse_joint_types",
    "parse_take_order",
    "settle_inputs",
    "settle_signs",
]

"""What the viewer identifies, loaded: from :class:`~app.viewer.state.Inputs` to a recording,
joint data, a nominal table and a URDF chain; and the ``dhscope serve SOURCE`` argument.

Everything here raises :class:`~identify.errors.InputError` (one line, naming the file)
on bad input and never touches viser: the controller loads a new source completely
before it replaces the old one, so a refused input leaves the previous one drawn.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dhscope.app.sessions import Session, load_session
from dhscope.app.viewer.state import DEMO_ROBOT, ConventionChoice, Inputs, UploadedBytes
from dhscope.app.viewer.take_source import recut_at_spans
from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.geometry.conventions import DHConvention
from dhscope.identify.geometry.fits import AxisFit
from dhscope.identify.inputs import (
    InputNames,
    SettledInputs,
    StatedInputs,
    is_one_take,
    settle_inputs,
)
from dhscope.identify.io.formats import tracker_uploads
from dhscope.identify.io.readers import (
    MAX_JOINTS,
    NOTE_REPEATS_FROM,
    decide_units,
    is_take_upload,
    leading_repeats,
    parse_points,
    read_recording,
    recording_from_uploads,
)
from dhscope.identify.io.recording import JointRecording, Recording
from dhscope.identify.io.robots import RobotModel, bundled_robot_names, load_robot
from dhscope.identify.io.segment import TakeSplit
from dhscope.identify.io.urdf import UrdfChain, load_chain
from dhscope.identify.simulate.recordings import INTERACTIVE_MAX_SAMPLES, simulate

DEFAULT_MAX_UPLOAD_BYTES = 50 * 2**20
"""Largest accepted upload (50 MiB): tracker recordings of a million samples are ~40 MB,
and viser buffers a whole upload in memory before the viewer sees it."""

DEFAULT_REVOLUTE_LIMITS = (-np.pi, np.pi)
"""Joint limits (rad) assumed for sliders when nothing gives them."""

DEFAULT_PRISMATIC_LIMITS = (-0.2, 0.2)
"""Joint limits (m) assumed for sliders of prismatic joints when nothing gives them."""

MM_TO_M = 1e-3
"""Metres in a millimetre (recordings in mm are scaled to metres)."""

URDF_SUFFIXES = (".urdf", ".xml")
"""File suffixes taken for a URDF on the command line."""

TAKE_SPAN = re.compile(r" \[[0-9.]+-[0-9.]+ s\]$")
"""The span :func:`identify.segment.split_recording` appends to each sweep's source."""

SESSION_SUFFIXES = (".yaml", ".yml")
"""File suffixes of sessions (a ``recording.yaml`` is told apart by its content)."""


@dataclass(frozen=True, eq=False)
class LoadedSource:
    """A loaded source: everything the identification needs besides the conventions."""

    inputs: Inputs
    """The inputs this was loaded from (compared by identity)."""
    label: str
    """What is loaded, in a few words (markdown-escaped)."""
    title: str
    """The label's first words, for the header: the robot or URDF, the joint count,
    simulated or measured (the Load tab gives the rest)."""
    recording: Recording
    """Points per joint (m)."""
    simulated: bool
    """The recording was simulated (no measured recordings given)."""
    joint_types: str
    """R/P per joint."""
    home: np.ndarray
    """Joint values during the recording (rad, m)."""
    tracked_offsets: dict[int, np.ndarray]
    """(1-based joint) offsets subtracted from the points (m, base frame)."""
    nominal: DHTable | None
    """Nominal table of the robot (or nominal file), when there is one."""
    robot: RobotModel | None
    """The bundled robot."""
    chain: UrdfChain | None
    """The URDF's serial chain (its model DH is the nominal when there is no robot)."""
    urdf_display: Path | UploadedBytes | None
    """The URDF to draw (file or upload), when there is one."""
    joint_names: tuple[str, ...]
    """Joint names (URDF names where known, for the model's sliders)."""
    limits: tuple[tuple[float, float], ...]
    """(lower, upper) per joint (rad, m) for the sliders."""
    settled: SettledInputs
    """The library's settle of these inputs (where each value came from); what the
    fits and the identification are made from."""
    home_given: bool = True
    """The initial positions came from somewhere (typed, recording, robot, URDF);
    False: the library's default (zeros), which the identification warns about."""
    fits_cache: dict[tuple[str, ...], tuple[tuple[AxisFit, ...], tuple[str, ...]]] = field(
        default_factory=dict
    )
    """Fits of this recording (signs settled) and their top-level warnings, by
    ``Conventions.fit_key()``: a convention change refits only when the fit key changes."""
    warnings: tuple[str, ...] = ()
    """What the user must know about the inputs (plain text), e.g. initial positions
    assumed zero because nothing gave them."""
    take: TakeSplit | None = None
    """The split of a continuous take (one tracker file cut into one sweep per joint),
    for the Take tab's timeline."""

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_types)

    @property
    def sources(self) -> tuple[str, ...]:
        """Per joint, the file (or upload) its points came from."""
        return tuple(j.source for j in self.recording.joints)


def _check_size(upload: UploadedBytes, max_bytes: int) -> None:
    if len(upload.content) > max_bytes:
        raise InputError(
            f"{len(upload.content) / 2**20:.1f} MB is over the upload limit of "
            f"{max_bytes / 2**20:.0f} MB",
            upload.name or "upload",
        )


def _load_chain(inputs: Inputs, robot: RobotModel | None, max_bytes: int) -> UrdfChain | None:
    if inputs.urdf_upload is not None:
        _check_size(inputs.urdf_upload, max_bytes)
        return load_chain(inputs.urdf_upload.content, name=inputs.urdf_upload.name or "upload")
    if inputs.urdf_path is not None:
        return load_chain(inputs.urdf_path)
    return None


def _recording(
    inputs: Inputs, robot: RobotModel | None, chain: UrdfChain | None, max_bytes: int
) -> tuple[Recording, bool]:
    if inputs.uploads:
        for upload in inputs.uploads:
            _check_size(upload, max_bytes)
        files = [(u.name, u.content) for u in inputs.uploads]
        return _uploads_in_order(files, inputs, max_bytes), False
    if inputs.embedded:
        joints = tuple(
            JointRecording(np.array(r.points, dtype=float), r.file_name, r.joint_name)
            for r in inputs.embedded
        )
        return Recording(joints, unit="m", unit_note="embedded in the session (metres)"), False
    if inputs.recording_paths:
        rec = read_recording(list(inputs.recording_paths), units=inputs.units, max_bytes=max_bytes)
        return rec, False
    model = chain if chain is not None else robot
    if model is None:
        raise InputError("nothing to identify: pick a robot, open a URDF or upload recordings")
    sim = inputs.simulation
    rec = simulate(
        model,
        samples=sim.samples,
        noise=sim.noise,
        seed=sim.seed,
        ranges=sim.ranges,
        max_samples=INTERACTIVE_MAX_SAMPLES,
    )
    return rec, True


def _uploads_in_order(files: list[tuple[str, bytes]], inputs: Inputs, max_bytes: int) -> Recording:
    """The uploads as one recording, one joint per file in the order given."""
    if (
        any(name.lower().endswith(SESSION_SUFFIXES) for name, _ in files)
        or tracker_uploads(files)
        or is_take_upload(files)
    ):
        # A recording.yaml among the uploads says itself which file is which joint; a
        # tracker export, a bag, a take beside its joint log keep their times (a
        # continuous take is split by them).
        return recording_from_uploads(
            files, units=inputs.units, max_bytes=max_bytes, marker=inputs.marker, topic=inputs.topic
        )
    if len(files) > MAX_JOINTS:
        raise InputError(f"{len(files)} files: at most {MAX_JOINTS} joints", "recordings")
    arrays = [parse_points(content, name, max_bytes=max_bytes) for name, content in files]
    unit, note = decide_units(arrays, inputs.units)
    scale = MM_TO_M if unit == "mm" else 1.0
    notes = []
    for (name, _), points in zip(files, arrays, strict=True):
        repeats = leading_repeats(points)
        if repeats >= NOTE_REPEATS_FROM:
            notes.append(f"{name}: first {repeats} samples repeat the same point")
    joints = tuple(
        JointRecording(points=points * scale, source=name, name=f"j{k}")
        for k, ((name, _), points) in enumerate(zip(files, arrays, strict=True), start=1)
    )
    return Recording(joints=joints, unit=unit, unit_note=note, notes=tuple(notes))


def natural_order(names: Sequence[str]) -> list[str]:
    """File names in joint order from the numbers in them: ``j2`` before ``j10``."""

    def key(name: str) -> tuple[object, ...]:
        parts = re.split(r"(\d+)", name.lower())
        return tuple((0, int(p)) if p.isdigit() else (1, p) for p in parts if p)

    return sorted(names, key=key)


HOME_MISSING = (
    "initial positions not given: 0 assumed for every joint. The table's theta (and d of "
    "prismatic joints) is offset by the real ones: type them under Joints (deg, mm)"
)
"""Warning when nothing gives the joint values of the recording (a silent zero would
shift every theta by the real initial position)."""


def _limits(robot: RobotModel | None, chain, joint_types: str) -> tuple[tuple[float, float], ...]:
    n = len(joint_types)
    if robot is not None and len(robot.joints) == n:
        return tuple((float(j.lower), float(j.upper)) for j in robot.joints)
    if chain is not None and chain.n == n:
        return tuple((float(lo), float(hi)) for lo, hi in chain.limits)
    return tuple(
        DEFAULT_REVOLUTE_LIMITS if t == "R" else DEFAULT_PRISMATIC_LIMITS for t in joint_types
    )


def _label(
    inputs: Inputs, rec: Recording, robot, chain, simulated: bool, *, short: bool = False
) -> str:
    """What is loaded (markdown); ``short``: without the simulation's settings or files."""
    from dhscope.identify.forms.export import escape_markdown

    if robot is not None:
        what = f"**{escape_markdown(robot.name)}**"
    elif chain is not None:
        what = f"URDF **{escape_markdown(chain.name)}**"
    else:
        what = "recordings"
    if short:
        return f"{what}, {rec.n_joints} joints, {'simulated' if simulated else 'measured'}"
    if simulated:
        sim = inputs.simulation
        how = (
            f"simulated ({sim.samples} samples/joint, noise {sim.noise * 1e3:g} mm, "
            f"seed {sim.seed}, {sim.ranges} ranges)"
        )
    else:
        # A take's sweeps are "take.csv [1.77-6.23 s]": name the file once (the Take tab
        # lists the sweeps).
        files = dict.fromkeys(TAKE_SPAN.sub("", Path(j.source).name) for j in rec.joints)
        names = ", ".join(escape_markdown(name) for name in files)
        if len(files) == 1 and rec.n_joints > 1:
            names += f" (one take, {rec.n_joints} sweeps: Continuous take)"
        how = f"measured: {names}"
    return f"{what}, {rec.n_joints} joints, {how}"


VIEWER_NAMES = InputNames(
    joint_types="joint types",
    home="initial positions",
    tracked_offsets="tracked offset",
    take_order="the take order (Load tab, Continuous take)",
    joint_log="a joint log",
    robot="robot",
    nominal="nominal",
    accept_unsigned_axes="Accept unsigned axes (Load tab, Continuous take)",
)
"""The viewer's names of the inputs, as the library's refusals say them."""


def _stated(
    inputs: Inputs, rec: Recording, robot: RobotModel | None, chain: UrdfChain | None
) -> StatedInputs:
    """What the user said in the viewer, in the library's terms (SI already)."""
    nominal = inputs.nominal_file if inputs.nominal_file is not None else inputs.nominal_robot
    # The Take tab's order waits for a take (it is typed before the upload is applied):
    # with any other recording it is kept, not refused.
    return StatedInputs(
        joint_types=inputs.joint_types,
        home=inputs.home,
        tracked_offsets=None if inputs.tracked_offsets is None else dict(inputs.tracked_offsets),
        take_order=inputs.take_order if is_one_take(rec) else None,
        robot=robot,
        nominal=nominal,
        urdf=chain,
        accept_unsigned_axes=inputs.accept_unsigned_axes,
        take_needs_types=is_take_upload([(u.name, u.content) for u in inputs.uploads]),
    )


def load_source(inputs: Inputs, *, max_bytes: int = DEFAULT_MAX_UPLOAD_BYTES) -> LoadedSource:
    """Load everything ``inputs`` names, checked; nothing is drawn.

    The joint types, initial positions, offsets, nominal and a take's split are the
    library's one settle (:func:`identify.inputs.settle_inputs`), as on the command line.

    Args:
        inputs: What to load.
        max_bytes: Largest accepted upload or recording file.

    Raises:
        InputError: Anything unusable, as one line naming the file.
    """
    robot = load_robot(inputs.robot) if inputs.robot else None
    chain = _load_chain(inputs, robot, max_bytes)
    rec, simulated = _recording(inputs, robot, chain, max_bytes)
    settled = settle_inputs(rec, _stated(inputs, rec, robot, chain), VIEWER_NAMES)
    settled = recut_at_spans(settled, inputs)  # the Take tab's edited boundaries
    rec, joint_types = settled.recording, settled.joint_types.value
    home_given = settled.initial_positions.source != "default"
    warnings: list[str] = []
    if not simulated and not home_given:
        warnings.append(HOME_MISSING)
    if inputs.urdf_upload is not None:
        display: Path | UploadedBytes | None = inputs.urdf_upload
    elif inputs.urdf_path is not None:
        display = inputs.urdf_path
    else:
        display = robot.urdf if robot is not None else None
    if chain is not None and chain.n == len(joint_types):
        names = chain.joint_names
    elif robot is not None and len(robot.joints) == len(joint_types):
        names = tuple(j.name for j in robot.joints)
    else:
        names = tuple(j.name or f"j{k}" for k, j in enumerate(rec.joints, start=1))
    return LoadedSource(
        inputs=inputs,
        label=_label(inputs, rec, robot, chain, simulated),
        title=_label(inputs, rec, robot, chain, simulated, short=True),
        recording=rec,
        simulated=simulated,
        joint_types=joint_types,
        home=settled.initial_positions.value,
        tracked_offsets=settled.tracked_offsets.value,
        nominal=settled.nominal.value,
        robot=robot,
        chain=chain,
        urdf_display=display,
        joint_names=tuple(names),
        limits=_limits(robot, chain, joint_types),
        warnings=tuple(warnings),
        home_given=home_given,
        take=settled.take,
        settled=settled,
    )


def inputs_from_session(session: Session) -> tuple[Inputs, ConventionChoice]:
    """A loaded session as viewer inputs and conventions."""
    urdf_upload = None
    if session.urdf_text is not None:
        urdf_upload = UploadedBytes(session.urdf_name or "session.urdf", session.urdf_text.encode())
    inputs = Inputs(
        robot=session.robot,
        urdf_path=session.urdf_path,
        urdf_upload=urdf_upload,
        recording_paths=session.recording_paths,
        embedded=session.recordings,
        nominal_robot=session.nominal,
        nominal_file=session.nominal_file,
        joint_types=session.joint_types,
        home=session.home,
        units=session.units,
        tracked_offsets=session.tracked_offsets,
        simulation=session.simulation,
    )
    return inputs, ConventionChoice(preset=session.preset, overrides=session.overrides)


@dataclass(frozen=True)
class StartupSource:
    """What ``dhscope serve [SOURCE]`` opens every new tab on."""

    inputs: Inputs
    """The source as viewer inputs."""
    conventions: ConventionChoice = field(default_factory=ConventionChoice)
    """The conventions it comes with (a session's; else the defaults)."""
    dh: DHConvention | None = None
    """The DH convention a session was saved in (its Standard / Modified switch); None
    for any other source (the tabs open in ``--dh``'s, standard by default)."""
    description: str = ""
    """A session's description (plain text, as written in it); empty otherwise."""


def resolve_source(source: str | None) -> StartupSource:
    """The ``dhscope serve [SOURCE]`` argument as inputs, conventions and DH convention.

    Args:
        source: A bundled robot name, a URDF, a folder or file of recordings, a saved
            session; None for the demo (the UR3, simulated).

    Raises:
        InputError: A source that is none of these.
    """
    if source is None:
        return StartupSource(Inputs(robot=DEMO_ROBOT))
    if source in bundled_robot_names():
        return StartupSource(Inputs(robot=source))
    path = Path(source)
    if not path.exists():
        names = ", ".join(bundled_robot_names())
        raise InputError(f"no such file or folder, nor a bundled robot ({names})", source)
    if path.is_file() and path.suffix.lower() in URDF_SUFFIXES:
        return StartupSource(Inputs(robot=None, urdf_path=path))
    if path.is_file() and path.suffix.lower() in SESSION_SUFFIXES and _is_session(path):
        session = load_session(path)
        inputs, conventions = inputs_from_session(session)
        return StartupSource(inputs, conventions, session.dh_convention, session.description)
    return StartupSource(Inputs(robot=None, recording_paths=(path,)))


def _is_session(path: Path) -> bool:
    """A session file says ``dhscope_session:`` (a ``recording.yaml`` does not)."""
    try:
        with path.open("rb") as f:
            head = f.read(4096)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", str(path)) from None
    return b"dhscope_session" in head


__all__ = [
    "DEFAULT_MAX_UPLOAD_BYTES",
    "HOME_MISSING",
    "VIEWER_NAMES",
    "LoadedSource",
    "StartupSource",
    "inputs_from_session",
    "load_source",
    "natural_order",
    "resolve_source",
]

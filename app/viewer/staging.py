"""Recording uploads: checked as they arrive (one file per click, or a zip of them),
staged, and identified together when the user says as what.

The joint count comes from the files: n staged files are n joints. A bundled robot's
protocol (joint types, initial positions, tracked offsets, nominal) goes with them
only when the user picks that robot among those with n joints ("7 files: iiwa7,
sawyer or none (RRRRRRR)?"); never is a robot of another joint count applied. The
stager writes only :class:`~app.viewer.state.SessionState` (under its lock): the
controller takes it from there, like any other input change.

Until they are identified, the staged files are described by what they will be
identified as (:func:`staged_joints`: joint count, types and initial positions as the
files or the picked robot declare them, unknown where nothing says yet), never by the
source still loaded: the Load tab shows that, not the loaded robot's joint fields.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from dhscope.app.viewer.sources import natural_order
from dhscope.app.viewer.state import Requests, SessionState, StagedRecordings, UploadedBytes
from dhscope.app.viewer.zip_uploads import is_zip, read_zip
from dhscope.identify.errors import InputError
from dhscope.identify.forms.export import escape_markdown
from dhscope.identify.io.formats import tracker_uploads
from dhscope.identify.io.formats.rosbag import bag_suffix
from dhscope.identify.io.readers import MAX_JOINTS, file_kind, is_recording_content, parse_points
from dhscope.identify.io.readers import is_take_upload as is_take_uploads
from dhscope.identify.io.recording_yaml import parse_recording_yaml
from dhscope.identify.io.robots import RobotModel, bundled_robot_names, load_robot

ReportError = Callable[[str, BaseException], None]
"""The controller's ``report_error(title, exc)``."""


@dataclass(frozen=True)
class UploadOutcome:
    """What became of one upload (its notification says it)."""

    upload: UploadedBytes
    """The upload (a zip, or one file)."""
    error: InputError | None
    """Why it was refused (None: staged)."""
    summary: str
    """One line for the notification (plain text)."""


UNKNOWN = "—"
"""Shown for what the staged files do not say yet (an em dash, in fields and text)."""

_YAML_SUFFIXES = (".yaml", ".yml")

READ_LATER = "read when identified"
"""Why staged joints are unknown: the files say, once read together."""

TAKE_LATER = "one take: type its joint types (R/P per joint) or pick a robot"
"""Why a staged take's joints are unknown: the robot picked says, or the types typed."""


@dataclass(frozen=True)
class StagedJoints:
    """What staged files will be identified as, before they are (SI)."""

    files: int
    """Staged files."""
    count: int | None
    """Joints (None: not known before identifying: a tracker take is split into the
    picked robot's joints, and there is none)."""
    joint_types: str | None
    """R/P per joint (None: not known yet)."""
    types_from: str
    """Who says the joint types: a robot's name, ``recording.yaml``, or ``files``
    (one revolute joint per file: nothing declares other types); "" when unknown."""
    home: tuple[float, ...] | None
    """Initial positions (rad for R, m for P) the files or the robot declare; None:
    nothing does (identified with 0 and a warning, to be typed afterwards)."""
    offsets: dict[int, np.ndarray] = field(default_factory=dict)
    """Tracked-point offsets (m) the robot or the recording.yaml declare."""
    pending: str = ""
    """Why the joints are not known yet (``count`` None), in a few words."""


@functools.cache
def _robot(name: str) -> RobotModel:
    """A bundled robot, read once (the panel asks at every redraw of the staged list)."""
    return load_robot(name)


def staged_joints(staged: StagedRecordings) -> StagedJoints | None:
    """The staged files' joints as :func:`app.viewer.sources.load_source` will take them
    (the same precedence: a recording.yaml's joints, then the picked robot's protocol,
    then one revolute joint per file); None with nothing staged.

    Nothing here raises: a file that cannot be read is left for the identification to
    refuse, and its values show as unknown meanwhile.
    """
    files = staged.files
    if not files:
        return None
    robot = _robot(staged.identify_as) if staged.identify_as else None
    take = is_take_upload(files)
    # A ROS 2 bag folder's metadata.yaml is no recording.yaml.
    yamls = [] if take else [f for f in files if f.name.lower().endswith(_YAML_SUFFIXES)]
    if len(yamls) == 1:
        try:
            spec = parse_recording_yaml(yamls[0].content.decode("utf-8-sig"), yamls[0].name)
        except (InputError, UnicodeDecodeError):
            return StagedJoints(len(files), None, None, "", None, pending=READ_LATER)
        types = "".join(m.type for m in spec.meta)
        home = tuple(float(m.home) for m in spec.meta)
        return StagedJoints(
            len(files), len(types), types, "recording.yaml", home, spec.tracked_offsets
        )
    if yamls:  # more than one: the identification says which is wrong
        return StagedJoints(len(files), None, None, "", None, pending=READ_LATER)
    if take:
        if robot is None:
            if staged.joint_types:  # typed: the take is split into that many joints
                n = len(staged.joint_types)
                return StagedJoints(len(files), n, staged.joint_types, "typed", None)
            return StagedJoints(len(files), None, None, "", None, pending=TAKE_LATER)
        n = robot.n  # the take is split into the robot's joints
    else:
        n = len(files)
    if robot is not None and robot.n == n:
        home = tuple(float(v) for v in robot.home)
        return StagedJoints(
            len(files), n, robot.joint_types, robot.name, home, robot.tracked_offsets
        )
    return StagedJoints(len(files), n, "R" * n, "files", None)


def staged_joints_markdown(joints: StagedJoints) -> str:
    """One line: what the staged files will be identified as (markdown, our own text)."""
    if joints.count is None or joints.joint_types is None:
        unknown = f"joints {UNKNOWN}, types {UNKNOWN}, initial positions {UNKNOWN}"
        return f"Not identified yet: {unknown} ({joints.pending or READ_LATER})."
    head = f"Not identified yet: **{joints.count} joint{'s' if joints.count != 1 else ''}**"
    types = f"types `{joints.joint_types}`"
    if joints.types_from == "files":
        return (
            f"{head}, {types} (one revolute joint per file), "
            f"initial positions {UNKNOWN} (type them once identified)."
        )
    if joints.types_from == "typed":
        return (
            f"{head}, {types} (typed: the take is split into them), "
            f"initial positions {UNKNOWN} (type them once identified)."
        )
    source = (
        "the recording.yaml"
        if joints.types_from == "recording.yaml"
        else f"{joints.types_from}'s protocol"
    )
    return f"{head}, {types} and initial positions from {source}."


@functools.cache
def robots_with_joints(n: int) -> tuple[str, ...]:
    """Bundled robots with ``n`` joints: the ones whose protocol may go with n files."""
    return tuple(name for name in bundled_robot_names() if load_robot(name).dh.n == n)


def is_take_upload(files: Sequence[UploadedBytes]) -> bool:
    """One continuous take (a tracker export, a ROS bag, a take and its joint log:
    :func:`identify.readers.is_take_upload`), which a robot of any joint count splits
    (:mod:`app.viewer.take_source`)."""
    return is_take_uploads([(f.name, f.content) for f in files])


def robots_for(files: Sequence[UploadedBytes]) -> tuple[str, ...]:
    """Robots whose protocol may go with the staged files: those with one joint per
    file, or every bundled robot for one tracker take (it is split into their joints)."""
    if is_take_upload(files):
        return tuple(bundled_robot_names())
    return robots_with_joints(len(files))


def staged_waiting(state: SessionState) -> bool:
    """Whether files are staged and not identified yet (call under the lock): what is
    typed for them (marker, topic) waits with them."""
    staged = state.staged
    return bool(staged.files) and {id(f) for f in staged.files} != {
        id(f) for f in state.inputs.uploads
    }


def types_typed_for_staged(state: SessionState) -> bool:
    """Whether typed joint types are for the staged files (call under the lock): one
    take staged as none, not identified yet, which no robot splits; else they are the
    loaded source's."""
    staged = state.staged
    if not staged.files or staged.identify_as is not None:
        return False
    if {id(f) for f in staged.files} == {id(f) for f in state.inputs.uploads}:
        return False  # identified: the fields are the loaded source's
    return is_take_upload(staged.files)


def staged_question(staged: StagedRecordings) -> str:
    """What the panel asks about the staged files: ``7 files: iiwa7, sawyer or none
    (RRRRRRR)?`` (markdown, escaped)."""
    n = len(staged.files)
    if n == 0:
        return "_No files uploaded._"
    names = ", ".join(escape_markdown(f.name) for f in staged.files)
    head = f"**{n} file{'s' if n != 1 else ''}**: {names}."
    if n > MAX_JOINTS:
        return f"{head}\n\n⚠ At most {MAX_JOINTS} joints: clear and upload fewer."
    alone = staged_joints(replace(staged, identify_as=None))  # what "none" gives
    none_types = alone.joint_types if alone is not None and alone.joint_types else UNKNOWN
    robots = [*robots_for(staged.files), f"none ({none_types})"]
    options = ", ".join(robots[:-1]) + (" or " if len(robots) > 1 else "") + robots[-1]
    return f"{head} Identify as {options}?"


class UploadStager:
    """Stages the recording uploads of one tab.

    Args:
        state: The tab's state.
        report_error: Notifies the tab of a refused upload or joint order.
        max_bytes: Largest accepted upload.
    """

    def __init__(self, state: SessionState, report_error: ReportError, max_bytes: int) -> None:
        self._state = state
        self._report = report_error
        self.max_bytes = max_bytes
        """Largest accepted upload (bytes)."""
        self._shown: tuple[tuple[int, ...], str | None, str | None] = ((), None, None)
        """The staged files (ids), robot pick and typed joint types last reported: the
        panel describes the staged joints by them, so a new pick is a change to show."""

    def stage(self, requests: Requests) -> tuple[bool, list[UploadOutcome]]:
        """Check and stage the uploads of ``requests``; identify the staged files when
        asked to (or again when the joint order of identified files is edited).

        Returns:
            Whether the staged list changed (the panel shows it), and per upload what
            became of it.
        """
        outcomes = [self._take(upload) for upload in requests.recording_uploads]
        with self._state.lock:
            if requests.clear_staged:
                self._state.staged = StagedRecordings()
            staged = self._state.staged
            files, order = list(staged.files), staged.order
            inputs = self._state.inputs
            in_use = inputs.uploads
            self._default_robot(staged, inputs.robot)
            identify_as = staged.identify_as
            typed = staged.joint_types
        shown = (tuple(id(f) for f in files), identify_as, typed)
        changed = bool(requests.recording_uploads or requests.clear_staged) or shown != self._shown
        self._shown = shown
        if not files:
            return changed, outcomes
        identified = {id(f) for f in files} == {id(f) for f in in_use}
        reorder = identified and [f.name for f in in_use] != list(order)
        if not (requests.apply_staged or reorder):
            return changed, outcomes
        try:
            ordered = tuple(self.ordered(files, order))
            if len(ordered) > MAX_JOINTS:
                raise InputError(f"{len(ordered)} files: at most {MAX_JOINTS} joints", "uploads")
        except InputError as exc:
            self._report("Uploads not identified", exc)
            with self._state.lock:  # the field goes back to the order from the names
                self._state.staged.order = tuple(natural_order([f.name for f in files]))
            return True, outcomes
        with self._state.lock:
            current = self._state.inputs
            if reorder:
                self._state.inputs = replace(current, uploads=ordered)
            else:
                fresh = current.with_robot(identify_as)
                typed = staged.joint_types if identify_as is None else None
                self._state.inputs = replace(
                    fresh,
                    uploads=ordered,
                    recording_paths=(),
                    embedded=(),
                    joint_types=typed or fresh.joint_types,
                    marker=staged.marker,
                    topic=staged.topic,
                )
        return True, outcomes

    def _default_robot(self, staged: StagedRecordings, robot: str | None) -> None:
        """Keep the user's pick (a robot or none) if it fits the file count; else the
        loaded robot if it fits; else none (call under the lock)."""
        fits = robots_for(staged.files) if staged.files else ()
        if staged.identify_as in fits or (staged.picked and staged.identify_as is None):
            return
        staged.identify_as = robot if robot in fits else None
        staged.picked = False  # the pick no longer fits: the default again

    def _take(self, upload: UploadedBytes) -> UploadOutcome:
        """Check one upload and stage it (a zip replaces the staged files)."""
        try:
            if is_zip(upload):
                contents = read_zip(upload, self.max_bytes)
                # README.txt, notes.csv: named like recordings, and none by content.
                members = [
                    f
                    for f in contents.files
                    if is_recording_content(f.name, f.content, max_bytes=self.max_bytes)
                ]
                not_recordings = (
                    *contents.ignored,
                    *(f.name for f in contents.files if f not in members),
                )
                if not members:
                    raise InputError(
                        "no recordings in the zip; skipped " + ", ".join(not_recordings),
                        upload.name or "upload.zip",
                    )
                contents = replace(contents, files=tuple(members), ignored=not_recordings)
                if len(contents.files) > MAX_JOINTS:
                    raise InputError(
                        f"{len(contents.files)} recordings: at most {MAX_JOINTS} joints",
                        upload.name or "upload.zip",
                    )
                for member in contents.files:
                    self.check(member, within=upload.name)
                with self._state.lock:
                    self._state.staged = StagedRecordings(
                        files=list(contents.files),
                        order=tuple(natural_order([f.name for f in contents.files])),
                        ignored=contents.ignored,
                    )
                skipped = f"; skipped {', '.join(contents.ignored)}" if contents.ignored else ""
                summary = f"{len(contents.files)} recordings staged{skipped}"
                return UploadOutcome(upload, None, summary)
            self.check(upload)
        except InputError as exc:
            return UploadOutcome(upload, exc, str(exc))
        with self._state.lock:
            staged = self._state.staged
            staged.files = [f for f in staged.files if f.name != upload.name] + [upload]
            staged.order = tuple(natural_order([f.name for f in staged.files]))
            count = len(staged.files)
        return UploadOutcome(upload, None, f"staged: {count} file{'s' if count != 1 else ''}")

    def check(self, upload: UploadedBytes, within: str = "") -> None:
        """Refuse an upload that is too large or not a recording.

        Raises:
            InputError: Naming the file (``zip/member``) and the problem.
        """
        where = f"{within}/{upload.name}" if within else upload.name or "upload"
        if len(upload.content) > self.max_bytes:
            raise InputError(
                f"{len(upload.content) / 2**20:.1f} MB is over the upload limit of "
                f"{self.max_bytes / 2**20:.0f} MB",
                where,
            )
        if upload.name.lower().endswith((".yaml", ".yml")):
            return  # a recording.yaml (or a bag's metadata.yaml): checked with its files
        if tracker_uploads([(upload.name, upload.content)]):
            return  # a tracker export: read (and a take split) when identified
        if bag_suffix(upload.content[:16]) is not None:
            return  # a ROS bag: read (and split by its joint states) when identified
        try:
            parse_points(upload.content, where, max_bytes=self.max_bytes)
        except InputError:
            if file_kind(upload.name, upload.content, max_bytes=self.max_bytes) == "log":
                return  # a joint log, to split the take uploaded beside it
            raise

    @staticmethod
    def ordered(files: list[UploadedBytes], order: Sequence[str]) -> list[UploadedBytes]:
        """The files in ``order``.

        Raises:
            InputError: ``order`` does not name every file exactly once.
        """
        by_name = {f.name: f for f in files}
        if sorted(order) != sorted(by_name):
            missing = sorted(set(by_name) - set(order))
            unknown = sorted(set(order) - set(by_name))
            problem = "joint order must list every uploaded file once"
            if missing:
                problem += f"; missing {', '.join(missing)}"
            if unknown:
                problem += f"; not uploaded: {', '.join(unknown)}"
            raise InputError(problem, "joint order")
        return [by_name[name] for name in order]


__all__ = [
    "UNKNOWN",
    "StagedJoints",
    "UploadOutcome",
    "UploadStager",
    "is_take_upload",
    "robots_for",
    "robots_with_joints",
    "staged_joints",
    "staged_joints_markdown",
    "staged_question",
    "staged_waiting",
    "types_typed_for_staged",
]

"""A continuous take loaded in the viewer: cut into one sweep per joint, as the CLI does.

One tracker file with sample times and a robot (or URDF, or typed joint types) of n
joints is split by its motion (:func:`identify.segment.split_recording`, the CLI's
path), or at the boundaries edited on the Take tab's timeline
(:attr:`~app.viewer.state.Inputs.take_spans`, :func:`identify.segment.split_at`).
A take that does not split into n raises the library's one-line
:class:`~identify.errors.RecordingError`: the controller notifies it and keeps what
was loaded before.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from dhscope.identify.errors import RecordingError
from dhscope.identify.readers import is_take_upload
from dhscope.identify.recording import Recording
from dhscope.identify.robots import RobotModel
from dhscope.identify.segment import TakeSplit, is_take, split_at, split_recording

if TYPE_CHECKING:
    from dhscope.app.viewer.state import Inputs
    from dhscope.identify.urdf import UrdfChain


def expected_joint_types(
    inputs: Inputs, robot: RobotModel | None, chain: UrdfChain | None
) -> str | None:
    """The joint types a take is split into: typed, else the robot's, else the URDF's."""
    if inputs.joint_types:
        return inputs.joint_types
    if robot is not None:
        return robot.joint_types
    if chain is not None:
        return chain.joint_types
    return None


def split_loaded(
    recording: Recording,
    inputs: Inputs,
    robot: RobotModel | None,
    chain: UrdfChain | None,
) -> tuple[Recording, TakeSplit | None]:
    """The recording cut into sweeps when it is one continuous take, else unchanged.

    Raises:
        RecordingError: The take does not split into the robot's joints, or an edited
            span holds too few samples (one line, naming the file).
    """
    types = expected_joint_types(inputs, robot, chain)
    if types is None and recording.joint_log is not None and recording.n_joints == 1:
        types = "R" * recording.joint_log.values.shape[1]  # as the CLI: one R per column
    uploaded_take = is_take_upload([(u.name, u.content) for u in inputs.uploads])
    if types is None and uploaded_take and recording.n_joints == 1:
        # Else the whole take would be fitted as one joint, and refused for another reason.
        raise RecordingError(
            "one take: type its joint types (R/P per joint) or pick a robot, to split it",
            recording.joints[0].source,
        )
    if types is None or recording.meta or not is_take(recording, types):
        return recording, None
    if chain is not None and chain.n == len(types):
        names: tuple[str, ...] | None = chain.joint_names
    elif robot is not None and robot.n == len(types):
        names = robot.joint_names
    else:
        names = None
    cut, split = split_recording(recording, types, joint_names=names)
    spans = inputs.take_spans
    if spans is None:
        return cut, split
    if len(spans) != len(types):
        raise RecordingError(
            f"{len(spans)} edited sweeps for {len(types)} joints", recording.joints[0].source
        )
    return split_at(recording, split, list(spans))


__all__ = ["expected_joint_types", "split_loaded"]

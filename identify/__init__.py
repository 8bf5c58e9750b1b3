"""dhscope's identification library: standard DH parameters from joint recordings.

The viewer (``app``) builds on it, never the reverse. Its modules, in the order the data
flows, are listed once: in the README's "Layout" section.

Names are imported on first use (PEP 562): ``import dhscope.identify.errors`` (the CLI's
start, ``dhscope --help``) must not pay for numpy and scipy.optimize (0.5 s).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS: dict[str, str] = {
    "identify_recording": "api",
    "PAPER": "conventions",
    "PRESETS": "conventions",
    "RECOMMENDED": "conventions",
    "Conventions": "conventions",
    "resolve_conventions": "conventions",
    "DHRow": "dh",
    "DHTable": "dh",
    "GeometryError": "errors",
    "InputError": "errors",
    "RecordingError": "errors",
    "UrdfError": "errors",
    "AxisFit": "fits",
    "JointAxis": "fits",
    "fit_circle": "fits",
    "fit_joint": "joint_fit",
    "fit_line": "fits",
    "KinematicForms": "forms",
    "kinematic_forms": "forms",
    "FrameStep": "frames",
    "build_frames": "frames",
    "HayatiChain": "hayati",
    "HayatiRow": "hayati",
    "hayati_end_pose": "hayati",
    "end_pose": "kinematics",
    "frame_poses": "kinematics",
    "LineKind": "lines",
    "LineRelation": "lines",
    "PluckerLine": "lines",
    "relate": "lines",
    "DHConvention": "modified",
    "ModifiedRow": "modified",
    "ModifiedTable": "modified",
    "modified_end_pose": "modified",
    "modified_to_standard": "modified",
    "standard_to_modified": "modified",
    "Identification": "identification",
    "NominalComparison": "identification",
    "fit_axes": "pipeline",
    "identify": "pipeline",
    "identify_axes": "pipeline",
    "PoeModel": "poe",
    "poe_end_pose": "poe",
    "poe_from_table": "poe",
    "JointMeta": "recording",
    "JointRecording": "recording",
    "Recording": "recording",
    "TakeSplit": "segment",
    "Timeline": "segment",
    "split_recording": "segment",
    "split_take": "segment",
    "take_timeline": "segment",
}
"""Public name -> the submodule of :mod:`dhscope.identify` that defines it."""

if TYPE_CHECKING:
    from dhscope.identify.api import identify_recording
    from dhscope.identify.conventions import (
        PAPER,
        PRESETS,
        RECOMMENDED,
        Conventions,
        resolve_conventions,
    )
    from dhscope.identify.dh import DHRow, DHTable
    from dhscope.identify.errors import GeometryError, InputError, RecordingError, UrdfError
    from dhscope.identify.fits import AxisFit, JointAxis, fit_circle, fit_line
    from dhscope.identify.forms import KinematicForms, kinematic_forms
    from dhscope.identify.frames import FrameStep, build_frames
    from dhscope.identify.hayati import HayatiChain, HayatiRow, hayati_end_pose
    from dhscope.identify.identification import Identification, NominalComparison
    from dhscope.identify.joint_fit import fit_joint
    from dhscope.identify.kinematics import end_pose, frame_poses
    from dhscope.identify.lines import LineKind, LineRelation, PluckerLine, relate
    from dhscope.identify.modified import (
        DHConvention,
        ModifiedRow,
        ModifiedTable,
        modified_end_pose,
        modified_to_standard,
        standard_to_modified,
    )
    from dhscope.identify.pipeline import fit_axes, identify, identify_axes
    from dhscope.identify.poe import PoeModel, poe_end_pose, poe_from_table
    from dhscope.identify.recording import JointMeta, JointRecording, Recording
    from dhscope.identify.segment import (
        TakeSplit,
        Timeline,
        split_recording,
        split_take,
        take_timeline,
    )


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        # AttributeError (not KeyError) lets ``from dhscope.identify import urdf`` fall
        # back to importing the submodule.
        raise AttributeError(f"module 'dhscope.identify' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"dhscope.identify.{module}"), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "PAPER",
    "PRESETS",
    "RECOMMENDED",
    "AxisFit",
    "Conventions",
    "DHConvention",
    "DHRow",
    "DHTable",
    "FrameStep",
    "GeometryError",
    "HayatiChain",
    "HayatiRow",
    "Identification",
    "InputError",
    "JointAxis",
    "JointMeta",
    "JointRecording",
    "KinematicForms",
    "LineKind",
    "LineRelation",
    "ModifiedRow",
    "ModifiedTable",
    "NominalComparison",
    "PluckerLine",
    "PoeModel",
    "Recording",
    "RecordingError",
    "TakeSplit",
    "Timeline",
    "UrdfError",
    "build_frames",
    "end_pose",
    "fit_axes",
    "fit_circle",
    "fit_joint",
    "fit_line",
    "frame_poses",
    "hayati_end_pose",
    "identify",
    "identify_axes",
    "identify_recording",
    "kinematic_forms",
    "modified_end_pose",
    "modified_to_standard",
    "poe_end_pose",
    "poe_from_table",
    "relate",
    "resolve_conventions",
    "split_recording",
    "split_take",
    "standard_to_modified",
    "take_timeline",
]

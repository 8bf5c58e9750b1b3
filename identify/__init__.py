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
    "identify_recording": "dhscope.identify.api",
    "PAPER": "dhscope.identify.geometry.conventions",
    "PRESETS": "dhscope.identify.geometry.conventions",
    "RECOMMENDED": "dhscope.identify.geometry.conventions",
    "Conventions": "dhscope.identify.geometry.conventions",
    "resolve_conventions": "dhscope.identify.geometry.conventions",
    "DHRow": "dhscope.identify.forms.dh",
    "DHTable": "dhscope.identify.forms.dh",
    "GeometryError": "dhscope.identify.errors",
    "InputError": "dhscope.identify.errors",
    "RecordingError": "dhscope.identify.errors",
    "UrdfError": "dhscope.identify.errors",
    "AxisFit": "dhscope.identify.geometry.fits",
    "JointAxis": "dhscope.identify.geometry.fits",
    "fit_circle": "dhscope.identify.geometry.fits",
    "fit_joint": "dhscope.identify.geometry.joint_fit",
    "fit_line": "dhscope.identify.geometry.fits",
    "KinematicForms": "dhscope.identify.forms.all_forms",
    "kinematic_forms": "dhscope.identify.forms.all_forms",
    "FrameStep": "dhscope.identify.geometry.frames",
    "build_frames": "dhscope.identify.geometry.frames",
    "HayatiChain": "dhscope.identify.forms.hayati",
    "HayatiRow": "dhscope.identify.forms.hayati",
    "hayati_end_pose": "dhscope.identify.forms.hayati",
    "end_pose": "dhscope.identify.forms.kinematics",
    "frame_poses": "dhscope.identify.forms.kinematics",
    "LineKind": "dhscope.identify.geometry.lines",
    "LineRelation": "dhscope.identify.geometry.lines",
    "PluckerLine": "dhscope.identify.geometry.lines",
    "relate": "dhscope.identify.geometry.lines",
    "DHConvention": "dhscope.identify.forms.modified",
    "ModifiedRow": "dhscope.identify.forms.modified",
    "ModifiedTable": "dhscope.identify.forms.modified",
    "modified_end_pose": "dhscope.identify.forms.modified",
    "modified_to_standard": "dhscope.identify.forms.modified",
    "standard_to_modified": "dhscope.identify.forms.modified",
    "Identification": "dhscope.identify.identification",
    "NominalComparison": "dhscope.identify.identification",
    "fit_axes": "dhscope.identify.pipeline",
    "identify": "dhscope.identify.pipeline",
    "identify_axes": "dhscope.identify.pipeline",
    "PoeModel": "dhscope.identify.forms.poe",
    "poe_end_pose": "dhscope.identify.forms.poe",
    "poe_from_table": "dhscope.identify.forms.poe",
    "JointMeta": "dhscope.identify.io.recording",
    "JointRecording": "dhscope.identify.io.recording",
    "Recording": "dhscope.identify.io.recording",
    "TakeSplit": "dhscope.identify.io.segment",
    "Timeline": "dhscope.identify.io.segment",
    "split_recording": "dhscope.identify.io.segment",
    "split_take": "dhscope.identify.io.segment",
    "take_timeline": "dhscope.identify.io.segment",
}
"""Public name -> the submodule of :mod:`dhscope.identify` that defines it."""

if TYPE_CHECKING:
    from dhscope.identify.api import identify_recording
    from dhscope.identify.errors import GeometryError, InputError, RecordingError, UrdfError
    from dhscope.identify.forms.all_forms import KinematicForms, kinematic_forms
    from dhscope.identify.forms.dh import DHRow, DHTable
    from dhscope.identify.forms.hayati import HayatiChain, HayatiRow, hayati_end_pose
    from dhscope.identify.forms.kinematics import end_pose, frame_poses
    from dhscope.identify.forms.modified import (
        DHConvention,
        ModifiedRow,
        ModifiedTable,
        modified_end_pose,
        modified_to_standard,
        standard_to_modified,
    )
    from dhscope.identify.forms.poe import PoeModel, poe_end_pose, poe_from_table
    from dhscope.identify.geometry.conventions import (
        PAPER,
        PRESETS,
        RECOMMENDED,
        Conventions,
        resolve_conventions,
    )
    from dhscope.identify.geometry.fits import AxisFit, JointAxis, fit_circle, fit_line
    from dhscope.identify.geometry.frames import FrameStep, build_frames
    from dhscope.identify.geometry.joint_fit import fit_joint
    from dhscope.identify.geometry.lines import LineKind, LineRelation, PluckerLine, relate
    from dhscope.identify.identification import Identification, NominalComparison
    from dhscope.identify.io.recording import JointMeta, JointRecording, Recording
    from dhscope.identify.io.segment import (
        TakeSplit,
        Timeline,
        split_recording,
        split_take,
        take_timeline,
    )
    from dhscope.identify.pipeline import fit_axes, identify, identify_axes


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        # AttributeError (not KeyError) lets ``from dhscope.identify import urdf`` fall
        # back to importing the submodule.
        raise AttributeError(f"module 'dhscope.identify' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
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

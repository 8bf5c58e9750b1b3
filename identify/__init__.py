"""dhscope's identification library: standard DH parameters from joint recordings.

Pure numpy/scipy; the viewer (``app``) builds on it, never the reverse.

Modules, in the order the data flows:
  recording / readers   files and uploads to points per joint (metres)
  fits                  points to joint axes (circle or line fits, paper II)
  lines                 Plücker lines, dual-number classification of axis pairs
  conventions           every free choice, defined once (presets paper, recommended)
  frames                axes to DH frames, with the alternatives not taken
  dh                    frames to the DH table (eq. 28-31), home compensation
  kinematics            forward kinematics of a DH table
  pipeline              all of the above, end to end, plus warnings and nominal comparison
  api                   identify_recording: one call from files (or a Recording) to that
  robots / urdf / simulate / export   bundled robots, URDF chains, simulated recordings, formats

Names are imported on first use (PEP 562): ``import dhscope.identify.errors`` (the CLI's
start, ``dhscope --help``) must not pay for numpy and scipy.optimize (0.5 s).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS: dict[str, str] = {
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
    "fit_joint": "fits",
    "fit_line": "fits",
    "FrameStep": "frames",
    "build_frames": "frames",
    "end_pose": "kinematics",
    "frame_poses": "kinematics",
    "LineKind": "lines",
    "LineRelation": "lines",
    "PluckerLine": "lines",
    "relate": "lines",
    "Identification": "pipeline",
    "NominalComparison": "pipeline",
    "fit_axes": "pipeline",
    "identify": "pipeline",
    "identify_axes": "pipeline",
    "identify_recording": "api",
    "JointMeta": "recording",
    "JointRecording": "recording",
    "Recording": "recording",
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
    from dhscope.identify.fits import AxisFit, JointAxis, fit_circle, fit_joint, fit_line
    from dhscope.identify.frames import FrameStep, build_frames
    from dhscope.identify.kinematics import end_pose, frame_poses
    from dhscope.identify.lines import LineKind, LineRelation, PluckerLine, relate
    from dhscope.identify.pipeline import (
        Identification,
        NominalComparison,
        fit_axes,
        identify,
        identify_axes,
    )
    from dhscope.identify.recording import JointMeta, JointRecording, Recording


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
    "DHRow",
    "DHTable",
    "FrameStep",
    "GeometryError",
    "Identification",
    "InputError",
    "JointAxis",
    "JointMeta",
    "JointRecording",
    "LineKind",
    "LineRelation",
    "NominalComparison",
    "PluckerLine",
    "Recording",
    "RecordingError",
    "UrdfError",
    "build_frames",
    "end_pose",
    "fit_axes",
    "fit_circle",
    "fit_joint",
    "fit_line",
    "frame_poses",
    "identify",
    "identify_axes",
    "identify_recording",
    "relate",
    "resolve_conventions",
]

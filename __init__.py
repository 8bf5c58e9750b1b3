"""dhscope: standard Denavit-Hartenberg parameters from end-effector recordings.

The checkout's root is this package (see ``pyproject.toml``): ``identify/`` installs as
:mod:`dhscope.identify` (the library, numpy/scipy only), ``app/`` as :mod:`dhscope.app`
(the command line and the viser viewer), ``assets/`` and ``sessions/`` as data.

The names below are the public API; :func:`identify_recording` is the one call from
recordings to an :class:`Identification` (README, "Python API"). They are imported on
first use, so that ``import dhscope`` (and ``dhscope --help``) costs nothing until
something is asked for.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.2.0"

_EXPORTS: dict[str, str] = {
    "Conventions": "dhscope.identify.geometry.conventions",
    "PAPER": "dhscope.identify.geometry.conventions",
    "RECOMMENDED": "dhscope.identify.geometry.conventions",
    "resolve_conventions": "dhscope.identify.geometry.conventions",
    "DHRow": "dhscope.identify.forms.dh",
    "DHTable": "dhscope.identify.forms.dh",
    "InputError": "dhscope.identify.errors",
    "Identification": "dhscope.identify.identification",
    "identify": "dhscope.identify.pipeline",
    "identify_axes": "dhscope.identify.pipeline",
    "identify_recording": "dhscope.identify.api",
    "format_text": "dhscope.identify.report",
    "to_document": "dhscope.identify.report",
    "simulate": "dhscope.identify.simulate.recordings",
    "read_recording": "dhscope.identify.io.readers",
    "Recording": "dhscope.identify.io.recording",
    "load_robot": "dhscope.identify.io.robots",
    "load_chain": "dhscope.identify.io.urdf",
    "frame_poses": "dhscope.identify.forms.kinematics",
    "end_pose": "dhscope.identify.forms.kinematics",
}
"""Public name -> the module that defines it."""

__all__ = [
    "PAPER",
    "RECOMMENDED",
    "Conventions",
    "DHRow",
    "DHTable",
    "Identification",
    "InputError",
    "Recording",
    "__version__",
    "end_pose",
    "format_text",
    "frame_poses",
    "identify",
    "identify_axes",
    "identify_recording",
    "load_chain",
    "load_robot",
    "read_recording",
    "resolve_conventions",
    "simulate",
    "to_document",
]

if TYPE_CHECKING:
    from dhscope.identify.api import identify_recording
    from dhscope.identify.errors import InputError
    from dhscope.identify.forms.dh import DHRow, DHTable
    from dhscope.identify.forms.kinematics import end_pose, frame_poses
    from dhscope.identify.geometry.conventions import (
        PAPER,
        RECOMMENDED,
        Conventions,
        resolve_conventions,
    )
    from dhscope.identify.identification import Identification
    from dhscope.identify.io.readers import read_recording
    from dhscope.identify.io.recording import Recording
    from dhscope.identify.io.robots import load_robot
    from dhscope.identify.io.urdf import load_chain
    from dhscope.identify.pipeline import identify, identify_axes
    from dhscope.identify.report import format_text, to_document
    from dhscope.identify.simulate.recordings import simulate


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'dhscope' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return __all__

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
    "Conventions": "dhscope.identify.conventions",
    "PAPER": "dhscope.identify.conventions",
    "RECOMMENDED": "dhscope.identify.conventions",
    "resolve_conventions": "dhscope.identify.conventions",
    "DHRow": "dhscope.identify.dh",
    "DHTable": "dhscope.identify.dh",
    "InputError": "dhscope.identify.errors",
    "Identification": "dhscope.identify.identification",
    "identify": "dhscope.identify.pipeline",
    "identify_axes": "dhscope.identify.pipeline",
    "identify_recording": "dhscope.identify.api",
    "format_text": "dhscope.identify.report",
    "to_document": "dhscope.identify.report",
    "simulate": "dhscope.identify.simulate",
    "read_recording": "dhscope.identify.readers",
    "Recording": "dhscope.identify.recording",
    "load_robot": "dhscope.identify.robots",
    "load_chain": "dhscope.identify.urdf",
    "frame_poses": "dhscope.identify.kinematics",
    "end_pose": "dhscope.identify.kinematics",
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
    from dhscope.identify.conventions import PAPER, RECOMMENDED, Conventions, resolve_conventions
    from dhscope.identify.dh import DHRow, DHTable
    from dhscope.identify.errors import InputError
    from dhscope.identify.identification import Identification
    from dhscope.identify.kinematics import end_pose, frame_poses
    from dhscope.identify.pipeline import identify, identify_axes
    from dhscope.identify.readers import read_recording
    from dhscope.identify.recording import Recording
    from dhscope.identify.report import format_text, to_document
    from dhscope.identify.robots import load_robot
    from dhscope.identify.simulate import simulate
    from dhscope.identify.urdf import load_chain


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'dhscope' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return __all__

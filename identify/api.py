"""One call from a recording to its identification: :func:`identify_recording`.

The library's front door (re-exported as ``dhscope.identify_recording``). It takes what
``dhscope identify`` takes, and settles it by the same rule (:func:`identify.inputs.settle_inputs`:
the argument, else the recording's ``recording.yaml``, else the robot, else the default),
so the same input gives the same table and the same refusal, in the same words with
this function's argument names. SI units throughout (m, rad), as the library.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.geometry.conventions import Conventions, Preset, resolve_conventions
from dhscope.identify.identification import Identification
from dhscope.identify.inputs import InputNames, StatedInputs, identify_settled, settle_inputs
from dhscope.identify.io.readers import UnitsOption, read_recording
from dhscope.identify.io.recording import Recording

SourceArg = str | Path | Sequence[str | Path] | Recording
"""A folder, a ``recording.yaml``, point files in joint order (or one continuous take),
or a :class:`Recording`."""

API_NAMES = InputNames(
    joint_types="joint_types",
    home="home",
    tracked_offsets="tracked_offsets",
    take_order="take_order",
    joint_log="joint_log",
    robot="robot",
    nominal="nominal",
    accept_unsigned_axes="accept_unsigned_axes=True",
)
"""This function's argument names, as its refusals say them."""


def identify_recording(
    source: SourceArg,
    joint_types: str | None = None,
    *,
    robot: str | Path | None = None,
    home: Sequence[float] | np.ndarray | None = None,
    conventions: Conventions | Preset = "recommended",
    nominal: DHTable | str | Path | None = None,
    tracked_offsets: Mapping[int, Sequence[float] | np.ndarray] | None = None,
    units: UnitsOption = "auto",
    marker: str | None = None,
    topic: str | None = None,
    take_order: Sequence[int] | None = None,
    joint_log: str | Path | None = None,
    accept_unsigned_axes: bool = False,
) -> Identification:
    """Identify the DH table of a recording, as ``dhscope identify`` does.

    Args:
        source: A folder of recordings (``j1.csv..jN.csv``), a ``recording.yaml``, point
            files in joint order, one continuous take (a tracker file with times: it is
            cut into one sweep per joint), or a :class:`Recording` already in memory.
        joint_types: ``R``/``P`` per joint (default: the recording's, the robot's, all R).
        robot: A bundled robot name or robot YAML: joint types, initial positions,
            tracked offsets and the nominal table where not given here.
        home: Joint values during the recording (rad for R, m for P); default: the
            recording's, the robot's, else zeros (with a warning).
        conventions: A preset name (``"recommended"``, ``"paper"``), resolved with the
            nominal in mind as the CLI does, or :class:`Conventions` used as they are.
        nominal: The nominal table to follow and compare with (a :class:`DHTable`, or a
            bundled robot name or robot YAML); default: the robot's.
        tracked_offsets: Per joint (1-based), the offset (m, base frame) of the tracked
            point to subtract from that joint's points.
        units: Unit of the point files: ``auto`` (decided from the magnitudes), m, mm.
        marker: Tracker files: the marker or rigid body tracked (when several move);
            a ROS bag's ``/tf``: the child frame tracked.
        topic: A ROS bag: its pose topic (default: the bag's only pose-like topic).
        take_order: A continuous take: the joint (1-based) each sweep belongs to, in
            time order, e.g. ``(6, 5, 4, 3, 2, 1)``; default: sweep k is joint k.
        joint_log: A continuous take: time-stamped joint values (UR RTDE, ROS
            ``joint_states`` CSV) that split it and sign its axes.
        accept_unsigned_axes: Keep the guessed sign of axes that nothing settles (an
            out-and-back take without a joint log or nominal); the result then warns.

    Returns:
        The identification: ``table`` (the DH table), ``frames``, ``axes``, ``fits``,
        ``warnings``, ``comparison`` (with a nominal).

    Raises:
        InputError: Bad input, said in one line naming the source and the problem.
    """
    if isinstance(source, Recording):
        recording = source
    else:
        sources = [source] if isinstance(source, str | Path) else list(source)
        recording = read_recording(sources, units=units, marker=marker, topic=topic)
    stated = StatedInputs(
        joint_types=joint_types,
        home=home,
        tracked_offsets=tracked_offsets,
        take_order=take_order,
        joint_log=joint_log,
        robot=robot,
        nominal=nominal,
        accept_unsigned_axes=accept_unsigned_axes,
    )
    settled = settle_inputs(recording, stated, API_NAMES)
    if isinstance(conventions, Conventions):
        conv = conventions
    else:
        try:
            conv = resolve_conventions(conventions, has_nominal=settled.nominal.value is not None)
        except ValueError as exc:
            raise InputError(str(exc), "conventions") from None
    return identify_settled(settled, conv)


__all__ = ["API_NAMES", "SourceArg", "identify_recording"]

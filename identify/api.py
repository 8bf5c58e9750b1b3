"""One call from a recording to its identification: :func:`identify_recording`.

The library's front door (re-exported as ``dhscope.identify_recording``). It settles
what the command line settles from its flags, in the same order: joint types, the
recording pose, tracked offsets and the nominal come from the arguments, else from the
recording's ``recording.yaml``, else from the bundled robot, else the defaults (all
revolute, zero pose, no offsets). SI units throughout (m, rad), as the library.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from dhscope.identify.conventions import Conventions, Preset, resolve_conventions
from dhscope.identify.dh import DHTable
from dhscope.identify.errors import InputError
from dhscope.identify.pipeline import Identification, identify
from dhscope.identify.readers import UnitsOption, read_recording
from dhscope.identify.recording import Recording

SourceArg = str | Path | Sequence[str | Path] | Recording
"""A folder, a ``recording.yaml``, point files in joint order, or a :class:`Recording`."""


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
) -> Identification:
    """Identify the DH table of a recording, as ``dhscope identify`` does.

    Args:
        source: A folder of recordings (``j1.csv..jN.csv``), a ``recording.yaml``, point
            files in joint order, or a :class:`Recording` already in memory.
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

    Returns:
        The identification: ``table`` (the DH table), ``frames``, ``axes``, ``fits``,
        ``warnings``, ``comparison`` (with a nominal).

    Raises:
        InputError: Bad input, said in one line naming the source and the problem.
    """
    from dhscope.identify.robots import load_robot

    if isinstance(source, Recording):
        recording = source
    else:
        sources = [source] if isinstance(source, str | Path) else list(source)
        recording = read_recording(sources, units=units)
    model = load_robot(robot) if robot is not None else None
    if isinstance(nominal, str | Path):
        nominal = load_robot(nominal).dh
    elif nominal is None and model is not None:
        nominal = model.dh

    if joint_types is not None:
        types = joint_types.strip().upper()
    elif recording.meta:
        types = "".join(m.type for m in recording.meta)
    elif model is not None:
        types = model.joint_types
    else:
        types = "R" * recording.n_joints
    if len(types) != recording.n_joints or set(types) - {"R", "P"}:
        raise InputError(
            f"joint types {types!r} do not fit {recording.n_joints} recordings (R or P each)",
            "joint_types",
        )

    pose: np.ndarray | None
    if home is not None:
        pose = given = np.asarray(home, dtype=float)
        if given.shape != (len(types),):
            raise InputError(f"{given.size} values for {len(types)} joints", "home")
    elif recording.meta:
        pose = np.array([m.home for m in recording.meta])
    elif model is not None:
        pose = np.asarray(model.home, dtype=float)
    else:
        pose = None  # the identification takes zeros and warns, as the CLI does

    if tracked_offsets is not None:
        offsets = {int(j): np.asarray(v, dtype=float) for j, v in tracked_offsets.items()}
    else:
        offsets = dict(recording.tracked_offsets or (model.tracked_offsets if model else {}))

    if isinstance(conventions, Conventions):
        conv = conventions
    else:
        try:
            conv = resolve_conventions(conventions, has_nominal=nominal is not None)
        except ValueError as exc:
            raise InputError(str(exc), "conventions") from None
    return identify(recording, types, conv, home=pose, nominal=nominal, tracked_offsets=offsets)


__all__ = ["SourceArg", "identify_recording"]

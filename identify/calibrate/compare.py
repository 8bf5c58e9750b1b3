"""Two identifications of one arm side by side: the repeat test of their uncertainty.

Record the arm twice (or split one recording into two halves) and identify each: if
the reports' uncertainty can be believed, the two models differ by about what the
two reports together predict. Per parameter the difference is divided by the two
standard deviations combined (``sqrt(s_a^2 + s_b^2)``, independent recordings); over
the workspace the tracked point's RMS distance between the two models is set against
``sqrt(fk_a^2 + fk_b^2)``, the two reports' predicted FK errors. A nominal (a
datasheet) has no uncertainty of its own: against it only the recording's counts.

Both identifications must be of the same joint types and written in the same
conventions (the table's parameters are then comparable one by one); the tracked
point's forward kinematics is comparable whatever the conventions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from dhscope.identify.calibrate.solver import point_world, state_from_table
from dhscope.identify.calibrate.uncertainty import random_configurations
from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable, wrap_angle
from dhscope.identify.io.recording import JointRecording, Recording
from dhscope.identify.pipeline import Identification
from dhscope.identify.report import tracked_point

AGREE_RATIO = (0.5, 2.0)
"""The two models' FK difference over the predicted one within this range: the
uncertainty is believable (a ratio estimated from one pair of recordings scatters
by tens of percent even when the prediction is right; a factor 2 either way is what
a repeat test can tell)."""

Verdict = Literal["consistent", "understated", "overstated", "unknown"]
"""``consistent``: the models differ as their reports predict; ``understated``: by
more (the reports claim more than the data hold); ``overstated``: by less;
``unknown``: no prediction (no refinement, so no uncertainty)."""

PARAMETERS = ("a", "alpha", "d", "theta")


@dataclass(frozen=True)
class ParameterDifference:
    """One DH parameter of the two tables."""

    name: str
    """``a1``, ``alpha1``, ... (m or rad)."""
    first: float
    second: float
    difference: float
    """second - first (angles wrapped to +-pi)."""
    std: float
    """The two standard deviations combined (0 where both are held or unknown)."""

    @property
    def sigmas(self) -> float:
        """The difference in combined standard deviations (NaN where there is none)."""
        return abs(self.difference) / self.std if self.std > 0 else math.nan


@dataclass(frozen=True)
class Comparison:
    """Two identifications of one arm compared."""

    parameters: tuple[ParameterDifference, ...]
    fk_difference_rms: float
    """RMS distance (m) of the tracked point between the two models over random
    configurations (those of the predicted FK error)."""
    fk_difference_max: float
    predicted_rms: float
    """sqrt(fk_a^2 + fk_b^2) (m): what the two reports together predict (NaN if a
    report has none)."""
    ratio: float
    """fk_difference_rms / predicted_rms."""
    verdict: Verdict
    summary: str
    """One line saying the verdict with its figures."""


def _std(ident: Identification, name: str) -> float:
    if ident.known_joints is not None:  # the table is the known-joint calibration's
        return ident.known_joints.std_of(name)
    ref = ident.refinement
    return ref.uncertainty.std_of(name) if ref is not None else 0.0


def _predicted(ident: Identification, shared_poses: bool) -> float:
    if ident.known_joints is not None:
        return ident.known_joints.fk_rms
    ref = ident.refinement
    if ref is None:
        return math.nan
    within = ref.uncertainty.fk_rms_within
    return within if shared_poses and math.isfinite(within) else ref.uncertainty.fk_rms


def _tracked_world(
    table: DHTable, point: np.ndarray, q: np.ndarray, joint_types: str
) -> np.ndarray:
    state = state_from_table(table, np.zeros(table.n), point)
    return point_world(state, q, joint_types)


def compare_identifications(
    first: Identification, second: Identification | DHTable, *, shared_poses: bool = False
) -> Comparison:
    """The two models side by side (``second`` may be a nominal table).

    ``shared_poses``: the two are halves of one recording (:func:`split_recording`),
    which share every sweep's held pose; their difference is then predicted by the
    noise's share of each report (``fk_rms_within``) alone, not by the full prediction,
    which also carries a new recording's held poses.

    Raises:
        InputError: The two are not of the same joint types.
    """
    table_a = first.table
    table_b = second.table if isinstance(second, Identification) else second
    if table_a.joint_types != table_b.joint_types:
        raise InputError(
            f"joint types differ: {table_a.joint_types} and {table_b.joint_types}", "compare"
        )
    point_a = tracked_point(first)
    if point_a is None:
        raise InputError("the first identification has no tracked point to compare", "compare")
    point_b = tracked_point(second) if isinstance(second, Identification) else point_a
    if point_b is None:
        raise InputError("the second identification has no tracked point to compare", "compare")
    if not isinstance(second, Identification):
        # A datasheet has no base of its own: the recording's frame 0 and point.
        table_b = DHTable(table_b.rows, table_b.joint_types, table_a.base.copy())
    jt = table_a.joint_types
    q = random_configurations(jt)
    dist = np.linalg.norm(
        _tracked_world(table_a, point_a, q, jt) - _tracked_world(table_b, point_b, q, jt), axis=1
    )
    rms, biggest = math.sqrt(float((dist**2).mean())), float(dist.max())
    arr_a, arr_b = table_a.as_array(), table_b.as_array()
    params = []
    for i in range(table_a.n):
        for k, p in enumerate(PARAMETERS):
            name = f"{p}{i + 1}"
            diff = float(arr_b[i, k] - arr_a[i, k])
            if p in ("alpha", "theta"):
                diff = float(wrap_angle(diff))
            std_b = _std(second, name) if isinstance(second, Identification) else 0.0
            std = math.hypot(_std(first, name), std_b)
            params.append(
                ParameterDifference(name, float(arr_a[i, k]), float(arr_b[i, k]), diff, std)
            )
    pred_b = _predicted(second, shared_poses) if isinstance(second, Identification) else 0.0
    predicted = math.hypot(_predicted(first, shared_poses), pred_b)
    ratio = rms / predicted if predicted > 0 else math.nan
    verdict, summary = _verdict(rms, predicted, ratio)
    return Comparison(tuple(params), rms, biggest, predicted, ratio, verdict, summary)


SPLIT_SEGMENTS = 6
"""Segments per sweep of :func:`split_recording`: each half takes every other one, so
both span the whole arc (half arcs would be a different protocol, with twice the
leverage of each error), in segments long against the residuals' correlation."""


def split_recording(
    recording: Recording, segments: int = SPLIT_SEGMENTS
) -> tuple[Recording, Recording]:
    """Two half recordings of one: each sweep cut into ``segments`` equal runs in
    recording order, the even runs to the first, the odd to the second. What a user
    with one recording can compare (two recordings of the arm are the better test)."""
    if segments < 2:
        raise InputError(f"{segments} segments: at least 2 are needed to split", "segments")
    halves: list[list[JointRecording]] = [[], []]
    for jr in recording.joints:
        n = len(jr.points)
        run = max(1, -(-n // segments))
        which = (np.arange(n) // run) % 2
        for k in (0, 1):
            keep = which == k
            halves[k].append(
                replace(
                    jr,
                    points=jr.points[keep],
                    times=None if jr.times is None else jr.times[keep],
                    orientations=None if jr.orientations is None else jr.orientations[keep],
                    joint_values=None if jr.joint_values is None else jr.joint_values[keep],
                )
            )
    first, second = (replace(recording, joints=tuple(h)) for h in halves)
    return first, second


def _verdict(rms: float, predicted: float, ratio: float) -> tuple[Verdict, str]:
    figures = f"tracked points {rms * 1e3:.4f} mm RMS apart"
    if not math.isfinite(ratio):
        return "unknown", f"{figures}; no predicted FK error to compare with (refine to get one)"
    figures += f", the reports predict {predicted * 1e3:.4f} mm ({ratio:.2f}x)"
    lo, hi = AGREE_RATIO
    if ratio > hi:
        return (
            "understated",
            f"{figures}: the reports understate the uncertainty; the two differ by more than "
            "their noise explains (something the model lacks differs between them)",
        )
    if ratio < lo:
        return "overstated", f"{figures}: the reports overstate the uncertainty"
    return "consistent", f"{figures}: consistent, the uncertainty can be believed"


__all__ = [
    "AGREE_RATIO",
    "Comparison",
    "ParameterDifference",
    "Verdict",
    "compare_identifications",
    "split_recording",
]

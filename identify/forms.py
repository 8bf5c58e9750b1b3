"""Every common way of writing one identification: standard DH, modified DH, Hayati, POE.

The identification places the standard DH frames once (``identify.frames``, with
every convention choice); the other forms are written from those frames and that
table, never identified again, so they describe the same robot: the tests check
that all four give the same forward kinematics of the tracked point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dhscope.identify.dh import DHTable
from dhscope.identify.hayati import HayatiChain, hayati_chain
from dhscope.identify.kinematics import frame_poses
from dhscope.identify.modified import (
    DHConvention,
    ModifiedTable,
    modified_difference,
    standard_to_modified,
)
from dhscope.identify.pipeline import NEAR_PARALLEL_WARN, Identification
from dhscope.identify.poe import PoeModel, poe_from_table

HAYATI_MAX_ANGLE = NEAR_PARALLEL_WARN
"""Pairs written as Hayati rows: those classified parallel, and skew pairs under this
angle (the pipeline's near-parallel warning, 5 deg), whose standard common normal
is far out and whose d swings with the slightest tilt: what Hayati's row is for."""


@dataclass(frozen=True)
class KinematicForms:
    """One identification written four ways (SI)."""

    standard: DHTable
    """The standard DH table (the identification's own)."""
    modified: ModifiedTable
    """Craig's modified DH table, with its flange row."""
    hayati: HayatiChain
    """Hayati rows for the near-parallel pairs, standard rows elsewhere."""
    poe: PoeModel
    """Screw axes (world frame, q = 0) and the home pose M."""


@dataclass(frozen=True)
class ModifiedComparison:
    """The identified modified table against a nominal, in modified DH."""

    nominal: ModifiedTable
    """The nominal, in modified DH."""
    difference: np.ndarray
    """(n+1, 4) identified - nominal, flange row last (m, rad; angles wrapped)."""
    fk_rms: float
    """RMS distance of the last frame's origin over random configurations (m)."""
    fk_max: float
    """Largest such distance (m)."""
    samples: int
    """Configurations compared."""


def hayati_pairs(ident: Identification) -> tuple[int, ...]:
    """1-based i of the pairs (axis i, axis i+1) written as Hayati rows.

    Parallel pairs, and skew pairs under :data:`HAYATI_MAX_ANGLE`, of a revolute
    joint i (a prismatic axis's line is not measured, only its direction).
    """
    out = []
    for step in ident.frames[1:-1]:
        rel = step.relation
        if rel is None or ident.table.joint_types[step.index - 1] != "R":
            continue
        if rel.kind == "parallel" or (rel.kind == "skew" and rel.angle < HAYATI_MAX_ANGLE):
            out.append(step.index)
    return tuple(out)


def kinematic_forms(ident: Identification) -> KinematicForms:
    """The identification in standard DH, modified DH, Hayati's rows and POE."""
    table = ident.table
    return KinematicForms(
        standard=table,
        modified=standard_to_modified(table),
        # From the table's own frames at the recording pose: they are the identified
        # frames, except where the paper's approximations (identity base, snapped x)
        # moved the robot, and then the table is what every form must agree with.
        hayati=hayati_chain(
            list(frame_poses(table, ident.home)), table, hayati_pairs(ident), ident.home
        ),
        poe=poe_from_table(table),
    )


def modified_comparison(ident: Identification) -> ModifiedComparison | None:
    """The nominal comparison in modified DH (None without a nominal).

    The forward-kinematics figures are those of ``ident.comparison``: the robots
    are the same in either convention.
    """
    if ident.comparison is None:
        return None
    comp = ident.comparison
    nominal = standard_to_modified(comp.nominal)
    difference = modified_difference(standard_to_modified(ident.table), nominal)
    return ModifiedComparison(nominal, difference, comp.fk_rms, comp.fk_max, comp.samples)


def describe_convention(convention: DHConvention) -> str:
    """One line: the convention's row and transform."""
    if convention == "modified":
        return (
            "modified DH (Craig): row i = (a_{i-1}, alpha_{i-1}, d_i, theta_i), "
            "A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i + q_i) Tz(d_i), frame i on axis i"
        )
    return (
        "standard DH: row i = (a_i, alpha_i, d_i, theta_i), "
        "A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i), frame i on axis i+1"
    )


__all__ = [
    "HAYATI_MAX_ANGLE",
    "KinematicForms",
    "ModifiedComparison",
    "describe_convention",
    "hayati_pairs",
    "kinematic_forms",
    "modified_comparison",
]

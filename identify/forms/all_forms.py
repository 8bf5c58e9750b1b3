"""Every common way of writing one identification: standard DH, modified DH, Hayati, POE.

The identification places the standard DH frames once (``identify.frames``, with
every convention choice); the other forms are written from those frames and that
table, never identified again, so they describe the same robot: the tests check
that all four give the same forward kinematics of the tracked point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.hayati import HayatiChain, hayati_chain
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.forms.modified import (
    DHConvention,
    ModifiedTable,
    modified_difference,
    standard_to_modified,
)
from dhscope.identify.forms.poe import PoeModel, poe_from_table
from dhscope.identify.pipeline import NEAR_PARALLEL_WARN, Identification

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
    hayati_notes: tuple[str, ...] = ()
    """Pairs the identification takes as near-parallel that ``hayati`` still writes as
    standard rows, each with why (their rows in the table are not near-parallel)."""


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
    joint i (a prismatic axis's line is not measured, only its direction), whose
    row in the table turns z_{i-1} by under that angle too (see :func:`hayati_choice`).
    """
    return hayati_choice(ident, list(frame_poses(ident.table, ident.home)))[0]


def hayati_choice(
    ident: Identification, poses: Sequence[np.ndarray]
) -> tuple[tuple[int, ...], tuple[str, ...]]:
    """The pairs written as Hayati rows, and a note per near-parallel pair that is not.

    A Hayati row turns the table's z_{i-1} onto axis i+1 by a small tilt: it exists
    where the two are nearly parallel. Frame i-1 of the table is on axis i, except
    frame 0 under the ``identity`` base (the paper's: the base z, wherever axis 1 is):
    an axis 1 normal to the base z makes row 1 a 90 deg twist even when axes 1 and 2
    are parallel, and that row stays a standard row (well conditioned there), said.

    Args:
        ident: The identification.
        poses: The table's frames 0..n at the recording pose (``frame_poses``).
    """
    pairs: list[int] = []
    notes: list[str] = []
    for step in ident.frames[1:-1]:
        rel = step.relation
        i = step.index
        if rel is None or ident.table.joint_types[i - 1] != "R":
            continue
        if not (rel.kind == "parallel" or (rel.kind == "skew" and rel.angle < HAYATI_MAX_ANGLE)):
            continue
        cos = float(np.clip(abs(poses[i - 1][:3, 2] @ poses[i][:3, 2]), 0.0, 1.0))
        twist = math.acos(cos)
        if twist < HAYATI_MAX_ANGLE:
            pairs.append(i)
            continue
        where = (
            "frame 0 is the identity base (the base z, not axis 1)"
            if i == 1
            else f"frame {i - 1} is not on axis {i}"
        )
        notes.append(
            f"pair {i}-{i + 1}: {rel.kind} axes, but {where}: row {i} twists "
            f"{math.degrees(twist):.1f} deg, so the Hayati model keeps it a standard DH row "
            f"(a Hayati row needs z_{i - 1} within {math.degrees(HAYATI_MAX_ANGLE):g} deg of "
            f"axis {i + 1}; --base-frame computed puts frame 0 on axis 1)"
        )
    return tuple(pairs), tuple(notes)


def kinematic_forms(ident: Identification) -> KinematicForms:
    """The identification in standard DH, modified DH, Hayati's rows and POE."""
    table = ident.table
    # From the table's own frames at the recording pose: they are the identified
    # frames, except where the paper's approximations (identity base, snapped x)
    # moved the robot, and then the table is what every form must agree with.
    poses = list(frame_poses(table, ident.home))
    pairs, notes = hayati_choice(ident, poses)
    return KinematicForms(
        standard=table,
        modified=standard_to_modified(table),
        hayati=hayati_chain(poses, table, pairs, ident.home),
        poe=poe_from_table(table),
        hayati_notes=notes,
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
    "hayati_choice",
    "hayati_pairs",
    "kinematic_forms",
    "modified_comparison",
]

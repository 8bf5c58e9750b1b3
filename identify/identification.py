"""What an identification is: :class:`Identification` and its :class:`NominalComparison`.

The result type on its own, so that the modules that only read a result (reports,
exports, every viewer layer) name it without importing the pipeline that computes it
(:mod:`identify.pipeline`, which re-exports both for older imports).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dhscope.identify.calibrate.known_joints import Estimator, KnownJointCalibration
from dhscope.identify.calibrate.refinement import Refinement
from dhscope.identify.calibrate.validation import Validation
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.geometry.conventions import Conventions
from dhscope.identify.geometry.fits import AxisFit, JointAxis
from dhscope.identify.geometry.frames import FrameStep
from dhscope.identify.geometry.lines import LineRelation
from dhscope.identify.geometry.tracked_point import TrackedPointChoice


@dataclass(frozen=True)
class NominalComparison:
    """The identified table against a nominal one."""

    nominal: DHTable
    """The nominal table."""
    difference: np.ndarray
    """(n, 4) identified - nominal: a, alpha, d, theta (m, rad; angles wrapped)."""
    fk_rms: float
    """RMS distance of frame n's origin over random configurations (m)."""
    fk_max: float
    """Largest such distance (m)."""
    samples: int
    """Configurations compared."""


@dataclass(frozen=True)
class Identification:
    """Everything the identification found, for reports and the viewer."""

    axes: tuple[JointAxis, ...]
    """Joint axes 1..n."""
    fits: tuple[AxisFit, ...] | None
    """The fits behind the axes (None for exact axes, e.g. from a URDF)."""
    frames: tuple[FrameStep, ...]
    """Frames 0..n at the recording pose, with how each was placed."""
    table: DHTable
    """The DH table, in the robot's joint coordinates; ``base`` = frame 0."""
    conventions: Conventions
    """The conventions used."""
    home: np.ndarray
    """Joint values at the recording pose (rad, m)."""
    warnings: tuple[str, ...] = ()
    """Things a user should look at."""
    comparison: NominalComparison | None = None
    """Against the nominal, when one was given."""
    notes: tuple[str, ...] = field(default_factory=tuple)
    """What the readers decided (units...)."""
    refinement: Refinement | None = None
    """The maximum-likelihood refinement (``conventions.refine``); ``table`` and
    ``frames`` are then the refined ones and ``refinement.initial_table`` the geometric."""
    tracked_point_choice: TrackedPointChoice | None = None
    """Where the tracked point was at the recording pose, among the points the joints'
    loci meet at (None without fits); the refinement starts from it."""
    validation: Validation | None = None
    """The held-out validation that chose between the geometric and the refined models
    (identify.validation), when the refinement ran and the sweeps were long enough."""
    known_joints: KnownJointCalibration | None = None
    """The known-joint-value calibration (identify.calibrate.known_joints), when every
    sample's joint values are known and explain the samples: ``table`` and ``frames``
    are then its own (``refinement`` stays the sweep model's)."""

    @property
    def estimator(self) -> Estimator:
        """Which estimator gave ``table``: the joint values, or the sweeps' geometry."""
        return "known-joints" if self.known_joints is not None else "sweep-geometry"

    @property
    def relations(self) -> tuple[LineRelation, ...]:
        """Relations of pairs (1, 2) .. (n-1, n)."""
        return tuple(f.relation for f in self.frames[1:-1] if f.relation is not None)


__all__ = ["Identification", "NominalComparison"]

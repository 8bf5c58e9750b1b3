"""Planning a recording without data: predicted uncertainty of a protocol.

How long must each joint sweep, how many samples, how good a tracker? The protocol is
simulated without noise on the model (a bundled robot, a URDF, a robot YAML), the
geometric identification and the refinement's problem are set up at the exact chain,
and the covariance is ``sigma^2 (J^T J)^-1`` for the tracker's noise sigma: the
predicted standard deviation of every parameter and the predicted forward-kinematics
error of the tracked point (:mod:`identify.uncertainty`). Then each joint's sweep is
lengthened in turn (by :data:`LENGTHEN`, within its limits) to say which one to
lengthen first; a sweep its limits would clip to no longer one is not lengthened.

A noise-free simulation has no cost of its own, so the checks for directions that the
recording pose shows only at second order (a SCARA stretched out with its tracked point
on the arm's line) take the cost a recording at the tracker's noise would have
(``uncertainty(..., noise_free=True)``): their std comes from the noise-free cost's
rise, the expected one, against sigma^2. Such a std grows as about sqrt(sigma), not as
sigma (the cost rises as the direction's fourth power there).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from dhscope.identify.calibrate.refinement import refine_chain
from dhscope.identify.calibrate.uncertainty import Uncertainty, uncertainty
from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.geometry.conventions import Conventions, resolve_conventions
from dhscope.identify.io.robots import RobotJoint, RobotModel
from dhscope.identify.io.urdf import UrdfChain
from dhscope.identify.pipeline import identify
from dhscope.identify.simulate.recordings import (
    INTERACTIVE_MAX_SAMPLES,
    MAX_NOISE,
    MAX_SWEEP,
    MIN_SAMPLES,
    Ranges,
    SimSource,
    simulate,
)

LENGTHEN = 0.5
"""Each sweep is tried this fraction longer (half on each side), within its limits."""

LENGTH_SLACK = 1e-9
"""Relative slack (float rounding of the clip) under which a sweep within the limits
counts as no longer than the protocol's."""

MIN_GAIN = 1e-3
"""A lengthening that changes the predicted FK RMS by less than this fraction counts
as no gain (the sweep is at its limits, or the joint is not what limits the error)."""


PLAN_MAX_SAMPLES = INTERACTIVE_MAX_SAMPLES
"""Most samples per joint a plan simulates: a plan runs the identification and the
refinement's uncertainty (1 + one per joint) times, ~12 s at this count on the UR3,
minutes at a million. The predicted std falls as 1/sqrt(samples) beyond: a plan at
this count says what more samples would give."""


def check_plan_settings(samples: int, noise: float) -> None:
    """Refuse a plan's sample count or noise outside what it can compute, in the
    options' terms (``--samples``, ``--noise-mm``).

    Raises:
        InputError: naming the option.
    """
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer):
        raise InputError(f"must be a whole number, not {samples!r}", "--samples")
    if not MIN_SAMPLES <= samples <= PLAN_MAX_SAMPLES:
        raise InputError(
            f"must be {MIN_SAMPLES}..{PLAN_MAX_SAMPLES:,} for a plan, not {samples:,} (the "
            "predicted std falls as 1/sqrt(samples) beyond)",
            "--samples",
        )
    if not (np.isfinite(noise) and 0 < noise <= MAX_NOISE):
        shown = f"{noise * 1e3:g} mm" if np.isfinite(noise) else str(noise)
        raise InputError(
            f"must be above 0 and at most {MAX_NOISE * 1e3:g} mm, not {shown}", "--noise-mm"
        )


@dataclass(frozen=True)
class SweepOption:
    """What lengthening one joint's sweep would do."""

    joint: int
    """1-based joint."""
    start: float
    end: float
    """The lengthened sweep (rad, m)."""
    fk_rms: float
    """Predicted FK RMS error of the tracked point with it (m)."""
    lengthened: bool = True
    """False: the joint's limits leave no longer sweep (the protocol's reaches them or,
    as the COBRA's joint 1 at +-115 deg within +-105 deg, passes them); start, end and
    fk_rms are then the protocol's own."""


@dataclass(frozen=True)
class Plan:
    """The predicted outcome of a protocol."""

    table: DHTable
    """The model's table in the conventions (the truth the plan is about)."""
    joints: tuple[RobotJoint, ...]
    """The protocol: each joint's home, start and end (rad, m)."""
    samples: int
    noise: float
    """Tracker noise, standard deviation per coordinate (m)."""
    uncertainty: Uncertainty
    options: tuple[SweepOption, ...]
    """Per joint, the sweep lengthened by LENGTHEN (within its limits; see
    SweepOption.lengthened where they leave none)."""
    lengthen_first: int | None
    """1-based joint whose longer sweep lowers the predicted FK error most (None: none helps)."""


def _limits(source: SimSource) -> list[tuple[float, float]]:
    if isinstance(source, RobotModel):
        return [(j.lower, j.upper) for j in source.joints]
    if isinstance(source, UrdfChain):
        return [(j.lower, j.upper) for j in source.joints]
    return [(j.lower, j.upper) for j in source[1]]


def _predict(
    source: SimSource,
    conv: Conventions,
    samples: int,
    noise: float,
    ranges: Ranges,
    protocol: tuple[RobotJoint, ...] | None,
) -> tuple[DHTable, tuple[RobotJoint, ...], Uncertainty]:
    rec = simulate(source, samples=samples, ranges=ranges, protocol=protocol)
    meta = rec.meta
    assert meta is not None  # a simulated recording says every joint's protocol
    jt = "".join(m.type for m in meta)
    home = np.array([m.home for m in meta])
    offsets = dict(rec.tracked_offsets or {})
    ident = identify(rec, jt, replace(conv, refine=False), home=home, tracked_offsets=offsets)
    assert ident.fits is not None
    ref = refine_chain(
        ident.table,
        ident.frames,
        ident.fits,
        home,
        base_held=conv.base_frame == "identity",
        tracked_offsets=offsets,
        hayati=False,
    )
    unc = uncertainty(ref.solution, ref.problem, home, sigma=noise, noise_free=True)
    limits = _limits(source)
    joints = tuple(
        RobotJoint(m.name, m.type, lo, hi, m.home, _swept(m.start), _swept(m.end))
        for m, (lo, hi) in zip(meta, limits, strict=True)
    )
    return ref.table, joints, unc


def _swept(value: float | None) -> float:
    """A simulated joint's sweep end (the simulation writes both ends of every sweep)."""
    assert value is not None
    return float(value)


def _lengthened(joint: RobotJoint) -> tuple[float, float]:
    return scaled_sweep(joint, 1.0 + LENGTHEN)


def scaled_sweep(joint: RobotJoint, factor: float) -> tuple[float, float]:
    """``joint``'s sweep scaled by ``factor`` about its middle, within its limits.

    A revolute joint with more than :data:`MAX_SWEEP` between its limits is held to a
    window of that width around the sweep's middle, as simulated sweeps are.

    Args:
        joint: The protocol's joint (start, end, lower, upper).
        factor: Length of the new sweep over the protocol's (1: unchanged).

    Returns:
        The new (start, end) in rad or m, in the protocol's direction.
    """
    mid, half = 0.5 * (joint.start + joint.end), 0.5 * factor * (joint.end - joint.start)
    lo, hi = joint.lower, joint.upper
    if joint.type == "R" and hi - lo > MAX_SWEEP:
        lo, hi = max(lo, mid - MAX_SWEEP / 2), min(hi, mid + MAX_SWEEP / 2)
    start = float(np.clip(mid - half, min(lo, hi), max(lo, hi)))
    end = float(np.clip(mid + half, min(lo, hi), max(lo, hi)))
    return start, end


def scaled_protocol(joints: Sequence[RobotJoint], factor: float) -> tuple[RobotJoint, ...]:
    """Every joint's sweep scaled by ``factor`` (:func:`scaled_sweep`); homes unchanged."""
    out = []
    for joint in joints:
        start, end = scaled_sweep(joint, factor)
        out.append(replace(joint, start=start, end=end))
    return tuple(out)


def predict(
    source: SimSource,
    *,
    noise: float,
    samples: int,
    ranges: Ranges = "protocol",
    conv: Conventions | None = None,
    protocol: Sequence[RobotJoint] | None = None,
) -> tuple[tuple[RobotJoint, ...], Uncertainty]:
    """The predicted uncertainty of one protocol, without the lengthening options.

    Args:
        source: A bundled robot, a robot YAML or a URDF chain.
        noise: Tracker noise per coordinate (m).
        samples: Samples per joint.
        ranges: Sweeps from the protocol or from the joint limits (without ``protocol``).
        conv: Conventions (default recommended).
        protocol: Joints whose home, start and end replace the source's (e.g. from
            :func:`scaled_protocol`).

    Returns:
        The protocol as simulated (with limits) and its uncertainty.
    """
    check_plan_settings(samples, noise)
    conv = conv or resolve_conventions()
    given = None if protocol is None else tuple(protocol)
    _, joints, unc = _predict(source, conv, samples, noise, ranges, given)
    return joints, unc


def plan(
    source: SimSource,
    *,
    noise: float,
    samples: int,
    ranges: Ranges = "protocol",
    conv: Conventions | None = None,
) -> Plan:
    """Predicted parameter std and FK error of the protocol, and which sweep to lengthen.

    Args:
        source: A bundled robot, a robot YAML or a URDF chain.
        noise: Tracker noise per coordinate (m).
        samples: Samples per joint.
        ranges: Sweeps from the protocol or from the joint limits.
        conv: Conventions (default recommended).
    """
    check_plan_settings(samples, noise)
    conv = conv or resolve_conventions()
    table, joints, unc = _predict(source, conv, samples, noise, ranges, None)
    options = []
    for j, joint in enumerate(joints):
        start, end = _lengthened(joint)
        if abs(end - start) <= abs(joint.end - joint.start) * (1 + LENGTH_SLACK):
            # Clipped to the limits it would be no longer (or shorter): not an option.
            options.append(SweepOption(j + 1, joint.start, joint.end, unc.fk_rms, False))
            continue
        protocol = tuple(
            replace(other, start=start, end=end) if k == j else other
            for k, other in enumerate(joints)
        )
        _, _, longer = _predict(source, conv, samples, noise, "protocol", protocol)
        options.append(SweepOption(j + 1, start, end, longer.fk_rms))
    best = min(options, key=lambda o: o.fk_rms)
    first = best.joint if best.fk_rms < unc.fk_rms * (1 - MIN_GAIN) else None
    return Plan(table, joints, samples, noise, unc, tuple(options), first)


__all__ = [
    "LENGTHEN",
    "LENGTH_SLACK",
    "MIN_GAIN",
    "PLAN_MAX_SAMPLES",
    "Plan",
    "SweepOption",
    "check_plan_settings",
    "plan",
    "predict",
    "scaled_protocol",
    "scaled_sweep",
]

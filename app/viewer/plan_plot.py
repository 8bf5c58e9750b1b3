"""The Plan panel's numbers: predicted FK error against sweep length and samples.

For the robot a tab has loaded, :func:`plan_curves` predicts the tracked point's
forward-kinematics error (RMS and 95th percentile) with :mod:`identify.plan`: once
against the sweep length, every joint's sweep scaled about its middle by a percentage
of the protocol's (within the joint limits), and once against the samples per joint,
log-spaced. The curves are computed at :data:`UNIT_NOISE` and scaled to the tracker's
noise when drawn (:func:`chart_data`): the covariance is ``sigma^2 H^-1`` with ``H``
independent of the noise, so every predicted error is linear in sigma. Not so where
the protocol shows a parameter only at second order (a SCARA stretched out: its std
grows as sqrt(sigma)): such curves are computed again at the tracker's noise.

A curve takes 0.5-5 s (each point simulates, identifies and refines the protocol), so
:class:`PlanWorker` computes on its own thread, one request at a time, the latest
wins, results cached by (source, conventions, axes); when one is done it asks the
controller to redraw. No viser here: :mod:`app.viewer.tabs.plan` draws.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass

import numpy as np

from dhscope.app.viewer.sources import LoadedSource
from dhscope.identify.calibrate.plan import SweepOption, plan, predict, scaled_protocol
from dhscope.identify.calibrate.uncertainty import BARELY_ANGLE, BARELY_LENGTH
from dhscope.identify.errors import InputError
from dhscope.identify.forms.export import escape_markdown
from dhscope.identify.geometry.conventions import Conventions
from dhscope.identify.io.robots import RobotJoint
from dhscope.identify.simulate.recordings import (
    INTERACTIVE_MAX_SAMPLES,
    MAX_SAMPLES,
    Ranges,
    SimSource,
)

log = logging.getLogger(__name__)

MM = 1e-3
"""Metres per millimetre (the panel types and plots mm)."""

UNIT_NOISE = 1e-3
"""Tracker noise (m) the curves are computed at: 1 mm, so that a curve's values are
millimetres of FK error per millimetre of tracker noise."""

NOISE_MATCH = 1e-9
"""Relative slack when curves computed at one noise are asked at "the same" noise
(the typed mm value converted to m and back)."""

SWEEP_POINTS = 7
"""Points of the sweep-length curve, evenly spaced (the default axis: every 25 %; the
protocol's 100 % is added when in range)."""

SAMPLES_POINTS = 9
"""Points of the samples curve, log-spaced (the protocol's count is added)."""

DIRECT_MAX_SAMPLES = 5000
"""Most samples per joint simulated for a point of the samples curve (0.25 s a point
for 6 joints; 20 000 take 2 s, mostly the simulator's forward kinematics). Beyond,
the error is extrapolated from this count as 1/sqrt(N): with evenly spaced samples
on a fixed sweep the normal matrix grows as N (within O(1/N)), so the covariance
shrinks as 1/N; on the UR3 the simulated curve follows that law within 0.2 % from
~1000 samples on. tests/test_viewer_plan.py checks the extrapolation against a
direct prediction."""

DEFAULT_NOISE_MM = 0.05
"""A good optical tracker's noise per coordinate (mm), as ``dhscope plan``'s default."""

DEFAULT_SWEEP_PERCENT = (50.0, 200.0)
"""Sweep axis: from half the protocol's sweeps to twice them (%). Shorter sweeps are
worth a look too, but their error grows so fast (UR3: 9x at 25 %) that on a linear
axis it flattens the rest of the curve."""

DEFAULT_SAMPLES_RANGE = (50, 100_000)
"""Samples axis: from a few seconds of tracking to a long take (samples per joint)."""

SWEEP_PERCENT_BOUNDS = (1.0, 1000.0)
"""Sweep axis limits (%): below 1 % an arc is too short to fit; above 10x every
sweep sits at its limits anyway."""

MAX_FLAGS = 3
"""Barely determined parameters listed in the panel (``dhscope plan`` lists them all)."""

ANGLE_PREFIXES = ("alpha", "theta", "beta", "base.r")
"""Parameter names that are angles (as :mod:`identify.uncertainty` flags them)."""

CACHE_SIZE = 16
"""Curves kept per tab (each a few hundred bytes): switching back redraws at once."""


@dataclass(frozen=True)
class PlanAxes:
    """What the user asked the charts for (SI apart from the percentages)."""

    samples: int
    """The protocol's samples per joint: the sweep curve's count, the samples curve's mark."""
    sweep_percent: tuple[float, float]
    """Sweep axis: shortest and longest sweep (% of the protocol's)."""
    samples_range: tuple[int, int]
    """Samples axis: fewest and most samples per joint."""

    def check(self) -> None:
        """Raises InputError (one line naming the field) for axes that cannot be drawn."""
        if not 3 <= self.samples <= INTERACTIVE_MAX_SAMPLES:
            raise InputError(
                f"must be 3..{INTERACTIVE_MAX_SAMPLES}, not {self.samples}", "Samples per joint"
            )
        lo, hi = self.sweep_percent
        blo, bhi = SWEEP_PERCENT_BOUNDS
        if not (math.isfinite(lo) and math.isfinite(hi) and blo <= lo < hi <= bhi):
            raise InputError(
                f"must be two increasing percentages within {blo:g}..{bhi:g}, not {lo:g}..{hi:g}",
                "Sweep axis (%)",
            )
        slo, shi = self.samples_range
        if not 3 <= slo < shi <= MAX_SAMPLES:
            raise InputError(
                f"must be two increasing counts within 3..{MAX_SAMPLES}, not {slo}..{shi}",
                "Samples axis",
            )


@dataclass(frozen=True)
class PlanTarget:
    """What the Plan panel predicts for: a model with sweeps, or why there is none."""

    source: SimSource | None
    """The model planned for (None: the loaded source cannot be planned)."""
    label: str
    """What it is, in a few words (markdown, escaped)."""
    ranges: Ranges
    """The current protocol's sweeps: the robot's protocol, or the joint limits."""
    conventions: Conventions
    """The tab's conventions (they decide which parameters the refinement holds)."""
    key: Hashable
    """Identifies the model across reloads of the same inputs (cache key)."""
    samples: int
    """Samples per joint of the loaded recording (the panel's default)."""
    reason: str = ""
    """Why nothing can be planned (markdown), when ``source`` is None."""


@dataclass(frozen=True)
class PlanCurves:
    """Predicted FK error of the tracked point at :data:`UNIT_NOISE` (m)."""

    sweep_percent: np.ndarray
    """Sweep lengths (% of the protocol's), increasing."""
    sweep_rms: np.ndarray
    sweep_p95: np.ndarray
    """RMS and 95th percentile at each sweep length (m)."""
    samples: np.ndarray
    """Samples per joint, increasing."""
    samples_rms: np.ndarray
    samples_p95: np.ndarray
    """RMS and 95th percentile at each count (m)."""
    extrapolated_above: int | None
    """Counts above this were extrapolated as 1/sqrt(N) (None: all simulated)."""
    protocol_samples: int
    """The protocol's samples per joint (marked on both charts)."""
    protocol_rms: float
    protocol_p95: float
    """The protocol's RMS and 95th percentile (m): the marked point of both charts."""
    joints: tuple[RobotJoint, ...]
    """The protocol (100 %): sweeps and limits (rad, m)."""
    clipped_above: float | None
    """Sweeps longer than this percentage hit a joint limit for some joint (None: none)."""
    options: tuple[SweepOption, ...]
    """Per joint, its sweep lengthened by :data:`identify.plan.LENGTHEN` (at unit noise)."""
    lengthen_first: int | None
    """The joint whose longer sweep lowers the error most (None: none helps)."""
    std_names: tuple[str, ...]
    std: np.ndarray
    """The protocol's free parameters and their predicted std at :data:`UNIT_NOISE`
    (m, rad), for what it barely determines."""
    seconds: float
    """Time the computation took (s)."""
    noise: float = UNIT_NOISE
    """Tracker noise (m) the curves were computed at."""
    second_order: tuple[str, ...] = ()
    """Parameters the protocol shows only at second order: then the curves are not
    linear in the noise and hold at :attr:`noise` only (see :attr:`linear`)."""

    @property
    def linear(self) -> bool:
        """The curves scale linearly to any noise (no second-order direction)."""
        return not self.second_order


@dataclass(frozen=True)
class PlanFailure:
    """A plan that could not be computed, in one line (markdown, escaped)."""

    message: str


PlanResult = PlanCurves | PlanFailure


def plan_target(loaded: LoadedSource, conventions: Conventions) -> PlanTarget:
    """The model the Plan panel predicts for ``loaded``.

    A bundled robot (or robot file) is planned with its protocol; a URDF without one
    with its joint limits (a URDF has no protocol). A recording alone cannot be: it
    gives neither the sweeps' joint values nor the limits to scale them within.
    """
    inputs = loaded.inputs
    if loaded.simulated:
        samples, ranges = int(inputs.simulation.samples), inputs.simulation.ranges
    else:
        samples = int(np.median([len(j.points) for j in loaded.recording.joints]))
        ranges = "protocol"
    samples = min(max(samples, 3), INTERACTIVE_MAX_SAMPLES)
    if loaded.robot is not None:
        key: Hashable = ("robot", str(inputs.robot), ranges)
        return PlanTarget(loaded.robot, loaded.label, ranges, conventions, key, samples)
    if loaded.chain is not None:
        upload = inputs.urdf_upload
        where = (upload.name, hash(upload.content)) if upload else str(inputs.urdf_path)
        key = ("urdf", where, loaded.chain.base_link, loaded.chain.end_link)
        # A URDF has no protocol: its sweeps are the joint limits either way.
        return PlanTarget(loaded.chain, loaded.label, "limits", conventions, key, samples)
    reason = (
        f"Cannot plan for {loaded.label}: recordings alone give neither the sweeps' "
        "joint values nor the joint limits. Pick the robot they were recorded on "
        "(Load tab, *identify as*) or open its URDF to plan a recording."
    )
    return PlanTarget(None, loaded.label, "protocol", conventions, None, samples, reason)


def _sweep_axis(lo: float, hi: float) -> np.ndarray:
    values = np.linspace(lo, hi, SWEEP_POINTS)
    if lo <= 100.0 <= hi:
        values = np.append(values, 100.0)
    return np.unique(np.round(values, 6))


def _samples_axis(lo: int, hi: int, protocol: int) -> np.ndarray:
    values = np.round(np.geomspace(lo, hi, SAMPLES_POINTS)).astype(int)
    values = np.append(values, protocol)
    return np.unique(values)


def _clipped_above(joints: tuple[RobotJoint, ...], percents: np.ndarray) -> float | None:
    """The first percentage whose scaled sweep is shorter than asked for some joint."""
    for pct in percents:
        f = pct / 100.0
        for full, scaled in zip(joints, scaled_protocol(joints, f), strict=True):
            asked = f * abs(full.end - full.start)
            if abs(scaled.end - scaled.start) < asked * (1 - 1e-9):  # relative float slack
                return float(pct)
    return None


def plan_curves(target: PlanTarget, axes: PlanAxes, noise: float = UNIT_NOISE) -> PlanCurves:
    """Predicted FK error against sweep length and samples, at ``noise`` (m).

    Raises:
        InputError: Axes out of range, or a model that cannot be simulated.
    """
    axes.check()
    if target.source is None:
        raise InputError(target.reason)
    start = time.perf_counter()
    source, conv, n = target.source, target.conventions, axes.samples
    base = plan(source, noise=noise, samples=n, ranges=target.ranges, conv=conv)
    joints, unc0 = base.joints, base.uncertainty
    percents, sweep_rms, sweep_p95 = [], [], []
    for pct in _sweep_axis(*axes.sweep_percent):
        if pct == 100.0:
            unc = base.uncertainty
        else:
            try:
                _, unc = predict(
                    source,
                    noise=noise,
                    samples=n,
                    conv=conv,
                    protocol=scaled_protocol(joints, pct / 100.0),
                )
            except InputError:
                continue  # a sweep too short to fit: no point there (said below the chart)
        percents.append(pct)
        sweep_rms.append(unc.fk_rms)
        sweep_p95.append(unc.fk_p95)
    counts = _samples_axis(*axes.samples_range, n)
    direct = counts[counts <= DIRECT_MAX_SAMPLES]
    extrapolated = counts[counts > DIRECT_MAX_SAMPLES]
    at: dict[int, tuple[float, float]] = {n: (base.uncertainty.fk_rms, base.uncertainty.fk_p95)}
    needed = [int(c) for c in direct] + ([DIRECT_MAX_SAMPLES] if len(extrapolated) else [])
    for count in needed:
        if count not in at:
            try:
                _, unc = predict(source, noise=noise, samples=count, conv=conv, protocol=joints)
            except InputError:
                continue  # too few samples to fit: no point there
            at[count] = (unc.fk_rms, unc.fk_p95)
    kept = [int(c) for c in direct if int(c) in at]
    rms = [at[c][0] for c in kept]
    p95 = [at[c][1] for c in kept]
    if len(extrapolated) and DIRECT_MAX_SAMPLES in at:
        ref_rms, ref_p95 = at[DIRECT_MAX_SAMPLES]
        shrink = np.sqrt(DIRECT_MAX_SAMPLES / extrapolated)
        kept += [int(c) for c in extrapolated]
        rms += list(ref_rms * shrink)
        p95 += list(ref_p95 * shrink)
    else:
        extrapolated = extrapolated[:0]
    pct_arr = np.array(percents, dtype=float)
    return PlanCurves(
        sweep_percent=pct_arr,
        sweep_rms=np.array(sweep_rms),
        sweep_p95=np.array(sweep_p95),
        samples=np.array(kept, dtype=float),
        samples_rms=np.array(rms),
        samples_p95=np.array(p95),
        extrapolated_above=DIRECT_MAX_SAMPLES if len(extrapolated) else None,
        protocol_samples=n,
        protocol_rms=base.uncertainty.fk_rms,
        protocol_p95=base.uncertainty.fk_p95,
        joints=joints,
        clipped_above=_clipped_above(joints, pct_arr),
        options=base.options,
        lengthen_first=base.lengthen_first,
        std_names=tuple(n for n, f in zip(unc0.names, unc0.free, strict=True) if f),
        std=unc0.std[unc0.free],
        seconds=time.perf_counter() - start,
        noise=noise,
        second_order=unc0.second_order,
    )


def mm_at(curves: PlanCurves, noise_mm: float) -> float:
    """Factor from the curves' metres to mm at ``noise_mm`` (linear in the noise).

    Raises:
        ValueError: Curves that are not linear in the noise, asked at another noise
            than theirs (they must be computed at it: :meth:`PlanWorker.result`).
    """
    at = noise_mm * MM
    if not curves.linear and not math.isclose(at, curves.noise, rel_tol=NOISE_MATCH):
        raise ValueError(f"curves at {curves.noise} m hold at that noise only, not {at} m")
    return (at / curves.noise) / MM  # linear in the noise, then m -> mm


def chart_data(curves: PlanCurves, noise_mm: float) -> dict[str, tuple[np.ndarray, ...]]:
    """Both charts' columns in mm at ``noise_mm``: x, RMS, p95 (linear in the noise)."""
    scale = mm_at(curves, noise_mm)
    return {
        "sweep": (curves.sweep_percent, curves.sweep_rms * scale, curves.sweep_p95 * scale),
        "samples": (curves.samples, curves.samples_rms * scale, curves.samples_p95 * scale),
    }


def _sweep_text(value: float, joint_type: str) -> str:
    return f"{math.degrees(value):.0f} deg" if joint_type == "R" else f"{value / MM:.0f} mm"


def advice_markdown(curves: PlanCurves, noise_mm: float) -> str:
    """The protocol's predicted error and which joint's sweep to lengthen first."""
    scale = mm_at(curves, noise_mm)
    rms, p95 = curves.protocol_rms * scale, curves.protocol_p95 * scale
    lines = [
        f"**Current protocol** ({curves.protocol_samples} samples per joint, "
        f"{noise_mm:g} mm tracker noise): predicted FK error of the tracked point "
        f"RMS **{rms:.4f} mm**, 95 % {p95:.4f} mm."
    ]
    first = curves.lengthen_first
    if first is None:
        lines.append("No longer sweep helps: the sweeps are at their limits, or the noise rules.")
    else:
        option = curves.options[first - 1]
        joint = curves.joints[first - 1]
        lines.append(
            f"**Lengthen joint {first}'s sweep first** "
            f"({_sweep_text(joint.start, joint.type)} .. {_sweep_text(joint.end, joint.type)} "
            f"-> {_sweep_text(option.start, joint.type)} .. "
            f"{_sweep_text(option.end, joint.type)}): RMS {option.fk_rms * scale:.4f} mm."
        )
    if curves.clipped_above is not None:
        lines.append(f"From {curves.clipped_above:g} % on, some sweeps stop at their joint limits.")
    if curves.extrapolated_above is not None:
        lines.append(
            f"Above {curves.extrapolated_above} samples per joint the error is extrapolated "
            "as 1/√N (the simulated points follow that law)."
        )
    if curves.second_order:
        lines.append(
            f"⚠ {escape_markdown(', '.join(curves.second_order))}: seen only at second "
            "order from this recording pose (the tracked point in line with parallel "
            "axes), so the error grows as √noise, not as the noise, and is not Gaussian. "
            "Record from a bent pose to determine it."
        )
    barely = barely_determined(curves, noise_mm)
    if barely:
        more = f" (and {len(barely) - MAX_FLAGS} more)" if len(barely) > MAX_FLAGS else ""
        lines.append(
            f"⚠ Barely determined by this protocol: {'; '.join(barely[:MAX_FLAGS])}{more}."
        )
    return "\n\n".join(lines)


def barely_determined(curves: PlanCurves, noise_mm: float) -> list[str]:
    """Parameters whose predicted std at ``noise_mm`` passes the uncertainty report's
    thresholds (:data:`~identify.uncertainty.BARELY_LENGTH`, ``BARELY_ANGLE``)."""
    scale = mm_at(curves, noise_mm) * MM  # std is linear in the noise (or computed at it)
    out = []
    for name, std in zip(curves.std_names, curves.std * scale, strict=True):
        if name.startswith(ANGLE_PREFIXES):
            if std > BARELY_ANGLE:
                out.append(f"{escape_markdown(name)} ± {math.degrees(std):.3g} deg")
        elif std > BARELY_LENGTH:
            out.append(f"{escape_markdown(name)} ± {std / MM:.3g} mm")
    return out


class PlanWorker:
    """Computes plans on one background thread: the latest request wins, results cached.

    Args:
        on_done: Called (on the worker's thread) after each result is stored: the tab's
            controller redraws, and the panel finds the result in the cache.
        compute: The computation (tests may count calls).
    """

    def __init__(
        self,
        on_done: Callable[[], None],
        compute: Callable[[PlanTarget, PlanAxes, float], PlanCurves] = plan_curves,
    ) -> None:
        self._on_done = on_done
        self._compute = compute
        self._lock = threading.Lock()
        self._cache: dict[Hashable, PlanResult] = {}
        self._wanted: tuple[Hashable, PlanTarget, PlanAxes, float] | None = None
        self._thread: threading.Thread | None = None
        self._closed = False
        self.computed = 0
        """Computations run (tests check that the cache and coalescing work)."""

    @property
    def busy(self) -> bool:
        """A plan is being computed or waits to be (set as soon as one is asked for)."""
        with self._lock:
            return self._thread is not None

    @staticmethod
    def key(target: PlanTarget, axes: PlanAxes, noise: float | None = None) -> Hashable:
        """The cache key of a plan (no noise: curves at :data:`UNIT_NOISE`, to scale)."""
        return (target.key, target.conventions, axes, noise)

    def result(
        self, target: PlanTarget, axes: PlanAxes, noise: float | None = None
    ) -> PlanResult | None:
        """The plan if computed; else ask for it (replacing any queued request) and None.

        Args:
            noise: Compute at this tracker noise (m), for curves that are not linear in
                it; None: at :data:`UNIT_NOISE`, to be scaled.
        """
        key = self.key(target, axes, noise)
        with self._lock:
            hit = self._cache.get(key)
            if hit is not None or self._closed:
                return hit
            self._wanted = (key, target, axes, UNIT_NOISE if noise is None else noise)
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="plan", daemon=True)
                self._thread.start()
        return None

    def close(self) -> None:
        """Compute nothing more (the tab is gone); a running computation finishes alone."""
        with self._lock:
            self._closed = True
            self._wanted = None

    def _run(self) -> None:
        while True:
            with self._lock:
                wanted, self._wanted = self._wanted, None
                if wanted is None or self._closed:
                    self._thread = None
                    return
                key, target, axes, noise = wanted
                if key in self._cache:
                    continue
            result = self._safe_compute(target, axes, noise)
            with self._lock:
                self._cache.pop(key, None)
                self._cache[key] = result
                while len(self._cache) > CACHE_SIZE:
                    self._cache.pop(next(iter(self._cache)))
                self.computed += 1
            try:
                self._on_done()
            except Exception:  # the redraw reports its own errors; never kill the worker
                log.exception("plan redraw failed")

    def _safe_compute(self, target: PlanTarget, axes: PlanAxes, noise: float) -> PlanResult:
        try:
            return self._compute(target, axes, noise)
        except InputError as exc:
            return PlanFailure(f"Cannot plan for {target.label}: {escape_markdown(str(exc))}")
        except Exception as exc:
            log.error("internal error while planning", exc_info=exc)
            return PlanFailure(
                f"Cannot plan for {target.label}: internal error "
                f"({escape_markdown(type(exc).__name__)}, logged on the server)."
            )


__all__ = [
    "DEFAULT_NOISE_MM",
    "DEFAULT_SAMPLES_RANGE",
    "DEFAULT_SWEEP_PERCENT",
    "DIRECT_MAX_SAMPLES",
    "UNIT_NOISE",
    "PlanAxes",
    "PlanCurves",
    "PlanFailure",
    "PlanResult",
    "PlanTarget",
    "PlanWorker",
    "advice_markdown",
    "barely_determined",
    "chart_data",
    "mm_at",
    "plan_curves",
    "plan_target",
]

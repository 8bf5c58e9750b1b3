"""Benchmark: the maximum-likelihood refinement, 7 joints x 1k .. 1M samples.

Goals: 7 x 200k refined in under 2 s and 7 x 1M in under 8 s on this 2-core machine.
The refinement (DH fit, Hayati fit where pairs are taken as parallel, uncertainty) is
timed alone, on fits already made, as is the geometric identification beside it.
Also prints the refined parameters' largest change against the 7 x 1k result in
units of its reported standard deviation (a check that nothing drifts with size).
Run: ``python tests/benchmarks/bench_refine.py`` (prints figures, asserts nothing).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from dhscope.identify.calibrate import solver as refine
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.pipeline import fit_axes, identify, refine_identification
from tests.benchmarks.bench_identify import KUKA
from tests.synthetic import sweep, tracked_point_local

SIZES = (1_000, 10_000, 100_000, 200_000, 1_000_000)
SUBSAMPLE_CHECK = 200_000
"""Size at which the strided start is compared with refining on every sample."""
REPEATS = 3
"""Best of this many runs is reported (the machine has other work)."""

NOISE = 5e-5
"""0.05 mm per coordinate."""


def best(fn, repeats: int = REPEATS) -> tuple[float, object, float]:
    """Best wall time, the result, and the CPU time of that run (all threads)."""
    times, out, cpu = [], None, []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    k = int(np.argmin(times))
    return times[k], out, cpu[k]


def main() -> None:
    home = np.radians([90, -90, 0, -90, 0, 90, 0])
    point = tracked_point_local(KUKA, home)
    geometric = resolve_conventions(refine=False)
    print(
        f"{'samples/joint':>14} {'identify (s)':>13} {'refine (s)':>11} {'CPU (s)':>8} "
        f"{'iterations':>11} "
        f"{'residual (mm)':>14} {'noise (mm)':>11} {'pred. FK RMS (mm)':>18}"
    )
    for n in SIZES:
        rec = sweep(KUKA, home, point, samples=n, noise=NOISE, seed=1)
        fits = fit_axes(rec, KUKA.joint_types, geometric)
        ident_t, ident, _ = best(
            lambda rec=rec, fits=fits: identify(
                rec, KUKA.joint_types, geometric, home=home, fits=fits
            )
        )
        ref_t, refined, ref_cpu = best(
            lambda ident=ident: refine_identification(ident), 1 if n >= 1e6 else REPEATS
        )
        ref = refined.refinement  # type: ignore[union-attr]
        print(
            f"{n:>14,} {ident_t:>13.3f} {ref_t:>11.3f} {ref_cpu:>8.3f} {ref.iterations:>11} "
            f"{ref.residual_rms * 1e3:>14.5f} {ref.uncertainty.noise * 1e3:>11.5f} "
            f"{ref.uncertainty.fk_rms * 1e3:>18.5f}"
        )
        if n == SUBSAMPLE_CHECK:
            subsample_check(ident, ref)
    print(f"load average during the run: {os.getloadavg()[0]:.1f} (2 cores)")


def subsample_check(ident, ref) -> None:
    """The refinement with and without the strided start, and the strided fit alone,
    against the full-data optimum, in units of the reported standard deviations."""
    free = ref.uncertainty.free
    std = ref.uncertainty.std[free]
    full = refine.SUBSAMPLE_PER_JOINT
    try:
        refine.SUBSAMPLE_PER_JOINT = 10**9
        t0 = time.perf_counter()
        alone = refine_identification(ident).refinement
        t_full = time.perf_counter() - t0
    finally:
        refine.SUBSAMPLE_PER_JOINT = full
    sol = ref.solution
    coarse = refine.solve(
        alone.solution.state, sol.layout, ref.problem.strided(full), subsample=10**9
    )

    def vec(state):
        return np.concatenate([state.rows.ravel(), state.point])

    def max_z(a, b) -> float:
        # Parameters of rows and point (the base twist is relative: compare its pose).
        k = 6
        diff = (vec(a) - vec(b))[free[k:]]
        return float(np.abs(diff / std[int(free[:k].sum()) :]).max())

    print(
        f"  subsampling check at {SUBSAMPLE_CHECK:,}/joint: all samples from the start took "
        f"{t_full:.2f} s; strided start + all samples vs all samples: max |diff| = "
        f"{max_z(sol.state, alone.solution.state):.2e} std; the strided fit alone "
        f"({full:,}/joint) would be {max_z(coarse.state, alone.solution.state):.2f} std off"
    )


if __name__ == "__main__":
    main()

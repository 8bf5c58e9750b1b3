"""Benchmark: coverage of the reported uncertainty on simulated correlated noise.

On the all-skew 6R, for AR(1) noise of lag-1 0 .. 0.99 (and a slow drift under white
noise; 200 samples per sweep), and for an error that depends on where along the arc
the arm is (sines of 2-4, 3-6 and 6-12 half-periods per sweep, 400 samples), prints
over many seeds: the RMS of (estimate - truth) / reported std for the gauge-free rows,
the fraction within 1 and 2 std (68 / 95 % if the std is right), the actual FK error
over the predicted one, and over what the AR(1) covariance alone and the white-noise
model would have predicted (the reported one is the larger of the AR(1) and the block
jackknife's in every direction). Then, where the paper's recordings are present, the
repeat test on SAWYER1 and KUKA split into alternate segments (2 .. 12 per sweep):
the two halves' FK difference over what their reports predict (their noise share, as
``dhscope compare --split``), and the root mean square of those ratios.
Run: ``python tests/benchmarks/bench_coverage.py [seeds]`` (prints figures, asserts nothing).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from dhscope.identify.api import identify_recording
from dhscope.identify.calibrate.compare import compare_identifications, split_recording
from dhscope.identify.calibrate.solver import point_world, state_from_table
from dhscope.identify.calibrate.uncertainty import random_configurations
from dhscope.identify.forms.kinematics import end_pose
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.recording import Recording
from dhscope.identify.pipeline import identify
from tests.correlated_noise import correlated_sweep, ripple_sweep, standstill_sweep
from tests.test_refine import HOME6, run, skew_6r

CASES = ((0.0, 0.0), (0.5, 0.0), (0.8, 0.0), (0.9, 0.0), (0.95, 0.0), (0.99, 1e-4))
"""(lag-1, white noise std added (m)) per case; the AR(1) part has 0.1 mm marginal std."""

RIPPLES = ((2, 3, 4), (3, 4, 5, 6), (6, 8, 10, 12))
"""Half-periods per sweep of the along-the-arc error cases (0.05 mm each, 0.02 mm white)."""

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "faria2019"


def ar1_recording(rho: float, white: float) -> Callable[[int], Recording]:
    def make(seed: int) -> Recording:
        return correlated_sweep(skew_6r(), HOME6, rho=rho, noise=1e-4, white=white, seed=seed)[0]

    return make


def ripple_recording(modes: tuple[int, ...]) -> Callable[[int], Recording]:
    def make(seed: int) -> Recording:
        return ripple_sweep(skew_6r(), HOME6, modes=modes, amplitude=5e-5, white=2e-5, seed=seed)

    return make


def standstill_recording(repeats: int) -> Callable[[int], Recording]:
    """White 0.05 mm noise, 6 x 200 samples, each sweep starting and ending with
    ``repeats`` copies of its first and last reading (a stopped controller's)."""

    def make(seed: int) -> Recording:
        return standstill_sweep(skew_6r(), HOME6, repeats=repeats, noise=5e-5, seed=seed)

    return make


def coverage(label: str, make: Callable[[int], Recording], seeds: int) -> str:
    table, home = skew_6r(), HOME6
    exact, point = run(table, home, noise=0.0, samples=200)
    truth = exact.table.as_array()
    q = random_configurations(table.joint_types, 200, seed=9)
    want = (end_pose(table, q) @ np.append(point, 1.0))[:, :3]
    conv = resolve_conventions()
    z, act, pred, pred_ar1, pred_white = [], [], [], [], []
    geometric = 0
    start = time.perf_counter()
    for seed in range(seeds):
        ident = identify(make(seed), table.joint_types, conv, home=home)
        ref = ident.refinement
        if ref is None:  # the held-out validation kept the geometric identification
            geometric += 1
            continue
        assert ref.uncertainty.noise_model is not None
        model = ref.uncertainty.noise_model
        rows = ident.table.as_array()
        for i in range(2, 6):
            std = ref.row_std(i)
            for k, name in enumerate(("a", "alpha", "d", "theta")):
                d = rows[i - 1, k] - truth[i - 1, k]
                if name in ("alpha", "theta"):
                    d = math.remainder(d, 2 * math.pi)
                z.append(d / std[name])
        st = state_from_table(ident.table, np.zeros(table.n), ref.tracked_point)
        err = np.linalg.norm(point_world(st, q, table.joint_types) - want, axis=1)
        act.append(float((err**2).mean()))
        pred.append(ref.uncertainty.fk_rms**2)
        ar1 = model.fk_rms_ar1 if model.kind == "ar1" else ref.uncertainty.fk_rms
        pred_ar1.append(ar1**2)
        pred_white.append(model.fk_rms_white**2)
    za = np.asarray(z)
    return (
        f"{label}: z RMS {np.sqrt((za**2).mean()):5.2f}, "
        f"within 1 std {np.mean(np.abs(za) < 1):4.0%}, 2 std {np.mean(np.abs(za) < 2):4.0%}; "
        f"FK actual/predicted {math.sqrt(np.mean(act) / np.mean(pred)):4.2f} "
        f"(AR(1) alone: {math.sqrt(np.mean(act) / np.mean(pred_ar1)):4.2f}, "
        f"white model: {math.sqrt(np.mean(act) / np.mean(pred_white)):4.2f}); "
        f"{(time.perf_counter() - start) / seeds:.2f} s per seed"
        + (f"; {geometric} seeds kept the geometric identification (no std)" if geometric else "")
    )


def repeat_test(folder: str, robot: str, segments: int) -> tuple[float, str]:
    first, second = split_recording(read_recording([DATA / folder]), segments)
    a, b = (identify_recording(h, robot=robot) for h in (first, second))
    cmp = compare_identifications(a, b, shared_poses=True)
    kept = "/".join(i.validation.chosen if i.validation else "unvalidated" for i in (a, b))
    return cmp.ratio, f"{folder} in {segments} segments ({kept}): {cmp.summary}"


def main() -> None:
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 40
    print(f"coverage over {seeds} seeds (all-skew 6R, 6 x 200 samples, AR(1) 0.1 mm):")
    for rho, white in CASES:
        label = f"lag-1 {rho:4.2f} white {white * 1e3:.2f} mm"
        print("  " + coverage(label, ar1_recording(rho, white), seeds), flush=True)
    print("an error along the arc (6 x 400 samples, 0.05 mm per mode, 0.02 mm white):")
    for modes in RIPPLES:
        label = f"half-periods {','.join(map(str, modes)):>10}"
        print("  " + coverage(label, ripple_recording(modes), seeds), flush=True)
    print("standstills (white 0.05 mm, 6 x 200 samples, repeated readings at both ends):")
    for repeats in (20, 100):
        label = f"{repeats:3d} repeats at each end"
        print("  " + coverage(label, standstill_recording(repeats), seeds), flush=True)
    if DATA.is_dir():
        print("repeat test on the paper's real recordings:")
        for folder, robot in (("SAWYER1", "sawyer"), ("KUKA", "kuka")):
            ratios = []
            for segments in (2, 4, 6, 8, 10, 12):
                ratio, line = repeat_test(folder, robot, segments)
                ratios.append(ratio)
                print("  " + line, flush=True)
            rms = math.sqrt(float(np.mean(np.square(ratios))))
            print(f"  {folder}: root mean square of the ratios over the splits {rms:.2f}")


if __name__ == "__main__":
    main()

"""Benchmark: coverage of the reported uncertainty on simulated correlated noise.

For AR(1) noise of lag-1 0 .. 0.99 (and a slow drift under white noise) on the
all-skew 6R, 200 samples per sweep, prints over many seeds: the RMS of (estimate -
truth) / reported std for the gauge-free rows, the fraction within 1 and 2 std (68 /
95 % if the std is right), the actual FK error over the predicted one, and over what
the white-noise model would have predicted. Then, where the paper's recordings are
present, the repeat test on SAWYER1 and KUKA split into alternate segments (4, 6, 8
per sweep): the two halves' FK difference over what their reports predict.
Run: ``python tests/benchmarks/bench_coverage.py [seeds]`` (prints figures, asserts nothing).
"""

from __future__ import annotations

import math
import sys
import time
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
from dhscope.identify.pipeline import identify
from tests.correlated_noise import correlated_sweep
from tests.test_refine import HOME6, run, skew_6r

CASES = ((0.0, 0.0), (0.5, 0.0), (0.8, 0.0), (0.9, 0.0), (0.95, 0.0), (0.99, 1e-4))
"""(lag-1, white noise std added (m)) per case; the AR(1) part has 0.1 mm marginal std."""

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "faria2019"


def coverage(rho: float, white: float, seeds: int) -> str:
    table, home = skew_6r(), HOME6
    exact, point = run(table, home, noise=0.0, samples=200)
    truth = exact.table.as_array()
    q = random_configurations(table.joint_types, 200, seed=9)
    want = (end_pose(table, q) @ np.append(point, 1.0))[:, :3]
    conv = resolve_conventions()
    z, act, pred, pred_white = [], [], [], []
    start = time.perf_counter()
    for seed in range(seeds):
        rec, _ = correlated_sweep(table, home, rho=rho, noise=1e-4, white=white, seed=seed)
        ident = identify(rec, table.joint_types, conv, home=home)
        ref = ident.refinement
        assert ref is not None and ref.uncertainty.noise_model is not None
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
        pred_white.append(ref.uncertainty.noise_model.fk_rms_white**2)
    za = np.asarray(z)
    return (
        f"lag-1 {rho:4.2f} white {white * 1e3:.2f} mm: z RMS {np.sqrt((za**2).mean()):5.2f}, "
        f"within 1 std {np.mean(np.abs(za) < 1):4.0%}, 2 std {np.mean(np.abs(za) < 2):4.0%}; "
        f"FK actual/predicted {math.sqrt(np.mean(act) / np.mean(pred)):4.2f} "
        f"(white model: {math.sqrt(np.mean(act) / np.mean(pred_white)):4.2f}); "
        f"{(time.perf_counter() - start) / seeds:.2f} s per seed"
    )


def repeat_test(folder: str, robot: str, segments: int) -> str:
    first, second = split_recording(read_recording([DATA / folder]), segments)
    a, b = (identify_recording(h, robot=robot) for h in (first, second))
    cmp = compare_identifications(a, b)
    whites = [
        i.refinement.uncertainty.noise_model.fk_rms_white
        for i in (a, b)
        if i.refinement is not None and i.refinement.uncertainty.noise_model is not None
    ]
    white = math.hypot(*whites) if len(whites) == 2 else 0.0
    said = f"{cmp.fk_difference_rms / white:.1f}x" if white > 0 else "n/a"
    kept = "/".join(i.validation.chosen if i.validation else "unvalidated" for i in (a, b))
    return f"{folder} in {segments} segments ({kept}): {cmp.summary}; white-noise reports: {said}"


def main() -> None:
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 40
    print(f"coverage over {seeds} seeds (all-skew 6R, 6 x 200 samples, AR(1) 0.1 mm):")
    for rho, white in CASES:
        print("  " + coverage(rho, white, seeds))
    if DATA.is_dir():
        print("repeat test on the paper's real recordings:")
        for folder, robot in (("SAWYER1", "sawyer"), ("KUKA", "kuka")):
            for segments in (4, 6, 8):
                print("  " + repeat_test(folder, robot, segments))


if __name__ == "__main__":
    main()

"""Benchmark: the known-joint-value calibration of a take with its joint log.

An all-skew 6R jogged one joint at a time (tests/test_inputs.py's SKEW6, 0.05 mm
noise), its log at a quarter of the tracker's rate, at 100 Hz and 1 kHz (3k and 31k
samples). Prints the CPU time of the whole identification (its forked validation
folds' too) and of the known-joint step alone (best of REPEATS), its iterations, and the
tracked point's FK RMS against the truth for the sweep geometry and the known joint
values.
Run: ``python tests/benchmarks/bench_known_joints.py`` (prints figures, asserts nothing).
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from dhscope.identify.calibrate.solver import point_world, state_from_table
from dhscope.identify.forked import cpu_seconds
from dhscope.identify.geometry.conventions import RECOMMENDED
from dhscope.identify.io.recording import JointLog, JointRecording, Recording
from dhscope.identify.io.segment import split_recording
from dhscope.identify.pipeline import calibrate_with_joint_values, identify
from dhscope.identify.simulate.continuous_take import simulate_take
from tests.test_inputs import SKEW6, SKEW6_HOME, TRACKED_POINT, _one_way_first, _robot

RATES = (100.0, 1000.0)
"""Tracker rates (Hz)."""
LOG_EVERY = 4
"""The controller logs every LOG_EVERY-th tracker sample."""
REPEATS = 3
"""Best of this many runs (the machine has other work)."""
NOISE = 5e-5
"""0.05 mm per coordinate."""


def _fk_rms(table, point) -> float:
    q = np.random.default_rng(7).uniform(-math.pi, math.pi, (500, 6))
    got = point_world(state_from_table(table, np.zeros(6), point), q, "RRRRRR")
    truth = point_world(state_from_table(SKEW6, np.zeros(6), TRACKED_POINT), q, "RRRRRR")
    return math.sqrt(float((np.linalg.norm(got - truth, axis=1) ** 2).mean()))


def main() -> None:
    robot = _robot(SKEW6, SKEW6_HOME, "skew6")
    for rate in RATES:
        take = simulate_take(robot, noise=NOISE, sweeps=_one_way_first(robot), seed=1, rate=rate)
        rec = Recording((JointRecording(take.points, "take", times=take.times),))
        log = JointLog(take.times[::LOG_EVERY] + 3.0, take.q[::LOG_EVERY], "log")
        cut, _ = split_recording(rec, "RRRRRR", log)
        whole, step = math.inf, math.inf
        for _ in range(REPEATS):
            t0 = cpu_seconds()
            ident = identify(cut, "RRRRRR", RECOMMENDED, home=SKEW6_HOME)
            whole = min(whole, cpu_seconds() - t0)
            before = replace(ident, known_joints=None)
            t0 = cpu_seconds()
            calibrate_with_joint_values(before, cut)
            step = min(step, cpu_seconds() - t0)
        cal, ref = ident.known_joints, ident.refinement
        assert cal is not None and ref is not None
        print(
            f"{rate:5.0f} Hz, {cal.samples} samples: identify {whole:.2f} s CPU, known-joint "
            f"step {step:.2f} s CPU ({cal.iterations} iterations); FK RMS vs truth: sweep "
            f"geometry {_fk_rms(ref.table, ref.tracked_point) * 1e3:.4f} mm, known joints "
            f"{_fk_rms(cal.table, cal.tracked_point) * 1e3:.4f} mm"
        )


if __name__ == "__main__":
    main()

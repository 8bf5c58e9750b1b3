"""What settling out-and-back axis signs by the nominal costs (``identify/geometry/axis_signs.py``).

Run from the repository root (prints, asserts nothing)::

    python tests/benchmarks/bench_axis_signs.py

A take that goes out and back by equal amounts (home -> +60 deg -> home) leaves every
joint's sign open; the nominal's axes are then fitted to the measured ones for each of
the 2^n sign choices. Prints, best of a few runs, the wall-clock time of the fit of the
axes alone (``fit_axes``) and of the sign settle after it, for the UR3 (parallel axes)
and the iiwa7 (seven joints: 128 choices), and the number of choices tried.
"""

from __future__ import annotations

import math
import time

from dhscope.identify.api import API_NAMES
from dhscope.identify.geometry.conventions import RECOMMENDED
from dhscope.identify.inputs import StatedInputs, settle_inputs, settle_signs
from dhscope.identify.io.recording import JointRecording, Recording
from dhscope.identify.io.robots import load_robot
from dhscope.identify.pipeline import fit_axes
from dhscope.identify.simulate.continuous_take import simulate_take

NOISE = 1e-5
"""Tracker noise per coordinate (m): low enough for the iiwa7's seventh joint, whose
tracked point is 5 mm off its axis, to fit on a 60 deg arc (its cost is the subject)."""

RUNS = 3
"""Best of this many runs."""


def _best(fn) -> float:
    times = []
    for _ in range(RUNS):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    for name in ("ur3", "iiwa7"):
        robot = load_robot(name)
        step = {"R": math.radians(60.0), "P": 0.08}
        sweeps = [(j.home, j.home + step[j.type]) for j in robot.joints]
        take = simulate_take(robot, noise=NOISE, sweeps=sweeps, seed=1)
        rec = Recording((JointRecording(take.points, "take", times=take.times),))
        settled = settle_inputs(rec, StatedInputs(robot=robot), API_NAMES)
        fits = fit_axes(settled.recording, robot.joint_types, RECOMMENDED)
        settle_signs(settled, fits)  # scipy's first import is not the settle's cost
        fit_s = _best(lambda s=settled, t=robot.joint_types: fit_axes(s.recording, t, RECOMMENDED))
        sign_s = _best(lambda s=settled, f=fits: settle_signs(s, f))
        print(
            f"{name}: {robot.n} joints, {2**robot.n} sign choices: fit_axes {fit_s * 1e3:.0f} ms, "
            f"sign settle {sign_s * 1e3:.0f} ms"
        )


if __name__ == "__main__":
    main()

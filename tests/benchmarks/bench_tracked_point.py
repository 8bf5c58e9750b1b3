"""Benchmark: choosing the tracked point at the recording pose, 2 and 6 joints, 200 .. 1M samples.

The robots: a planar 2R arm (two candidates), a 2R arm whose two axes are one
(identical: every point of one circle is a candidate) and the UR3.

The search (every point the loci meet at, polished at once, each tested against the
sweeps) runs once per identification, on fits already made; the recording pose's hints
are computed only when the sweeps cannot decide (timed apart here).
Goal: well under the fits' own cost (tens of ms at 1M samples per joint). Prints the
time, the candidates found and what chose; asserts nothing.
Run: ``python tests/benchmarks/bench_tracked_point.py``.
"""

from __future__ import annotations

import math
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from dhscope.identify.forms.dh import DHRow, DHTable
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.geometry.tracked_point import locate_tracked_point, pose_hints
from dhscope.identify.io.robots import RobotJoint, dh_robot, load_robot
from dhscope.identify.pipeline import fit_axes
from dhscope.identify.simulate.recordings import simulate

SIZES = (200, 20_000, 1_000_000)
"""Samples per joint."""

REPEATS = 5
"""Best of this many runs is reported (the machine has other work)."""

NOISE = 5e-5
"""0.05 mm per coordinate."""


def swept_2r(table: DHTable):
    """A 2R robot of ``table`` recorded at joints (0.3, 0.7) rad, +-60 deg sweeps."""
    half = math.radians(60)
    joints = tuple(
        RobotJoint(f"j{i}", "R", -math.pi, math.pi, q, q - half, q + half)
        for i, q in ((1, 0.3), (2, 0.7))
    )
    return dh_robot(table, joints=joints)


def planar_2r():
    """1 m + 1 m planar arm, elbow bent 40 deg, +-60 deg sweeps: two candidates."""
    return swept_2r(DHTable((DHRow(1.0, 0, 0, 0), DHRow(1.0, 0, 0, 0)), "RR"))


def coaxial_2r():
    """Two revolute joints on one axis (an identical pair: a = alpha = d = 0), the tracked
    point 0.3 m off it, recorded without noise: both loci are one circle, and every point
    of it meets them both (hundreds of candidates: the case whose pairwise merging took
    seconds). With noise the two fitted circles cross at two points instead."""
    return swept_2r(DHTable((DHRow(0.0, 0, 0, 0), DHRow(0.3, 0, 0.1, 0)), "RR"))


def main() -> None:
    conv = resolve_conventions("recommended")
    print(f"{'robot':>8} {'samples':>9} {'locate (ms)':>12} {'hints (ms)':>11}  candidates, by")
    robots = (
        ("2R", planar_2r(), NOISE),
        ("coaxial", coaxial_2r(), 0.0),
        ("ur3", load_robot("ur3"), NOISE),
    )
    for name, robot, noise in robots:
        for size in SIZES:
            rec = simulate(robot, samples=size, noise=noise, seed=1)
            fits = fit_axes(rec, robot.joint_types, conv)
            home = np.asarray(robot.home, dtype=float)
            times, hint_times = [], []
            for _ in range(REPEATS):
                t0 = time.perf_counter()
                hints = pose_hints(rec, fits, home)
                t1 = time.perf_counter()
                choice = locate_tracked_point(fits, (), partial(list, hints))
                t2 = time.perf_counter()
                hint_times.append(t1 - t0)
                times.append(t2 - t1)
            print(
                f"{name:>8} {size:>9} {min(times) * 1e3:>12.1f} {min(hint_times) * 1e3:>11.1f}"
                f"  {len(choice.candidates)}, {choice.evidence}"
            )


if __name__ == "__main__":
    main()

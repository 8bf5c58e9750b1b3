"""Recordings as labs keep them: what each way of handing them over costs and gives.

Run from the repository root (prints, asserts nothing; tests/test_lab_recordings.py
holds the checks)::

    python tests/benchmarks/bench_lab_recordings.py

Prints, for a simulated UR3 (0.05 mm noise): the FK error against the nominal
(the recommended identification, refined) of a folder of each tracker format and its ratio to the
plain-CSV folder of the same points; and for one continuous take, the FK error of
``take.csv --joint-log joints.csv`` and of the same take as ROS 1, ROS 2 sqlite3 and
MCAP bags (PoseStamped and /tf), with the bag's read time (wall clock, best of 3).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # tests/ importable

import numpy as np

from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.robots import load_robot
from dhscope.identify.io.segment import split_recording
from dhscope.identify.simulate.continuous_take import simulate_take
from dhscope.identify.simulate.recordings import simulate
from tests import ros_bags
from tests import test_lab_recordings as lab

RUNS = 3
"""Reads timed per bag (the best is printed)."""


def folders(root: Path) -> None:
    robot = load_robot("ur3")
    rec = simulate(robot, samples=300, noise=lab.NOISE, seed=11)
    plain = root / "plain"
    plain.mkdir()
    for j, joint in enumerate(rec.joints, start=1):
        t = np.arange(len(joint.points)) * 0.01
        rows = np.column_stack([t, joint.points * 1000.0])
        np.savetxt(plain / f"j{j}.csv", rows, delimiter=",", fmt="%.6f", header="t,x,y,z")
    want = lab._fk(read_recording([plain], units="mm"), robot)
    print(f"{'plain CSV folder':24s} FK max {want * 1e3:.5f} mm")
    for fmt, (suffix, write) in lab.WRITERS.items():
        folder = root / fmt
        folder.mkdir()
        for j, joint in enumerate(rec.joints, start=1):
            write(folder / f"j{j}{suffix}", np.arange(len(joint.points)) * 0.01, joint.points)
        got = lab._fk(read_recording([folder]), robot)
        print(f"{fmt + ' folder':24s} FK max {got * 1e3:.5f} mm  x{got / want:.4f}")


def bags(root: Path) -> None:
    robot = load_robot("ur3")
    sim = simulate_take(robot, noise=lab.NOISE, rotation_noise=lab.ROTATION_NOISE, seed=5)
    take_csv, joints_csv = lab._write_plain_take(root, sim, pose=True)
    cut, _ = split_recording(read_recording([take_csv]), robot.joint_types, joints_csv)
    want = lab._fk(cut, robot)
    print(f"{'take.csv + joints.csv':24s} FK max {want * 1e3:.5f} mm")
    for fmt in lab.BAG_FORMATS:
        for pose in ("pose", "tf"):
            path = root / (f"{fmt}_{pose}" + (".bag" if fmt == "ros1" else ""))
            ros_bags.write_bag(
                path,
                fmt,
                sim.times,
                sim.points,
                sim.quaternions,
                sim.q,
                robot.joint_names,
                pose=pose,
                extra_tf_children=("base_link",) if pose == "tf" else (),
            )
            marker = "tool" if pose == "tf" else None
            best = np.inf
            for _ in range(RUNS):
                start = time.perf_counter()
                rec = read_recording([path], marker=marker)
                best = min(best, time.perf_counter() - start)
            got = lab._fk(rec, robot, split=True)
            print(
                f"{fmt + ' ' + pose + ' bag':24s} FK max {got * 1e3:.5f} mm  x{got / want:.4f}"
                f"  read {best:.2f} s ({len(sim.times)} poses)"
            )


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "f").mkdir()
        (root / "b").mkdir()
        folders(root / "f")
        bags(root / "b")


if __name__ == "__main__":
    main()

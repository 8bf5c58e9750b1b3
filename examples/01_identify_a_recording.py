"""Identify the DH table of a recording: simulate the UR3 by the paper's protocol, then
identify it as ``dhscope identify --robot ur3`` would, and compare with the datasheet.

Run: ``python examples/01_identify_a_recording.py``
"""

from __future__ import annotations

import math

from dhscope import identify_recording, load_robot, simulate


def main() -> None:
    robot = load_robot("ur3")
    # 0.05 mm of tracker noise per coordinate, the paper's sweeps, one fixed seed
    recording = simulate(robot, noise=5e-5, seed=1)
    ident = identify_recording(recording, robot="ur3")
    print("joint        a (mm)   alpha (deg)      d (mm)   theta (deg)")
    for i, row in enumerate(ident.table.rows, start=1):
        print(
            f"{i:5d} {row.a * 1e3:13.3f} {math.degrees(row.alpha):13.3f}"
            f" {row.d * 1e3:11.3f} {math.degrees(row.theta):13.3f}"
        )
    cmp = ident.comparison
    if cmp is not None:
        print(
            "forward kinematics against the datasheet: "
            f"RMS {cmp.fk_rms * 1e3:.3f} mm, max {cmp.fk_max * 1e3:.3f} mm"
        )
    for warning in ident.warnings:
        print("warning:", warning)


if __name__ == "__main__":
    main()

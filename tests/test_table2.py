"""The paper preset reproduces the paper's Table II from its public recordings.

Truth: Table II as printed in the paper (../shared/data/faria2019/README.md has
the same rows). Every row, every parameter, to 0.002 mm / 0.002 deg.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from identify.conventions import PAPER
from identify.pipeline import identify
from identify.readers import read_recording

TOL_MM = 0.002
TOL_DEG = 0.002

# robot folder: joint types, initial positions (deg; mm for prismatic), tracked offsets (m)
PROTOCOL = {
    "ABB": ("RRRRRR", [0, 0, 0, 0, 0, 0], {}),
    "UR3": ("RRRRRR", [0, 0, -90, 0, 90, 0], {}),
    "MICO": ("RRRRRR", [0, 90, 90, 0, 0, 0], {}),
    "COBRA": ("RRPR", [0, 0, 0, 0], {3: np.array([0.1, 0.0, 0.0])}),
    "KUKA": ("RRRRRRR", [90, -90, 0, -90, 0, 90, 0], {}),
    "SAWYER1": ("RRRRRRR", [90, -90, 0, -90, 0, 90, 0], {}),
}

# Table II: a (mm), alpha (deg), d (mm), theta (deg)
TABLE_II = {
    "ABB": [
        (70.0007, 90.0000, 352.1216, 0.0000),
        (359.9906, 0.0000, -0.0525, 90.0006),
        (0.0622, 89.9765, -0.1640, 0.0000),
        (-0.0985, -89.9765, 379.9459, 0.0000),
        (0.0657, 89.9785, -0.0005, 0.0000),
        (-0.0112, 0.0000, 65.0010, 0.0000),
    ],
    "UR3": [
        (0.0853, -90.0221, 152.0021, 0.0000),
        (243.3269, 0.0008, 112.3699, 0.1516),
        (213.4347, -0.0056, -0.0344, -0.0200),
        (-0.0218, -90.0030, 0.0483, 0.0000),
        (0.0167, -89.9977, 85.3869, -179.9813),
        (0.0000, 0.0000, 81.7164, 0.0000),
    ],
    "MICO": [
        (-0.0306, -90.0016, 275.4593, 0.0000),
        (290.0117, 179.9931, 118.0541, -89.9911),
        (-0.0326, 90.0137, 111.0306, -90.0000),
        (0.1422, -59.9959, -166.1171, 0.0000),
        (-0.1094, -60.0130, -85.4399, 0.0000),
        (-0.0002, 0.0000, -42.7119, 0.0000),
    ],
    "COBRA": [
        (399.9868, 0.0001, 204.9906, 0.0012),
        (249.9857, 0.0274, -0.0001, -0.0045),
        (0.0000, -0.0355, 0.0000, 0.0000),
        (0.0253, 0.0000, 0.0091, 0.0000),
    ],
    "KUKA": [
        (0.0001, -90.0002, 339.9918, 0.0001),
        (0.0128, 90.0004, 0.0002, -0.0011),
        (0.0002, 89.9993, 399.9947, 0.0000),
        (0.0005, -89.9997, -0.0074, -0.0003),
        (0.0333, -90.0002, 399.9951, 0.0000),
        (-0.0107, 89.9942, -0.0144, 0.0008),
        (0.0000, 0.0000, 126.0081, 0.0000),
    ],
    "SAWYER1": [
        (80.2571, -89.8740, 316.2051, -0.1954),
        (0.0573, 89.9338, 192.6113, 90.0000),
        (-0.4088, -89.9007, 399.8220, 0.0000),
        (0.1744, 89.9926, -168.8476, 0.0229),
        (-0.7611, -90.0842, 400.1897, 0.0000),
        (-0.1449, 89.6653, 135.8429, -0.0396),
        (0.0000, 0.0000, 132.6210, 0.0000),
    ],
}


def identify_paper(folder, robot: str):
    joint_types, home_deg, offsets = PROTOCOL[robot]
    files = [folder / robot / f"j{j}.csv" for j in range(1, len(joint_types) + 1)]
    recording = read_recording(files)
    home = np.array(
        [
            math.radians(v) if t == "R" else v * 1e-3
            for v, t in zip(home_deg, joint_types, strict=True)
        ]
    )
    return identify(recording, joint_types, PAPER, home=home, tracked_offsets=offsets)


@pytest.mark.parametrize("robot", list(TABLE_II))
def test_paper_preset_reproduces_table_ii(faria_data, robot):
    ident = identify_paper(faria_data, robot)
    got = ident.table.as_array()
    expected = np.array(TABLE_II[robot])
    assert got.shape == expected.shape
    for i, (row, want) in enumerate(zip(got, expected, strict=True), start=1):
        a, alpha, d, theta = row[0] * 1e3, math.degrees(row[1]), row[2] * 1e3, math.degrees(row[3])
        msg = f"{robot} row {i}: got {a:.4f} {alpha:.4f} {d:.4f} {theta:.4f}, Table II {want}"
        assert abs(a - want[0]) <= TOL_MM, msg
        assert abs(math.remainder(alpha - want[1], 360)) <= TOL_DEG, msg
        assert abs(d - want[2]) <= TOL_MM, msg
        assert abs(math.remainder(theta - want[3], 360)) <= TOL_DEG, msg


def test_table_ii_shows_the_parallel_ambiguity_the_paper_reports(faria_data):
    """UR3: d2 = +112 mm where the nominal has 0, d4 = 0 where it has 112.35 mm."""
    ident = identify_paper(faria_data, "UR3")
    d = ident.table.as_array()[:, 2]
    assert d[1] == pytest.approx(0.1124, abs=1e-3)
    assert d[3] == pytest.approx(0.0, abs=1e-3)
    # The offset moved, it did not vanish: d2 + d3 + d4 is the nominal d4 (datasheet 112.35 mm).
    assert d[1] + d[2] + d[3] == pytest.approx(0.11235, abs=0.5e-3)
    kinds = [r.kind for r in ident.relations]
    assert kinds == ["intersecting", "parallel", "parallel", "intersecting", "intersecting"]


BUNDLED = {
    "ABB": "irb140",
    "UR3": "ur3",
    "MICO": "mico",
    "COBRA": "cobra650",
    "KUKA": "iiwa7",
    "SAWYER1": "sawyer",
}


@pytest.mark.parametrize("robot", list(BUNDLED))
def test_recommended_with_the_nominal_has_no_jumps_or_flips(faria_data, robot):
    """Table II's 112 mm d jumps and 180 deg flips are convention, not measurement:
    with every free choice following the datasheet, each parameter lands near it."""
    from identify.conventions import resolve_conventions
    from identify.robots import load_robot

    model = load_robot(BUNDLED[robot])
    ident = identify(
        read_recording([faria_data / robot]),
        model.joint_types,
        resolve_conventions(has_nominal=True),
        home=model.home,
        nominal=model.dh,
        tracked_offsets=model.tracked_offsets,
    )
    assert ident.comparison is not None
    diff = ident.comparison.difference
    # Real robots (KUKA, Sawyer) and simulator noise: within a millimetre and 0.5 deg.
    assert np.abs(diff[:, [0, 2]]).max() < 1e-3
    assert np.abs(diff[:, [1, 3]]).max() < math.radians(0.5)

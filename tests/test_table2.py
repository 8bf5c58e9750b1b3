"""The paper preset reproduces the paper's Table II from its public recordings.

Truth: Table II as printed in the paper (../shared/data/faria2019/README.md has
the same rows). Every row, every parameter, to 0.002 mm / 0.002 deg.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dhscope.identify.geometry.conventions import PAPER
from dhscope.identify.io.readers import read_recording
from dhscope.identify.pipeline import identify
from tests.paper_data import PROTOCOL, TABLE_II, TOL_DEG, TOL_MM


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
    from dhscope.identify.geometry.conventions import resolve_conventions
    from dhscope.identify.io.robots import load_robot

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

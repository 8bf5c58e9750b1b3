"""Hardening of the identification: silent approximations become exact or warned.

Truth: simulated chains (tests.synthetic) with the small assembly errors real arms
have, and the paper's recordings where the paper's behaviour must be kept.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.geometry.lines import PluckerLine, intersection_paper
from dhscope.identify.io.readers import read_recording
from dhscope.identify.pipeline import identify
from tests.synthetic import (
    COBRA_LIKE,
    STANFORD,
    fk_error,
    pose,
    pose_error,
    sweep,
    tracked_point_local,
)
from tests.test_identify_synthetic import NOISE_FREE_FK, random_q


def tilted(truth: DHTable, row: int, tilt_deg: float, offset: float = 0.0) -> DHTable:
    """``truth`` with row ``row`` (0-based) twisted by ``tilt_deg`` and shifted by ``offset`` m."""
    arr = truth.as_array().copy()
    arr[row, 1] += math.radians(tilt_deg)
    arr[row, 0] += offset
    return DHTable.from_array(arr, truth.joint_types, truth.base)


CASES = [
    (STANFORD, 2, 0.05, 0.0),
    (STANFORD, 2, 0.2, 0.0),
    (STANFORD, 2, 0.4, 0.0),
    (COBRA_LIKE, 2, 0.3, 0.0),
    (COBRA_LIKE, 2, 0.1, 0.2e-3),  # skew: tilted and 0.2 mm apart, still "identical"
]


@pytest.mark.parametrize(("truth", "row", "tilt", "offset"), CASES)
def test_nearly_identical_axes_identify_exactly_and_are_diagnosed(truth, row, tilt, offset):
    """Before: a 0.05-0.4 deg tilt of the Stanford arm's prismatic axis was snapped
    away without a word (1-8 mm off, noise-free)."""
    table = tilted(truth, row, tilt, offset)
    home = np.array([0.3 if t == "R" else 0.05 for t in table.joint_types])
    point = tracked_point_local(table, home)
    rec = sweep(table, home, point)
    ident = identify(rec, table.joint_types, resolve_conventions(), home=home)
    assert ident.relations[row].kind == "identical"
    q = random_q(table, np.random.default_rng(0))
    assert fk_error(ident.table, table, home, q, point) < NOISE_FREE_FK
    assert pose_error(ident.table, table, home, q) < NOISE_FREE_FK
    pair = f"axes {row + 1}-{row + 2}: nearly identical"
    said = [w for w in ident.warnings if w.startswith(pair)]
    assert len(said) == 1 and f"{tilt:.3f} deg" in said[0] and "would move the end up to" in said[0]


def test_snapping_says_what_it_costs():
    """The paper's snapping (copy_previous_x) is kept, but says how far off it puts the end."""
    table = tilted(STANFORD, 2, 0.2)
    home = np.array([0.3 if t == "R" else 0.05 for t in table.joint_types])
    point = tracked_point_local(table, home)
    rec = sweep(table, home, point)
    ident = identify(rec, table.joint_types, resolve_conventions(copy_previous_x=True), home=home)
    q = random_q(table, np.random.default_rng(0))
    err = fk_error(ident.table, table, home, q, point)
    assert err > 1e-3  # the snap really moves the robot: 0.2 deg over ~0.5 m
    (said,) = [w for w in ident.warnings if "snapped onto one line" in w]
    cost_mm = float(said.split("up to ")[1].split(" mm")[0])
    # The cost is measured on frame n and points 0.1 m off it; the tracked point is
    # within a few cm of those: the same order of magnitude.
    assert 0.3 < cost_mm / (err * 1e3) < 3


def test_exactly_identical_axes_stay_one_line():
    """COBRA-like axes 3-4 are one line by design: no tilt to follow, no warning."""
    home = np.array([0.2, 0.3, 0.05, 0.1])
    point = tracked_point_local(COBRA_LIKE, home)
    ident = identify(sweep(COBRA_LIKE, home, point), "RRPR", resolve_conventions(), home=home)
    assert ident.relations[2].kind == "identical"
    assert not [w for w in ident.warnings if "nearly identical" in w]
    assert ident.table.rows[2].theta == pytest.approx(0.0, abs=1e-9)


def test_paper_base_warns_when_axis_1_is_not_the_base_z():
    """The identity base (paper) is kept, but a moved base is said, with numbers."""
    table = DHTable(STANFORD.rows, STANFORD.joint_types, pose(0.0, math.radians(3), 0, (0.2, 0, 0)))
    home = np.array([0.3 if t == "R" else 0.05 for t in table.joint_types])
    point = tracked_point_local(table, home)
    rec = sweep(table, home, point)
    paper = identify(rec, table.joint_types, resolve_conventions("paper"), home=home)
    (said,) = [w for w in paper.warnings if "frame 0 is the base frame" in w]
    assert "3.00 deg from the base z" in said and "--base-frame computed" in said
    distance_mm = float(said.split("passes ")[1].split(" mm")[0])
    axis1_point = np.array([0.2, 0, 0])  # axis 1 through the base's origin, tilted about y
    assert distance_mm == pytest.approx(np.linalg.norm(axis1_point[:2]) * 1e3, rel=0.01)
    computed = identify(rec, table.joint_types, resolve_conventions("recommended"), home=home)
    assert not [w for w in computed.warnings if "frame 0 is the base frame" in w]


def test_snap_warning_names_its_real_cause(faria_data):
    """UR3 (Table II's data): under the recommended preset x is moved by making it normal
    to z (a pair measured a hair off parallel), not by the paper's copy of the previous x."""
    rec = read_recording([faria_data / "UR3"])
    recommended = identify(rec, "RRRRRR", resolve_conventions(), home=np.zeros(6))
    moved = [w for w in recommended.warnings if "x moved" in w]
    assert moved and all("orthonormal" in w and "paper" not in w for w in moved)
    paper = identify(rec, "RRRRRR", resolve_conventions("paper"), home=np.zeros(6))
    moved = [w for w in paper.warnings if "x moved" in w]
    assert moved and all("copy_previous_x" in w for w in moved)


def test_prismatic_residual_warning_has_no_nan():
    table = DHTable.from_array([[0, -math.pi / 2, 0, 0], [0, math.pi / 2, 0, math.pi / 2]], "PP")
    rec = sweep(table, np.zeros(2), np.array([0.1, 0.0, 0.0]), noise=3e-3)
    ident = identify(rec, "PP", resolve_conventions(), home=np.zeros(2))
    residual = [w for w in ident.warnings if "large residuals" in w]
    assert residual and not [w for w in residual if "nan" in w]


def test_unit_slips_and_defaulted_positions_are_warned():
    home = np.array([0.3 if t == "R" else 0.05 for t in STANFORD.joint_types])
    point = tracked_point_local(STANFORD, home)
    rec = sweep(STANFORD, home, point)
    conv = resolve_conventions()
    # --home 0,0,-1.57,0,1.57,0 (radians typed as degrees), as the CLI reads it.
    typed = np.radians([0, 0, -1.57, 0, 1.57, 0])
    slip = identify(rec, STANFORD.joint_types, conv, home=typed)
    assert any("radians typed where degrees" in w for w in slip.warnings)
    assert not any("radians typed" in w for w in identify(rec, "RRPRRR", conv, home=home).warnings)
    # --tracked-offset 3:100,0,0: 100 m, where 0.1 m was meant.
    off = identify(rec, "RRPRRR", conv, home=home, tracked_offsets={3: np.array([100.0, 0, 0])})
    assert any(w.startswith("joint 3: tracked offset 100000 mm") for w in off.warnings)
    fine = identify(rec, "RRPRRR", conv, home=home, tracked_offsets={3: np.array([0.01, 0, 0])})
    assert not any("tracked offset" in w for w in fine.warnings)
    defaulted = identify(rec, "RRPRRR", conv)
    assert any(w.startswith("initial joint positions not given") for w in defaulted.warnings)


def test_eq21_point_lies_on_one_axis_and_can_be_far_off_the_other():
    """Measured to correct the README: eq. 21's point is on one of the axes exactly, at
    least the pair's distance off the other, and many times it when the base origin is
    near the pair's plane."""
    rng = np.random.default_rng(0)
    ratios = []
    for _ in range(400):
        n1, n2 = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        e = np.cross(n1, n2)
        if np.linalg.norm(e) < 0.2:
            continue
        e /= np.linalg.norm(e)
        c = rng.uniform(-1, 1, 3)
        l1, l2 = PluckerLine.through(c, n1), PluckerLine.through(c + 0.33e-3 * e, n2)
        p = intersection_paper(l1, l2, 1e-3)
        offs = sorted(np.linalg.norm(p - line.foot(p)) for line in (l1, l2))
        assert offs[0] < 1e-9
        ratios.append(offs[1] / 0.33e-3)
    assert min(ratios) > 1 - 1e-6
    assert 1.1 < np.median(ratios) < 2.0
    assert max(ratios) > 10


def test_eq21_point_far_off_its_axis_is_warned():
    # Axes 1-2 miss by 0.33 mm (Baxter-like); this base puts eq. 21's point ~0.7 mm off.
    rng = np.random.default_rng(1)
    base = pose(*rng.uniform(-math.pi, math.pi, 3), tuple(rng.uniform(-0.3, 0.3, 3)))
    rows = [[0.33e-3, math.pi / 2, 0.3, 0], [0.2, 0, 0, 0], [0.1, 0, 0, 0]]
    truth = DHTable.from_array(rows, "RRR", base)
    home = np.array([0.2, 0.3, 0.4])
    rec = sweep(truth, home, tracked_point_local(truth, home), samples=40)
    # The geometric frames are the subject (refinement would replace them by its own).
    conv = resolve_conventions(intersection="paper", refine=False)
    ident = identify(rec, "RRR", conv, home=home)
    (said,) = [w for w in ident.warnings if "eq. 21" in w]
    # Independent: the true axis 1 from the truth's frame 0 at home.
    z0 = frame_poses(truth, home)[0]
    origin = ident.frames[1].origin - z0[:3, 3]
    off = np.linalg.norm(origin - (origin @ z0[:3, 2]) * z0[:3, 2])
    assert f"{off * 1e3:.3f} mm off axis 1" in said and "miss by only 0.330 mm" in said
    assert off > 2 * 0.33e-3
    foot = identify(rec, "RRR", resolve_conventions(), home=home)
    assert not [w for w in foot.warnings if "eq. 21" in w]

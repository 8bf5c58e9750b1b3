"""Identification of simulated chains: the identified robot is the true robot.

Truth: random standard-DH chains (revolute and prismatic, random base poses) and
classic arms, swept by the paper's protocol. The identified table may differ
from the true one (DH is not unique), its kinematics may not.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from dhscope.identify.forms.dh import DHTable
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.geometry.fits import fit_circle
from dhscope.identify.pipeline import fit_axes, identify
from tests.synthetic import (
    PUMA560,
    SCARA,
    STANFORD,
    UR3,
    fk_error,
    pose,
    pose_error,
    sweep,
    tracked_point_local,
)

NOISE_FREE_FK = 1e-6
"""The issue's bound for noise-free identification (m)."""

TEST_CONFIGS = 200


def random_q(table: DHTable, rng: np.random.Generator, count: int = TEST_CONFIGS) -> np.ndarray:
    lo = np.array([-math.pi if t == "R" else -0.2 for t in table.joint_types])
    return rng.uniform(lo, -lo, (count, table.n))


def min_radius(table: DHTable, home: np.ndarray, point: np.ndarray) -> float:
    """Smallest distance of the tracked point from a revolute axis (arc radius)."""
    rec = sweep(table, home, point, samples=3)
    radii = []
    for jt, jr in zip(table.joint_types, rec.joints, strict=True):
        if jt == "R":
            radii.append(fit_circle(jr.points).radius if np.ptp(jr.points, 0).max() > 1e-6 else 0)
    return min(radii, default=1.0)


angles = st.sampled_from([0.0, math.pi / 2, -math.pi / 2, math.pi]) | st.floats(0.3, 2.8)
lengths = st.just(0.0) | st.floats(0.02, 0.4) | st.floats(-0.4, -0.02)


@st.composite
def chains(draw):
    n = draw(st.integers(2, 7))
    types = "".join(draw(st.sampled_from("RRRRP")) for _ in range(n))
    rows = [
        [draw(lengths), draw(angles), draw(lengths), draw(st.floats(-math.pi, math.pi))]
        for _ in range(n)
    ]
    base = pose(
        *(draw(st.floats(-math.pi, math.pi)) for _ in range(3)),
        tuple(draw(st.floats(-0.5, 0.5)) for _ in range(3)),
    )
    home = np.array(
        [draw(st.floats(-1.0, 1.0)) if t == "R" else draw(st.floats(-0.1, 0.1)) for t in types]
    )
    return DHTable.from_array(rows, types, base), home


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    chains(),
    st.sampled_from(["continuity", "paper"]),
    st.sampled_from(["previous-origin", "paper"]),
)
def test_random_chains_noise_free_identify_to_the_same_kinematics(chain, sign_rule, parallel):
    truth, home = chain
    point = tracked_point_local(truth, home)
    assume(min_radius(truth, home, point) > 0.02)
    rec = sweep(truth, home, point, samples=60)
    conv = resolve_conventions(sign_rule=sign_rule, parallel_origin=parallel)
    ident = identify(rec, truth.joint_types, conv, home=home)
    q = random_q(truth, np.random.default_rng(1), 50)
    assert fk_error(ident.table, truth, home, q, point) < NOISE_FREE_FK
    assert pose_error(ident.table, truth, home, q) < NOISE_FREE_FK


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains(), st.sampled_from([1e-5, 5e-5, 2e-4]))
def test_random_chains_with_noise_stay_within_a_bound_that_scales_with_it(chain, noise):
    truth, home = chain
    point = tracked_point_local(truth, home)
    assume(min_radius(truth, home, point) > 0.05)
    # Near-singular chains amplify noise without bound; this keeps to well-posed ones:
    # consecutive axes either exactly parallel or clearly apart, as real arms are.
    rec = sweep(truth, home, point, samples=400, noise=noise, seed=3)
    ident = identify(rec, truth.joint_types, resolve_conventions(), home=home)
    assume(all(r.kind != "skew" or r.angle > math.radians(10) for r in ident.relations))
    err = fk_error(ident.table, truth, home, random_q(truth, np.random.default_rng(2)), point)
    # Each axis is fitted to ~noise/sqrt(samples) in position and noise/(r sqrt(samples)) in
    # angle; over a 1 m reach and 7 joints the tracked point error stays within ~100 x noise.
    assert err < 100 * noise


@pytest.mark.parametrize("truth", [PUMA560, STANFORD, SCARA], ids=["puma560", "stanford", "scara"])
def test_classic_arms(truth):
    home = np.array([0.3 if t == "R" else 0.05 for t in truth.joint_types])
    point = tracked_point_local(truth, home)
    rec = sweep(truth, home, point)
    ident = identify(rec, truth.joint_types, resolve_conventions(), home=home)
    q = random_q(truth, np.random.default_rng(0))
    assert fk_error(ident.table, truth, home, q, point) < NOISE_FREE_FK
    # With the true table as nominal, the free choices follow it: the table comes back.
    # Frame n's origin is the foot of the tracked point on the last axis, so the last d
    # differs by where the point sits along it; every other parameter matches.
    conv = resolve_conventions(has_nominal=True)
    ident = identify(rec, truth.joint_types, conv, home=home, nominal=truth)
    assert ident.comparison is not None
    diff = ident.comparison.difference
    assert np.abs(diff[:-1]).max() < 1e-6
    assert np.abs(diff[-1, [0, 1, 3]]).max() < 1e-6


def ur3_like() -> tuple[DHTable, np.ndarray]:
    """UR3 datasheet DH under a tilted, shifted base: parallel axes 2-3-4."""
    table = DHTable(UR3.rows, UR3.joint_types, pose(0.1, -0.2, 0.3, (0.05, -0.02, 0.1)))
    return table, np.radians([0, 0, -90, 0, 90, 0])


def test_every_convention_combination_gives_the_same_robot():
    """Conventions change the table, never the robot (noise-free, parallel axes).

    Every field is varied. The two documented exceptions of the paper's code are
    left out: the identity base (this robot's base is tilted and shifted), and the
    copy of the previous x without orthonormal frames (it snaps x by up to 2.56 deg).
    """
    truth, home = ur3_like()
    point = tracked_point_local(truth, home)
    rec = sweep(truth, home, point)
    q = random_q(truth, np.random.default_rng(4))
    fits = {
        key: fit_axes(
            rec, truth.joint_types, resolve_conventions(circle_fit=key[0], direction_rule=key[1])
        )
        for key in itertools.product(["algebraic", "geometric"], ["paper", "robust"])
    }
    tables = []
    for sign, parallel, inter, tol, fit_key, ortho, copy in itertools.product(
        ["paper", "continuity", "nominal"],
        ["paper", "previous-origin", "nominal"],
        ["paper", "foot"],
        ["raw", "metric"],
        list(fits),
        [True, False],
        [True, False],
    ):
        if copy and not ortho:
            continue
        conv = resolve_conventions(
            sign_rule=sign,
            parallel_origin=parallel,
            intersection=inter,
            tolerance_mode=tol,
            circle_fit=fit_key[0],
            direction_rule=fit_key[1],
            orthonormal_frames=ortho,
            copy_previous_x=copy,
            # The geometric step's invariance; the refined robot's is tests/test_refine.py's.
            refine=False,
        )
        ident = identify(rec, truth.joint_types, conv, home=home, nominal=truth, fits=fits[fit_key])
        assert fk_error(ident.table, truth, home, q, point) < NOISE_FREE_FK, conv
        tables.append(ident.table.as_array())
    # ... while the tables do differ (d2 moves with the parallel-origin rule).
    assert np.ptp(np.array(tables)[:, 1, 2]) > 0.01


def test_prismatic_placement_changes_the_table_not_the_robot():
    home = np.array([0.3, 0.2, 0.05, 0.1])
    point = tracked_point_local(SCARA, home)
    rec = sweep(SCARA, home, point)
    q = random_q(SCARA, np.random.default_rng(6))
    kinds = {}
    for placement in ("measured", "through-next"):
        ident = identify(
            rec, SCARA.joint_types, resolve_conventions(prismatic_axis=placement), home=home
        )
        assert fk_error(ident.table, SCARA, home, q, point) < NOISE_FREE_FK
        kinds[placement] = ident.relations[2].kind
    # Measured, the quill's line runs through the tracked point; moved, it is axis 4.
    assert kinds == {"measured": "parallel", "through-next": "identical"}


@pytest.mark.parametrize("shift", [0.0, 0.5, 2.0])
def test_classification_does_not_depend_on_where_the_base_is(shift):
    """Two axes 0.3 deg apart that meet: identical wherever the base origin is."""
    g = math.radians(0.3)
    truth = DHTable.from_array(
        [[0, math.pi / 2, 0.3, 0], [0, g, 0, 0], [0.2, 0, 0, 0]],
        "RRR",
        pose(0, 0, 0, (0.0, shift, 0.0)),
    )
    home = np.zeros(3)
    point = tracked_point_local(truth, home)
    ident = identify(sweep(truth, home, point), "RRR", resolve_conventions(), home=home)
    assert [r.kind for r in ident.relations] == ["intersecting", "identical"]
    q = random_q(truth, np.random.default_rng(7))
    assert fk_error(ident.table, truth, home, q, point) < NOISE_FREE_FK


def test_nominal_rules_remove_the_parallel_jump_and_the_sign_flip():
    truth, home = ur3_like()
    point = tracked_point_local(truth, home)
    rec = sweep(truth, home, point, noise=2e-5, samples=400)
    paper_like = resolve_conventions(sign_rule="paper", parallel_origin="paper")
    jumped = identify(rec, truth.joint_types, paper_like, home=home, nominal=truth)
    assert jumped.comparison is not None
    assert abs(jumped.comparison.difference[1, 2]) > 0.02  # d2 jumps to the tracked plane
    ident = identify(
        rec, truth.joint_types, resolve_conventions(has_nominal=True), home=home, nominal=truth
    )
    assert ident.comparison is not None
    diff = ident.comparison.difference
    assert np.abs(diff[:, [0, 2]]).max() < 1e-3  # a, d within a millimetre
    assert np.abs(diff[:, [1, 3]]).max() < math.radians(0.1)  # no 180 deg flips
    # And the kinematics of the two tables is the same robot.
    q = random_q(truth, np.random.default_rng(5))
    assert fk_error(ident.table, jumped.table, home, q, np.zeros(3)) < 1e-4

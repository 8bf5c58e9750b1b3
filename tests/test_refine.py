"""The maximum-likelihood refinement against simulated robots with noise.

Truth is the simulated robot: its forward kinematics of the tracked point, its noise
level, and (for the coverage test) its exact-data identification in the same
conventions. Nothing here compares the refinement with itself.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from dhscope.identify.calibrate.held_pose import HELD_POSE_LR_CRITICAL, with_held_pose
from dhscope.identify.calibrate.refinement import refinement_start, solve_chain
from dhscope.identify.calibrate.solver import (
    Problem,
    _rigid_inv,
    _vee,
    apply_step,
    gauge_layout,
    hold_null_directions,
    joint_terms,
    normal_equations,
    point_jacobian,
    point_world,
    se3_exp,
    state_from_table,
    table_from_state,
)
from dhscope.identify.calibrate.uncertainty import random_configurations
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.hayati import hayati_end_pose
from dhscope.identify.forms.kinematics import end_pose
from dhscope.identify.geometry.conventions import PAPER, resolve_conventions
from dhscope.identify.io.recording import JointRecording, Recording
from dhscope.identify.io.robots import load_robot
from dhscope.identify.pipeline import Identification, identify
from dhscope.identify.report import tracked_point
from dhscope.identify.simulate.recordings import simulate
from tests.synthetic import PUMA560, STANFORD, UR3, fk_error, sweep, tracked_point_local

NOISE = 5e-5
"""0.05 mm per coordinate: the issue's prototype figure, a good optical tracker."""

FLOOR = math.sqrt(2 / 3)
"""Each sample has 3 coordinates and 1 fitted joint value: 2 residual degrees of
freedom in 3 coordinates, so the residual RMS per coordinate is sigma sqrt(2/3)."""

SAME_ROBOT = 1e-6
"""0.001 mm: every convention's refined chain is the same robot (the issue's bound)."""

HOME6 = np.array([0.1, -0.4, 0.6, -0.3, 0.5, 0.2])
"""A recording pose with every joint off zero (exercises the home compensation)."""


def skew_6r() -> DHTable:
    """An all-skew 6R: every pair skew, no parallel or meeting axes (no gauge inside)."""
    return DHTable.from_array(
        [
            [0.10, math.radians(70), 0.30, 0.2],
            [0.25, math.radians(-50), 0.05, -0.3],
            [0.08, math.radians(110), -0.12, 0.4],
            [0.12, math.radians(-80), 0.20, 0.1],
            [0.06, math.radians(60), 0.09, -0.2],
            [0.0, 0.0, 0.10, 0.0],
        ],
        "RRRRRR",
    )


def near_parallel_6r(tilt_deg: float = 0.3) -> DHTable:
    """PUMA-like with axes 2-3 tilted by ``tilt_deg`` (under the 0.5 deg tolerance, so
    taken as parallel)."""
    arr = PUMA560.as_array().copy()
    arr[1, 1] = math.radians(tilt_deg)
    return DHTable.from_array(arr, "RRRRRR")


def run(
    table: DHTable,
    home: np.ndarray,
    *,
    noise: float = NOISE,
    seed: int = 0,
    samples: int = 200,
    refine: bool = True,
    **conv: object,
) -> tuple[Identification, np.ndarray]:
    point = tracked_point_local(table, home)
    rec = sweep(table, home, point, noise=noise, seed=seed, samples=samples)
    c = resolve_conventions(refine=refine, **conv)  # type: ignore[arg-type]
    return identify(rec, table.joint_types, c, home=home), point


def fk_rms(ident: Identification, truth: DHTable, point: np.ndarray, q: np.ndarray) -> float:
    """RMS distance of the tracked point, each chain with its own point."""
    t = tracked_point(ident)
    assert t is not None
    st = state_from_table(ident.table, np.zeros(truth.n), t)
    got = point_world(st, q, truth.joint_types)
    want = (end_pose(truth, q) @ np.append(point, 1.0))[:, :3]
    return float(np.sqrt((np.linalg.norm(got - want, axis=1) ** 2).mean()))


FD_STEP = 1e-6
"""Central-difference step of the Jacobian checks (rad / m): error ~1e-12, far under
their 1e-7 tolerance, and far above rounding."""


def _check_joint_terms(st, lay, j: int, jt: str) -> np.ndarray:
    """Joint ``j``'s analytic pose and point Jacobian against central differences of
    every parameter of the layout; returns the numeric one."""
    eps = FD_STEP
    terms = joint_terms(st, lay, j, jt)
    num = np.zeros_like(terms.jac)
    for p in range(lay.size):
        e = np.zeros(lay.size)
        e[p] = eps
        tp = joint_terms(apply_step(st, lay, e), lay, j, jt)
        tm = joint_terms(apply_step(st, lay, -e), lay, j, jt)
        num[:6, p] = _vee(_rigid_inv(terms.pose) @ (tp.pose - tm.pose)) / (2 * eps)
        num[6:, p] = (tp.local - tm.local) / (2 * eps)
    assert np.abs(num - terms.jac).max() < 1e-7
    return num


def test_analytic_jacobians_match_finite_differences():
    rng = np.random.default_rng(1)
    for table in (PUMA560, STANFORD):
        home = rng.uniform(-0.3, 0.3, table.n)
        st = state_from_table(table, home, np.array([0.05, 0.02, 0.03]), own=[2])
        st = type(st)(
            st.rows + rng.normal(0, 0.01, st.rows.shape),
            se3_exp(rng.normal(0, 0.1, 6)),
            st.point,
            st.own_points,
        )
        lay = gauge_layout(table.n, ["skew"] * (table.n - 1), own=[2])
        for j, jt in enumerate(table.joint_types):
            _check_joint_terms(st, lay, j, jt)
        q = rng.uniform(-1, 1, (5, table.n))
        _, jac = point_jacobian(st, lay, q, table.joint_types)
        num = np.zeros_like(jac)
        for p in range(lay.point + 3):
            e = np.zeros(lay.size)
            e[p] = FD_STEP
            num[:, :, p] = (
                point_world(apply_step(st, lay, e), q, table.joint_types)
                - point_world(apply_step(st, lay, -e), q, table.joint_types)
            ) / (2 * FD_STEP)
        assert np.abs(num[:, :, : lay.point + 3] - jac[:, :, : lay.point + 3]).max() < 1e-7


def test_refinement_row_is_identify_hayati_row():
    """The refinement's row with d = 0 is identify.hayati's one definition."""
    from dhscope.identify.forms.hayati import HayatiChain, HayatiRow

    st = state_from_table(PUMA560, np.zeros(6), np.array([0.1, 0.0, 0.0]))
    rows = st.rows.copy()
    rows[1] = [0.43, 0.002, 0.0, 0.1, -0.003]
    st = type(st)(rows, st.base, st.point)
    chain = HayatiChain(
        tuple(
            HayatiRow(r[3], r[0], r[1], r[4]) if i == 1 else PUMA560.rows[i]
            for i, r in enumerate(rows)
        ),
        "RRRRRR",
    )
    q = random_configurations("RRRRRR", 20)
    want = (hayati_end_pose(chain, q) @ np.append(st.point, 1.0))[:, :3]
    assert np.abs(point_world(st, q, "RRRRRR") - want).max() < 1e-12


@pytest.mark.parametrize(
    "name,table,home",
    [
        ("puma560", PUMA560, HOME6),
        ("stanford", STANFORD, np.array([0.1, -0.4, 0.3, -0.3, 0.5, 0.2])),
        ("skew6r", skew_6r(), HOME6),
        ("near-parallel", near_parallel_6r(0.3), HOME6),
        ("ur3", UR3, np.radians([0, 0, -90, 0, 90, 0])),
    ],
)
def test_refined_fk_error_at_or_below_unrefined_and_residual_at_the_floor(name, table, home):
    q = random_configurations(table.joint_types, 500, seed=7)
    refined, point = run(table, home, seed=11)
    unrefined, _ = run(table, home, seed=11, refine=False)
    ref = refined.refinement
    assert ref is not None and ref.converged
    before, after = fk_rms(unrefined, table, point, q), fk_rms(refined, table, point, q)
    assert after <= before * 1.02, (
        f"{name}: refined {after * 1e3:.4f} mm, unrefined {before * 1e3:.4f}"
    )
    if name != "near-parallel":  # there the DH approximation sits above the floor
        assert ref.residual_rms == pytest.approx(NOISE * FLOOR, rel=0.04)
        assert ref.uncertainty.noise == pytest.approx(NOISE, rel=0.04)
    assert ref.residual_rms <= ref.initial_residual_rms


def test_near_parallel_pair_hayati_fit_is_supported_and_warned():
    table = near_parallel_6r(0.3)
    ident, point = run(table, HOME6, seed=3)
    ref = ident.refinement
    assert ref is not None and ref.hayati is not None
    hay = ref.hayati
    assert hay.rows == (2,)
    assert hay.supported == "hayati"
    assert hay.residual_rms_hayati < hay.residual_rms_dh
    assert hay.residual_rms_hayati == pytest.approx(NOISE * FLOOR, rel=0.04)
    assert any("Hayati" in w for w in ident.warnings)
    # The Hayati chain is the better robot: closer to the truth than the DH one.
    q = random_configurations("RRRRRR", 300, seed=2)
    want = (end_pose(table, q) @ np.append(point, 1.0))[:, :3]
    got = (hayati_end_pose(hay.chain, q) @ np.append(hay.tracked_point, 1.0))[:, :3]
    err_h = np.sqrt((np.linalg.norm(got - want, axis=1) ** 2).mean())
    assert err_h < fk_rms(ident, table, point, q)
    # Its beta carries the tilt that DH had to drop (0.3 deg about x_2 in the truth).
    r = hay.chain.rows[1]
    assert math.hypot(r.alpha, r.beta) == pytest.approx(math.radians(0.3), abs=math.radians(0.02))


def test_truly_parallel_pair_keeps_the_dh_model():
    ident, _ = run(PUMA560, HOME6, seed=5)
    hay = ident.refinement.hayati  # type: ignore[union-attr]
    assert hay is not None and hay.supported == "dh"
    assert not any("Hayati" in w for w in ident.warnings)


def test_every_sign_and_parallel_rule_gives_the_same_refined_robot_on_noisy_data():
    truth = DHTable(UR3.rows, UR3.joint_types, np.eye(4))
    home = np.radians([0, 0, -90, 0, 90, 0])
    point = tracked_point_local(truth, home)
    rec = sweep(truth, home, point, noise=NOISE, seed=2)
    q = random_configurations(truth.joint_types, 300, seed=1)
    points = []
    tables = set()
    for sign in ("paper", "continuity", "nominal"):
        for parallel in ("paper", "previous-origin", "nominal"):
            conv = resolve_conventions(sign_rule=sign, parallel_origin=parallel)
            ident = identify(rec, truth.joint_types, conv, home=home, nominal=truth)
            ref = ident.refinement
            assert ref is not None and ref.converged
            st = state_from_table(ident.table, np.zeros(6), ref.tracked_point)
            points.append(point_world(st, q, truth.joint_types))
            tables.add(tuple(np.round(ident.table.as_array().ravel(), 6)))
    assert len(tables) > 1  # the rules do write different tables
    spread = max(np.linalg.norm(p - points[0], axis=1).max() for p in points)
    assert spread < SAME_ROBOT, f"{spread * 1e3:.6f} mm"


def test_coverage_reported_std_and_predicted_fk_error_match_the_actual_errors():
    """Many noise seeds: (estimate - truth) / reported std has RMS near 1 for the
    parameters the gauge does not touch, and the predicted FK error is the actual one."""
    table, home = skew_6r(), HOME6
    exact, point = run(table, home, noise=0.0, samples=100)
    truth_rows = exact.table.as_array()
    q = random_configurations(table.joint_types, 200, seed=9)
    want = (end_pose(table, q) @ np.append(point, 1.0))[:, :3]
    z, actual, predicted = [], [], []
    for seed in range(40):
        ident, _ = run(table, home, noise=1e-4, seed=100 + seed, samples=100)
        ref = ident.refinement
        assert ref is not None
        rows = ident.table.as_array()
        for i in range(2, 6):  # rows 2..5: between skew pairs, gauge-free
            std = ref.row_std(i)
            for k, name in enumerate(("a", "alpha", "d", "theta")):
                diff = rows[i - 1, k] - truth_rows[i - 1, k]
                if name in ("alpha", "theta"):
                    diff = math.remainder(diff, 2 * math.pi)
                z.append(diff / std[name])
        st = state_from_table(ident.table, np.zeros(6), ref.tracked_point)
        err = np.linalg.norm(point_world(st, q, "RRRRRR") - want, axis=1)
        actual.append(float((err**2).mean()))
        predicted.append(ref.uncertainty.fk_rms**2)
    z_rms = float(np.sqrt(np.mean(np.square(z))))
    assert 0.85 < z_rms < 1.15, z_rms
    ratio = math.sqrt(np.mean(actual) / np.mean(predicted))
    assert 0.8 < ratio < 1.25, ratio


def test_robust_loss_counts_and_resists_outliers():
    table, home = PUMA560, HOME6
    point = tracked_point_local(table, home)
    rec = sweep(table, home, point, noise=NOISE, seed=8)
    rng = np.random.default_rng(8)
    joints = []
    outliers = 0
    for jr in rec.joints:
        pts = jr.points.copy()
        pick = rng.choice(len(pts), 3, replace=False)
        direction = rng.normal(0, 1, (3, 3))
        # 0.6 mm: 12 sigma, yet under the robust fits' 1 mm floor, so they reach the refinement.
        pts[pick] += 0.6e-3 * direction / np.linalg.norm(direction, axis=1, keepdims=True)
        outliers += 3
        joints.append(type(jr)(pts, jr.source, jr.name))
    rec = type(rec)(tuple(joints))
    q = random_configurations(table.joint_types, 300, seed=3)
    errs = {}
    for loss in ("linear", "soft_l1", "huber"):
        conv = resolve_conventions(robust_loss=loss, circle_fit="geometric")
        ident = identify(rec, table.joint_types, conv, home=home)
        ref = ident.refinement
        assert ref is not None
        errs[loss] = fk_rms(ident, table, point, q)
        if loss != "linear":
            assert outliers <= ref.downweighted <= outliers + 0.02 * ref.samples
            assert ref.uncertainty.noise == pytest.approx(NOISE, rel=0.1)
    assert errs["soft_l1"] < errs["linear"] and errs["huber"] < errs["linear"]


def test_paper_preset_does_not_refine():
    assert PAPER.refine is False
    ident, _ = run(UR3, np.radians([0, 0, -90, 0, 90, 0]), refine=False)
    assert ident.refinement is None
    table, home = UR3, np.radians([0, 0, -90, 0, 90, 0])
    rec = sweep(table, home, tracked_point_local(table, home), noise=NOISE)
    assert identify(rec, "RRRRRR", PAPER, home=home).refinement is None


def test_prismatic_joint_with_its_own_tracked_point():
    """A tracked offset on a prismatic joint (the paper's COBRA) gives that joint its own
    point; the refined chain still reaches the noise floor."""
    from tests.synthetic import COBRA_LIKE, RECORDING_POSES

    home = RECORDING_POSES["RRPR"]
    point = tracked_point_local(COBRA_LIKE, home)
    rec = sweep(COBRA_LIKE, home, point, noise=NOISE, seed=6)
    offset = np.array([0.1, 0.0, 0.0])
    joints = list(rec.joints)
    joints[2] = type(joints[2])(joints[2].points + offset, joints[2].source, joints[2].name)
    rec = type(rec)(tuple(joints))
    conv = resolve_conventions()
    ident = identify(rec, "RRPR", conv, home=home, tracked_offsets={3: offset})
    ref = ident.refinement
    assert ref is not None and ref.converged
    assert 3 in ref.own_points
    assert ref.residual_rms == pytest.approx(NOISE * FLOOR, rel=0.06)


def test_stretched_scara_with_its_tracked_point_in_line_converges_with_an_honest_std():
    """The paper's COBRA protocol on a simulated SCARA: recorded stretched out (axes 1,
    2, 4 and the tracked point on one line), joint 3 tracking its own point. The tracked
    point's phase about the last axis then moves it along every joint's circle, which
    the eliminated joint values absorb: the data see it only at second order. Gauss-
    Newton's curvature vanishes there; these seeds crawled 37-76 iterations and their
    covariance said 20-120 mm. Now each converges, the direction is flagged, and the
    predicted FK error is finite and at least the actual one (the likelihood's two
    mirrored wells make it conservative rather than Gaussian)."""
    from tests.synthetic import COBRA_LIKE, STRETCHED_SCARA_POSE, with_tracked_offset

    home, point, offset = STRETCHED_SCARA_POSE, np.array([0.1, 0.0, 0.0]), np.array([0.1, 0, 0])
    q = random_configurations("RRPR", 300, seed=4)
    actual, predicted = [], []
    for seed in range(2, 8):
        rec = sweep(
            COBRA_LIKE, home, point, noise=2e-5, seed=seed, samples=400, span=math.radians(230)
        )
        rec = with_tracked_offset(rec, 3, offset)
        ident = identify(rec, "RRPR", resolve_conventions(), home=home, tracked_offsets={3: offset})
        ref = ident.refinement
        assert ref is not None
        assert ref.converged and ref.iterations <= 25, ref.iterations
        assert any("second order" in w for w in ident.warnings)
        assert ref.residual_rms == pytest.approx(2e-5 * FLOOR, rel=0.06)
        act, pred = fk_rms(ident, COBRA_LIKE, point, q), ref.uncertainty.fk_rms
        assert math.isfinite(pred) and pred < 2e-3, pred
        assert act <= pred, (seed, act, pred)
        actual.append(act**2)
        predicted.append(pred**2)
    assert 0.1 < math.sqrt(np.mean(actual) / np.mean(predicted)) <= 1.0


def test_cli_refine_flags_and_json_additions(tmp_path, capsys):
    from dhscope.app.cli import main
    from dhscope.identify.simulate.recordings import write_recording

    rec = simulate(load_robot("ur3"), samples=60, noise=NOISE, seed=2)
    write_recording(rec, tmp_path)
    assert main(["identify", str(tmp_path), "--format", "json", "--robust", "huber"]) == 0
    doc = json.loads(capsys.readouterr().out)
    ref = doc["refinement"]
    assert ref["loss"] == "huber" and ref["samples"] == 360 and ref["converged"] is True
    assert ref["residual_rms"] == pytest.approx(NOISE * FLOOR, rel=0.15)
    assert set(doc["dh"][0]["std"]) == {"a", "alpha", "d", "theta"}
    assert doc["dh"][1]["std"]["d"] == 0.0  # a parallel pair's d is held
    assert len(doc["tracked_point"]) == 3 and doc["predicted_fk_error"]["rms"] > 0
    names = doc["correlation"]["parameters"]
    assert len(doc["correlation"]["matrix"]) == len(names) and doc["condition_number"] > 1
    assert main(["identify", str(tmp_path), "--format", "json", "--no-refine"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert "refinement" not in doc and len(doc["tracked_point"]) == 3
    assert main(["identify", str(tmp_path), "--refine"]) == 0
    assert "± a (mm)" in capsys.readouterr().out


HELD_POSE_STD_DEG = 0.01
"""The simulated held-pose error: each sweep's held joints off by N(0, this) deg (the
paper's KUKA: a few mdeg, up to 17 mdeg)."""

HELD_POSE_NOISE = 1e-5
"""White noise (m) of the held-pose simulation: a controller's 5-digit precision order,
where the pose error (0.01 deg at 0.5 m: 0.09 mm) dominates."""


def _held_pose_sweeps(
    table: DHTable, home: np.ndarray, point: np.ndarray, offsets: np.ndarray, seed: int
) -> Recording:
    """The paper's protocol with sweep i's held joints at ``home + offsets[i]``."""
    rng = np.random.default_rng(seed)
    joints = []
    for i in range(table.n):
        q = np.tile(home + offsets[i], (200, 1))
        q[:, i] = home[i] + np.linspace(-1.0, 1.0, 200)
        pts = (end_pose(table, q) @ np.append(point, 1.0))[:, :3]
        pts = pts + rng.normal(0.0, HELD_POSE_NOISE, pts.shape)
        joints.append(JointRecording(pts, f"j{i + 1}", f"j{i + 1}"))
    return Recording(tuple(joints))


def test_held_pose_offsets_jacobian_matches_finite_differences():
    """A held pose per sweep's columns (a rotation about, or a slide along, a held joint's
    axis on that sweep's samples) and its prior in the normal equations."""
    rng = np.random.default_rng(3)
    table = STANFORD
    home = rng.uniform(-0.3, 0.3, table.n)
    st = state_from_table(table, home, np.array([0.05, 0.02, 0.03]))
    lay = with_held_pose(
        gauge_layout(table.n, ["skew"] * (table.n - 1)), table.joint_types, np.full(36, 2.0)
    )
    st = replace(st, offsets=rng.normal(0, 0.01, (table.n, table.n)))
    for j, jt in enumerate(table.joint_types):
        num = _check_joint_terms(st, lay, j, jt)
        own = [lay.pose(j, k) for k in range(table.n)]
        assert np.abs(num[:, own[j]]).max() == 0  # the moving joint's own: its samples' q
        other = [lay.pose(i, k) for i in range(table.n) if i != j for k in range(table.n)]
        assert np.abs(num[:, other]).max() == 0  # another sweep's offsets: not this one's
    problem = Problem(tuple(rng.normal(0, 0.3, (20, 3)) for _ in range(table.n)), table.joint_types)
    plain = replace(lay, pose_weight=None)
    with_prior = normal_equations(st, lay, problem)
    without = normal_equations(st, plain, problem)
    pose = slice(lay.pose_start, lay.size)
    assert with_prior.cost == pytest.approx(without.cost + 2.0 * float((st.offsets**2).sum()))
    assert np.allclose(with_prior.h[pose, pose] - without.h[pose, pose], 2.0 * np.eye(36))
    assert with_prior.ssr == without.ssr


def test_white_noise_with_exact_held_joints_keeps_one_held_pose():
    """On white noise with every held joint exactly at the recording pose the test keeps
    one held pose (tau 0): the refinement is exactly the one-pose one."""
    for seed in range(3):
        ident, _ = run(skew_6r(), HOME6, noise=5e-5, seed=seed)
        assert ident.refinement is not None
        hp = ident.refinement.held_pose
        assert hp is not None and not hp.adopted, hp
        assert hp.statistic < HELD_POSE_LR_CRITICAL
        assert "held pose: one for every sweep" in hp.note()
        assert ident.refinement.solution.state.offsets is None


def test_held_pose_per_sweep_is_estimated_and_keeps_the_chain_right():
    """Each sweep's held joints off by N(0, 0.01 deg): the refinement adopts a held pose
    per sweep, estimates tau near the truth's, and its chain predicts the true tracked
    point within what its (marginalised) uncertainty says; one held pose for every sweep
    (the same solves without it) lands several times farther."""
    table, home = skew_6r(), HOME6
    point = tracked_point_local(table, home)
    offsets = np.radians(HELD_POSE_STD_DEG) * np.random.default_rng(11).standard_normal(
        (table.n, table.n)
    )
    rec = _held_pose_sweeps(table, home, point, offsets, seed=4)
    ident = identify(rec, table.joint_types, resolve_conventions(), home=home)
    ref = ident.refinement
    assert ref is not None and ref.held_pose is not None and ref.held_pose.adopted
    assert 0.4 < math.degrees(ref.held_pose.tau) / HELD_POSE_STD_DEG < 2.5, ref.held_pose
    q = random_configurations(table.joint_types)
    err = fk_error(ref.table, table, home, q, point)
    assert err < 3 * ref.uncertainty.fk_p95, (err, ref.uncertainty.fk_p95)
    # The same solves with one held pose for every sweep.
    assert ident.fits is not None and ref.solution.layout.pose_types
    start = refinement_start(ref.initial_table, ident.frames, ident.fits, home, base_held=False)
    one_pose = solve_chain(
        start, ref.initial_table, ident.frames, home, base_held=False, held_pose=False
    ).final
    err_one = fk_error(
        table_from_state(one_pose.state, table.joint_types, home), table, home, q, point
    )
    assert err_one > 2 * err, (err_one, err)


def test_a_null_direction_holds_the_parameter_it_moves_most_in_metres():
    """A tracked point on its frame's x axis, turned about z by a gauge (a per-sweep
    point about its own joint axis): the radius sees point.x (a column of 1 m per m);
    point.y moves the point along its circle, seen at second order only (here a column
    1e-5 of point.x's, along it: the same radius change). The null direction is then
    (1e-5, -1) in (x, y): it moves point.y, which must be held; Jacobi scaling gives
    both columns unit length and the two equal shares (the wrong one was held, and the
    solve crawled along point.y at second order)."""
    rng = np.random.default_rng(0)
    layout = gauge_layout(2, ("skew",), joint_types="RR")
    names = layout.names()
    free = np.flatnonzero(layout.free)
    x, y = names.index("point.x"), names.index("point.y")
    jac = np.zeros((200, layout.size))
    jac[:, free] = rng.normal(size=(200, len(free)))
    jac[:, y] = 1e-5 * jac[:, x]
    held, added = hold_null_directions(layout, jac.T @ jac, reach=0.5)
    assert added == ["point.y"], added
    assert held.held[y] and not held.held[x]
    # An angle against a length: the null direction (alpha1 by 1 rad, d1 by -0.1 m)
    # moves alpha1 by 0.5 m at a 0.5 m reach, more than d1: alpha1 is held ...
    jac[:, y] = rng.normal(size=200)
    a, d = names.index("alpha1"), names.index("d1")
    jac[:, a] = 0.1 * jac[:, d]
    assert hold_null_directions(layout, jac.T @ jac, reach=0.5)[1] == ["alpha1"]
    # ... and at a 0.05 m reach alpha1 moves 0.05 m against d1's 0.1 m: d1 is.
    assert hold_null_directions(layout, jac.T @ jac, reach=0.05)[1] == ["d1"]

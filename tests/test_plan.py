"""``dhscope plan``: predicted errors of a protocol, checked against simulated recordings."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dhscope.app.cli import main
from dhscope.identify.calibrate.plan import plan, predict
from dhscope.identify.calibrate.solver import point_world, state_from_table
from dhscope.identify.calibrate.uncertainty import random_configurations
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.io.robots import load_robot
from dhscope.identify.pipeline import identify
from dhscope.identify.simulate.recordings import _model, simulate

NOISE = 5e-5


@pytest.fixture(scope="module")
def ur3_plan():
    return plan(load_robot("ur3"), noise=NOISE, samples=100)


def test_std_scales_with_noise_and_samples(ur3_plan):
    twice = plan(load_robot("ur3"), noise=2 * NOISE, samples=100)
    more = plan(load_robot("ur3"), noise=NOISE, samples=400)
    free = ur3_plan.uncertainty.free
    s1, s2, s4 = (p.uncertainty.std[free] for p in (ur3_plan, twice, more))
    assert np.allclose(s2, 2 * s1, rtol=1e-6)  # linear in the noise
    assert np.allclose(s4, s1 / 2, rtol=0.05)  # 1 / sqrt(samples)


def test_predicted_fk_error_is_what_noisy_recordings_give(ur3_plan):
    robot = load_robot("ur3")
    q = random_configurations(robot.joint_types, 200, seed=5)
    conv = resolve_conventions()
    truth = _model(robot, None).points  # the simulator's own tracked point, q -> world
    errs = []
    for seed in range(12):
        rec = simulate(robot, samples=100, noise=NOISE, seed=seed)
        home = np.array([m.home for m in rec.meta])
        ident = identify(rec, robot.joint_types, conv, home=home)
        ref = ident.refinement
        assert ref is not None
        got = point_world(state_from_table(ident.table, np.zeros(6), ref.tracked_point), q, "R" * 6)
        want = truth(q)
        errs.append(float((np.linalg.norm(got - want, axis=1) ** 2).mean()))
    ratio = np.sqrt(np.mean(errs)) / ur3_plan.uncertainty.fk_rms
    assert 0.75 < ratio < 1.33, ratio


def test_lengthen_first_is_a_joint_whose_longer_sweep_helps(ur3_plan):
    j = ur3_plan.lengthen_first
    assert j is not None
    best = min(o.fk_rms for o in ur3_plan.options)
    assert ur3_plan.options[j - 1].fk_rms == best < ur3_plan.uncertainty.fk_rms


def test_cli_plan_json(capsys):
    assert main(["plan", "ur3", "--noise-mm", "0.05", "--samples", "50", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["noise"] == pytest.approx(5e-5)
    assert len(doc["dh"]) == 6 and set(doc["dh"][0]["std"]) == {"a", "alpha", "d", "theta"}
    assert doc["predicted_fk_error"]["rms"] > 0 and doc["lengthen_first"] in range(1, 7)


def test_cli_plan_bad_noise_is_one_line(capsys):
    assert main(["plan", "ur3", "--noise-mm", "0"]) == 2
    assert "--noise-mm" in capsys.readouterr().err


STRETCHED_SEEDS = 20
"""Noisy recordings of the stretched COBRA: its actual errors are bimodal (a seed lands
in the true well, ~0.02 mm, or in the mirrored one, ~1-2 mm), so the RMS over seeds
needs a score of them to settle within the factor the test allows (sets of 20 seeds:
actual / predicted 0.62 .. 0.99)."""


def test_stretched_scara_plan_predicts_what_its_noisy_recordings_give():
    """cobra650's protocol is recorded stretched out (axes 1, 2, 4 and the tracked point on
    one line): the tracked point's phase is seen only at second order. The plan simulates
    without noise, where the cost is ~0 and Gauss-Newton's curvature along that phase
    vanishes (the old plan said 6311 mm); it must predict the FK error that refining
    noisy recordings of the same protocol actually has against the simulator's truth."""
    robot = load_robot("cobra650")
    samples = 100
    _, unc = predict(robot, noise=NOISE, samples=samples)
    assert any("point.y is seen only at second order" in f for f in unc.flags), unc.flags
    assert 0 < unc.std_of("point.y") < 5e-3
    q = random_configurations(robot.joint_types, 200, seed=5)
    truth = _model(robot, None).points(q)
    conv = resolve_conventions()
    errs = []
    for seed in range(STRETCHED_SEEDS):
        rec = simulate(robot, samples=samples, noise=NOISE, seed=seed)
        home = np.array([m.home for m in rec.meta])
        offsets = dict(rec.tracked_offsets or {})
        ident = identify(rec, robot.joint_types, conv, home=home, tracked_offsets=offsets)
        ref = ident.refinement
        assert ref is not None and ref.converged
        state = state_from_table(ident.table, np.zeros(4), ref.tracked_point)
        got = point_world(state, q, robot.joint_types)
        errs.append(float((np.linalg.norm(got - truth, axis=1) ** 2).mean()))
    ratio = np.sqrt(np.mean(errs)) / unc.fk_rms
    assert 0.5 < ratio < 2.0, ratio


def test_a_sweep_its_limits_would_shorten_is_not_offered_as_lengthened(capsys):
    """cobra650's joint 1 sweeps +-115 deg (the paper's protocol) within limits of +-105
    deg: clipped, the '50 % longer' sweep would be shorter than the protocol's."""
    robot = load_robot("cobra650")
    result = plan(robot, noise=NOISE, samples=60)
    j1, joint1 = result.options[0], result.joints[0]
    assert joint1.end > joint1.upper  # the premise: the protocol passes its limits
    assert not j1.lengthened and (j1.start, j1.end) == (joint1.start, joint1.end)
    assert j1.fk_rms == result.uncertainty.fk_rms and result.lengthen_first != 1
    for o, joint in zip(result.options[1:], result.joints[1:], strict=True):
        assert o.lengthened and abs(o.end - o.start) > abs(joint.end - joint.start)
    assert main(["plan", "cobra650", "--samples", "60"]) == 0
    text = capsys.readouterr().out
    assert "joint 1:   -115.0 deg ..    115.0 deg: cannot be lengthened" in text
    assert "->   -105.0 deg" not in text  # the clipped, shorter sweep is not offered
    assert main(["plan", "cobra650", "--samples", "60", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [o["lengthened"] for o in doc["lengthen"]] == [False, True, True, True]

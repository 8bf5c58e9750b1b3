"""``dhscope plan``: predicted errors of a protocol, checked against simulated recordings."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dhscope.app.cli import main
from dhscope.identify.conventions import resolve_conventions
from dhscope.identify.pipeline import identify
from dhscope.identify.plan import plan
from dhscope.identify.refine import point_world, state_from_table
from dhscope.identify.robots import load_robot
from dhscope.identify.simulate import _model, simulate
from dhscope.identify.uncertainty import random_configurations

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

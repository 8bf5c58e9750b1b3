"""One settle of the inputs, through every front door; takes in any order; axis signs.

Truth: robots of known geometry (an all-skew 6R, the Stanford arm, the UR3) jogged as a
user records them (``simulate/continuous_take.py``: continuous takes, in a chosen joint order,
one way first or out and back), whose forward kinematics the identified table must
reproduce; and, for refusals, the same bad input given to the CLI, the Python API and
the viewer's loader, which must say the same words (each with its own option names).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from dhscope import identify_recording
from dhscope.app.cli import main
from dhscope.app.cmd_identify import command_line_names
from dhscope.app.viewer.sources import VIEWER_NAMES, load_source
from dhscope.app.viewer.state import Inputs
from dhscope.identify.api import API_NAMES
from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.inputs import InputNames, StatedInputs, settle_inputs
from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.recording import JointRecording, Recording
from dhscope.identify.io.robots import RobotJoint, RobotModel, load_robot
from dhscope.identify.simulate.continuous_take import simulate_take
from dhscope.identify.simulate.recordings import simulate, write_recording
from tests import tracker_files as tf
from tests.synthetic import STANFORD, fk_error

NOISE = 5e-5
"""Tracker noise per coordinate (m): 0.05 mm, a good optical system."""

FK_WITHIN_NOISE = 5e-4
"""The tracked point's forward kinematics against the truth over random configurations:
a take identified right stays within a few noise levels (the sweeps of test_takes.py
give ~0.1 mm); a joint taken for another, or reversed, is hundreds of mm off."""

OUT_AND_BACK_WITHIN_NOISE = 1e-3
"""The same for out-and-back takes of 60 deg: arcs half as long as the one-way takes'
120 deg leave centres and directions about twice as uncertain (0.3-0.5 mm seen); a
reversed axis is still metres off."""

SAME_TABLE = 1e-12
"""The CLI and the API run the same settle and identification on the same file: their
tables agree to rounding (m, rad)."""

SKEW6 = DHTable.from_array(
    [
        [0.10, 0.7, 0.30, 0.1],
        [0.35, -0.5, 0.05, 0.3],
        [0.25, 1.1, -0.08, -0.2],
        [0.12, -0.9, 0.20, 0.4],
        [0.08, 0.6, 0.10, -0.3],
        [0.05, 0.4, 0.12, 0.2],
    ],
    "RRRRRR",
)
"""An all-skew 6R: no two axes parallel or meeting, every a and alpha non-zero."""

SKEW6_HOME = np.array([0.1, -0.3, 0.4, 0.2, -0.2, 0.3])
"""Its recording pose (rad): non-zero, so theta carries it."""

STANFORD_HOME = np.array([0.2, -0.3, 0.25, 0.3, 0.4, -0.2])
"""The Stanford arm's recording pose (rad; joint 3 in m)."""

TRACKED_POINT = np.array([0.05, 0.03, 0.04])
"""The tracked point in frame n (m): off every axis of both arms."""

REVERSED_ORDER = (6, 5, 4, 3, 2, 1)
PAIRS_SWAPPED = (2, 1, 4, 3, 6, 5)


def _robot(table: DHTable, home: np.ndarray, name: str) -> RobotModel:
    """A robot of ``table`` whose protocol sweeps each joint around ``home``."""
    joints = tuple(
        RobotJoint(f"j{k}", t, -math.pi, math.pi, float(h), float(h), float(h))  # type: ignore[arg-type]
        for k, (t, h) in enumerate(zip(table.joint_types, home, strict=True), start=1)
    )
    return RobotModel(name, name, table, joints, {}, TRACKED_POINT, None, "test")


def _one_way_first(robot: RobotModel) -> list[tuple[float, float]]:
    """home - 40 -> home + 80 deg (or -40 / +80 mm) and back: the longest sweep is positive."""
    step = {"R": math.radians(40.0), "P": 0.04}
    return [(j.home - step[j.type], j.home + 2 * step[j.type]) for j in robot.joints]


def _out_and_back(robot: RobotModel) -> list[tuple[float, float]]:
    """home -> +60 deg (or +80 mm) -> home: two equal sweeps, opposite ways."""
    step = {"R": math.radians(60.0), "P": 0.08}
    return [(j.home, j.home + step[j.type]) for j in robot.joints]


def _take_file(path: Path, robot: RobotModel, sweeps, order=None, seed: int = 1):
    take = simulate_take(robot, noise=NOISE, sweeps=sweeps, order=order, seed=seed)
    tf.write_npy(path, take.times, take.points)
    return take


def _fk_off(table: DHTable, truth: DHTable, home: np.ndarray) -> float:
    q = np.random.default_rng(0).uniform(-1.0, 1.0, (300, truth.n)) * np.where(
        np.array(list(truth.joint_types)) == "R", math.pi, 0.1
    )
    return fk_error(table, truth, home, home + q, TRACKED_POINT)


def _cli_json(capsys, *args: str) -> dict:
    assert main(["identify", *args, "--format", "json"]) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def _cli_refusal(capsys, *args: str) -> str:
    assert main(["identify", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err.removeprefix("dhscope: ").removeprefix("error: ")


def _spelled_as(text: str, ours: InputNames, theirs: InputNames) -> str:
    """``text`` with ``ours`` option names put as ``theirs`` spells them (longest first,
    so that one name inside another is not replaced twice)."""
    pairs = sorted(
        zip(vars(ours).values(), vars(theirs).values(), strict=True), key=lambda p: -len(p[0])
    )
    marks = {}
    for k, (mine, _) in enumerate(pairs):
        marks[f"\x00{k}\x00"] = mine
        text = text.replace(mine, f"\x00{k}\x00")
    for k, (_, other) in enumerate(pairs):
        text = text.replace(f"\x00{k}\x00", other)
    return text


def _api_refusal(*args, **kwargs) -> str:
    with pytest.raises(InputError) as caught:
        identify_recording(*args, **kwargs)
    return str(caught.value)


# ------------------------------------------------------------------------- take order


@pytest.mark.parametrize("order", [REVERSED_ORDER, PAIRS_SWAPPED], ids=["6..1", "2,1,4,3,6,5"])
def test_a_take_in_another_order_is_right_with_its_take_order(tmp_path, capsys, order):
    robot = _robot(SKEW6, SKEW6_HOME, "skew6")
    path = tmp_path / "take.npy"
    _take_file(path, robot, _one_way_first(robot), order=order)
    home_deg = ",".join(f"{math.degrees(h):.12g}" for h in SKEW6_HOME)
    given = ["--take-order", ",".join(map(str, order))]
    doc = _cli_json(capsys, str(path), "--joint-types", "RRRRRR", "--home", home_deg, *given)
    table = DHTable.from_array(
        [[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["dh"]], "RRRRRR"
    )
    assert _fk_off(table, SKEW6, SKEW6_HOME) < FK_WITHIN_NOISE
    notes = " ".join(doc["notes"])
    assert f"sweeps taken as joints {','.join(map(str, order))}" in notes
    # Without it, sweep k is joint k, and the notes say so (the table is another robot's).
    api = identify_recording(path, "RRRRRR", home=SKEW6_HOME)
    assert any("sweep k taken as joint k" in n for n in api.notes)
    assert _fk_off(api.table, SKEW6, SKEW6_HOME) > 100 * FK_WITHIN_NOISE


def test_the_stanford_arm_jogged_6_to_1_is_refused_naming_the_order_then_right(tmp_path, capsys):
    robot = _robot(STANFORD, STANFORD_HOME, "stanford")
    path = tmp_path / "take.npy"
    _take_file(path, robot, _one_way_first(robot), order=REVERSED_ORDER)
    cli = _cli_refusal(capsys, str(path), "--joint-types", "RRPRRR")
    assert "were the joints moved in another order? give --take-order or --joint-log" in cli
    api = _api_refusal(path, "RRPRRR")
    assert api == _spelled_as(cli, command_line_names(), API_NAMES)
    ident = identify_recording(path, "RRPRRR", home=STANFORD_HOME, take_order=REVERSED_ORDER)
    assert _fk_off(ident.table, STANFORD, STANFORD_HOME) < FK_WITHIN_NOISE


def test_an_arc_where_a_prismatic_joint_is_expected_is_refused_naming_the_order():
    # One-way sweeps (one moving segment each): the count fits, the curve does not.
    # (take_sim's one-way mode puts each joint at its start during the pause before, a
    # jump no real take has: only the refusal is asked of it here.)
    robot = _robot(STANFORD, STANFORD_HOME, "stanford")
    take = simulate_take(
        robot,
        noise=NOISE,
        sweeps=_one_way_first(robot),
        order=(1, 2, 4, 3, 5, 6),
        out_and_back=False,
        seed=1,
    )
    rec = Recording((JointRecording(take.points, "take.npy", times=take.times),))
    with pytest.raises(InputError) as refused:
        identify_recording(rec, "RRPRRR")
    assert str(refused.value).startswith("take.npy: sweep 3 of the take (")
    assert "is an arc where joint 3 (prismatic) is expected: were the joints moved in " + (
        "another order? give take_order or joint_log"
    ) in str(refused.value)


def test_a_take_order_that_is_not_the_joints_is_refused_alike(tmp_path, capsys):
    robot = load_robot("ur3")
    path = tmp_path / "take.npy"
    _take_file(path, robot, _one_way_first(robot))
    cli = _cli_refusal(capsys, str(path), "--robot", "ur3", "--take-order", "1,2,2,4,5,6")
    assert cli == "--take-order: take order 1,2,2,4,5,6 is not the joints 1..6 each once " + (
        "(the joint each sweep belongs to, in time order)"
    )
    api = _api_refusal(path, robot="ur3", take_order=(1, 2, 2, 4, 5, 6))
    assert api == _spelled_as(cli, command_line_names(), API_NAMES)
    # A take order for files of one joint each: refused, not ignored.
    rec = simulate(robot, samples=50)
    with pytest.raises(InputError, match="a take order applies to one continuous take"):
        identify_recording(rec, take_order=(1, 2, 3, 4, 5, 6))


# ------------------------------------------------------------------------- directions


def test_out_and_back_takes_follow_a_nominal_or_a_joint_log_or_are_refused(tmp_path, capsys):
    robot = _robot(SKEW6, SKEW6_HOME, "skew6")
    path = tmp_path / "take.npy"
    take = _take_file(path, robot, _out_and_back(robot))
    home_deg = ",".join(f"{math.degrees(h):.12g}" for h in SKEW6_HOME)
    args = [str(path), "--joint-types", "RRRRRR", "--home", home_deg]
    cli = _cli_refusal(capsys, *args)
    assert "joints 1, 2, 3, 4, 5, 6: which way is positive is not in the positions" in cli
    assert "give a joint log (--joint-log), a nominal (--nominal or --robot), or a take " in cli
    assert "that goes one way first; or accept the guess (--accept-unsigned-axes)" in cli
    api = _api_refusal(path, "RRRRRR", home=SKEW6_HOME)
    assert api == _spelled_as(cli, command_line_names(), API_NAMES)
    # A nominal settles them: the identified table is the robot's.
    followed = identify_recording(path, "RRRRRR", home=SKEW6_HOME, nominal=SKEW6)
    assert _fk_off(followed.table, SKEW6, SKEW6_HOME) < OUT_AND_BACK_WITHIN_NOISE
    assert all(f.direction_source == "nominal" for f in followed.fits or ())
    assert not any("opposite ways" in w for w in followed.warnings)
    # So does a joint log (the controller's own clock).
    log = tmp_path / "rtde.csv"
    header = "timestamp," + ",".join(f"actual_q_{j}" for j in range(6))
    rows = np.column_stack([take.times + 1234.5, take.q])
    np.savetxt(log, rows, delimiter=",", header=header, comments="", fmt="%.9f")
    doc = _cli_json(capsys, *args, "--joint-log", str(log))
    logged = DHTable.from_array(
        [[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["dh"]], "RRRRRR"
    )
    assert _fk_off(logged, SKEW6, SKEW6_HOME) < OUT_AND_BACK_WITHIN_NOISE
    # Accepted: the table is printed, with the guess said first among the warnings.
    doc = _cli_json(capsys, *args, "--accept-unsigned-axes")
    assert doc["warnings"][0].startswith("joints 1, 2, 3, 4, 5, 6: which way is positive")
    assert "may be reversed" in doc["warnings"][0]


def test_the_stanford_arm_out_and_back_follows_its_nominal(tmp_path):
    robot = _robot(STANFORD, STANFORD_HOME, "stanford")
    path = tmp_path / "take.npy"
    _take_file(path, robot, _out_and_back(robot))
    with pytest.raises(InputError, match="joints 1, 2, 3, 4, 5, 6: which way is positive"):
        identify_recording(path, "RRPRRR", home=STANFORD_HOME)
    ident = identify_recording(path, "RRPRRR", home=STANFORD_HOME, nominal=STANFORD)
    assert _fk_off(ident.table, STANFORD, STANFORD_HOME) < OUT_AND_BACK_WITHIN_NOISE


# ------------------------------------------------------------------------- front doors


def test_the_python_api_identifies_a_take_as_the_cli_does(tmp_path, capsys):
    robot = load_robot("ur3")
    path = tmp_path / "take.npy"
    _take_file(path, robot, _one_way_first(robot), seed=4)
    ident = identify_recording(path, "RRRRRR", home=robot.home)
    home_deg = ",".join(f"{math.degrees(h):.12g}" for h in robot.home)
    doc = _cli_json(capsys, str(path), "--joint-types", "RRRRRR", "--home", home_deg)
    cli = np.array([[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["dh"]])
    np.testing.assert_allclose(ident.table.as_array(), cli, atol=SAME_TABLE)
    assert _fk_off(ident.table, robot.dh, np.asarray(robot.home)) < FK_WITHIN_NOISE


def test_three_of_the_ur3s_sweeps_get_one_refusal_from_every_front_door(tmp_path, capsys):
    rec = simulate(load_robot("ur3"), samples=60)
    folder = tmp_path / "three"
    folder.mkdir()
    for k, joint in enumerate(rec.joints[:3], start=1):
        np.savetxt(folder / f"j{k}.csv", joint.points, delimiter=",")
    cli = _cli_refusal(capsys, str(folder), "--robot", "ur3")
    assert cli.startswith("--robot ur3: 3 recordings, but ur3 has 6 joints (RRRRRR)")
    assert _api_refusal(folder, robot="ur3") == _spelled_as(cli, command_line_names(), API_NAMES)
    with pytest.raises(InputError) as viewer:
        load_source(Inputs(robot="ur3", recording_paths=(folder,)))
    assert str(viewer.value) == _spelled_as(cli, command_line_names(), VIEWER_NAMES)


def test_each_value_says_where_it_came_from(tmp_path):
    robot = load_robot("cobra650")
    rec = simulate(robot, samples=40)
    write_recording(rec, tmp_path)
    from_yaml = settle_inputs(read_recording([tmp_path]), StatedInputs(robot="cobra650"), API_NAMES)
    assert from_yaml.joint_types.source == "recording.yaml"
    assert from_yaml.initial_positions.source == "recording.yaml"
    assert from_yaml.tracked_offsets.source == "recording.yaml"
    assert from_yaml.nominal.source == "robot" and from_yaml.nominal.value is not None
    np.testing.assert_array_equal(from_yaml.nominal.value.as_array(), robot.dh.as_array())
    plain = read_recording([tmp_path / f"j{k}.csv" for k in range(1, 5)])
    by_robot = settle_inputs(plain, StatedInputs(robot=robot), API_NAMES)
    assert by_robot.joint_types == type(by_robot.joint_types)(robot.joint_types, "robot")
    assert by_robot.initial_positions.source == "robot"
    assert by_robot.tracked_offsets.source == "robot"
    typed = settle_inputs(
        plain, StatedInputs(joint_types="rrpr", home=np.zeros(4), robot=robot), API_NAMES
    )
    assert typed.joint_types.value == "RRPR" and typed.joint_types.source == "argument"
    assert typed.initial_positions.source == "argument"
    bare = settle_inputs(plain, StatedInputs(), API_NAMES)
    assert bare.joint_types.source == bare.initial_positions.source == "default"
    assert bare.home is None  # the pipeline then takes zeros and warns
    assert bare.nominal.value is None and bare.tracked_offsets.value == {}


def test_column_major_points_are_fitted_without_being_changed():
    # A (N, 4) .npy take read as columns is column-major; the chunked fits once
    # subtracted their centre from the caller's own array (and split such takes wrong).
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 2.0, 500)
    rows = np.column_stack([np.cos(t), np.sin(t), 0.2 + 0 * t]) + rng.normal(0, 1e-4, (500, 3))
    columns = np.asfortranarray(rows)
    from dhscope.identify.geometry.fits import robust_inliers
    from dhscope.identify.geometry.joint_fit import fit_joint

    robust_inliers(columns, "R")
    np.testing.assert_array_equal(columns, rows)
    assert fit_joint(columns, "R").radius == pytest.approx(1.0, abs=1e-3)


def test_a_recording_yaml_names_a_take_and_its_order(tmp_path, capsys):
    robot = _robot(STANFORD, STANFORD_HOME, "stanford")
    _take_file(tmp_path / "take.npy", robot, _one_way_first(robot), order=REVERSED_ORDER)
    joints = "\n".join(
        f"  - {{type: {t}, home: {float(h)!r}}}"
        for t, h in zip(STANFORD.joint_types, STANFORD_HOME, strict=True)
    )
    yaml = tmp_path / "recording.yaml"
    yaml.write_text(f"take: take.npy\ntake_order: [6, 5, 4, 3, 2, 1]\njoints:\n{joints}\n")
    doc = _cli_json(capsys, str(tmp_path))
    table = DHTable.from_array(
        [[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["dh"]], "RRPRRR"
    )
    assert _fk_off(table, STANFORD, STANFORD_HOME) < FK_WITHIN_NOISE
    # The argument wins over the file: in time order, the take is refused naming the order.
    refused = _cli_refusal(capsys, str(tmp_path), "--take-order", "1,2,3,4,5,6")
    assert "were the joints moved in another order?" in refused
    yaml.write_text(f"take: take.npy\ntake_order: [6, 5, 4, 3, 2, 2]\njoints:\n{joints}\n")
    refused = _cli_refusal(capsys, str(tmp_path))
    assert refused.startswith(f"{yaml}: line 2: take_order 6,5,4,3,2,2 is not the joints 1..6")


@pytest.mark.parametrize(
    ("cli_args", "api_kwargs"),
    [
        (["--home", "0,0"], {"home": [0.0, 0.0]}),
        (["--joint-types", "RRX"], {"joint_types": "RRX"}),
        (["--joint-types", "RRR"], {"joint_types": "RRR"}),
        (["--tracked-offset", "9:0.1,0,0"], {"tracked_offsets": {9: [0.1, 0, 0]}}),
        (["--take-order", "6,5,4,3,2,1"], {"take_order": (6, 5, 4, 3, 2, 1)}),
        (["--nominal", "cobra650"], {"nominal": "cobra650"}),
    ],
    ids=["home count", "letters", "type count", "offset joint", "order of files", "nominal"],
)
def test_the_same_bad_input_is_refused_in_the_same_words(tmp_path, capsys, cli_args, api_kwargs):
    write_recording(simulate(load_robot("ur3"), samples=40), tmp_path)
    cli = _cli_refusal(capsys, str(tmp_path), *cli_args)
    assert _api_refusal(tmp_path, **api_kwargs) == _spelled_as(cli, command_line_names(), API_NAMES)

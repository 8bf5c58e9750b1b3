"""One continuous take: split into sweeps, signed by the longest sweep, robust to spikes.

Truth: simulated takes (``simulate/continuous_take.py``) of bundled robots, whose true sweep
times, joint values and nominal DH are known; and the paper's per-joint protocol
(``identify/simulate/recordings.py``) for the spike test.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from dhscope.app.cli import main
from dhscope.identify.errors import GeometryError, RecordingError
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.geometry.conventions import PAPER, RECOMMENDED
from dhscope.identify.geometry.fits import joint_coordinate, longest_sweep
from dhscope.identify.geometry.joint_fit import fit_joint
from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.recording import JointRecording, Recording
from dhscope.identify.io.robots import load_robot
from dhscope.identify.io.segment import read_joint_log, split_at, split_recording, take_timeline
from dhscope.identify.pipeline import identify
from dhscope.identify.simulate.continuous_take import simulate_take
from dhscope.identify.simulate.recordings import simulate
from tests import tracker_files as tf

NOISE = 5e-5
"""Tracker noise per coordinate (m): 0.05 mm, a good optical system."""

SPLIT_TOL_S = 0.15
"""Sweep boundaries found within this (s) of the true start and end of the motion:
the slowest 1-2 % of each cosine profile is under the noise."""

FK_WITHIN_NOISE = 3e-4
"""Forward kinematics against the nominal: the paper's protocol with this noise gives
~0.08 mm; a correct split of the take must stay well under 0.3 mm (a flipped axis is
hundreds of mm off)."""


def _asymmetric(robot) -> list[tuple[float, float]]:
    """home - 40 -> home + 80 (deg, or -40 / +80 mm): out and back, one long sweep."""
    out = []
    for j in robot.joints:
        step = math.radians(40.0) if j.type == "R" else 0.04
        out.append((j.home - step, j.home + 2 * step))
    return out


def _take_recording(take, orientations: bool = False) -> Recording:
    joint = JointRecording(
        take.points,
        "take",
        times=take.times,
        orientations=take.quaternions if orientations else None,
    )
    return Recording(joints=(joint,))


@pytest.mark.parametrize("name", ["ur3", "cobra650", "iiwa7"])
def test_a_take_splits_and_identifies_within_noise(name):
    robot = load_robot(name)
    take = simulate_take(robot, noise=NOISE, sweeps=_asymmetric(robot), seed=2)
    rec, split = split_recording(_take_recording(take), robot.joint_types)
    assert len(split.sweeps) == robot.dh.n
    for sweep, (t0, t1) in zip(split.sweeps, take.spans, strict=True):
        assert abs(sweep.t_start - t0) < SPLIT_TOL_S and abs(sweep.t_end - t1) < SPLIT_TOL_S
    ident = identify(
        rec, robot.joint_types, RECOMMENDED, home=np.asarray(robot.home), nominal=robot.dh
    )
    assert ident.comparison is not None and ident.comparison.fk_max < FK_WITHIN_NOISE
    truth = frame_poses(robot.dh, np.asarray(robot.home))
    for j, fit in enumerate(ident.fits or ()):
        # Out and back: the net motion is nothing, so the old net-angle rule had no sign.
        net = joint_coordinate(fit, fit.points)
        assert abs(net[-1] - net[0]) < 0.05 * np.ptp(net)
        assert fit.axis.direction @ truth[j, :3, 2] > 0.999, f"joint {j + 1} flipped"
        assert any("one-way sweeps" in n for n in fit.notes)
    assert any(n.startswith("take split by motion") for n in ident.notes)


def test_the_timeline_gives_times_speed_and_segments_by_joint():
    robot = load_robot("ur3")
    take = simulate_take(robot, noise=NOISE, sweeps=_asymmetric(robot), seed=3)
    _, split = split_recording(_take_recording(take), robot.joint_types)
    line = take_timeline(split)
    assert line.times.shape == line.speed.shape == take.times.shape
    joints = [j for _, _, j in line.segments]
    assert joints == sorted(joints) and set(joints) == set(range(1, 7))
    # Out and back with dwells: three moving segments per joint.
    assert len(line.segments) == 3 * 6
    still = take.moving_joint == 0
    assert np.median(line.speed[still]) < line.threshold < np.median(line.speed[~still])


def test_a_take_that_does_not_split_into_n_is_refused():
    robot = load_robot("ur3")
    take = simulate_take(robot, noise=NOISE, sweeps=_asymmetric(robot), seed=2)
    with pytest.raises(RecordingError, match=r"splits into 6 sweeps, not the 5 joints expected"):
        split_recording(_take_recording(take), "RRRRR")


def test_similar_opposite_sweeps_warn_and_a_joint_log_settles_them(tmp_path):
    # The UR3's own protocol starts joint 2 at home, so its take is home -> start -> home:
    # two equal sweeps, opposite ways.
    robot = load_robot("ur3")
    take = simulate_take(robot, noise=NOISE, seed=5)
    home = np.asarray(robot.home)
    rec, _ = split_recording(_take_recording(take), robot.joint_types)
    ident = identify(rec, robot.joint_types, RECOMMENDED, home=home, nominal=robot.dh)
    assert any("opposite ways" in w for w in ident.warnings)
    log = tmp_path / "rtde.csv"
    header = "timestamp," + ",".join(f"actual_q_{j}" for j in range(6))
    rows = np.column_stack([take.times + 1234.5, take.q])  # the controller's own clock
    np.savetxt(log, rows, delimiter=",", header=header, comments="", fmt="%.6f")
    rec, split = split_recording(_take_recording(take), robot.joint_types, log)
    assert split.source.startswith("joint log")
    for sweep, (t0, t1) in zip(split.sweeps, take.spans, strict=True):
        assert abs(sweep.t_start - t0) < SPLIT_TOL_S and abs(sweep.t_end - t1) < SPLIT_TOL_S
    ident = identify(rec, robot.joint_types, RECOMMENDED, home=home, nominal=robot.dh)
    assert not any("opposite ways" in w for w in ident.warnings)
    assert all(f.direction_source == "joint-log" for f in ident.fits or ())
    assert ident.comparison is not None and ident.comparison.fk_max < FK_WITHIN_NOISE


def test_cli_identifies_a_motive_take(tmp_path, capsys):
    robot = load_robot("ur3")
    take = simulate_take(robot, noise=NOISE, sweeps=_asymmetric(robot), seed=6)
    base = np.array([0.3, 0.2, 0.0]) + np.zeros_like(take.points)
    path = tmp_path / "Take 2026-12-15 01.00.00 AM.csv"
    tf.write_motive(path, take.times, {"Arm:tip": take.points, "Base:m1": base})
    assert main(["identify", str(path), "--robot", "ur3", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    notes = " ".join(doc["notes"])
    assert "6 sweeps: j1" in notes and "units: mm (from the header's Length Units)" in notes
    assert "static markers ignored" in notes and "up axis Y" in notes
    assert all(j["direction_source"] == "sweep" and j["outliers"] == 0 for j in doc["joints"])
    assert main(["identify", str(path), "--joint-types", "RRRRR"]) == 2
    assert "splits into 6 sweeps, not the 5" in capsys.readouterr().err


def _spiky(points: np.ndarray, rng: np.random.Generator, fraction: float = 0.02) -> np.ndarray:
    out = points.copy()
    count = round(fraction * len(points))
    picked = rng.choice(len(points), size=count, replace=False)
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    out[picked] += direction * rng.uniform(0.005, 0.05, size=(count, 1))
    return out


def test_two_percent_spikes_move_the_result_less_than_its_uncertainty():
    robot = load_robot("ur3")
    home, types = np.asarray(robot.home), robot.joint_types
    tables, spiky_diff = [], []
    q = np.random.default_rng(9).uniform(-math.pi, math.pi, (200, 6))
    from dhscope.identify.forms.kinematics import fk_deviation

    for seed in range(6):
        rec = simulate(robot, samples=400, noise=NOISE, seed=seed)
        clean = identify(rec, types, RECOMMENDED, home=home).table
        rng = np.random.default_rng(100 + seed)
        joints = tuple(
            JointRecording(_spiky(jr.points, rng), jr.source, jr.name) for jr in rec.joints
        )
        spiky = identify(Recording(joints=joints), types, RECOMMENDED, home=home)
        assert all("set aside as outliers" in w for w in spiky.warnings[:6])
        tables.append(clean)
        spiky_diff.append(fk_deviation(spiky.table, clean, q).max())
    # Uncertainty: how far tables of equally good recordings (other noise draws) differ.
    spread = [fk_deviation(a, tables[0], q).max() for a in tables[1:]]
    assert max(spiky_diff) < np.median(spread), (spiky_diff, spread)
    # Without the robust fit (the paper's rules fit every sample) the spikes wreck it.
    rec = simulate(robot, samples=400, noise=NOISE, seed=0)
    rng = np.random.default_rng(100)
    joints = tuple(JointRecording(_spiky(jr.points, rng), jr.source, jr.name) for jr in rec.joints)
    try:
        plain = identify(Recording(joints=joints), types, PAPER, home=home)
        assert fk_deviation(plain.table, tables[0], q).max() > 10 * max(spiky_diff)
    except GeometryError as exc:
        assert "arc too short for its noise" in str(exc)


def test_outliers_are_refused_only_when_nothing_is_left():
    rng = np.random.default_rng(0)
    junk = rng.normal(size=(200, 3))
    with pytest.raises(GeometryError):
        fit_joint(junk, "R", source="junk.csv")


def test_longest_sweep_reads_out_and_back_motions():
    t = np.linspace(0, 1, 400)
    out_back = np.concatenate(
        [np.linspace(0, -0.5, 100), np.linspace(-0.5, 1.2, 200), np.linspace(1.2, 0, 100)]
    )
    sweep = longest_sweep(out_back + np.random.default_rng(0).normal(0, 1e-3, 400), 6e-3)
    assert sweep.sign == 1 and sweep.count == 3 and not sweep.ambiguous
    assert sweep.length == pytest.approx(1.7, abs=0.02)
    there_back = np.concatenate([np.linspace(0, 1, 200), np.linspace(1, 0, 200)])
    assert longest_sweep(there_back).ambiguous
    assert longest_sweep(-t).sign == -1 and longest_sweep(-t).count == 1


def test_orientation_makes_the_small_radius_axis_better():
    # The KUKA's seventh joint sweeps a point 5 mm off its axis.
    robot = load_robot("iiwa7")
    z7 = frame_poses(robot.dh, np.asarray(robot.home))[6, :3, 2]
    errors_points, errors_orient = [], []
    for seed in range(3):
        take = simulate_take(
            robot,
            noise=NOISE,
            rotation_noise=math.radians(0.05),
            sweeps=_asymmetric(robot),
            seed=seed,
        )
        rec, _ = split_recording(_take_recording(take, orientations=True), robot.joint_types)
        j7 = rec.joints[6]
        plain = fit_joint(j7.points, "R")
        oriented = fit_joint(j7.points, "R", orientations=j7.orientations)
        assert plain.radius == pytest.approx(0.005, abs=2e-4)
        assert oriented.direction_source == "orientation"
        errors_points.append(math.acos(min(1.0, plain.axis.direction @ z7)))
        errors_orient.append(math.acos(min(1.0, oriented.axis.direction @ z7)))
    rms = lambda e: float(np.sqrt(np.mean(np.square(e))))  # noqa: E731
    assert rms(errors_orient) < rms(errors_points) / 5, (errors_orient, errors_points)


def test_edited_boundaries_recut_the_take():
    robot = load_robot("ur3")
    take = simulate_take(robot, noise=NOISE, sweeps=_asymmetric(robot), seed=3)
    rec0 = _take_recording(take)
    _, split = split_recording(rec0, robot.joint_types)
    spans = [(s.t_start + 0.5, s.t_end - 0.5) for s in split.sweeps]
    rec, edited = split_at(rec0, split, spans)
    for joint, (t0, t1) in zip(rec.joints, spans, strict=True):
        assert joint.times[0] >= t0 and joint.times[-1] <= t1
    assert edited.source.endswith("edited")
    with pytest.raises(RecordingError, match="joint 1"):
        split_at(rec0, split, [(100.0, 100.001)] + spans[1:])


def test_per_joint_files_that_go_out_and_back(tmp_path, capsys):
    robot = load_robot("ur3")
    take = simulate_take(robot, noise=NOISE, sweeps=_asymmetric(robot), seed=7)
    rec, _ = split_recording(_take_recording(take), robot.joint_types)
    for j, joint in enumerate(rec.joints, start=1):
        rows = np.column_stack([joint.times, joint.points])
        np.savetxt(tmp_path / f"j{j}.csv", rows, delimiter=",", fmt="%.9f")
    assert main(["identify", str(tmp_path), "--robot", "ur3", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["nominal"]["fk_max"] < FK_WITHIN_NOISE, doc["nominal"]


def test_a_ros_joint_states_log_is_read(tmp_path):
    times = np.linspace(0.0, 2.0, 21)
    q = np.column_stack([np.sin(times), np.cos(times)])
    log = tmp_path / "joint_states.csv"
    lines = [
        "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.name0,"
        "field.name1,field.position0,field.position1,field.velocity0,field.velocity1"
    ]
    for k, (t, (a, b)) in enumerate(zip(times, q, strict=True)):
        ns = int(1_700_000_000e9 + t * 1e9)
        lines.append(f"{ns},{k},{ns},base,j1,j2,{a:.9f},{b:.9f},0.0,0.0")
    log.write_text("\n".join(lines) + "\n")
    got = read_joint_log(log, 2)
    np.testing.assert_allclose(got.times, times, atol=1e-6)
    np.testing.assert_allclose(got.values, q, atol=1e-9)
    with pytest.raises(RecordingError, match="2 joint columns"):
        read_joint_log(log, 3)


@pytest.mark.shared
def test_the_real_sawyers_pose_logs_use_orientation(faria_data):
    # SAWYER1's jointK.log files are flange poses (t,x,y,z,qx,qy,qz,qw) read from the robot.
    robot = load_robot("sawyer")
    files = [faria_data / "SAWYER1" / f"joint{k}.log" for k in range(7)]
    rec = read_recording(files)
    assert all(j.orientations is not None for j in rec.joints)
    home = np.asarray(robot.home)
    # The fits are the subject: the refinement fits positions only (it would bring both
    # to the same position-only optimum).
    conv = replace(RECOMMENDED, refine=False)
    with_rot = identify(rec, robot.joint_types, conv, home=home, nominal=robot.dh)
    plain = Recording(joints=tuple(replace(j, orientations=None) for j in rec.joints))
    without = identify(plain, robot.joint_types, conv, home=home, nominal=robot.dh)
    assert all(f.direction_source == "orientation" for f in with_rot.fits or ())
    # Closer to the datasheet's twists (0.33 deg -> 0.12 deg off at worst).
    worst = lambda i: float(np.abs(i.comparison.difference[:, 1]).max())  # noqa: E731
    assert worst(with_rot) < 0.5 * worst(without)
    # The paper's rules keep to positions, as its code did.
    paper = identify(rec, robot.joint_types, PAPER, home=home)
    assert all(f.direction_source == "sweep" for f in paper.fits or ())


def test_orientation_that_is_not_one_rotation_is_not_used(tmp_path):
    robot = load_robot("ur3")
    rec = simulate(robot, samples=200, noise=NOISE, seed=1)
    pts = rec.joints[0].points
    rng = np.random.default_rng(0)
    random_q = rng.normal(size=(len(pts), 4))
    random_q /= np.linalg.norm(random_q, axis=1, keepdims=True)
    fit = fit_joint(pts, "R", orientations=random_q)
    assert fit.direction_source == "sweep" and "do not share one axis" in fit.notes[-1]
    still = np.tile([0.0, 0.0, 0.0, 1.0], (len(pts), 1))
    fit = fit_joint(pts, "R", orientations=still)
    assert fit.direction_source == "sweep" and "turned only" in fit.notes[-1]
    path = tmp_path / "j1.csv"
    rows = np.column_stack([np.arange(len(pts)) * 0.01, pts, random_q * 3.0])  # not unit
    np.savetxt(path, rows, delimiter=",", fmt="%.9f", header="t,x,y,z,qx,qy,qz,qw", comments="")
    read = read_recording([path])
    assert read.joints[0].orientations is None
    assert any("not unit quaternions" in n for n in read.notes)

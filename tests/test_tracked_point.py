"""The tracked point at the recording pose, chosen from the recording, not from a branch.

Truth: planar 2R arms simulated by the paper's protocol (identify.simulate, their own
DH forward kinematics), and a double pendulum URDF (its own forward kinematics). The
identified chain carries its tracked point (``report.tracked_point``); the figure
checked is the distance of that point from the true one over random configurations,
which a mirrored choice makes hundreds of millimetres.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dhscope.identify.forms.dh import DHRow, DHTable
from dhscope.identify.forms.kinematics import end_pose, frame_poses
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.io.recording import JointRecording, Recording
from dhscope.identify.io.robots import RobotJoint, dh_robot
from dhscope.identify.io.urdf import load_chain
from dhscope.identify.pipeline import Identification, identify
from dhscope.identify.report import to_document, tracked_point
from dhscope.identify.simulate.recordings import SimulatedRecording, simulate, write_recording
from tests.conftest import REPO

NOISE = 0.05e-3
"""Tracker noise of the noisy runs (m, per coordinate)."""

NOISE_FREE_FK = 0.01e-3
"""Noise-free: the tracked point within 0.01 mm of the truth at every configuration."""

NOISY_FK = 0.3e-3
"""0.05 mm noise: within 0.3 mm."""

FK_CONFIGURATIONS = 1000
"""Random configurations (uniform over a turn per joint) of the comparison."""

PLANAR_ARMS = {"1m+1m": (1.0, 1.0), "0.4m+0.3m": (0.4, 0.3)}
"""Link lengths (m) of the planar 2R arms."""

BENT_POSES = {"bent": (0.3, 0.7), "bent-other-way": (-0.5, -1.2)}
"""Recording poses (rad): elbow bent either way, so the mirror point is on either side."""


def planar_arm(links: tuple[float, float], pose: tuple[float, float], half: float):
    """A planar 2R arm (parallel axes along base z) swept +-``half`` about ``pose``."""
    table = DHTable((DHRow(links[0], 0, 0, 0), DHRow(links[1], 0, 0, 0)), "RR")
    return table, swept_robot(table, pose, half)


def swept_robot(table: DHTable, pose: tuple[float, ...], half: float):
    """The revolute robot of ``table`` recorded at ``pose`` (rad), each joint swept
    +-``half`` about it."""
    joints = tuple(
        RobotJoint(f"j{i}", "R", -math.pi, math.pi, q, q - half, q + half)
        for i, q in enumerate(pose, start=1)
    )
    return dh_robot(table, joints=joints)


def point_error(ident: Identification, truth: DHTable, rec: SimulatedRecording) -> float:
    """Largest distance (m) of the identified tracked point from the true one."""
    q = np.random.default_rng(7).uniform(-math.pi, math.pi, (FK_CONFIGURATIONS, truth.n))
    local = tracked_point(ident)
    assert local is not None and rec.tracked_point is not None
    ours = (end_pose(ident.table, q) @ np.append(local, 1.0))[:, :3]
    theirs = (end_pose(truth, q) @ np.append(rec.tracked_point, 1.0))[:, :3]
    return float(np.linalg.norm(ours - theirs, axis=1).max())


@pytest.mark.parametrize("noise", [0.0, NOISE], ids=["noise-free", "noise-0.05mm"])
@pytest.mark.parametrize("half_deg", [30, 60, 90])
@pytest.mark.parametrize("pose", list(BENT_POSES.values()), ids=list(BENT_POSES))
@pytest.mark.parametrize("links", list(PLANAR_ARMS.values()), ids=list(PLANAR_ARMS))
def test_planar_2r_tracked_point_is_the_recorded_one(
    links: tuple[float, float], pose: tuple[float, float], half_deg: int, noise: float
) -> None:
    table, robot = planar_arm(links, pose, math.radians(half_deg))
    rec = simulate(robot, noise=noise, seed=3)
    ident = identify(rec, "RR", resolve_conventions("recommended"), home=np.array(pose))
    choice = ident.tracked_point_choice
    assert choice is not None and len(choice.candidates) == 2  # the point and its mirror
    assert choice.decided and choice.evidence in ("sweeps", "pose")
    assert not [w for w in ident.warnings if w.startswith("tracked point")]
    assert [n for n in ident.notes if n.startswith("tracked point at the recording pose")]
    assert point_error(ident, table, rec) < (NOISY_FK if noise else NOISE_FREE_FK)


def mirror_off_sweep(table: DHTable, pose: np.ndarray, point: np.ndarray, half: float) -> float:
    """Truth of the rejected candidate's distance from the sweeps: the tracked point
    mirrored across the line of the two axes lies on both circles; beyond a +-half sweep
    about the pose, it is the chord from the sweep's nearer end."""
    frames = frame_poses(table, pose)
    p = (frames[-1] @ np.append(point, 1.0))[:3]
    c1, c2 = frames[0][:3, 3], frames[1][:3, 3]
    along = (c2 - c1) / np.linalg.norm(c2 - c1)
    rel = p - c1
    mirror = c1 + 2 * (rel @ along) * along - rel
    worst = 0.0
    for c in (c1, c2):
        u, v = p - c, mirror - c
        turn = math.atan2(float(np.cross(u, v)[2]), float(u @ v))
        beyond = max(abs(turn) - half, 0.0)
        worst = max(worst, 2 * float(np.linalg.norm(u)) * math.sin(beyond / 2))
    return worst


def test_short_sweeps_decide_by_the_sweeps_with_the_margin_reported() -> None:
    """+-30 deg: the mirror point lies far off a sweep; the JSON says how far."""
    half = math.radians(30)
    table, robot = planar_arm((1.0, 1.0), (0.3, 0.7), half)
    rec = simulate(robot, noise=NOISE, seed=1)
    ident = identify(rec, "RR", resolve_conventions("paper"), home=np.array([0.3, 0.7]))
    block = to_document(ident)["tracked_point_choice"]
    assert block["decided"] and block["evidence"] == "sweeps"
    chosen, rejected = block["candidates"]
    assert chosen["off_sweep"] < 5 * NOISE
    assert rec.tracked_point is not None
    truth = mirror_off_sweep(table, np.array([0.3, 0.7]), rec.tracked_point, half)
    assert truth > 0.1  # far off: what makes the test meaningful
    assert rejected["off_sweep"] == pytest.approx(truth, rel=0.01)
    assert block["margin"] == pytest.approx(rejected["off_sweep"] - chosen["off_sweep"])
    assert point_error(ident, table, rec) < NOISY_FK


def _plain(rec: Recording, joint_values: list[np.ndarray] | None = None) -> Recording:
    """The points alone (no recording.yaml), optionally with a joint log per joint."""
    logs: list[np.ndarray | None] = [None] * len(rec.joints)
    if joint_values is not None:
        logs = list(joint_values)
    return Recording(
        tuple(
            JointRecording(jr.points, jr.source, jr.name, joint_values=q)
            for jr, q in zip(rec.joints, logs, strict=True)
        )
    )


def test_sweeps_through_both_points_without_pose_evidence_warn_with_both() -> None:
    """+-90 deg sweeps pass through the mirror point too; points alone cannot tell."""
    _, robot = planar_arm((1.0, 1.0), (0.3, 0.7), math.radians(90))
    rec = simulate(robot, seed=2)
    ident = identify(_plain(rec), "RR", resolve_conventions("paper"), home=np.array([0.3, 0.7]))
    choice = ident.tracked_point_choice
    assert choice is not None and not choice.decided and choice.evidence == "none"
    (warning,) = [w for w in ident.warnings if w.startswith("tracked point")]
    for c in choice.candidates:
        assert "(" + ", ".join(f"{v * 1e3:.1f}" for v in c) + ") mm" in warning
    assert "a third joint" in warning and "pass through the recording pose" in warning


def test_a_joint_log_settles_what_the_sweeps_cannot() -> None:
    table, robot = planar_arm((1.0, 1.0), (0.3, 0.7), math.radians(90))
    rec = simulate(robot, noise=NOISE, seed=2)
    logs = []
    for j, meta in enumerate(rec.meta or ()):
        assert meta.start is not None and meta.end is not None
        logs.append(np.linspace(meta.start, meta.end, len(rec.joints[j].points)))
    ident = identify(
        _plain(rec, logs), "RR", resolve_conventions("recommended"), home=np.array([0.3, 0.7])
    )
    choice = ident.tracked_point_choice
    assert choice is not None and choice.evidence == "pose" and choice.decided
    assert point_error(ident, table, rec) < NOISY_FK


def test_three_joints_meet_at_one_point_and_say_nothing() -> None:
    table = DHTable(
        (DHRow(0.5, 0, 0, 0), DHRow(0.4, math.pi / 2, 0, 0), DHRow(0.3, 0, 0, 0)), "RRR"
    )
    joints = tuple(RobotJoint(f"j{i}", "R", -3, 3, 0.4, 0.0, 0.8) for i in (1, 2, 3))
    rec = simulate(dh_robot(table, joints=joints), seed=0)
    ident = identify(rec, "RRR", resolve_conventions("recommended"), home=np.full(3, 0.4))
    assert ident.tracked_point_choice is not None
    assert len(ident.tracked_point_choice.candidates) == 1
    assert not [n for n in (*ident.notes, *ident.warnings) if n.startswith("tracked point")]


DOUBLE_PENDULUM_URDF = """<?xml version="1.0"?>
<robot name="double_pendulum">
  <link name="base_link"/>
  <link name="link1"/>
  <link name="link2"/>
  <joint name="joint1" type="revolute">
    <origin xyz="0.0060872 0 0.035" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link1"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <origin xyz="0.023 0 0.1" rpy="0 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
</robot>
"""
"""example-robot-data's double_pendulum.urdf kinematics (joint origins, axes and its
0..0 limits, which the loader takes as unlimited), without meshes or inertias: two
parallel axes along base x, normal to base z."""


@pytest.mark.parametrize("noise", [0.0, NOISE], ids=["noise-free", "noise-0.05mm"])
def test_double_pendulum_simulate_then_identify_on_the_command_line(
    tmp_path: Path, noise: float
) -> None:
    urdf = tmp_path / "double_pendulum.urdf"
    urdf.write_text(DOUBLE_PENDULUM_URDF)
    chain = load_chain(urdf)
    folder = tmp_path / "sim"
    write_recording(simulate(chain, noise=noise, seed=4), folder)
    out = subprocess.run(
        [sys.executable, "-m", "dhscope", "identify", str(folder), "--format", "json"],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["tracked_point_choice"]["decided"]
    table = DHTable(
        tuple(DHRow(r["a"], r["alpha"], r["d"], r["theta"]) for r in doc["dh"]),
        doc["joint_types"],
        np.array(doc["base"]),
    )
    local = np.append(doc["tracked_point"], 1.0)
    truth_point = simulate(chain, samples=3).tracked_point
    assert truth_point is not None
    truth_local = np.append(truth_point, 1.0)
    q = np.random.default_rng(5).uniform(-math.pi, math.pi, (FK_CONFIGURATIONS, 2))
    ours = (end_pose(table, q) @ local)[:, :3]
    theirs = (chain.end_pose(q) @ truth_local)[:, :3]
    assert float(np.linalg.norm(ours - theirs, axis=1).max()) < (
        NOISY_FK if noise else NOISE_FREE_FK
    )


def test_a_stretched_arm_meets_once_however_noise_splits_the_touching_circles() -> None:
    """Recorded stretched out (q2 = 0), the two circles touch: noise makes them cross
    twice, millimetres apart; that is one meeting, not a mirror to warn about."""
    table, robot = planar_arm((1.0, 1.0), (0.3, 0.0), math.radians(60))
    rec = simulate(robot, noise=NOISE, seed=8)
    ident = identify(rec, "RR", resolve_conventions("recommended"), home=np.array([0.3, 0.0]))
    choice = ident.tracked_point_choice
    assert choice is not None and len(choice.candidates) == 1 and choice.decided
    assert not [w for w in ident.warnings if w.startswith("tracked point")]
    # Touching circles fix the point along their common tangent only to about
    # sqrt(2 r noise) (the refinement says so: second order); the merged estimate lies
    # between the crossings, on the true side of neither.
    assert rec.tracked_point is not None
    truth = (end_pose(table, np.array([0.3, 0.0])) @ np.append(rec.tracked_point, 1.0))[:3]
    assert float(np.linalg.norm(choice.point - truth)) < math.sqrt(2 * 1.0 * NOISE)


RP_ARM = DHTable((DHRow(0, -math.pi / 2, 0.3, 0), DHRow(0, 0, 0.4, 0)), "RP")
"""A revolute joint about base z, then a prismatic one along the base-horizontal z_1:
the prismatic joint's samples track a point off its axis (its tracked offset), so joint
1's circle alone passes through the tracked point."""


def test_one_locus_left_is_placed_by_the_recording_pose() -> None:
    joints = (
        RobotJoint("j1", "R", -3, 3, 0.3, -0.2, 0.8),
        RobotJoint("j2", "P", -1, 1, 0.0, -0.1, 0.1),
    )
    rec = simulate(dh_robot(RP_ARM, joints=joints), noise=NOISE, seed=2)
    assert set(rec.tracked_offsets) == {2}
    home = np.array([0.3, 0.0])
    conv = resolve_conventions("paper")
    ident = identify(rec, "RP", conv, home=home, tracked_offsets=rec.tracked_offsets)
    choice = ident.tracked_point_choice
    assert choice is not None and choice.evidence == "pose" and choice.joints == (1,)
    q = np.random.default_rng(0).uniform([-3, -0.1], [3, 0.1], (FK_CONFIGURATIONS, 2))
    local = tracked_point(ident)
    assert local is not None and rec.tracked_point is not None
    ours = (end_pose(ident.table, q) @ np.append(local, 1.0))[:, :3]
    theirs = (end_pose(RP_ARM, q) @ np.append(rec.tracked_point, 1.0))[:, :3]
    assert float(np.linalg.norm(ours - theirs, axis=1).max()) < NOISY_FK
    # The points alone cannot place it: a point of the locus is taken, and said.
    plain = identify(_plain(rec), "RP", conv, home=home, tracked_offsets=rec.tracked_offsets)
    assert plain.tracked_point_choice is not None
    assert plain.tracked_point_choice.evidence == "unplaced"
    (warning,) = [w for w in plain.warnings if w.startswith("tracked point")]
    assert "only joint 1's locus" in warning and "joint log" in warning


def test_locus_distances_are_the_distances_from_each_circle_and_line() -> None:
    """The candidates' misfits and merges, one point or hundreds at once: each point's
    distance from a revolute joint's circle (the hypotenuse of its offset along the axis
    and its radial distance minus the radius) and from a prismatic joint's line."""
    from dhscope.identify.geometry.tracked_point import _locus_distances

    table = DHTable((DHRow(0.3, 0.4, 0.1, 0.2), DHRow(0.2, -1.1, 0.05, 0.0)), "RP")
    rec = simulate(dh_robot(table), samples=400, noise=NOISE, seed=4)
    fits = identify(rec, "RP", resolve_conventions()).fits
    points = np.random.default_rng(3).normal(0.0, 0.5, (200, 3))
    want = np.empty((200, 2))
    for k, fit in enumerate(fits):
        rel = points - fit.axis.point
        axial = rel @ fit.axis.direction
        off_axis = np.linalg.norm(rel - np.outer(axial, fit.axis.direction), axis=1)
        want[:, k] = np.hypot(axial, off_axis - fit.radius) if k == 0 else off_axis
    assert [f.axis.joint_type for f in fits] == ["R", "P"]
    np.testing.assert_allclose(_locus_distances(points, fits), want, rtol=1e-12, atol=1e-15)
    one_by_one = np.array([_locus_distances(p, fits) for p in points])
    np.testing.assert_allclose(one_by_one, want, rtol=1e-12, atol=1e-15)


def test_two_joints_on_one_axis_name_a_few_of_their_many_meetings() -> None:
    """Two revolute joints on one axis, recorded without noise: both loci are the same
    circle, so every point of it fits every sample and hundreds of candidates meet. The
    choice stays undecided, its warning lists SHOWN_CANDIDATES of them and counts the
    rest (it named all 427, a line of 17,000 characters), and no std is printed in
    figures where the data fix nothing (it printed 2.9e108 mm)."""
    import re

    from dhscope.identify.geometry.tracked_point import SHOWN_CANDIDATES

    table = DHTable((DHRow(0.0, 0, 0, 0), DHRow(0.3, 0, 0.1, 0)), "RR")
    robot = swept_robot(table, (0.3, 0.7), math.radians(60))
    rec = simulate(robot, samples=2000, noise=0.0, seed=1)
    ident = identify(rec, "RR", resolve_conventions(), home=np.array([0.3, 0.7]))
    choice = ident.tracked_point_choice
    assert choice is not None and not choice.decided
    assert len(choice.candidates) > 10 * SHOWN_CANDIDATES
    # Every candidate is on the one circle the samples trace (about base z).
    samples = rec.joints[0].points
    radius, height = float(np.hypot(*samples[0, :2])), float(samples[0, 2])
    candidates = np.array(choice.candidates)
    np.testing.assert_allclose(np.hypot(*candidates[:, :2].T), radius, atol=1e-6)
    np.testing.assert_allclose(candidates[:, 2], height, atol=1e-6)
    (line,) = [w for w in ident.warnings if w.startswith("tracked point")]
    assert len(re.findall(r"\([-\d.]+, [-\d.]+, [-\d.]+\) mm", line)) == SHOWN_CANDIDATES
    assert f"and {len(choice.candidates) - SHOWN_CANDIDATES} more" in line
    assert "another of them" in line
    for warning in ident.warnings:
        assert len(warning) < 700, warning
        for figure in re.findall(r"std ([\d.]+) mm", warning):
            assert float(figure) <= 1e3, warning  # over 1 m: "not determined", no figure


def test_a_std_beyond_any_arm_is_said_to_be_not_determined() -> None:
    """The uncertainty's flags: over 1 mm (0.1 deg) barely determined, with the figure;
    over 1 m (90 deg) not determined, without one (the figure says nothing there)."""
    from dhscope.identify.calibrate.uncertainty import _flags

    names = ["a1", "d2", "alpha1", "theta2", "d3"]
    std = np.array([2e-3, 5e100, math.radians(0.5), 2.0, 1e-5])
    flags = _flags(names, std, np.ones(5, bool), np.eye(5))
    assert flags == [
        "a1 barely determined: std 2.000 mm",
        "d2 not determined by the data: std over 1 m",
        "alpha1 barely determined: std 0.500 deg",
        "theta2 not determined by the data: std over 90 deg",
    ]

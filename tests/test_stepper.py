"""The step-by-step construction, on a real viser server, with a known chain.

The chain is the UR3's nominal DH; its axes are read off ``frame_poses`` at a
non-zero recording pose (axis i+1 on frame i's z) and identified with the
``recommended`` conventions, so every identified frame is an exact DH frame and
the animation must land on it to rounding.
"""

from __future__ import annotations

import numpy as np
import pytest
import viser
import viser.transforms as vtf

from dhscope.app.viewer.stepper import (
    PHASE_MAX,
    FrameStepper,
    ghosts_for,
    landing_error,
    motion_pose,
    recording_row,
    row_for_step,
    step_count,
    step_text,
)
from dhscope.identify.conventions import resolve_conventions
from dhscope.identify.dh import DHTable
from dhscope.identify.fits import JointAxis
from dhscope.identify.kinematics import dh_matrices, frame_poses
from dhscope.identify.pipeline import Identification, identify_axes
from tests.synthetic import COBRA_LIKE as SCARA
from tests.synthetic import RECORDING_POSES as HOME
from tests.synthetic import UR3

POSE_TOL = 1e-9
"""The moving frame must land on the identified frame to this (m, and rotation entries)."""


def chain_ident(table: DHTable, preset: str = "recommended") -> Identification:
    """Exact joint axes of ``table`` at its recording pose, identified."""
    home = HOME[table.joint_types]
    poses = frame_poses(table, home)
    axes = [
        JointAxis(jt, poses[i, :3, 3].copy(), poses[i, :3, 2].copy())  # type: ignore[arg-type]
        for i, jt in enumerate(table.joint_types)
    ]
    return identify_axes(axes, resolve_conventions(preset), home=home)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def ident() -> Identification:
    return chain_ident(UR3)


def _handle_pose(handle: viser.SceneNodeHandle) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = vtf.SO3(np.asarray(handle.wxyz)).as_matrix()
    out[:3, 3] = handle.position
    return out


def test_step_count_and_rows(ident) -> None:
    n = len(ident.axes)
    assert step_count(ident) == n + 1
    assert row_for_step(0) is None
    assert [row_for_step(s) for s in range(1, n + 1)] == list(range(1, n + 1))


@pytest.mark.parametrize("table", [UR3, SCARA], ids=["ur3", "scara"])
def test_phase_four_lands_on_frame_i(server, table) -> None:
    ident = chain_ident(table)
    stepper = FrameStepper(server.scene, f"/t_land_{table.joint_types}")
    for step in range(1, step_count(ident)):
        np.testing.assert_allclose(
            motion_pose(ident, step, PHASE_MAX), ident.frames[step].pose, atol=POSE_TOL
        )
        assert max(landing_error(ident, step)) < POSE_TOL
        # Through the scene: play the motion in ticks, as the play button does.
        for phase in np.linspace(0.0, PHASE_MAX, 17):
            stepper.show(ident, step, float(phase))
        moving = stepper.handles["moving"]
        np.testing.assert_allclose(_handle_pose(moving), ident.frames[step].pose, atol=POSE_TOL)
        stepper.show(ident, step, 0.0)
        np.testing.assert_allclose(_handle_pose(moving), ident.frames[step - 1].pose, atol=POSE_TOL)
    stepper.remove()


def test_intermediate_phases_are_the_elementary_motions(ident) -> None:
    i = 2
    row = recording_row(ident, i)
    start = ident.frames[i - 1].pose
    rz, tz, tx, rx = (
        dh_matrices(0, 0, 0, row.theta),
        dh_matrices(0, 0, row.d, 0),
        dh_matrices(row.a, 0, 0, 0),
        dh_matrices(0, row.alpha, 0, 0),
    )
    np.testing.assert_allclose(motion_pose(ident, i, 1.0), start @ rz, atol=1e-12)
    np.testing.assert_allclose(motion_pose(ident, i, 2.0), start @ rz @ tz, atol=1e-12)
    np.testing.assert_allclose(motion_pose(ident, i, 3.0), start @ rz @ tz @ tx, atol=1e-12)
    np.testing.assert_allclose(motion_pose(ident, i, 4.0), start @ rz @ tz @ tx @ rx, atol=1e-12)
    half = motion_pose(ident, i, 2.5)  # halfway along a
    np.testing.assert_allclose(
        half[:3, 3], (start @ rz @ tz)[:3, 3] + 0.5 * row.a * half[:3, 0], atol=1e-12
    )
    # The row animated is the table's row with the recording pose added back.
    assert row.theta == pytest.approx(ident.table.rows[i - 1].theta + ident.home[i - 1])


@pytest.mark.parametrize("preset", ["recommended", "paper"])
@pytest.mark.parametrize("table", [UR3, SCARA], ids=["ur3", "scara"])
def test_ghosts_exactly_when_free(server, table, preset) -> None:
    ident = chain_ident(table, preset)
    stepper = FrameStepper(server.scene, f"/t_ghost_{table.joint_types}_{preset}")
    seen = set()
    for step in range(step_count(ident)):
        stepper.show(ident, step, 0.0)
        fs = ident.frames[step]
        pair = 0 < step < len(ident.axes)
        want_sign = pair and "x sign" in fs.free
        want_origin = pair and fs.origin_alternative is not None
        assert ("x sign" in stepper.ghosts) == want_sign, step
        assert ("origin" in stepper.ghosts) == want_origin, step
        assert set(stepper.ghosts) == set(ghosts_for(ident, step))
        keys = stepper.handles
        assert ("ghost_x" in keys) == want_sign and ("ghost_origin" in keys) == want_origin
        if want_sign:
            tip = keys["ghost_x"].points[0]  # type: ignore[attr-defined]
            direction = tip[1] - tip[0]
            np.testing.assert_allclose(
                direction / np.linalg.norm(direction), fs.x_alternative, atol=1e-6
            )
            np.testing.assert_allclose(keys["ghost_x/label"].position, tip[1], atol=1e-6)
        if want_origin:
            np.testing.assert_allclose(keys["ghost_origin"].position, fs.origin_alternative)
        seen.update(stepper.ghosts)
        assert ("normal" in keys) == (fs.feet is not None)
    assert "x sign" in seen
    if table is UR3:
        assert "origin" in seen  # the parallel pairs 2-3 and 3-4
    stepper.remove()


def test_step_text_explains_the_pair(ident) -> None:
    n = len(ident.axes)
    assert "base frame" in step_text(ident, 0)
    text = step_text(ident, 2)  # axes 2 and 3: parallel
    rel = ident.frames[2].relation
    assert f"Step 2 (of 0..{n})" in text and "**parallel**" in text
    assert f"{rel.real:.6f}" in text and "margin" in text and "| parallel: angle |" in text
    for word in ("rotate θ", "slide d", "slide a", "rotate α", "*What DH means here:*"):
        assert word in text
    assert "**Diagnosis:**" in text and "`paper` would give d2" in text
    assert "ghosts" in text
    assert "intersecting" in step_text(ident, 1)  # axes 1 and 2 meet
    assert f"frame {n}, the last" in step_text(ident, n)
    with pytest.raises(ValueError):
        step_text(ident, n + 1)


def test_label_follows_phase_and_remove_cleans_up(server, ident) -> None:
    root = "/t_label"
    stepper = FrameStepper(server.scene, root)
    stepper.show(ident, 2, 0.5)
    label = stepper.handles["moving/label"]
    assert label.text.startswith("1/4 θ2")  # type: ignore[attr-defined]
    stepper.show(ident, 2, 2.5)
    assert label.text.startswith("3/4 a2") and "121.83 mm of 243.65 mm" in label.text  # type: ignore[attr-defined]
    stepper.show(ident, 2, PHASE_MAX)
    assert label.text == "frame 2 reached"  # type: ignore[attr-defined]
    static = dict(stepper.handles)
    stepper.show(ident, 2, 1.0)  # same step: static nodes kept
    assert all(stepper.handles[k] is h for k, h in static.items())
    stepper.show(ident, 3, 1.0)  # another step: rebuilt
    assert stepper.handles["target"] is not static["target"]
    with pytest.raises(ValueError):
        stepper.show(ident, step_count(ident), 0.0)
    stepper.remove()
    left = [n for n in server.scene._handle_from_node_name if n.startswith(root)]
    assert left == []
    stepper.show(ident, 1, 4.0)  # usable again
    np.testing.assert_allclose(stepper.moving_pose, ident.frames[1].pose, atol=POSE_TOL)
    stepper.remove()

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

from dhscope.app.viewer.camera import CameraView, frame_points
from dhscope.app.viewer.step_model import (
    GHOST_MIN_DISTANCE,
    PHASE_MAX,
    ZERO_MOTION,
    current_motion,
    ghosts_for,
    landing_error,
    motion_pose,
    motion_sizes,
    origin_ghost,
    recording_row,
    row_for_step,
    shift_normal,
    step_count,
)
from dhscope.app.viewer.step_scene import FrameStepper
from dhscope.app.viewer.step_schedule import MOTION_SECONDS, STEP_HOLD_SECONDS, PlaySchedule
from dhscope.app.viewer.step_text import motion_label, step_blocks, step_text
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import dh_matrices, frame_poses
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.geometry.fits import JointAxis
from dhscope.identify.pipeline import Identification, identify_axes
from tests.synthetic import COBRA_LIKE as SCARA
from tests.synthetic import RECORDING_POSES as HOME
from tests.synthetic import UR3

UR3_SHOULDER_OFFSET = 0.1123
"""UR3 datasheet: the 112 mm between the shoulder's and the elbow's planes (m), where
the paper's parallel rule puts d2 on the demo."""


def demo_ident() -> Identification:
    """The viewer's demo: the UR3 simulated by the paper's protocol, bundled nominal."""
    from dhscope.app.viewer.sources import load_source
    from dhscope.app.viewer.state import ConventionChoice, Inputs
    from dhscope.identify.pipeline import fit_axes, identify

    loaded = load_source(Inputs(robot="ur3"))
    conv = ConventionChoice().resolve(has_nominal=True)
    fits = fit_axes(loaded.recording, loaded.joint_types, conv, loaded.tracked_offsets)
    return identify(
        loaded.recording,
        loaded.joint_types,
        conv,
        home=loaded.home,
        nominal=loaded.nominal,
        tracked_offsets=loaded.tracked_offsets,
        fits=fits,
    )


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
        ghost = origin_ghost(ident, step)
        assert ("x sign" in stepper.ghosts) == want_sign, step
        assert ("origin" in stepper.ghosts) == (ghost is not None), step
        assert set(stepper.ghosts) == set(ghosts_for(ident, step))
        keys = stepper.handles
        if want_sign:
            # The arrow's shaft (an ArrowSet's line child) runs along the other sign's x.
            shaft = server.scene._handle_from_node_name[keys["ghost_x"].name + "/shaft0"]
            direction = shaft.points[0][1] - shaft.points[0][0]
            np.testing.assert_allclose(
                direction / np.linalg.norm(direction), fs.x_alternative, atol=1e-6
            )
        if ghost is not None:
            np.testing.assert_allclose(keys["ghost_origin"].position, ghost.origin)
            # Never a ghost on the real origin: the whole lesson is the difference.
            assert np.linalg.norm(ghost.origin - fs.origin) > GHOST_MIN_DISTANCE
        seen.update(stepper.ghosts)
        assert ("normal" in keys) == (fs.feet is not None)
    assert "x sign" in seen
    stepper.remove()


def test_origin_ghost_is_the_rule_that_differs_most() -> None:
    # The demo (UR3 by the paper's protocol, nominal rules): axes 2-3 are parallel,
    # the nominal and previous-origin rules agree on d2 = 0 and the paper's, through
    # axis 2's circle centre in the plane of the tracked point, gives the 112 mm.
    ident = demo_ident()
    ghost = origin_ghost(ident, 2)
    assert ghost is not None and ghost.rule == "paper"
    assert ghost.d == pytest.approx(UR3_SHOULDER_OFFSET, abs=1e-3)
    fs = ident.frames[2]
    assert np.linalg.norm(ghost.origin - fs.origin) == pytest.approx(
        ghost.d - ident.table.rows[1].d, abs=1e-4
    )
    for step in range(1, len(ident.axes)):
        if ident.frames[step].relation.kind != "parallel":
            assert origin_ghost(ident, step) is None
    # An exact chain whose rules all coincide has no ghost (none on the real origin).
    exact = chain_ident(UR3)
    for step in range(1, len(exact.axes)):
        g = origin_ghost(exact, step)
        assert (
            g is None or np.linalg.norm(g.origin - exact.frames[step].origin) > GHOST_MIN_DISTANCE
        )


@pytest.mark.parametrize("offset", [-0.2, 0.05, 0.3])
def test_moving_the_normal_changes_d_not_the_robot(offset) -> None:
    ident = chain_ident(UR3)
    step = next(s for s in range(1, len(ident.axes)) if ident.frames[s].relation.kind == "parallel")
    shift = shift_normal(ident, step, offset)
    rows = ident.table.rows
    z_prev, z = ident.frames[step - 1].z, ident.frames[step].z
    assert shift.d == pytest.approx(rows[step - 1].d + offset * float(z @ z_prev), abs=1e-9)
    assert shift.d_next == pytest.approx(rows[step].d - offset, abs=1e-9)
    # Independent truth: exact parallel axes, so the FK of the new table is the same.
    assert shift.fk_change < 1e-9
    with pytest.raises(ValueError):
        shift_normal(ident, 1, offset)  # axes 1-2 intersect: the normal is fixed


def test_motion_label_format(ident) -> None:
    row = recording_row(ident, 3)
    label = motion_label(ident, 3, 0.5)
    assert (
        label == f"θ3 (1 of 4): {np.degrees(row.theta) / 2:.1f} of {np.degrees(row.theta):.1f} deg"
    )
    assert motion_label(ident, 2, 2.5).startswith("a2 (3 of 4): ")
    assert motion_label(ident, 2, 2.5).endswith(
        f"of {row.a * 0 + recording_row(ident, 2).a * 1e3:.1f} mm"
    )
    assert motion_label(ident, 2, PHASE_MAX) == "frame 2"
    assert motion_label(ident, 0, 0.0) == "frame 0 (base)"


def test_play_skips_motions_of_zero_size(ident) -> None:
    player = PlaySchedule()
    player.start(ident, 0)
    step, phase, playing = player.tick(ident, 0, 0.0, 0.05)
    assert step == 1 and playing  # step 0 has no motion: not held
    # Step by small ticks to the end: the phase never rests inside a zero motion.
    total, seen = 0.05, []
    while playing:
        step, phase, playing = player.tick(ident, step, phase, 0.05)
        total += 0.05
        k = current_motion(phase)
        if k is not None and phase > np.floor(phase):
            seen.append(motion_sizes(ident, step)[k])
    assert step == len(ident.axes) and phase == PHASE_MAX
    assert min(seen) > 0.0
    moving = sum(
        1 for s in range(1, step_count(ident)) for m in motion_sizes(ident, s) if m > ZERO_MOTION
    )
    held = sum(
        1 for s in range(step_count(ident)) if max(motion_sizes(ident, s)) > ZERO_MOTION
    )  # a step where nothing moves is not held
    expected = moving * MOTION_SECONDS + held * STEP_HOLD_SECONDS
    assert total == pytest.approx(expected, abs=0.2)
    fast = PlaySchedule(speed=4.0)
    fast.start(ident, 1)
    _, phase4, _ = fast.tick(ident, 1, 0.0, STEP_HOLD_SECONDS / 4 + 0.1)
    assert phase4 > 0.0  # four times as fast: the hold is over


def test_step_blocks_three_short_parts(ident) -> None:
    blocks = step_blocks(ident, 2, 1.5)  # axes 2-3 parallel, sliding d
    assert "**parallel**" in blocks.what and "**▶ slide d" in blocks.what
    assert blocks.what.count("\n") < 10
    assert "ε" in blocks.why and "| parallel: angle |" in blocks.why
    assert "`paper` would give d2" in blocks.careful
    assert "**▶" in blocks.row and blocks.row.count("|\n|") == 2
    assert step_blocks(ident, 0).why == ""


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


@pytest.mark.shared
def test_paper_ur3_skew_pair_at_a_kilometre_stays_framed(server, faria_data) -> None:
    # The paper's UR3 recording with a 0.01 deg angle tolerance: pair 2-3 is skew and
    # frame 2 lands on the strict common normal, about a kilometre away.
    from dhscope.identify.io.readers import read_recording
    from dhscope.identify.io.robots import load_robot
    from dhscope.identify.pipeline import identify
    from tests.paper_data import PROTOCOL

    types, home_deg, _ = PROTOCOL["UR3"]
    recording = read_recording([faria_data / "UR3"])
    conv = resolve_conventions("recommended", has_nominal=True, angle_tolerance=np.radians(0.01))
    robot = load_robot("ur3")
    ident = identify(recording, types, conv, home=np.radians(home_deg), nominal=robot.dh)
    assert ident.frames[2].relation.kind == "skew"
    far = float(np.linalg.norm(ident.frames[2].origin - ident.frames[1].origin))
    assert far > 500.0  # hundreds of metres to kilometres: the 1.19 km
    stepper = FrameStepper(server.scene, "/t_far")
    view = CameraView(position=np.array([1.2, -1.8, 1.0]), look_at=np.zeros(3))
    for step in range(step_count(ident)):
        view = frame_points(stepper.focus_points(ident, step), view)
        stepper.show(ident, step, 0.0, view)
        focus = stepper.focus_points(ident, step)
        assert np.ptp(focus, axis=0).max() < 3.0, step  # framed on the robot, not on a km
        assert all(view.in_view(focus)), step
        for p in stepper.labels.placed:
            assert p.rect[2] <= view.visible_width and p.rect[3] <= view.height, p
    stepper.show(ident, 2, 0.0, frame_points(stepper.focus_points(ident, 2), view))
    texts = stepper.label_texts.values()
    assert any("away this way" in t and ("km" in t or " m " in t) for t in texts), texts
    stepper.remove()


def test_label_follows_phase_and_remove_cleans_up(server, ident) -> None:
    root = "/t_label"
    stepper = FrameStepper(server.scene, root)
    stepper.show(ident, 2, 0.5)
    assert stepper.label_texts["moving"].startswith("θ2 (1 of 4)")
    stepper.show(ident, 2, 2.5)
    a2 = recording_row(ident, 2).a * 1e3
    assert stepper.label_texts["moving"] == f"a2 (3 of 4): {a2 / 2:.1f} of {a2:.1f} mm"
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


@pytest.mark.parametrize("table", [UR3, SCARA], ids=["ur3", "scara"])
def test_labels_never_overlap_and_the_step_is_framed(server, table) -> None:
    ident = chain_ident(table)
    stepper = FrameStepper(server.scene, f"/t_labels_{table.joint_types}")
    view = CameraView(position=np.array([1.2, -1.8, 1.0]), look_at=np.zeros(3))
    for step in range(step_count(ident)):
        view = frame_points(stepper.focus_points(ident, step), view)
        for phase in (0.0, 0.5, 1.5, 2.5, 3.5, PHASE_MAX):
            stepper.show(ident, step, phase, view)
            placed = stepper.labels.placed
            texts = [p.text for p in placed]
            assert len(texts) == len(set(texts)), texts  # one label per object
            rects = [p.rect for p in placed]
            for k, a in enumerate(rects):
                assert a[0] >= 0 and a[2] <= view.visible_width, (step, phase, texts[k])
                assert a[1] >= 0 and a[3] <= view.height, (step, phase, texts[k])
                for b in rects[k + 1 :]:
                    assert min(a[2], b[2]) <= max(a[0], b[0]) or min(a[3], b[3]) <= max(
                        a[1], b[1]
                    ), (step, phase, texts)
            if step == 0:
                assert sum(t.count("frame 0") for t in texts) == 1, texts
        assert all(view.in_view(stepper.focus_points(ident, step)))
    stepper.remove()

"""Scene hygiene: sizes from the robot, frames riding on the joints, presets, legend,
the one number format, label layout, camera framing and the end-effector readout.

Truth is independent: known geometry (a box of points, a chain's own forward
kinematics), a far frame placed by hand, and pixel geometry of a pinhole camera.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import viser.transforms as vtf

from dhscope.app.viewer.camera import CameraView, frame_points
from dhscope.app.viewer.labels import LabelSpec, label_box, layout_labels
from dhscope.app.viewer.layers import (
    FRAME_AXES_LENGTH,
    JOINT_COLORS,
    LAYER_PRESETS,
    FramesLayer,
    SceneScale,
    axis_segments,
    clip_segments,
    legend_markdown,
    preset_layers,
    riding_poses,
)
from dhscope.app.viewer.readout import end_effector, rpy_of
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.numbers import fmt_angle, fmt_length
from tests.synthetic import UR3
from tests.test_layers import make_ident

AXIS_RGB = ((255, 0, 0), (0, 255, 0), (0, 0, 255))
"""Frame axes as viser draws them."""


@pytest.fixture(scope="module")
def ident():
    return make_ident(UR3, nominal=UR3)


def test_number_format_mm_m_km() -> None:
    assert fmt_length(0.11237) == "112.37 mm"
    assert fmt_length(-0.000004) == "0.00 mm"  # no -0.00
    assert fmt_length(9.99) == "9990.00 mm"
    assert fmt_length(10.0) == "10.00 m"
    assert fmt_length(914.55) == "914.55 m"
    assert fmt_length(1190.0) == "1.19 km"
    assert fmt_length(-1290.4) == "-1.29 km"
    assert fmt_angle(math.radians(0.004)) == "0.0040 deg"
    assert fmt_angle(math.radians(-90)) == "-90.00 deg"


def test_far_frame_does_not_size_the_scene(ident) -> None:
    near = SceneScale.of(ident)
    # Frame 2 moved 1.19 km along axis 3, as a near-parallel pair taken as skew does.
    frames = list(ident.frames)
    pose = frames[2].pose.copy()
    pose[:3, 3] += 1190.0 * pose[:3, 2]
    frames[2] = dataclasses.replace(frames[2], pose=pose)
    far = dataclasses.replace(ident, frames=tuple(frames))
    scale = SceneScale.of(far)
    assert scale.extent == pytest.approx(near.extent)
    assert scale.size(FRAME_AXES_LENGTH) < 0.2  # frame axes stay robot-sized (m)
    segs = axis_segments(far, scale)
    assert float(np.abs(segs).max()) < 3 * near.extent  # no kilometre-long axes


def test_frames_ride_on_the_joints(server, ident) -> None:
    layer = FramesLayer(server.scene, "/t_ride")
    layer.update(ident, None)
    home = np.asarray(ident.home)
    np.testing.assert_allclose(riding_poses(ident, home), [f.pose for f in ident.frames])
    q = home + np.array([0.3, -0.4, 0.5, 0.2, -0.6, 0.7])
    layer.update(ident, q)
    # Truth: the chain's own FK. Frame i is fixed to link i, so its pose relative to
    # the chain's frame i is the same at every q.
    true_home, true_q = frame_poses(UR3, home), frame_poses(UR3, q)
    for i, fs in enumerate(ident.frames):
        fixed = np.linalg.inv(true_home[i]) @ fs.pose
        want = true_q[i] @ fixed
        handle = layer.frame_handle(i)
        np.testing.assert_allclose(handle.position, want[:3, 3], atol=1e-6)
        np.testing.assert_allclose(
            vtf.SO3(np.asarray(handle.wxyz)).as_matrix(), want[:3, :3], atol=1e-6
        )
    # The label is the frame's child: it rides along.
    assert layer.handles["frame3/label"].position[2] == 0.0
    layer.remove()


def test_presets_and_legend() -> None:
    assert preset_layers()["diagnosis"] is False  # strict normals off by default
    assert LAYER_PRESETS["Everything"]["diagnosis"] is True
    teach = LAYER_PRESETS["Teach"]
    assert teach["urdf"] and not any(v for k, v in teach.items() if k != "urdf")
    legend = legend_markdown(6, preset_layers(), nominal=True)
    assert legend.count("joint ") == 6 and "strict normal" not in legend
    assert "strict normal" in legend_markdown(6, LAYER_PRESETS["Everything"])


def test_joint_colours_apart_from_the_axes() -> None:
    for color in JOINT_COLORS:
        for axis in AXIS_RGB:
            assert np.linalg.norm(np.subtract(color, axis)) > 120, (color, axis)
    assert len(set(JOINT_COLORS)) == len(JOINT_COLORS)


def test_frame_points_keeps_off_the_panel() -> None:
    view = CameraView(position=np.array([2.0, -3.0, 1.5]), look_at=np.zeros(3))
    pts = np.random.default_rng(1).uniform(-0.04, 0.04, size=(50, 3)) + [0.3, 0.1, 0.2]
    framed = frame_points(pts, view)
    assert all(framed.in_view(pts, margin_px=10))
    px, _ = framed.project(pts)
    # Centred in the part left of the panel, and filling much of it (a wrist step zoomed).
    assert px[:, 0].mean() == pytest.approx(framed.visible_width / 2, abs=30)
    assert px[:, 0].max() - px[:, 0].min() > 0.3 * framed.visible_width
    np.testing.assert_allclose(framed.forward, view.forward, atol=1e-9)  # same direction
    back = framed.unproject(px[0], float(framed.project(pts[:1])[1][0]))
    np.testing.assert_allclose(back, pts[0], atol=1e-9)


def test_labels_merge_coinciding_points_and_never_overlap() -> None:
    view = CameraView(position=np.array([0.0, -2.0, 0.0]), look_at=np.zeros(3))
    p = np.zeros(3)
    specs = [
        LabelSpec("a", "frame 0", p, 3),
        LabelSpec("b", "θ1 (1 of 4): 0.0 of 45.0 deg", p + 1e-9, 0),
        *[LabelSpec(f"c{k}", f"label number {k}", p + [0.005 * k, 0, 0], 2) for k in range(8)],
    ]
    placed = layout_labels(specs, view)
    merged = [q for q in placed if "frame 0" in q.text]
    assert len(merged) == 1 and "θ1" in merged[0].text  # one label at one place
    rects = [q.rect for q in placed]
    for i, a in enumerate(rects):
        assert a[2] <= view.visible_width and a[0] >= 0
        for b in rects[i + 1 :]:
            assert min(a[2], b[2]) <= max(a[0], b[0]) or min(a[3], b[3]) <= max(a[1], b[1])
    assert any(q.leader for q in placed)  # some were set off their point
    w, h = label_box("frame 0")
    assert w > 7 * 6 and h >= 14


def test_end_effector_readout(ident) -> None:
    home = np.asarray(ident.home)
    q = home + 0.2
    out = end_effector(ident, q)
    fixed = np.linalg.inv(frame_poses(UR3, home)[-1]) @ ident.frames[-1].pose
    want = frame_poses(UR3, q)[-1] @ fixed  # frame n rides on link n
    np.testing.assert_allclose(out.position, want[:3, 3], atol=1e-9)
    roll, pitch, yaw = out.rpy
    c, s = math.cos, math.sin
    rz = np.array([[c(yaw), -s(yaw), 0], [s(yaw), c(yaw), 0], [0, 0, 1]])
    ry = np.array([[c(pitch), 0, s(pitch)], [0, 1, 0], [-s(pitch), 0, c(pitch)]])
    rx = np.array([[1, 0, 0], [0, c(roll), -s(roll)], [0, s(roll), c(roll)]])
    np.testing.assert_allclose(rz @ ry @ rx, want[:3, :3], atol=1e-9)
    assert rpy_of(np.eye(3)) == (0.0, 0.0, 0.0)
    # Against the nominal (UR3's frame n, at the flange): the tracked point's offset.
    flange = frame_poses(UR3, q)[-1][:3, 3]
    assert out.nominal_distance == pytest.approx(np.linalg.norm(want[:3, 3] - flange), abs=1e-9)
    assert "End effector" in out.markdown() and "mm" in out.markdown()


def test_stick_links_clipped_to_the_scene() -> None:
    scale = SceneScale.of_points(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]))
    segs = np.array(
        [
            [[0.5, 0.5, 0.5], [0.6, 0.5, 0.5]],  # inside: kept
            [[0.5, 0.5, 0.5], [2000.0, 0.5, 0.5]],  # to a frame 2 km away: cut
            [[3000.0, 0.0, 0.0], [4000.0, 0.0, 0.0]],  # wholly outside: a point
        ]
    )
    out = clip_segments(segs, scale, 1.0)
    np.testing.assert_allclose(out[0], segs[0])
    hi = 1.0 + scale.extent
    np.testing.assert_allclose(out[1], [[0.5, 0.5, 0.5], [hi, 0.5, 0.5]])
    np.testing.assert_allclose(out[2, 0], out[2, 1])
    assert float(np.abs(out).max()) <= hi + 1e-12

"""Scene layers on a real viser server, with an identification of a known chain.

The chain is the UR3's nominal DH (parallel axes 2-3-4, meeting wrist axes);
its axes are read off ``frame_poses`` at a non-zero recording pose, and every
joint gets noise-free points on its circle so that the points and fits layers
have something to draw. Assertions are on the handles the layers own and on
the server's scene registry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import viser
import viser.transforms as vtf

from dhscope.app.viewer.layers import (
    BASE_FRAME_SCALE,
    JOINT_COLORS,
    LAYER_NAMES,
    FramesLayer,
    NominalRobotLayer,
    SceneLayers,
    StickRobotLayer,
    rotation_wxyz,
)
from dhscope.app.viewer.scene_style import STICK_COLOR
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.geometry.fits import AxisFit
from dhscope.identify.geometry.joint_fit import fit_joint
from dhscope.identify.pipeline import Identification, identify_axes
from tests.synthetic import COBRA_LIKE as SCARA
from tests.synthetic import RECORDING_POSES as HOME
from tests.synthetic import UR3

SAMPLES = 40
"""Points per joint: enough for exact fits, few enough to keep the tests fast."""

TRACKED = np.array([0.03, 0.02, 0.05])
"""Tracked point in frame n (m), off the last axis so that joint n draws a circle."""


def _rotate_about(points: np.ndarray, c: np.ndarray, n: np.ndarray, t: float) -> np.ndarray:
    k = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
    rot = np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k
    return (points - c) @ rot.T + c


def make_ident(
    table: DHTable, preset: str = "recommended", nominal: DHTable | None = None
) -> Identification:
    """Identify ``table`` from noise-free joint recordings of its tracked point."""
    home = HOME[table.joint_types]
    poses = frame_poses(table, home)
    tip = poses[-1, :3, :3] @ TRACKED + poses[-1, :3, 3]
    fits: list[AxisFit] = []
    for j, jt in enumerate(table.joint_types, start=1):
        c, n = poses[j - 1, :3, 3], poses[j - 1, :3, 2]
        sweep = np.linspace(0.0, 1.0, SAMPLES)
        if jt == "R":
            pts = np.array([_rotate_about(tip[None], c, n, t)[0] for t in sweep])
        else:
            pts = tip + np.outer(0.1 * sweep, n)
        fits.append(fit_joint(pts, jt))  # type: ignore[arg-type]
    conv = resolve_conventions(preset, has_nominal=nominal is not None)  # type: ignore[arg-type]
    return identify_axes([f.axis for f in fits], conv, home=home, fits=fits, nominal=nominal)


@pytest.fixture(scope="module")
def ident() -> Identification:
    return make_ident(UR3)


def _names(server: viser.ViserServer, root: str) -> list[str]:
    return [n for n in server.scene._handle_from_node_name if n == root or n.startswith(root + "/")]


def _rotation(handle: viser.SceneNodeHandle) -> np.ndarray:
    return vtf.SO3(np.asarray(handle.wxyz)).as_matrix()


def test_points_per_joint_float32_and_palette(server, ident) -> None:
    layers = SceneLayers(server.scene, "/t_points")
    layers.update(ident)
    pts = layers["points"].handles
    assert sorted(pts) == [f"joint{j}" for j in range(1, 7)]
    for j in range(1, 7):
        h = pts[f"joint{j}"]
        assert h.points.shape == (SAMPLES, 3)  # type: ignore[attr-defined]
        assert h.points.dtype == np.float32 and h.precision == "float32"  # type: ignore[attr-defined]
        np.testing.assert_allclose(h.points, ident.fits[j - 1].points, atol=1e-7)  # type: ignore[attr-defined,index]
        assert tuple(h.colors.tolist()) == JOINT_COLORS[j - 1]  # type: ignore[attr-defined]
    layers.remove()


def test_fits_axes_and_normals(server, ident) -> None:
    layers = SceneLayers(server.scene, "/t_fits")
    layers.update(ident)
    fits = layers["fits"].handles
    for j, fit in enumerate(ident.fits, start=1):  # type: ignore[arg-type]
        spline = fits[f"circle{j}"]
        assert spline.closed  # type: ignore[attr-defined]
        radii = np.linalg.norm(spline.points - fit.axis.point, axis=1)  # type: ignore[attr-defined]
        np.testing.assert_allclose(radii, fit.radius, rtol=1e-5)
        np.testing.assert_allclose(fits[f"centre{j}"].position, fit.axis.point, atol=1e-12)

    arrows = layers["axes"].arrows.points  # type: ignore[attr-defined,union-attr]
    assert arrows.shape == (6, 2, 3)
    origins = np.array([f.origin for f in ident.frames])
    for k, ax in enumerate(ident.axes):
        along = arrows[k, 1] - arrows[k, 0]
        np.testing.assert_allclose(along / np.linalg.norm(along), ax.direction, atol=1e-6)
        off = arrows[k, 0] - ax.point
        assert np.linalg.norm(off - (off @ ax.direction) * ax.direction) < 1e-6  # through it
        t = (origins - arrows[k, 0]) @ ax.direction
        assert t.min() > 0 and t.max() < np.linalg.norm(along)  # spans every frame

    feet = [f.feet for f in ident.frames if f.feet is not None]
    segs = layers["normals"].handles["segments"].points  # type: ignore[attr-defined]
    np.testing.assert_allclose(segs, np.array(feet), atol=1e-6)
    layers.remove()


def test_frames_at_identified_poses(server, ident) -> None:
    layer = FramesLayer(server.scene, "/t_frames")
    layer.update(ident)
    for step in ident.frames:
        h = layer.frame_handle(step.index)
        assert h is not None
        np.testing.assert_allclose(h.position, step.origin, atol=1e-12)
        np.testing.assert_allclose(_rotation(h), step.pose[:3, :3], atol=1e-9)
        label = layer.handles[f"frame{step.index}/label"]
        assert label.text == ("frame 0 (base)" if step.index == 0 else f"frame {step.index}")  # type: ignore[attr-defined]
    base, other = layer.frame_handle(0), layer.frame_handle(1)
    assert base.axes_length == pytest.approx(other.axes_length * BASE_FRAME_SCALE)  # type: ignore[union-attr]
    assert tuple(base.origin_color) != tuple(other.origin_color)  # type: ignore[union-attr]
    layer.remove()


def test_stick_robot_follows_forward_kinematics(server, ident) -> None:
    layer = StickRobotLayer(server.scene, "/t_stick")
    layer.update(ident)  # recording pose: on top of the identified frames
    assert layer.poses is not None
    for step, pose in zip(ident.frames, layer.poses, strict=True):
        np.testing.assert_allclose(pose, step.pose, atol=1e-9)
    q = np.array([0.3, -1.1, 0.7, 0.2, -0.5, 1.3])
    layer.update(ident, q)
    want = frame_poses(ident.table, q)
    np.testing.assert_allclose(layer.end_pose, want[-1], atol=1e-12)
    links = layer.handles["links"].points  # type: ignore[attr-defined]
    assert links.shape == (2 * 6, 2, 3)
    np.testing.assert_allclose(links[-1, 1], want[-1, :3, 3], atol=1e-6)
    np.testing.assert_allclose(links[0, 0], want[0, :3, 3], atol=1e-6)
    np.testing.assert_allclose(links[1:, 0], links[:-1, 1], atol=1e-7)  # a connected chain
    frames = layer.handles["frames"]
    np.testing.assert_allclose(frames.batched_positions, want[:, :3, 3], atol=1e-6)  # type: ignore[attr-defined]
    layer.remove()


def test_nominal_robot_beside(server, ident) -> None:
    layer = NominalRobotLayer(server.scene, "/t_nominal")
    layer.update(ident)  # no nominal in this identification: nothing drawn
    assert not layer.has_content
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    layer.offset = np.array([0.0, 0.8, 0.0])
    layer.update_table(UR3, q)
    np.testing.assert_allclose(layer.end_pose, frame_poses(UR3, q)[-1], atol=1e-12)
    root = server.scene.get_handle_by_name("/t_nominal")
    np.testing.assert_allclose(root.position, [0.0, 0.8, 0.0])  # type: ignore[union-attr]
    assert tuple(layer.handles["links"].colors.tolist()) != STICK_COLOR  # type: ignore[attr-defined]

    with_nominal = make_ident(UR3, nominal=UR3)
    layers = SceneLayers(server.scene, "/t_nominal2")
    layers.update(with_nominal, q)
    assert "nominal" in layers.available()
    nominal = layers["nominal"]
    assert isinstance(nominal, NominalRobotLayer)
    np.testing.assert_allclose(nominal.end_pose, frame_poses(UR3, q)[-1], atol=1e-12)
    layer.remove()
    layers.remove()


def test_prismatic_joint_draws_a_line(server) -> None:
    ident = make_ident(SCARA)
    layers = SceneLayers(server.scene, "/t_scara")
    layers.update(ident)
    fits = layers["fits"].handles
    assert "line3" in fits and "circle3" not in fits and "centre3" not in fits
    seg = fits["line3"].points[0]  # type: ignore[attr-defined]
    assert np.linalg.norm(seg[1] - seg[0]) == pytest.approx(0.1, rel=1e-5)
    q = np.array([0.5, -0.2, 0.08, 0.3])
    layers.update(ident, q)
    stick = layers["stick"]
    assert isinstance(stick, StickRobotLayer)
    np.testing.assert_allclose(stick.end_pose, frame_poses(ident.table, q)[-1], atol=1e-12)
    layers.remove()


def test_handles_are_reused_across_convention_changes(server, ident) -> None:
    layers = SceneLayers(server.scene, "/t_reuse")
    layers.update(ident)
    before = {name: dict(layer.handles) for name, layer in layers.layers.items()}
    other = identify_axes(
        ident.axes,
        resolve_conventions("recommended", parallel_origin="paper"),
        home=ident.home,
        fits=ident.fits,
    )
    layers.update(other)
    for name, layer in layers.layers.items():
        for key, handle in layer.handles.items():
            assert before[name].get(key) is handle, (name, key)
    frames = layers["frames"]
    assert isinstance(frames, FramesLayer)
    for step in other.frames:
        np.testing.assert_array_equal(frames.frame_handle(step.index).position, step.origin)  # type: ignore[union-attr]
    layers.remove()


def test_visibility_toggles_and_stale_redraw(server, ident) -> None:
    layers = SceneLayers(server.scene, "/t_vis", visibility={"points": False})
    layers.update(ident)
    assert layers.visibility()["points"] is False
    assert not layers["points"].has_content  # hidden layers are not drawn
    root = server.scene.get_handle_by_name("/t_vis/points")
    assert root is not None and root.visible is False
    layers.set_visibility({"points": True, "frames": False, "urdf": False})  # urdf: not ours
    assert (
        root.visible is True and server.scene.get_handle_by_name("/t_vis/frames").visible is False
    )  # type: ignore[union-attr]
    assert len(layers["points"].handles) == 6  # drawn from the last identification
    assert set(layers.visibility()) == set(LAYER_NAMES)
    layers.remove()


def test_remove_leaves_no_nodes_and_redraws_after(server, ident) -> None:
    layers = SceneLayers(server.scene, "/t_remove")
    layers.update(ident)
    names = [n for layer in layers.layers.values() for n in layer.node_names()]
    assert len(names) > 40 and set(names) <= set(_names(server, "/t_remove"))
    layers.remove()
    assert _names(server, "/t_remove") == []
    assert all(server.scene.get_handle_by_name(n) is None for n in names)
    layers.update(ident)  # usable again
    assert len(layers["frames"].handles) == 2 * len(ident.frames)
    layers.remove()
    assert _names(server, "/t_remove") == []


def test_rotation_wxyz_matches_so3() -> None:
    rng = np.random.default_rng(3)
    mats = [vtf.SO3(q / np.linalg.norm(q)).as_matrix() for q in rng.normal(size=(200, 4))]
    mats += [np.diag(d) for d in ([1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1])]
    for mat in mats:
        wxyz = rotation_wxyz(np.asarray(mat, dtype=float))
        assert wxyz[0] >= 0
        np.testing.assert_allclose(vtf.SO3(wxyz).as_matrix(), mat, atol=1e-12)


def test_joint_count_change_prunes_and_reshapes(server, ident) -> None:
    layers = SceneLayers(server.scene, "/t_count")
    layers.update(ident)
    scara = make_ident(SCARA)
    layers.update(scara)
    assert sorted(layers["points"].handles) == [f"joint{j}" for j in range(1, 5)]
    assert layers["axes"].arrows.points.shape == (4, 2, 3)  # type: ignore[attr-defined,union-attr]
    assert layers["axes"].arrows.colors.shape == (4, 3)  # type: ignore[attr-defined,union-attr]
    assert len(layers["stick"].handles["frames"].batched_positions) == 5  # type: ignore[attr-defined]
    assert "frame6" not in layers["frames"].handles
    left = set(_names(server, "/t_count"))
    assert "/t_count/points/joint6" not in left and "/t_count/frames/frame5/label" not in left
    owned = {n for layer in layers.layers.values() for n in layer.node_names()}
    assert left == owned | {"/t_count"}
    layers.remove()

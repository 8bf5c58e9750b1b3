"""The URDF model's meshes as drawn: simplified, and still the model's shape."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from dhscope.app.viewer import demo_cache, display_mesh
from dhscope.identify.io.robots import load_robot
from dhscope.identify.io.urdf import load_urdf


@pytest.fixture(scope="module")
def ur3() -> tuple[trimesh.Scene, trimesh.Scene]:
    """The UR3's visual scene as in its files (at zero: a model of its own, which no
    tab has posed), and as the viewer draws it."""
    full = load_urdf(Path(load_robot("ur3").urdf)).urdf.scene
    return full, display_mesh.display_scene(full)


def _faces(scene: trimesh.Scene) -> int:
    return sum(len(g.faces) for g in scene.geometry.values())


def test_the_ur3_is_drawn_with_a_third_of_its_triangles(ur3) -> None:
    full, drawn = ur3
    assert set(drawn.geometry) == set(full.geometry)  # the same meshes, nodes and poses
    assert _faces(full) == 68_588
    assert _faces(drawn) < 0.4 * _faces(full)


def test_every_simplified_mesh_stays_within_the_tolerance_of_its_file(ur3) -> None:
    full, drawn = ur3
    tolerance = display_mesh.TOLERANCE * float(np.max(full.extents))
    assert 0.002 < tolerance < 0.003  # 0.4 % of the UR3 at zero (0.55 m): ~2.2 mm
    simplified = 0
    for name, mesh in full.geometry.items():
        shown = drawn.geometry[name]
        if len(shown.faces) == len(mesh.faces):
            continue
        simplified += 1
        # Every vertex of both, not the sample the simplification checked with.
        gap = display_mesh.surface_gap(mesh, shown, points=10**7)
        assert gap <= tolerance, (name, gap)
        np.testing.assert_allclose(shown.bounds, mesh.bounds, atol=tolerance)
    assert simplified >= 12  # of the 14 meshes over MIN_FACES triangles
    np.testing.assert_allclose(drawn.bounds, full.bounds, atol=tolerance)  # the whole arm


def test_a_decimation_that_moves_the_surface_is_refused(monkeypatch) -> None:
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.1)  # 5120 triangles

    def shrunk(points, triangles, **kwargs):  # a result 5 mm inside the surface
        small = trimesh.creation.icosphere(subdivisions=2, radius=0.095)
        return small.vertices, small.faces

    monkeypatch.setattr(display_mesh.fast_simplification, "simplify", shrunk)
    assert display_mesh.simplify_mesh(sphere, tolerance=0.002) is sphere
    assert len(display_mesh.simplify_mesh(sphere, tolerance=0.01).faces) == 320


def test_small_meshes_are_drawn_as_they_are() -> None:
    box = trimesh.creation.box((0.1, 0.2, 0.3))
    assert display_mesh.simplify_mesh(box, tolerance=0.001) is box
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.1)
    simple = display_mesh.simplify_mesh(sphere, tolerance=0.001)
    assert len(simple.faces) < 0.5 * len(sphere.faces)
    assert display_mesh.surface_gap(sphere, simple, points=10**6) <= 0.001


def test_the_tabs_draw_the_cached_models_display_meshes() -> None:
    one = demo_cache.urdf_model(Path(load_robot("ur3").urdf))
    two = demo_cache.urdf_model(Path(load_robot("ur3").urdf))
    assert one.urdf.scene is two.urdf.scene  # simplified once, for every tab
    assert _faces(one.urdf.scene) < 0.4 * 68_588


def test_a_model_loaded_outside_the_cache_is_drawn_simplified_too() -> None:
    """As an uploaded URDF is (loaded per tab, not cached)."""
    loaded = load_urdf(Path(load_robot("ur3").urdf))
    shown = demo_cache.display_model(loaded)
    assert _faces(loaded.urdf.scene) == 68_588  # the model itself is left as it was
    assert _faces(shown.urdf.scene) < 0.4 * 68_588

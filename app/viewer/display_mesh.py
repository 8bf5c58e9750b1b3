"""The URDF model's meshes as the viewer draws them: simplified, each one checked.

The model is a translucent reference around the identified chain, not what is
identified. Drawn as in their files, the UR3's visual meshes are 68,588 triangles:
1.9 MB sent to every tab, and the largest share of each frame in a browser without a
GPU (software WebGL), where every frame blocks the page (clicks, tabs, tables) until
it is drawn. So each mesh of more than :data:`MIN_FACES` triangles is reduced by
quadric decimation (``fast_simplification``, the library trimesh's own
``simplify_quadric_decimation`` uses) to a share of its triangles (:data:`ATTEMPTS`),
and the result is kept only if it stays within :data:`TOLERANCE` of the model's size
of the full mesh, both ways (the full mesh's vertices to the simplified surface, and
back). If not, a gentler reduction is tried; a mesh that none keeps close is drawn as
it is. The check is not a formality: the decimation's error threshold is absolute
(metres here), and at its default aggressiveness it collapsed whole parts of the
UR3's wrist covers (errors of 20-50 mm), as it did in millimetres at any setting
tried; three of those covers are drawn in full for that reason.

Done once per loaded model (:mod:`app.viewer.demo_cache` keeps it with the model),
on the thread that loads the meshes.
"""

from __future__ import annotations

import logging

import fast_simplification
import numpy as np
import trimesh

log = logging.getLogger(__name__)

MIN_FACES = 1000
"""Meshes with fewer triangles are drawn as they are (little to gain)."""

TOLERANCE = 0.004
"""Largest distance allowed between a simplified mesh and its full mesh, as a share
of the model's largest extent (the UR3 at zero: 2.3 mm of its 0.57 m). A few pixels
at most at the viewer's framing of the whole arm."""

CHECK_POINTS = 600
"""Vertices sampled each way to measure the distance (all of them when fewer): the
failures seen moved whole parts, thousands of vertices; more points cost more time
(the check is most of it) and changed no choice on the UR3."""

ATTEMPTS = (0.15, 0.30, 0.45)
"""Shares of a mesh's triangles tried in order until one stays within the tolerance."""

AGGRESSIVENESS = 3.0
"""``fast_simplification``'s ``agg`` (its default 7 broke the UR3's meshes; 3 keeps
most within 1 mm at 30 %)."""


def surface_gap(
    full: trimesh.Trimesh, simple: trimesh.Trimesh, points: int = CHECK_POINTS
) -> float:
    """The larger of the two one-sided distances between the meshes' surfaces,
    measured from (up to ``points``) vertices of each to the other surface."""
    rng = np.random.default_rng(0)
    gap = 0.0
    for source, target in ((full, simple), (simple, full)):
        vertices = np.asarray(source.vertices, dtype=float)
        if len(vertices) > points:
            vertices = vertices[rng.choice(len(vertices), points, replace=False)]
        _, distance, _ = trimesh.proximity.closest_point(target, vertices)
        gap = max(gap, float(np.max(distance)))
    return gap


def simplify_mesh(mesh: trimesh.Trimesh, tolerance: float) -> trimesh.Trimesh:
    """``mesh`` with fewer triangles, within ``tolerance`` (m) of it; else ``mesh``.

    Vertices are merged first (files repeat them per face); the result is split again
    at sharp edges so that the shading keeps the edges the file has.
    """
    faces = len(mesh.faces)
    if faces <= MIN_FACES:
        return mesh
    full = trimesh.Trimesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), process=False)
    full.merge_vertices()
    for share in ATTEMPTS:
        target = max(MIN_FACES // 2, int(share * faces))
        points, triangles = fast_simplification.simplify(
            np.asarray(full.vertices),
            np.asarray(full.faces),
            target_count=target,
            agg=AGGRESSIVENESS,
        )
        if len(triangles) == 0 or len(triangles) > 0.6 * faces:
            break  # it cannot reduce this mesh (much) further
        simple = trimesh.Trimesh(points, triangles, process=False)
        if surface_gap(full, simple) <= tolerance:
            return trimesh.graph.smooth_shade(simple, angle=np.radians(30))
    return mesh


def display_scene(scene: trimesh.Scene) -> trimesh.Scene:
    """A copy of a URDF's visual ``scene`` (same nodes and transforms) with its meshes
    simplified for display; the model's own scene is left as it is."""
    out = scene.copy()
    try:
        size = float(np.max(scene.extents))
    except (ValueError, TypeError):  # an empty scene has no extents
        return out
    tolerance = TOLERANCE * size
    before = after = 0
    for name, geometry in list(out.geometry.items()):
        if not isinstance(geometry, trimesh.Trimesh):
            continue
        simple = simplify_mesh(geometry, tolerance)
        before += len(geometry.faces)
        after += len(simple.faces)
        out.geometry[name] = simple
    log.debug("display meshes: %d -> %d triangles", before, after)
    return out


__all__ = ["ATTEMPTS", "MIN_FACES", "TOLERANCE", "display_scene", "simplify_mesh", "surface_gap"]

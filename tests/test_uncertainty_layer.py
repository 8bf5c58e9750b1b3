"""The uncertainty cones layer: drawn from the refinement's covariance, nothing without one."""

from __future__ import annotations

import math

import numpy as np

from dhscope.app.viewer.uncertainty_layer import EXAGGERATION, UncertaintyConesLayer, cone_segments
from dhscope.identify.conventions import resolve_conventions
from dhscope.identify.pipeline import identify
from dhscope.identify.uncertainty import axis_direction_std
from tests.synthetic import UR3, sweep, tracked_point_local


def test_cone_geometry():
    segs = cone_segments(np.zeros(3), np.array([0.0, 0.0, 2.0]), 1.0, math.radians(10))
    rim = segs[: len(segs) // 2, 0]
    assert np.allclose(rim[:, 2], 1.0)
    assert np.allclose(np.hypot(rim[:, 0], rim[:, 1]), math.tan(math.radians(10)))


def test_cones_follow_the_refinement(server):
    home = np.radians([0, 0, -90, 0, 90, 0])
    rec = sweep(UR3, home, tracked_point_local(UR3, home), noise=5e-5, seed=1)
    refined = identify(rec, "RRRRRR", resolve_conventions(), home=home)
    layer = UncertaintyConesLayer(server.scene, "/test_cones")
    layer.update(refined)
    assert sum(k.startswith("cone") for k in layer.handles) == 6
    ref = refined.refinement
    std = axis_direction_std(ref.solution, "RRRRRR", ref.uncertainty.noise)
    # 0.05 mm on ~100 mm arcs: thousandths of a degree, visible only exaggerated.
    assert (std > 0).all() and math.degrees(std.max()) < 0.05
    assert EXAGGERATION * math.degrees(2 * std.max()) > 0.1
    unrefined = identify(rec, "RRRRRR", resolve_conventions(refine=False), home=home)
    layer.update(unrefined)
    assert not layer.has_content
    layer.remove()

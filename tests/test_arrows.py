"""ArrowSet: a line per shaft, a closed cone per head, at the geometry asked for."""

from __future__ import annotations

import numpy as np

from dhscope.app.viewer.arrows import HEAD_SEGMENTS, ArrowSet, cone_head


def test_cone_head_apex_base_and_closed_surface() -> None:
    tip, d = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.6, 0.8])
    vertices, faces = cone_head(tip, d, 0.05, 0.01)
    s = HEAD_SEGMENTS
    np.testing.assert_allclose(vertices[s : 2 * s], np.broadcast_to(tip, (s, 3)), atol=1e-7)
    base = tip - 0.05 * d
    np.testing.assert_allclose(vertices[3 * s], base, atol=1e-7)
    rim = vertices[:s] - base
    np.testing.assert_allclose(np.linalg.norm(rim, axis=1), 0.01, rtol=1e-5)
    np.testing.assert_allclose(rim @ d, 0.0, atol=1e-7)  # the base is square to the axis
    # Closed: every triangle's normal points away from the cone's inside (its centroid
    # on the axis a quarter of the way up), so no face shows its back.
    inside = base + 0.25 * 0.05 * d
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.all(np.einsum("ij,ij->i", normal, tri.mean(axis=1) - inside) > 0)


def test_arrows_shafts_stop_at_the_heads_and_update_in_place(server) -> None:
    pts = np.array([[[0, 0, 0], [0, 0, 1.0]], [[1, 0, 0], [1, 0.02, 0]]])
    arrows = ArrowSet(
        server.scene,
        "/t_arrows",
        pts,
        np.array([[255, 0, 0], [0, 0, 255]]),
        shaft_px=3.0,
        head_radius=0.01,
        head_length=0.05,
    )
    nodes = server.scene._handle_from_node_name
    shaft0, shaft1 = nodes["/t_arrows/shaft0"], nodes["/t_arrows/shaft1"]
    assert shaft0.thickness_units == "screen" and shaft0.thickness == 3.0
    # The long arrow's shaft ends where its head starts; the 2 cm one's head is half
    # of it (never longer), and narrowed in proportion.
    np.testing.assert_allclose(shaft0.points[0], [[0, 0, 0], [0, 0, 0.95]], atol=1e-7)
    np.testing.assert_allclose(shaft1.points[0], [[1, 0, 0], [1, 0.01, 0]], atol=1e-7)
    # One colour per line node (several would be another shader program).
    assert np.all(shaft1.colors == (0, 0, 255))
    head1 = nodes["/t_arrows/head1"]
    rim = head1.vertices[:HEAD_SEGMENTS] - np.array([1, 0.01, 0])
    # float32 vertices a metre out: ~1e-7 m of rounding
    np.testing.assert_allclose(np.linalg.norm(rim, axis=1), 0.01 * 0.01 / 0.05, atol=1e-6)
    assert tuple(head1.color) == (0, 0, 255)

    first = nodes["/t_arrows/head0"]
    arrows.update(pts + 1.0, np.array([0, 255, 0]))
    assert nodes["/t_arrows/head0"] is first  # moved, not re-added
    np.testing.assert_allclose(arrows.points, pts + 1.0)
    assert tuple(first.color) == (0, 255, 0) and np.all(shaft0.colors == (0, 255, 0))
    arrows.update(pts[:1], np.array([0, 255, 0]))  # another count: heads re-added
    assert "/t_arrows/head1" not in nodes and arrows.points.shape == (1, 2, 3)
    assert set(arrows.node_names()) == {n for n in nodes if n.startswith("/t_arrows")}
    arrows.group.remove()
    assert not [n for n in nodes if n.startswith("/t_arrows")]

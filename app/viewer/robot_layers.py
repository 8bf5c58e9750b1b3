"""The identified chain as a stick robot, and the nominal chain beside it."""

from __future__ import annotations

import numpy as np
import viser

from dhscope.app.viewer.layer_base import Layer, SceneScale, assign_changed, rotation_wxyz
from dhscope.app.viewer.scene_style import (
    FAR_FRAME_FACTOR,
    FRAME_AXES_RADIUS,
    LINE_UNITS,
    NOMINAL_COLOR,
    RGB,
    STICK_COLOR,
    STICK_FRAME_LENGTH,
    STICK_PX,
    rgb_array,
)
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.identification import Identification


def chain_points(table: DHTable, poses: np.ndarray) -> np.ndarray:
    """(2n, 2, 3) stick-robot links: along d on z_{i-1}, then along a on x_i (m).

    Args:
        table: The chain.
        poses: (n+1, 4, 4) its frame poses at some joint values.
    """
    segs = np.empty((2 * table.n, 2, 3))
    for i in range(1, table.n + 1):
        o_prev, o, x = poses[i - 1, :3, 3], poses[i, :3, 3], poses[i, :3, 0]
        knee = o - table.rows[i - 1].a * x  # where the common normal leaves axis i
        segs[2 * i - 2] = (o_prev, knee)
        segs[2 * i - 1] = (knee, o)
    return segs


def clip_segments(segs: np.ndarray, scale: SceneScale, margin: float) -> np.ndarray:
    """(N, 2, 3) segments clipped to the robot's box grown by ``margin`` extents.

    A chain through a frame kilometres away (a near-parallel pair taken as skew)
    would draw links leaving the scene for a kilometre and back: each segment is cut
    where it leaves the box (Liang-Barsky), and one wholly outside shrinks to a point
    on the box's nearest corner side, so the array keeps its shape.
    """
    lo = scale.lo - margin * scale.extent
    hi = scale.hi + margin * scale.extent
    out = segs.copy()
    for k, (a, b) in enumerate(segs):
        d = b - a
        t0, t1 = 0.0, 1.0
        for axis in range(3):
            if abs(d[axis]) < 1e-15:
                if not lo[axis] <= a[axis] <= hi[axis]:
                    t0, t1 = 1.0, 0.0
                continue
            ta, tb = (lo[axis] - a[axis]) / d[axis], (hi[axis] - a[axis]) / d[axis]
            t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        if t0 > t1:  # wholly outside: a point on the box
            p = np.clip(a, lo, hi)
            out[k] = (p, p)
        else:
            out[k] = (a + t0 * d, a + t1 * d)
    return out


class StickRobotLayer(Layer):
    """The identified chain as a stick robot at joint values q, with small frames."""

    color: RGB = STICK_COLOR
    """Colour of the links."""

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        super().__init__(scene, root)
        self.poses: np.ndarray | None = None
        """(n+1, 4, 4) the frame poses last drawn (m), float64."""
        self._drawn: tuple[DHTable, tuple[float, ...], float] | None = None

    def _forget(self) -> None:
        self._drawn = None
        self.poses = None

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw ``ident.table`` at ``q`` (None: the recording pose, overlaying the frames)."""
        self._draw_table(ident.table, ident.home if q is None else q, self._scale_for(ident))

    def _draw_table(self, table: DHTable, q: np.ndarray, scale: SceneScale) -> None:
        self._ensure_root()
        q_arr = np.asarray(q, dtype=float).reshape(table.n)
        stamp = (table, tuple(q_arr.tolist()), scale.extent)
        drawn = self._drawn
        if (
            drawn is not None
            and drawn[0] is table
            and drawn[1:] == stamp[1:]
            and self._get("links") is not None
        ):
            return
        poses = frame_poses(table, q_arr)
        segs = clip_segments(chain_points(table, poses), scale, FAR_FRAME_FACTOR)
        color = rgb_array(self.color)
        links = self._get_as("links", viser.LineSegmentsHandle)
        if links is None:
            self._keep(
                "links",
                self._scene.add_line_segments(
                    self._name("links"),
                    points=segs,
                    colors=color,
                    thickness=STICK_PX,
                    thickness_units=LINE_UNITS,
                ),
            )
        else:
            links.points = segs
        wxyzs = np.array([rotation_wxyz(p[:3, :3]) for p in poses])
        positions = poses[:, :3, 3]
        length = scale.size(STICK_FRAME_LENGTH)
        frames = self._get_as("frames", viser.BatchedAxesHandle)
        if frames is not None and len(frames.batched_positions) != len(positions):
            self._drop("frames")  # another joint count: re-add (see AxesLayer)
            frames = None
        if frames is None:
            self._keep(
                "frames",
                self._scene.add_batched_axes(
                    self._name("frames"),
                    batched_wxyzs=wxyzs,
                    batched_positions=positions,
                    axes_length=length,
                    axes_radius=length * FRAME_AXES_RADIUS,
                ),
            )
        else:
            frames.batched_wxyzs = wxyzs
            frames.batched_positions = positions
            assign_changed(frames, axes_length=length, axes_radius=length * FRAME_AXES_RADIUS)
        self.poses = poses
        self._drawn = stamp

    @property
    def end_pose(self) -> np.ndarray | None:
        """(4, 4) pose of frame n as last drawn."""
        return None if self.poses is None else self.poses[-1]


class NominalRobotLayer(StickRobotLayer):
    """A nominal DH table as a stick robot, in its own colour, optionally shifted aside."""

    color: RGB = NOMINAL_COLOR

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        super().__init__(scene, root)
        self._offset = np.zeros(3)

    @property
    def offset(self) -> np.ndarray:
        """Translation of the whole drawing (m): zero overlays the identified chain."""
        return self._offset.copy()

    @offset.setter
    def offset(self, offset: np.ndarray) -> None:
        self._offset = np.asarray(offset, dtype=float).reshape(3)
        self._ensure_root().position = self._offset

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw the identification's nominal table (nothing without one) at ``q``."""
        if ident.comparison is None:
            self._ensure_root()
            self._prune(set())
            self._forget()
            return
        self.update_table(
            ident.comparison.nominal, ident.home if q is None else q, self._scale_for(ident)
        )

    def update_table(
        self, table: DHTable, q: np.ndarray | None = None, scale: SceneScale | None = None
    ) -> None:
        """Draw ``table`` at ``q`` (None: zeros).

        Args:
            table: The nominal chain (its ``base`` places it).
            q: Joint values (rad, m).
            scale: Sizes; default :attr:`scale`, else from the chain's own frame origins.
        """
        q_arr = np.zeros(table.n) if q is None else np.asarray(q, dtype=float)
        if scale is None:
            scale = self.scale or SceneScale.of_points(frame_poses(table, q_arr)[:, :3, 3])
        self._draw_table(table, q_arr, scale)
        self._ensure_root().position = self._offset

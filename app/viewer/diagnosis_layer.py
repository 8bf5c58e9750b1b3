"""Where the strict common normal of a (nearly) parallel pair would land: the ``diagnosis`` layer.

For axes treated as parallel, the table's d comes from a convention; taken strictly as
skew lines, the pair's common normal sits where a tiny tilt puts it, often metres
away. This layer shows that place: the strict normal itself when it is within reach
of the robot, else an arrow from frame i's origin along axis i+1 pointing to it,
labelled with how far it is and the d it would give.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import viser

from dhscope.app.viewer.arrows import ArrowSet
from dhscope.app.viewer.scene_style import LINE_PX, LINE_UNITS
from dhscope.identify.geometry.parallel_diagnostics import PairDiagnosis
from dhscope.identify.identification import Identification
from dhscope.identify.numbers import fmt_length

STRICT_COLOR = (255, 140, 0)
"""Orange: unlike the frames (RGB), the joints (palette) and the normals (dark grey)."""

REACH_FACTOR = 0.5
"""A strict normal farther than this many robot extents from frame i is drawn as an
arrow of that length pointing to it (a segment metres long would dwarf the robot)."""


ARROW_HEAD_FRACTION = 0.02
"""Arrow head length, as a fraction of the robot's extent (radius: a third of it)."""

MARKER_FRACTION = 0.008
"""Radius of the spheres on the strict feet, as a fraction of the robot's extent."""


def fmt_far(metres: float) -> str:
    """A length that may be huge, for a label (the one format: :func:`fmt_length`)."""
    return fmt_length(metres)


class DiagnosisLayer:
    """The strict common normals of near-parallel pairs under ``root``.

    Args:
        scene: The tab's scene.
        root: Node name of the layer.
    """

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        self._scene = scene
        self._root_name = "/" + root.strip("/")
        self._root: viser.FrameHandle | None = None
        self._visible = True
        self._drawn: tuple[Identification, float] | None = None

    @property
    def has_content(self) -> bool:
        """Something is drawn (a near-parallel pair with a strict normal)."""
        return self._root is not None

    def update(
        self, ident: Identification, diagnoses: Sequence[PairDiagnosis], extent: float
    ) -> None:
        """Draw the strict normals of ``diagnoses`` (a no-op for the same identification)."""
        if self._drawn is not None and self._drawn[0] is ident and self._drawn[1] == extent:
            return
        self.remove()
        self._drawn = (ident, extent)
        shown = [
            dg
            for dg in diagnoses
            if dg.near_parallel and dg.strict == "defined" and dg.strict_feet is not None
        ]
        if not shown:
            return
        sc = self._scene
        self._root = sc.add_frame(self._root_name, show_axes=False, visible=self._visible)
        reach = REACH_FACTOR * extent
        for dg in shown:
            i, j = dg.pair
            if dg.strict_feet is None:  # filtered above; said again for the type
                continue
            foot_i, foot_j = dg.strict_feet
            start = ident.frames[i].origin
            if float(np.linalg.norm(start - ident.axes[i].point)) > reach:
                # Frame i itself is far (the pair was taken as skew): start at axis
                # i+1's fitted point, inside the scene, so the arrow stays clipped to it.
                start = ident.axes[i].point
            away = foot_j - start
            distance = float(np.linalg.norm(away))
            name = f"{self._root_name}/pair{i}"
            d_text = "" if dg.strict_d is None else f", d{i} = {fmt_far(dg.strict_d)}"
            if distance <= reach:
                sc.add_line_segments(
                    f"{name}/normal",
                    points=np.array([[foot_i, foot_j]]),
                    colors=np.array(STRICT_COLOR, np.uint8),
                    thickness=LINE_PX,
                    thickness_units=LINE_UNITS,
                )
                for k, foot in enumerate((foot_i, foot_j)):
                    sc.add_icosphere(
                        f"{name}/foot{k}",
                        radius=MARKER_FRACTION * extent,
                        color=STRICT_COLOR,
                        position=foot,
                    )
                text = f"strict normal {i}-{j}{d_text}"
                anchor = foot_j
            else:
                tip = start + away / distance * reach
                head = ARROW_HEAD_FRACTION * extent
                ArrowSet(
                    sc,
                    f"{name}/pointer",
                    np.array([[start, tip]]),
                    np.array(STRICT_COLOR, np.uint8),
                    shaft_px=LINE_PX,
                    head_radius=head / 3,
                    head_length=head,
                )
                text = f"strict normal {i}-{j}: {fmt_far(distance)} away this way{d_text}"
                anchor = tip
            sc.add_label(f"{name}/label", text, position=anchor, anchor="bottom-left")

    def set_visible(self, visible: bool) -> None:
        """Show or hide the layer."""
        self._visible = bool(visible)
        if self._root is not None:
            self._root.visible = self._visible

    def remove(self) -> None:
        """Remove every node (a later ``update`` draws afresh)."""
        if self._root is not None:
            self._root.remove()
        self._root = None
        self._drawn = None


__all__ = ["STRICT_COLOR", "DiagnosisLayer", "fmt_far"]

"""The robot's URDF model in the scene (the ``urdf`` layer), posed by the joint sliders.

A thin owner of one :class:`viser.extras.ViserUrdf` per tab: the yourdfpy model it
poses is mutated by ``update_cfg``, so each tab poses its own
:class:`~app.viewer.demo_cache.TabPose` of a file's one loaded model. The URDF is
loaded through :func:`identify.urdf.load_urdf` (hardened parser, meshes looked up
safely) and drawn translucent, so the identified chain inside it stays visible; its
meshes simplified for display (:mod:`app.viewer.display_mesh`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import viser
from viser.extras import ViserUrdf

from dhscope.app.viewer import demo_cache
from dhscope.app.viewer.state import UploadedBytes
from dhscope.identify.errors import InputError
from dhscope.identify.io.urdf import load_urdf

log = logging.getLogger(__name__)

MODEL_COLOR = (0.72, 0.74, 0.80, 0.45)
"""RGBA of the model's meshes: translucent grey, so that the identified chain and
frames show through and their agreement with the model is visible."""


class UrdfModelLayer:
    """The URDF model of one tab under ``root``.

    Args:
        client: The tab (``ViserUrdf`` draws on its scene).
        root: Scene node of the model.
    """

    def __init__(self, client: viser.ClientHandle, root: str) -> None:
        self._client = client
        self._root_name = "/" + root.strip("/")
        self._root: viser.FrameHandle | None = None
        self._urdf: ViserUrdf | None = None
        self._source: Path | UploadedBytes | None = None
        self._order: tuple[int | None, ...] = ()
        self._visible = True
        self._q: tuple[float, ...] | None = None
        self._offset = np.zeros(3)
        self.notes: tuple[str, ...] = ()
        """What loading the model noticed (meshes left out...)."""

    @property
    def has_content(self) -> bool:
        """A model is drawn."""
        return self._urdf is not None

    def show(self, source: Path | UploadedBytes | None, joint_names: Sequence[str]) -> None:
        """Draw the URDF ``source`` (None: nothing); a no-op when it is already drawn.

        Args:
            source: URDF file, upload, or None.
            joint_names: The identification's joints, to map slider values to the
                model's actuated joints by name (unmatched model joints stay at 0).
        """
        if source is self._source and self._urdf is not None:
            return
        self.remove()
        self._source = source
        if source is None:
            return
        try:
            if isinstance(source, UploadedBytes):
                model = demo_cache.display_model(
                    load_urdf(source.content, name=source.name or "upload")
                )
            else:
                model = demo_cache.urdf_model(source)  # loaded once, posed per tab
        except InputError as exc:
            self.notes = (f"URDF model not drawn: {exc}",)
            return
        self.notes = model.notes
        self._root = self._client.scene.add_frame(
            self._root_name, show_axes=False, visible=self._visible, position=self._offset
        )
        self._urdf = ViserUrdf(
            self._client,
            model.urdf,
            root_node_name=self._root_name,
            mesh_color_override=MODEL_COLOR,
        )
        names = list(joint_names)
        self._order = tuple(
            names.index(n) if n in names else None for n in self._urdf.get_actuated_joint_names()
        )
        self._q = None

    def update(self, q: Sequence[float] | np.ndarray) -> None:
        """Pose the model at the identification's joint values ``q`` (rad, m)."""
        if self._urdf is None:
            return
        q_t = tuple(float(v) for v in q)
        if q_t == self._q:
            return
        cfg = np.array([0.0 if k is None or k >= len(q_t) else q_t[k] for k in self._order])
        self._urdf.update_cfg(cfg)
        self._q = q_t

    def set_offset(self, offset: np.ndarray) -> None:
        """Translate the whole model (m): zero overlays the identified chain."""
        self._offset = np.asarray(offset, dtype=float).reshape(3)
        if self._root is not None and not np.array_equal(self._root.position, self._offset):
            self._root.position = self._offset

    def set_visible(self, visible: bool) -> None:
        """Show or hide the model."""
        self._visible = bool(visible)
        if self._root is not None:
            self._root.visible = self._visible

    def remove(self) -> None:
        """Remove the model from the scene."""
        if self._root is not None:
            self._root.remove()  # the model's frames and meshes go with their root
        self._urdf = self._root = None
        self._source = None
        self._order = ()
        self._q = None
        self.notes = ()


__all__ = ["MODEL_COLOR", "UrdfModelLayer"]

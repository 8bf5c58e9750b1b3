"""What every tab of a server computes alike, computed once and shared.

A new tab of ``dhscope serve`` draws the startup source (the demo: the UR3 simulated by
the paper's protocol). Its simulated recording is loaded once at start (the app's
shared :class:`~app.viewer.sources.LoadedSource`); what each tab then did again is
cached here, as pure functions of their inputs:

- :func:`shared_compute`: the identification (a ``Computed``) of a shared source under
  a convention choice, and :func:`diagnose` its parallel-axis diagnosis;
- :func:`urdf_model`: the URDF with its meshes (0.7 s of mesh loading for the UR3), loaded
  once per file, and the meshes simplified for display once
  (:mod:`app.viewer.display_mesh`: ~2 s for the UR3); each tab poses its own
  :class:`TabPose` of the one model.

Only sources registered with :func:`share` (the startup source) are cached: what a tab
loads for itself stays its own, and goes when the tab goes. Entries are held weakly by
their source, so a stopped server's cache goes with it.
"""

from __future__ import annotations

import itertools
import logging
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yourdfpy

from dhscope.app.viewer.display_mesh import display_scene
from dhscope.app.viewer.sources import LoadedSource
from dhscope.app.viewer.state import ConventionChoice, Inputs
from dhscope.identify.geometry.parallel_diagnostics import diagnose as _diagnose
from dhscope.identify.identification import Identification
from dhscope.identify.io.urdf import UrdfModel, load_urdf

log = logging.getLogger(__name__)

SHARED_SOURCES = 4
"""Shared sources whose identifications are kept (a server has one; tests start many)."""

CHOICES_PER_SOURCE = 32
"""Convention choices kept per shared source (tabs comparing rules revisit a few)."""

URDF_MODELS = 8
"""URDF files kept loaded (with their meshes), least recently used dropped."""

C = TypeVar("C")

_lock = threading.RLock()
_shared: weakref.WeakValueDictionary[int, LoadedSource] = weakref.WeakValueDictionary()
"""id(inputs) -> the shared source loaded from them."""
_results: OrderedDict[int, tuple[LoadedSource, OrderedDict[ConventionChoice, Any]]] = OrderedDict()
"""id(shared source) -> (the source, its identifications by convention choice), most
recent last. Bounded (:data:`SHARED_SOURCES`) rather than weak: each identification
holds its source, so a weak key would never be released."""
_diagnoses: dict[int, tuple[weakref.ref[Identification], object]] = {}
"""id(identification) -> (the identification, weakly; its diagnosis)."""


def share(loaded: LoadedSource, *, warm: bool = True) -> LoadedSource:
    """Register a source every tab starts from (the app's startup source); returns it.

    Args:
        loaded: The source.
        warm: Load its URDF model (meshes) now, on a background thread, so that the
            first tab does not wait for it either.
    """
    with _lock:
        _shared[id(loaded.inputs)] = loaded
    if warm and isinstance(loaded.urdf_display, Path):
        threading.Thread(
            target=_warm, args=(loaded.urdf_display,), name="dhscope-urdf-warm", daemon=True
        ).start()
    return loaded


def _warm(path: Path) -> None:
    try:
        urdf_model(path)
    except Exception:  # the tab that draws it reports the problem
        log.debug("URDF model not preloaded", exc_info=True)


def _shared_source(inputs: Inputs) -> LoadedSource | None:
    loaded = _shared.get(id(inputs))
    return loaded if loaded is not None and loaded.inputs is inputs else None


def shared_compute(
    compute: Callable[[Inputs, ConventionChoice, Any], C],
    inputs: Inputs,
    choice: ConventionChoice,
    previous: Any,
) -> C:
    """``compute(inputs, choice, previous)``, once per shared source and choice.

    The result depends only on the source and the choice (the previous result only
    lends its source when the inputs are the same object), so every tab gets the same
    ``Computed``; nothing downstream mutates it (the controller ``replace``s it).
    """
    loaded = _shared_source(inputs)
    if loaded is None:
        return compute(inputs, choice, previous)
    with _lock:  # one tab computes, the others wait and take its result
        entry = _results.get(id(loaded))
        if entry is None or entry[0] is not loaded:
            entry = (loaded, OrderedDict())
            _results[id(loaded)] = entry
            while len(_results) > SHARED_SOURCES:
                _results.popitem(last=False)
        _results.move_to_end(id(loaded))
        by_choice = entry[1]
        hit = by_choice.get(choice)
        if hit is None:
            hit = compute(inputs, choice, previous)
            by_choice[choice] = hit
            while len(by_choice) > CHOICES_PER_SOURCE:
                by_choice.popitem(last=False)
        by_choice.move_to_end(choice)
        return hit


def diagnose(ident: Identification) -> Any:
    """:func:`identify.diagnostics.diagnose`, once per identification object (those of
    :func:`shared_compute` are the same object in every tab)."""
    key = id(ident)
    with _lock:
        entry = _diagnoses.get(key)
        if entry is not None and entry[0]() is ident:
            return entry[1]
    result = _diagnose(ident)
    with _lock:
        for stale in [k for k, (ref, _) in _diagnoses.items() if ref() is None]:
            del _diagnoses[stale]
        _diagnoses[key] = (weakref.ref(ident), result)
    return result


# --------------------------------------------------------------------------- URDF models


class _SharedModel:
    """One loaded yourdfpy model, its meshes as drawn, and which tab's configuration
    it holds now."""

    def __init__(self, urdf: yourdfpy.URDF) -> None:
        self.urdf = urdf
        self.scene: Any = _display_scene(urdf)
        """The visual scene the tabs draw: the model's, its meshes simplified."""
        self.lock = threading.Lock()
        self.applied: tuple[int, int] | None = None
        """(tab pose token, its version) whose configuration the model holds."""


def _display_scene(urdf: yourdfpy.URDF) -> Any:
    """The model's visual scene with its meshes simplified; the model's own scene when
    it has none or the simplification fails (the full meshes are still right)."""
    scene = urdf.scene
    if scene is None:
        return None
    try:
        return display_scene(scene)
    except Exception:
        log.warning("URDF meshes drawn in full (not simplified)", exc_info=True)
        return scene


_tokens = itertools.count(1)
_models_lock = threading.Lock()  # not _lock: loading meshes must not hold up identifications
_models: OrderedDict[tuple[str, int, int], tuple[UrdfModel, _SharedModel]] = OrderedDict()


class TabPose(yourdfpy.URDF):
    """One tab's pose of a shared yourdfpy model (``viser.extras.ViserUrdf`` takes it
    for the model itself).

    ``ViserUrdf.update_cfg`` sets the configuration, then reads the joint transforms:
    on a shared model two tabs would read each other's poses. Here ``update_cfg`` only
    records this tab's configuration, and ``get_transform`` puts it on the shared model
    and reads the transform under the model's lock. ``scene`` (what ``ViserUrdf``
    draws) is the shared display scene: the model's nodes and transforms, its meshes
    simplified. Everything else (joints, links) is read from the shared model: its
    ``__init__`` is deliberately not run.
    """

    def __init__(self, shared: _SharedModel) -> None:
        self._dh_shared = shared
        self._dh_token = next(_tokens)
        self._dh_version = 0
        self._dh_cfg: Any = np.zeros(shared.urdf.num_actuated_joints)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_dh_"):
            raise AttributeError(name)
        return getattr(self._dh_shared.urdf, name)

    @property
    def scene(self) -> Any:
        return self._dh_shared.scene

    def update_cfg(self, configuration: Any) -> None:
        self._dh_cfg = configuration.copy() if hasattr(configuration, "copy") else configuration
        self._dh_version += 1

    def get_transform(
        self, frame_to: str, frame_from: str | None = None, collision_geometry: bool = False
    ) -> np.ndarray:
        shared = self._dh_shared
        mine = (self._dh_token, self._dh_version)
        with shared.lock:
            if shared.applied != mine:
                shared.urdf.update_cfg(self._dh_cfg)
                shared.applied = mine
            return shared.urdf.get_transform(
                frame_to, frame_from, collision_geometry=collision_geometry
            )


def urdf_model(source: Path) -> UrdfModel:
    """:func:`identify.urdf.load_urdf` of a file, loaded once (per path, size and
    modification time); the model returned is this caller's own :class:`TabPose`."""
    path = Path(source)
    try:
        info = path.stat()
    except OSError:
        return load_urdf(path)  # which says what is wrong, as before
    key = (str(path.resolve()), info.st_size, info.st_mtime_ns)
    with _models_lock:
        entry = _models.get(key)
        if entry is None:
            template = load_urdf(path)
            entry = (template, _SharedModel(template.urdf))
            _models[key] = entry
            while len(_models) > URDF_MODELS:
                _models.popitem(last=False)
        _models.move_to_end(key)
    template, shared = entry
    return replace(template, urdf=TabPose(shared))


def display_model(model: UrdfModel) -> UrdfModel:
    """A model loaded outside the cache (an upload) as the tabs draw cached ones: its
    meshes simplified, posed through a :class:`TabPose` (this tab's own)."""
    return replace(model, urdf=TabPose(_SharedModel(model.urdf)))


def clear() -> None:
    """Forget everything (tests measure cold starts)."""
    with _lock:
        _results.clear()
        _diagnoses.clear()
    with _models_lock:
        _models.clear()


__all__ = ["TabPose", "clear", "diagnose", "display_model", "share", "shared_compute", "urdf_model"]

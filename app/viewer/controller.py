"""The one place a tab recomputes and redraws.

GUI callbacks record what the user asked for in the tab's
:class:`~app.viewer.state.SessionState` and call :meth:`Controller.request_update`.
The controller then, in order: takes the one-shot requests (session load, uploads,
exports), loads a new source only when the inputs changed, refits only when the
fits' key (``Conventions.fit_key()``) or the inputs changed, re-identifies when the
conventions changed, and redraws scene and panels together inside
``client.atomic()``. A new state is computed completely before it replaces the old
one: a refused input leaves the previous identification loaded and drawn, and the
panels are set back to it.

Requests coalesce: while one update runs, further requests only mark it to run
again, so a burst of slider events costs one or two updates, never a queue. Bad
input (:class:`~identify.errors.InputError`) becomes a red notification; anything
else a notification "internal error" and a logged traceback: a callback never
takes the server down.
"""

from __future__ import annotations

import copy
import logging
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
import viser

from dhscope.app import session_dirs
from dhscope.app.sessions import Session, embed_recording, load_session, save_session
from dhscope.app.viewer import demo_cache
from dhscope.app.viewer.diagnosis_layer import DiagnosisLayer
from dhscope.app.viewer.layers import SceneLayers
from dhscope.app.viewer.panels import (
    NUMBER_SCALES,
    PHASE_MAX,
    JointSliderSpec,
    Panels,
    TablesText,
)
from dhscope.app.viewer.sources import (
    DEFAULT_MAX_UPLOAD_BYTES,
    LoadedSource,
    inputs_from_session,
    load_source,
    natural_order,
)
from dhscope.app.viewer.state import (
    ConventionChoice,
    ExportKind,
    Inputs,
    Requests,
    SessionLoad,
    SessionState,
    StagedRecordings,
    UploadedBytes,
    ViewState,
)
from dhscope.app.viewer.stepper import FrameStepper, row_for_step, step_count, step_text
from dhscope.app.viewer.tables import (
    change_summary,
    difference_markdown,
    fit_quality_markdown,
    relations_markdown,
    warnings_markdown,
)
from dhscope.app.viewer.urdf_model import UrdfModelLayer
from dhscope.identify.conventions import Conventions
from dhscope.identify.diagnostics import (
    NEAR_PARALLEL_DIAGNOSE,
    PairDiagnosis,
    diagnosis_markdown,
    fmt_deg,
)
from dhscope.identify.errors import InputError
from dhscope.identify.export import (
    escape_markdown,
    rtb_snippet,
    table_csv,
    table_latex,
    table_markdown,
    table_yaml,
)
from dhscope.identify.pipeline import Identification, fit_axes, identify
from dhscope.identify.readers import parse_points
from dhscope.identify.urdf import model_identification
from dhscope.identify.urdf_export import dh_to_urdf

log = logging.getLogger(__name__)

SCENE_ROOT = "/dhscope"
"""Scene node every drawing of a tab hangs from."""

PLAY_INTERVAL = 1 / 30
"""Seconds between animation frames while the stepper plays (30 fps)."""

MOTION_SECONDS = 1.2
"""Seconds each elementary motion (theta, d, a, alpha) takes while playing: slow
enough for a newcomer to follow which parameter is moving."""

STEP_HOLD_SECONDS = 2.0
"""Seconds a step's pair, common normal and ghosts are shown before its motions
play: time to read which relation the axes are in."""

NOTIFY_SECONDS = 8.0
"""Seconds a success notification stays (errors stay until closed)."""

BESIDE_FACTOR = 0.8
"""With "nominal beside", the nominal chain and URDF model are shifted this many robot
extents along base y: side by side, close enough to compare poses at a glance."""

RESULT_CACHE_SIZE = 8
"""Identifications kept per source, by conventions: switching back to conventions
seen before (comparing two rules) redraws without recomputing."""

STEPPER_REPLACES: tuple[str, ...] = ("axes", "normals", "diagnosis")
"""Layers hidden while stepping: the stepper draws every axis (the pair highlighted)
and the pair's common normal itself, with their own labels; frames stay, to show the
chain built so far."""

DIAGNOSIS_PENDING = "_Diagnosing the pairs..._"
"""Shown in the diagnostics for the few ms between the redraw and the diagnosis."""

EXPORT_STEM_CHARS = 40
"""Longest robot-name part of a downloaded file's name."""


@dataclass(frozen=True, eq=False)
class Computed:
    """One complete identification of a tab, ready to draw."""

    loaded: LoadedSource
    """The source."""
    choice: ConventionChoice
    """The conventions as asked for."""
    conventions: Conventions
    """The conventions as resolved."""
    ident: Identification
    """The identification of the recording."""
    model: Identification | None
    """The URDF's exact model DH, when the source has a URDF and no robot nominal."""
    diagnoses: tuple[PairDiagnosis, ...] | None
    """Parallel-axis diagnostics per pair; None until computed, just after the redraw
    (they rebuild the frames under every parallel-origin rule: ~30 ms for 6 joints)."""
    warnings_by_row: dict[int, str]
    """DH table rows with a parallel-axis warning."""
    tables: TablesText
    """The Tables tab's markdown (DH table without highlight)."""
    seconds: float
    """Time the computation took (s)."""


def _pair_warnings(ident: Identification) -> dict[int, str]:
    """Row -> warning for pairs whose d the geometry does not determine (from the relations)."""
    out: dict[int, str] = {}
    for step in ident.frames[1:-1]:
        rel = step.relation
        if rel is None:
            continue
        i, j = step.index, step.index + 1
        if rel.kind == "parallel":
            out[i] = f"axes {i}-{j} parallel: d{i} is set by the parallel-origin rule, not measured"
        elif rel.kind == "identical":
            out[i] = f"axes {i}-{j} coincide: d{i} is a convention, not measured"
        elif rel.angle < NEAR_PARALLEL_DIAGNOSE:
            out[i] = (
                f"axes {i}-{j} only {fmt_deg(rel.angle)} from parallel but classified {rel.kind}: "
                f"d{i} is ill-determined"
            )
    return out


def _convention_changes(before: Conventions, after: Conventions) -> list[str]:
    """``parallel_origin paper -> previous-origin`` for every field that differs."""
    out = []
    for f in fields(Conventions):
        if f.name == "preset":
            continue
        a, b = getattr(before, f.name), getattr(after, f.name)
        if a != b:
            if isinstance(a, float):
                # As typed in the panel: degrees and millimetres, not SI.
                scale = NUMBER_SCALES.get(f.name, (1.0, 0.0))[0]
                unit = {"angle_tolerance": " deg", "distance_tolerance": " mm"}.get(f.name, "")
                out.append(f"`{f.name}` {a * scale:.6g} -> {b * scale:.6g}{unit}")
            else:
                out.append(f"`{f.name}` {a} -> {b}")
    return out


def _safe_stem(text: str) -> str:
    """A file-name part from any text: letters, digits, ``_ - .`` only."""
    kept = "".join(ch if ch.isascii() and (ch.isalnum() or ch in "_-.") else "_" for ch in text)
    return kept.strip("._-")[:EXPORT_STEM_CHARS] or "robot"


class Controller:
    """Recomputes and redraws one tab.

    Args:
        client: The tab.
        state: Its state (written by the panels' callbacks).
        sessions_dir: Folder of saved sessions.
        max_upload_bytes: Largest accepted upload.
        loader: Loads a source (tests may count calls).
        shared: Sources already loaded (the startup source, shared read-only by tabs).
    """

    def __init__(
        self,
        client: viser.ClientHandle,
        state: SessionState,
        *,
        sessions_dir: Path,
        max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES,
        loader: Callable[..., LoadedSource] = load_source,
        shared: Sequence[LoadedSource] = (),
    ) -> None:
        self._client = client
        self._state = state
        self._sessions_dir = Path(sessions_dir)
        self._max_bytes = int(max_upload_bytes)
        self._loader = loader
        self._shared = tuple(shared)
        self._panels: Panels | None = None
        self.layers = SceneLayers(client.scene, f"{SCENE_ROOT}/dh")
        """The identification's scene layers."""
        self.stepper = FrameStepper(client.scene, f"{SCENE_ROOT}/stepper")
        """The step-by-step construction."""
        self.urdf_model = UrdfModelLayer(client, f"{SCENE_ROOT}/urdf")
        """The URDF model."""
        self.diagnosis_layer = DiagnosisLayer(client.scene, f"{SCENE_ROOT}/diagnosis")
        """Strict common normals of near-parallel pairs."""
        self._run_lock = threading.Lock()
        self._pending = False
        self._closed = False
        self._computed: Computed | None = None
        self._drawn: tuple[object, ...] | None = None
        self._step_cache: tuple[Identification, int, str] | None = None
        self._player: threading.Thread | None = None
        self._hold_until = 0.0
        self._tried_uploads: tuple[tuple[int, ...], tuple[str, ...]] | None = None
        self.last_change = ""
        """What the last change did (kinematics, table), as shown (markdown, escaped)."""
        self.on_new_source: Callable[[], None] | None = None
        """Called after the first drawing of another source (the tab re-aims its camera)."""
        self._results: dict[tuple[int, ConventionChoice], Computed] = {}
        self.last_update_seconds = 0.0
        """Duration of the last update, everything included (s)."""
        self.last_redraw_seconds = 0.0
        """From taking the requests to the redraw flushed to the browser (s): the
        latency a user sees (the diagnosis follows it)."""
        self.updates = 0
        """Updates run (tests check that bursts coalesce)."""

    # ------------------------------------------------------------------ public API

    def attach(self, panels: Panels) -> None:
        """Connect the panels (built after the controller, they call it back)."""
        self._panels = panels
        panels.show_sessions(self.session_names())

    @property
    def computed(self) -> Computed | None:
        """The identification drawn last (None before the first success)."""
        return self._computed

    def request_update(self) -> None:
        """Recompute and redraw what the recorded requests need (coalescing, never raises)."""
        with self._state.lock:
            self._pending = True
        while True:
            if not self._run_lock.acquire(blocking=False):
                return  # the running update will see the pending flag
            try:
                while True:
                    with self._state.lock:
                        if not self._pending or self._closed:
                            break
                        self._pending = False
                    self._update_once()
            finally:
                self._run_lock.release()
            with self._state.lock:
                if not self._pending or self._closed:
                    return

    def report_error(self, title: str, exc: BaseException) -> None:
        """Notify the tab: the one-line message of bad input, or "internal error" (logged).

        The next update redraws the panels in full, so that a refused value typed in
        a field is replaced by the value in use.
        """
        self._drawn = None
        if isinstance(exc, InputError):
            body = str(exc)
        else:
            log.error("internal error in the viewer", exc_info=exc)
            title, body = "Internal error", f"{type(exc).__name__}: {exc} (logged on the server)"
        try:
            self._client.add_notification(title, body, color="red")
        except Exception:  # the tab may be gone
            log.debug("notification not sent", exc_info=True)

    def close(self) -> None:
        """Stop the player; the tab is gone (its scene went with it)."""
        with self._state.lock:
            self._closed = True
            self._state.view.playing = False
        player = self._player
        if player is not None and player is not threading.current_thread():
            player.join(timeout=1.0)

    def session_names(self) -> list[str]:
        """Session files: the saved ones, then the shipped examples."""
        return session_dirs.session_labels(self._sessions_dir)  # saved, then examples/

    # ------------------------------------------------------------------ one update

    def _update_once(self) -> None:
        start = time.perf_counter()
        try:
            self._process(start)
        except Exception as exc:
            self.report_error("Internal error", exc)
        self.last_update_seconds = time.perf_counter() - start
        self.updates += 1

    def _process(self, start: float) -> None:
        with self._state.lock:
            requests = self._state.take_requests()
        if requests.load is not None:
            self._load_session(requests.load)
        self._stage(requests)
        with self._state.lock:
            inputs, choice = self._state.inputs, self._state.conventions
            view = copy.deepcopy(self._state.view)
        previous = self._computed
        full = False
        if previous is None or previous.loaded.inputs is not inputs or previous.choice != choice:
            computed = self._compute_or_restore(inputs, choice, previous)
            if computed is None:
                return
            full = computed is not previous
            if full:
                self._describe_change(previous, computed)
                self._computed = computed
        computed = self._computed
        assert computed is not None
        self._draw(computed, view, full=full or self._drawn is None)
        new_source = full and previous is not None and previous.loaded is not computed.loaded
        if new_source and self.on_new_source is not None:
            self.on_new_source()  # another robot: frame it, as on connect
        self._client.flush()
        self.last_redraw_seconds = time.perf_counter() - start
        if computed.diagnoses is None:
            self._diagnose(computed, view)
        for kind in requests.exports:
            self._send_export(kind, computed)
        if requests.save is not None:
            self._save_session(requests.save, computed)
        if view.playing:
            self._start_player()

    def _diagnose(self, computed: Computed, view: ViewState) -> None:
        """The parallel-axis diagnosis of what was just drawn, sent as soon as it is ready."""
        try:
            diags = demo_cache.diagnose(computed.ident)
            text = diagnosis_markdown(diags)
        except Exception as exc:  # a bug there must not cost the tab its identification
            self.report_error("Internal error", exc)
            diags, text = (), "_The diagnosis failed (logged on the server)._"
        tables = replace(computed.tables, diagnosis=text)
        done = replace(computed, diagnoses=diags, tables=tables)
        self._remember(done)
        if self._computed is computed:
            self._computed = done
        with self._client.atomic():
            self._draw_diagnosis(done, view)
            if self._panels is not None:
                self._panels.show_tables(tables)
                self._panels.show_layers(view.layers, self._available(), beside=view.beside)
        self._client.flush()

    def _available(self) -> list[str]:
        """Layers with something to draw (their checkboxes are shown)."""
        return [
            *self.layers.available(),
            *(["urdf"] if self.urdf_model.has_content else []),
            *(["diagnosis"] if self.diagnosis_layer.has_content else []),
        ]

    @staticmethod
    def _shown_layers(view: ViewState) -> dict[str, bool]:
        """The user's layer choice, less what the stepper draws itself while stepping
        (its own axes, normals and frames): two sets of labels on top of each other
        are unreadable."""
        shown = dict(view.layers)
        if view.stepping:
            shown.update(dict.fromkeys(STEPPER_REPLACES, False))
        return shown

    def _draw_diagnosis(self, computed: Computed, view: ViewState) -> None:
        scale = self.layers.scale
        if computed.diagnoses is not None and scale is not None:
            self.diagnosis_layer.update(computed.ident, computed.diagnoses, scale.extent)
        self.diagnosis_layer.set_visible(self._shown_layers(view).get("diagnosis", True))

    def _remember(self, computed: Computed) -> None:
        """Keep ``computed`` for its source and conventions (a few, most recent last)."""
        key = (id(computed.loaded), computed.choice)
        cache = self._results
        if cache and next(iter(cache.values())).loaded is not computed.loaded:
            cache.clear()  # another source: the old results are no use
        cache.pop(key, None)
        cache[key] = computed
        while len(cache) > RESULT_CACHE_SIZE:
            cache.pop(next(iter(cache)))

    # ------------------------------------------------------------------ computing

    def _load(self, inputs: Inputs, previous: Computed | None) -> LoadedSource:
        if previous is not None and previous.loaded.inputs is inputs:
            return previous.loaded
        for loaded in self._shared:
            if loaded.inputs is inputs:
                return loaded
        return self._loader(inputs, max_bytes=self._max_bytes)

    def compute(
        self, inputs: Inputs, choice: ConventionChoice, previous: Computed | None
    ) -> Computed:
        """The identification of ``inputs`` under ``choice`` (no drawing).

        Reuses the previous source when the inputs are the same object, and the
        source's fits when ``fit_key()`` is unchanged.

        Raises:
            InputError: Inputs or conventions that cannot be used.
        """
        start = time.perf_counter()
        loaded = self._load(inputs, previous)
        has_nominal = loaded.nominal is not None or loaded.chain is not None
        try:
            conv = choice.resolve(has_nominal=has_nominal)
        except ValueError as exc:
            raise InputError(str(exc), "conventions") from None
        key = conv.fit_key()
        fits = loaded.fits_cache.get(key)
        if fits is None:
            fits = fit_axes(loaded.recording, loaded.joint_types, conv, loaded.tracked_offsets)
            loaded.fits_cache[key] = fits
        nominal, model = loaded.nominal, None
        if loaded.chain is not None and loaded.chain.n == loaded.n:
            tracked = loaded.recording.tracked_point if loaded.simulated else None
            model = model_identification(
                loaded.chain, conv, home=loaded.home, nominal=nominal, tracked_point=tracked
            )
            if nominal is None:
                nominal = model.table
        ident = identify(
            loaded.recording,
            loaded.joint_types,
            conv,
            home=loaded.home if loaded.home_given else None,
            nominal=nominal,
            tracked_offsets=loaded.tracked_offsets,
            fits=fits,
        )
        warned = _pair_warnings(ident)
        comparison = ""
        if ident.comparison is not None:
            what = "the robot's nominal" if loaded.nominal is not None else "the URDF model DH"
            comparison = (
                f"Identified minus {what}:\n\n"
                + difference_markdown(ident.comparison)
                + f"\n\n{what[0].upper()}{what[1:]}:\n\n"
                + table_markdown(ident.comparison.nominal)
            )
        extra = [*loaded.recording.notes] if loaded.recording.notes else []
        tables = TablesText(
            dh=table_markdown(ident.table, warnings_by_row=warned or None),
            comparison=comparison,
            fits=fit_quality_markdown(ident, loaded.sources),
            relations=relations_markdown(ident),
            diagnosis=DIAGNOSIS_PENDING,
            warnings=warnings_markdown(ident, [n for n in extra if n not in ident.notes]),
        )
        return Computed(
            loaded=loaded,
            choice=choice,
            conventions=conv,
            ident=ident,
            model=model,
            diagnoses=None,
            warnings_by_row=warned,
            tables=tables,
            seconds=time.perf_counter() - start,
        )

    def _compute_or_restore(
        self, inputs: Inputs, choice: ConventionChoice, previous: Computed | None
    ) -> Computed | None:
        """Compute; on bad input notify, put the state back to ``previous`` and return it."""
        if previous is not None and previous.loaded.inputs is inputs:
            cached = self._results.get((id(previous.loaded), choice))
            if cached is not None and cached.loaded is previous.loaded:
                return cached
        try:
            return demo_cache.shared_compute(self.compute, inputs, choice, previous)
        except InputError as exc:
            changed_inputs = previous is None or previous.loaded.inputs is not inputs
            self.report_error("Not loaded" if changed_inputs else "Conventions not applied", exc)
        except Exception as exc:
            self.report_error("Internal error", exc)
        if previous is None:
            if self._panels is not None:
                self._panels.show_status("**Nothing loaded**: see the notification.")
            return None
        with self._state.lock:
            if self._state.inputs is inputs:
                self._state.inputs = previous.loaded.inputs
            if self._state.conventions == choice:
                self._state.conventions = previous.choice
        self._drawn = None  # panels show the refused values: set them back
        return previous

    def _describe_change(self, previous: Computed | None, new: Computed) -> None:
        if previous is None:
            self.last_change = ""
        elif previous.loaded is not new.loaded:
            self.last_change = f"Loaded {new.loaded.label}."
        else:
            changes = _convention_changes(previous.conventions, new.conventions)
            what = "; ".join(changes) if changes else "conventions"
            summary = change_summary(previous.ident.table, new.ident.table)
            self.last_change = f"{what}: {summary}"

    # ------------------------------------------------------------------ drawing

    def _q(self, computed: Computed, view: ViewState) -> np.ndarray:
        if view.q is not None and len(view.q) == computed.loaded.n:
            return np.array(view.q, dtype=float)
        return np.asarray(computed.loaded.home, dtype=float)

    def _status(self, computed: Computed) -> str:
        conv = computed.conventions
        preset = computed.choice.preset + (" + custom" if computed.choice.overrides else "")
        lines = [f"{computed.loaded.label}. Conventions: **{preset}**."]
        if conv.sign_rule == "nominal" or conv.parallel_origin == "nominal":
            lines[0] += " Free choices follow the nominal."
        if self.last_change:
            lines.append(f"**Last change:** {self.last_change}")
        return "\n\n".join(lines)

    def _draw(self, computed: Computed, view: ViewState, *, full: bool) -> None:
        panels = self._panels
        ident, loaded = computed.ident, computed.loaded
        q = self._q(computed, view)
        count = step_count(ident)
        step = min(max(int(view.step), 0), count - 1)
        phase = min(max(float(view.phase), 0.0), PHASE_MAX)
        highlight = row_for_step(step) if view.stepping else None
        with self._client.atomic():
            if full:
                self.urdf_model.show(loaded.urdf_display, loaded.joint_names)
            self.layers.update(ident, q)
            self.layers.set_visibility(self._shown_layers(view))
            self.urdf_model.update(q)
            self.urdf_model.set_visible(view.layers.get("urdf", True))
            self._draw_diagnosis(computed, view)
            scale = self.layers.scale
            offset = np.zeros(3)
            if view.beside and scale is not None:
                offset = np.array([0.0, BESIDE_FACTOR * scale.extent, 0.0])
            nominal = self.layers["nominal"]
            if not np.array_equal(nominal.offset, offset):  # type: ignore[attr-defined]
                nominal.offset = offset  # type: ignore[attr-defined]
            self.urdf_model.set_offset(offset)
            if view.stepping:
                self.stepper.show(ident, step, phase)
            else:
                self.stepper.remove()
            if panels is not None:
                self._draw_panels(panels, computed, view, q, step, phase, highlight, full)

    def _draw_panels(
        self,
        panels: Panels,
        computed: Computed,
        view: ViewState,
        q: np.ndarray,
        step: int,
        phase: float,
        highlight: int | None,
        full: bool,
    ) -> None:
        ident, loaded = computed.ident, computed.loaded
        if full:
            with self._state.lock:
                staged = self._state.staged
                inputs, staged = (
                    self._state.inputs,
                    StagedRecordings(list(staged.files), staged.order),
                )
            panels.show_inputs(
                inputs,
                joint_types=loaded.joint_types,
                home=loaded.home,
                offsets=loaded.tracked_offsets,
                simulated=loaded.simulated,
                source_markdown=self._source_markdown(computed),
            )
            used = {id(u) for u in inputs.uploads}
            panels.show_staged(
                staged, in_use=bool(staged.files) and all(id(f) in used for f in staged.files)
            )
            panels.show_conventions(
                computed.choice,
                computed.conventions,
                has_nominal=loaded.nominal is not None or loaded.chain is not None,
            )
            panels.show_tables(computed.tables)
            panels.show_change(f"**Last change:** {self.last_change}" if self.last_change else "")
            panels.show_status(self._status(computed))
            spec = JointSliderSpec(loaded.joint_types, loaded.joint_names, loaded.limits)
            panels.set_joints(spec, q)
        elif self._drawn is not None and self._drawn[0] != tuple(q):
            spec = JointSliderSpec(loaded.joint_types, loaded.joint_names, loaded.limits)
            panels.set_joints(spec, q)
        panels.show_layers(view.layers, self._available(), beside=view.beside)
        dh = table_markdown(
            ident.table, highlight=highlight, warnings_by_row=computed.warnings_by_row or None
        )
        panels.show_dh_table(dh)
        panels.show_step(
            count=step_count(ident),
            step=step,
            phase=phase,
            stepping=view.stepping,
            playing=view.playing,
            text=self._step_text(ident, step) if view.stepping else "",
        )
        self._drawn = (tuple(q), step, phase, highlight)

    def _step_text(self, ident: Identification, step: int) -> str:
        cached = self._step_cache
        if cached is not None and cached[0] is ident and cached[1] == step:
            return cached[2]
        text = step_text(ident, step)
        self._step_cache = (ident, step, text)
        return text

    def _source_markdown(self, computed: Computed) -> str:
        loaded = computed.loaded
        lines = [loaded.label + "."]
        if loaded.nominal is not None:
            lines.append("Nominal: the robot's DH table.")
        elif computed.model is not None:
            lines.append("Nominal: the URDF's exact model DH (same conventions).")
        notes = [*self.urdf_model.notes]
        lines += [f"- {escape_markdown(n)}" for n in notes]
        return "\n\n".join(lines)

    # ------------------------------------------------------------------ the stepper's player

    def _start_player(self) -> None:
        if self._player is not None and self._player.is_alive():
            return
        self._hold_until = time.perf_counter() + STEP_HOLD_SECONDS
        self._player = threading.Thread(target=self._play, name="dhscope-stepper", daemon=True)
        self._player.start()

    def _play(self) -> None:
        last = time.perf_counter()
        while True:
            time.sleep(PLAY_INTERVAL)
            now = time.perf_counter()
            dt, last = now - last, now
            computed = self._computed
            with self._state.lock:
                view = self._state.view
                if self._closed or not view.playing or computed is None:
                    return
                count = step_count(computed.ident)
                if now >= self._hold_until:
                    view.phase += dt / MOTION_SECONDS
                if view.phase >= PHASE_MAX:
                    if view.step + 1 >= count:
                        view.phase, view.playing = PHASE_MAX, False
                    else:
                        view.step, view.phase = view.step + 1, 0.0
                        self._hold_until = now + STEP_HOLD_SECONDS
            self.request_update()

    # ------------------------------------------------------------------ uploads

    def _stage(self, requests: Requests) -> None:
        """Check and stage recording uploads; identify them once there is one per joint
        (again when the joint order is edited), or when asked to."""
        for upload in requests.recording_uploads:
            try:
                self._check_recording_upload(upload)
            except InputError as exc:
                self.report_error("Upload refused", exc)
                continue
            with self._state.lock:
                staged = self._state.staged
                staged.files = [f for f in staged.files if f.name != upload.name] + [upload]
                staged.order = tuple(natural_order([f.name for f in staged.files]))
        with self._state.lock:
            if requests.clear_staged:
                self._state.staged = StagedRecordings()
                self._tried_uploads = None
            staged = self._state.staged
            files, order = list(staged.files), staged.order
            expected = self._expected_joints()
            in_use = self._state.inputs.uploads
        if requests.recording_uploads or requests.clear_staged:
            self._drawn = None  # show the staged list
        if not files:
            return
        attempt = (tuple(id(f) for f in files), order)
        complete = len(files) == expected and attempt != self._tried_uploads
        if not (requests.apply_staged or complete):
            return
        self._tried_uploads = attempt  # a refused set is not retried on every update
        try:
            ordered = tuple(self._ordered(files, order))
        except InputError as exc:
            self.report_error("Uploads not identified", exc)
            with self._state.lock:  # the field goes back to the order from the names
                self._state.staged.order = tuple(natural_order([f.name for f in files]))
            return
        if len(ordered) == len(in_use) and all(
            a is b for a, b in zip(ordered, in_use, strict=True)
        ):
            return
        with self._state.lock:
            self._state.inputs = replace(
                self._state.inputs,
                uploads=ordered,
                recording_paths=(),
                embedded=(),
                urdf_path=None if self._state.inputs.robot else self._state.inputs.urdf_path,
            )

    def _expected_joints(self) -> int | None:
        computed = self._computed
        inputs = self._state.inputs
        if inputs.joint_types:
            return len(inputs.joint_types)
        return computed.loaded.n if computed is not None else None

    def _check_recording_upload(self, upload: UploadedBytes) -> None:
        if len(upload.content) > self._max_bytes:
            raise InputError(
                f"{len(upload.content) / 2**20:.1f} MB is over the upload limit of "
                f"{self._max_bytes / 2**20:.0f} MB",
                upload.name or "upload",
            )
        if upload.name.lower().endswith((".yaml", ".yml")):
            return  # a recording.yaml: checked with the files it names
        parse_points(upload.content, upload.name or "upload", max_bytes=self._max_bytes)

    @staticmethod
    def _ordered(files: list[UploadedBytes], order: Sequence[str]) -> list[UploadedBytes]:
        by_name = {f.name: f for f in files}
        if sorted(order) != sorted(by_name):
            missing = sorted(set(by_name) - set(order))
            unknown = sorted(set(order) - set(by_name))
            problem = "joint order must list every uploaded file once"
            if missing:
                problem += f"; missing {', '.join(missing)}"
            if unknown:
                problem += f"; not uploaded: {', '.join(unknown)}"
            raise InputError(problem, "joint order")
        return [by_name[name] for name in order]

    # ------------------------------------------------------------------ sessions

    def _load_session(self, request: SessionLoad) -> None:
        try:
            if request.upload is not None:
                upload = request.upload
                if len(upload.content) > self._max_bytes:
                    raise InputError("over the upload limit", upload.name or "session upload")
                session = load_session(upload.content, name=upload.name or "session upload")
            else:
                if request.name not in self.session_names():
                    raise InputError("no such session in the sessions folder", request.name)
                path = session_dirs.session_path(request.name, self._sessions_dir)
                session = load_session(path)  # type: ignore[arg-type]  # a listed name
            inputs, choice = inputs_from_session(session)
        except InputError as exc:
            self.report_error("Session not loaded", exc)
            return
        with self._state.lock:
            self._state.inputs, self._state.conventions = inputs, choice
            self._state.view.q = None
            self._state.view.playing = False

    def session_of(self, computed: Computed, name: str, *, embed_files: bool = False) -> Session:
        """The tab's inputs and conventions as a session (measured recordings embedded)."""
        inputs, loaded = computed.loaded.inputs, computed.loaded
        urdf_path, urdf_text, urdf_name = inputs.urdf_path, None, ""
        if inputs.urdf_upload is not None or (
            urdf_path is not None and (embed_files or not self._inside_sessions(urdf_path))
        ):
            raw = (
                inputs.urdf_upload.content
                if inputs.urdf_upload is not None
                else Path(urdf_path).read_bytes()  # type: ignore[arg-type]
            )
            try:
                urdf_text = raw.decode("utf-8")
            except UnicodeDecodeError:
                raise InputError("the URDF is not UTF-8 text: cannot embed it", "session") from None
            source_name = inputs.urdf_upload.name if inputs.urdf_upload else Path(urdf_path).name  # type: ignore[arg-type]
            urdf_name = _safe_stem(Path(source_name).stem) + ".urdf"
            urdf_path = None
        recordings = () if loaded.simulated else embed_recording(loaded.recording)
        needs_types = bool(recordings) or inputs.home is not None
        return Session(
            robot=inputs.robot,
            urdf_path=urdf_path,
            urdf_text=urdf_text,
            urdf_name=urdf_name,
            recordings=recordings,
            joint_types=loaded.joint_types if needs_types else inputs.joint_types,
            home=inputs.home,
            tracked_offsets=inputs.tracked_offsets,
            units="auto",
            nominal=inputs.nominal_robot,
            nominal_file=inputs.nominal_file,
            preset=computed.choice.preset,
            overrides=computed.choice.overrides,
            simulation=inputs.simulation,
            name=name,
        )

    def _inside_sessions(self, path: Path) -> bool:
        return Path(path).resolve().is_relative_to(self._sessions_dir.resolve())

    def _save_session(self, name: str, computed: Computed) -> None:
        try:
            session = self.session_of(computed, name.strip())
            path = save_session(session, name, sessions_dir=self._sessions_dir)
        except (InputError, OSError) as exc:
            if isinstance(exc, OSError):
                exc = InputError(f"cannot write: {exc.strerror or exc}", "session")
            self.report_error("Session not saved", exc)
            return
        self._client.add_notification(  # notification text is plain text (not markdown)
            "Session saved",
            str(path),
            color="green",
            auto_close_seconds=NOTIFY_SECONDS,
        )
        if self._panels is not None:
            self._panels.show_sessions(self.session_names())

    # ------------------------------------------------------------------ exports

    def export(self, kind: ExportKind, computed: Computed) -> tuple[str, bytes]:
        """A download: file name and contents.

        Raises:
            InputError: The identification cannot be written in that format.
        """
        loaded, table = computed.loaded, computed.ident.table
        robot = loaded.robot.name if loaded.robot else loaded.chain.name if loaded.chain else ""
        stem = _safe_stem(robot or "identified")
        desc = f"Identified by dhscope from {robot or 'recordings'} ({computed.choice.preset})."
        try:
            if kind == "yaml":
                return f"{stem}_dh.yaml", table_yaml(table, name=stem, description=desc).encode()
            if kind == "csv":
                return f"{stem}_dh.csv", table_csv(table).encode()
            if kind == "markdown":
                text = table_markdown(table, comparison=computed.ident.comparison)
                return f"{stem}_dh.md", text.encode()
            if kind == "latex":
                return f"{stem}_dh.tex", table_latex(table, caption=desc).encode()
            if kind == "urdf":
                text = dh_to_urdf(table, name=f"{stem}_identified", limits=loaded.limits)
                return f"{stem}_identified.urdf", text.encode()
            if kind == "rtb":
                text = rtb_snippet(table, name=f"{stem}_identified", qlim=loaded.limits)
                return f"{stem}_dhrobot.py", text.encode()
            with tempfile.TemporaryDirectory() as tmp:
                session = self.session_of(computed, stem, embed_files=True)
                path = save_session(session, Path(tmp) / f"{stem}_session.yaml")
                return path.name, path.read_bytes()
        except ValueError as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(str(exc), kind) from None

    def _send_export(self, kind: ExportKind, computed: Computed) -> None:
        try:
            name, data = self.export(kind, computed)
        except InputError as exc:
            self.report_error("Not exported", exc)
            return
        self._client.send_file_download(name, data, save_immediately=True)


__all__ = ["SCENE_ROOT", "Computed", "Controller"]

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

The work is split by job: :mod:`~app.viewer.compute` identifies,
:mod:`~app.viewer.staging` checks and stages uploads, :mod:`~app.viewer.session_io`
reads and writes sessions and exports, :mod:`~app.viewer.step_playback` plays the stepper;
each panel tab (:mod:`~app.viewer.tabs`) shows its part.

Requests coalesce: while one update runs, further requests only mark it to run
again, so a burst of slider events costs one or two updates, never a queue. An
update whose inputs or conventions changed while it computed draws nothing and runs
again, and the redraw holds the state's lock: what is drawn is always the latest
choice, and no redraw puts an older one back into the panel's inputs. Bad
input (:class:`~identify.errors.InputError`) becomes a red notification; anything
else a notification "internal error" and a logged traceback: a callback never
takes the server down.

Long because it is the one place a tab recomputes and redraws: every GUI change ends
here by design, so that one method owns the order of updates.
"""

from __future__ import annotations

import copy
import logging
import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import viser

from dhscope.app.viewer import demo_cache
from dhscope.app.viewer.choreography import SceneDirector
from dhscope.app.viewer.compare_panel import Comparer
from dhscope.app.viewer.compute import Computed, Computer
from dhscope.app.viewer.dh_view import comparison_text, dh_table_text
from dhscope.app.viewer.diagnosis_cards import pair_cards, summary_markdown
from dhscope.app.viewer.diagnosis_layer import DiagnosisLayer
from dhscope.app.viewer.forms_layer import FormsLayer
from dhscope.app.viewer.layers import LAYER_PRESETS, SceneLayers, legend_markdown
from dhscope.app.viewer.modified_step_model import modified_step_count
from dhscope.app.viewer.modified_step_scene import ModifiedStepper
from dhscope.app.viewer.modified_step_text import modified_step_blocks
from dhscope.app.viewer.panels import Panels
from dhscope.app.viewer.readout import end_effector
from dhscope.app.viewer.session_io import SessionFiles
from dhscope.app.viewer.sources import DEFAULT_MAX_UPLOAD_BYTES, LoadedSource, load_source
from dhscope.app.viewer.staging import UploadOutcome, UploadStager
from dhscope.app.viewer.state import (
    ConventionChoice,
    ExportKind,
    Inputs,
    Requests,
    SessionLoad,
    SessionState,
    ViewState,
)
from dhscope.app.viewer.step_model import NormalShift, row_for_step, step_count
from dhscope.app.viewer.step_playback import PlaybackThread
from dhscope.app.viewer.step_scene import FrameStepper
from dhscope.app.viewer.step_text import StepBlocks, step_blocks
from dhscope.app.viewer.tables import (
    describe_change,
    fit_comparison,
    fit_verdict,
    mark_cells,
)
from dhscope.app.viewer.tabs import JointSliderSpec
from dhscope.app.viewer.tabs.step_tab import PHASE_MAX
from dhscope.app.viewer.tabs.tables_tab import TablesText, show_dh_switch
from dhscope.app.viewer.upload_notices import UploadNotices
from dhscope.app.viewer.urdf_model import UrdfModelLayer
from dhscope.identify.errors import InputError
from dhscope.identify.forms.export import escape_markdown
from dhscope.identify.geometry.conventions import DHConvention
from dhscope.identify.pipeline import Identification, apply_tracked_offsets

log = logging.getLogger(__name__)

SCENE_ROOT = "/dhscope"
"""Scene node every drawing of a tab hangs from."""


NOTIFY_SECONDS = 8.0
"""Seconds a success notification stays (errors stay until closed)."""

BESIDE_FACTOR = 0.8
"""With "nominal beside", the nominal chain and URDF model are shifted this many robot
extents along base y: side by side, close enough to compare poses at a glance."""

STEPPER_REPLACES: tuple[str, ...] = tuple(k for k, on in LAYER_PRESETS["Teach"].items() if not on)
"""Layers hidden while stepping (teach mode): the stepper draws what the step is about
itself (its axes, points, fits, normal, the frames built so far), with one label per
object; only the mesh stays, translucent."""


LECTURE_THREAD = "dhscope-lecture"
"""The thread that records a lecture file for download."""


def source_key(inputs: Inputs) -> tuple[object, ...]:
    """What names the source of ``inputs`` (robot, URDF, recordings), not its settings."""
    return (
        inputs.robot,
        inputs.urdf_path,
        id(inputs.urdf_upload) if inputs.urdf_upload is not None else None,
        inputs.recording_paths,
        tuple(id(u) for u in inputs.uploads),
        tuple(id(e) for e in inputs.embedded),
    )


class Controller:
    """Recomputes and redraws one tab.

    Args:
        client: The tab.
        state: Its state (written by the panels' callbacks).
        sessions_dir: Folder of saved sessions.
        saved_sessions: Whether the tab may list, open and save them (see
            :class:`~app.viewer.session_io.SessionFiles`).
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
        saved_sessions: bool = True,
        max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES,
        loader: Callable[..., LoadedSource] = load_source,
        shared: Sequence[LoadedSource] = (),
        notices: UploadNotices | None = None,
    ) -> None:
        self._client = client
        self._notices = notices
        self._errors = 0
        self._state = state
        self._panels: Panels | None = None
        self.computer = Computer(max_upload_bytes=max_upload_bytes, loader=loader, shared=shared)
        """Identifies, with the tab's caches."""
        self.stager = UploadStager(state, self.report_error, int(max_upload_bytes))
        """Checks and stages recording uploads."""
        self.comparer = Comparer(self.computer, self.report_error, self.request_update, notices)
        """The Tables tab's Compare panel (a second recording identified on request)."""
        self.files = SessionFiles(
            sessions_dir, int(max_upload_bytes), saved_sessions=saved_sessions
        )
        """Sessions and exports."""
        self.player = PlaybackThread(state, self._drawn_ident, self.request_update, self._is_closed)
        """Plays the stepper."""
        self.layers = SceneLayers(client.scene, f"{SCENE_ROOT}/dh")
        """The identification's scene layers."""
        self.stepper = FrameStepper(client.scene, f"{SCENE_ROOT}/stepper")
        """The step-by-step construction."""
        self.modified_stepper = ModifiedStepper(client.scene, f"{SCENE_ROOT}/modified_stepper")
        """The same construction in Craig's modified DH (the Step tab's switch)."""
        self.urdf_model = UrdfModelLayer(client, f"{SCENE_ROOT}/urdf")
        """The URDF model."""
        self.diagnosis_layer = DiagnosisLayer(client.scene, f"{SCENE_ROOT}/diagnosis")
        """Strict common normals of near-parallel pairs."""
        self.director = SceneDirector(client, self.stepper, self.layers)
        """Camera and label choreography (teach-mode framing, fit view)."""
        self.forms_layer = FormsLayer(client.scene, f"{SCENE_ROOT}/forms")
        """The standard and modified frames side by side (Tables tab)."""
        self.director.extra_labels = self.forms_layer.label_specs
        self._shift: NormalShift | None = None
        self._run_lock = threading.Lock()
        self._pending = False
        self._closed = False
        self._computed: Computed | None = None
        self._drawn: tuple[object, ...] | None = None
        self._step_cache: tuple[Identification, tuple[int, int], StepBlocks] | None = None
        self.last_change = ""
        """What the last change did, in one line (the header's; markdown, escaped)."""
        self._session_text: tuple[tuple[object, ...], str] | None = None
        """The opened session's source (:func:`source_key`) and description: shown on
        the Load tab while that source is loaded."""
        self.change_details = ""
        """The last change in full (the Conventions tab's markdown)."""
        self._flash: tuple[Identification, frozenset[tuple[int, int]], float] | None = None
        self._fit_pending: tuple[Identification, Identification, LoadedSource] | None = None
        self.on_new_source: Callable[[], None] | None = None
        """Called after the first drawing of another source (the tab re-aims its camera)."""
        self.last_redraw_seconds = 0.0
        """From taking the requests to the redraw flushed to the browser (s): the
        latency a user sees (the diagnosis follows it)."""
        self.updates = 0
        """Updates run (tests check that bursts coalesce)."""

    # ------------------------------------------------------------------ public API

    def attach(self, panels: Panels) -> None:
        """Connect the panels (built after the controller, they call it back)."""
        self._panels = panels
        panels.session.show_sessions(self.session_names())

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
        self._errors += 1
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
        self.director.close()
        self.player.join()

    def session_names(self) -> list[str]:
        """Session files in the sessions folder."""
        return self.files.names()

    def export(
        self, kind: ExportKind, computed: Computed, convention: DHConvention = "standard"
    ) -> tuple[str, bytes]:
        """A download: file name and contents (see :meth:`SessionFiles.export`)."""
        return self.files.export(kind, computed, convention)

    def _is_closed(self) -> bool:
        return self._closed

    def _drawn_ident(self) -> Identification | None:
        computed = self._computed
        return None if computed is None else computed.ident

    # ------------------------------------------------------------------ one update

    def _update_once(self) -> None:
        start = time.perf_counter()
        try:
            self._process(start)
        except Exception as exc:
            self.report_error("Internal error", exc)
        self.updates += 1

    def _process(self, start: float) -> None:
        with self._state.lock:
            requests = self._state.take_requests()
        errors_before = self._errors
        if requests.load is not None:
            self._load_session(requests.load)
        changed, outcomes = self.stager.stage(requests)
        for outcome in outcomes:
            self._notify_upload(outcome)
        if changed:
            self._drawn = None  # show the staged list
        with self._state.lock:
            inputs, choice = self._state.inputs, self._state.conventions
            view = copy.deepcopy(self._state.view)
        try:
            self._process_inputs(inputs, choice, view, requests, start)
        finally:
            self._settle_uploads(inputs, ok=self._errors == errors_before)

    def _notify_upload(self, outcome: UploadOutcome) -> None:
        """The upload's own notice says what became of it (else a notification)."""
        upload, notices = outcome.upload, self._notices
        name = upload.name[:80] or "upload"
        if outcome.error is not None:
            if notices is None or not notices.finish(
                upload.transfer, "Upload refused", str(outcome.error), ok=False
            ):
                self.report_error("Upload refused", outcome.error)
            else:
                self._drawn = None
        elif notices is not None:
            notices.finish(upload.transfer, f"{name} received", outcome.summary, ok=True)

    def _settle_uploads(self, inputs: Inputs, *, ok: bool) -> None:
        """URDF and session uploads: their notice says loaded, or goes (the error says)."""
        notices = self._notices
        if notices is None:
            return
        for upload in (inputs.urdf_upload,):
            if upload is None or not upload.transfer:
                continue
            if ok:
                notices.finish(upload.transfer, f"{upload.name[:80]} loaded", "", ok=True)
            else:
                notices.drop(upload.transfer)

    def _process_inputs(
        self,
        inputs: Inputs,
        choice: ConventionChoice,
        view: ViewState,
        requests: Requests,
        start: float,
    ) -> None:
        if inputs.is_empty:
            self._draw_empty(inputs)
            return
        was_empty = self._drawn == ("empty",)
        previous = self._computed
        full = False
        if previous is None or previous.loaded.inputs is not inputs or previous.choice != choice:
            computed = self._compute_or_restore(inputs, choice, previous)
            if computed is None:
                return
            full = computed is not previous
        else:
            computed = previous
        assert computed is not None
        # Under the lock, so that no edit is recorded between this check and the end
        # of the redraw: what is drawn, panels included, is the state's latest choice.
        with self._state.lock:
            stale = self._state.conventions != choice or self._state.inputs is not inputs
            if stale:
                self._pending = True  # changed while computing: compute the latest first
            else:
                view = copy.deepcopy(self._state.view)  # the latest too (no compute needed)
                if full:
                    self._describe_change(previous, computed)
                    self._computed = computed
                self._draw(computed, view, full=full or self._drawn is None)
        if stale:
            # Never drawn: showing it would put the older choice back into the inputs.
            self._run_requests(requests, computed, view)  # asked for before the change
            return
        new_source = full and (
            was_empty or (previous is not None and previous.loaded is not computed.loaded)
        )
        if new_source and self.on_new_source is not None:
            self.on_new_source()  # another robot: frame it, as on connect
        self._client.flush()
        self.last_redraw_seconds = time.perf_counter() - start
        if computed.diagnoses is None:
            self._diagnose(computed, view)
        self._score_change()
        self._run_requests(requests, computed, view)
        if view.playing:
            self.player.start()

    def _run_requests(self, requests: Requests, computed: Computed, view: ViewState) -> None:
        """Exports, save and fit view, of the identification of the state they were asked in."""
        for kind in requests.exports:
            self._send_export(kind, computed, view.dh)
        if requests.save is not None:
            self._save_session(requests.save, computed, view.dh)
        if requests.fit_view:
            self.director.fit_view()

    def _draw_empty(self, inputs: Inputs) -> None:
        """Nothing to identify ("(none)" and no files): a valid state, not an error."""
        if self._computed is None and self._drawn == ("empty",):
            return
        self._computed = None
        self.last_change = ""
        panels = self._panels
        with self._client.atomic():
            self.layers.remove()
            self.stepper.remove()
            self.urdf_model.remove()
            self.diagnosis_layer.remove()
            self.forms_layer.remove()
            if panels is not None:
                with self._state.lock:
                    staged = self._state.staged
                    staged = replace(staged, files=list(staged.files))  # a snapshot
                panels.source.show_empty(inputs)
                panels.source.show_staged(staged)
                empty = TablesText("_Nothing identified yet._", "", "", "", "", "")
                panels.tables.show(empty)
                panels.tables.show_compare(self.comparer.view(None, panels.tables.compare_request))
                panels.show_take(None)
                panels.plan.update(None)
                panels.diagnostics.show("_Nothing identified yet._")
                panels.layers.set_joints(JointSliderSpec("", (), ()), ())
                panels.layers.show_layers({}, ())
                panels.step.show(count=1, step=0, phase=0.0, stepping=False, playing=False, text="")
                panels.show_status(
                    "**Nothing loaded.** Load tab: upload recordings (one file per joint, "
                    "or a zip), open a URDF, or pick a robot."
                )
        self._drawn = ("empty",)
        self._client.flush()

    def _diagnose(self, computed: Computed, view: ViewState) -> None:
        """The parallel-axis diagnosis of what was just drawn, sent as soon as it is ready."""
        try:
            diags = demo_cache.diagnose(computed.ident)
            text = summary_markdown(diags)
            cards = tuple(pair_cards(diags, computed.ident))
        except Exception as exc:  # a bug there must not cost the tab its identification
            self.report_error("Internal error", exc)
            diags, text, cards = (), "_The diagnosis failed (logged on the server)._", ()
        tables = replace(computed.tables, diagnosis=text)
        done = replace(computed, diagnoses=diags, tables=tables, cards=cards)
        self.computer.remember(done)
        if self._computed is computed:
            self._computed = done
        # The view as it is now, under the lock as the main redraw: the diagnosis took a
        # while, and the snapshot taken before it would put older checkbox values back.
        with self._state.lock, self._client.atomic():
            view = copy.deepcopy(self._state.view)
            self._draw_diagnosis(done, view)
            if self._panels is not None:
                self._panels.diagnostics.show(tables.diagnosis, cards)
                self._panels.layers.show_layers(
                    view.layers, self._available(), beside=view.beside, stepping=view.stepping
                )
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
        elif view.side_by_side:
            shown["frames"] = False  # the side-by-side view draws (and labels) them
        return shown

    def _draw_diagnosis(self, computed: Computed, view: ViewState) -> None:
        scale = self.layers.scale
        if computed.diagnoses is not None and scale is not None:
            self.diagnosis_layer.update(computed.ident, computed.diagnoses, scale.extent)
        self.diagnosis_layer.set_visible(self._shown_layers(view).get("diagnosis", True))

    # ------------------------------------------------------------------ computing

    def compute(
        self, inputs: Inputs, choice: ConventionChoice, previous: Computed | None
    ) -> Computed:
        """The identification of ``inputs`` under ``choice`` (see :meth:`Computer.compute`)."""
        return self.computer.compute(inputs, choice, previous)

    def _compute_or_restore(
        self, inputs: Inputs, choice: ConventionChoice, previous: Computed | None
    ) -> Computed | None:
        """Compute; on bad input notify, put the state back to ``previous`` and return it."""
        cached = self.computer.cached(inputs, choice, previous)
        if cached is not None:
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
        """The header's one line and the Conventions tab's details of what changed; the
        changed cells flash; a change beyond the fit residuals is scored on the points."""
        self._fit_pending = None
        if previous is None:
            self.last_change, self.change_details = "", ""
        elif previous.loaded is not new.loaded:
            self.last_change = f"loaded {new.loaded.title}."
            self.change_details = ""
        else:
            change = describe_change(previous.ident, new.ident)
            self.last_change, self.change_details = change.headline, change.details
            # The moved cells stay marked until the next change (the table is on
            # another tab: a mark that fades is gone before a user gets there).
            self._flash = (new.ident, change.cells, math.inf) if change.cells else None
            if change.moved_beyond_fits:
                self._fit_pending = (previous.ident, new.ident, new.loaded)

    def _score_change(self) -> None:
        """After the redraw: which table fits the recorded points better (~20-60 ms)."""
        pending, self._fit_pending = self._fit_pending, None
        if pending is None:
            return
        before, after, loaded = pending
        try:
            points = apply_tracked_offsets(loaded.recording, loaded.tracked_offsets)
            old, new = fit_comparison(before, after, points)
        except Exception as exc:  # a scoring bug must not cost the change
            self.report_error("Internal error", exc)
            return
        self.change_details += "\n\n" + fit_verdict(old, new)
        if self._panels is not None:
            with self._client.atomic():
                self._panels.conventions.show_change(self.change_details)
            self._client.flush()

    # ------------------------------------------------------------------ drawing

    def _q(self, computed: Computed, view: ViewState) -> np.ndarray:
        # Teach mode builds the frames at the recording pose: the mesh stands there too.
        if view.q is not None and len(view.q) == computed.loaded.n and not view.stepping:
            return np.array(view.q, dtype=float)
        return np.asarray(computed.loaded.home, dtype=float)

    def _status(self, computed: Computed) -> str:
        """The header: what is loaded and how, in one or two lines (the Load tab has the
        rest), its warnings, and the last change."""
        conv = computed.conventions
        preset = computed.choice.preset + (" + custom" if computed.choice.overrides else "")
        line = f"{computed.loaded.title} · conventions **{preset}**"
        if conv.sign_rule == "nominal" or conv.parallel_origin == "nominal":
            line += ", following the nominal"
        lines = [line]
        lines += [f"⚠ {escape_markdown(w)}" for w in computed.loaded.warnings]
        if self.last_change:
            lines.append(f"**Last change:** {self.last_change}")
        return "\n\n".join(lines)

    def _draw(self, computed: Computed, view: ViewState, *, full: bool) -> None:
        panels = self._panels
        ident, loaded = computed.ident, computed.loaded
        q = self._q(computed, view)
        modified = view.dh == "modified"
        count = modified_step_count(ident) if modified else step_count(ident)
        step = min(max(int(view.step), 0), count - 1)
        phase = min(max(float(view.phase), 0.0), PHASE_MAX)
        highlight = row_for_step(step) if view.stepping else None
        if highlight is not None and highlight > ident.table.n:
            highlight = None  # the modified flange row: no joint row to mark
        with self._client.atomic():
            if full:
                self.urdf_model.show(loaded.urdf_display, loaded.joint_names)
            self.layers.uncertainty.factor = view.cone_factor
            self.layers.update(ident, q)
            self.layers.set_visibility(self._shown_layers(view))
            self.urdf_model.update(q)
            self.urdf_model.set_visible(view.layers.get("urdf", True))
            self._draw_diagnosis(computed, view)
            scale = self.layers.scale
            offset = np.zeros(3)
            if view.beside and scale is not None:
                offset = np.array([0.0, BESIDE_FACTOR * scale.extent, 0.0])
            nominal = self.layers.nominal
            if not np.array_equal(nominal.offset, offset):
                nominal.offset = offset
            self.urdf_model.set_offset(offset)
            if view.side_by_side and not view.stepping:
                self.forms_layer.update(ident, q)
            else:
                self.forms_layer.remove()
            self.director.use_stepper(self.modified_stepper if modified else self.stepper)
            self.director.set_text_scale(view.text_scale)
            if view.stepping:
                shown_offset = view.normal_offset if view.normal_step == step else None
                self._shift = self.director.draw_step(ident, step, phase, shown_offset)
            else:
                self._shift = None
                self.director.leave_step()
            if panels is not None:
                self._draw_panels(panels, computed, view, q, step, phase, highlight, full)
        self.director.after_draw()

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
        spec = JointSliderSpec(loaded.joint_types, loaded.joint_names, loaded.limits)
        if full:
            with self._state.lock:
                staged = self._state.staged
                inputs, staged = self._state.inputs, replace(staged, files=list(staged.files))
            panels.source.show_inputs(
                inputs,
                joint_types=loaded.joint_types,
                home=loaded.home,
                offsets=loaded.tracked_offsets,
                simulated=loaded.simulated,
                source_markdown=self._source_markdown(computed),
            )
            used = {id(u) for u in inputs.uploads}
            panels.source.show_staged(
                staged, in_use=bool(staged.files) and all(id(f) in used for f in staged.files)
            )
            panels.conventions.show(computed.choice, computed.conventions, computed.has_nominal)
            panels.tables.show(computed.tables)
            panels.tables.show_residuals(computed.ident)
            panels.show_take(loaded.take)
            panels.diagnostics.show(computed.tables.diagnosis, computed.cards)
            panels.conventions.show_change(self.change_details)
            panels.show_status(self._status(computed))
            panels.layers.set_joints(spec, q)
        elif self._drawn is not None and self._drawn[0] != tuple(q):
            panels.layers.set_joints(spec, q)
        panels.layers.show_layers(
            view.layers, self._available(), beside=view.beside, stepping=view.stepping
        )
        panels.plan.update(computed)  # cheap unless asked: its curves compute off this path
        panels.tables.show_compare(self.comparer.view(computed, panels.tables.compare_request))
        nominal_kind = "nominal" if loaded.nominal is not None else "URDF model"
        panels.layers.show_readout(
            legend_markdown(
                ident.table.n, self._shown_layers(view), nominal=loaded.nominal is not None
            ),
            end_effector(ident, q, nominal_kind=nominal_kind).markdown(),
        )
        dh = dh_table_text(computed, view.dh, highlight=highlight)
        flash = self._flash
        fresh = flash is not None and flash[0] is ident and time.perf_counter() < flash[2]
        if flash is not None and fresh and view.dh == "standard":  # moved cells are standard
            dh = mark_cells(dh, set(flash[1]))  # what the change moved, for a moment
        with panels.wiring.syncing():
            show_dh_switch(panels.tables.dh_switch, view.dh)
        panels.tables.show_dh_table(dh, comparison_text(computed, view.dh))
        panels.show_changed_cells(len(flash[1]) if fresh and flash is not None else 0)
        modified = view.dh == "modified"
        panels.step.show(
            count=modified_step_count(ident) if modified else step_count(ident),
            step=step,
            phase=phase,
            stepping=view.stepping,
            playing=view.playing,
            text="",
        )
        with panels.wiring.syncing():
            show_dh_switch(panels.step.dh_switch, view.dh)
        panels.step.show_convention(view.dh)
        if view.stepping and modified:
            panels.step.show_blocks(modified_step_blocks(ident, step, phase), None, step)
        elif view.stepping:
            panels.step.show_blocks(self._step_blocks(ident, step, phase), self._shift, step)
        else:
            panels.step.show_blocks(None, None, step)
        self._drawn = (tuple(q), step, phase, highlight)

    def _step_blocks(self, ident: Identification, step: int, phase: float) -> StepBlocks:
        cached = self._step_cache
        motion = min(int(phase), 4)  # the highlight changes with the motion, not every tick
        if cached is not None and cached[0] is ident and cached[1] == (step, motion):
            return cached[2]
        blocks = step_blocks(ident, step, phase)
        self._step_cache = (ident, (step, motion), blocks)
        return blocks

    def describe_session(self, inputs: Inputs, description: str) -> None:
        """A session was opened on ``inputs``: the Load tab shows its ``description``
        while that source stays loaded (an edit of joint values or conventions keeps it;
        another robot, URDF or recording does not)."""
        text = description.strip()
        self._session_text = (source_key(inputs), text) if text else None

    def _source_markdown(self, computed: Computed) -> str:
        loaded = computed.loaded
        lines = [loaded.label + "."]
        described = self._session_text
        if described is not None and described[0] == source_key(loaded.inputs):
            text = " ".join(escape_markdown(line) for line in described[1].splitlines())
            lines.append(f"**Session:** {text}")
        if loaded.nominal is not None:
            lines.append("Nominal: the robot's DH table.")
        elif computed.model is not None:
            lines.append("Nominal: the URDF's exact model DH (same conventions).")
        lines += [f"- ⚠ {escape_markdown(w)}" for w in loaded.warnings]
        notes = [*self.urdf_model.notes]
        lines += [f"- {escape_markdown(n)}" for n in notes]
        return "\n\n".join(lines)

    # ------------------------------------------------------------------ sessions

    def _load_session(self, request: SessionLoad) -> None:
        try:
            opened = self.files.load(request)
        except InputError as exc:
            self.report_error("Session not loaded", exc)
            return
        with self._state.lock:
            self._state.inputs, self._state.conventions = opened.inputs, opened.conventions
            self._state.view.dh = opened.dh  # the switch as saved (standard if not saved)
            self._state.view.q = None
            self._state.view.playing = False
        self.describe_session(opened.inputs, opened.description)

    def _save_session(
        self, name: str, computed: Computed, convention: DHConvention = "standard"
    ) -> None:
        try:
            path = self.files.save(name, computed, convention)
        except InputError as exc:
            self.report_error("Session not saved", exc)
            return
        self._client.add_notification(  # notification text is plain text (not markdown)
            "Session saved",
            str(path),
            color="green",
            auto_close_seconds=NOTIFY_SECONDS,
        )
        if self._panels is not None:
            self._panels.session.show_sessions(self.session_names())

    def _send_export(
        self, kind: ExportKind, computed: Computed, convention: DHConvention = "standard"
    ) -> None:
        if kind == "lecture" and threading.current_thread().name != LECTURE_THREAD:
            # Recording the construction takes seconds: on a thread of its own, so the
            # tab stays live; the download comes when it is done.
            self._client.add_notification(
                "Recording the lecture file",
                "The step-by-step construction, as one HTML file (a few seconds).",
                color="blue",
                auto_close_seconds=NOTIFY_SECONDS,
            )
            threading.Thread(
                target=self._send_export,
                args=(kind, computed, convention),
                name=LECTURE_THREAD,
                daemon=True,
            ).start()
            return
        try:
            name, data = self.files.export(kind, computed, convention)
        except InputError as exc:
            self.report_error("Not exported", exc)
            return
        self._client.send_file_download(name, data, save_immediately=True)


__all__ = ["SCENE_ROOT", "Computed", "Controller"]

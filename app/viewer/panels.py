"""The GUI of one browser tab: what the user can ask for, and where results are shown.

Callbacks only record the request in :class:`~app.viewer.state.SessionState` (under its
lock) and call ``request_update()``; the controller computes, then calls the
``show_*`` methods, which assign handle values inside :meth:`Panels.syncing` so that
the assignments (which fire callbacks synchronously in viser) are not taken for user
edits. Degrees and millimetres exist here and nowhere else: values typed or shown are
converted to SI at this edge.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
import viser

from dhscope.app import options
from dhscope.app.viewer.state import (
    LAYER_KEYS,
    ConventionChoice,
    ExportKind,
    Inputs,
    SessionLoad,
    SessionState,
    StagedRecordings,
    UploadedBytes,
)
from dhscope.identify.conventions import PRESETS, Conventions, Preset, choices
from dhscope.identify.errors import InputError
from dhscope.identify.export import escape_markdown

log = logging.getLogger(__name__)

NO_ROBOT = "(none)"
"""Robot menu entry for recordings or a URDF without a bundled robot."""

MM_PER_M = 1e3
"""Lengths are typed and shown in millimetres."""

DEFAULT_REVOLUTE_RANGE = math.pi
"""Joint slider half-range (rad) when the robot gives no limits."""

DEFAULT_PRISMATIC_RANGE = 0.2
"""Joint slider half-range (m) of a prismatic joint without limits."""

SLIDER_STEP_DEG = 0.5
"""Joint slider resolution for revolute joints (deg)."""

SLIDER_STEP_MM = 1.0
"""Joint slider resolution for prismatic joints (mm)."""

PHASE_MAX = 4.0
"""The four elementary motions of a DH row (theta, d, a, alpha) span phase 0..4."""

PHASE_STEP = 0.05
"""Motion slider resolution (a twentieth of one elementary motion)."""

MAX_SAMPLES = 20_000
"""Most samples per simulated joint: more than enough for any fit, and 7 joints stay
under ~150k points (software WebGL in headless browsers slows beyond ~100k)."""

LAYER_LABELS: dict[str, str] = {
    "points": "Raw points",
    "fits": "Fitted circles / lines",
    "axes": "Joint axes and centres",
    "normals": "Common normals",
    "frames": "DH frames",
    "stick": "Identified chain",
    "nominal": "Nominal chain",
    "diagnosis": "Strict normals (near-parallel)",
    "urdf": "URDF model",
}
"""Checkbox label per layer key."""

CONVENTION_LABELS: dict[str, str] = {
    "sign_rule": "Sign rule",
    "parallel_origin": "Parallel origin",
    "circle_fit": "Circle fit",
    "direction_rule": "Axis direction",
    "tolerance_mode": "Tolerance mode",
    "intersection": "Intersection",
    "base_frame": "Base frame",
    "prismatic_axis": "Prismatic axis",
    "raw_tolerance": "Raw tolerance",
    "angle_tolerance": "Angle tol. (deg)",
    "distance_tolerance": "Distance tol. (mm)",
    "copy_previous_x": "Copy previous x",
    "orthonormal_frames": "Orthonormal frames",
}
"""Panel label per convention field (unknown fields get their name)."""

CONVENTION_HINTS: dict[str, str] = {
    "sign_rule": "Sign of a common normal x where both signs are valid.",
    "parallel_origin": "Where a parallel pair's common normal sits: it sets that row's d.",
    "circle_fit": "algebraic: the paper's least squares; geometric: orthogonal distances.",
    "direction_rule": "Orientation of revolute axes.",
    "tolerance_mode": "raw: the paper's 1e-3 on dual numbers; metric: an angle and a distance.",
    "intersection": "Origin of intersecting axes that do not quite meet (noise).",
    "base_frame": "Frame 0: the base frame, or computed from axis 1.",
    "raw_tolerance": "Raw mode: tolerance on both dual-number parts.",
    "angle_tolerance": "Metric mode: axes within this angle are parallel.",
    "distance_tolerance": "Metric mode: axes closer than this meet.",
    "copy_previous_x": "Paper: an x aligned with the previous one within tolerance is copied.",
    "prismatic_axis": "Where a prismatic axis line sits: its position is not measurable.",
    "orthonormal_frames": "Frames exactly orthonormal and on their axes (the paper's are not).",
}
"""Hover hint per convention field."""

NUMBER_SCALES: dict[str, tuple[float, float]] = {
    "angle_tolerance": (180.0 / math.pi, 0.01),
    "distance_tolerance": (MM_PER_M, 0.001),
    "raw_tolerance": (1.0, 1e-5),
}
"""Numeric convention fields: (shown per SI unit, input step)."""

EXPORTS: tuple[tuple[ExportKind, str], ...] = (
    ("yaml", "DH table (YAML)"),
    ("csv", "DH table (CSV)"),
    ("markdown", "DH table (Markdown)"),
    ("latex", "DH table (LaTeX)"),
    ("urdf", "Identified robot (URDF)"),
    ("rtb", "Robotics Toolbox DHRobot"),
)
"""Export buttons: kind and label."""

MIME_RECORDINGS = ".csv,.txt,.log,.dat,.yaml,.yml"
"""File types offered by the recordings upload."""

MIME_URDF = ".urdf,.xml"
"""File types offered by the URDF upload."""

MIME_SESSION = ".yaml,.yml"
"""File types offered by the session upload."""


class PanelActions(Protocol):
    """What the panels need from the controller."""

    def request_update(self) -> None:
        """Recompute and redraw whatever the recorded requests need."""

    def report_error(self, title: str, exc: BaseException) -> None:
        """Show a failure to the user (and log it if it is a bug)."""


@dataclass(frozen=True)
class TablesText:
    """Markdown of the Tables tab (already escaped)."""

    dh: str
    """The DH table, highlighted row and warnings included."""
    comparison: str
    """Against the nominal or URDF model (empty: none)."""
    fits: str
    """Per-joint fit quality."""
    relations: str
    """Pair relations."""
    diagnosis: str
    """Parallel-axis diagnostics."""
    warnings: str
    """Warnings and notes."""


@dataclass(frozen=True)
class JointSliderSpec:
    """What the joint sliders must look like (rebuilt only when this changes)."""

    joint_types: str
    """R/P per joint."""
    names: tuple[str, ...]
    """Joint names."""
    limits: tuple[tuple[float, float], ...]
    """(lower, upper) per joint (rad, m)."""


def format_home(home: Sequence[float], joint_types: str) -> str:
    """Joint values as typed: degrees for R, millimetres for P."""
    parts = [
        f"{math.degrees(v):g}" if t == "R" else f"{v * MM_PER_M:g}"
        for v, t in zip(home, joint_types, strict=False)
    ]
    return ", ".join(parts)


def parse_home(text: str, joint_types: str) -> tuple[float, ...]:
    """Typed initial positions (deg for R, mm for P) to SI."""
    home = options.parse_home(text, joint_types, option="initial positions", length="mm")
    return tuple(float(v) for v in home)


def parse_joint_types(text: str) -> str:
    """Typed joint types (``RRPR``)."""
    return options.parse_joint_types(text, option="joint types")


def format_offsets(offsets: dict[int, np.ndarray]) -> str:
    """Tracked offsets as typed: ``3: 100, 0, 0`` (mm), ``;`` between joints."""
    return "; ".join(
        f"{j}: " + ", ".join(f"{v * MM_PER_M:g}" for v in off) for j, off in sorted(offsets.items())
    )


def parse_offsets(text: str) -> tuple[tuple[int, tuple[float, float, float]], ...]:
    """Typed tracked offsets (``3: 100, 0, 0; 4: 0 0 10``, mm) to SI."""
    items = [part for part in text.split(";") if part.strip()]
    offsets = options.parse_tracked_offsets(items, option="tracked offset", length="mm")
    return tuple((j, (float(v[0]), float(v[1]), float(v[2]))) for j, v in offsets.items())


def parse_order(text: str) -> tuple[str, ...]:
    """Typed joint order: file names separated by commas."""
    return tuple(name.strip() for name in text.split(",") if name.strip())


class Panels:
    """Every GUI element of one tab, built on ``client.gui``.

    Args:
        gui: The tab's GUI (``client.gui``).
        state: The tab's state, written by the callbacks.
        actions: The controller.
        robot_names: Bundled robots for the menu.
        session_names: Session files for the menu.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        state: SessionState,
        actions: PanelActions,
        *,
        robot_names: Sequence[str],
        session_names: Sequence[str] = (),
    ) -> None:
        self._gui = gui
        self._state = state
        self._actions = actions
        self._sync = threading.local()
        self._has_nominal = False
        self._shown_joint_types = ""
        self._slider_spec: JointSliderSpec | None = None
        self.joint_sliders: list[viser.GuiSliderHandle[float]] = []
        self.convention_inputs: dict[str, Any] = {}
        self.layer_checkboxes: dict[str, viser.GuiCheckboxHandle] = {}
        self.export_buttons: dict[ExportKind, viser.GuiButtonHandle] = {}

        self.status = gui.add_markdown("**dhscope**: loading...")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Load", viser.Icon.ROBOT):
            self._build_load(robot_names)
        with tabs.add_tab("Conventions", viser.Icon.ADJUSTMENTS):
            self._build_conventions()
        with tabs.add_tab("Tables", viser.Icon.TABLE):
            self._build_tables()
        with tabs.add_tab("Step", viser.Icon.STAIRS):
            self._build_step()
        with tabs.add_tab("View", viser.Icon.EYE):
            self._build_view()
        with tabs.add_tab("Session", viser.Icon.DEVICE_FLOPPY):
            self._build_session(session_names)

    # ------------------------------------------------------------------ plumbing

    @contextlib.contextmanager
    def syncing(self) -> Iterator[None]:
        """Assignments made inside are the program's, not the user's: callbacks skip them."""
        previous = getattr(self._sync, "active", False)
        self._sync.active = True
        try:
            yield
        finally:
            self._sync.active = previous

    def _user(self) -> bool:
        return not getattr(self._sync, "active", False)

    def _wire(self, register: Callable[[Callable[[Any], None]], Any]) -> Callable:
        """Decorator: ``register`` a callback that runs only for user edits, never raises."""

        def decorate(fn: Callable[[Any], None]) -> Callable[[Any], None]:
            def callback(event: Any) -> None:
                if not self._user():
                    return
                try:
                    fn(event)
                except InputError as exc:
                    self._actions.report_error("Not applied", exc)
                    self._actions.request_update()  # redraw the panels from the state
                except Exception as exc:
                    self._actions.report_error("Internal error", exc)
                    return
                self._actions.request_update()

            register(callback)
            return fn

        return decorate

    def _set(self, handle: Any, value: Any) -> None:
        """Assign a handle's value (no callback effect; no message if unchanged)."""
        with self.syncing():
            handle.value = value

    def _edit(self, fn: Callable[[SessionState], None]) -> None:
        with self._state.lock:
            fn(self._state)

    def _edit_inputs(self, **changes: Any) -> None:
        with self._state.lock:
            self._state.inputs = replace(self._state.inputs, **changes)

    # ------------------------------------------------------------------ Load tab

    def _build_load(self, robot_names: Sequence[str]) -> None:
        gui = self._gui
        self.robot = gui.add_dropdown(
            "Robot",
            (NO_ROBOT, *robot_names),
            initial_value=NO_ROBOT,
            hint="A bundled robot: nominal DH, joint types, home, URDF model. "
            "Without recordings, its recording is simulated.",
        )
        self.urdf_upload = gui.add_upload_button(
            "Open URDF", icon=viser.Icon.UPLOAD, mime_type=MIME_URDF
        )
        self.source_info = gui.add_markdown("")

        @self._wire(self.robot.on_update)
        def _(event: Any) -> None:
            name = event.target.value
            with self._state.lock:
                self._state.inputs = self._state.inputs.with_robot(
                    None if name == NO_ROBOT else name
                )

        @self._wire(self.urdf_upload.on_upload)
        def _(event: Any) -> None:
            upload = UploadedBytes(event.target.value.name, event.target.value.content)
            with self._state.lock:
                self._state.inputs = self._state.inputs.with_urdf(upload)

        with gui.add_folder("Recordings"):
            self.recording_upload = gui.add_upload_button(
                "Add recording file",
                icon=viser.Icon.FILE_UPLOAD,
                mime_type=MIME_RECORDINGS,
                hint="One file per joint (j1.csv, j2.csv...), one per click; "
                "they are identified once there is one per joint.",
            )
            self.staged_info = gui.add_markdown("_No files uploaded._")
            self.order = gui.add_text(
                "Joint order", "", hint="Uploaded file names in joint order, comma-separated."
            )
            self.apply_uploads = gui.add_button("Identify uploads", icon=viser.Icon.MATH_FUNCTION)
            self.clear_uploads = gui.add_button("Clear uploads", icon=viser.Icon.TRASH)

        @self._wire(self.recording_upload.on_upload)
        def _(event: Any) -> None:
            upload = UploadedBytes(event.target.value.name, event.target.value.content)
            self._edit(lambda s: s.requests.recording_uploads.append(upload))

        @self._wire(self.order.on_update)
        def _(event: Any) -> None:
            order = parse_order(event.target.value)
            self._edit(lambda s: setattr(s.staged, "order", order))

        @self._wire(self.apply_uploads.on_click)
        def _(_: Any) -> None:
            self._edit(lambda s: setattr(s.requests, "apply_staged", True))

        @self._wire(self.clear_uploads.on_click)
        def _(_: Any) -> None:
            self._edit(lambda s: setattr(s.requests, "clear_staged", True))

        with gui.add_folder("Joints"):
            self.joint_types = gui.add_text("Joint types", "", hint="R or P per joint, e.g. RRPR.")
            self.home = gui.add_text(
                "Initial positions",
                "",
                hint="Joint values while the others moved: deg (R), mm (P), comma-separated.",
            )
            self.units = gui.add_dropdown(
                "File units", ("auto", "m", "mm"), initial_value="auto", hint="Of the files."
            )
            self.offsets = gui.add_text(
                "Tracked offset",
                "",
                hint="Subtracted from a joint's points (mm, base frame): '3: 100, 0, 0; ...'.",
            )

        @self._wire(self.joint_types.on_update)
        def _(event: Any) -> None:
            self._edit_inputs(joint_types=parse_joint_types(event.target.value))

        @self._wire(self.home.on_update)
        def _(event: Any) -> None:
            with self._state.lock:
                types = self._state.inputs.joint_types or self._shown_joint_types
            self._edit_inputs(home=parse_home(event.target.value, types))

        @self._wire(self.units.on_update)
        def _(event: Any) -> None:
            self._edit_inputs(units=event.target.value)

        @self._wire(self.offsets.on_update)
        def _(event: Any) -> None:
            self._edit_inputs(tracked_offsets=parse_offsets(event.target.value))

        with gui.add_folder("Simulation", expand_by_default=False):
            self.sim_samples = gui.add_number(
                "Samples / joint", 200, min=10, max=MAX_SAMPLES, step=1
            )
            self.sim_noise = gui.add_number("Noise (mm)", 0.05, min=0.0, max=10.0, step=0.001)
            self.sim_ranges = gui.add_dropdown(
                "Sweep ranges", ("protocol", "limits"), initial_value="protocol"
            )
            self.sim_seed = gui.add_number("Seed", 0, min=0, max=2**31 - 1, step=1)

        def sim_edit(**changes: Any) -> None:
            with self._state.lock:
                sim = replace(self._state.inputs.simulation, **changes)
                self._state.inputs = replace(self._state.inputs, simulation=sim)

        @self._wire(self.sim_samples.on_update)
        def _(event: Any) -> None:
            sim_edit(samples=int(event.target.value))

        @self._wire(self.sim_noise.on_update)
        def _(event: Any) -> None:
            sim_edit(noise=float(event.target.value) / MM_PER_M)

        @self._wire(self.sim_ranges.on_update)
        def _(event: Any) -> None:
            sim_edit(ranges=event.target.value)

        @self._wire(self.sim_seed.on_update)
        def _(event: Any) -> None:
            sim_edit(seed=int(event.target.value))

    def show_inputs(
        self,
        inputs: Inputs,
        *,
        joint_types: str,
        home: Sequence[float],
        offsets: dict[int, np.ndarray],
        simulated: bool,
        source_markdown: str,
    ) -> None:
        """Show what is loaded (after a load, or to undo a refused edit)."""
        self._shown_joint_types = joint_types
        with self.syncing():
            self.robot.value = inputs.robot if inputs.robot in self.robot.options else NO_ROBOT
            self.joint_types.value = joint_types
            self.home.value = format_home(home, joint_types)
            self.units.value = inputs.units
            self.offsets.value = format_offsets(offsets)
            sim = inputs.simulation
            self.sim_samples.value = sim.samples
            self.sim_noise.value = round(sim.noise * MM_PER_M, 6)
            self.sim_ranges.value = sim.ranges
            self.sim_seed.value = sim.seed
            for handle in (self.sim_samples, self.sim_noise, self.sim_ranges, self.sim_seed):
                handle.disabled = not simulated
            self.units.disabled = simulated
            self.source_info.content = source_markdown

    def show_staged(self, staged: StagedRecordings, *, in_use: bool = False) -> None:
        """List the uploaded files (waiting for the rest, or identified: ``in_use``)."""
        if staged.files:
            names = ", ".join(escape_markdown(f.name) for f in staged.files)
            state = "identified" if in_use else "waiting for one per joint"
            text = f"{len(staged.files)} file(s) uploaded ({state}): {names}"
        else:
            text = "_No files uploaded._"
        with self.syncing():
            self.staged_info.content = text
            self.order.value = ", ".join(staged.order)
            self.apply_uploads.disabled = not staged.files
            self.clear_uploads.disabled = not staged.files

    # ------------------------------------------------------------------ Conventions tab

    def _build_conventions(self) -> None:
        gui = self._gui
        self.preset = gui.add_dropdown(
            "Preset",
            tuple(PRESETS),
            initial_value="recommended",
            hint="paper: the paper's public code (Table II); recommended: for new work.",
        )

        @self._wire(self.preset.on_update)
        def _(event: Any) -> None:
            preset: Preset = event.target.value
            self._edit(lambda s: setattr(s, "conventions", s.conventions.with_preset(preset)))

        defaults = Conventions()
        for f in dataclasses.fields(Conventions):
            if f.name == "preset":
                continue
            label = CONVENTION_LABELS.get(f.name, f.name.replace("_", " "))
            hint = CONVENTION_HINTS.get(f.name)
            value = getattr(defaults, f.name)
            options = choices(f.name)
            if options:
                handle: Any = gui.add_dropdown(label, options, initial_value=value, hint=hint)
            elif isinstance(value, bool):
                handle = gui.add_checkbox(label, value, hint=hint)
            elif isinstance(value, float):
                scale, step = NUMBER_SCALES.get(f.name, (1.0, 1e-4))
                handle = gui.add_number(label, value * scale, min=0.0, step=step, hint=hint)
            else:
                continue
            self.convention_inputs[f.name] = handle
            self._wire(handle.on_update)(self._convention_callback(f.name))
        self.change_info = gui.add_markdown("")

    def _convention_callback(self, name: str) -> Callable[[Any], None]:
        scale = NUMBER_SCALES.get(name, (1.0, 0.0))[0]

        def fn(event: Any) -> None:
            value = event.target.value
            if isinstance(value, float | int) and not isinstance(value, bool):
                if not value > 0:
                    raise InputError(f"must be positive, got {value}", CONVENTION_LABELS[name])
                value = float(value) / scale
            with self._state.lock:
                self._state.conventions = self._state.conventions.with_override(
                    name, value, has_nominal=self._has_nominal
                )

        return fn

    def show_conventions(
        self, choice: ConventionChoice, conv: Conventions, has_nominal: bool
    ) -> None:
        """Show the preset and every resolved convention."""
        self._has_nominal = has_nominal
        with self.syncing():
            self.preset.value = choice.preset
            for name, handle in self.convention_inputs.items():
                value = getattr(conv, name)
                if isinstance(value, float):
                    scale = NUMBER_SCALES.get(name, (1.0, 0.0))[0]
                    value = round(value * scale, 9)
                handle.value = value

    def show_change(self, text: str) -> None:
        """What the last change did (kinematics, table)."""
        with self.syncing():
            self.change_info.content = text

    # ------------------------------------------------------------------ Tables tab

    def _build_tables(self) -> None:
        gui = self._gui
        self.dh_table = gui.add_markdown("")
        with gui.add_folder("Comparison"):
            self.comparison_table = gui.add_markdown("")
        with gui.add_folder("Fit quality", expand_by_default=False):
            self.fits_table = gui.add_markdown("")
        with gui.add_folder("Pair relations"):
            self.relations_table = gui.add_markdown("")
        with gui.add_folder("Parallel-axis diagnostics"):
            self.diagnosis = gui.add_markdown("")
        with gui.add_folder("Warnings and notes", expand_by_default=False):
            self.warnings = gui.add_markdown("")

    def show_tables(self, text: TablesText) -> None:
        """Replace the Tables tab's contents (unchanged ones send nothing)."""
        with self.syncing():
            for handle, content in (
                (self.dh_table, text.dh),
                (self.comparison_table, text.comparison or "_No nominal to compare with._"),
                (self.fits_table, text.fits),
                (self.relations_table, text.relations),
                (self.diagnosis, text.diagnosis),
                (self.warnings, text.warnings),
            ):
                if handle.content != content:
                    handle.content = content

    def show_dh_table(self, dh: str) -> None:
        """Replace the DH table alone (the stepper's highlighted row moved)."""
        if self.dh_table.content != dh:
            self.dh_table.content = dh

    # ------------------------------------------------------------------ Step tab

    def _build_step(self) -> None:
        gui = self._gui
        self.stepping = gui.add_checkbox(
            "Show the construction", False, hint="Build the DH frames one at a time."
        )
        self.prev_step = gui.add_button("Previous", icon=viser.Icon.PLAYER_TRACK_PREV)
        self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
        self.next_step = gui.add_button("Next", icon=viser.Icon.PLAYER_TRACK_NEXT)
        self.step = gui.add_slider("Step", min=0, max=1, step=1, initial_value=0)
        self.phase = gui.add_slider(
            "Motion",
            min=0.0,
            max=PHASE_MAX,
            step=PHASE_STEP,
            initial_value=0.0,
            marks=((0.0, "θ"), (1.0, "d"), (2.0, "a"), (3.0, "α"), (4.0, "✓")),
            hint="Frame i-1 onto frame i: rotate theta about z, slide d along z, "
            "slide a along x, twist alpha about x.",
        )
        self.step_text = gui.add_markdown("")

        @self._wire(self.stepping.on_update)
        def _(event: Any) -> None:
            on = bool(event.target.value)
            self._edit(lambda s: setattr(s.view, "stepping", on))

        def move(delta: int) -> Callable[[Any], None]:
            def fn(_: Any) -> None:
                with self._state.lock:
                    view = self._state.view
                    view.stepping, view.playing = True, False
                    view.step = max(0, min(int(self.step.max), view.step + delta))
                    view.phase = 0.0  # at frame i-1: Play or the Motion slider moves it

            return fn

        self._wire(self.prev_step.on_click)(move(-1))
        self._wire(self.next_step.on_click)(move(+1))

        @self._wire(self.play.on_click)
        def _(_: Any) -> None:
            with self._state.lock:
                view = self._state.view
                view.stepping, view.playing = True, not view.playing
                if view.playing and view.phase >= PHASE_MAX and view.step >= int(self.step.max):
                    view.step, view.phase = 0, 0.0

        @self._wire(self.step.on_update)
        def _(event: Any) -> None:
            with self._state.lock:
                view = self._state.view
                view.stepping, view.playing = True, False
                view.step, view.phase = int(event.target.value), 0.0

        @self._wire(self.phase.on_update)
        def _(event: Any) -> None:
            with self._state.lock:
                view = self._state.view
                view.stepping, view.playing = True, False
                view.phase = float(event.target.value)

    def show_step(
        self, *, count: int, step: int, phase: float, stepping: bool, playing: bool, text: str
    ) -> None:
        """Show the stepper's position and explanation."""
        with self.syncing():
            self.stepping.value = stepping
            self.step.max = max(count - 1, 1)
            self.step.disabled = count <= 1
            self.step.value = step
            self.phase.value = round(phase / PHASE_STEP) * PHASE_STEP
            label = "Pause" if playing else "Play"
            if self.play.label != label:
                self.play.label = label
                self.play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY
            if self.step_text.content != text:
                self.step_text.content = text

    # ------------------------------------------------------------------ View tab

    def _build_view(self) -> None:
        gui = self._gui
        with gui.add_folder("Layers"):
            for key in LAYER_KEYS:
                box = gui.add_checkbox(LAYER_LABELS.get(key, key), True)
                self.layer_checkboxes[key] = box
                self._wire(box.on_update)(self._layer_callback(key))
            self.beside = gui.add_checkbox(
                "Nominal beside",
                False,
                hint="Draw the nominal chain and the URDF model beside the identified "
                "chain instead of over it.",
            )

        @self._wire(self.beside.on_update)
        def _(event: Any) -> None:
            on = bool(event.target.value)
            self._edit(lambda s: setattr(s.view, "beside", on))

        self.joint_folder = gui.add_folder("Joint values")
        with self.joint_folder:
            self.recording_pose = gui.add_button(
                "Recording pose", icon=viser.Icon.HOME, hint="Back to the initial positions."
            )

        @self._wire(self.recording_pose.on_click)
        def _(_: Any) -> None:
            self._edit(lambda s: setattr(s.view, "q", None))

    def _layer_callback(self, key: str) -> Callable[[Any], None]:
        def fn(event: Any) -> None:
            on = bool(event.target.value)
            self._edit(lambda s: s.view.layers.__setitem__(key, on))

        return fn

    def show_layers(
        self, layers: dict[str, bool], available: Sequence[str], *, beside: bool = False
    ) -> None:
        """Layer checkboxes: values, and hidden when the layer has nothing to draw."""
        with self.syncing():
            self.beside.value = beside
            for key, box in self.layer_checkboxes.items():
                box.value = layers.get(key, True)
                box.visible = key in available

    def set_joints(self, spec: JointSliderSpec, q: Sequence[float]) -> None:
        """Joint sliders: rebuilt when the joints change, else only their values set."""
        if spec != self._slider_spec:
            for slider in self.joint_sliders:
                slider.remove()
            self.joint_sliders = []
            with self.joint_folder:
                for j, (jt, name, (lo, hi)) in enumerate(
                    zip(spec.joint_types, spec.names, spec.limits, strict=True), start=1
                ):
                    revolute = jt == "R"
                    scale = 180.0 / math.pi if revolute else MM_PER_M
                    step = SLIDER_STEP_DEG if revolute else SLIDER_STEP_MM
                    unit = "deg" if revolute else "mm"
                    label = f"q{j} ({unit})"
                    slider = self._gui.add_slider(
                        label,
                        min=round(lo * scale, 3),
                        max=round(hi * scale, 3),
                        step=step,
                        initial_value=float(np.clip(q[j - 1] * scale, lo * scale, hi * scale)),
                        hint=escape_markdown(name),
                    )
                    self._wire(slider.on_update)(self._joint_callback())
                    self.joint_sliders.append(slider)
            self._slider_spec = spec
        with self.syncing():
            for slider, value, jt in zip(self.joint_sliders, q, spec.joint_types, strict=True):
                scale = 180.0 / math.pi if jt == "R" else MM_PER_M
                slider.value = round(float(value) * scale, 6)

    def _joint_callback(self) -> Callable[[Any], None]:
        def fn(_: Any) -> None:
            spec = self._slider_spec
            if spec is None:
                return
            sliders = list(self.joint_sliders)
            if len(sliders) != len(spec.joint_types):
                return  # the sliders are being rebuilt for another chain
            # A typed value is not clamped by viser: keep it inside the joint's limits.
            q = tuple(
                float(np.clip(math.radians(s.value) if jt == "R" else s.value / MM_PER_M, lo, hi))
                for s, jt, (lo, hi) in zip(sliders, spec.joint_types, spec.limits, strict=True)
            )
            self._edit(lambda s: setattr(s.view, "q", q))

        return fn

    # ------------------------------------------------------------------ Session tab

    def _build_session(self, session_names: Sequence[str]) -> None:
        gui = self._gui
        with gui.add_folder("Session"):
            self.session_name = gui.add_text(
                "Name", "my-session", hint="Saved as sessions/<name>.yaml on the server."
            )
            self.save_session = gui.add_button("Save session", icon=viser.Icon.DEVICE_FLOPPY)
            self.session_choice = gui.add_dropdown(
                "Saved sessions", tuple(session_names) or ("",), initial_value=None
            )
            self.load_session = gui.add_button("Load session", icon=viser.Icon.FOLDER_OPEN)
            self.session_upload = gui.add_upload_button(
                "Open session file", icon=viser.Icon.UPLOAD, mime_type=MIME_SESSION
            )
        with gui.add_folder("Export"):
            for kind, label in EXPORTS:
                button = gui.add_button(label, icon=viser.Icon.DOWNLOAD)
                self.export_buttons[kind] = button
                self._wire(button.on_click)(self._export_callback(kind))
            self.export_buttons["session"] = gui.add_button(
                "Session (YAML)", icon=viser.Icon.DOWNLOAD
            )
            self._wire(self.export_buttons["session"].on_click)(self._export_callback("session"))

        @self._wire(self.save_session.on_click)
        def _(_: Any) -> None:
            name = self.session_name.value
            self._edit(lambda s: setattr(s.requests, "save", name))

        @self._wire(self.load_session.on_click)
        def _(_: Any) -> None:
            name = self.session_choice.value
            if not name:
                raise InputError("no saved session chosen", "session")
            self._edit(lambda s: setattr(s.requests, "load", SessionLoad(name=name)))

        @self._wire(self.session_upload.on_upload)
        def _(event: Any) -> None:
            upload = UploadedBytes(event.target.value.name, event.target.value.content)
            self._edit(lambda s: setattr(s.requests, "load", SessionLoad(upload=upload)))

    def _export_callback(self, kind: ExportKind) -> Callable[[Any], None]:
        def fn(_: Any) -> None:
            self._edit(lambda s: s.requests.exports.append(kind))

        return fn

    def show_sessions(self, names: Sequence[str]) -> None:
        """The saved sessions menu."""
        options = tuple(names) or ("",)
        with self.syncing():
            if tuple(self.session_choice.options) != options:
                current = self.session_choice.value
                self.session_choice.options = options
                if current in options:
                    self.session_choice.value = current

    # ------------------------------------------------------------------ status

    def show_status(self, text: str) -> None:
        """The line above the tabs: what is loaded, how it was identified."""
        with self.syncing():
            if self.status.content != text:
                self.status.content = text


__all__ = [
    "EXPORTS",
    "NO_ROBOT",
    "JointSliderSpec",
    "PanelActions",
    "Panels",
    "TablesText",
    "format_home",
    "format_offsets",
    "parse_home",
    "parse_joint_types",
    "parse_offsets",
    "parse_order",
]

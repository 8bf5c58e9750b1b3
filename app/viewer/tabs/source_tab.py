"""The Load tab: which robot, URDF and recordings are identified, and their joint data.

Owns the robot menu, the URDF and recording uploads, the staged-files list, the
joint fields (types, initial positions, units, tracked offsets) and the simulation
settings. Values are typed in degrees and millimetres and stored in SI.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import viser

from dhscope.app.viewer.staging import (
    TAKE_LATER,
    UNKNOWN,
    StagedJoints,
    robots_for,
    staged_joints,
    staged_joints_markdown,
    staged_question,
    staged_waiting,
    types_typed_for_staged,
)
from dhscope.app.viewer.state import Inputs, SessionState, StagedRecordings
from dhscope.app.viewer.tabs.base import Wiring, set_content
from dhscope.app.viewer.typed import (
    MM_PER_M,
    format_home,
    format_number,
    format_offsets,
    parse_home,
    parse_joint_types,
    parse_nonnegative,
    parse_offsets,
    parse_order,
)
from dhscope.app.viewer.viser_private import gui_uuid
from dhscope.identify.errors import InputError

NO_ROBOT = "(none)"
"""Robot menu entry for recordings or a URDF without a bundled robot."""

MAX_SAMPLES = 20_000
"""Most samples per simulated joint: more than enough for any fit, and 7 joints stay
under ~150k points (software WebGL in headless browsers slows beyond ~100k)."""

MAX_NOISE_MM = 10.0
"""Largest simulated noise (mm): beyond it no fit of an arm's joint is meaningful."""


def _as_float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


MIME_RECORDINGS = (
    ".csv,.txt,.log,.dat,.tsv,.trc,.c3d,.parquet,.feather,.npy,.yaml,.yml,.bag,.mcap,.db3,.zip"
)
"""File types offered by the recordings upload: point files, tracker exports, ROS bags
(a zip holds several recordings, or a ROS 2 bag folder)."""

MIME_URDF = ".urdf,.xml"
"""File types offered by the URDF upload."""


class SourceTab:
    """The Load tab's handles.

    Args:
        gui: The tab's GUI (``client.gui``), inside the tab's context.
        wiring: State, controller and syncing flag.
        robot_names: Bundled robots for the menu.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring, robot_names: Sequence[str]) -> None:
        self._gui = gui
        self._w = wiring
        self._shown_joint_types = ""
        self._shown_inputs: Inputs | None = None
        w = wiring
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

        @w.wire(self.robot.on_update)
        def _(event: Any) -> None:
            name = event.target.value
            with w.state.lock:
                w.state.inputs = w.state.inputs.with_robot(None if name == NO_ROBOT else name)

        @w.wire(self.urdf_upload.on_upload)
        def _(event: Any) -> None:
            upload = w.uploaded(event.target)
            with w.state.lock:
                w.state.inputs = w.state.inputs.with_urdf(upload)

        with gui.add_folder("Recordings"):
            self.recording_upload = gui.add_upload_button(
                "Add recordings (file or .zip)",
                icon=viser.Icon.FILE_UPLOAD,
                mime_type=MIME_RECORDINGS,
                hint="One file per joint (j1.csv, j2.csv...): one per click, they add up; "
                "or one take (a tracker export, a ROS bag) and its joint log; "
                "or a zip of them all (it replaces the files uploaded before).",
            )
            self.staged_info = gui.add_markdown("_No files uploaded._")
            self.identify_as = gui.add_dropdown(
                "Identify as",
                (NO_ROBOT,),
                initial_value=NO_ROBOT,
                disabled=True,
                hint="A bundled robot with as many joints as files (any robot for one "
                "take): its joint types, initial positions and nominal go with them. "
                "(none): joint types R per file, or typed for a take; initial positions "
                "to type.",
            )
            self.order = gui.add_text(
                "Joint order", "", hint="Uploaded file names in joint order, comma-separated."
            )
            self.marker = gui.add_text(
                "Marker",
                "",
                hint="Tracker files: the marker or rigid body (when several move); "
                "a ROS bag's /tf: the child frame. Empty: the one that moves.",
            )
            self.topic = gui.add_text(
                "Bag topic",
                "",
                hint="A ROS bag's pose topic (PoseStamped, TransformStamped, Odometry, /tf). "
                "Empty: the bag's only one.",
            )
            self.apply_uploads = gui.add_button(
                "Identify uploads", icon=viser.Icon.MATH_FUNCTION, disabled=True
            )
            self.clear_uploads = gui.add_button(
                "Clear uploads", icon=viser.Icon.TRASH, disabled=True
            )

        @w.wire(self.recording_upload.on_upload)
        def _(event: Any) -> None:
            upload = w.uploaded(event.target)
            w.edit(lambda s: s.requests.recording_uploads.append(upload))

        @w.wire(self.identify_as.on_update)
        def _(event: Any) -> None:
            name = event.target.value

            def pick(s: SessionState) -> None:
                s.staged.identify_as = None if name == NO_ROBOT else name
                s.staged.picked = True

            w.edit(pick)

        @w.wire(self.order.on_update)
        def _(event: Any) -> None:
            order = parse_order(event.target.value)
            w.edit(lambda s: setattr(s.staged, "order", order))

        def typed_name(field: str) -> Any:
            def edit(event: Any) -> None:
                value = event.target.value.strip() or None
                with w.state.lock:
                    if staged_waiting(w.state):  # for the staged files, once identified
                        setattr(w.state.staged, field, value)
                        return
                w.edit_inputs(**{field: value})

            return edit

        w.wire(self.marker.on_update)(typed_name("marker"))
        w.wire(self.topic.on_update)(typed_name("topic"))

        @w.wire(self.apply_uploads.on_click)
        def _(_: Any) -> None:
            w.edit(lambda s: setattr(s.requests, "apply_staged", True))

        @w.wire(self.clear_uploads.on_click)
        def _(_: Any) -> None:
            w.edit(lambda s: setattr(s.requests, "clear_staged", True))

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

        self.refused_note = gui.add_markdown("")
        """Typed values not applied, and why (the fields keep what was typed)."""

        @w.wire(self.joint_types.on_update)
        def _(event: Any) -> None:
            types = parse_joint_types(event.target.value)
            with w.state.lock:
                if types_typed_for_staged(w.state):  # a take staged as none: its joints
                    w.state.staged.joint_types = types
                    return
            w.edit_inputs(joint_types=types)

        @w.wire(self.home.on_update)
        def _(event: Any) -> None:
            with w.state.lock:
                types = w.state.inputs.joint_types or self._shown_joint_types
            w.edit_inputs(home=parse_home(event.target.value, types))

        @w.wire(self.units.on_update)
        def _(event: Any) -> None:
            w.edit_inputs(units=event.target.value)

        @w.wire(self.offsets.on_update)
        def _(event: Any) -> None:
            w.edit_inputs(tracked_offsets=parse_offsets(event.target.value))

        with gui.add_folder("Simulation", expand_by_default=False):
            self.sim_samples = gui.add_number(
                "Samples / joint", 200, min=10, max=MAX_SAMPLES, step=1
            )
            self.sim_noise = gui.add_text(
                "Noise (mm)", "0.05", hint="Standard deviation of the simulated tracker noise."
            )
            self.sim_ranges = gui.add_dropdown(
                "Sweep ranges", ("protocol", "limits"), initial_value="protocol"
            )
            self.sim_seed = gui.add_number("Seed", 0, min=0, max=2**31 - 1, step=1)

        def sim_edit(**changes: Any) -> None:
            with w.state.lock:
                sim = replace(w.state.inputs.simulation, **changes)
                w.state.inputs = replace(w.state.inputs, simulation=sim)

        @w.wire(self.sim_samples.on_update)
        def _(event: Any) -> None:
            sim_edit(samples=int(event.target.value))

        @w.wire(self.sim_noise.on_update)
        def _(event: Any) -> None:
            noise = parse_nonnegative(event.target.value, "noise (mm)")
            if noise > MAX_NOISE_MM:
                raise InputError(
                    f"at most {MAX_NOISE_MM:g} mm, got {event.target.value.strip()!r}",
                    "noise (mm)",
                )
            sim_edit(noise=noise / MM_PER_M)

        @w.wire(self.sim_ranges.on_update)
        def _(event: Any) -> None:
            sim_edit(ranges=event.target.value)

        @w.wire(self.sim_seed.on_update)
        def _(event: Any) -> None:
            sim_edit(seed=int(event.target.value))

    def show_inputs(
        self,
        inputs: Inputs,
        *,
        joint_types: str,
        home: Sequence[float] | np.ndarray,
        offsets: dict[int, np.ndarray],
        simulated: bool,
        source_markdown: str,
    ) -> None:
        """Show what is loaded (after a load, or to undo a refused edit)."""
        self._shown_joint_types = joint_types
        if inputs is not self._shown_inputs:  # another source: show its values
            self._w.forget_refused(self._typed_fields())
            self._shown_inputs = inputs
        w = self._w
        w.set(self.robot, inputs.robot if inputs.robot in self.robot.options else NO_ROBOT)
        w.set(self.joint_types, joint_types)
        w.set(self.home, format_home(home, joint_types))
        w.set(self.offsets, format_offsets(offsets))
        with self._w.syncing():
            self.units.value = inputs.units  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            sim = inputs.simulation
            self.sim_samples.value = sim.samples  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            if not math.isclose(
                _as_float(self.sim_noise.value), sim.noise * MM_PER_M, rel_tol=1e-9
            ):
                self.sim_noise.value = format_number(sim.noise * MM_PER_M)  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            self.sim_ranges.value = sim.ranges  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            self.sim_seed.value = sim.seed  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            for handle in (self.sim_samples, self.sim_noise, self.sim_ranges, self.sim_seed):
                handle.disabled = not simulated
            self.units.disabled = simulated
            set_content(self.source_info, source_markdown)

    def _typed_fields(self) -> tuple[Any, ...]:
        return (self.joint_types, self.home, self.offsets, self.order, self.sim_noise)

    def show_refused(self) -> None:
        """Say which typed values are not applied (next to the fields)."""
        labels = {
            gui_uuid(self.joint_types): "Joint types",
            gui_uuid(self.home): "Initial positions",
            gui_uuid(self.offsets): "Tracked offset",
            gui_uuid(self.order): "Joint order",
            gui_uuid(self.sim_noise): "Noise (mm)",
        }
        with self._w.syncing():
            set_content(self.refused_note, self._w.refused_markdown(labels))

    def show_staged(self, staged: StagedRecordings, *, in_use: bool = False) -> None:
        """What was uploaded and what the files could be identified as (``in_use``:
        they are the recordings identified now)."""
        n = len(staged.files)
        text = staged_question(staged)
        if in_use:
            what = staged.identify_as or f"none ({self._shown_joint_types})"
            text = text.split(" Identify as ")[0] + f" **Identified** as {what}."
        joints = None if in_use else staged_joints(staged)
        if joints is not None:
            text += "\n\n" + staged_joints_markdown(joints)
        if staged.ignored:
            text += "\n\nSkipped (not recordings): " + ", ".join(
                f"`{name[:60]}`" for name in staged.ignored
            )
        self._show_staged_joints(joints)
        # Marker and topic: the staged files' until identified, then the loaded source's.
        loaded = self._shown_inputs
        waiting = bool(staged.files) and not in_use
        marker = staged.marker if waiting else (loaded.marker if loaded else None)
        topic = staged.topic if waiting else (loaded.topic if loaded else None)
        self._w.set(self.marker, marker or "")
        self._w.set(self.topic, topic or "")
        options = (*robots_for(staged.files), NO_ROBOT) if n else (NO_ROBOT,)
        with self._w.syncing():
            set_content(self.staged_info, text)
            if tuple(self.identify_as.options) != options:
                self.identify_as.options = options
            self.identify_as.value = staged.identify_as or NO_ROBOT  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            self.identify_as.disabled = not staged.files
            self.order.value = ", ".join(staged.order)  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            label = f"Identify {n} file{'s' if n != 1 else ''}" if n else "Identify uploads"
            if self.apply_uploads.label != label:
                self.apply_uploads.label = label
            self.apply_uploads.disabled = not staged.files
            self.clear_uploads.disabled = not staged.files

    def _show_staged_joints(self, joints: StagedJoints | None) -> None:
        """Files waiting to be identified (``joints``): the Joints fields show what they
        will be identified as, the unknown as :data:`UNKNOWN`, and are disabled (the
        identification takes the files' or the robot's values; type yours after it);
        File units is theirs to set. None: the fields are the loaded source's
        (:meth:`show_inputs`), and editable."""
        waiting = joints is not None
        # A take staged as none: nothing says how many joints it holds, so its joint
        # types are typed here (and split the take); the other fields wait.
        typing = joints is not None and (
            joints.pending == TAKE_LATER or joints.types_from == "typed"
        )
        if joints is not None:
            types = joints.joint_types
            known = joints.count is not None
            home = UNKNOWN if joints.home is None or not types else format_home(joints.home, types)
            offsets = format_offsets(joints.offsets) if known else UNKNOWN
            self._w.set(self.joint_types, types or ("" if typing else UNKNOWN))
            self._w.set(self.home, home)
            self._w.set(self.offsets, offsets)
        with self._w.syncing():
            for handle in (self.joint_types, self.home, self.offsets):
                locked = waiting and not (typing and handle is self.joint_types)
                if handle.disabled != locked:
                    handle.disabled = locked
            if waiting and self.units.disabled:
                self.units.disabled = False  # the staged files' unit (a simulation has none)

    def show_empty(self, inputs: Inputs) -> None:
        """Nothing loaded ("(none)" and no files): say what to do."""
        self._shown_joint_types = inputs.joint_types or ""
        with self._w.syncing():
            self.robot.value = NO_ROBOT  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            self.joint_types.value = inputs.joint_types or ""  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            self.home.value = ""  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            self.offsets.value = ""  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none
            set_content(
                self.source_info,
                "**Nothing loaded.** Upload recordings below (one file per joint, one per "
                "click, or a zip of them), open a URDF, or pick a robot.",
            )


__all__ = ["MAX_SAMPLES", "NO_ROBOT", "SourceTab"]

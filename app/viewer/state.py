"""Per-tab state of the viewer: what the user asked for, nothing computed.

GUI callbacks (on viser's 32-thread pool) write here under :attr:`SessionState.lock`
and then call ``Controller.request_update()``; the controller is the only reader
that acts on it. Everything is SI (m, rad); degrees and millimetres exist only
in :mod:`app.viewer.panels`.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

from dhscope.app.sessions import EmbeddedRecording, SimulationSettings
from dhscope.app.viewer.layers import LAYER_NAMES, LayerName, preset_layers
from dhscope.identify.geometry.conventions import (
    Conventions,
    DHConvention,
    Preset,
    resolve_conventions,
)
from dhscope.identify.io.readers import UnitsOption

ExportKind = Literal["yaml", "csv", "markdown", "latex", "urdf", "rtb", "session", "lecture"]
"""Files the Export panel offers for download."""

LayerKey = LayerName | Literal["urdf", "diagnosis"]
"""Scene layers with a visibility toggle: :class:`SceneLayers`'s, ``urdf`` (the robot's
URDF model, :mod:`app.viewer.urdf_model`) and ``diagnosis`` (strict common normals of
near-parallel pairs, :mod:`app.viewer.diagnosis_layer`)."""

LAYER_KEYS: tuple[LayerKey, ...] = (*LAYER_NAMES, "diagnosis", "urdf")
"""Every layer, in panel order."""

DEMO_ROBOT = "ur3"
"""The robot of ``dhscope serve`` without a source: its parallel axes 2-3-4 show the
parallel-axis ambiguity of d at once."""


@dataclass(frozen=True)
class UploadedBytes:
    """A file the browser sent (name untrusted: escape it before showing it)."""

    name: str
    """File name as the browser gave it."""
    content: bytes
    """The file's bytes."""
    transfer: str = field(default="", compare=False)
    """viser's transfer id of the upload ("" when not known): the upload's notification
    (:mod:`app.viewer.upload_notices`) is updated with what became of the file."""


@dataclass(frozen=True)
class Inputs:
    """What is identified: a robot and/or URDF, recordings, joint data. Frozen: a change
    is a new object, so the controller can tell by identity whether to reload."""

    robot: str | None = DEMO_ROBOT
    """Bundled robot: nominal DH, joint types, home, tracked offsets, URDF model."""
    urdf_path: Path | None = None
    """URDF given on the command line (model DH, simulated recording, 3D model)."""
    urdf_upload: UploadedBytes | None = None
    """URDF uploaded in the browser (wins over ``urdf_path``)."""
    recording_paths: tuple[Path, ...] = ()
    """Recording folder, ``recording.yaml`` or files given on the command line."""
    uploads: tuple[UploadedBytes, ...] = ()
    """Uploaded recording files, in joint order (win over ``recording_paths``)."""
    embedded: tuple[EmbeddedRecording, ...] = ()
    """Recordings embedded in a loaded session (points in metres)."""
    nominal_robot: str | None = None
    """Bundled robot whose DH table is the nominal, when not ``robot`` (sessions)."""
    nominal_file: Path | None = None
    """Nominal DH YAML file (sessions)."""
    joint_types: str | None = None
    """R/P per joint; None: from the recording, robot or URDF."""
    home: tuple[float, ...] | None = None
    """Joint values during the recording (rad, m); None: from the source."""
    units: UnitsOption = "auto"
    """Length unit of recording files."""
    tracked_offsets: tuple[tuple[int, tuple[float, float, float]], ...] | None = None
    """(joint, offset in m, base frame) subtracted from that joint's points; None: the
    robot's own offsets, when its measured recordings are used."""
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    """Settings of simulated recordings."""
    marker: str | None = None
    """The marker or rigid body of uploaded tracker files, or a bag's /tf child frame
    (the CLI's ``--marker``); None: the one that moves."""
    topic: str | None = None
    """An uploaded ROS bag's pose topic (the CLI's ``--topic``); None: its only one."""
    take_spans: tuple[tuple[float, float], ...] | None = None
    """Per joint (t_start, t_end) in s of a continuous take's sweeps, as edited on the
    Take tab's timeline; None: the take is split by its motion."""
    take_order: tuple[int, ...] | None = None
    """A continuous take's joint of each sweep, in time order (the Take tab's field);
    None: from the recording.yaml, else sweep k is joint k."""
    accept_unsigned_axes: bool = False
    """Keep the guessed sign of axes nothing settles (out-and-back sweeps without a
    nominal); the identification then warns."""

    @property
    def has_recordings(self) -> bool:
        """Measured recordings are given (else the robot or URDF is simulated)."""
        return bool(self.uploads or self.embedded or self.recording_paths)

    @property
    def is_empty(self) -> bool:
        """Nothing to identify: no robot, URDF nor recordings ("(none)" picked)."""
        return not (self.robot or self.has_urdf or self.has_recordings)

    @property
    def has_urdf(self) -> bool:
        """A URDF is given (path or upload)."""
        return self.urdf_upload is not None or self.urdf_path is not None

    def with_robot(self, robot: str | None) -> Inputs:
        """A bundled robot picked: its joint data replaces the typed ones; recordings stay."""
        return replace(
            self,
            robot=robot,
            urdf_path=None,
            urdf_upload=None,
            nominal_robot=None,
            nominal_file=None,
            joint_types=None,
            home=None,
            tracked_offsets=None,
            take_spans=None,
        )

    def with_urdf(self, upload: UploadedBytes) -> Inputs:
        """A URDF uploaded: it becomes the model; recordings and the robot are dropped."""
        return replace(
            self,
            robot=None,
            urdf_path=None,
            urdf_upload=upload,
            recording_paths=(),
            uploads=(),
            embedded=(),
            nominal_robot=None,
            nominal_file=None,
            joint_types=None,
            home=None,
            tracked_offsets=None,
            marker=None,
            topic=None,
            take_spans=None,
            take_order=None,
        )


@dataclass(frozen=True)
class ConventionChoice:
    """A preset and the fields the user set differently from it (SI values)."""

    preset: Preset = "recommended"
    """Base preset."""
    overrides: tuple[tuple[str, object], ...] = ()
    """(field, value) the user chose, in the order chosen."""

    def resolve(self, *, has_nominal: bool) -> Conventions:
        """The conventions, by the one definition (:func:`resolve_conventions`).

        Raises:
            ValueError: an override outside its allowed values.
        """
        return resolve_conventions(self.preset, has_nominal=has_nominal, **dict(self.overrides))

    def with_preset(self, preset: Preset) -> ConventionChoice:
        """A new preset: the overrides are dropped (the menus show the preset's values)."""
        return ConventionChoice(preset=preset)

    def with_override(self, name: str, value: object, *, has_nominal: bool) -> ConventionChoice:
        """``name`` set to ``value``; an override equal to the preset's value is dropped."""
        rest = tuple((k, v) for k, v in self.overrides if k != name)
        base = resolve_conventions(self.preset, has_nominal=has_nominal)
        if getattr(base, name) == value:
            return replace(self, overrides=rest)
        return replace(self, overrides=(*rest, (name, value)))


@dataclass
class ViewState:
    """What is shown, and how (no recomputation needed when only this changes)."""

    layers: dict[str, bool] = field(default_factory=preset_layers)
    """Visibility per layer key (first view: the ``Inspect`` preset, strict normals off)."""
    q: tuple[float, ...] | None = None
    """Joint values of the drawn chains (rad, m); None: the recording pose (home)."""
    beside: bool = False
    """The nominal chain and the URDF model are drawn beside the identified chain
    (else over it)."""
    stepping: bool = False
    """The step-by-step construction is shown."""
    step: int = 0
    """Step of the construction (one per frame)."""
    phase: float = 0.0
    """Progress of the four elementary motions of the step, in [0, 4]."""
    playing: bool = False
    """The stepper plays on its own."""
    speed: float = 1.0
    """Play speed (1: each elementary motion takes 1.2 s)."""
    text_scale: float = 1.0
    """Size of the step's text and the scene's labels, times the default (Step tab)."""
    normal_step: int | None = None
    """The step whose parallel pair's normal was moved ("where the normal sits")."""
    normal_offset: float = 0.0
    """How far that normal was moved along the axes (m)."""
    dh: DHConvention = "standard"
    """How the DH table is written (the Standard / Modified switch of the Tables and
    Step tabs): the table, the nominal comparison, the downloads and the stepper's
    frames follow it. The identification is the same either way."""
    side_by_side: bool = False
    """The standard and the modified frames are drawn together (:mod:`app.viewer.forms_layer`;
    not while stepping: the construction draws its own frames)."""
    cone_factor: float | None = None
    """Exaggeration of the axis uncertainty cones (half-angle = 2 sigma x this); None:
    adaptive (:func:`app.viewer.uncertainty_layer.cone_factor`)."""


@dataclass
class StagedRecordings:
    """Recording files uploaded one by one, not yet identified."""

    files: list[UploadedBytes] = field(default_factory=list)
    """Accepted files (each parsed alone), in upload order."""
    order: tuple[str, ...] = ()
    """File names in joint order (from the names; the user may edit it)."""
    identify_as: str | None = None
    """Bundled robot whose protocol (joint types, initial positions, nominal) goes with
    the files once identified; None: none (joint types from the files, all R)."""
    ignored: tuple[str, ...] = ()
    """Members of the last zip that are not recordings (listed, not staged)."""
    picked: bool = False
    """The user chose ``identify_as`` (a robot or none): it stays while it fits the
    files, and the loaded robot is no longer offered in its place."""
    joint_types: str | None = None
    """R/P per joint typed for a staged take identified as none (no robot says how many
    joints it is split into); None: not typed."""
    marker: str | None = None
    """Marker (or /tf child frame) typed for the staged files before they are identified."""
    topic: str | None = None
    """Pose topic typed for a staged ROS bag before it is identified."""


@dataclass
class SessionLoad:
    """A session to load: a file of the sessions folder, or an upload."""

    name: str = ""
    """File in the sessions folder."""
    upload: UploadedBytes | None = None
    """Uploaded session file."""


@dataclass
class Requests:
    """One-shot actions the user asked for, taken by the controller in order."""

    recording_uploads: list[UploadedBytes] = field(default_factory=list)
    """Recording files to check and stage."""
    apply_staged: bool = False
    """Identify the staged recordings now, as ``staged.identify_as``."""
    clear_staged: bool = False
    """Forget the staged recordings."""
    exports: list[ExportKind] = field(default_factory=list)
    """Files to send for download."""
    save: str | None = None
    """Save the session under this name (in the sessions folder)."""
    load: SessionLoad | None = None
    """Load this session."""
    fit_view: bool = False
    """Frame the whole robot (the Fit view button)."""


@dataclass
class SessionState:
    """Everything one browser tab asked for. Read and write under :attr:`lock`."""

    inputs: Inputs = field(default_factory=Inputs)
    """What to identify."""
    conventions: ConventionChoice = field(default_factory=ConventionChoice)
    """Which conventions."""
    view: ViewState = field(default_factory=ViewState)
    """What to show."""
    staged: StagedRecordings = field(default_factory=StagedRecordings)
    """Recording uploads waiting to be identified."""
    requests: Requests = field(default_factory=Requests)
    """Pending one-shot actions."""
    lock: threading.RLock = field(default_factory=threading.RLock, repr=False, compare=False)
    """Guards every field: callbacks run concurrently on viser's thread pool."""

    def take_requests(self) -> Requests:
        """The pending actions, leaving none (call under :attr:`lock`)."""
        taken, self.requests = self.requests, Requests()
        return taken


__all__ = [
    "DEMO_ROBOT",
    "LAYER_KEYS",
    "ConventionChoice",
    "ExportKind",
    "Inputs",
    "LayerKey",
    "Requests",
    "SessionLoad",
    "SessionState",
    "StagedRecordings",
    "UploadedBytes",
    "ViewState",
]

"""dhscope's identification library: standard DH parameters from joint recordings.

Pure numpy/scipy; the viewer (``app``) builds on it, never the reverse.

Modules, in the order the data flows:
  recording / readers   files and uploads to points per joint (metres)
  fits                  points to joint axes (circle or line fits, paper II)
  lines                 Plücker lines, dual-number classification of axis pairs
  conventions           every free choice, defined once (presets paper, recommended)
  frames                axes to DH frames, with the alternatives not taken
  dh                    frames to the DH table (eq. 28-31), home compensation
  kinematics            forward kinematics of a DH table
  pipeline              all of the above, end to end, plus warnings and nominal comparison
  robots / urdf / simulate / export   bundled robots, URDF chains, simulated recordings, formats
  paths                 files named inside a folder must stay inside it (symlinks resolved)
  modified / hayati / poe / forms     the same frames written as Craig's modified DH,
                        Hayati's rows (near-parallel pairs) and the product of exponentials
"""

from dhscope.identify.conventions import (
    PAPER,
    PRESETS,
    RECOMMENDED,
    Conventions,
    resolve_conventions,
)
from dhscope.identify.dh import DHRow, DHTable
from dhscope.identify.errors import GeometryError, InputError, RecordingError, UrdfError
from dhscope.identify.fits import AxisFit, JointAxis, fit_circle, fit_joint, fit_line
from dhscope.identify.forms import KinematicForms, kinematic_forms
from dhscope.identify.frames import FrameStep, build_frames
from dhscope.identify.hayati import HayatiChain, HayatiRow, hayati_end_pose
from dhscope.identify.kinematics import end_pose, frame_poses
from dhscope.identify.lines import LineKind, LineRelation, PluckerLine, relate
from dhscope.identify.modified import (
    DHConvention,
    ModifiedRow,
    ModifiedTable,
    modified_end_pose,
    modified_to_standard,
    standard_to_modified,
)
from dhscope.identify.pipeline import (
    Identification,
    NominalComparison,
    fit_axes,
    identify,
    identify_axes,
)
from dhscope.identify.poe import PoeModel, poe_end_pose, poe_from_table
from dhscope.identify.recording import JointMeta, JointRecording, Recording

__all__ = [
    "PAPER",
    "PRESETS",
    "RECOMMENDED",
    "AxisFit",
    "Conventions",
    "DHConvention",
    "DHRow",
    "DHTable",
    "FrameStep",
    "GeometryError",
    "HayatiChain",
    "HayatiRow",
    "Identification",
    "InputError",
    "JointAxis",
    "JointMeta",
    "JointRecording",
    "KinematicForms",
    "LineKind",
    "LineRelation",
    "ModifiedRow",
    "ModifiedTable",
    "NominalComparison",
    "PluckerLine",
    "PoeModel",
    "Recording",
    "RecordingError",
    "UrdfError",
    "build_frames",
    "end_pose",
    "fit_axes",
    "fit_circle",
    "fit_joint",
    "fit_line",
    "frame_poses",
    "hayati_end_pose",
    "identify",
    "identify_axes",
    "kinematic_forms",
    "modified_end_pose",
    "modified_to_standard",
    "poe_end_pose",
    "poe_from_table",
    "relate",
    "resolve_conventions",
    "standard_to_modified",
]

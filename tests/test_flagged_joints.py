"""A flagged answer instead of a refusal (issue 16): a joint whose arc is too short for
its noise, which the geometric step cannot fit alone, fitted by the whole chain.

Truth: a simulated PUMA 560 (its own forward kinematics of the tracked point and of its
axes, :mod:`tests.synthetic`), swept +-15 deg at 0.05 mm noise (joint 4's 40 mm circle
is 8 x its scatter wide: refused before) and +-60 deg at 0.5 mm with the tracked point
closer to the wrist (joint 4's circle 15 mm); the reports' own predicted error is what
the actual error is held to. Run as a user would: files on disk, the ``dhscope``
command, its exit status and its JSON.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from dhscope.app.viewer.compute import pair_warnings
from dhscope.identify.calibrate.uncertainty import axis_direction_std
from dhscope.identify.errors import GeometryError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import end_pose, frame_poses
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.identification import Identification
from dhscope.identify.io.recording import Recording
from dhscope.identify.pipeline import identify
from dhscope.identify.report import flagged_joints, format_text
from dhscope.identify.simulate.recordings import write_recording
from tests.conftest import run_dhscope
from tests.synthetic import PUMA560, UR3, sweep, tracked_point_local

HOME = np.array([0.1, -0.4, 0.6, -0.3, 0.5, 0.2])
"""The recording pose (rad): every joint off zero."""

CASES = {
    "short": (15.0, 5e-5, 0.07),
    "noisy": (60.0, 5e-4, 0.04),
}
"""The issue's two recordings: half-sweep (deg), noise (m per coordinate), and the
tracked point's offset from the last axis (m; tests.synthetic.tracked_point_local)."""

FLAGGED = 4
"""The joint both recordings leave too short for its noise (its circle is the smallest)."""

FK_RATIO = 2.0
"""The actual FK error must be within this factor of the reported prediction: the
issue's bound (one recording's error is one draw of a few dominant directions)."""

AXIS_SIGMAS = 3.5
"""The flagged axis's angle from the truth, in its reported direction std: a 2D tilt
beyond 3.5 std has a chance of about 0.2 % (seeds 0-2 reach 2.7)."""

CONFIGURATIONS = 400
"""Random configurations the actual FK error is measured over."""


def recording(case: str, seed: int = 0) -> tuple[Recording, np.ndarray]:
    half, noise, offset = CASES[case]
    point = tracked_point_local(PUMA560, HOME, offset)
    rec = sweep(PUMA560, HOME, point, span=math.radians(2 * half), noise=noise, seed=seed)
    return rec, point


def actual_fk_rms(table: DHTable, tracked: np.ndarray, truth_point: np.ndarray) -> float:
    """RMS distance of the tracked point, identified vs true, over random configurations
    (the identified table's base is frame 0 in the tracker's world, as the truth's)."""
    q = np.random.default_rng(7).uniform(-math.pi, math.pi, size=(CONFIGURATIONS, 6))
    got = (end_pose(table, q) @ np.append(tracked, 1.0))[:, :3]
    want = (end_pose(PUMA560, q) @ np.append(truth_point, 1.0))[:, :3]
    return float(np.sqrt(np.mean(np.sum((got - want) ** 2, axis=1))))


def dhscope(*args: str) -> subprocess.CompletedProcess[str]:
    return run_dhscope(*args, timeout=300)


def write_case(tmp_path: Path, case: str) -> tuple[list[str], np.ndarray]:
    """The recording's folder and the PUMA's nominal as a robot YAML: the CLI arguments."""
    rec, point = recording(case)
    write_recording(rec, tmp_path / "rec")
    rows = "\n".join(f"  - [{r.a!r}, {r.alpha!r}, {r.d!r}, {r.theta!r}]" for r in PUMA560.rows)
    nominal = tmp_path / "puma560.yaml"
    nominal.write_text(
        f"name: puma560\nunits: {{length: m, angle: rad}}\njoint_types: RRRRRR\ndh:\n{rows}\n"
    )
    home = ",".join(f"{math.degrees(v):.9f}" for v in HOME)
    args = [str(tmp_path / "rec"), "--joint-types", "RRRRRR", f"--home={home}"]
    return [*args, "--nominal", str(nominal)], point


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_command_answers_with_the_joint_flagged(tmp_path: Path, case: str) -> None:
    args, point = write_case(tmp_path, case)
    out = dhscope("identify", *args, "--format", "json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["flagged_joints"] == [FLAGGED]
    assert doc["joints"][FLAGGED - 1]["flagged"].startswith("arc too short for its noise")
    assert [j["flagged"] for k, j in enumerate(doc["joints"], 1) if k != FLAGGED] == [None] * 5
    said = [w for w in doc["warnings"] if w.startswith(f"joint {FLAGGED} FLAGGED")]
    assert len(said) == 1 and "axis direction std" in said[0], doc["warnings"]
    table = DHTable.from_array(
        [[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["dh"]], "RRRRRR", doc["base"]
    )
    actual = actual_fk_rms(table, np.array(doc["tracked_point"]), point)
    predicted = doc["predicted_fk_error"]["rms"]
    # The whole-chain fits: 5.2 mm and 1.2 mm; these recordings, about 1.5-1.8 mm.
    assert 0.3e-3 < predicted < 6e-3
    assert predicted / FK_RATIO < actual < predicted * FK_RATIO, (actual, predicted)


def test_the_text_report_marks_the_rows_the_joint_enters(tmp_path: Path) -> None:
    args, _ = write_case(tmp_path, "short")
    out = dhscope("identify", *args)
    assert out.returncode == 0, out.stderr
    marked = [ln.split()[0] for ln in out.stdout.splitlines() if ln.endswith("<< flagged")]
    assert marked == [str(FLAGGED - 1), str(FLAGGED)]  # a3, alpha3 to axis 4; d4, theta4 on it
    fits = [ln for ln in out.stdout.splitlines() if "seeded, plane not measured" in ln]
    assert len(fits) == 1 and fits[0].split()[0] == str(FLAGGED)
    assert f"joint {FLAGGED} FLAGGED" in out.stdout


@pytest.mark.parametrize(
    ("extra", "why"),
    [
        (["--preset", "paper"], "the paper preset refuses it, as the paper did"),
        (["--no-refine"], "refinement is off (--no-refine)"),
    ],
)
def test_the_paper_preset_and_no_refine_keep_refusing(
    tmp_path: Path, extra: list[str], why: str
) -> None:
    args, _ = write_case(tmp_path, "short")
    out = dhscope("identify", *args, *extra)
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert "j4.csv: arc too short for its noise" in lines[0] and why in lines[0]


def test_without_a_nominal_the_refusal_says_what_would_answer(tmp_path: Path) -> None:
    args, _ = write_case(tmp_path, "short")
    out = dhscope("identify", *args[:-2])  # no --nominal
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1
    assert "with a nominal (--robot, --nominal, a URDF)" in out.stderr


def test_a_nominal_of_another_robot_seeds_nothing() -> None:
    # The UR3's axes do not lie on the PUMA's: refused, not seeded from a wrong chain.
    rec, _ = recording("short")
    conv = resolve_conventions(has_nominal=True)
    with pytest.raises(GeometryError, match="nominal's axes do not fit the other joints'"):
        identify(rec, "RRRRRR", conv, home=HOME, nominal=UR3)


def axis_error(ident: Identification, joint: int) -> float:
    """Angle (rad) between the identified axis ``joint`` (1-based) and the true one at
    the recording pose (axis j is z of frame j-1, in the tracker's world)."""
    got = ident.frames[joint - 1].pose[:3, 2]
    want = frame_poses(PUMA560, HOME)[joint - 1][:3, 2]
    return math.acos(min(1.0, abs(float(got @ want))))


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_flagged_std_is_the_largest_and_holds_over_seeds(case: str) -> None:
    conv = resolve_conventions(has_nominal=True)
    actual, predicted = [], []
    for seed in range(3):
        rec, point = recording(case, seed)
        ident = identify(rec, "RRRRRR", conv, home=HOME, nominal=PUMA560)
        assert flagged_joints(ident) == [FLAGGED]
        ref = ident.refinement
        assert ref is not None and ref.converged
        std = axis_direction_std(
            ref.solution, "RRRRRR", ref.uncertainty.noise, ref.uncertainty.covariance
        )
        others = np.delete(std, FLAGGED - 1)
        # How little is known: the flagged axis is the least determined of all.
        assert std[FLAGGED - 1] > 1.5 * others.max(), np.degrees(std)
        # ...and its error against the truth is what that std says.
        assert axis_error(ident, FLAGGED) < AXIS_SIGMAS * std[FLAGGED - 1]
        assert ref.tracked_point is not None
        actual.append(actual_fk_rms(ident.table, ref.tracked_point, point))
        predicted.append(ref.uncertainty.fk_rms)
    ratio = math.sqrt(np.mean(np.square(actual))) / math.sqrt(np.mean(np.square(predicted)))
    assert 1 / FK_RATIO < ratio < FK_RATIO, (actual, predicted)
    text = format_text(ident)
    assert "<< flagged" in text
    # The viewer's DH table marks the same rows.
    rows = pair_warnings(ident)
    assert f"joint {FLAGGED} flagged" in rows[FLAGGED] and f"joint {FLAGGED} flagged" in rows[3]


def test_the_viewer_seeds_and_refuses_as_the_command_line(tmp_path: Path) -> None:
    # The viewer's own compute path (its fit cache keyed by the fit choices): flagged with
    # the refinement on, the rows marked in its DH table; refused once refinement is off.
    from dhscope.app.viewer.compute import Computer
    from dhscope.app.viewer.state import ConventionChoice, Inputs

    write_case(tmp_path, "short")
    inputs = Inputs(
        robot=None,
        recording_paths=(tmp_path / "rec",),
        nominal_file=tmp_path / "puma560.yaml",
        joint_types="RRRRRR",
        home=tuple(HOME),
    )
    computer = Computer()
    computed = computer.compute(inputs, ConventionChoice(), None)
    assert flagged_joints(computed.ident) == [FLAGGED]
    assert {FLAGGED - 1, FLAGGED} <= set(computed.warnings_by_row)
    assert f"joint {FLAGGED} flagged" in computed.warnings_by_row[FLAGGED]
    off = ConventionChoice(overrides=(("refine", False),))
    with pytest.raises(GeometryError, match=r"j4\.csv: arc too short .*refinement is off"):
        computer.compute(inputs, off, computed)

"""``dhscope`` end to end, as a user runs it: real processes, real files.

Truth: Table II (paper preset), simulated chains (their own kinematics), and the
brief's rule for bad input: one line naming the file and the problem, exit 2,
no traceback, within seconds.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import REPO

BAD_INPUT_SECONDS = 20
"""Generous wall-clock cap for a refusal (a cold Python start is most of it)."""


def dhscope(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "dhscope", *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=timeout,
    )


def test_paper_preset_json_reproduces_table_ii_ur3(faria_data):
    out = dhscope(
        "identify",
        str(faria_data / "UR3"),
        "--preset",
        "paper",
        "--home",
        "0,0,-90,0,90,0",
        "--format",
        "json",
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["units"] == {"length": "m", "angle": "rad"}
    assert doc["joint_types"] == "RRRRRR"
    assert len(doc["frames"]) == 7 and np.array(doc["base"]).shape == (4, 4)
    d2 = doc["dh"][1]["d"]
    theta5 = math.degrees(doc["dh"][4]["theta"])
    assert d2 * 1e3 == pytest.approx(112.3699, abs=0.002)
    assert theta5 == pytest.approx(-179.9813, abs=0.002)
    kinds = [r["kind"] for r in doc["relations"]]
    assert kinds == ["intersecting", "parallel", "parallel", "intersecting", "intersecting"]
    assert all(
        set(j) >= {"point", "direction", "radius", "rms_radial", "rms_plane", "arc_deg", "samples"}
        for j in doc["joints"]
    )


def test_cobra_needs_the_tracked_offset_flag_under_the_paper_preset(faria_data):
    args = [
        "identify",
        str(faria_data / "COBRA"),
        "--preset",
        "paper",
        "--joint-types",
        "RRPR",
        "--format",
        "json",
    ]
    with_offset = json.loads(dhscope(*args, "--tracked-offset", "3:0.1,0,0").stdout)
    assert with_offset["relations"][2]["kind"] == "identical"
    assert with_offset["dh"][0]["d"] * 1e3 == pytest.approx(204.9906, abs=0.002)
    without = json.loads(dhscope(*args).stdout)
    assert without["relations"][2]["kind"] == "parallel"


def test_text_report_and_other_formats(faria_data):
    out = dhscope("identify", str(faria_data / "KUKA"))
    assert out.returncode == 0, out.stderr
    assert "a (mm)" in out.stdout and "axis pairs" in out.stdout
    for fmt, probe in [("yaml", "joint_types:"), ("csv", "a_mm"), ("markdown", "|")]:
        res = dhscope("identify", str(faria_data / "KUKA"), "--format", fmt)
        assert res.returncode == 0, res.stderr
        assert probe in res.stdout


def write_csv(path: Path, points: np.ndarray) -> None:
    np.savetxt(path, points, delimiter=",", fmt="%.9f")


BAD_CASES = {
    "empty.csv": ("", "empty"),
    "words.csv": ("0.1,0.2,0.3\n0.1,abc,0.3\n0.2,0.2,0.2\n", "line 2"),
    "nan.csv": ("0.1,0.2,0.3\n0.1,nan,0.3\n0.2,0.2,0.2\n", "line 2"),
    "ragged.csv": ("0.1,0.2,0.3\n0.1,0.3\n0.2,0.2,0.2\n", "line 2"),
    "same.csv": ("0.1,0.2,0.3\n" * 20, ""),
    "two.csv": ("0.1,0.2,0.3\n0.2,0.2,0.3\n", ""),
}


@pytest.mark.parametrize("name", list(BAD_CASES))
def test_bad_recordings_are_one_line_exit_2_no_traceback(tmp_path, name):
    text, where = BAD_CASES[name]
    good = np.column_stack(
        [np.cos(np.linspace(0, 1, 50)), np.sin(np.linspace(0, 1, 50)), np.zeros(50)]
    )
    write_csv(tmp_path / "j1.csv", good)
    (tmp_path / "j2.csv").write_text(text)
    out = dhscope(
        "identify", str(tmp_path / "j1.csv"), str(tmp_path / "j2.csv"), timeout=BAD_INPUT_SECONDS
    )
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "j2.csv" in lines[0] and where in lines[0]


def test_revolute_joint_on_a_line_is_refused(tmp_path):
    line = np.outer(np.linspace(0, 0.2, 40), [1.0, 0.5, 0.2]) + [0.1, 0.2, 0.3]
    arc = np.column_stack(
        [np.cos(np.linspace(0, 1, 50)), np.sin(np.linspace(0, 1, 50)), np.zeros(50)]
    )
    write_csv(tmp_path / "j1.csv", arc)
    write_csv(tmp_path / "j2.csv", line)
    out = dhscope("identify", str(tmp_path))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "j2.csv" in out.stderr and "line" in out.stderr
    # Declared prismatic, the same file is fine.
    ok = dhscope("identify", str(tmp_path), "--joint-types", "RP")
    assert ok.returncode == 0, ok.stderr


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--home", "0,0,0"], "--home"),
        (["--joint-types", "RX"], "--joint-types"),
        (["--tracked-offset", "9:0,0,0"], "--tracked-offset"),
        (["--nominal", "no-such-robot"], "no-such-robot"),
        (["--angle-tol", "-1"], "angle_tolerance"),
    ],
)
def test_bad_options_are_one_line(tmp_path, args, needle):
    for j in (1, 2):
        t = np.linspace(0, 1.5, 60)
        write_csv(tmp_path / f"j{j}.csv", np.column_stack([np.cos(t), np.sin(t), j * 0.1 + 0 * t]))
    out = dhscope("identify", str(tmp_path), *args)
    assert out.returncode == 2, out.stdout
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert needle in out.stderr


def test_missing_folder_and_empty_folder(tmp_path):
    out = dhscope("identify", str(tmp_path / "nowhere"))
    assert out.returncode == 2 and "nowhere" in out.stderr and "Traceback" not in out.stderr
    out = dhscope("identify", str(tmp_path))
    assert out.returncode == 2 and "Traceback" not in out.stderr


def test_robot_flag_needs_nothing_else_and_follows_the_nominal(faria_data):
    """--robot takes types, home and nominal: no 112 mm jump, no 180 deg flip."""
    out = dhscope("identify", str(faria_data / "UR3"), "--robot", "ur3", "--format", "json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    diff = np.array(
        [[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["nominal"]["difference"]]
    )
    assert np.abs(diff[:, [0, 2]]).max() < 1e-3  # every a and d within a millimetre
    assert np.abs(diff[:, [1, 3]]).max() < math.radians(0.5)
    assert doc["conventions"]["sign_rule"] == "nominal"
    assert doc["nominal"]["fk_max"] < 5e-3


@pytest.mark.parametrize("robot", ["cobra650", "ur3"])
def test_simulate_then_identify_needs_no_flags(tmp_path, robot):
    out = dhscope("simulate", robot, str(tmp_path), "--noise-mm", "0", "--samples", "100")
    assert out.returncode == 0, out.stderr
    for preset in ("paper", "recommended"):
        res = dhscope(
            "identify", str(tmp_path), "--preset", preset, "--nominal", robot, "--format", "json"
        )
        assert res.returncode == 0, res.stderr
        doc = json.loads(res.stdout)
        # Same joint values as the simulation: the kinematics is the nominal's.
        assert doc["nominal"]["fk_max"] < 1e-5, preset
        if robot == "cobra650":
            # The tracked offset comes from recording.yaml: axis 3 lands on axis 4.
            assert doc["relations"][2]["kind"] == "identical", preset


def test_urdf_source_gives_its_model_dh_equal_to_the_datasheet(shared_urdfs):
    """Truth: the UR3 datasheet (bundled nominal) against the URDF's exact axes."""
    out = dhscope(
        "identify",
        str(shared_urdfs / "ur3/urdf/ur3_robot.urdf"),
        "--nominal",
        "ur3",
        "--format",
        "json",
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    diff = np.array(
        [[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["nominal"]["difference"]]
    )
    assert np.abs(diff).max() < 1e-9
    text = dhscope("identify", str(shared_urdfs / "ur3/urdf/ur3_robot.urdf")).stdout
    assert "-0.0000" not in text and "243.6500" in text


def test_hostile_urdf_is_one_line(tmp_path):
    bomb = tmp_path / "bomb.urdf"
    bomb.write_text(
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;">]>'
        '<robot name="&b;"><link name="x"/></robot>'
    )
    out = dhscope("identify", str(bomb))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "bomb.urdf" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_nonsense_numbers_are_refused(tmp_path):
    t = np.linspace(0, 1.5, 60)
    write_csv(tmp_path / "j1.csv", 1e300 * np.column_stack([np.cos(t), np.sin(t), 0 * t]))
    out = dhscope("identify", str(tmp_path / "j1.csv"))
    assert out.returncode == 2 and "j1.csv" in out.stderr and "Traceback" not in out.stderr
    write_csv(tmp_path / "j1.csv", np.column_stack([np.cos(t), np.sin(t), 0 * t]))
    out = dhscope(
        "identify", str(tmp_path / "j1.csv"), "--tolerance-mode", "raw", "--raw-tol", "inf"
    )
    assert out.returncode == 2 and "raw_tolerance" in out.stderr


def test_simulate_refuses_a_tracked_point_on_the_last_axis(tmp_path):
    out = dhscope("simulate", "ur3", str(tmp_path), "--tracked-point", "0,0,0")
    assert out.returncode == 2 and "--tracked-point" in out.stderr
    assert "Traceback" not in out.stderr

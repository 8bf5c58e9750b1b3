"""The scripts in examples/ run as a user runs them, and say what they claim.

Truth: each example identifies a simulated UR3 whose datasheet is known, so its printed
figures are checked against that (sub-millimetre FK, the end pose that Robotics Toolbox
computes from the exported snippet equal to dhscope's)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run(name: str, *args: str) -> str:
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


def figure(pattern: str, text: str) -> float:
    """The number the first group of ``pattern`` captures in ``text``."""
    match = re.search(pattern, text)
    assert match is not None, f"{pattern!r} not in:\n{text}"
    return float(match.group(1))


def test_every_example_is_run_here() -> None:
    tested = {
        "01_identify_a_recording.py",
        "02_refine_and_read_the_uncertainty.py",
        "03_export_to_robotics_toolbox.py",
        "04_drive_the_viewer_from_python.py",
    }
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


@pytest.mark.slow
def test_identify_example_matches_the_datasheet() -> None:
    text = run("01_identify_a_recording.py")
    rms = figure(r"RMS ([0-9.]+) mm", text)
    assert rms < 0.5  # 0.05 mm noise: the paper's UR3 is within 0.9 mm


@pytest.mark.slow
def test_refine_example_prints_a_noise_at_the_simulated_level() -> None:
    text = run("02_refine_and_read_the_uncertainty.py")
    noise = figure(r"noise estimate ([0-9.]+) mm", text)
    assert 0.04 < noise < 0.06  # simulated 0.05 mm per coordinate
    assert "predicted FK error" in text


@pytest.mark.slow
def test_export_example_agrees_with_robotics_toolbox() -> None:
    pytest.importorskip("roboticstoolbox")
    text = run("03_export_to_robotics_toolbox.py", "--run")
    diff = figure(r"end pose: ([0-9.e+-]+)", text)
    assert diff < 1e-9


@pytest.mark.slow
def test_viewer_example_serves_and_stops() -> None:
    text = run("04_drive_the_viewer_from_python.py", "--port", "0", "--seconds", "0.5")
    assert re.search(r"viewer at http://127\.0\.0\.1:\d+", text)

"""The public API: ``from dhscope import identify_recording``, and the README's example.

Truth: the simulated robot's own nominal table (noise-free recordings identify it
exactly), the UR3 datasheet for the paper's recording, and the README run verbatim.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys

import numpy as np
import pytest

import dhscope
from dhscope import InputError, Recording, identify_recording, load_robot, simulate
from dhscope.identify.simulate.recordings import write_recording
from tests.conftest import REPO


def readme_block(heading: str) -> str:
    """The first ```python block after ``heading`` in README.md."""
    text = (REPO / "README.md").read_text()
    section = text[text.index(heading) :]
    match = re.search(r"```python\n(.*?)```", section, re.DOTALL)
    assert match, f"no python block under {heading!r}"
    return match.group(1)


def test_readme_example_runs_verbatim_and_lands_on_the_datasheet(faria_data):
    code = readme_block("## Python API")
    assert len([line for line in code.splitlines() if line.strip()]) <= 5
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 7  # six rows, one comparison
    d1 = float(re.search(r"d=\s*(-?[\d.]+) mm", lines[0]).group(1))
    assert d1 == pytest.approx(151.9, abs=1.0)  # UR3 datasheet d1
    worst = float(re.search(r"([\d.]+) mm at most", lines[-1]).group(1))
    assert worst < 5.0


@pytest.mark.parametrize("robot", ["ur3", "cobra650"])
def test_identify_recording_from_a_recording_or_its_folder(tmp_path, robot):
    """Noise-free recordings give back the robot's kinematics, from memory or files."""
    model = load_robot(robot)
    recording = simulate(model, samples=100)
    from_memory = identify_recording(recording, robot=robot)
    assert from_memory.comparison is not None and from_memory.comparison.fk_max < 1e-6
    write_recording(recording, tmp_path)
    from_files = identify_recording(tmp_path, nominal=robot)  # types, pose from the yaml
    assert from_files.table.joint_types == model.joint_types
    np.testing.assert_allclose(from_files.table.as_array(), from_memory.table.as_array(), atol=1e-6)


def test_identify_recording_options_and_errors():
    recording = simulate(load_robot("ur3"), samples=60)
    paper = identify_recording(recording, "RRRRRR", home=np.zeros(6), conventions="paper")
    assert paper.conventions.tolerance_mode == "raw"
    # Without the recording pose, theta1 carries the pose (the joint values at home).
    home = load_robot("ur3").home
    posed = identify_recording(recording, "RRRRRR", home=home, conventions="paper")
    delta = paper.table.rows[1].theta - posed.table.rows[1].theta
    assert math.remainder(delta - home[1], 2 * math.pi) == pytest.approx(0, abs=1e-6)
    points_only = Recording(recording.joints, unit="m")  # no recording.yaml, no robot
    bare = identify_recording(points_only)  # no pose given anywhere: zeros, and said
    assert any("initial joint positions not given" in w for w in bare.warnings)
    assert not any("not given" in w for w in paper.warnings)
    with pytest.raises(InputError, match="joint types"):
        identify_recording(recording, "RRR")
    with pytest.raises(InputError, match="home"):
        identify_recording(recording, home=[0.0, 0.0])
    with pytest.raises(InputError, match="preset"):
        identify_recording(recording, conventions="best")  # type: ignore[arg-type]


def test_public_names_resolve_and_import_lazily():
    for name in dhscope.__all__:
        assert getattr(dhscope, name) is not None, name
    out = subprocess.run(
        [sys.executable, "-c", "import sys, dhscope; print('numpy' in sys.modules)"],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    assert out.stdout.strip() == "False"

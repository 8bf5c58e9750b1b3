"""The model-to-points score of a change (identify.model_fit): a simulated robot's own
DH table explains its noise-free recording exactly, wherever the tracked point is; a
table 1 mm off does not."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dhscope.identify.forms.dh import DHTable
from dhscope.identify.geometry.model_fit import model_rms
from dhscope.identify.io.robots import load_robot
from dhscope.identify.pipeline import apply_tracked_offsets
from dhscope.identify.simulate.recordings import simulate


@pytest.mark.parametrize("name", ["ur3", "cobra650", "iiwa7"])
def test_the_true_table_explains_its_recording_and_a_wrong_one_does_not(name: str) -> None:
    robot = load_robot(name)
    rec = simulate(robot, samples=60, noise=0.0, seed=3)
    points = apply_tracked_offsets(rec, getattr(rec, "tracked_offsets", {}))
    rms, _ = model_rms(robot.dh, robot.home, points)
    assert rms < 1e-6  # 1 um: the alternation stops after POINT_ITERATIONS
    rows = list(robot.dh.rows)
    rows[1] = replace(rows[1], a=rows[1].a + 1e-3)  # a2 one millimetre off
    wrong = DHTable(tuple(rows), robot.dh.joint_types, base=robot.dh.base)
    off, _ = model_rms(wrong, robot.home, points)
    assert off > 1e-4, f"a 1 mm error scored {off * 1e3:.4f} mm"
    assert np.isfinite(off)

"""What moving a parallel pair's common normal costs, said against independent truth.

Exact UR3 axes: pair 2-3 is exactly parallel, any normal is a common normal, the FK
does not move. The same arm with axis 3 tilted 0.3 deg from axis 2 (parallel under
the 0.5 deg tolerance): a normal moved 100 mm along the axes puts the end point off
by about 100 mm x sin(0.3 deg) = 0.52 mm somewhere, and with exact axes (no scatter)
that is another robot.
"""

from __future__ import annotations

import math
import re

from dhscope.app.viewer.step_model import shift_normal
from dhscope.app.viewer.step_text import VERDICT_COLORS, normal_cost_markdown, strip_label
from dhscope.identify.forms.dh import DHTable
from tests.synthetic import UR3
from tests.test_stepper import chain_ident

TILT_DEG = 0.3
"""The near-parallel pair's angle."""


def test_exactly_parallel_axes_keep_the_robot() -> None:
    ident = chain_ident(UR3)
    shift = shift_normal(ident, 2, 0.1)
    text = normal_cost_markdown(2, shift)
    assert "exactly parallel" in text and VERDICT_COLORS["same robot"] in text
    assert shift.fk_change < 1e-9
    assert strip_label(shift.cost) == "every line here is a common normal"


def test_a_near_parallel_pair_says_the_cost() -> None:
    arr = UR3.as_array().copy()
    arr[1, 1] = math.radians(TILT_DEG)
    ident = chain_ident(DHTable.from_array(arr, UR3.joint_types))
    assert ident.frames[2].relation.kind == "parallel"
    before = normal_cost_markdown(2, shift_normal(ident, 2, 0.0))
    assert "moving the normal 100.00 mm changes the forward kinematics by" in before
    moved = shift_normal(ident, 2, 0.1)
    text = normal_cost_markdown(2, moved)
    assert "unchanged" not in text and VERDICT_COLORS["another robot"] in text
    mm = float(re.search(r"moves by (\d+\.\d+) mm", text).group(1))  # type: ignore[union-attr]
    expected = 100.0 * math.sin(math.radians(TILT_DEG))
    assert 0.5 * expected <= mm <= 4.0 * expected, (mm, expected)
    assert strip_label(moved.cost).startswith("nearly parallel (0.3000 deg)")

"""Each step's transform A_i against the frames the construction builds.

Truth: on the UR3's exact chain (every identified frame an exact DH frame), frame i-1
times A_i is frame i, for the standard rows and for Craig's modified ones; the text
writes the product's entries (rotation, translation in mm) without signed zeros.
"""

from __future__ import annotations

import numpy as np

from dhscope.app.viewer.modified_step_model import modified_of, modified_step_count
from dhscope.app.viewer.step_text import step_blocks
from dhscope.app.viewer.step_transform import (
    matrix_rows,
    modified_factors,
    product,
    standard_factors,
    transform_lines,
)
from tests.synthetic import UR3
from tests.test_stepper import POSE_TOL, chain_ident


def test_standard_product_carries_frame_i_minus_1_onto_frame_i() -> None:
    ident = chain_ident(UR3)
    for i in range(1, len(ident.axes) + 1):
        want = np.linalg.inv(ident.frames[i - 1].pose) @ ident.frames[i].pose
        got = product(standard_factors(ident, i))
        np.testing.assert_allclose(got, want, atol=POSE_TOL)
        assert [f.kind for f in standard_factors(ident, i)] == ["Rz", "Tz", "Tx", "Rx"]


def test_modified_product_carries_its_frames() -> None:
    ident = chain_ident(UR3)
    _, frames = modified_of(ident)
    for step in range(1, modified_step_count(ident)):
        want = np.linalg.inv(frames[step - 1]) @ frames[step]
        got = product(modified_factors(ident, step))
        np.testing.assert_allclose(got, want, atol=POSE_TOL)
        assert [f.kind for f in modified_factors(ident, step)] == ["Rx", "Tx", "Rz", "Tz"]


def test_the_step_text_and_label_write_the_product() -> None:
    ident = chain_ident(UR3)
    blocks = step_blocks(ident, 2)
    rows = matrix_rows(product(standard_factors(ident, 2)))
    assert rows[3] == ["0", "0", "0", "1"]
    for cells in rows:
        assert " | ".join(cells) in blocks.transform
        assert not any(c.startswith("-0.") and float(c) == 0.0 for c in cells), cells
    lines = transform_lines(2, standard_factors(ident, 2))
    assert lines[0].startswith("A2 = Rz(θ2 = ") and len(lines) == 5
    assert step_blocks(ident, 0).transform == ""

"""Held-out validation of the refinement (identify.validation).

Truth: a simulated robot with white noise (the refined chain is the right model, so
it must be kept, and every candidate predicts held-out samples at the noise floor);
the paper's KUKA recording (controller positions whose sweeps do not meet at one
tracked point: a point per sweep predicts held-out samples several times better).
"""

from __future__ import annotations

import json
import math

from dhscope.identify.api import identify_recording
from dhscope.identify.report import to_document
from tests.test_refine import HOME6, run, skew_6r

FLOOR = math.sqrt(2 / 3)
"""Held-out residual RMS per coordinate over the noise: 2 residual dof in 3 coordinates."""


def test_white_noise_keeps_the_refined_chain_and_predicts_at_the_floor():
    noise = 5e-5
    ident, _ = run(skew_6r(), HOME6, noise=noise, seed=5)
    v = ident.validation
    assert v is not None and v.chosen == "refined"
    assert ident.refinement is not None
    assert any(n.startswith("held-out validation") for n in ident.notes)
    for s in v.scores:
        # Held-out samples are predicted at the noise floor (a little above: the fits
        # did not see them), by every candidate.
        assert 0.95 * FLOOR * noise < s.rms < 1.15 * FLOOR * noise, (s.model, s.rms)
    assert "a tracked point per sweep" not in v.reason
    doc = json.loads(json.dumps(to_document(ident)))
    assert doc["validation"]["chosen"] == "refined"
    assert set(doc["validation"]["held_out_rms"]) == {"geometric", "refined", "per-sweep"}


def test_kuka_sweeps_do_not_share_one_tracked_point(faria_data):
    ident = identify_recording(faria_data / "KUKA", robot="kuka")
    v = ident.validation
    assert v is not None
    per_sweep, refined = v.score("per-sweep").rms, v.score("refined").rms
    assert per_sweep < 0.5 * refined, v.reason
    assert "a tracked point per sweep predicts" in v.reason
    assert v.score("refined").rms < v.score("geometric").rms

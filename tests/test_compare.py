"""``dhscope compare`` and identify.compare: two identifications of one arm.

Truth: two simulated recordings of one robot with independent white noise differ by
what their reports predict (their uncertainty is right there, tests/test_refine.py);
one recording compared with itself differs by nothing; bad arguments are one line.
"""

from __future__ import annotations

import json
import math

from dhscope.app.cli import main
from dhscope.identify.calibrate.compare import compare_identifications
from tests.test_refine import HOME6, run, skew_6r


def test_two_simulated_recordings_differ_as_their_reports_predict():
    ratios = []
    for seed in range(6):
        a, _ = run(skew_6r(), HOME6, noise=1e-4, seed=2 * seed)
        b, _ = run(skew_6r(), HOME6, noise=1e-4, seed=2 * seed + 1)
        cmp = compare_identifications(a, b)
        ratios.append(cmp.ratio)
        gauge_free = [p for p in cmp.parameters if p.std > 0]
        assert gauge_free and all(math.isfinite(p.sigmas) for p in gauge_free)
    # One pair's ratio scatters; six pairs' RMS is the expected 1 within ~30 %.
    rms = math.sqrt(sum(r * r for r in ratios) / len(ratios))
    assert 0.7 < rms < 1.4, ratios


def test_a_recording_against_itself_differs_by_nothing():
    a, _ = run(skew_6r(), HOME6, noise=1e-4, seed=3)
    cmp = compare_identifications(a, a)
    assert cmp.fk_difference_rms == 0.0
    assert cmp.verdict == "overstated"  # no difference at all: less than any noise


def test_cli_compare_split_and_nominal(tmp_path, capsys):
    rec = tmp_path / "ur3"
    assert main(["simulate", "ur3", str(rec), "--noise-mm", "0.05", "--seed", "4"]) == 0
    capsys.readouterr()
    assert main(["compare", str(rec), "--robot", "ur3", "--split", "6", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["verdict"] in ("consistent", "overstated", "understated")
    assert doc["predicted_rms"] > 0 and len(doc["parameters"]) == 24
    assert main(["compare", str(rec), "--robot", "ur3", "--nominal", "ur3"]) == 0
    assert "verdict:" in capsys.readouterr().out
    assert main(["compare", str(rec)]) == 2
    assert "give exactly one of B, --nominal or --split" in capsys.readouterr().err

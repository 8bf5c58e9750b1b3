"""The Tables tab's Compare panel: the repeat test of ``dhscope compare`` in the viewer.

On headless tabs of the demo (UR3 simulated, 6 joints x 200 samples, 0.05 mm noise).
Truth is the library run outside the viewer: the UR3 simulated by
:func:`simulate` and identified by :func:`identify_recording` (as ``dhscope identify
--robot ur3``), compared by :func:`compare_identifications` with the robot's datasheet
(``load_robot("ur3").dh``) or with a second recording. The panel's cells must be those
numbers to the digit shown, its verdict line the library's sentence; a bad upload is
a notification and the panel's line, and the tab goes on.
"""

from __future__ import annotations

import io
import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from viewer_clients import Tab, plain, upload, wait_for

from dhscope.app.viewer.tabs.tables_tab import COMPARE_LABELS
from dhscope.identify.api import identify_recording
from dhscope.identify.calibrate.compare import Comparison, compare_identifications
from dhscope.identify.identification import Identification
from dhscope.identify.io.robots import load_robot
from dhscope.identify.simulate.recordings import simulate, write_recording

DEMO = {"samples": 200, "noise": 5e-5}
"""The demo's simulation (the viewer's defaults): seed 0 is the demo, seed 1 a second
recording of the same arm."""

SAME = 1e-9
"""Tolerance (m, rad, and for ratios) where the viewer and the library run the same
computation on the same samples: only float rounding may differ."""

SHOWN = 0.5e-4 + 1e-9
"""Half the last digit a cell shows (4 decimals of mm or deg)."""

SHOWN_SIGMA = 0.05 + 1e-9
"""Half the last digit of a σ cell (1 decimal)."""

ROW = re.compile(r"^\| (\w+?\d+) \((mm|deg)\) \| (\S+) \| (\S+) \| (\S+) \| (\S+) \|$")
"""A parameter row of the panel: name, unit, this, other, difference, σ."""

COMPARE_TIMEOUT_S = 60.0
"""Seconds to wait for a comparison that identifies a second recording (~1.5 s alone;
2 cores shared)."""


def _library(seed: int) -> Identification:
    return identify_recording(simulate(load_robot("ur3"), seed=seed, **DEMO), robot="ur3")


@pytest.fixture(scope="module")
def demo_truth() -> Identification:
    """The demo identified by the library, outside the viewer."""
    return _library(0)


def _cells(markdown: str) -> dict[str, tuple[str, float, float, float, float]]:
    """Per parameter the panel's row: unit, this, other, difference, σ (NaN for –)."""
    out = {}
    for line in plain(markdown).splitlines():
        m = ROW.match(line)
        if m:
            name, unit, *cells = m.groups()
            values = [math.nan if c == "–" else float(c.strip("*")) for c in cells]
            out[name] = (unit, *values)
    return out


def _shown(name: str, value: float) -> float:
    return math.degrees(value) if name.startswith(("alpha", "theta")) else value * 1e3


def _wait_against(tab: Tab, label: str) -> None:
    """Wait until the panel shows its comparison with ``label`` (a second recording is
    identified on a thread of its own; the panel says so meanwhile)."""
    content = tab.panels.tables.compare_table

    def shown() -> bool:
        return f"against **{label}**" in plain(content.content)

    assert wait_for(shown, timeout=COMPARE_TIMEOUT_S), plain(content.content)[:300]


def _check_panel(tab: Tab, truth: Comparison) -> None:
    """The panel shows ``truth``: every cell to its digit, the verdict and its sentence."""
    markdown = tab.panels.tables.compare_table.content
    cells = _cells(markdown)
    assert list(cells) == [p.name for p in truth.parameters]
    for p in truth.parameters:
        unit, this, other, diff, sigma = cells[p.name]
        assert unit == ("deg" if p.name.startswith(("alpha", "theta")) else "mm")
        assert abs(this - _shown(p.name, p.first)) <= SHOWN, p.name
        assert abs(other - _shown(p.name, p.second)) <= SHOWN, p.name
        assert abs(diff - _shown(p.name, p.difference)) <= SHOWN, p.name
        if math.isnan(p.sigmas):
            assert math.isnan(sigma), p.name
        else:
            assert abs(sigma - p.sigmas) <= SHOWN_SIGMA, p.name
    text = plain(markdown)
    assert f"Verdict: {truth.verdict}." in text
    assert truth.summary in text
    shown = tab.controller.comparer.last
    assert shown is not None
    assert shown.fk_difference_rms == pytest.approx(truth.fk_difference_rms, abs=SAME)
    assert shown.predicted_rms == pytest.approx(truth.predicted_rms, abs=SAME, nan_ok=True)
    assert shown.ratio == pytest.approx(truth.ratio, rel=SAME, nan_ok=True)


def test_the_demo_against_its_nominal_is_the_librarys_comparison(
    tab: Tab, demo_truth: Identification
) -> None:
    ident = tab.controller.computed.ident
    # The tab identified what the library identifies (else the check below is moot).
    assert np.allclose(ident.table.as_array(), demo_truth.table.as_array(), atol=SAME)
    truth = compare_identifications(demo_truth, load_robot("ur3").dh)
    assert tab.panels.tables.compare_with.value == COMPARE_LABELS["nominal"]
    _check_panel(tab, truth)
    # Simulated 0.05 mm noise on the datasheet's arm: its report is believable.
    assert truth.verdict == "consistent"
    assert "nominal" in plain(tab.panels.tables.compare_table.content)


@pytest.mark.slow
def test_a_second_recording_uploaded_and_simulated_again(
    tab: Tab, demo_truth: Identification, tmp_path: Path
) -> None:
    tables = tab.panels.tables
    # The robot simulated again (seed 1): a second recording of the same arm.
    tables.compare_with.value = COMPARE_LABELS["recording"]
    _wait_against(tab, "Simulated again, seed 1")
    assert tables.compare_source.value == "Simulated again, seed 1"
    again = compare_identifications(demo_truth, _library(1))
    _check_panel(tab, again)
    # Two recordings of one simulated arm differ by what their reports predict.
    assert again.verdict == "consistent" and again.fk_difference_rms > 0
    # Uploaded: seed 2's files in a zip, as `dhscope simulate ur3 DIR --seed 2` writes
    # them; the library reads the folder.
    folder = tmp_path / "second"
    files = write_recording(simulate(load_robot("ur3"), seed=2, **DEMO), folder)
    data = io.BytesIO()
    with zipfile.ZipFile(data, "w") as z:
        for f in files:
            z.write(f, f.name)
    upload(tables.compare_upload, "second.zip", data.getvalue())
    _wait_against(tab, "Uploaded: second.zip")
    assert tables.compare_source.value == "Uploaded: second.zip"
    truth = compare_identifications(demo_truth, identify_recording(folder, robot="ur3"))
    _check_panel(tab, truth)
    assert truth.fk_difference_rms != pytest.approx(again.fk_difference_rms, rel=1e-3)
    assert not tab.errors()
    # Back to the simulation: the menu's choice, from the cache.
    tables.compare_source.value = "Simulated again, seed 1"
    _wait_against(tab, "Simulated again, seed 1")
    _check_panel(tab, again)


def test_the_previous_identification_after_a_convention_change(tab: Tab) -> None:
    tables = tab.panels.tables
    tables.compare_with.value = COMPARE_LABELS["previous"]
    assert "No previous identification" in tables.compare_table.content
    before = tab.controller.computed.ident
    tab.panels.conventions.preset.value = "paper"
    assert wait_for(lambda: tab.controller.computed.ident is not before, timeout=60)
    after = tab.controller.computed.ident
    assert tab.controller.comparer.previous is before
    truth = compare_identifications(after, before)
    _check_panel(tab, truth)
    # The paper's preset does not refine: no prediction, so no verdict on it.
    assert truth.verdict == "unknown" and "refine to get one" in truth.summary
    # The paper's rules write the same arm differently: row 5 turned by 180 deg
    # (the ur3-paper session's table), the robot moved by the paper's approximations.
    cells = _cells(tables.compare_table.content)
    assert abs(abs(cells["alpha5"][3]) - 180.0) < 0.1


def test_a_bad_upload_is_notified_and_the_tab_goes_on(tab: Tab) -> None:
    tables = tab.panels.tables
    ident = tab.controller.computed.ident
    upload(tables.compare_upload, "junk.csv", b"1,2,3\nabc\n")
    assert wait_for(lambda: "Not compared" in tables.compare_table.content)
    errors = tab.errors()
    assert len(errors) == 1 and errors[0][1].startswith("junk.csv: line 2:"), errors
    assert tab.controller.computed.ident is ident  # nothing else changed
    assert tab.controller.comparer.last is None
    # A zip with no recording in it: refused in one line naming the zip.
    data = io.BytesIO()
    with zipfile.ZipFile(data, "w") as z:
        z.writestr("photo.png", b"\x89PNG")
    upload(tables.compare_upload, "empty.zip", data.getvalue())
    assert wait_for(lambda: len(tab.errors()) == 2)
    assert tab.errors()[1][1].startswith("empty.zip: ")
    # The nominal is still there to compare with.
    tables.compare_with.value = COMPARE_LABELS["nominal"]
    assert wait_for(lambda: tab.controller.comparer.last is not None)
    assert tab.controller.comparer.last.verdict == "consistent"

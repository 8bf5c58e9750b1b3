"""The Standard / Modified switch and the side-by-side view, through the Python handles.

Truth is :mod:`identify.modified` applied to the tab's own identification (the
modified table is written from the standard frames) and the exported file read
back by :mod:`identify.robots` as a nominal.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_viewer_wiring import Tab, click, open_tab

from dhscope.app.viewer.app import ServeConfig, ViewerApp
from dhscope.identify.export import table_markdown
from dhscope.identify.forms import describe_convention
from dhscope.identify.modified import modified_difference, standard_to_modified
from dhscope.identify.pipeline import compare_with_nominal
from dhscope.identify.robots import read_robot_file

ROUND_TRIP_TOL = 1e-9
"""m and rad: the YAML holds SI values to full precision (repr floats), so a reloaded
table differs from the identified one only by float round-off."""


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ViewerApp]:
    viewer = ViewerApp(ServeConfig(port=0, sessions_dir=tmp_path_factory.mktemp("sessions")))
    viewer.start()
    yield viewer
    viewer.stop()


@pytest.fixture
def tab(app: ViewerApp) -> Iterator[Tab]:
    t = open_tab(app)
    yield t
    t.headless.close()


def _rows(markdown: str) -> list[str]:
    return [ln for ln in markdown.splitlines() if ln.startswith("| ") and "---" not in ln]


def test_modified_switch_shows_the_modified_rows_of_the_same_identification(tab: Tab) -> None:
    ident = tab.controller.computed.ident
    standard_rows = _rows(tab.panels.tables.dh_table.content)
    assert len(standard_rows) == 1 + 6  # header, six joints

    tab.panels.tables.dh_switch.value = "Modified"
    assert tab.session.state.view.dh == "modified"
    shown = tab.panels.tables.dh_table.content
    warned = tab.controller.computed.warnings_by_row or None  # the parallel pair's row
    expected = table_markdown(standard_to_modified(ident.table), warnings_by_row=warned)
    assert _rows(shown) == _rows(expected)  # identify.modified's rows, flange F included
    assert _rows(shown)[-1].startswith("| F ")
    assert describe_convention("modified") in shown  # the formula heads the table
    # Row 2 of the modified table holds a_1, alpha_1 of the standard table (frame on axis 2).
    std = ident.table.as_array()
    mod = standard_to_modified(ident.table).as_array()
    assert mod[1, 0] == pytest.approx(std[0, 0]) and mod[1, 1] == pytest.approx(std[0, 1])
    comparison = tab.panels.tables.comparison_table.content
    assert "modified DH" in comparison and "| F " in comparison

    tab.panels.tables.dh_switch.value = "Standard"
    assert _rows(tab.panels.tables.dh_table.content) == standard_rows
    assert "modified DH" not in tab.panels.tables.comparison_table.content


def test_modified_export_reloads_as_a_nominal_with_zero_difference(
    tab: Tab, tmp_path: Path
) -> None:
    tab.panels.tables.dh_switch.value = "Modified"
    for kind in ("yaml", "csv", "markdown", "rtb", "urdf"):
        click(tab.panels.session.export_buttons[kind])
    files = dict(tab.downloads)
    doc = yaml.safe_load(files["ur3_dh.yaml"])
    assert doc["convention"] == "modified"
    assert len(doc["dh"]) == 7  # six joints and the flange row
    assert b"RevoluteMDH" in files["ur3_dhrobot.py"]
    assert b"| F " in files["ur3_dh.md"]
    assert b"<robot" in files["ur3_identified.urdf"]  # the same robot either way

    path = tmp_path / "modified.yaml"
    path.write_bytes(files["ur3_dh.yaml"])
    nominal = read_robot_file(path)
    assert nominal.dh_convention == "modified"
    ident = tab.controller.computed.ident
    comp = compare_with_nominal(ident.table, nominal.dh)
    assert np.abs(comp.difference).max() < ROUND_TRIP_TOL
    assert comp.fk_max < ROUND_TRIP_TOL
    diff = modified_difference(standard_to_modified(ident.table), standard_to_modified(nominal.dh))
    assert np.abs(diff).max() < ROUND_TRIP_TOL


def test_standard_export_is_unchanged_by_default(tab: Tab) -> None:
    click(tab.panels.session.export_buttons["yaml"])
    doc = yaml.safe_load(dict(tab.downloads)["ur3_dh.yaml"])
    assert doc.get("convention", "standard") == "standard" and len(doc["dh"]) == 6

"""The Tables tab's Compare panel in a real browser (headless Chromium): the page shows
the library's comparison of the demo with its nominal, then with a second recording
(the robot simulated again), as rows of a table and the verdict's sentence. Screenshot:
``test-artifacts/compare_panel.png``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from viewer_clients import wait_for

from dhscope.app.viewer.app import ViewerApp
from dhscope.app.viewer.tabs.tables_tab import COMPARE_LABELS
from tests.browser.pages import choose, open_page, open_tab, shot

if TYPE_CHECKING:
    from playwright.sync_api import Browser, Page

COMPARE_TIMEOUT_S = 60.0
"""Seconds to wait for a comparison that identifies a second recording (~1.5 s alone)."""

ROWS_JS = """
(id) => {
  const table = [...document.querySelectorAll('table')].find(
    (t) => t.innerText.includes('difference') && t.innerText.includes('σ'));
  return table ? [...table.rows].slice(1).map((r) => [...r.cells].map((c) => c.innerText)) : [];
}
"""
"""The Compare panel's table as the page shows it: per row its cells' text."""


def _rows(page: Page) -> list[list[str]]:
    return page.evaluate(ROWS_JS, None)


def _cell(name: str, value: float) -> str:
    shown = math.degrees(value) if name.startswith(("alpha", "theta")) else value * 1e3
    return f"{round(shown, 4) + 0.0:.4f}"


def test_compare_panel_shows_the_librarys_numbers(browser: Browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    comparer = session.controller.comparer
    open_tab(page, "Tables")
    assert wait_for(lambda: "Verdict:" in page.inner_text("body"), timeout=20)
    nominal = comparer.last
    assert nominal is not None
    body = page.inner_text("body")
    assert nominal.summary in body and f"Verdict: {nominal.verdict}." in body
    rows = _rows(page)
    assert [r[0] for r in rows] == [
        f"{p.name} ({'deg' if p.name.startswith(('alpha', 'theta')) else 'mm'})"
        for p in nominal.parameters
    ]
    for row, p in zip(rows, nominal.parameters, strict=True):
        assert row[1] == _cell(p.name, p.first) and row[2] == _cell(p.name, p.second), row
    choose(page, session.panels.tables.compare_with, COMPARE_LABELS["recording"])
    assert wait_for(
        lambda: comparer.last is not None and comparer.last is not nominal,
        timeout=COMPARE_TIMEOUT_S,
    )
    second = comparer.last
    assert second is not None
    assert wait_for(lambda: second.summary in page.inner_text("body"), timeout=20)
    assert "Simulated again, seed 1" in page.inner_text("body")
    rows = _rows(page)
    assert [r[2] for r in rows] == [_cell(p.name, p.second) for p in second.parameters]
    # The panel at the top of the side panel: its menus, verdict and first rows on screen.
    page.get_by_text("Compare (repeat test)", exact=True).evaluate(
        "(e) => e.scrollIntoView({block: 'start'})"
    )
    shot(page, "compare_panel")

"""The refinement in a real browser (headless Chromium): ± cells in the DH table, the
residual charts per joint (uPlot) and the uncertainty cones. Screenshots go to
``test-artifacts/refinement_tables.png`` and ``refinement_cones.png``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from viewer_clients import wait_for

from dhscope.app.viewer.app import ViewerApp
from dhscope.app.viewer.residual_plots import MAX_OVERSHOOT
from tests.browser.pages import open_page, open_tab, settle, shot

if TYPE_CHECKING:
    from playwright.sync_api import Browser


def test_refinement_tables_residual_charts_and_cones(browser: Browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    n = session.controller.computed.ident.table.n
    open_tab(page, "Tables")
    page.get_by_text("Residuals per joint", exact=True).click()
    # uPlot draws each chart into its own div.uplot with a canvas: one per joint.
    assert wait_for(lambda: page.locator(".uplot canvas").count() >= n, timeout=30)
    rows = page.evaluate(
        "() => [...document.querySelector('table').rows].slice(1).map(r => r.innerText)"
    )
    assert len(rows) == n and all(r.count("±") == 4 for r in rows), rows
    page.get_by_text("Refinement", exact=True).click()
    assert wait_for(lambda: "downweighted" in page.inner_text("body"), timeout=20)
    page.locator(".uplot").nth(2).scroll_into_view_if_needed()  # the charts on screen
    # What uPlot drew: the y scale symmetric about 0 over the joint's residuals, and
    # several ticks written in mm (its own ticks left a lone "0").
    for chart in session.panels.tables.residuals.charts:
        uuid = chart._impl.uuid
        drawn = page.evaluate(
            "(id) => { const c = window.__viserTestpoints.uplots[id].chart;"
            " return [c.scales.y.min, c.scales.y.max, c.axes[1]._values]; }",
            uuid,
        )
        lo, hi, values = drawn
        _, r1, r2 = chart.data
        largest = max(abs(r1).max(), abs(r2).max())
        assert lo == -hi and largest <= hi <= MAX_OVERSHOOT * largest + 1e-12, (lo, hi, largest)
        assert len(values) >= 5 and "0" in values, values
    shot(page, "refinement_tables")
    open_tab(page, "View")
    page.get_by_role("checkbox", name="Axis uncertainty (2σ cones, exaggerated)").check()
    cones = session.controller.layers["uncertainty"]
    assert wait_for(lambda: cones.visible, timeout=10)
    name = f"{cones.handles['cone1'].name}"
    assert wait_for(
        lambda: page.evaluate(f"() => !!window.__viserMutable.nodeRefFromName[{name!r}]"),
        timeout=20,
    )
    settle(page)
    shot(page, "refinement_cones")

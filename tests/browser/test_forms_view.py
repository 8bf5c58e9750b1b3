"""The side-by-side view of the two DH conventions in a real browser (1400x900).

The Tables tab's Standard / Modified switch and "Both conventions' frames" are
driven through the page; the labels the page draws ("2 (std)" near axis 3, "2
(mod)" on axis 2...) must all be there and none may overlap (rectangles measured in
the page, as in test_teach). Screenshot: ``test-artifacts/forms_side_by_side.png``.
"""

from __future__ import annotations

from viewer_clients import wait_for

from tests.browser.pages import (
    choose,
    measure,
    open_page,
    open_tab,
    overlaps,
    panel_left,
    settle,
    shot,
)

UNCLUTTERED = ("Raw points", "Fitted circles / lines", "Common normals")
"""Layers switched off for the picture: the frames are the lesson."""


def show_side_by_side(page, session) -> None:
    """Through the page: the frames' lesson uncluttered, the whole robot framed, the
    table in modified DH, both conventions' frames drawn (the README's picture too)."""
    open_tab(page, "View")
    for label in UNCLUTTERED:
        page.get_by_role("checkbox", name=label).uncheck()
    assert wait_for(lambda: not session.state.view.layers["points"])
    page.get_by_role("button", name="Fit view").click()
    open_tab(page, "Tables")
    choose(page, session.panels.tables.dh_switch, "Modified")
    assert wait_for(lambda: session.state.view.dh == "modified")
    page.get_by_text("a_{i-1} (mm)").first.wait_for()  # the modified table's header
    page.get_by_role("checkbox", name="Both conventions' frames").check()
    assert wait_for(lambda: session.controller.forms_layer.has_content)
    page.mouse.move(10, 890)  # no tooltip over the panel


def test_side_by_side_labels_are_all_there_and_never_overlap(browser, app) -> None:
    page, session = open_page(browser, app)
    try:
        show_side_by_side(page, session)
        assert settle(page, session), "the labels are not laid out for the page's camera"
        ident = session.controller.computed.ident
        n = ident.table.n
        layer = session.controller.forms_layer
        origins = [p[:3, 3] for p in (*layer.standard_poses, *layer.modified_poses)]
        got = measure(page, session, origins)
        texts = " / ".join(lab["text"] for lab in got["labels"])
        for want in ("2 (std)", "2 (mod)", "F (mod)", f"{n - 1} (std)", "1 (mod)"):
            assert want in texts, texts
        assert overlaps(got["labels"]) == [], texts
        left = panel_left(page)
        x0, y0, _, y1 = got["canvas"]
        for lab in got["labels"]:
            r = lab["rect"]
            assert r[0] >= x0 and r[2] <= left and r[1] >= y0 and r[3] <= y1, lab
        shot(page, "forms_side_by_side")
    finally:
        page.close()


FIT_SLACK_PX = 1.0
"""Sub-pixel layout rounding: a table may end this far past its container."""

TABLES_JS = """() => [...document.querySelectorAll('table')]
  .filter((t) => t.getBoundingClientRect().width > 0)  // collapsed folders: not shown
  .map((t) => {
    const r = t.getBoundingClientRect();
    const box = t.parentElement;
    return {
      head: t.rows[0].innerText.replace(/\\s+/g, ' ').trim(),
      right: r.right,
      boxRight: box.getBoundingClientRect().right,
      boxWidth: box.clientWidth,
      boxScroll: box.scrollWidth,
    };
  })"""
"""Every table drawn in the page: its header row, where it ends, and its container's
width, visible and scrolled (a table wider than its container scrolls sideways)."""


def show_modified_comparison(page, session) -> None:
    """The Tables tab in modified DH, the nominal comparison scrolled into the panel."""
    open_tab(page, "Tables")
    choose(page, session.panels.tables.dh_switch, "Modified")
    assert wait_for(lambda: session.state.view.dh == "modified")
    lead = page.get_by_text("both in modified DH").first
    lead.wait_for()
    lead.evaluate("(el) => el.scrollIntoView({block: 'start'})")
    page.mouse.move(10, 890)  # no tooltip over the panel


def test_modified_comparison_fits_the_panel(browser, app) -> None:
    page, session = open_page(browser, app)
    try:
        show_modified_comparison(page, session)
        settle(page)
        tables = page.evaluate(TABLES_JS)
        heads = [t["head"] for t in tables]
        assert any(h.startswith("i Δa (mm) Δalpha (deg)") for h in heads), heads
        assert any(h.startswith("i type a_{i-1} (mm)") for h in heads), heads
        for t in tables:  # every table of the tab, the differences' and the nominal's too
            assert t["boxScroll"] <= t["boxWidth"] + FIT_SLACK_PX, t
            assert t["right"] <= t["boxRight"] + FIT_SLACK_PX, t
        shot(page, "forms_modified_comparison")
    finally:
        page.close()

"""Bursts of convention changes clicked in a real browser.

The race was seen in Chromium: 6 of 8 bursts of 30 changes in 0.6 s ended on
conventions other than the last chosen, once with a dropdown that disagreed with the
table. Here the page itself clicks the Conventions tab's "Parallel origin" dropdown
as a fast user does (open the menu, click an option, ~30 ms apart) while every
compute is slowed, so clicks land during recomputes and redraws. After every burst
the dropdown as shown in the DOM, the server's state and the DH table in the DOM must
all be the last choice's, the table checked against the library's own identification
under that choice. Screenshot: ``test-artifacts/burst_conventions.png``.

One dropdown only: viser 1.1.1's client sends every input's edits through ONE 50 ms
throttle holding one pending message, so a second input changed within 50 ms of the
first drops the first's pending value in the browser, before the server sees it (a
viser limit, not this race; edits of different inputs must be > 50 ms apart).
"""

from __future__ import annotations

import random
import time
from typing import Any

import numpy as np
import pytest
from viewer_clients import compute_afresh, human_rows, library_table, wait_for

from dhscope.identify.geometry.conventions import choices
from tests.browser.pages import open_page, open_tab, shot
from tests.browser.test_browser import dh_values

pytestmark = pytest.mark.slow  # (and browser, as every test of this folder)

FIELD = "parallel_origin"
"""The dropdown clicked: it moves d2 and d3 of the demo UR3, so the table tells the
choices apart."""
BURSTS = 3
CHANGES = 12
GAP_MS = 30
"""Clicks this far apart: well inside one compute, and a burst of 12 in ~0.4 s."""
SLOW_COMPUTE_SECONDS = 0.05
"""Every compute takes at least this, so that clicks overlap recomputes and redraws."""
SETTLE_SECONDS = 20.0
"""A burst's last identification and redraw reach the DOM well within this."""
STRAGGLER_SECONDS = 0.5
"""A late callback or redraw would have landed by then."""
SHOWN_HALF_STEP = 0.5e-4 * 1.001
"""The DOM table shows 4 decimals: within half a last digit of the truth."""

# One script call per burst: each Playwright call waits for the page's main thread,
# which software WebGL keeps busy, so a click per call cannot come 30 ms apart. The
# page opens the dropdown's menu (a click on its input) and clicks the option, both
# through the DOM, so Mantine and viser's client handle them as real clicks.
BURST_JS = """
async ([uuid, options, gapMs]) => {
  const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
  const missed = [];
  for (const option of options) {
    const start = performance.now();
    const input = document.querySelector(`[id='${uuid}']`);
    input.click();
    let target = null;
    for (let i = 0; i < 60 && target === null; i++) {
      await sleep(1);
      // The same input clicked again right after a choice may toggle its menu shut.
      if (i % 10 === 9) input.click();
      target = Array.from(document.querySelectorAll("[role='option']"))
        .find((o) => o.offsetParent !== null && o.textContent.trim() === option) ?? null;
    }
    if (target === null) { missed.push(option); document.body.click(); continue; }
    target.click();
    const left = gapMs - (performance.now() - start);
    if (left > 0) await sleep(left);
  }
  return missed;
}
"""

SHOWN_JS = "(uuid) => document.querySelector(`[id='${uuid}']`).value"


def test_a_clicked_burst_ends_on_the_last_choice(
    browser: Any, app: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    page, session = open_page(browser, app)
    try:
        compute_afresh(session, monkeypatch)
        computer = session.controller.computer
        original = computer.compute

        def slow(*args: Any) -> Any:
            time.sleep(SLOW_COMPUTE_SECONDS)
            return original(*args)

        computer.compute = slow  # type: ignore[method-assign]
        widget = session.panels.conventions.inputs[FIELD]
        uuid = widget._impl.uuid
        loaded = session.controller.computed.loaded
        truth = {o: human_rows(library_table(loaded, **{FIELD: o})) for o in choices(FIELD)}
        rng = random.Random(11)
        last = widget.value
        for burst in range(BURSTS):
            open_tab(page, "Rules")
            clicks = []
            for _ in range(CHANGES):
                last = rng.choice([o for o in choices(FIELD) if o != last])
                clicks.append(last)
            missed = page.evaluate(BURST_JS, [uuid, clicks, GAP_MS])
            assert not missed, f"burst {burst}: options not found in the menu: {missed}"

            def recorded() -> str:
                with session.state.lock:  # (the demo UR3 has a nominal)
                    return getattr(session.state.conventions.resolve(has_nominal=True), FIELD)

            def done(last: str = last) -> bool:
                computed = session.controller.computed
                return (
                    recorded() == last
                    and computed is not None
                    and getattr(computed.conventions, FIELD) == last
                    and not session.controller._run_lock.locked()
                )

            wait_for(done, timeout=SETTLE_SECONDS)
            time.sleep(STRAGGLER_SECONDS)
            assert recorded() == last, f"burst {burst}: chose {last}, the state has {recorded()}"
            assert widget.value == last, f"burst {burst}: the server's dropdown has {widget.value}"
            shown = page.evaluate(SHOWN_JS, uuid)
            assert shown == last, f"burst {burst}: chose {last}, the page's dropdown shows {shown}"

            def table_is(last: str = last) -> bool:
                values = dh_values(page)
                return values.shape == truth[last].shape and bool(
                    np.max(np.abs(values - truth[last])) <= SHOWN_HALF_STEP
                )

            assert wait_for(table_is, timeout=SETTLE_SECONDS, interval=0.2), (
                f"burst {burst}: the page's DH table is not {last}'s"
            )
        open_tab(page, "Rules")
        shot(page, "burst_conventions")
    finally:
        page.close()

"""Milliseconds from a click on a convention to the DH table changing in the browser's DOM.

Run from the repository root (needs /usr/bin/chromium and playwright)::

    python tests/benchmarks/bench_viewer_browser.py            # 20 changes
    python tests/benchmarks/bench_viewer_browser.py --changes 40

It serves the demo (UR3, simulated; refinement on, the default) on a free port, opens
it in headless Chromium at 1400x900, and first times the page's websocket opening to the
DH table's first cells in the DOM (the Tables tab is opened by the page script as soon
as it exists; goal 1.5 s, over ``--loads`` fresh pages, median). It then switches the
parallel-origin rule between ``paper`` (d2 = 112 mm) and
``previous-origin`` (d2 = 0) through its dropdown, as a user does. A capturing
listener in the page notes ``performance.now()`` at the pointer-down on the option;
a MutationObserver notes when the DH table's text next changes. Both clocks are the
page's own: the figure is what a user sees, websocket, server and rendering included.
The target: under 200 ms. Nothing is asserted; the figures are printed, with
the machine's load average (the machine may be shared: say it with every figure).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from viewer_clients import wait_for  # noqa: E402

from dhscope.app.viewer.app import ServeConfig, ViewerApp  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run"]
VERBOSE = False
TARGET_MS = 200.0
"""The target from the click to the table changing."""

FIRST_TABLE_TARGET_MS = 1500.0
"""The target from the page's connection to the demo's first DH table."""

FIRST_TABLE = """() => {
  // Before the page's own scripts: note when the page is connected (its "Connecting..."
  // gone and the GUI's tabs there: viser's websocket lives in a worker, out of reach)
  // and when the DH table first has cells with text.
  window.__connected = null;
  window.__firstTable = null;
  new MutationObserver(() => {
    if (window.__connected === null && document.querySelector("[role=tab]")
        && !document.body.innerText.includes("Connecting..."))
      window.__connected = performance.now();
    if (window.__firstTable === null) {
      const td = document.querySelector("table td");
      if (td && td.innerText.trim()) window.__firstTable = performance.now();
    }
  }).observe(document, {subtree: true, childList: true, characterData: true});
}"""

OPTIONS = ("paper", "previous-origin")
"""Alternated: each changes d2 by 112 mm, so every change moves the table."""

INSTALL = """() => {
  window.__tableChanged = null;
  window.__clicked = null;
  if (!window.__clickHook) {
    window.__clickHook = true;
    document.addEventListener("pointerdown", (e) => {
      const o = e.target.closest && e.target.closest("[role=option]");
      if (o) window.__clicked = performance.now();
    }, true);
  }
  // The cells' trimmed text: the marks a change puts on cells (and takes off 1.5 s
  // later) are no change of the table.
  const cells = () => Array.from(document.querySelector("table").querySelectorAll("td"))
    .map(td => td.innerText.trim()).join("|");
  const table = document.querySelector("table");
  const seen = cells();
  if (window.__observer) window.__observer.disconnect();  // one observer, this change's
  window.__observer = new MutationObserver(() => {
    if (window.__tableChanged === null && cells() !== seen)
      window.__tableChanged = performance.now();
  });
  window.__observer.observe(
    table.closest("div"), {subtree: true, childList: true, characterData: true});
}"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--changes", type=int, default=20)
    parser.add_argument("--loads", type=int, default=5)
    args = parser.parse_args()
    print(f"load average at the start: {_load()} (2 cores on this machine: {os.cpu_count()})")
    with served_demo() as (app, browser):
        first_table(browser, app.url, args.loads)
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.set_default_timeout(60_000)
        page.goto(f"{app.url}/?fixedDpr=1")
        page.wait_for_selector("canvas")
        assert wait_for(lambda: bool(app.sessions), timeout=60)
        session = next(iter(app.sessions.values()))
        assert wait_for(lambda: session.controller.computed is not None, timeout=60)
        widget = session.panels.conventions.inputs["parallel_origin"]
        page.get_by_role("tab", name="Tables").click()
        page.locator("table").first.wait_for()
        page.get_by_role("tab", name="Rules").click()
        times: list[float] = []
        early = 0
        for k in range(args.changes):
            option = OPTIONS[k % 2]
            page.evaluate(INSTALL)
            page.locator(f"[id='{widget._impl.uuid}']").click()
            page.get_by_role("option", name=option, exact=True).click()
            deadline = time.monotonic() + 10
            t1 = None
            while time.monotonic() < deadline:
                t0, t1 = page.evaluate("[window.__clicked, window.__tableChanged]")
                if t1 is not None:
                    break
                time.sleep(0.005)
            if t1 is None:
                print(f"  change {k}: the table did not change within 10 s")
                continue
            if t0 is None or t1 < t0:
                early += 1  # another update (not this click) changed the table
                continue
            times.append(t1 - t0)
            if VERBOSE:
                print(f"  {option}: clicked {t0:.0f}, table {t1:.0f}")
            assert wait_for(lambda o=option: widget.value == o)
            time.sleep(0.3)  # let the diagnosis and scene settle before the next click
        ordered = sorted(times)
        p90 = ordered[min(len(ordered) - 1, int(0.9 * len(ordered)))]
        print(
            f"click -> DH table changed in the DOM, {len(times)} changes: median "
            f"{statistics.median(times):.0f} ms, p90 {p90:.0f} ms, max {max(times):.0f} ms"
        )
        share = sum(t < TARGET_MS for t in times) / len(times)
        print(f"  under {TARGET_MS:.0f} ms: {share:.0%}; {early} discarded (changed early)")
        print(f"load average at the end: {_load()}")
    return 0


@contextlib.contextmanager
def served_demo() -> Iterator[tuple[ViewerApp, Any]]:
    """The demo served on a free port and a headless Chromium, both stopped after."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        app = ViewerApp(ServeConfig(port=0, sessions_dir=Path(tmp)))
        app.start()
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            yield app, browser
        finally:
            browser.close()
            app.stop()


def open_to_first_table(browser, url: str, *init_scripts: str) -> tuple[Any, Any, Any]:
    """A fresh 1400x900 page of the demo, its Tables tab clicked as soon as it exists,
    once its first DH table is in the DOM (or 60 s passed): the page, and the page
    clock at its connection and at the table (None if not seen). ``init_scripts`` run
    before the page's own, after FIRST_TABLE's observer."""
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.set_default_timeout(60_000)
    page.add_init_script(f"({FIRST_TABLE})()")
    for script in init_scripts:
        page.add_init_script(script)
    page.goto(f"{url}/?fixedDpr=1")
    # As soon as the GUI is there; no_wait_after: under load, waiting for "scheduled
    # navigations" after the click held it for a minute (there are none).
    page.get_by_role("tab", name="Tables").click(no_wait_after=True)
    deadline = time.monotonic() + 60
    opened = shown = None
    while time.monotonic() < deadline:
        opened, shown = page.evaluate("[window.__connected, window.__firstTable]")
        if shown is not None:
            break
        time.sleep(0.01)
    return page, opened, shown


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def first_table(browser, url: str, loads: int) -> None:
    """Fresh pages: the websocket's opening to the DH table's first cells (page clock)."""
    times = []
    for _ in range(loads):
        page, opened, shown = open_to_first_table(browser, url)
        page.close()
        if opened is None or shown is None:
            print("  a page showed no table within 60 s")
            continue
        times.append(shown - opened)
    if times:
        print(
            f"page connected -> first DH table in the DOM, {len(times)} fresh pages: median "
            f"{statistics.median(times):.0f} ms, max {max(times):.0f} ms "
            f"(goal {FIRST_TABLE_TARGET_MS:.0f} ms)"
        )


if __name__ == "__main__":
    sys.exit(main())

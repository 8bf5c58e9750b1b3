"""Bursts of convention changes, sent as a browser sends them (issue 11).

Browser edits reach viser's callbacks on a 32-thread pool, concurrently: before the
fix, 6 of 8 bursts of 30 changes in 0.6 s ended on conventions other than the last
chosen, once with a dropdown that disagreed with the table. Here a headless client
sends the GuiUpdateMessages over the websocket, exactly as a browser does, and every
burst must end on its last choice, with the dropdown, the state and the drawn table
agreeing.
"""

from __future__ import annotations

import random
import re
import time
from collections.abc import Iterator

import pytest
from viewer_clients import HeadlessClient, wait_for

from dhscope.app.viewer.app import ServeConfig, ViewerApp
from dhscope.identify.conventions import choices
from dhscope.identify.export import table_markdown

BURSTS = 8
CHANGES = 30
BURST_SECONDS = 0.6


@pytest.fixture
def app(tmp_path) -> Iterator[ViewerApp]:
    viewer = ViewerApp(ServeConfig(port=0, sessions_dir=tmp_path))
    viewer.start()
    yield viewer
    viewer.stop()


def test_the_last_choice_of_a_burst_wins(app: ViewerApp) -> None:
    tab = HeadlessClient(app.server)
    try:
        assert wait_for(
            lambda: (
                (s := app.session(tab.client_id)) is not None and s.controller.computed is not None
            )
        )
        session = app.session(tab.client_id)
        assert session is not None
        # Every change computed afresh (no cache of conventions seen before): each
        # update then takes ~20-60 ms, the window in which later edits pile up.
        session.controller.computer.cached = lambda *args: None  # type: ignore[method-assign]
        widgets = session.panels.conventions.inputs
        fields = ("parallel_origin", "sign_rule")
        rng = random.Random(7)
        for burst in range(BURSTS):
            last: dict[str, str] = {}
            for k in range(CHANGES):
                name = fields[k % 2]
                options = [o for o in choices(name) if o != last.get(name)]
                value = rng.choice(options)
                last[name] = value
                tab.send_update(widgets[name]._impl.uuid, value)
                time.sleep(BURST_SECONDS / CHANGES)

            def settled(last: dict[str, str] = last) -> bool:
                computed = session.controller.computed
                conv = computed.conventions
                return all(getattr(conv, n) == v for n, v in last.items()) and (
                    session.state.conventions == computed.choice
                )

            assert wait_for(settled, timeout=20), (
                f"burst {burst}: ended on {session.controller.computed.conventions} "
                f"after choosing {last}"
            )
            time.sleep(0.2)  # any straggler would land now
            assert settled(), f"burst {burst}: a late callback undid the last choice"
            computed = session.controller.computed
            for name, value in last.items():
                assert widgets[name].value == value, f"burst {burst}: {name} dropdown disagrees"
            # The cells a change moved are marked for a moment: the numbers are the table.
            shown = re.sub(r"</?mark>", "", session.panels.tables.dh_table.content)
            # (under the line that states the convention's formula)
            assert (
                table_markdown(
                    computed.ident.table,
                    warnings_by_row=computed.warnings_by_row or None,
                    std=computed.dh_std,  # refined: each cell reads value ± std
                )
                in shown
            ), f"burst {burst}: the table is not the last choice's"
    finally:
        tab.close()

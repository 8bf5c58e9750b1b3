"""Convention changes racing the tab's recompute and redraw.

Browser edits reach viser's callbacks on a 32-thread pool, concurrently with the
update that recomputes and redraws: before the fix, 6 of 8 bursts of 30 changes in
0.6 s ended on conventions other than the last chosen, once with a dropdown that
disagreed with the table. A headless client sends the GuiUpdateMessages over the
websocket, exactly as a browser does.

The races are windows of microseconds to milliseconds, so waiting for load to hit
them is a coin toss. Here each window is held open on purpose, the compute or the
redraw paused on a gate while the second choice arrives:

- ``compute``: the choice is recorded while the previous one is being computed;
- ``redraw``: it arrives while the previous one's scene is being drawn;
- ``queued``: viser stored the choice in the dropdown, but every pool thread is busy,
  so its callback has not run when the redraw comes;
- ``unstamped``: viser stored the value and not yet its timestamp (it writes them one
  after the other) when the redraw comes.

After each, the state, the dropdown and the table shown must be the last choice's
(the table checked against the library's own identification under that choice), and
no redraw may have pushed an older choice into the dropdown after the last one was
made. A burst test then sends fast alternating changes into a slowed compute.
"""

from __future__ import annotations

import asyncio
import random
import re
import threading
import time
import types
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
import viser._gui_api
from viewer_clients import (
    HeadlessClient,
    compute_afresh,
    connect_tab,
    human_rows,
    library_table,
    wait_for,
)

from dhscope.app.viewer.app import ClientSession, ServeConfig, ViewerApp
from dhscope.identify.geometry.conventions import choices

FIELD = "parallel_origin"
"""The dropdown raced: it moves d2 and d3 of the demo UR3 (its axes 2-3-4 are parallel),
so the tables of two choices tell them apart."""
FIRST, LAST = "paper", "previous-origin"
"""The earlier and the last choice of a window test (the demo starts on "nominal")."""
GATE_SECONDS = 10.0
"""Longest a held window stays open: only a broken test waits this long."""
RECORD_WAIT_SECONDS = 1.0
"""How long a window waits for the last choice to be recorded while the redraw is held:
the code before the fix records it in ~1 ms; the fixed one holds it until the redraw
ends (the wait then simply times out)."""
SETTLE_SECONDS = 5.0
"""Longest wait for the last choice to be recorded, computed and drawn (~0.1 s)."""
STRAGGLER_SECONDS = 0.3
"""After settling, a late callback or redraw would have landed by then."""
SHOWN_HALF_STEP = 0.5e-4 * 1.001
"""The DH table shows 4 decimals (mm, deg): a shown cell is within half a last digit
of the value (the 0.1 % for a value computed identically but rounded at the boundary)."""
DISTINCT_MM = 1.0
"""The two choices' tables differ by more than this somewhere (else the table check
could not tell them apart)."""
SLOW_COMPUTE_SECONDS = 0.05
"""Burst test: every compute takes at least this, so each burst overlaps several
recomputes and redraws whatever the machine's load."""
BURSTS = 4
CHANGES = 20
CHANGE_GAP_SECONDS = 0.02
"""Burst test: 20 changes 20 ms apart, alternating two dropdowns (30 in 0.6 s were reported)."""
BURST_FIELDS = ("parallel_origin", "sign_rule")
MIN_RACED = CHANGES // 4
"""Burst test: at least this many changes arrive while a compute runs (most do: the
controller computes back to back while changes keep coming), else the burst raced nothing."""


@pytest.fixture
def app(tmp_path) -> Iterator[ViewerApp]:
    """A server per test (not conftest's per module): the pool window fills viser's
    callback pool and must find it idle."""
    viewer = ViewerApp(ServeConfig(port=0, sessions_dir=tmp_path))
    viewer.start()
    yield viewer
    viewer.stop()


class Gate:
    """Holds the first call made after :meth:`arm` until :meth:`release`."""

    def __init__(self) -> None:
        self.armed = False
        self.entered = threading.Event()
        self._open = threading.Event()
        self._lock = threading.Lock()

    def arm(self) -> None:
        self.armed = True

    def hold(self) -> None:
        with self._lock:
            take, self.armed = self.armed, False
        if take:
            self.entered.set()
            self._open.wait(GATE_SECONDS)

    def release(self) -> None:
        self._open.set()


def wrap(before: Callable[[], None], fn: Callable[..., Any]) -> Callable[..., Any]:
    def wrapped(*args: Any, **kwargs: Any) -> Any:
        before()
        return fn(*args, **kwargs)

    return wrapped


def connect(
    app: ViewerApp, monkeypatch: pytest.MonkeyPatch
) -> tuple[HeadlessClient, ClientSession]:
    """A tab whose every convention change is computed afresh (no cache of any kind)."""
    tab, session = connect_tab(app)
    compute_afresh(session, monkeypatch)
    return tab, session


def settled(session: ClientSession) -> bool:
    """No update running or pending, and the one drawn is the state's choice, diagnosed."""
    controller = session.controller
    computed = controller.computed
    if computed is None or computed.diagnoses is None:
        return False
    if controller._pending or controller._run_lock.locked():
        return False
    with session.state.lock:
        return session.state.conventions == computed.choice


def shown_table(session: ClientSession) -> np.ndarray:
    """The numbers of the DH table in the Tables tab (a cell reads "value" or "value ± std")."""
    text = re.sub(r"</?mark>|\*\*", "", session.panels.tables.dh_table.content)
    rows = []
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0].isdigit():
            rows.append([float(c.split("±")[0]) for c in cells[2:6]])
    return np.array(rows)


def assert_shows(session: ClientSession, expected: dict[str, str], what: str) -> None:
    """State, dropdowns and the table shown are the choice ``expected``."""

    def recorded() -> dict[str, object]:
        with session.state.lock:  # (the demo UR3 has a nominal)
            resolved = session.state.conventions.resolve(has_nominal=True)
        return {n: getattr(resolved, n) for n in expected}

    # Callbacks may still wait in viser's pool: give the right end time to arrive (a
    # wrong one costs these seconds), then time for a straggler to undo it.
    wait_for(lambda: settled(session) and recorded() == expected, timeout=SETTLE_SECONDS)
    time.sleep(STRAGGLER_SECONDS)  # (the flash of the moved cells may redraw meanwhile)
    assert wait_for(lambda: settled(session), timeout=30), f"{what}: never settled"
    ended = recorded()
    assert ended == expected, f"{what}: the state ended on {ended}"
    widgets = session.panels.conventions.inputs
    dropdowns = {n: widgets[n].value for n in expected}
    assert dropdowns == expected, f"{what}: the dropdowns show {dropdowns}"
    shown, truth = (
        shown_table(session),
        human_rows(library_table(session.controller.computed.loaded, **expected)),
    )
    assert shown.shape == truth.shape, f"{what}: the table shown has {shown.shape} cells"
    worst = float(np.max(np.abs(shown - truth)))
    assert worst <= SHOWN_HALF_STEP, f"{what}: the table shown is {worst:.4f} off the choice's"


def program_writes(handle: Any) -> list[Any]:
    """Values the server assigns to ``handle`` from now on (viser calls its callbacks
    synchronously, without a client, for the program's own assignments)."""
    log: list[Any] = []

    @handle.on_update
    def _(event: Any) -> None:
        if event.client is None:
            log.append(handle.value)

    return log


class BusyPool:
    """Every thread of viser's callback pool but ``spare`` busy until :meth:`release`:
    a callback submitted meanwhile waits in the queue, as under load."""

    def __init__(self, app: ViewerApp, spare: int) -> None:
        executor = app.server._thread_executor
        count = executor._max_workers - spare
        self._open = threading.Event()
        started = threading.Semaphore(0)

        def block() -> None:
            started.release()
            self._open.wait(GATE_SECONDS)

        for _ in range(count):
            executor.submit(block)
        for _ in range(count):
            assert started.acquire(timeout=GATE_SECONDS), "viser's pool did not fill"

    def release(self) -> None:
        self._open.set()


class UnstampedClock:
    """Holds viser's GUI message handler between storing an edit's value and stamping it
    (it calls ``time.time()`` in between, on the event loop), once armed."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.gate = Gate()
        real = viser._gui_api.time
        gate = self.gate

        def stamp() -> float:
            try:
                asyncio.get_running_loop()  # the handler, not a handle made on a thread
            except RuntimeError:
                return real.time()
            gate.hold()
            return real.time()

        shim = types.SimpleNamespace(
            **{k: getattr(real, k) for k in dir(real) if not k.startswith("__")}
        )
        shim.time = stamp
        monkeypatch.setattr(viser._gui_api, "time", shim)


WINDOWS = ("compute", "redraw", "queued", "unstamped")


@pytest.mark.parametrize("window", WINDOWS)
def test_a_choice_made_in_a_race_window_wins(
    app: ViewerApp, monkeypatch: pytest.MonkeyPatch, window: str
) -> None:
    tab, session = connect(app, monkeypatch)
    try:
        controller = session.controller
        dropdown = session.panels.conventions.inputs[FIELD]
        uuid = dropdown._impl.uuid
        first = human_rows(library_table(session.controller.computed.loaded, **{FIELD: FIRST}))
        last = human_rows(library_table(session.controller.computed.loaded, **{FIELD: LAST}))
        assert np.max(np.abs(first - last)) > DISTINCT_MM, "the choices give the same table"

        compute_gate, draw_gate = Gate(), Gate()
        computer = controller.computer
        computer.compute = wrap(compute_gate.hold, computer.compute)  # type: ignore[method-assign]
        controller.layers.update = wrap(draw_gate.hold, controller.layers.update)  # type: ignore[method-assign]
        held = draw_gate if window == "redraw" else compute_gate
        clock = UnstampedClock(monkeypatch) if window == "unstamped" else None
        updates = controller.updates

        held.arm()
        tab.send_update(uuid, FIRST)
        assert held.entered.wait(GATE_SECONDS), f"the first choice's {window} never ran"
        pool = BusyPool(app, spare=1) if window == "queued" else None  # 1: the held update
        if clock is not None:
            clock.gate.arm()
        writes = program_writes(dropdown)
        tab.send_update(uuid, LAST)
        assert wait_for(lambda: dropdown.value == LAST, timeout=GATE_SECONDS)
        writes.clear()  # from here on the dropdown's value is the user's last choice
        if window in ("compute", "redraw"):
            wait_for(
                lambda: session.state.conventions.resolve(has_nominal=True).parallel_origin == LAST,
                timeout=RECORD_WAIT_SECONDS,
            )
        held.release()
        if window in ("queued", "unstamped"):  # the held update redraws, then the edit goes on
            assert wait_for(lambda: controller.updates > updates, timeout=GATE_SECONDS)
            drawn = controller.updates
            if pool is not None:
                pool.release()
            if clock is not None:
                clock.gate.release()
            # The edit's callback runs now and asks for an update (whatever it recorded).
            assert wait_for(lambda: controller.updates > drawn, timeout=GATE_SECONDS)

        assert_shows(session, {FIELD: LAST}, window)
        stale = [v for v in writes if v != LAST]
        assert not stale, f"{window}: a redraw put {stale} back into the dropdown"
    finally:
        tab.close()


def test_the_last_choice_of_a_burst_wins(app: ViewerApp, monkeypatch: pytest.MonkeyPatch) -> None:
    tab, session = connect(app, monkeypatch)
    try:
        computer = session.controller.computer
        original = computer.compute
        computing: list[tuple[float, float]] = []  # (start, end) of every compute

        def slow(*args: Any) -> Any:
            start = time.monotonic()
            time.sleep(SLOW_COMPUTE_SECONDS)
            try:
                return original(*args)
            finally:
                computing.append((start, time.monotonic()))

        computer.compute = slow  # type: ignore[method-assign]
        widgets = session.panels.conventions.inputs
        rng = random.Random(7)
        for burst in range(BURSTS):
            sent: list[float] = []
            last = {n: widgets[n].value for n in BURST_FIELDS}
            for k in range(CHANGES):
                name = BURST_FIELDS[k % len(BURST_FIELDS)]
                last[name] = rng.choice([o for o in choices(name) if o != last[name]])
                sent.append(time.monotonic())
                tab.send_update(widgets[name]._impl.uuid, last[name])
                time.sleep(CHANGE_GAP_SECONDS)
            assert_shows(session, last, f"burst {burst}")
            raced = sum(any(a < t < b for a, b in computing) for t in sent)
            assert raced >= MIN_RACED, f"burst {burst}: only {raced} changes came during a compute"
    finally:
        tab.close()


def test_a_layer_toggled_while_the_diagnosis_runs_stays_toggled(
    app: ViewerApp, monkeypatch: pytest.MonkeyPatch
) -> None:
    """After a redraw the diagnosis is computed, then drawn with the layer checkboxes;
    a checkbox the user toggles meanwhile must not be set back by that late draw."""
    from dhscope.app.viewer import demo_cache

    tab, session = connect(app, monkeypatch)
    try:
        box = session.panels.layers.checkboxes["points"]
        assert box.value is True
        gate = Gate()
        monkeypatch.setattr(demo_cache, "diagnose", wrap(gate.hold, demo_cache.diagnose))
        gate.arm()
        tab.send_update(session.panels.conventions.inputs[FIELD]._impl.uuid, FIRST)
        assert gate.entered.wait(GATE_SECONDS), "the new choice was never diagnosed"
        writes = program_writes(box)
        tab.send_update(box._impl.uuid, False)
        assert wait_for(lambda: session.state.view.layers.get("points") is False)
        gate.release()
        assert wait_for(lambda: settled(session), timeout=30)
        time.sleep(STRAGGLER_SECONDS)
        assert box.value is False and session.state.view.layers["points"] is False
        stale = [v for v in writes if v is not False]
        assert not stale, f"the diagnosis's draw put {stale} back into the checkbox"
        assert not session.controller.layers["points"].visible
    finally:
        tab.close()

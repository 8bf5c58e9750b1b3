"""The stepper's player: a thread that advances the step and phase while "Play" is on.

It only writes :class:`~app.viewer.state.ViewState` (under the state's lock) and asks
the controller to update, as a user moving the Motion slider would.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from dhscope.app.viewer.state import SessionState
from dhscope.app.viewer.tabs.step import PHASE_MAX

PLAY_INTERVAL = 1 / 30
"""Seconds between animation frames while the stepper plays (30 fps)."""

MOTION_SECONDS = 1.2
"""Seconds each elementary motion (theta, d, a, alpha) takes while playing: slow
enough for a newcomer to follow which parameter is moving."""

STEP_HOLD_SECONDS = 2.0
"""Seconds a step's pair, common normal and ghosts are shown before its motions
play: time to read which relation the axes are in."""


class StepPlayer:
    """Plays the construction of one tab.

    Args:
        state: The tab's state.
        step_count: Steps of the construction drawn now (None: nothing loaded).
        request_update: The controller's update.
        closed: Whether the tab is gone.
    """

    def __init__(
        self,
        state: SessionState,
        step_count: Callable[[], int | None],
        request_update: Callable[[], None],
        closed: Callable[[], bool],
    ) -> None:
        self._state = state
        self._count = step_count
        self._update = request_update
        self._closed = closed
        self._thread: threading.Thread | None = None
        self._hold_until = 0.0

    def start(self) -> None:
        """Play from the current step (no-op when already playing)."""
        if self._thread is not None and self._thread.is_alive():
            return
        self._hold_until = time.perf_counter() + STEP_HOLD_SECONDS
        self._thread = threading.Thread(target=self._run, name="dhscope-stepper", daemon=True)
        self._thread.start()

    def join(self, timeout: float = 1.0) -> None:
        """Wait for the thread to end (after ``playing`` went off or the tab closed)."""
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=timeout)

    def _run(self) -> None:
        last = time.perf_counter()
        while True:
            time.sleep(PLAY_INTERVAL)
            now = time.perf_counter()
            dt, last = now - last, now
            count = self._count()
            with self._state.lock:
                view = self._state.view
                if self._closed() or not view.playing or count is None:
                    return
                if now >= self._hold_until:
                    view.phase += dt / MOTION_SECONDS
                if view.phase >= PHASE_MAX:
                    if view.step + 1 >= count:
                        view.phase, view.playing = PHASE_MAX, False
                    else:
                        view.step, view.phase = view.step + 1, 0.0
                        self._hold_until = now + STEP_HOLD_SECONDS
            self._update()


__all__ = ["MOTION_SECONDS", "PLAY_INTERVAL", "STEP_HOLD_SECONDS", "StepPlayer"]

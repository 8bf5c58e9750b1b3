"""Playback of the Step tab: a thread that advances the step and phase while "Play" is on.

It only writes :class:`~app.viewer.state.ViewState` (under the state's lock) and asks
the controller to update, as a user moving the Motion slider would.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from dhscope.app.viewer.state import SessionState
from dhscope.app.viewer.step_schedule import (
    MOTION_SECONDS,
    STEP_HOLD_SECONDS,
    ModifiedPlaySchedule,
    PlaySchedule,
)
from dhscope.identify.identification import Identification

PLAY_INTERVAL = 1 / 30
"""Seconds between animation frames while the stepper plays (30 fps)."""


class PlaybackThread:
    """Plays the construction of one tab.

    Args:
        state: The tab's state.
        step_count: The identification drawn now (None: nothing loaded); the
            schedule of its motions (:class:`~app.viewer.step_schedule.PlaySchedule`) skips those
            of zero size.
        request_update: The controller's update.
        closed: Whether the tab is gone.
    """

    def __init__(
        self,
        state: SessionState,
        step_count: Callable[[], Identification | None],
        request_update: Callable[[], None],
        closed: Callable[[], bool],
    ) -> None:
        self._state = state
        self._count = step_count
        self._update = request_update
        self._closed = closed
        self._thread: threading.Thread | None = None
        self._standard = PlaySchedule()
        self._modified = ModifiedPlaySchedule()
        """Times the modified construction (view.dh == "modified")."""

    def _for(self, dh: str) -> PlaySchedule:
        return self._modified if dh == "modified" else self._standard

    def start(self) -> None:
        """Play from the current step (no-op when already playing)."""
        if self._thread is not None and self._thread.is_alive():
            return
        ident = self._count()
        if ident is not None:
            with self._state.lock:
                step, phase = self._state.view.step, self._state.view.phase
                schedule = self._for(self._state.view.dh)
            if phase <= 0.0:
                schedule.start(ident, step)
        self._thread = threading.Thread(target=self._run, name="dhscope-stepper", daemon=True)
        self._thread.start()

    def join(self, timeout: float = 1.0) -> None:
        """Wait for the thread to end (after ``playing`` went off or the tab closed)."""
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=timeout)

    def _run(self) -> None:
        last_tick = time.perf_counter()
        while True:
            time.sleep(PLAY_INTERVAL)
            now = time.perf_counter()
            dt, last_tick = now - last_tick, now
            ident = self._count()
            with self._state.lock:
                view = self._state.view
                if self._closed() or not view.playing or ident is None:
                    return
                schedule = self._for(view.dh)
                schedule.speed = view.speed
                last_step = schedule.steps(ident) - 1
                view.step, view.phase, view.playing = schedule.tick(
                    ident, min(view.step, last_step), view.phase, dt
                )
            self._update()


__all__ = ["MOTION_SECONDS", "PLAY_INTERVAL", "STEP_HOLD_SECONDS", "PlaybackThread"]

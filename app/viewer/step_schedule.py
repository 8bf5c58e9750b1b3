"""When Play moves which step and motion: the playback schedule of both constructions.

:class:`PlaySchedule` advances (step, phase) by a time step, holding a step a moment
before its motions and skipping motions of zero size; :class:`ModifiedPlaySchedule`
plays the modified construction's steps and motions. Pure: the thread that calls
them is :class:`~app.viewer.step_playback.PlaybackThread`.
"""

from __future__ import annotations

import math

from dhscope.app.viewer.modified_step_model import modified_motion_sizes, modified_step_count
from dhscope.app.viewer.step_model import PHASE_MAX, motion_sizes, next_motion, step_count
from dhscope.identify.pipeline import Identification

MOTION_SECONDS = 1.2
"""Seconds each elementary motion takes at speed 1: slow enough for a newcomer to
follow which parameter is moving."""

STEP_HOLD_SECONDS = 1.5
"""Seconds at speed 1 a step's pair and normal are shown before its motions play
(steps without motion are not held: nothing moves on step 0)."""


class PlaySchedule:
    """Play: advances (step, phase) in time, skipping motions of zero size.

    Args:
        speed: Playback speed (1: a motion takes :data:`MOTION_SECONDS`).
    """

    def __init__(self, speed: float = 1.0) -> None:
        self.speed = float(speed)
        """Playback speed factor (> 0)."""
        self._hold = 0.0

    def start(self, ident: Identification, step: int) -> None:
        """Begin playing at ``step`` (held a moment when it has motions)."""
        self._hold = STEP_HOLD_SECONDS if self._next(ident, step, 0.0) is not None else 0.0

    def steps(self, ident: Identification) -> int:
        """Steps to play (a subclass plays another construction)."""
        return step_count(ident)

    def _next(self, ident: Identification, step: int, phase: float) -> float | None:
        """Where the next motion of size > 0 starts (a subclass: other motions)."""
        return next_motion(motion_sizes(ident, step), phase)

    def tick(
        self, ident: Identification, step: int, phase: float, dt: float
    ) -> tuple[int, float, bool]:
        """(step, phase, still playing) after ``dt`` seconds."""
        count = self.steps(ident)
        speed = max(self.speed, 1e-3)
        budget = dt * speed
        while True:
            if self._hold > 0:
                used = min(self._hold, budget)
                self._hold -= used
                budget -= used
                if self._hold > 0:
                    return step, phase, True
            start = self._next(ident, step, phase)
            if start is None:  # nothing (more) moves here: on to the next step
                if step + 1 >= count:
                    return step, PHASE_MAX, False
                step, phase = step + 1, 0.0
                self.start(ident, step)
                if budget <= 0:
                    return step, phase, True
                continue
            phase = start
            k = math.floor(phase + 1e-12)
            room = (k + 1 - phase) * MOTION_SECONDS
            if budget < room:
                return step, phase + budget / MOTION_SECONDS, True
            budget -= room
            phase = float(k + 1)


class ModifiedPlaySchedule(PlaySchedule):
    """The schedule of the modified construction: Craig's motions, n + 2 steps."""

    def steps(self, ident: Identification) -> int:
        return modified_step_count(ident)

    def _next(self, ident: Identification, step: int, phase: float) -> float | None:
        return next_motion(modified_motion_sizes(ident, step), phase)


__all__ = ["MOTION_SECONDS", "STEP_HOLD_SECONDS", "ModifiedPlaySchedule", "PlaySchedule"]

"""The hang guard itself: it stops a block that runs away, and lets a quick one be."""

from __future__ import annotations

import signal
import time

import pytest

from tests.hang_guard import Hung, no_hang


def test_a_runaway_loop_is_stopped() -> None:
    start = time.perf_counter()
    bound = no_hang("spinning", seconds=0.2)
    with pytest.raises(Hung, match=r"spinning: still running after 0\.2 s"), bound:
        while True:
            pass
    assert time.perf_counter() - start < 10.0


def test_a_refusal_after_the_bound_still_counts_as_hung() -> None:
    with pytest.raises(Hung, match="took"), no_hang("a slow C call", seconds=0.05):
        time.sleep(0.01)
        # Stand-in for C code that ignores the alarm: the alarm is cleared here
        # by a nested guard, so only the elapsed check can catch it.
        with no_hang("inner", seconds=60):
            time.sleep(0.1)
        raise ValueError("refused")


def test_a_quick_block_passes_and_restores_the_alarm() -> None:
    with no_hang("quick"):
        pass
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)

"""A hang guard for hostile inputs: a bound on blow-ups, not a speed goal.

Hostile files (an alias bomb, a regex that backtracks, a 400,000-deep YAML list) are
dangerous when their cost explodes: minutes, gigabytes, or forever. The tests that feed
them assert the one-line refusal and run under :func:`no_hang`, whose bound is far above
any honest cost even on a loaded machine, so it fails only on an explosion. How fast the
refusals are is measured, not asserted: ``python tests/benchmarks/bench_hostile.py``.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager

HANG_GUARD_S = 30.0
"""Wall-clock bound (s). Every refusal takes under 1 s on a quiet machine (the benchmark);
at a load of 20 on two cores that becomes ~10 s. An exponential blow-up takes minutes."""


class Hung(AssertionError):
    """The guarded block ran past :data:`HANG_GUARD_S`."""


@contextmanager
def no_hang(what: str, seconds: float = HANG_GUARD_S) -> Iterator[None]:
    """Fail when the block runs longer than ``seconds`` (interrupted by SIGALRM where
    Python code runs; a long C call is caught when it returns).

    Args:
        what: What the block does, for the failure message.
        seconds: The bound.
    """

    fired = False

    def on_alarm(signum: int, frame: object) -> None:
        nonlocal fired
        fired = True
        raise Hung(f"{what}: still running after {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    start = time.perf_counter()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        elapsed = time.perf_counter() - start
        # Also when the block raised (a refusal, as expected): a refusal that came
        # after a blow-up is still a blow-up.
        if elapsed > seconds and not fired:
            raise Hung(f"{what}: took {elapsed:.1f} s (bound {seconds:g} s)")

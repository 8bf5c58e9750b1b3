"""One BLAS thread while the identification runs: its matrices are tiny.

The identification's linear algebra works on matrices of tens of rows (the
refinement's normal matrix is ~45 x 45; covariances, eigen-decompositions of 3 x 3
scatter matrices). OpenBLAS nevertheless wakes its whole thread pool for each call,
and on a loaded machine (more busy threads than cores, as under a viewer serving
several tabs) every call then waits for threads to be scheduled: a 45 x 45 ``eigh``
measured 27 ms with the default pool against 0.2 ms on one thread, which made a
convention change with refinement on take ~380 ms instead of ~40 ms. Results are the
same up to rounding (the same algorithm, without the parallel split).

:func:`single_blas_thread` holds the limit while any caller is inside (a count, so
concurrent viewer callbacks do not restore the pool under each other) and restores
what was there when the last one leaves.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

_lock = threading.Lock()
_inside = 0
_restore: Any = None
_controller: Any = None


def _get_controller() -> Any:
    """threadpoolctl's controller, built once (it inspects the loaded libraries: ~1 ms)."""
    global _controller
    if _controller is None:
        from threadpoolctl import ThreadpoolController

        _controller = ThreadpoolController()
    return _controller


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the body with BLAS limited to one thread (re-entrant, thread-safe)."""
    global _inside, _restore
    with _lock:
        if _inside == 0:
            _restore = _get_controller().limit(limits=1, user_api="blas")
        _inside += 1
    try:
        yield
    finally:
        with _lock:
            _inside -= 1
            if _inside == 0 and _restore is not None:
                _restore.restore_original_limits()
                _restore = None


__all__ = ["single_blas_thread"]

"""Work the caller does not wait for yet, in a forked child on the other core.

The identification is one Python thread: numpy's small-array work holds the GIL, so two
threads of it run no faster than one (the held-out validation beside the refinement
in a thread measured 1.5-1.8 s against 1.3 s serial). A forked child shares the
parent's memory copy-on-write, starts in about a millisecond and needs nothing
pickled but its result, so independent work (the refinement's held-out validation)
runs on a second core while the parent goes on.

Forking is safe only where no other thread exists: a thread holding a lock at the
fork (an allocator's, a library's) would leave it held forever in the child. So
:func:`start` forks only on Linux (see :func:`may_fork`), when the process has one
thread (the command line, which also holds the BLAS pool to one thread before numpy
loads), and never in a worker of a process pool (its siblings already have the other
cores); anywhere else (the viewer's threads, a notebook's) the work runs right there,
in the caller. The result is the same either way: the same function on the same
inputs, its value pickled back. If the child dies without a result, the parent runs
the work itself. Set ``DHSCOPE_NO_FORK=1`` to keep everything in one process.

A forked child's CPU time is not the parent's: :func:`cpu_seconds` counts both, for
whoever measures what an identification costs.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import pickle
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any, Generic, TypeVar

T = TypeVar("T")

NO_FORK_VARIABLE = "DHSCOPE_NO_FORK"
"""Set (to anything but empty or ``0``) to run :func:`start`'s work in the caller."""


def may_fork() -> bool:
    """True where a fork is safe and useful: a Linux process with one thread and
    another core, not a pool's worker, not switched off by ``DHSCOPE_NO_FORK``.
    Linux only: on macOS the system's libraries (Accelerate, libdispatch) are not
    fork-safe even in one thread, which is why Python made ``spawn`` its default there."""
    return (
        sys.platform.startswith("linux")
        and hasattr(os, "fork")
        and os.environ.get(NO_FORK_VARIABLE, "") in ("", "0")
        and (os.cpu_count() or 1) > 1
        and threading.active_count() == 1
        and multiprocessing.parent_process() is None
    )


class Pending(Generic[T]):
    """A call started by :func:`start`: :meth:`result` waits for its value."""

    def __init__(self, fn: Callable[..., T], args: tuple[Any, ...], kwargs: dict[str, Any]):
        self._fn, self._args, self._kwargs = fn, args, kwargs
        self._pid: int | None = None
        self._read: int | None = None
        if may_fork():
            self._fork()

    def _fork(self) -> None:
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: compute, send, leave without running the parent's exit code
            os.close(read)
            code = 0
            try:
                try:
                    payload = pickle.dumps((True, self._call()))
                except BaseException as exc:  # re-raised in the parent
                    payload = pickle.dumps((False, exc))
                with os.fdopen(write, "wb") as pipe:
                    pipe.write(payload)
            except BaseException:  # unpicklable: the parent computes it
                code = 1
            finally:
                os._exit(code)
        os.close(write)
        self._pid, self._read = pid, read

    def _call(self) -> T:
        return self._fn(*self._args, **self._kwargs)

    @property
    def forked(self) -> bool:
        """Whether the work runs in a child (else :meth:`result` runs it)."""
        return self._pid is not None

    def result(self) -> T:
        """The call's value (its exception raised here), computed in the caller when
        it was not forked or the child gave no answer."""
        if self._read is None:
            return self._call()
        with os.fdopen(self._read, "rb") as pipe:
            payload = pipe.read()
        self._read = None
        self._reap()
        try:
            ok, value = pickle.loads(payload)
        except Exception:  # no answer: a killed or failed child
            return self._call()
        if not ok:
            raise value
        return value

    def cancel(self) -> None:
        """Stop the child, if any, without its result (the caller no longer needs it)."""
        if self._pid is not None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self._pid, signal.SIGKILL)
        if self._read is not None:
            os.close(self._read)
            self._read = None
        self._reap()

    def _reap(self) -> None:
        if self._pid is not None:
            with contextlib.suppress(ChildProcessError):
                os.waitpid(self._pid, 0)
            self._pid = None

    def __del__(self) -> None:
        if sys.meta_path is not None:  # not at interpreter shutdown
            self.cancel()


def cpu_seconds() -> float:
    """CPU seconds (user and system) of this process and of the children it has waited
    for: a forked part's work is the caller's cost too (``time.process_time`` leaves it
    out)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def start(fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> Pending[T]:
    """``fn(*args, **kwargs)``, in a forked child where :func:`may_fork` allows, else
    later in the caller: either way :meth:`Pending.result` returns its value."""
    return Pending(fn, args, kwargs)


__all__ = ["NO_FORK_VARIABLE", "Pending", "cpu_seconds", "may_fork", "start"]

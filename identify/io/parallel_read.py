"""Reading a recording's files side by side: one threshold and one pool for every reader.

The point-file readers (:mod:`dhscope.identify.io.readers`) and the tracker-format readers
(:mod:`dhscope.identify.io.formats`) both read a recording's files with this, so the two
agree on when a pool pays and on which error is reported.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TypeVar

PARALLEL_READ_BYTES: int = 16 * 2**20
"""Recordings larger than this (all files) are read on a thread pool; below it,
threads cost more than they save."""

Parsed = TypeVar("Parsed")
"""What one file reads as (points, a take)."""


def read_side_by_side(
    read: Callable[[str | Path], Parsed], sources: Sequence[str | Path]
) -> list[Parsed]:
    """``read`` of every source, several at once when the files are large.

    Arrow parses without the GIL, so the files are parsed side by side on this pool
    (dhscope's own: Arrow's is not used, see :mod:`dhscope.identify.io.formats.binary`); the
    Python-parsed formats merely take turns. Errors are those of the first bad file in
    joint order, as in a sequential read.
    """
    sizes = [_size_or_zero(s) for s in sources]
    if len(sources) < 2 or sum(sizes) < PARALLEL_READ_BYTES:
        return [read(s) for s in sources]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        futures = [pool.submit(read, s) for s in sources]
        return [f.result() for f in futures]


def _size_or_zero(source: str | Path) -> int:
    try:
        return os.stat(source).st_size
    except (OSError, ValueError):
        return 0  # the read reports it


__all__ = ["PARALLEL_READ_BYTES", "read_side_by_side"]

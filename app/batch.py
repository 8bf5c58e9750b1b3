"""``dhscope identify --batch SRC1 SRC2 ...``: many recordings, one JSON line each.

Each SOURCE is a recording of its own (a folder, a ``recording.yaml`` or a ``.urdf``),
identified with the same options. Output is JSON Lines, in the order of the sources:
the identification's JSON document with a leading ``"source"`` key, or, for a source
that fails, ``{"source": ..., "error": "<the one-line message>"}``. The exit status is
the number of failures, capped at :data:`MAX_EXIT_STATUS`.

``--jobs N`` identifies on a pool of N processes: one identification is milliseconds
of numpy plus the parse, so a fleet of thousands of robots fits one machine. Workers
start from a clean server process (``forkserver``), not from a copy of this one.

How one source is identified is the caller's (:mod:`app.cmd_identify` passes its own
function, a module-level one so that workers can unpickle it): this module knows only
the batch.
"""

from __future__ import annotations

import argparse
import copy
import json
import multiprocessing
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import IO, Any

from dhscope.identify.errors import InputError

MAX_EXIT_STATUS = 125
"""Largest failure count returned: 126 and above mean "not executable", "not found"
and "killed by a signal" to shells."""

CHUNK_SOURCES = 4
"""Sources handed to a worker at a time: fewer round trips, still balanced."""

Document = Callable[[argparse.Namespace], dict[str, Any]]
"""The JSON document of the identification the options ask for (one source)."""


def batch_line(args: argparse.Namespace, source: str, document: Document) -> tuple[bool, str]:
    """One source's JSON line (no newline), and whether it succeeded. Never raises:
    one bad recording must not stop a fleet."""
    one = copy.copy(args)
    one.sources = [source]
    try:
        doc = {"source": source, **document(one)}
        return True, json.dumps(doc, allow_nan=False)
    except InputError as exc:
        return False, json.dumps({"source": source, "error": str(exc)})
    except OSError as exc:
        problem = f"{exc.filename or source}: {exc.strerror or exc}"
        return False, json.dumps({"source": source, "error": problem})
    except Exception as exc:  # a bug in dhscope: said, and the batch goes on
        problem = f"internal error: {type(exc).__name__}: {exc}"
        return False, json.dumps({"source": source, "error": problem})


def _batch_chunk(
    args: argparse.Namespace, sources: list[str], document: Document
) -> list[tuple[bool, str]]:
    return [batch_line(args, s, document) for s in sources]


def batch_lines(args: argparse.Namespace, document: Document) -> Iterator[tuple[bool, str]]:
    """(ok, JSON line) per source, in order, on ``args.jobs`` processes."""
    sources = list(args.sources)
    jobs = min(int(args.jobs), len(sources))
    if jobs <= 1:
        for source in sources:
            yield batch_line(args, source, document)
        return
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    chunks = [sources[i : i + CHUNK_SOURCES] for i in range(0, len(sources), CHUNK_SOURCES)]
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        for results in pool.map(
            _batch_chunk, [args] * len(chunks), chunks, [document] * len(chunks)
        ):
            yield from results


def run_batch(args: argparse.Namespace, document: Document) -> int:
    """Write the JSON lines (stdout or ``--output``), one source's ``document`` each; the
    exit status counts failures."""
    if args.format not in ("text", "json"):  # text: the default, not asked for
        raise InputError(f"--batch writes JSON lines, not {args.format}", "--format")
    out: IO[str] = args.output.open("w") if args.output else sys.stdout
    failures = 0
    try:
        for ok, line in batch_lines(args, document):
            failures += not ok
            out.write(line + "\n")
            out.flush()  # a long batch shows progress line by line
    finally:
        if args.output:
            out.close()
    return min(failures, MAX_EXIT_STATUS)


__all__ = ["MAX_EXIT_STATUS", "batch_line", "batch_lines", "run_batch"]

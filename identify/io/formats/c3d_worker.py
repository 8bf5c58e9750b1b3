"""Run ezc3d on one C3D file in a child process with a memory limit (run as a script).

ezc3d is C++: a damaged parameter section can make it allocate gigabytes
(``std::bad_alloc`` after the machine swapped), loop for ever or crash, which in the
server would take every tab down. So :mod:`.c3d` runs it here, as
``python -P c3d_worker.py IN OUT LIMIT``: the address space is capped at ``LIMIT``
bytes (an allocation past it fails in the child), and the parent kills the child
after a time limit. The child imports nothing from dhscope; it is given the parent's
import path (``PYTHONPATH``), so it finds ezc3d wherever the parent did.

Output: an ``.npz`` (no pickles) with ``points`` (4, markers, frames), optional
``residuals``, and the strings ``labels``, ``units``, ``rate``, ``y_screen``. Exit
status 0; :data:`READ_FAILED` with ezc3d's message on stderr when it refuses the file.
"""

from __future__ import annotations

import resource
import sys
from typing import Any

READ_FAILED = 3
"""Exit status: ezc3d raised (its one-line message is on stderr)."""


def _values(params: dict[str, Any], name: str) -> list[str]:
    """A POINT parameter's values as strings ([] when absent)."""
    return [str(v) for v in params.get(name, {}).get("value", [])]


def main(argv: list[str]) -> int:
    """Read ``argv[1]`` with ezc3d and write what the reader needs to ``argv[2]``."""
    source, out, limit = argv[1], argv[2], int(argv[3])
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)  # a process may lower its limit, never raise it
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        import ezc3d
        import numpy as np
    except ImportError as exc:
        print(f"reading C3D needs the ezc3d package ({exc.name})", file=sys.stderr)
        return READ_FAILED

    try:
        c3d = ezc3d.c3d(source)
        params = c3d["parameters"]["POINT"]
        points = np.asarray(c3d["data"]["points"], dtype=float)
        meta = c3d["data"].get("meta_points", {}) or {}
        extra: dict[str, Any] = {}
        if meta.get("residuals") is not None:
            extra["residuals"] = np.asarray(meta["residuals"], dtype=float)
        np.savez(
            out,
            points=points,
            labels=np.array([s.strip() for s in _values(params, "LABELS")], dtype=str),
            units=np.array(_values(params, "UNITS")[:1], dtype=str),
            rate=np.array(_values(params, "RATE")[:1], dtype=str),
            y_screen=np.array(_values(params, "Y_SCREEN")[:1], dtype=str),
            **extra,
        )
    except (RuntimeError, OSError, ValueError, IndexError, KeyError, MemoryError) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        if isinstance(exc, MemoryError) or "bad_alloc" in text:
            text = "it needs more memory than a file this size may"
        print(text[:200], file=sys.stderr)
        return READ_FAILED
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

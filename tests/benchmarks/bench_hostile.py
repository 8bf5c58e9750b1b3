"""Timings of the refusals of hostile input (prints, asserts nothing).

The tests feed the same cases (tests/test_readers.py ``PATHOLOGICAL`` and its deep YAML
nestings, tests/test_robots.py ``BAD``, tests/test_sessions.py
``HOSTILE``, tests/test_urdf.py ``HOSTILE``, the binary bombs of
tests/test_input_budget.py) and assert the one-line refusal under a
hang guard (tests/hang_guard.py); how quickly each is refused is measured here.
Goal: every case refused in under 1 s on a quiet 2-core machine.

Run from the repository root: ``python tests/benchmarks/bench_hostile.py``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from dhscope.app.sessions import load_session
from dhscope.identify.errors import InputError
from dhscope.identify.io.formats import read_take
from dhscope.identify.io.formats.c3d import read_c3d
from dhscope.identify.io.readers import parse_points, read_recording
from dhscope.identify.io.robots import load_robot
from dhscope.identify.io.urdf import load_chain
from tests import test_readers, test_robots, test_sessions, test_urdf

GOAL_S = 1.0
"""Every refusal within this on a quiet machine."""


def refusal_time(call: Callable[[], object]) -> float:
    """Seconds until ``call`` raises :class:`InputError` (it must)."""
    start = time.perf_counter()
    try:
        call()
    except InputError:
        return time.perf_counter() - start
    raise SystemExit("a hostile case was accepted: the tests should say so too")


def cases(folder: Path) -> dict[str, Callable[[], object]]:
    """Each hostile case as a call that must be refused."""
    out: dict[str, Callable[[], object]] = {}
    for name, text in test_readers.PATHOLOGICAL.items():
        out[f"csv {name}"] = lambda text=text: parse_points(text.encode(), "evil.csv")
    rec = folder / "rec"
    rec.mkdir()
    for label, deep in (("list", "[" * 400_000 + "]" * 400_000), ("map", "{a: " * 200_000)):
        path = folder / f"deep_{label}" / "recording.yaml"
        path.parent.mkdir()
        path.write_text("joints: " + deep + "\n")
        out[f"recording.yaml nested {label}"] = lambda p=path.parent: read_recording([p])
    for name, (data, _message) in test_robots.BAD.items():
        path = folder / f"robot_{name}.yaml"
        path.write_bytes(data)
        out[f"robot {name}"] = lambda path=path: load_robot(path)
    for name, data in test_sessions.HOSTILE.items():
        out[f"session {name}"] = lambda data=data, name=name: load_session(data, name=name)
    for name, (data, _message) in test_urdf.HOSTILE.items():
        out[f"urdf {name}"] = lambda data=data: load_chain(data, name="evil.urdf")
    out.update(_binary_bombs(folder))
    return out


def _binary_bombs(folder: Path) -> dict[str, Callable[[], object]]:
    """The binary recordings that declare far more than they hold
    (tests/test_input_budget.py), and a C3D whose parameters made ezc3d allocate
    until bad_alloc (refused by its child process)."""
    import random

    from tests import test_input_budget as budget

    parquet, feather, npy = folder / "b.parquet", folder / "b.feather", folder / "b.npy"
    budget._parquet_bomb(parquet, 300)
    budget._feather_bomb(feather, 200)
    npy.write_bytes(budget._npy_with_shape(b"(1000000000000, 3)"))
    c3d = bytearray(budget._c3d(folder))
    rng, section = random.Random(17), (c3d[0] - 1) * 512
    at = rng.randrange(section + 4, section + 512 * c3d[section + 2] - 16)
    c3d[at : at + 16] = bytes(rng.randrange(256) for _ in range(16))
    return {
        "parquet 300 M constant rows": lambda: read_take(parquet, max_bytes=2**30),
        "feather 200 M constant rows": lambda: read_take(feather, max_bytes=2**30),
        "npy header 1e12 rows": lambda: read_take(npy, max_bytes=2**30),
        "c3d parameter section bad_alloc (child)": lambda: read_c3d(bytes(c3d), "evil.c3d"),
    }


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        timed = {name: refusal_time(call) for name, call in cases(Path(tmp)).items()}
    width = max(map(len, timed))
    for name, seconds in sorted(timed.items(), key=lambda item: -item[1]):
        print(f"{name:<{width}}  {seconds * 1e3:9.1f} ms")
    slowest = max(timed.values())
    print(
        f"{len(timed)} cases; slowest {slowest * 1e3:.0f} ms "
        f"({'within' if slowest < GOAL_S else 'OVER'} the {GOAL_S:g} s goal); "
        f"load average {os.getloadavg()[0]:.1f}"
    )


if __name__ == "__main__":
    main()

"""Benchmark: parse and identify 7 joints x 1k, 10k, 100k and 1M samples.

Goals (issue #2): 7 x 1M samples read and identified in under 2 s on this
machine; identification alone linear in samples and under 50 ms at 7 x 100k.
Run: ``python tests/benchmarks/bench_identify.py`` (prints figures, asserts nothing).
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from dhscope.identify.conventions import resolve_conventions
from dhscope.identify.dh import DHTable
from dhscope.identify.pipeline import fit_axes, identify
from dhscope.identify.readers import read_recording
from tests.synthetic import sweep, tracked_point_local

SIZES = (1_000, 10_000, 100_000, 1_000_000)
REPEATS = 3
"""Best of this many runs is reported (the machine has other work)."""

KUKA = DHTable.from_array(
    [
        [0, -math.pi / 2, 0.34, 0],
        [0, math.pi / 2, 0, 0],
        [0, math.pi / 2, 0.4, 0],
        [0, -math.pi / 2, 0, 0],
        [0, -math.pi / 2, 0.4, 0],
        [0, math.pi / 2, 0, 0],
        [0, 0, 0.126, 0],
    ],
    "RRRRRRR",
)


def best(fn, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    home = np.radians([90, -90, 0, -90, 0, 90, 0])
    point = tracked_point_local(KUKA, home)
    conv = resolve_conventions()
    print(
        f"{'samples/joint':>14} {'parse (s)':>10} {'identify (ms)':>14} "
        f"{'reuse fits (ms)':>16} {'total (s)':>10} {'MB':>7}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for n in SIZES:
            rec = sweep(KUKA, home, point, samples=n, noise=5e-5)
            folder = Path(tmp) / str(n)
            folder.mkdir()
            t = np.arange(n) * 1e-3
            for j, jr in enumerate(rec.joints, start=1):
                np.savetxt(
                    folder / f"j{j}.csv", np.column_stack([t, jr.points]), fmt="%.6f", delimiter=","
                )
            size_mb = sum(f.stat().st_size for f in folder.iterdir()) / 1e6
            loaded = read_recording([folder])
            parse = best(lambda folder=folder: read_recording([folder]), 1 if n >= 1e6 else REPEATS)
            ident_t = best(
                lambda loaded=loaded: identify(loaded, KUKA.joint_types, conv, home=home)
            )
            fits = fit_axes(loaded, KUKA.joint_types, conv)
            frames_t = best(
                lambda loaded=loaded, fits=fits: identify(
                    loaded, KUKA.joint_types, conv, home=home, fits=fits
                )
            )
            print(
                f"{n:>14,} {parse:>10.3f} {ident_t * 1e3:>14.2f} {frames_t * 1e3:>16.2f} "
                f"{parse + ident_t:>10.3f} {size_mb:>7.1f}"
            )
    print(
        "(identify = fits + frames + table; the last column but one is parse + identify;"
        " 'reuse fits': frames and table only, fits reused — a convention change)"
    )


if __name__ == "__main__":
    main()

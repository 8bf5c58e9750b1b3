"""Binary recordings against text: Parquet and .npy vs CSV, 7 joints x 1M samples.

Run from the repository root (prints, asserts nothing)::

    python tests/benchmarks/bench_formats.py               # 7 x 1M samples
    python tests/benchmarks/bench_formats.py --rows 100000 # quick

Writes 7 files per format (``t,x,y,z`` in metres: CSV ``%.6f`` as the paper's
simulator, Parquet with float64 columns, .npy float64), then prints the best of a
few runs of :func:`~identify.readers.read_recording` on each set, and the same for
one Motive CSV take of 7M samples split into nothing (the reader alone).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from dhscope.identify.readers import read_recording

JOINTS = 7
"""Files per set (a 7-joint arm)."""

REPEATS = 3
"""Runs per timing; the best is printed."""


def _table(rows: int, joint: int) -> np.ndarray:
    angle = np.linspace(-1.5, 1.5, rows) + joint
    t = np.arange(rows) * 0.005
    return np.column_stack([t, 0.4 * np.cos(angle), 0.4 * np.sin(angle), np.full(rows, 0.3)])


def _best(run: Callable[[], object]) -> float:
    best = float("inf")
    for _ in range(REPEATS):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=1_000_000, help="samples per joint")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="dhscope-bench-formats-"))
    try:
        sets: dict[str, list[Path]] = {"csv": [], "parquet": [], "npy": []}
        for j in range(JOINTS):
            table = _table(args.rows, j)
            csv = folder / f"j{j + 1}.csv"
            np.savetxt(csv, table, fmt="%.6f", delimiter=",")
            sets["csv"].append(csv)
            parquet = folder / f"j{j + 1}.parquet"
            columns = {k: table[:, i] for i, k in enumerate("txyz")}
            pq.write_table(pa.table(columns, metadata={"units": "m"}), parquet)
            sets["parquet"].append(parquet)
            npy = folder / f"j{j + 1}.npy"
            np.save(npy, table)
            sets["npy"].append(npy)
        print(f"{JOINTS} joints x {args.rows:,} samples, read_recording, best of {REPEATS}")
        base = None
        for name, paths in sets.items():
            size = sum(p.stat().st_size for p in paths) / 2**20
            seconds = _best(lambda paths=paths: read_recording(paths, units="m"))
            base = base or seconds
            print(
                f"  {name:8s} {size:8.1f} MiB  {seconds:7.3f} s  "
                f"({base / seconds:5.1f}x faster than CSV)"
            )
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()

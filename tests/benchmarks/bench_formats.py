"""Binary recordings against text: Parquet, Feather and .npy vs CSV, 7 joints x 1M samples.

Run from the repository root (prints, asserts nothing)::

    python tests/benchmarks/bench_formats.py               # 7 x 1M samples
    python tests/benchmarks/bench_formats.py --rows 100000 # quick

The same points in every format: ``t,x,y,z`` in metres, a 0.4 m arc with 0.05 mm
tracker noise on every coordinate (a noiseless arc with a constant ``z`` compresses
to almost nothing and would flatter the compressed formats). Written as exporters
write them: CSV ``%.6f`` (micrometres, as the paper's simulator); Parquet with
pyarrow's defaults, which are also ``pandas.DataFrame.to_parquet``'s (snappy,
dictionary encoding tried then plain, 1Mi-row groups), and uncompressed; Feather
with its defaults (lz4) and uncompressed; ``.npy`` float64.

Prints, best of a few runs, wall-clock and CPU time (all threads; less disturbed by
other work on a shared machine than wall-clock), each with its ratio against CSV:

- ``recording``: :func:`~identify.readers.read_recording` on the 7 files, which
  reads large files side by side on the readers' pool (text and binary alike);
- ``one file``: the same on one file (one thread: what the format costs);
- ``decode``: the bare library call on that file (``pyarrow`` read of all columns,
  one thread; ``np.load``), the floor dhscope's reading sits on (CPU), and its ratio
  against dhscope's CSV read of the same file (CPU): the most any reader of that
  format could reach on one thread.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.feather as feather
import pyarrow.parquet as pq

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from dhscope.identify.io.readers import read_recording

JOINTS = 7
"""Files per set (a 7-joint arm)."""

REPEATS = 5
"""Runs per timing; the best is printed (the machine is shared: the best run is the
one least disturbed)."""

NOISE_M = 5e-5
"""Tracker noise (m, 1 sigma) on each coordinate: a good optical tracker's."""


def _table(rows: int, joint: int, rng: np.random.Generator) -> np.ndarray:
    angle = np.linspace(-1.5, 1.5, rows) + joint
    t = np.arange(rows) * 0.005
    xyz = np.column_stack([0.4 * np.cos(angle), 0.4 * np.sin(angle), np.full(rows, 0.3)])
    return np.column_stack([t, xyz + rng.normal(0.0, NOISE_M, xyz.shape)])


def _best(run: Callable[[], object]) -> tuple[float, float]:
    """Best wall-clock and best CPU time (all threads) of a few runs, s."""
    wall = cpu = float("inf")
    for _ in range(REPEATS):
        start, start_cpu = time.perf_counter(), time.process_time()
        run()
        wall = min(wall, time.perf_counter() - start)
        cpu = min(cpu, time.process_time() - start_cpu)
    return wall, cpu


def _write(folder: Path, rows: int) -> dict[str, list[Path]]:
    """Every set: name -> the 7 files."""
    sets: dict[str, list[Path]] = {
        k: [] for k in ("csv", "parquet", "parquet-none", "feather", "feather-none", "npy")
    }
    rng = np.random.default_rng(7)
    for j in range(JOINTS):
        table = _table(rows, j, rng)
        arrow = pa.table({k: table[:, i] for i, k in enumerate("txyz")}, metadata={"units": "m"})
        stem = folder / f"j{j + 1}"
        np.savetxt(f"{stem}.csv", table, fmt="%.6f", delimiter=",")
        pq.write_table(arrow, f"{stem}.parquet")  # pyarrow's (and pandas') defaults
        pq.write_table(arrow, f"{stem}-none.parquet", compression="none")
        feather.write_feather(arrow, f"{stem}.feather")  # lz4
        feather.write_feather(arrow, f"{stem}-none.feather", compression="uncompressed")
        np.save(f"{stem}.npy", table)
        for name in sets:
            kind, _, none = name.partition("-")
            sets[name].append(Path(f"{stem}{'-none' if none else ''}.{kind}"))
    return sets


def _decode(path: Path) -> object:
    """The bare library read of a whole file on one thread (the floor)."""
    if path.suffix == ".parquet":
        return pq.read_table(path, memory_map=True, use_threads=False, pre_buffer=False)
    if path.suffix == ".feather":
        return feather.read_table(path, memory_map=True, use_threads=False)
    return np.load(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=1_000_000, help="samples per joint")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="dhscope-bench-formats-"))
    try:
        sets = _write(folder, args.rows)
        print(
            f"{JOINTS} joints x {args.rows:,} samples t,x,y,z, best of {REPEATS}, "
            f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}"
        )
        print(
            f"  {'format':13s} {'MiB':>6s} | {'recording':>9s} {'vs CSV':>6s} {'CPU':>7s} "
            f"{'vs CSV':>6s} | {'one file':>8s} {'vs CSV':>6s} {'CPU':>7s} {'vs CSV':>6s} | "
            f"{'decode CPU':>10s} {'vs CSV':>6s}"
        )
        base: tuple[float, float, float, float] | None = None
        for name, paths in sets.items():
            size = sum(p.stat().st_size for p in paths) / 2**20
            every = _best(lambda paths=paths: read_recording(paths, units="m"))
            one = _best(lambda path=paths[0]: read_recording([path], units="m"))
            base = base or (*every, *one)
            floor = ""
            if name != "csv":
                bare = _best(lambda p=paths[0]: _decode(p))[1]
                floor = f"{bare:8.3f} s {base[3] / max(bare, 1e-4):5.1f}x"
            print(
                f"  {name:13s} {size:6.1f} | {every[0]:7.3f} s {base[0] / every[0]:5.1f}x "
                f"{every[1]:5.3f} s {base[1] / every[1]:5.1f}x | {one[0]:6.3f} s "
                f"{base[2] / one[0]:5.1f}x {one[1]:5.3f} s {base[3] / one[1]:5.1f}x | {floor}"
            )
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()

"""Timings of :mod:`identify.readers` on synthetic recordings (prints, asserts nothing).

Run from the repository root::

    python tests/benchmarks/bench_parse.py            # 1k .. 1M rows, and the 7 x 1M goal
    python tests/benchmarks/bench_parse.py --max-rows 10000   # quick

It writes ``t,x,y,z`` files (``%.6f``, like the paper's simulator recordings) of 1k, 10k,
100k and 1M rows into a temporary folder and prints the best of a few runs of
:func:`~identify.readers.read_points_file` for each size, then some variants at the
largest size (other formats, and the careful path that names a bad last line), then
:func:`~identify.readers.read_recording` of a folder of 7 such files: the project's goal
is 7 x 1M samples read and identified in under 2 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.readers import read_points_file, read_recording

SIZES: tuple[int, ...] = (1_000, 10_000, 100_000, 1_000_000)
"""Rows of the synthetic files."""

JOINTS: int = 7
"""Files in the whole-recording run (a 7-joint arm, as KUKA and SAWYER)."""

SAMPLE_PERIOD_S: float = 0.05
"""Time step of the synthetic ``t`` column (the paper's simulator wrote 20 Hz)."""

RADIUS_M: float = 0.4
"""Radius of the synthetic circle (a typical reach, in metres)."""


def _circle(n_rows: int) -> np.ndarray:
    angle = np.linspace(-1.5, 1.5, n_rows)
    t = np.arange(n_rows) * SAMPLE_PERIOD_S
    return np.column_stack(
        [t, RADIUS_M * np.cos(angle), RADIUS_M * np.sin(angle), np.full(n_rows, 0.3)]
    )


def _write(path: Path, table: np.ndarray, fmt: str = "%.6f", delimiter: str = ",") -> Path:
    np.savetxt(path, table, fmt=fmt, delimiter=delimiter)
    return path


def _best(run: Callable[[], object], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def _expect_error(path: Path) -> Callable[[], None]:
    def run() -> None:
        try:
            read_points_file(path)
        except RecordingError:
            return
        raise AssertionError(f"{path} should have been refused")

    return run


def main(argv: Sequence[str] | None = None) -> None:
    """Generate the files, time the reader and print one line per measurement."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-rows", type=int, default=SIZES[-1], help="largest file size")
    parser.add_argument("--repeats", type=int, default=3, help="runs per timing (best kept)")
    args = parser.parse_args(argv)
    sizes = [n for n in SIZES if n <= args.max_rows] or [args.max_rows]
    with tempfile.TemporaryDirectory(prefix="bench_parse_") as tmp:
        root = Path(tmp)
        print(f"numpy {np.__version__}; best of {args.repeats} runs")
        print("read_points_file, t,x,y,z with ',' (%.6f):")
        for n_rows in sizes:
            path = _write(root / f"t4_{n_rows}.csv", _circle(n_rows))
            seconds = _best(lambda p=path: read_points_file(p), args.repeats)
            mb = path.stat().st_size / 1e6
            print(
                f"  {n_rows:>9,} rows {mb:7.1f} MB  {seconds * 1e3:8.1f} ms"
                f"  ({seconds / n_rows * 1e9:6.0f} ns/row, {mb / seconds:6.1f} MB/s)"
            )

        n_rows = sizes[-1]
        table = _circle(n_rows)
        variants = {
            "x,y,z (3 columns)": _write(root / "v3.csv", table[:, 1:]),
            "t;x;y;z (';')": _write(root / "v_semi.csv", table, delimiter=";"),
            "t x y z (tabs)": _write(root / "v_tab.csv", table, delimiter="\t"),
            "t,x,y,z,q (8 columns, 17 digits)": _write(
                root / "v8.log",
                np.column_stack([table, table[:, 1:], np.ones(len(table))]),
                fmt="%.17g",
            ),
        }
        crlf = root / "v_crlf.csv"
        crlf.write_bytes((root / f"t4_{n_rows}.csv").read_bytes().replace(b"\n", b"\r\n"))
        variants["t,x,y,z CRLF"] = crlf
        flat = root / "v_flat.txt"
        flat.write_text(", ".join(f"{v:.3f}" for v in (table[:, 1:] * 1000).ravel()) + "\n")
        variants["one line of mm triples"] = flat
        blank = root / "v_blank.csv"
        text = (root / f"t4_{n_rows}.csv").read_text()
        blank.write_text(text.replace("\n", "\n  \n", 1))
        variants["whitespace-only line 2 (careful path)"] = blank
        print(f"variants at {n_rows:,} rows:")
        for label, path in variants.items():
            seconds = _best(lambda p=path: read_points_file(p), args.repeats)
            print(f"  {label:40} {seconds * 1e3:8.1f} ms")

        bad = root / "bad_last.csv"
        bad.write_text(text + "1.0,2.0,x,4.0\n")
        seconds = _best(_expect_error(bad), args.repeats)
        print(f"  {'refusal, bad value on the last line':40} {seconds * 1e3:8.1f} ms")

        folder = root / "arm"
        folder.mkdir()
        for joint in range(1, JOINTS + 1):
            shutil.copyfile(root / f"t4_{n_rows}.csv", folder / f"j{joint}.csv")
        seconds = _best(lambda: read_recording([folder]), args.repeats)
        print(f"read_recording, {JOINTS} files x {n_rows:,} rows: {seconds * 1e3:.0f} ms")
        files = sorted(folder.iterdir())
        for workers in (1, 2):

            def pooled(n: int = workers) -> None:
                with ThreadPoolExecutor(n) as pool:
                    list(pool.map(read_points_file, files))

            seconds = _best(pooled, args.repeats)
            print(f"read_points_file x {JOINTS} in {workers} thread(s): {seconds * 1e3:.0f} ms")
        print("(np.loadtxt holds the GIL: compare the two lines above)")


if __name__ == "__main__":
    main()

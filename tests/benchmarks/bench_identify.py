"""Benchmark: where ``dhscope identify`` spends its time, and how it compares to the floor.

Prints three tables (asserts nothing):

1. Start-up: ``dhscope --help``, ``dhscope identify --help`` and an argument error,
   against a bare ``python -c pass`` (median wall-clock time of 7 runs each).
2. Throughput against the floor: ``dhscope identify`` on 7 joints x 200k
   samples (t,x,y,z text, ~50 MB), as a whole process, against a bare process reading
   the same files with pyarrow's CSV reader (``import pyarrow.csv; read_csv(...)`` each
   file, default settings). Median of 5 interleaved runs; goal: ratio <= 1.25.
3. Batch (a fleet): ``dhscope identify --batch`` on :data:`FLEET` simulated UR3
   recordings (6 joints x :data:`FLEET_SAMPLES` samples, noise 0.05 mm), with
   ``--jobs 1`` and ``--jobs 2``: seconds per robot, whole command included.
4. Stages, in a fresh process per size (so that imports are real): import, parse, fit,
   frames (frames + table + warnings, fits reused), refinement (slot: not yet
   implemented), report (the JSON document), for 7 joints x 1k .. 1M samples.

Run: ``python tests/benchmarks/bench_identify.py [--quick]`` (``--quick``: sizes up to
100k, 3 runs, a quarter of the fleet). The machine is shared: figures vary by ~20 % from run to run.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from dhscope.app.cli import BLAS_THREADS_VARIABLES  # noqa: E402
from dhscope.identify.dh import DHTable  # noqa: E402
from tests.synthetic import sweep, tracked_point_local  # noqa: E402

SIZES = (1_000, 10_000, 100_000, 1_000_000)
THROUGHPUT_SAMPLES = 200_000
"""Samples per joint of the throughput comparison (the issue's 7 x 200k)."""

FLEET = 200
"""Recordings in the batch benchmark."""

FLEET_SAMPLES = 500
"""Samples per joint of each fleet recording (the paper's recordings have 240-370)."""

STARTUP_RUNS = 7
THROUGHPUT_RUNS = 5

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
HOME = np.radians([90, -90, 0, -90, 0, 90, 0])

DHSCOPE = [sys.executable, "-m", "dhscope"]
"""The CLI as a fresh process (the console script runs the same ``main``)."""

BARE_ARROW = """
import sys
import pyarrow.csv as csv
for path in sys.argv[1:]:
    csv.read_csv(path)
"""
"""The floor: a bare process reading the files with pyarrow's CSV reader."""

STAGES = """
import json, sys, time
t0 = time.perf_counter()
import numpy as np
from dhscope.identify.conventions import resolve_conventions
from dhscope.identify.pipeline import fit_axes, identify
from dhscope.identify.readers import read_recording
from dhscope.identify.report import to_document
t1 = time.perf_counter()
rec = read_recording([sys.argv[1]])
t2 = time.perf_counter()
conv = resolve_conventions()
fits = fit_axes(rec, rec.n_joints * "R", conv)
t3 = time.perf_counter()
home = np.array([m.home for m in rec.meta]) if rec.meta else None
ident = identify(rec, rec.n_joints * "R", conv, home=home, fits=fits)
t4 = time.perf_counter()
# Refinement slot (helper `refine`): time the refinement of `ident` here, as
# t_refine = time.perf_counter() after it; until then it is reported as not run.
t5 = t4
text = json.dumps(to_document(ident))
t6 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "parse": t2 - t1, "fit": t3 - t2, "frames": t4 - t3,
                  "refine": None if t5 == t4 else t5 - t4, "report": t6 - t5}))
"""
"""One identification, stage by stage, in a fresh process (imports included)."""


def wall(cmd: list[str], **kw) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False, **kw)
    return time.perf_counter() - t0


def write_recording(folder: Path, samples: int) -> float:
    """7 joints x ``samples`` as j1.csv..j7.csv (t,x,y,z, 6 decimals); returns MB."""
    folder.mkdir(parents=True, exist_ok=True)
    rec = sweep(KUKA, HOME, tracked_point_local(KUKA, HOME), samples=samples, noise=5e-5)
    t = np.arange(samples) * 1e-3
    for j, jr in enumerate(rec.joints, start=1):
        np.savetxt(folder / f"j{j}.csv", np.column_stack([t, jr.points]), fmt="%.6f", delimiter=",")
    return sum(f.stat().st_size for f in folder.iterdir()) / 1e6


def startup(runs: int) -> None:
    print("Start-up (median of", runs, "runs, wall clock)")
    cases = {
        "python -c pass (floor)": [sys.executable, "-c", "pass"],
        "dhscope --help": [*DHSCOPE, "--help"],
        "dhscope identify --help": [*DHSCOPE, "identify", "--help"],
        "dhscope identify x --angle-tol -5": [*DHSCOPE, "identify", "x", "--angle-tol", "-5"],
    }
    for label, cmd in cases.items():
        ms = statistics.median(wall(cmd) for _ in range(runs)) * 1e3
        print(f"  {label:<36} {ms:6.0f} ms")


def throughput(tmp: Path, runs: int) -> None:
    folder = tmp / "throughput"
    mb = write_recording(folder, THROUGHPUT_SAMPLES)
    files = sorted(str(p) for p in folder.glob("j*.csv"))
    bare, ours = [], []
    for _ in range(runs):  # interleaved: both see the same machine load
        bare.append(wall([sys.executable, "-c", BARE_ARROW, *files]))
        ours.append(wall([*DHSCOPE, "identify", str(folder), "--format", "json"]))
    b, o = statistics.median(bare), statistics.median(ours)
    print(f"\nThroughput: 7 joints x {THROUGHPUT_SAMPLES:,} samples ({mb:.0f} MB of text)")
    print(f"  bare pyarrow read_csv, whole process   {b:6.3f} s")
    print(f"  dhscope identify, whole process        {o:6.3f} s")
    print(f"  ratio                                  {o / b:6.2f}  (goal <= 1.25)")


def batch(tmp: Path, fleet: int) -> None:
    from dhscope.identify.robots import load_robot
    from dhscope.identify.simulate import simulate, write_recording

    ur3 = load_robot("ur3")
    folders = []
    for k in range(fleet):
        folder = tmp / "fleet" / f"robot{k:04d}"
        write_recording(simulate(ur3, samples=FLEET_SAMPLES, noise=5e-5, seed=k), folder)
        folders.append(str(folder))
    print(f"\nBatch: {fleet} UR3 recordings (6 joints x {FLEET_SAMPLES} samples)")
    for jobs in (1, 2):
        cmd = [*DHSCOPE, "identify", "--batch", "--jobs", str(jobs), *folders]
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, check=False)
        seconds = time.perf_counter() - t0
        lines = out.stdout.count("\n")
        print(
            f"  --jobs {jobs}: {seconds:6.2f} s, {seconds / fleet * 1e3:5.1f} ms per robot"
            f"  ({lines} lines, exit {out.returncode};"
            f" {3600 / (seconds / fleet):,.0f} robots an hour)"
        )


def stages(tmp: Path, sizes: tuple[int, ...]) -> None:
    print("\nStages of one identification, fresh process per size (s)")
    names = ("import", "parse", "fit", "frames", "refine", "report")
    print(f"  {'samples/joint':>13} " + " ".join(f"{n:>8}" for n in names) + f" {'MB':>7}")
    for n in sizes:
        folder = tmp / str(n)
        mb = write_recording(folder, n)
        out = subprocess.run(
            [sys.executable, "-c", STAGES, str(folder)],
            capture_output=True,
            text=True,
            check=True,
            cwd=REPO,
            env={**os.environ, **dict.fromkeys(BLAS_THREADS_VARIABLES, "1")},  # as the CLI
        )
        t = json.loads(out.stdout)
        cells = " ".join(f"{'-':>8}" if t[k] is None else f"{t[k]:8.3f}" for k in names)
        print(f"  {n:>13,} {cells} {mb:7.1f}")
    print(
        "  (import: numpy, pyarrow and the library; frames: frames, table and warnings with the"
        " fits reused;\n   refine: not yet implemented; report: the JSON document)"
    )


def main() -> None:
    quick = "--quick" in sys.argv
    with tempfile.TemporaryDirectory() as tmp:
        startup(3 if quick else STARTUP_RUNS)
        throughput(Path(tmp), 3 if quick else THROUGHPUT_RUNS)
        batch(Path(tmp), FLEET // 4 if quick else FLEET)
        stages(Path(tmp), SIZES[:3] if quick else SIZES)


if __name__ == "__main__":
    main()

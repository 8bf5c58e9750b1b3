"""Benchmark: where ``dhscope identify`` spends its time, and how it compares to the floor.

Prints four tables (asserts nothing), each with the machine's load average (the machine
may be shared: a figure means little without it):

1. Start-up: ``dhscope --help``, ``dhscope identify --help`` and an argument error,
   against a bare ``python -c pass`` (median wall-clock time of 7 runs each).
2. Throughput against the parse floor, measured as ``../shared/bench/identify_floor.py``
   measures it (the team's acceptance check): ``dhscope identify FOLDER --joint-types
   RRRRRRR --home ...`` (refinement on, the text report; and ``--format json``) on
   7 joints x 200k samples (t,x,y,z text, ~50 MB), as a whole process, against a
   process that imports numpy and pyarrow, reads the 7 files with pyarrow's CSV reader
   (column names generated, default threads) and makes the (N, 3) arrays. Alternated,
   median of 5; goal: ratio <= 1.25.
3. Batch (a fleet): ``dhscope identify --batch`` on :data:`FLEET` simulated UR3
   recordings (6 joints x :data:`FLEET_SAMPLES` samples, noise 0.05 mm), with
   ``--jobs 1`` and ``--jobs 2``: seconds per robot, whole command included.
4. Size sweep, 7 joints x 1k .. 1M samples: the whole command's seconds and peak memory
   (MB, the process's maximum resident set) against the floor's, alternated (median of
   3; 1 run at 1M); then the stages in a fresh process per size (so that imports are
   real): import, parse, fit, frames (frames + table + warnings, fits reused),
   refinement (the ML solve, the uncertainty, the Hayati test), report (the text).

Run: ``python tests/benchmarks/bench_identify.py [--quick] [--only SECTION...]``
(``--quick``: sizes up to 100k, 3 runs, a quarter of the fleet; sections: startup,
throughput, batch, sweep, stages). Byte-compile first (``python -m compileall -q .``)
when PYTHONDONTWRITEBYTECODE is set, as an installed package is: otherwise every run
also compiles dhscope's modules (~80 ms). The machine is shared: figures vary by ~20 %
from run to run; the ratios, from alternated runs, vary less.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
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
from dhscope.identify.forms.dh import DHTable  # noqa: E402
from tests.synthetic import sweep, tracked_point_local  # noqa: E402

SIZES = (1_000, 10_000, 100_000, 200_000, 1_000_000)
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

_CONSOLE = shutil.which("dhscope") or str(Path(sys.executable).with_name("dhscope"))
DHSCOPE = [_CONSOLE] if Path(_CONSOLE).exists() else [sys.executable, "-m", "dhscope"]
"""The CLI as a fresh process: the console script, as the floor script runs it."""

HOME_DEGREES = ",".join(f"{math.degrees(h):g}" for h in HOME)
"""--home as the identify command gets it (degrees)."""

FLOOR = """
import sys
import numpy as np, pyarrow.csv as pc
for path in sys.argv[1:]:
    t = pc.read_csv(path, read_options=pc.ReadOptions(autogenerate_column_names=True))
    a = np.column_stack([t.column(k).to_numpy() for k in range(1, 4)])
"""
"""The floor, as ../shared/bench/identify_floor.py has it: numpy and pyarrow imported,
each file read by pyarrow's CSV reader (generated column names, default threads), the
(N, 3) array made."""

SWEEP_RUNS = 3
"""Alternated runs per size of the sweep (1 at 1M samples a joint: 25 s of text)."""

STAGES = """
import json, sys, time
t0 = time.perf_counter()
import numpy as np
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.pipeline import fit_axes, identify_axes, refine_identification
from dhscope.identify.io.readers import read_recording
from dhscope.identify.report import format_text
t1 = time.perf_counter()
rec = read_recording([sys.argv[1]])
t2 = time.perf_counter()
conv = resolve_conventions()
fits = fit_axes(rec, rec.n_joints * "R", conv)
t3 = time.perf_counter()
home = np.radians([float(h) for h in sys.argv[2].split(",")])
ident = identify_axes([f.axis for f in fits], conv, home=home, fits=fits)
t4 = time.perf_counter()
ident = refine_identification(ident)
t5 = time.perf_counter()
text = format_text(ident)
t6 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "parse": t2 - t1, "fit": t3 - t2, "frames": t4 - t3,
                  "refine": t5 - t4, "report": t6 - t5}))
"""
"""One identification, stage by stage, in a fresh process (imports included)."""


def load() -> str:
    """The load average (1, 5, 15 min), to say with every figure."""
    return "load " + " ".join(f"{x:.1f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"


PEAK_WRAPPER = """
import atexit, runpy, sys
def peak():
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                sys.stderr.write("peak-kib " + line.split()[1] + "\\n")
atexit.register(peak)
if sys.argv[1] == "-c":
    code = sys.argv[2]
    sys.argv = ["-c", *sys.argv[3:]]
    exec(compile(code, "<command>", "exec"), {"__name__": "__main__"})
elif sys.argv[1] == "-m":
    sys.argv = sys.argv[2:]
    runpy.run_module(sys.argv[0], run_name="__main__", alter_sys=True)
else:
    sys.argv = sys.argv[1:]
    runpy.run_path(sys.argv[0], run_name="__main__")
"""
"""Runs a command's Python in this process and reports its own peak resident memory
(VmHWM) at exit: a child's ``ru_maxrss`` from ``wait4`` starts at the parent's size
(Linux keeps the larger one across fork and exec), which here is hundreds of MB."""


def measured(cmd: list[str]) -> tuple[float, float]:
    """Wall-clock seconds and peak resident memory (MB) of a whole Python process:
    ``[python, -c, code, args...]``, ``[python, -m, module, args...]`` or
    ``[script, args...]`` (a console script)."""
    rest = cmd[1:] if cmd[0] == sys.executable else cmd
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", PEAK_WRAPPER, *rest],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        check=False,
    )
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd[:4])} failed (exit {proc.returncode}): {proc.stderr[-300:]}")
    peaks = [line.split()[1] for line in proc.stderr.splitlines() if line.startswith("peak-kib")]
    return seconds, int(peaks[-1]) / 1024 if peaks else math.nan


def identify_cmd(folder: Path, *extra: str) -> list[str]:
    """The identify command as the floor script runs it."""
    return [
        *DHSCOPE,
        "identify",
        str(folder),
        "--joint-types",
        "RRRRRRR",
        "--home",
        HOME_DEGREES,
        *extra,
    ]


def wall(cmd: list[str], **kw: object) -> float:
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
    bare, text, js = [], [], []
    for _ in range(runs):  # alternated: all see the same machine load
        text.append(measured(identify_cmd(folder))[0])
        bare.append(measured([sys.executable, "-c", FLOOR, *files])[0])
        js.append(measured(identify_cmd(folder, "--format", "json"))[0])
    b, t, j = (statistics.median(x) for x in (bare, text, js))
    print(
        f"\nThroughput: 7 joints x {THROUGHPUT_SAMPLES:,} samples ({mb:.0f} MB of text), {load()}"
    )
    print(f"  parse floor (numpy + pyarrow read_csv)      {b:6.3f} s")
    print(f"  dhscope identify (text report)              {t:6.3f} s   ratio {t / b:5.2f}")
    print(f"  dhscope identify --format json              {j:6.3f} s   ratio {j / b:5.2f}")
    print("  (goal: ratio <= 1.25; refinement on, --joint-types and --home given)")


def batch(tmp: Path, fleet: int) -> None:
    from dhscope.identify.io.robots import load_robot
    from dhscope.identify.simulate.recordings import simulate, write_recording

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


def sweep_sizes(tmp: Path, sizes: tuple[int, ...], runs: int) -> None:
    print(f"\nSize sweep, 7 joints, whole processes alternated with the floor, {load()}")
    print(
        f"  {'samples/joint':>13} {'MB text':>8} {'identify s':>10} {'peak MB':>8}"
        f" {'floor s':>8} {'floor MB':>8} {'ratio':>6}"
    )
    for n in sizes:
        folder = tmp / str(n)
        mb = write_recording(folder, n)
        files = sorted(str(p) for p in folder.glob("j*.csv"))
        ours, floor = [], []
        for _ in range(1 if n >= 1_000_000 else runs):
            ours.append(measured(identify_cmd(folder)))
            floor.append(measured([sys.executable, "-c", FLOOR, *files]))
        o, f = statistics.median(x[0] for x in ours), statistics.median(x[0] for x in floor)
        om, fm = max(x[1] for x in ours), max(x[1] for x in floor)
        print(f"  {n:>13,} {mb:8.1f} {o:10.3f} {om:8.0f} {f:8.3f} {fm:8.0f} {o / f:6.2f}")
    print(f"  ({load()} at the end)")


def stages(tmp: Path, sizes: tuple[int, ...]) -> None:
    print(f"\nStages of one identification, fresh process per size (s), {load()}")
    names = ("import", "parse", "fit", "frames", "refine", "report")
    print(f"  {'samples/joint':>13} " + " ".join(f"{n:>8}" for n in names))
    for n in sizes:
        folder = tmp / str(n)
        if not folder.exists():
            write_recording(folder, n)
        out = subprocess.run(
            [sys.executable, "-c", STAGES, str(folder), HOME_DEGREES],
            capture_output=True,
            text=True,
            check=True,
            cwd=REPO,
            env={**os.environ, **dict.fromkeys(BLAS_THREADS_VARIABLES, "1")},  # as the CLI
        )
        t = json.loads(out.stdout)
        print(f"  {n:>13,} " + " ".join(f"{t[k]:8.3f}" for k in names))
    print(
        "  (import: numpy, pyarrow and the library; frames: frames, table and warnings with the"
        " fits reused;\n   refine: the ML solve, its uncertainty and the Hayati test; report:"
        " the text report)"
    )


SECTIONS = ("startup", "throughput", "batch", "sweep", "stages")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="sizes to 100k, 3 runs")
    parser.add_argument("--only", nargs="+", choices=SECTIONS, default=SECTIONS)
    args = parser.parse_args()
    quick = args.quick
    sizes = SIZES[:3] if quick else SIZES
    with tempfile.TemporaryDirectory() as tmp:
        if "startup" in args.only:
            startup(3 if quick else STARTUP_RUNS)
        if "throughput" in args.only:
            throughput(Path(tmp), 3 if quick else THROUGHPUT_RUNS)
        if "batch" in args.only:
            batch(Path(tmp), FLEET // 4 if quick else FLEET)
        if "sweep" in args.only:
            sweep_sizes(Path(tmp), sizes, 1 if quick else SWEEP_RUNS)
        if "stages" in args.only:
            stages(Path(tmp), sizes)


if __name__ == "__main__":
    main()

"""Benchmark: where ``dhscope identify`` spends its time, and how it compares to the floor.

Prints four tables (asserts nothing), each with the machine's load average (the machine
may be shared: a figure means little without it):

1. Start-up: ``dhscope --help``, ``dhscope identify --help`` and an argument error,
   against a bare ``python -c pass`` (median wall-clock time of 7 runs each).
2. Throughput against the parse floor, exactly as ``../shared/bench/identify_floor.py``
   measures it (the team's acceptance check): the same recording (its 7-joint arm at its
   pose, 7 x 200k samples of ``t,x,y,z`` text, ~47 MB, 0.05 mm noise, byte for byte; kept
   in the same cache folder), ``dhscope identify FOLDER --joint-types RRRRRRR --home
   10,-40,5,-60,10,30,0`` (refinement on, the text report; and ``--format json``) as a
   bare whole process, against a process that imports numpy and pyarrow, reads the 7
   files with pyarrow's CSV reader (column names generated, default threads) and makes
   the (N, 3) arrays. Alternated, median of 5; goal: ratio <= 1.25.
3. Batch (a fleet): ``dhscope identify --batch`` on :data:`FLEET` simulated UR3
   recordings (6 joints x :data:`FLEET_SAMPLES` samples, noise 0.05 mm), with
   ``--jobs 1`` and ``--jobs 2``: seconds per robot, whole command included.
4. Size sweep, the same arm, args and floor at 1k .. 1M samples per joint: the whole
   command's seconds and peak memory (MB, the process's maximum resident set) against
   the floor's, alternated (median of 3; 1 run at 1M); then the stages in a fresh
   process per size (imports real), along the command's own path
   (:mod:`dhscope.app.cmd_identify`): import, parse (read and settle the inputs), fit
   (the axis fits and their signs), frames (tracked point, frames, table, warnings),
   refine (the ML solve, its uncertainty, the Hayati test and the held-out
   validation), held-out (what refine waits for the validation's folds after its own
   solves: they run beside it in forked children), report (the text).

Run: ``python tests/benchmarks/bench_identify.py [--quick] [--only SECTION...]``
(``--quick``: sizes up to 100k, 3 runs, a quarter of the fleet; sections: startup,
throughput, batch, sweep, stages). The ``dhscope`` measured is the one on ``PATH`` (as
the shared script's); put a script that runs another checkout's ``dhscope.app.cli.main``
first on ``PATH`` to measure that one. Byte-compile first (``python -m compileall -q .``)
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
"""The shared script's 7-joint arm (KUKA-like), also other benchmarks' test arm."""

HOME = np.radians([10, -40, 5, -60, 10, 30, 0])
"""The shared script's recording pose (rad)."""

FLOOR_TOOL = np.array([0.06, 0.0, 0.0, 1.0])
"""The shared script's tracked point in the last frame (m, homogeneous)."""

FLOOR_SWEEP = 1.0
"""The shared script's sweep: each joint from home - 1 rad to home + 1 rad."""

FLOOR_NOISE = 5e-5
"""The shared script's noise (m, per coordinate)."""

CACHE = Path.home() / ".cache" / "dhscope-bench"
"""Where the shared script keeps its recording (``speed-7x200k``); the sizes of the
sweep are kept beside it (``speed-7x1k`` ..), written the same way."""

_CONSOLE = shutil.which("dhscope") or str(Path(sys.executable).with_name("dhscope"))
DHSCOPE = [_CONSOLE] if Path(_CONSOLE).exists() else [sys.executable, "-m", "dhscope"]
"""The CLI as a fresh process: the console script, as the floor script runs it."""

HOME_DEGREES = "10,-40,5,-60,10,30,0"
"""--home as the shared script gives it (degrees)."""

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
from dhscope.app.cli import build_parser
from dhscope.app.cmd_identify import conventions_from_args, prepare, render
from dhscope.identify.inputs import fit_settled
from dhscope.identify.pipeline import identify, refine_identification
import dhscope.identify.pipeline as pipeline
from dataclasses import replace
from dhscope.identify import forked
held_out = [0.0]
result = forked.Pending.result
def timed_result(self):
    # The validation's parts run beside the refinement (forked where safe): what the
    # command waits for them after its refinement, or their whole time when run in place.
    v0 = time.perf_counter()
    try:
        return result(self)
    finally:
        held_out[0] += time.perf_counter() - v0
forked.Pending.result = timed_result
t1 = time.perf_counter()
args = build_parser().parse_args(["identify", *sys.argv[1:]])
settled = prepare(args)
t2 = time.perf_counter()
conv = conventions_from_args(args, has_nominal=settled.nominal.value is not None)
fits, warnings = fit_settled(settled, conv)
t3 = time.perf_counter()
offsets = settled.tracked_offsets.value
ident = identify(settled.recording, settled.joint_types.value, replace(conv, refine=False),
                 home=settled.home, nominal=settled.nominal.value, tracked_offsets=offsets,
                 fits=fits)
t4 = time.perf_counter()
ident = refine_identification(replace(ident, conventions=conv), offsets)
t5 = time.perf_counter()
text = render(ident, "text")
t6 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "parse": t2 - t1, "fit": t3 - t2, "frames": t4 - t3,
                  "refine": t5 - t4, "held-out": held_out[0], "report": t6 - t5}))
"""
"""One identification, stage by stage, in a fresh process (imports included), along
``dhscope identify``'s own path (``cmd_identify.identify_args``, then ``render``)."""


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


def timed(cmd: list[str]) -> float:
    """Wall-clock seconds of a bare process, as the shared script times one (its output
    captured; a failure stops the benchmark)."""
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd[:3])} failed: {proc.stderr.strip()[-300:]}")
    return time.perf_counter() - t0


def _dh(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def write_recording(folder: Path, samples: int) -> float:
    """7 joints x ``samples`` as j1.csv..j7.csv, as ``../shared/bench/identify_floor.py``
    writes them (the same arithmetic, seed and formats: at 200k the same bytes); returns
    MB. Kept: a folder already holding j7.csv is not written again."""
    if not (folder / "j7.csv").exists():
        folder.mkdir(parents=True, exist_ok=True)
        rng = np.random.default_rng(0)
        rows = KUKA.as_array()
        for i in range(7):
            q = np.linspace(HOME[i] - FLOOR_SWEEP, HOME[i] + FLOOR_SWEEP, samples)
            pre, post = np.eye(4), np.eye(4)
            for k in range(i):
                pre = pre @ _dh(*rows[k, :3], rows[k, 3] + HOME[k])
            for k in range(i + 1, 7):
                post = post @ _dh(*rows[k, :3], rows[k, 3] + HOME[k])
            tool = post @ FLOOR_TOOL
            a, al, d, th = rows[i]
            ct, st = np.cos(th + q), np.sin(th + q)
            ca, sa = math.cos(al), math.sin(al)
            x = ct * tool[0] - st * ca * tool[1] + st * sa * tool[2] + a * ct
            y = st * tool[0] + ct * ca * tool[1] - ct * sa * tool[2] + a * st
            z = np.full_like(x, sa * tool[1] + ca * tool[2] + d)
            pts = (np.c_[x, y, z, np.ones_like(x)] @ pre.T)[:, :3]
            pts = pts + rng.normal(0, FLOOR_NOISE, (samples, 3))
            np.savetxt(
                folder / f"j{i + 1}.csv",
                np.c_[np.arange(samples) * 1e-3, pts],
                delimiter=",",
                fmt=["%.3f", "%.6f", "%.6f", "%.6f"],
            )
    return sum(f.stat().st_size for f in folder.glob("j*.csv")) / 1e6


def size_label(samples: int) -> str:
    """``200k``, ``1M``: the cache folder's suffix (the shared script's ``speed-7x200k``)."""
    if samples % 1_000_000 == 0:
        return f"{samples // 1_000_000}M"
    return f"{samples // 1000}k" if samples % 1000 == 0 else str(samples)


def recording_folder(samples: int) -> Path:
    """The cached recording of ``samples`` per joint (written when missing)."""
    folder = CACHE / f"speed-7x{size_label(samples)}"
    write_recording(folder, samples)
    return folder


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


def throughput(runs: int) -> None:
    folder = recording_folder(THROUGHPUT_SAMPLES)
    mb = sum(f.stat().st_size for f in folder.glob("j*.csv")) / 1e6
    files = [str(folder / f"j{i}.csv") for i in range(1, 8)]
    bare, text, js = [], [], []
    for _ in range(runs):  # alternated: all see the same machine load
        text.append(timed(identify_cmd(folder)))
        bare.append(timed([sys.executable, "-c", FLOOR, *files]))
        js.append(timed(identify_cmd(folder, "--format", "json")))
    b, t, j = (statistics.median(x) for x in (bare, text, js))
    print(
        f"\nThroughput: 7 joints x {THROUGHPUT_SAMPLES:,} samples ({mb:.0f} MB of text, {folder}),"
        f" {load()}"
    )
    print(f"  parse floor (numpy + pyarrow read_csv)      {b:6.3f} s")
    print(f"  dhscope identify (text report)              {t:6.3f} s   ratio {t / b:5.2f}")
    print(f"  dhscope identify --format json              {j:6.3f} s   ratio {j / b:5.2f}")
    print(
        "  (goal: ratio <= 1.25; refinement on, --joint-types and --home as the shared"
        " script gives them)"
    )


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


def sweep_sizes(sizes: tuple[int, ...], runs: int) -> None:
    print(f"\nSize sweep, 7 joints, whole processes alternated with the floor, {load()}")
    print(
        f"  {'samples/joint':>13} {'MB text':>8} {'identify s':>10} {'peak MB':>8}"
        f" {'floor s':>8} {'floor MB':>8} {'ratio':>6}"
    )
    for n in sizes:
        folder = recording_folder(n)
        mb = write_recording(folder, n)
        files = [str(folder / f"j{i}.csv") for i in range(1, 8)]
        ours, floor = [], []
        for _ in range(1 if n >= 1_000_000 else runs):
            ours.append(measured(identify_cmd(folder)))
            floor.append(measured([sys.executable, "-c", FLOOR, *files]))
        o, f = statistics.median(x[0] for x in ours), statistics.median(x[0] for x in floor)
        om, fm = max(x[1] for x in ours), max(x[1] for x in floor)
        print(f"  {n:>13,} {mb:8.1f} {o:10.3f} {om:8.0f} {f:8.3f} {fm:8.0f} {o / f:6.2f}")
    print(f"  ({load()} at the end)")


def stages(sizes: tuple[int, ...]) -> None:
    print(f"\nStages of one identification, fresh process per size (s), {load()}")
    names = ("import", "parse", "fit", "frames", "refine", "held-out", "report")
    print(f"  {'samples/joint':>13} " + " ".join(f"{n:>8}" for n in names))
    for n in sizes:
        folder = recording_folder(n)
        out = subprocess.run(
            [sys.executable, "-c", STAGES, *identify_cmd(folder)[len(DHSCOPE) + 1 :]],
            capture_output=True,
            text=True,
            check=True,
            cwd=REPO,
            env={**os.environ, **dict.fromkeys(BLAS_THREADS_VARIABLES, "1")},  # as the CLI
        )
        t = json.loads(out.stdout)
        print(f"  {n:>13,} " + " ".join(f"{t[k]:8.3f}" for k in names))
    print(
        "  (import: numpy, pyarrow and the library; parse: read and settle the inputs; fit: the"
        " axis fits and\n   their signs; frames: tracked point, frames, table and warnings;"
        " refine: the ML solve, its\n   uncertainty, the Hayati test and the held-out"
        " validation; held-out: refine's wait for the validation's folds (forked\n   beside"
        " it); report: the text report)"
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
            throughput(3 if quick else THROUGHPUT_RUNS)
        if "batch" in args.only:
            batch(Path(tmp), FLEET // 4 if quick else FLEET)
        if "sweep" in args.only:
            sweep_sizes(sizes, 1 if quick else SWEEP_RUNS)
        if "stages" in args.only:
            stages(sizes)


if __name__ == "__main__":
    main()

"""Benchmark: what the paper's KUKA recording contains that the refinement's model lacks.

The refinement's first model holds every joint but the moving one exactly at the
recording pose in every sweep (it now tests and fits a held pose per sweep:
``identify/calibrate/held_pose.py``; this script was its prototype). It fits,
independently of dhscope's solver (scipy least squares, every sample's joint value
free), three models to
``../shared/data/faria2019/KUKA`` and prints the residual RMS per coordinate, its lag-1
autocorrelation per joint, each DH row's difference to the datasheet and the tracked
point's FK difference to the datasheet over 1,000 random configurations:

1. ``datasheet, pose exact``: the datasheet chain, base and tracked point free, every
   held joint at the recording pose (the refinement's assumption on the datasheet);
2. ``datasheet, pose per sweep``: the same with each sweep's held joints free (a few
   millidegrees: the controller does not bring them back to exactly the same angles);
3. ``free chain, pose per sweep, prior tau``: every DH row free (the gauge rows held),
   with the held joints' offsets free under a Gaussian prior of std ``tau`` (tau = 0 is
   the refinement's own model and reproduces its table: row 6 a -0.67 mm, theta 0.33 deg).

The coordinates are printed with 5 significant digits (``%.5g``), so each is rounded to
a step of 10 um (|x| >= 0.1 m), 1 um (0.01-0.1 m) or 0.1 um: the quantisation RMS per
coordinate is printed beside the residuals.
``--control`` instead simulates the protocol on a chain off the datasheet (CONTROL_*),
rounded to 5 digits, with every held joint exactly at the recording pose or off by
N(0, CONTROL_OFFSET_DEG) per sweep, and prints how far the refinement's model (tau 0)
and the prior tau 0.005 deg land from that truth.
Run: ``python tests/benchmarks/bench_held_pose.py [--control]`` (prints figures, asserts
nothing; 10-15 min per free-chain fit on a loaded 2-core machine: finite differences).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix
from scipy.spatial.transform import Rotation

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "faria2019" / "KUKA"

DATASHEET = np.array(
    [
        [0, -90, 0.340, 0],
        [0, 90, 0, 0],
        [0, 90, 0.400, 0],
        [0, -90, 0, 0],
        [0, -90, 0.400, 0],
        [0, 90, 0, 0],
        [0, 0, 0.126, 0],
    ],
    float,
)
"""The KUKA LBR iiwa R800's datasheet rows (a m, alpha deg, d m, theta deg; data README)."""

HOME = np.radians([90, -90, 0, -90, 0, 90, 0])
"""The recording pose (rad)."""

TRACKED = np.array([0.005, 0.0, 0.0])
"""Start of the tracked point in frame 7 (m): 5 mm off the last axis."""

SIGMA = 2.4e-6
"""Per-coordinate noise (m) that weighs the prior: the recording's quantisation RMS."""

SIGNIFICANT_DIGITS = 5
"""Digits the controller's coordinates are printed with."""

FIT_TOLERANCE = 1e-15
"""scipy's xtol/ftol/gtol: run to the iteration limit or to rounding."""

MAX_EVALUATIONS = 400
"""Residual evaluations per fit (the free-chain fits stop here, within 1e-4 mm of the end)."""

TAUS_DEG = (0.0, 0.002, 0.005, 0.02)
"""Prior std of a held joint's offset (deg); 0: no offsets (the refinement's model)."""

CONTROL_CHANGES = (
    (5, 0, 0.3e-3),
    (5, 3, math.radians(0.15)),
    (4, 2, 0.2e-3),
    (2, 1, 0.05 * math.pi / 180),
)
"""The control's truth: (row 0-based, column a/alpha/d/theta, change) from the datasheet."""

CONTROL_OFFSET_DEG = 0.005
"""The control's held-joint offsets per sweep (deg, std), the KUKA's measured size."""

CONTROL_SEED = 7
"""The control's offsets' seed."""


def dh(rows: np.ndarray, i: int, q: np.ndarray) -> np.ndarray:
    """(N, 4, 4) the standard DH transform of row i at joint values q (rad)."""
    a, alpha, d, theta = rows[i]
    ct, st, ca, sa = np.cos(theta + q), np.sin(theta + q), math.cos(alpha), math.sin(alpha)
    t = np.zeros((*np.shape(q), 4, 4))
    t[..., 0, :] = np.stack([ct, -st * ca, st * sa, a * ct], -1)
    t[..., 1, :] = np.stack([st, ct * ca, -ct * sa, a * st], -1)
    t[..., 2, 1], t[..., 2, 2], t[..., 2, 3], t[..., 3, 3] = sa, ca, d, 1.0
    return t


def fk(rows: np.ndarray, q: np.ndarray, base: np.ndarray, point: np.ndarray) -> np.ndarray:
    """(N, 3) the tracked point at joint values q (N, 7)."""
    t = np.broadcast_to(base, (len(q), 4, 4))
    for i in range(len(rows)):
        t = t @ dh(rows, i, q[:, i])
    return np.einsum("nij,j->ni", t[:, :3, :3], point) + t[:, :3, 3]


def datasheet_rows() -> np.ndarray:
    """The datasheet in SI (rad)."""
    rows = DATASHEET.copy()
    rows[:, [1, 3]] = np.radians(rows[:, [1, 3]])
    return rows


def start_values(rows: np.ndarray, sweeps: list[np.ndarray]) -> list[np.ndarray]:
    """Each sample's joint value: its angle about the datasheet's axis from the home point."""
    t = np.eye(4)
    frames = [t]
    for i in range(len(rows)):
        t = t @ dh(rows, i, np.array(HOME[i]))
        frames.append(t)
    home_point = frames[-1][:3, :3] @ TRACKED + frames[-1][:3, 3]
    out = []
    for j, pts in enumerate(sweeps):
        z, o = frames[j][:3, 2], frames[j][:3, 3]
        u = home_point - o
        u -= z * (z @ u)
        v = np.cross(z, u)
        w = pts - o
        out.append(np.arctan2(w @ v / np.linalg.norm(v), w @ u / np.linalg.norm(u)))
    return out


def quantisation_rms(pts: np.ndarray) -> float:
    """RMS per coordinate (m) of rounding to SIGNIFICANT_DIGITS."""
    mag = np.floor(np.log10(np.maximum(np.abs(pts), 1e-12)))
    step = 10.0 ** (mag - (SIGNIFICANT_DIGITS - 1))
    return float(np.sqrt((step**2 / 12).mean()))


def lag1(r: np.ndarray) -> float:
    """Lag-1 autocorrelation of (N, 3) residual vectors along the sweep."""
    r = r - r.mean(axis=0)
    return float((r[1:] * r[:-1]).sum() / (r * r).sum())


def fit(
    sweeps: list[np.ndarray], *, free_rows: bool, offsets: bool, tau_deg: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One model fitted: (rows, base 4x4, tracked point, per-sample residuals (N, 3))."""
    nominal = datasheet_rows()
    n = len(nominal)
    # The gauge: row 1's d and theta (the base's height and turn), the last row (the
    # tracked point's frame) stay the datasheet's.
    free = [(i, c) for i in range(n - 1) for c in range(4) if free_rows and not (i == 0 and c > 1)]
    n_off = n * n if offsets else 0
    n_glob = 6 + 3 + len(free) + n_off
    counts = [len(p) for p in sweeps]
    first = np.cumsum([0, *counts])

    def unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        base = np.eye(4)
        base[:3, :3] = Rotation.from_rotvec(x[3:6]).as_matrix()
        base[:3, 3] = x[:3]
        rows = nominal.copy()
        for k, (i, c) in enumerate(free):
            rows[i, c] += x[9 + k]
        off = x[9 + len(free) : n_glob].reshape(n, n) if offsets else np.zeros((n, n))
        return base, x[6:9], rows, off

    def residual(x: np.ndarray) -> np.ndarray:
        base, point, rows, off = unpack(x)
        q = x[n_glob:]
        out = []
        for j in range(n):
            qj = np.tile(HOME + off[j], (counts[j], 1))
            qj[:, j] = HOME[j] + q[first[j] : first[j + 1]]
            out.append((fk(rows, qj, base, point) - sweeps[j]).ravel())
        if offsets and tau_deg > 0:
            out.append(SIGMA / math.radians(tau_deg) * x[9 + len(free) : n_glob])
        return np.concatenate(out)

    x0 = np.concatenate(
        [np.zeros(6), TRACKED, np.zeros(len(free) + n_off), *start_values(nominal, sweeps)]
    )
    m = 3 * first[-1] + (n_off if offsets and tau_deg > 0 else 0)
    sparsity = lil_matrix((m, len(x0)), dtype=int)
    sparsity[: 3 * first[-1], :n_glob] = 1
    for k in range(first[-1]):
        sparsity[3 * k : 3 * k + 3, n_glob + k] = 1
    if offsets:
        if tau_deg > 0:
            for k in range(n_off):
                sparsity[3 * first[-1] + k, 9 + len(free) + k] = 1
        for j in range(n):  # a sweep's own joint offset is its samples' values
            sparsity[:, 9 + len(free) + n * j + j] = 0
    sol = least_squares(
        residual,
        x0,
        jac_sparsity=sparsity,
        x_scale="jac",
        xtol=FIT_TOLERANCE,
        ftol=FIT_TOLERANCE,
        gtol=FIT_TOLERANCE,
        max_nfev=MAX_EVALUATIONS,
    )
    base, point, rows, _ = unpack(sol.x)
    return rows, base, point, sol.fun[: 3 * first[-1]].reshape(-1, 3)


def report(name: str, sweeps: list[np.ndarray], run: Callable[[], tuple]) -> None:
    """Print one model's figures."""
    start = time.perf_counter()
    rows, base, point, res = run()
    first = np.cumsum([0, *(len(p) for p in sweeps)])
    per = [res[first[j] : first[j + 1]] for j in range(len(sweeps))]
    q = np.random.default_rng(0).uniform(-math.pi, math.pi, (1000, len(rows)))
    err = np.linalg.norm(fk(rows, q, base, point) - fk(datasheet_rows(), q, base, point), axis=1)
    diff = rows - datasheet_rows()
    worst_len = float(np.abs(diff[:, [0, 2]]).max() * 1e3)
    worst_ang = float(np.degrees(np.abs(diff[:, [1, 3]]).max()))
    print(
        f"{name}: residual RMS per coordinate {math.sqrt(float((res**2).mean())) * 1e3:.4f} mm; "
        f"FK vs datasheet RMS {math.sqrt(float((err**2).mean())) * 1e3:.4f} mm; "
        f"rows within {worst_len:.4f} mm / {worst_ang:.4f} deg "
        f"({time.perf_counter() - start:.0f} s)"
    )
    print(
        "  per joint residual (mm) / lag-1: "
        + ", ".join(f"{math.sqrt(float((r**2).mean())) * 1e3:.4f}/{lag1(r):.2f}" for r in per)
    )
    if worst_len > 0.1 or worst_ang > 0.05:
        for i, d in enumerate(diff, start=1):
            print(
                f"    row {i}: da {d[0] * 1e3:+.4f} mm, dalpha {math.degrees(d[1]):+.4f} deg, "
                f"dd {d[2] * 1e3:+.4f} mm, dtheta {math.degrees(d[3]):+.4f} deg"
            )


def control(real: list[np.ndarray]) -> None:
    """The simulated control (see the module docstring)."""
    truth = datasheet_rows()
    for i, c, change in CONTROL_CHANGES:
        truth[i, c] += change
    values = start_values(datasheet_rows(), real)
    rng = np.random.default_rng(CONTROL_SEED)
    q = np.random.default_rng(0).uniform(-math.pi, math.pi, (1000, len(truth)))
    for offsets in (False, True):
        sweeps = []
        for j, pts in enumerate(real):
            qj = np.tile(HOME, (len(pts), 1))
            if offsets:
                qj += math.radians(CONTROL_OFFSET_DEG) * rng.standard_normal(len(truth))
            qj[:, j] = HOME[j] + values[j]
            p = fk(truth, qj, np.eye(4), TRACKED)
            sweeps.append(np.array([[float(f"{v:.{SIGNIFICANT_DIGITS}g}") for v in r] for r in p]))
        for tau in (0.0, 0.005):
            rows, base, point, res = fit(sweeps, free_rows=True, offsets=tau > 0, tau_deg=tau)
            d = rows - truth
            err = np.linalg.norm(fk(rows, q, base, point) - fk(truth, q, base, point), axis=1)
            print(
                f"control, held joints {'off per sweep' if offsets else 'exact'}, tau {tau} deg: "
                f"residual {math.sqrt(float((res**2).mean())) * 1e3:.4f} mm; rows within "
                f"{np.abs(d[:, [0, 2]]).max() * 1e3:.4f} mm / "
                f"{np.degrees(np.abs(d[:, [1, 3]])).max():.4f} deg of the truth; FK vs truth "
                f"RMS {math.sqrt(float((err**2).mean())) * 1e3:.4f} mm"
            )


def main() -> None:
    """Print the figures."""
    if not DATA.is_dir():
        print(f"no {DATA}: nothing to measure")
        return
    sweeps = [np.loadtxt(DATA / f"j{j}.csv", delimiter=",") for j in range(1, 8)]
    if "--control" in sys.argv[1:]:
        control(sweeps)
        return
    print(
        "quantisation RMS per coordinate (mm): "
        + ", ".join(f"{quantisation_rms(p) * 1e3:.4f}" for p in sweeps)
    )
    report(
        "datasheet, pose exact",
        sweeps,
        lambda: fit(sweeps, free_rows=False, offsets=False, tau_deg=0.0),
    )
    report(
        "datasheet, pose per sweep",
        sweeps,
        lambda: fit(sweeps, free_rows=False, offsets=True, tau_deg=0.0),
    )
    for tau in TAUS_DEG:
        report(
            f"free chain, pose per sweep, prior tau {tau} deg",
            sweeps,
            lambda tau=tau: fit(sweeps, free_rows=True, offsets=tau > 0, tau_deg=tau),
        )


if __name__ == "__main__":
    main()

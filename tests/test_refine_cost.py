"""The refinement's and the uncertainty's cost is bounded, and its shortcuts do not move
the answer.

- the fine solve stops when the next step would lower the cost by under 1e-4 sigma^2:
  the table is then within 0.02 std of the one solved to rounding, the std unchanged;
- a long recording's profile likelihood runs on strided samples: the std of a direction
  seen only at second order is the full profile's within 10 %;
- the same points give the same table from every container (CSV, Parquet, Feather,
  .npy) and cost about the same;
- a recording the model does not fit (the points an old in-place bug left behind) costs
  a bounded multiple of a good one, not the half hour of nested solves it took.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from dhscope.identify.calibrate import solver as refine
from dhscope.identify.forked import NO_FORK_VARIABLE, cpu_seconds  # the forked folds' CPU too
from dhscope.identify.geometry import fits as fits_module
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.geometry.joint_fit import fit_joint
from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.recording import Recording
from dhscope.identify.pipeline import identify
from dhscope.identify.report import to_document
from tests.synthetic import COBRA_LIKE, STRETCHED_SCARA_POSE, sweep, tracked_point_local

UR3_HOME = np.radians([0, 0, -90, 0, 90, 0])
KUKA_HOME = np.radians([10, -40, 5, -60, 10, 30, 0])

CONTAINER_TABLE_TOLERANCE = 1e-9
"""Metres and radians: the same float64 points through another container; the solver's
sums see the same numbers in the same order, so only a reader that changes a value (a
unit, a copy that is not one) could move the table."""

CONTAINER_TIME_FACTOR, CONTAINER_TIME_SLACK = 3.0, 1.0
"""Another container may cost at most 3x the CSV's CPU time plus 1 s (the issue's bound:
the same points cost the same work; reading is the only difference)."""

EARLY_STOP_TOLERANCE = 0.02
"""Stopping at a predicted drop of 1e-4 sigma^2 moves no parameter by more than 1 % of
its std in the quadratic model; 0.02 std leaves room for the model's nonlinearity."""

STRIDED_PROFILE_STD_TOLERANCE = 0.1
"""A strided profile's std against the full profile's: within 10 % (the strided cost's
shape is the full one's to ~1/sqrt(5000) = 1.4 %, and the mirrored wells' weights move
with the noise of the strided samples)."""


def _kuka() -> tuple:
    from tests.benchmarks.bench_identify import KUKA

    return KUKA, tracked_point_local(KUKA, KUKA_HOME)


def _table_std_moves(a, b) -> float:
    """Largest |a - b| over the refined tables' free parameters, in b's standard
    deviations; their standard deviations agree to 0.1 %."""
    ta, tb = a.table.as_array(), b.table.as_array()
    ua, ub = a.refinement.uncertainty, b.refinement.uncertainty
    worst = 0.0
    for i in range(len(ta)):
        for k, name in enumerate(("a", "alpha", "d", "theta")):
            std = ub.std_of(f"{name}{i + 1}")
            if std <= 0:  # held by the conventions
                continue
            diff = float(ta[i, k] - tb[i, k])
            if name in ("alpha", "theta"):
                diff = math.remainder(diff, 2 * math.pi)
            worst = max(worst, abs(diff) / std)
            assert ua.std_of(f"{name}{i + 1}") == pytest.approx(std, rel=1e-3), name
    return worst


@pytest.mark.slow
def test_early_stop_is_within_a_fiftieth_of_a_std_of_the_solve_to_rounding(monkeypatch):
    """A 7-joint arm, 30k noisy samples per joint (the strided start, then the fine
    passes): stopping by the predicted drop against solving to the rounding tolerances."""
    table, point = _kuka()
    rec = sweep(table, KUKA_HOME, point, noise=5e-5, samples=30_000, seed=3)
    conv = resolve_conventions()
    fast = identify(rec, "R" * 7, conv, home=KUKA_HOME)
    monkeypatch.setattr(refine, "PREDICTED_DROP_TOLERANCE", 0.0)
    exact = identify(rec, "R" * 7, conv, home=KUKA_HOME)
    assert fast.refinement is not None and exact.refinement is not None
    assert fast.refinement.converged and exact.refinement.converged
    assert exact.refinement.iterations > fast.refinement.iterations  # a pass was saved
    assert _table_std_moves(fast, exact) < EARLY_STOP_TOLERANCE


@pytest.mark.slow
def test_strided_profile_gives_the_full_profiles_std(monkeypatch):
    """The stretched SCARA (its tracked point's phase seen only at second order) with
    8,000 samples per joint: its profile runs on 5,000 strided ones; the flagged
    parameter's std matches the profile over every sample."""
    home, offset = STRETCHED_SCARA_POSE, np.array([0.1, 0.0, 0.0])
    from tests.synthetic import with_tracked_offset

    rec = sweep(
        COBRA_LIKE,
        home,
        np.array([0.1, 0.0, 0.0]),
        noise=2e-5,
        seed=3,
        samples=8_000,
        span=math.radians(230),
    )
    rec = with_tracked_offset(rec, 3, offset)
    conv = resolve_conventions()
    strided = identify(rec, "RRPR", conv, home=home, tracked_offsets={3: offset})
    monkeypatch.setattr(refine, "PROFILE_SAMPLES_PER_JOINT", 10**9)
    full = identify(rec, "RRPR", conv, home=home, tracked_offsets={3: offset})
    us, uf = strided.refinement.uncertainty, full.refinement.uncertainty
    assert uf.second_order, "the case must exercise the profile"
    assert us.second_order == uf.second_order
    for name in uf.second_order:
        assert us.std_of(name) == pytest.approx(uf.std_of(name), rel=STRIDED_PROFILE_STD_TOLERANCE)
    # The profile only widens the covariance: the tables are the same solve's.
    assert np.array_equal(strided.table.as_array(), full.table.as_array())


def _write_containers(points: list[np.ndarray], folder: Path) -> dict[str, list[Path]]:
    import pyarrow as pa
    import pyarrow.feather as feather
    import pyarrow.parquet as parquet

    out: dict[str, list[Path]] = {k: [] for k in ("csv", "parquet", "feather", "npy")}
    for j, p in enumerate(points, start=1):
        paths = {k: folder / f"j{j}.{'csv' if k == 'csv' else k}" for k in out}
        np.savetxt(paths["csv"], p, delimiter=",", fmt="%.17g")  # round-trips float64
        table = pa.table({"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]})
        table = table.replace_schema_metadata({"units": "m"})
        parquet.write_table(table, paths["parquet"])
        feather.write_feather(table, paths["feather"])
        np.save(paths["npy"], p)
        for k, path in paths.items():
            out[k].append(path)
    return out


def test_every_container_gives_the_csv_table_in_about_the_csv_time(faria_data, tmp_path):
    """The paper's UR3 recording (circles far off the origin) as CSV, Parquet, Feather
    and .npy: the same table within 1e-9 and the same cost within 3x + 1 s."""
    csv = read_recording([faria_data / "UR3"], units="m")
    files = _write_containers([jr.points for jr in csv.joints], tmp_path)
    conv = resolve_conventions()
    tables, cpu = {}, {}
    for kind, paths in files.items():
        start = cpu_seconds()
        rec = read_recording(paths, units="m")
        ident = identify(rec, "RRRRRR", conv, home=UR3_HOME)
        cpu[kind] = cpu_seconds() - start
        tables[kind] = ident
    ref = tables["csv"]
    assert ref.refinement is not None
    for kind, ident in tables.items():
        np.testing.assert_allclose(
            ident.table.as_array(), ref.table.as_array(), rtol=0, atol=CONTAINER_TABLE_TOLERANCE
        )
        np.testing.assert_allclose(
            [a.point for a in ident.axes], [a.point for a in ref.axes], atol=1e-12
        )
        np.testing.assert_allclose(
            ident.refinement.uncertainty.std, ref.refinement.uncertainty.std, rtol=1e-6, atol=0
        )
        assert cpu[kind] <= CONTAINER_TIME_FACTOR * cpu["csv"] + CONTAINER_TIME_SLACK, cpu


def _old_in_place_chunks(points: np.ndarray, origin: np.ndarray):
    """The fits' chunking as it was: np.ascontiguousarray of a transposed view is the
    caller's own memory when the points are a transposed (3, N) array, and the origin
    was subtracted from it in place (the binary readers' wrong axes)."""
    for start in range(0, len(points), fits_module.CHUNK):
        block = np.ascontiguousarray(points[start : start + fits_module.CHUNK].T)
        block -= origin[:, None]
        yield block


SPOILED_WORK_BOUND = 80.0
"""The spoiled UR3 recording's solver work, at most this multiple of the good one's:
53x with the profiles capped as they are (4 directions, 8 iterations a point: 33.5M
samples against the good recording's 0.63M). With the caps loosened to 8 directions and
30 iterations a point the spoiled case took 137M samples (131 s), 217x. (Before the
solver stopped the good recording's two walking fold solves, solver.WALK_STEPS, its
work was 1.19M: 28x and 115x, against a bound of 40x.)"""

SPOILED_CPU_BOUND = 80.0
"""...and its CPU time at most this multiple (+ 4 s), a looser guard on whatever the
counted passes leave out (it moves with the machine's load)."""


def test_a_recording_the_model_does_not_fit_costs_a_bounded_multiple(faria_data, monkeypatch):
    """The points the old in-place chunking left of the UR3 recording (each joint's
    circle moved by its own shifts: no chain explains them) took 30 s of CPU, nearly
    all in the profile likelihood's nested solves (528 s as Parquet at the time). The
    profiles are capped: a bounded multiple of the good recording's cost.

    The cost is counted as the samples the solver's passes go through (every chunk of
    the normal equations and the sums of squares passes ``solver._local_rows``), with
    the folds in this process (``DHSCOPE_NO_FORK``) so that theirs count too: a count
    the machine's load does not move. CPU seconds did: on the same code the two
    recordings measured 18-24x apart from run to run, across a bound of 20x."""
    good = read_recording([faria_data / "UR3"], units="m")
    conv = resolve_conventions()
    with monkeypatch.context() as patch:
        patch.setattr(fits_module, "_chunks", _old_in_place_chunks)
        spoiled = [np.ascontiguousarray(jr.points.T).T for jr in good.joints]  # (3, N).T
        for p in spoiled:
            fit_joint(p, "R")
    bad = Recording(
        tuple(
            type(jr)(p.copy(), jr.source, jr.name)
            for jr, p in zip(good.joints, spoiled, strict=True)
        )
    )
    assert not np.allclose(bad.joints[0].points, good.joints[0].points)  # really spoiled
    passed = [0]
    local_rows = refine._local_rows

    def counted(terms, chunk, out):
        passed[0] += len(chunk)
        return local_rows(terms, chunk, out)

    monkeypatch.setattr(refine, "_local_rows", counted)
    monkeypatch.setenv(NO_FORK_VARIABLE, "1")
    start = cpu_seconds()
    identify(good, "RRRRRR", conv, home=UR3_HOME)
    good_cpu, good_work = cpu_seconds() - start, passed[0]
    passed[0] = 0
    start = cpu_seconds()
    ident = identify(bad, "RRRRRR", conv, home=UR3_HOME)
    bad_cpu, bad_work = cpu_seconds() - start, passed[0]
    assert ident.refinement is not None
    assert ident.refinement.uncertainty.second_order, "the case must exercise the profile"
    assert good_work > 0
    assert bad_work <= SPOILED_WORK_BOUND * good_work, (bad_work / good_work, bad_work)
    assert bad_cpu <= SPOILED_CPU_BOUND * good_cpu + 4.0, (bad_cpu, good_cpu)


def test_fitting_never_edits_the_recordings_points():
    """A half circle of radius 0.2 m about (0.3, 0.2, 0.1), held as the binary readers hold
    points (a transposed (3, N) array): the fit leaves them as they were and finds the
    centre (the in-place chunking put it at centre minus first sample, (-0.2, 0, 0))."""
    angle = np.linspace(0.0, math.pi, 500)
    centre = np.array([0.3, 0.2, 0.1])
    rows = np.stack([0.3 + 0.2 * np.cos(angle), 0.2 + 0.2 * np.sin(angle), np.full(500, 0.1)])
    points = rows.T  # (N, 3), Fortran-ordered: (3, N) rows underneath
    before = points.copy()
    fit = fit_joint(points, "R")
    np.testing.assert_array_equal(points, before)
    np.testing.assert_allclose(fit.axis.point, centre, atol=1e-9)
    assert fit.radius == pytest.approx(0.2, abs=1e-9)


def test_walks_stop_early_and_change_nothing(faria_data, monkeypatch):
    """The UR3 recording's held-out folds hold two tilted solves that walk (their
    common normal sliding 5.3 cm a step, each step lowering the cost by the same
    0.017 sigma^2) to MAX_ITERATIONS, and then fall back to d held. Stopped as walks
    (solver.WALK_STEPS) they reach the same fallback: the whole identification, as the
    command writes it, is the same to the bit, for a fraction of the iterations."""
    recording = read_recording([faria_data / "UR3"], units="m")
    conv = resolve_conventions()
    monkeypatch.setenv(NO_FORK_VARIABLE, "1")
    iterations = [0]
    solve_once = refine._solve

    def counted(*args, **kwargs):
        sol = solve_once(*args, **kwargs)
        iterations[0] += sol.iterations
        return sol

    monkeypatch.setattr(refine, "_solve", counted)
    stopped = to_document(identify(recording, "RRRRRR", conv, home=UR3_HOME))
    stopped_its, iterations[0] = iterations[0], 0
    monkeypatch.setattr(refine, "WALK_STEPS", 10**9)  # never a walk: to MAX_ITERATIONS
    walked = to_document(identify(recording, "RRRRRR", conv, home=UR3_HOME))
    assert json.dumps(stopped, sort_keys=True) == json.dumps(walked, sort_keys=True)
    # Both walks cut from 100 iterations to under 20: at least 160 fewer.
    assert stopped_its <= iterations[0] - 160, (stopped_its, iterations[0])

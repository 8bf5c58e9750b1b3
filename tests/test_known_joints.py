"""Joint readings in the fit: the known-joint-value calibration of a take with its log.

Truth: an all-skew 6R (``tests/test_inputs.py``'s SKEW6) jogged as a user records it
(``simulate/continuous_take.py``), its controller's joint log written beside the take
on the controller's own clock. The reference is a plain known-joint-value least-squares
fit written here (scipy over 4x4 DH matrices built in this file, not the library's
forward kinematics), on the same samples with the true joint values: dhscope's answer
must be as close to the truth as it, within 1.1x (the issue's bar).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from dhscope import identify_recording, to_document
from dhscope.app.cli import main
from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.segment import split_recording
from dhscope.identify.simulate.continuous_take import SimulatedTake, simulate_take
from tests import tracker_files as tf
from tests.correlated_noise import ar1_noise
from tests.test_inputs import SKEW6, SKEW6_HOME, TRACKED_POINT, _one_way_first, _robot

NOISE = 5e-5
"""Tracker noise per coordinate (m): 0.05 mm, as in the issue."""

WITHIN_PLAIN_FIT = 1.1
"""dhscope's FK error against the truth over at most this many times the plain
known-joint fit's (the issue's bar; the two are the same maximum-likelihood model,
dhscope also estimating the log's clock offset, so they agree to a few per cent)."""

NOISE_FREE_EXACT = 1e-6
"""A noise-free take with its log: the tracked point within 1 um of the truth
everywhere (rounding leaves ~1e-15 m; a clock offset left unestimated, 5 samples at
100 Hz, leaves millimetres)."""

LOG_CLOCK = 1234.5
"""The controller's clock at the take's first sample (s): never the tracker's."""

CONFIGURATIONS = 500
"""Random configurations (uniform in +-pi per joint) the FK errors are averaged over."""

PREDICTED_WITHIN = (0.5, 2.0)
"""The measured FK error (RMS over seeds) over the predicted one: the issue's bar for
an uncertainty that holds (8 seeds: the ratio's own spread is about 15 %)."""

CORRELATED_SEEDS = 8
CORRELATED_LAG1 = 0.9
"""Tracker noise correlated along the take (AR(1) per coordinate, lag-1 0.9): a white
model would understate the std about sqrt(19) = 4.4x."""

HOME_DEG = ",".join(f"{math.degrees(h):.12g}" for h in SKEW6_HOME)


# --- an independent forward kinematics and the plain known-q fit ----------------------


def _dh(a: float, alpha: float, d: float, theta: np.ndarray) -> np.ndarray:
    """(M, 4, 4) Rz(theta) Tz(d) Tx(a) Rx(alpha), written out entry by entry."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    m = np.zeros((len(theta), 4, 4))
    m[:, 0, 0], m[:, 0, 1], m[:, 0, 2], m[:, 0, 3] = ct, -st * ca, st * sa, a * ct
    m[:, 1, 0], m[:, 1, 1], m[:, 1, 2], m[:, 1, 3] = st, ct * ca, -ct * sa, a * st
    m[:, 2, 1], m[:, 2, 2], m[:, 2, 3] = sa, ca, d
    m[:, 3, 3] = 1.0
    return m


def _fk(base: np.ndarray, rows: np.ndarray, point: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M, 3) the tracked point of base . prod A_i(theta_i + q_i) . point (all revolute)."""
    t = np.broadcast_to(base, (len(q), 4, 4))
    for i, (a, alpha, d, theta) in enumerate(rows):
        t = t @ _dh(a, alpha, d, theta + q[:, i])
    return (t @ np.append(point, 1.0))[:, :3]


def _unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    base = np.eye(4)
    base[:3, :3] = Rotation.from_rotvec(x[:3]).as_matrix()
    base[:3, 3] = x[3:6]
    return base, x[6:30].reshape(6, 4), x[30:33]


def _plain_known_q_fit(points: np.ndarray, q: np.ndarray) -> tuple:
    """Least squares of every DH parameter, the base and the tool point on the samples
    with their joint values (redundant parameters left to the solver: the FK is what
    is compared), started from the truth."""
    x0 = np.concatenate([np.zeros(6), SKEW6.as_array().ravel(), TRACKED_POINT])

    def residuals(x: np.ndarray) -> np.ndarray:
        return (_fk(*_unpack(x), q) - points).ravel()

    return _unpack(least_squares(residuals, x0, method="lm", xtol=1e-14, ftol=1e-14).x)


def _fk_rms(base: np.ndarray, rows: np.ndarray, point: np.ndarray) -> float:
    """RMS distance (m) of the tracked point from the truth's over random configurations."""
    q = np.random.default_rng(7).uniform(-math.pi, math.pi, (CONFIGURATIONS, 6))
    truth = _fk(np.eye(4), SKEW6.as_array(), TRACKED_POINT, q)
    return math.sqrt(float((np.linalg.norm(_fk(base, rows, point, q) - truth, axis=1) ** 2).mean()))


def _reported(doc: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The base, DH rows and tracked point of a JSON document (SI)."""
    rows = np.array([[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["dh"]])
    return np.array(doc["base"]), rows, np.array(doc["tracked_point"])


# --- the take and its log ---------------------------------------------------------------


def _take(
    tmp_path: Path, noise: float, seed: int, log_scale: float = 1.0, log_every: int = 1
) -> SimulatedTake:
    """take.npy and rtde.csv (UR RTDE columns, the controller's clock) in tmp_path;
    ``log_scale`` multiplies joint 2's logged values (a wrong gear ratio); the log holds
    every ``log_every``-th tracker sample (a controller logging slower)."""
    robot = _robot(SKEW6, SKEW6_HOME, "skew6")
    take = simulate_take(robot, noise=noise, sweeps=_one_way_first(robot), seed=seed)
    tf.write_npy(tmp_path / "take.npy", take.times, take.points)
    logged = take.q.copy()
    logged[:, 1] = SKEW6_HOME[1] + log_scale * (logged[:, 1] - SKEW6_HOME[1])
    header = "timestamp," + ",".join(f"actual_q_{j}" for j in range(6))
    rows = np.column_stack([take.times + LOG_CLOCK, logged])[::log_every]
    np.savetxt(tmp_path / "rtde.csv", rows, delimiter=",", header=header, comments="", fmt="%.9f")
    return take


def _fitted_samples(tmp_path: Path) -> np.ndarray:
    """Indices into the take of the samples the identification uses (the log's sweeps)."""
    rec = read_recording(str(tmp_path / "take.npy"))
    _, split = split_recording(rec, "RRRRRR", tmp_path / "rtde.csv")
    return np.concatenate([np.arange(s.start, s.end) for s in split.sweeps])


def _identify(tmp_path: Path):
    return identify_recording(
        tmp_path / "take.npy", "RRRRRR", home=SKEW6_HOME, joint_log=tmp_path / "rtde.csv"
    )


# --- tests ------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    ("seed", "log_every"), [(1, 1), (2, 1), (3, 1), (4, 2)], ids=["1", "2", "3", "log-50Hz"]
)
def test_a_take_with_its_log_is_as_close_to_the_truth_as_a_plain_known_q_fit(
    tmp_path, seed, log_every
):
    # The plain fit gets the true joint value of every sample; dhscope reads them from the
    # log (at half the tracker's rate for log-50Hz: a ROS driver under a 100 Hz tracker).
    take = _take(tmp_path, NOISE, seed, log_every=log_every)
    ident = _identify(tmp_path)
    assert ident.estimator == "known-joints"
    ours = _fk_rms(*_reported(to_document(ident)))
    used = _fitted_samples(tmp_path)
    plain = _fk_rms(*_plain_known_q_fit(take.points[used], take.q[used]))
    assert ident.known_joints is not None and ident.known_joints.samples == len(used)
    assert ours <= WITHIN_PLAIN_FIT * plain, (ours, plain)
    # The log's clock, moved from the split's alignment onto the tracker's: the take and
    # the log sample the same instants, so the truth is a whole number of samples.
    shift = ident.known_joints.clock_offset * 100.0
    assert abs(shift - round(shift)) < 0.01 * log_every, shift


def test_a_noise_free_take_with_its_log_is_exact(tmp_path):
    _take(tmp_path, 0.0, 1)
    ident = _identify(tmp_path)
    assert ident.estimator == "known-joints"
    base, rows, point = _reported(to_document(ident))
    q = np.random.default_rng(3).uniform(-math.pi, math.pi, (CONFIGURATIONS, 6))
    truth = _fk(np.eye(4), SKEW6.as_array(), TRACKED_POINT, q)
    assert float(np.linalg.norm(_fk(base, rows, point, q) - truth, axis=1).max()) < NOISE_FREE_EXACT


@pytest.mark.slow
def test_correlated_noise_is_carried_into_the_predicted_error(tmp_path):
    measured, predicted = [], []
    for seed in range(CORRELATED_SEEDS):
        folder = tmp_path / str(seed)
        folder.mkdir()
        take = _take(folder, 0.0, seed)
        noise = ar1_noise(
            np.random.default_rng(100 + seed), len(take.points), CORRELATED_LAG1, NOISE
        )
        tf.write_npy(folder / "take.npy", take.times, take.points + noise)
        ident = _identify(folder)
        cal = ident.known_joints
        assert cal is not None and cal.noise_kind == "ar1"
        assert any("are correlated, lag-1" in w for w in ident.warnings)
        measured.append(_fk_rms(*_reported(to_document(ident))))
        predicted.append(cal.fk_rms)
    ratio = math.sqrt(np.mean(np.square(measured)) / np.mean(np.square(predicted)))
    assert PREDICTED_WITHIN[0] <= ratio <= PREDICTED_WITHIN[1], ratio


def test_the_report_names_the_estimator(tmp_path):
    _take(tmp_path, NOISE, 4)
    doc = to_document(_identify(tmp_path))
    assert doc["estimator"]["kind"] == "known-joints"
    assert doc["estimator"]["name"] == "known joint values (Mooring-Roth-Driels)"
    assert doc["estimator"]["calibration_index"] == 3
    kj = doc["known_joints"]
    assert kj["residual_rms"] < 1.2 * NOISE and kj["noise_model"] == "white"
    # Without the log the take is split by its motion and the sweeps' geometry answers.
    without = to_document(identify_recording(tmp_path / "take.npy", "RRRRRR", home=SKEW6_HOME))
    assert without["estimator"]["kind"] == "sweep-geometry"
    assert without["estimator"]["calibration_index"] == 2 and "known_joints" not in without


def test_a_log_that_does_not_describe_the_take_is_not_used(tmp_path):
    # Joint 2 logged 5 % off (a wrong gear ratio): 6 deg at the end of its 120 deg sweep,
    # which no chain explains; the sweep geometry is kept and the warning says why.
    _take(tmp_path, NOISE, 5, log_scale=1.05)
    ident = _identify(tmp_path)
    assert ident.estimator == "sweep-geometry"
    assert any(w.startswith("joint values not used:") for w in ident.warnings)


@pytest.mark.slow
def test_the_cli_prints_the_estimator_of_a_take_with_its_joint_log(tmp_path, capsys):
    _take(tmp_path, NOISE, 6)
    take, log = str(tmp_path / "take.npy"), str(tmp_path / "rtde.csv")
    args = ["identify", take, "--joint-types", "RRRRRR", f"--home={HOME_DEG}"]
    assert main([*args, "--joint-log", log]) == 0
    out = capsys.readouterr().out
    assert "estimator: known joint values (Mooring-Roth-Driels), calibration index 3" in out
    assert "joint log clock moved by" in out
    assert main(args) == 0
    assert "estimator: sweep geometry, calibration index 2" in capsys.readouterr().out

"""Tests of identify.simulate and ``dhscope simulate``: protocol, imperfections, files, identify.

Truth is independent of the simulator: yourdfpy's forward kinematics of the URDFs
(every simulated point, and the identified chains, are compared with it), the
bundled robots' nominal tables as the paper prints them (test_robots checks the
files against the paper), and numpy statistics for the noise. Recordings are read
back through identify.readers, as ``dhscope identify OUTDIR`` reads them.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from dhscope.app.cli import main
from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import table_difference
from dhscope.identify.forms.kinematics import end_pose
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.robots import bundled_robot_names, load_robot
from dhscope.identify.io.urdf import load_chain
from dhscope.identify.pipeline import identify
from dhscope.identify.simulate.recordings import OUTLIER_DISTANCE, simulate, write_recording

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
URDF_DIR = SHARED / "urdf"
SHARED_URDFS = (
    sorted(str(p.relative_to(URDF_DIR)) for p in URDF_DIR.rglob("*.urdf"))
    if URDF_DIR.is_dir()
    else []
)

SAMPLES = 120
"""Samples per joint in these tests: enough for the bounds below, fast to fit."""

NOISE = 0.05e-3
"""The issue's noise level (m): 0.05 mm, a good optical tracker."""

NOISE_FREE_FK = 1e-6
"""Identified chain against the URDF, noise-free (m): the issue's bound; written
coordinates have 1e-9 m resolution, fits are exact to ~1e-10 m."""

URDF_SAMPLES = 200
"""Samples per joint for the URDF round trips (the bound below is stated for it)."""

NOISY_FK = 2e-3
"""Identified chain against the URDF with 0.05 mm noise, anywhere inside the limits
(m, and rotation entries x 1 m). Axis directions are known to ~1e-4 rad from 0.1 m
arcs, times ~1 m lever arms over 6-7 joints. Measured over ten seeds at 200 samples:
<= 0.47 mm for iiwa7, Panda, Sawyer and UR3; <= 1.4 mm for the Jaco, whose default
home (j2 = j3 = 180 deg, mid-range) folds the arm so that the tracked point passes
only 26-36 mm from axes 1 and 4. A wrong chain is off by centimetres."""

NOMINAL_LENGTH = 0.5e-3
"""Identified a and d against the nominal with 0.05 mm noise (m); measured <= 0.13 mm
over ten seeds for the six robots tracked 0.1 m off the last axis."""

NOMINAL_ANGLE = math.radians(0.1)
"""Identified alpha and theta against the nominal with 0.05 mm noise; measured <= 0.03 deg."""

NOMINAL_FK = 1e-3
"""Frame n against the nominal's over random configurations with 0.05 mm noise (m),
with each robot's own tracked point (iiwa7: only 5 mm off its last axis); measured
<= 0.45 mm."""

EXACT = 1e-9
"""Noise-free simulated points against yourdfpy's pose of the tracked point (m)."""


def shared_path(rel: str) -> Path:
    if not URDF_DIR.is_dir():
        pytest.skip(f"needs {URDF_DIR} (real URDFs, in ../shared/ beside the repo)")
    return URDF_DIR / rel


def yourdfpy_pose(chain, q: np.ndarray) -> np.ndarray:
    model = chain.model.urdf
    model.update_cfg(dict(zip(chain.joint_names, q, strict=True)))
    return model.get_transform(chain.end_link, chain.base_link)


def written_and_read(recording, folder: Path):
    write_recording(recording, folder)
    return read_recording([folder])


def identify_from_yaml(recording, **kwargs):
    """The identification with nothing but what recording.yaml says (no flags)."""
    joint_types = "".join(m.type for m in recording.meta)
    home = np.array([m.home for m in recording.meta])
    conv = resolve_conventions(has_nominal=kwargs.get("nominal") is not None)
    return identify(recording, joint_types, conv, home=home, **kwargs), home


def max_fk_deviation(chain, table, home: np.ndarray, count: int = 40) -> float:
    """Largest position and rotation deviation (m; rotation entries x 1 m) of the
    identified chain from the URDF at random joint values inside the limits, up to
    the constant end offset fixed at home."""
    offset = np.linalg.inv(yourdfpy_pose(chain, home)) @ end_pose(table, home)
    lim = chain.limits
    worst = 0.0
    for q in np.random.default_rng(11).uniform(lim[:, 0], lim[:, 1], size=(count, chain.n)):
        diff = yourdfpy_pose(chain, q) @ offset - end_pose(table, q)
        worst = max(worst, float(np.linalg.norm(diff[:3, 3])), float(np.abs(diff[:3, :3]).max()))
    return worst


# --------------------------------------------------------------------------- URDFs


@pytest.mark.shared
@pytest.mark.parametrize("rel", SHARED_URDFS or ["(none)"])
def test_urdf_simulate_identify_follows_the_urdf(rel: str, tmp_path: Path) -> None:
    chain = load_chain(shared_path(rel))
    for noise, bound in ((0.0, NOISE_FREE_FK), (NOISE, NOISY_FK)):
        recording = simulate(chain, samples=URDF_SAMPLES, noise=noise, seed=5)
        back = written_and_read(recording, tmp_path / f"noise{noise}")
        assert back.end_link == chain.end_link and back.robot == str(shared_path(rel))
        ident, home = identify_from_yaml(back, tracked_offsets=recording.tracked_offsets)
        assert max_fk_deviation(chain, ident.table, home) < bound, f"noise {noise}"


@pytest.mark.shared
@pytest.mark.parametrize("rel", SHARED_URDFS or ["(none)"])
def test_urdf_points_are_the_urdfs_tracked_point(rel: str) -> None:
    """Every noise-free sample is yourdfpy's pose of the tracked point at the commanded q;
    the default point is 0.1 m off the last axis, level with the end link origin."""
    chain = load_chain(shared_path(rel))
    recording = simulate(chain, samples=7)
    home = np.array([m.home for m in recording.meta])
    local = np.append(recording.tracked_point, 1.0)
    for i, (joint, meta) in enumerate(zip(recording.joints, recording.meta, strict=True)):
        for k, value in enumerate(np.linspace(meta.start, meta.end, 7)):
            q = home.copy()
            q[i] = value
            assert np.linalg.norm(joint.points[k] - (yourdfpy_pose(chain, q) @ local)[:3]) < EXACT
    end = yourdfpy_pose(chain, home)
    last = chain.joint_axes(home)[-1]
    point = (end @ local)[:3]
    radial = np.cross(point - last.point, last.direction)
    assert np.linalg.norm(radial) == pytest.approx(0.1, abs=EXACT)
    assert abs((point - end[:3, 3]) @ last.direction) < EXACT


# --------------------------------------------------------------------------- paper robots


@pytest.mark.parametrize("name", bundled_robot_names())
def test_paper_robots_identify_back_to_their_nominal(name: str, tmp_path: Path) -> None:
    robot = load_robot(name)
    point = np.array([0.1, 0.0, 0.0]) if name == "iiwa7" else None  # see NOMINAL_FK
    for noise, length_tol, angle_tol in ((0.0, 1e-7, 1e-7), (NOISE, NOMINAL_LENGTH, NOMINAL_ANGLE)):
        recording = simulate(robot, samples=SAMPLES, noise=noise, seed=2, tracked_point=point)
        back = written_and_read(recording, tmp_path / f"n{noise}")
        ident, home = identify_from_yaml(
            back, nominal=robot.dh, tracked_offsets=recording.tracked_offsets
        )
        assert np.abs(home - robot.home).max() < 1e-12
        diff = table_difference(ident.table, robot.dh)
        assert np.abs(diff[:, [0, 2]]).max() < length_tol, f"noise {noise}: a/d"
        assert np.abs(diff[:, [1, 3]]).max() < angle_tol, f"noise {noise}: alpha/theta"


@pytest.mark.parametrize("name", bundled_robot_names())
def test_paper_robots_with_their_own_tracked_point(name: str) -> None:
    robot = load_robot(name)
    recording = simulate(robot, samples=SAMPLES, noise=NOISE, seed=3)
    ident = identify(
        recording,
        robot.joint_types,
        resolve_conventions(has_nominal=True),
        home=robot.home,
        nominal=robot.dh,
        tracked_offsets=recording.tracked_offsets,
    )
    assert ident.comparison is not None and ident.comparison.fk_max < NOMINAL_FK


def test_bundled_recording_moves_like_the_bundled_urdf(tmp_path: Path) -> None:
    """The UR3 (real URDF): joint values in recording.yaml are the URDF's, the tracked
    point is in its end link, and the yaml-only identification follows yourdfpy."""
    robot = load_robot("ur3")
    chain = load_chain(robot.urdf)
    back = written_and_read(simulate(robot, samples=SAMPLES), tmp_path)
    assert back.end_link == chain.end_link and back.robot == "ur3"
    assert [m.name for m in back.meta] == list(chain.joint_names)
    home = np.array([m.home for m in back.meta])
    # The first sample of joint 1 is the URDF's end link carrying the tracked point at start.
    q = home.copy()
    q[0] = back.meta[0].start
    expected = (yourdfpy_pose(chain, q) @ np.append(back.tracked_point, 1.0))[:3]
    assert np.linalg.norm(back.joints[0].points[0] - expected) < 1e-8
    ident, _ = identify_from_yaml(back)
    assert max_fk_deviation(chain, ident.table, home) < NOISE_FREE_FK


def test_cobra_prismatic_offset_is_the_papers() -> None:
    """The paper's COBRA recording needed [0.1, 0, 0] subtracted from joint 3: so does ours."""
    recording = simulate(load_robot("cobra650"), samples=SAMPLES)
    assert list(recording.tracked_offsets) == [3]
    assert np.abs(recording.tracked_offsets[3] - [0.1, 0.0, 0.0]).max() < 1e-12


# --------------------------------------------------------------------------- imperfections


def test_noise_is_isotropic_gaussian_of_the_given_size() -> None:
    robot = load_robot("irb140")
    clean = simulate(robot, samples=2000)
    noisy = simulate(robot, samples=2000, noise=1e-3, seed=4)
    residual = np.vstack(
        [n.points - c.points for n, c in zip(noisy.joints, clean.joints, strict=True)]
    )
    assert np.abs(residual.mean(axis=0)).max() < 1e-4
    assert np.allclose(residual.std(axis=0), 1e-3, rtol=0.05)
    assert np.abs(np.corrcoef(residual.T) - np.eye(3)).max() < 0.05


def test_seed_reproduces_and_changes() -> None:
    robot = load_robot("ur3")
    a = simulate(robot, samples=50, noise=1e-4, seed=1)
    b = simulate(robot, samples=50, noise=1e-4, seed=1)
    c = simulate(robot, samples=50, noise=1e-4, seed=2)
    assert all(np.array_equal(x.points, y.points) for x, y in zip(a.joints, b.joints, strict=True))
    assert not np.array_equal(a.joints[0].points, c.joints[0].points)


def test_outliers_count_and_distance() -> None:
    robot = load_robot("ur3")
    clean = simulate(robot, samples=200)
    dirty = simulate(robot, samples=200, outlier_fraction=0.05, seed=3)
    for c, d in zip(clean.joints, dirty.joints, strict=True):
        moved = np.linalg.norm(d.points - c.points, axis=1)
        assert np.count_nonzero(moved) == 10
        assert np.all(
            (moved[moved > 0] >= OUTLIER_DISTANCE[0]) & (moved[moved > 0] <= OUTLIER_DISTANCE[1])
        )


def test_jitter_moves_points_by_the_joint_error() -> None:
    """Revolute jitter of 0.01 deg at ~0.5 m moves the point by ~0.1 mm: check the scale."""
    robot = load_robot("ur3")
    clean = simulate(robot, samples=500)
    jittered = simulate(robot, samples=500, jitter=math.radians(0.01), seed=1)
    moved = np.linalg.norm(jittered.joints[0].points - clean.joints[0].points, axis=1)
    assert 1e-5 < np.median(moved) < 1e-3


def test_limit_ranges_and_protocol_override() -> None:
    robot = load_robot("mico")
    by_limits = simulate(robot, samples=10, ranges="limits")
    j2 = by_limits.meta[1]
    assert (j2.start, j2.end) == (robot.joints[1].lower, robot.joints[1].upper)
    assert by_limits.meta[0].end - by_limits.meta[0].start == pytest.approx(math.radians(350))


@pytest.mark.shared
def test_protocol_on_a_urdf() -> None:
    chain = load_chain(shared_path("iiwa7.urdf"))
    robot = load_robot("iiwa7")
    recording = simulate(chain, samples=10, protocol=robot.joints)
    assert [m.name for m in recording.meta] == list(chain.joint_names)
    assert [(m.home, m.start, m.end) for m in recording.meta] == [
        (j.home, j.start, j.end) for j in robot.joints
    ]
    with pytest.raises(InputError, match="protocol has 4 joints"):
        simulate(chain, protocol=load_robot("cobra650").joints)


@pytest.mark.parametrize(
    ("kwargs", "option"),
    [
        ({"samples": 2}, "--samples"),
        ({"samples": 2.5}, "--samples"),
        ({"noise": -1.0}, "--noise-mm"),
        ({"noise": math.nan}, "--noise-mm"),
        ({"jitter": -0.1}, "--jitter-deg"),
        ({"outlier_fraction": 0.7}, "--outliers"),
        ({"ranges": "everything"}, "--ranges"),
    ],
)
def test_bad_settings_are_input_errors(kwargs: dict, option: str) -> None:
    with pytest.raises(InputError, match=option):
        simulate(load_robot("ur3"), **kwargs)


# --------------------------------------------------------------------------- files and CLI


def test_recording_yaml_schema(tmp_path: Path) -> None:
    robot = load_robot("cobra650")
    files = write_recording(simulate(robot, samples=20), tmp_path)
    assert [f.name for f in files] == ["j1.csv", "j2.csv", "j3.csv", "j4.csv", "recording.yaml"]
    doc = yaml.safe_load((tmp_path / "recording.yaml").read_text())
    assert doc["source"] == "cobra650" and doc["end_link"] == "flange" and doc["units"] == "m"
    assert doc["tracked_point"] == pytest.approx([0.1, 0.0, 0.0])
    assert doc["tracked_offsets"][3] == pytest.approx([0.1, 0.0, 0.0])
    for entry, joint in zip(doc["joints"], robot.joints, strict=True):
        assert set(entry) == {"name", "type", "home", "start", "end", "file"}
        assert (entry["name"], entry["type"]) == (joint.name, joint.type)
        assert (entry["home"], entry["start"], entry["end"]) == (joint.home, joint.start, joint.end)
    rows = np.loadtxt(tmp_path / "j1.csv", delimiter=",")
    assert rows.shape == (20, 4) and np.all(np.diff(rows[:, 0]) > 0)


def cli(argv: list[str]) -> int:
    """The real entry point, with its one-line error handling."""
    return main(argv)


def test_cli_writes_an_identifiable_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "sim"
    assert (
        cli(["simulate", "ur3", str(out), "--samples", "60", "--noise-mm", "0.01", "--seed", "3"])
        == 0
    )
    printed = capsys.readouterr().out
    assert "dhscope identify" in printed and str(out) in printed
    back = read_recording([out])
    ident, _ = identify_from_yaml(back, nominal=load_robot("ur3").dh)
    assert (
        np.abs(table_difference(ident.table, load_robot("ur3").dh)[:, [0, 2]]).max()
        < NOMINAL_LENGTH
    )


def test_cli_tracked_point_and_errors(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert (
        cli(
            [
                "simulate",
                "irb140",
                str(tmp_path / "a"),
                "--samples",
                "10",
                "--tracked-point",
                "0.05,0.02,0",
            ]
        )
        == 0
    )
    doc = yaml.safe_load((tmp_path / "a" / "recording.yaml").read_text())
    assert doc["tracked_point"] == pytest.approx([0.05, 0.02, 0.0])
    capsys.readouterr()
    for argv, message in (
        (["simulate", "nosuchrobot", str(tmp_path / "b")], "unknown robot"),
        (["simulate", "ur3", str(tmp_path / "c"), "--tracked-point", "1,2"], "--tracked-point"),
        (["simulate", "ur3", str(tmp_path / "d"), "--end-link", "x"], "URDF source only"),
        (["simulate", str(tmp_path / "missing.urdf"), str(tmp_path / "e")], "does not exist"),
    ):
        assert cli(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("dhscope: ") and message in err and err.count("\n") == 1


def test_cli_from_a_robot_yaml(tmp_path: Path) -> None:
    robot_file = tmp_path / "scara.yaml"
    robot_file.write_text(
        "joint_types: RRPR\ndh: [[0.4, 0, 0.2, 0], [0.25, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]\n"
    )
    assert cli(["simulate", str(robot_file), str(tmp_path / "out"), "--samples", "30"]) == 0
    back = read_recording([tmp_path / "out"])
    assert back.robot == str(robot_file) and back.end_link == "flange"
    assert "".join(m.type for m in back.meta) == "RRPR"


@pytest.mark.shared
def test_cli_from_a_urdf_with_an_end_link(tmp_path: Path) -> None:
    panda = shared_path("panda.urdf")
    out = tmp_path / "panda"
    assert (
        cli(["simulate", str(panda), str(out), "--samples", "20", "--end-link", "panda_link8"]) == 0
    )
    back = read_recording([out])
    assert back.end_link == "panda_link8" and len(back.meta) == 7

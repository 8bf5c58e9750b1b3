"""Standard DH, modified DH, Hayati's rows and the POE: one robot written four ways.

Truth: the chain that made the axes (random chains, classic arms, the bundled
robots' nominal tables, the real URDFs' own forward kinematics): each form of the
identification must move the tracked point as the truth does. The elementary
transforms are written out here, not taken from the library; Franka's published
modified table is typed here from Franka's documentation.
"""

from __future__ import annotations

import math
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dhscope.identify.errors import InputError
from dhscope.identify.forms.all_forms import kinematic_forms, modified_comparison
from dhscope.identify.forms.dh import DHTable, table_difference
from dhscope.identify.forms.export import (
    MODIFIED_CSV_COLUMNS,
    rtb_snippet,
    table_csv,
    table_latex,
    table_markdown,
    table_yaml,
)
from dhscope.identify.forms.hayati import (
    HayatiChain,
    HayatiRow,
    hayati_end_pose,
    hayati_matrices,
    hayati_row_between,
)
from dhscope.identify.forms.kinematics import end_pose, frame_poses
from dhscope.identify.forms.modified import (
    ModifiedTable,
    modified_end_pose,
    modified_frame_poses,
    modified_matrices,
    modified_motion_pose,
    modified_to_standard,
    standard_to_modified,
)
from dhscope.identify.forms.poe import poe_end_pose
from dhscope.identify.geometry.conventions import Conventions, resolve_conventions
from dhscope.identify.geometry.fits import JointAxis
from dhscope.identify.io.robots import bundled_robot_names, load_robot, parse_robot, robot_to_yaml
from dhscope.identify.io.urdf import load_chain, model_identification
from dhscope.identify.pipeline import Identification, identify_axes
from tests.conftest import REPO, run_dhscope
from tests.synthetic import COBRA_LIKE, PUMA560, SCARA, STANFORD, UR3, pose
from tests.test_identify_synthetic import chains

SAME_FK = 1e-9
"""The issue's bound: every form moves the tracked point as the truth does (m)."""

EXACT = 1e-12
"""Numbers regrouped or typed twice (m, rad): rounding only."""

SHARED_URDF = REPO.parent / "shared" / "urdf"
URDFS = (
    sorted(str(p.relative_to(SHARED_URDF)) for p in SHARED_URDF.rglob("*.urdf"))
    if (SHARED_URDF.is_dir())
    else []
)

# Franka's documentation, "Denavit-Hartenberg parameters" (modified, Craig):
# joint: a (m), d (m), alpha (rad); theta = q_i. The last row is the flange.
FRANKA_MODIFIED = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.316, math.pi / 2),
    (0.0825, 0.0, math.pi / 2),
    (-0.0825, 0.384, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.088, 0.0, math.pi / 2),
]
FRANKA_FLANGE = (0.0, 0.107, 0.0)


# --------------------------------------------------------------------------- helpers


def rot(axis: str, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    m = np.eye(4)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def trans(axis: str, dist: float) -> np.ndarray:
    m = np.eye(4)
    m["xyz".index(axis), 3] = dist
    return m


def exact_axes(table: DHTable, home: np.ndarray) -> list[JointAxis]:
    """Axis i = z_{i-1} of the truth at ``home``, through frame i-1's origin."""
    frames = frame_poses(table, home)
    return [
        JointAxis(jt, frames[i][:3, 3].copy(), frames[i][:3, 2].copy())  # type: ignore[arg-type]
        for i, jt in enumerate(table.joint_types)
    ]


def random_q(joint_types: str, rng: np.random.Generator, count: int = 40) -> np.ndarray:
    lo = np.array([-math.pi if t == "R" else -0.2 for t in joint_types])
    return rng.uniform(lo, -lo, (count, len(joint_types)))


def form_poses(ident: Identification) -> dict[str, Callable[[np.ndarray], np.ndarray]]:
    """Each form's pose of its last frame as a function of q."""
    forms = kinematic_forms(ident)
    return {
        "standard": lambda q: end_pose(forms.standard, q),
        "modified": lambda q: modified_end_pose(forms.modified, q),
        "modified->standard": lambda q: end_pose(modified_to_standard(forms.modified), q),
        "hayati": lambda q: hayati_end_pose(forms.hayati, q),
        "poe": lambda q: poe_end_pose(forms.poe, q),
    }


def assert_forms_track(
    ident: Identification,
    truth_point: Callable[[np.ndarray], np.ndarray],
    home: np.ndarray,
    q: np.ndarray,
) -> None:
    """Every form, given the tracked point where the truth has it at ``home``, moves it
    as the truth does over ``q`` (SAME_FK), and all forms share the last frame."""
    expected = truth_point(q)
    p_home = np.append(truth_point(home[None])[0], 1.0)
    poses = form_poses(ident)
    reference = poses["standard"](q)
    for name, fk in poses.items():
        local = np.linalg.inv(fk(home)) @ p_home
        got = (fk(q) @ local)[..., :3]
        err = float(np.linalg.norm(got - expected, axis=-1).max())
        assert err < SAME_FK, f"{name}: tracked point off by {err:.3g} m"
        assert np.abs(fk(q) - reference).max() < SAME_FK, f"{name}: another last frame"


def dh_truth_point(truth: DHTable, local: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    ph = np.append(local, 1.0)
    return lambda q: (end_pose(truth, q) @ ph)[..., :3]


CONVENTION_CASES = {
    "recommended": {},
    "paper-rules": {"sign_rule": "paper", "parallel_origin": "paper"},
    "continuity": {"sign_rule": "continuity", "parallel_origin": "previous-origin"},
}


def conventions(case: str) -> Conventions:
    return resolve_conventions(**CONVENTION_CASES[case])  # type: ignore[arg-type]


# --------------------------------------------------------------------------- elementary


def test_transforms_are_the_written_products() -> None:
    rng = np.random.default_rng(0)
    for a, alpha, d, theta, beta in rng.uniform(-2, 2, (20, 5)):
        craig = rot("x", alpha) @ trans("x", a) @ rot("z", theta) @ trans("z", d)
        assert np.abs(modified_matrices(a, alpha, d, theta) - craig).max() < EXACT
        hayati = rot("z", theta) @ trans("x", a) @ rot("x", alpha) @ rot("y", beta)
        assert np.abs(hayati_matrices(theta, a, alpha, beta) - hayati).max() < EXACT


def test_hayati_chain_fk_is_the_written_product_for_both_joint_types() -> None:
    rng = np.random.default_rng(2)
    rows = (
        HayatiRow(*rng.uniform(-1, 1, 4)),
        DHTable.from_array([rng.uniform(-1, 1, 4)], "R").rows[0],
        HayatiRow(*rng.uniform(-1, 1, 4)),
    )
    base = pose(0.1, 0.2, 0.3, (0.4, 0.5, 0.6))
    chain = HayatiChain(rows, "RRP", base)
    q = rng.uniform(-1, 1, (5, 3))
    for qi, got in zip(q, hayati_end_pose(chain, q), strict=True):
        h1, dh2, h3 = rows
        expected = (
            base
            @ rot("z", h1.theta + qi[0])
            @ trans("x", h1.a)
            @ rot("x", h1.alpha)
            @ rot("y", h1.beta)
            @ rot("z", dh2.theta + qi[1])
            @ trans("z", dh2.d)
            @ trans("x", dh2.a)
            @ rot("x", dh2.alpha)
            @ trans("z", qi[2])
            @ rot("z", h3.theta)
            @ trans("x", h3.a)
            @ rot("x", h3.alpha)
            @ rot("y", h3.beta)
        )
        assert np.abs(got - expected).max() < EXACT


def test_poe_is_the_matrix_exponential_of_its_twists() -> None:
    ident = identify_axes(
        exact_axes(
            DHTable(STANFORD.rows, STANFORD.joint_types, pose(0.3, -0.2, 0.1, (0.1, 0, 0))),
            np.zeros(6),
        ),
        resolve_conventions(),
    )
    model = kinematic_forms(ident).poe
    for q in random_q(model.joint_types, np.random.default_rng(1), 10):
        out = np.eye(4)
        for (w, v), qi in zip(((s[:3], s[3:]) for s in model.screws), q, strict=True):
            twist = np.zeros((4, 4))
            twist[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
            twist[:3, 3] = v
            out = out @ scipy.linalg.expm(twist * qi)
        assert np.abs(poe_end_pose(model, q) - out @ model.home).max() < SAME_FK
        # Revolute screws are unit rotations; v = -w x p for a point of the axis.
    revolute = np.array([t == "R" for t in model.joint_types])
    assert np.allclose(np.linalg.norm(model.screws[revolute, :3], axis=1), 1.0)
    assert np.allclose(model.screws[~revolute, :3], 0.0)


def test_modified_frames_are_on_their_own_axes() -> None:
    """Frame i of the modified table has z on axis i (standard: on axis i+1)."""
    truth = DHTable(PUMA560.rows, PUMA560.joint_types, pose(0.2, 0.1, -0.3, (0.1, 0.2, 0.3)))
    home = np.radians([10, -20, 30, 15, -40, 25])
    mod = standard_to_modified(truth)
    std_frames = frame_poses(truth, home)
    mod_frames = modified_frame_poses(mod, home)
    for i in range(1, truth.n + 1):
        z_axis, p_axis = std_frames[i - 1][:3, 2], std_frames[i - 1][:3, 3]
        assert np.abs(mod_frames[i][:3, 2] - z_axis).max() < EXACT
        off = mod_frames[i][:3, 3] - p_axis
        assert np.linalg.norm(off - (off @ z_axis) * z_axis) < EXACT
    assert np.abs(mod_frames[-1] - std_frames[-1]).max() < EXACT


def test_craig_motions_carry_each_modified_frame_onto_the_next() -> None:
    table = standard_to_modified(
        DHTable(STANFORD.rows, STANFORD.joint_types, pose(0.1, 0.2, 0.3, (0.0, 0.1, 0.2)))
    )
    q = np.array([0.3, -0.2, 0.05, 0.4, -0.3, 0.2])
    frames = modified_frame_poses(table, q)
    for step in range(1, table.n + 2):
        start = modified_motion_pose(table, q, step, 0.0)
        assert np.abs(start - frames[step - 1]).max() < EXACT
        assert np.abs(modified_motion_pose(table, q, step, 4.0) - frames[step]).max() < EXACT
        # After alpha and a (phase 2) the origin is on axis `step` (x_{i-1} reached it).
        row = table.with_flange()[step - 1]
        halfway = modified_motion_pose(table, q, step, 2.0)
        expected = frames[step - 1] @ rot("x", row[1]) @ trans("x", row[0])
        assert np.abs(halfway - expected).max() < EXACT
    with pytest.raises(ValueError, match="outside"):
        modified_motion_pose(table, q, table.n + 2, 1.0)


# --------------------------------------------------------------------------- same FK


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains(), st.sampled_from(sorted(CONVENTION_CASES)))
def test_random_chains_every_form_moves_the_tracked_point_alike(chain, case) -> None:
    truth, home = chain
    ident = identify_axes(exact_axes(truth, home), conventions(case), home=home)
    local = np.array([0.07, -0.03, 0.02])
    q = random_q(truth.joint_types, np.random.default_rng(3))
    assert_forms_track(ident, dh_truth_point(truth, local), home, q)


CLASSIC = {
    "puma560": PUMA560,
    "stanford": STANFORD,
    "scara": SCARA,
    "ur3": UR3,
    "cobra-like": COBRA_LIKE,
}


@pytest.mark.parametrize("name", sorted(CLASSIC))
@pytest.mark.parametrize("with_nominal", [False, True])
def test_classic_arms_every_form_moves_the_tracked_point_alike(name, with_nominal) -> None:
    table = CLASSIC[name]
    truth = DHTable(table.rows, table.joint_types, pose(0.1, -0.2, 0.3, (0.05, -0.02, 0.1)))
    home = np.array([0.3 if t == "R" else 0.05 for t in truth.joint_types])
    conv = resolve_conventions(has_nominal=with_nominal)
    ident = identify_axes(
        exact_axes(truth, home), conv, home=home, nominal=truth if with_nominal else None
    )
    q = random_q(truth.joint_types, np.random.default_rng(4))
    assert_forms_track(ident, dh_truth_point(truth, np.array([0.05, 0.02, 0.01])), home, q)


def test_ur3_parallel_pairs_are_written_as_hayati_rows() -> None:
    ident = identify_axes(exact_axes(UR3, np.zeros(6)), resolve_conventions())
    chain = kinematic_forms(ident).hayati
    assert chain.hayati_rows == (2, 3)
    # Parallel axes 2-3 and 3-4: no d, no tilt, a = the link lengths.
    for i, length in ((2, 0.24365), (3, 0.21325)):
        row = chain.rows[i - 1]
        assert isinstance(row, HayatiRow)
        assert abs(abs(row.a) - length) < EXACT and abs(row.beta) < EXACT


def test_hayati_row_stays_small_where_standard_d_runs_away() -> None:
    """Two axes 0.24 m apart, tilted 0.01 deg: the standard common normal is ~1.4 km
    away; Hayati's row keeps a = 0.24 m and a beta of 0.01 deg."""
    tilt = math.radians(0.01)
    prev = np.eye(4)
    direction = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    row, frame = hayati_row_between(
        prev, np.array([0.24, 0.0, 0.0]), direction, np.array([1, 0, 0])
    )
    assert abs(row.a - 0.24) < 1e-12 and abs(row.theta) < EXACT
    assert abs(abs(row.beta) - tilt) < 1e-12 and abs(row.alpha) < EXACT
    assert np.abs(frame[:3, 2] - direction).max() < EXACT


@pytest.mark.parametrize("name", bundled_robot_names())
def test_bundled_robots_every_form_moves_the_tracked_point_alike(name) -> None:
    robot = load_robot(name)
    truth = robot.dh
    ident = identify_axes(
        exact_axes(truth, robot.home),
        resolve_conventions(has_nominal=True),
        home=robot.home,
        nominal=truth,
    )
    q = random_q(truth.joint_types, np.random.default_rng(5))
    assert_forms_track(ident, dh_truth_point(truth, np.array([0.1, 0.0, 0.02])), robot.home, q)
    # The file's table, read in its own convention, comes back from the standard one.
    back = modified_to_standard(standard_to_modified(truth))
    assert np.abs(table_difference(back, truth)).max() < EXACT


@pytest.mark.shared
@pytest.mark.parametrize("rel", URDFS or ["(none)"])
def test_real_urdfs_every_form_moves_the_tracked_point_alike(rel) -> None:
    if not URDFS:
        pytest.skip(f"needs {SHARED_URDF} (real URDFs, in ../shared/ beside the repo)")
    chain = load_chain(SHARED_URDF / rel)
    home = chain.home()
    local = np.array([0.03, 0.05, 0.02])
    ident = model_identification(chain, resolve_conventions(), home=home, tracked_point=local)
    ph = np.append(local, 1.0)
    q = home + 0.5 * random_q(chain.joint_types, np.random.default_rng(6), 30)
    assert_forms_track(ident, lambda qq: (chain.end_pose(qq) @ ph)[..., :3], home, q)


@pytest.mark.shared
@pytest.mark.parametrize("preset", ["paper", "recommended"])
def test_measured_axes_every_form_is_the_identified_table(faria_data: Path, preset) -> None:
    """On the paper's UR3 recording (noisy axes, the paper's snapped x and identity base
    under its preset) the other forms are written from the table: they are its robot."""
    from dhscope.identify.io.readers import read_recording
    from dhscope.identify.pipeline import identify

    recording = read_recording([str(faria_data / "UR3")])
    home = np.radians([0, 0, -90, 0, 90, 0])
    ident = identify(recording, "R" * 6, resolve_conventions(preset), home=home)  # type: ignore[arg-type]
    assert kinematic_forms(ident).hayati.hayati_rows  # UR3's parallel 2-3-4
    q = random_q("R" * 6, np.random.default_rng(10))
    reference = end_pose(ident.table, q)
    for name, fk in form_poses(ident).items():
        assert np.abs(fk(q) - reference).max() < SAME_FK, name


# --------------------------------------------------------------------------- Franka


def franka_table() -> np.ndarray:
    """Franka's rows as [a_{i-1}, alpha_{i-1}, d_i, theta_i], the flange last."""
    return np.array([[a, alpha, d, 0.0] for a, d, alpha in [*FRANKA_MODIFIED, FRANKA_FLANGE]])


def test_bundled_panda_is_frankas_published_table() -> None:
    robot = load_robot("panda")
    assert robot.dh_convention == "modified"
    assert np.abs(standard_to_modified(robot.dh).with_flange() - franka_table()).max() < EXACT
    # Written back as a robot file, it stays in Franka's convention and numbers.
    text = robot_to_yaml(robot)
    assert "convention: modified" in text
    back = parse_robot(text, "panda-again.yaml")
    assert back.dh_convention == "modified"
    assert np.abs(standard_to_modified(back.dh).with_flange() - franka_table()).max() < EXACT
    assert robot.urdf is not None and robot.urdf.is_file()
    licence = robot.urdf.parent / "LICENSE"
    assert "Apache License" in licence.read_text() and "Franka" in licence.read_text()


@pytest.mark.shared
def test_panda_urdf_modified_table_is_frankas() -> None:
    path = SHARED_URDF / "panda.urdf"
    if not path.is_file():
        pytest.skip(f"needs {path}")
    chain = load_chain(path, end_link="panda_link8")  # the flange
    robot = load_robot("panda")
    ident = model_identification(chain, resolve_conventions(has_nominal=True), nominal=robot.dh)
    modified = kinematic_forms(ident).modified
    assert np.abs(modified.with_flange() - franka_table()).max() < 1e-9
    comp = modified_comparison(ident)
    assert comp is not None and np.abs(comp.difference).max() < 1e-9 and comp.fk_max < 1e-9


# --------------------------------------------------------------------------- conversions


@pytest.mark.parametrize(
    "flange",
    [(0, 0, 0, 0), (0.1, 0.4, 0, 0), (0.1, 0, 0.2, 0), (0, 0, 0.2, 0.7)],
    ids=["none", "a-alpha", "a-d", "d-theta"],
)
def test_modified_tables_with_any_foldable_flange_convert_exactly(flange) -> None:
    rng = np.random.default_rng(8)
    for types in ("RRRRRR", "RPRPR", "PR"):
        n = len(types)
        rows = np.column_stack(
            [
                rng.uniform(-0.4, 0.4, n),
                rng.uniform(-3, 3, n),
                rng.uniform(-0.4, 0.4, n),
                rng.uniform(-3, 3, n),
            ]
        )
        table = ModifiedTable.from_array(
            np.vstack([rows, flange]), types, pose(0.3, 0.2, -0.1, (0.2, 0.1, 0.0))
        )
        std = modified_to_standard(table)
        q = random_q(types, rng, 20)
        assert np.abs(end_pose(std, q) - modified_end_pose(table, q)).max() < EXACT
        again = standard_to_modified(std)
        assert np.abs(modified_end_pose(again, q) - modified_end_pose(table, q)).max() < EXACT


def test_unfoldable_flange_is_refused_with_a_line() -> None:
    text = """
joint_types: RR
convention: modified
dh:
  - [0, 0, 0.1, 0]
  - [0.2, 0.5, 0, 0]
  - [0.1, 0.3, 0.05, 0.2]
"""
    with pytest.raises(InputError, match=r"flange row .* no standard DH form"):
        parse_robot(text, "arm.yaml")
    with pytest.raises(InputError, match=r"convention must be one of standard, modified"):
        parse_robot("joint_types: R\nconvention: craig\ndh: [[0, 0, 0, 0]]\n", "arm.yaml")
    with pytest.raises(InputError, match=r"dh has 3 rows for 1 joint types \(or one more"):
        rows = "[[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]"
        parse_robot(f"joint_types: R\nconvention: modified\ndh: {rows}\n", "arm.yaml")
    with pytest.raises(InputError, match=r"dh has 2 rows for 1 joint types$"):
        parse_robot("joint_types: R\ndh: [[0, 0, 0, 0], [0, 0, 0, 0]]\n", "arm.yaml")


# --------------------------------------------------------------------------- round trip


def ur3_identification(nominal: DHTable | None = None) -> Identification:
    truth = DHTable(UR3.rows, UR3.joint_types, pose(0.1, -0.2, 0.3, (0.05, -0.02, 0.1)))
    home = np.radians([0, 0, -90, 0, 90, 0])
    return identify_axes(
        exact_axes(truth, home),
        resolve_conventions(has_nominal=nominal is not None),
        home=home,
        nominal=nominal,
    )


def test_identify_modified_export_reload_as_nominal_compare_is_the_identity() -> None:
    first = ur3_identification()
    exported = kinematic_forms(first).modified
    robot = parse_robot(table_yaml(exported, name="ur3 again"), "exported.yaml")
    assert robot.dh_convention == "modified"
    back = standard_to_modified(robot.dh)
    assert np.abs(back.with_flange() - exported.with_flange()).max() == 0
    # The reader re-orthonormalises a base (robots.BASE_ROTATION_TOLERANCE): rounding only.
    assert np.abs(back.base - exported.base).max() < EXACT
    second = ur3_identification(nominal=robot.dh)
    comp = modified_comparison(second)
    assert comp is not None
    assert np.abs(comp.difference).max() < EXACT
    assert second.comparison is not None and second.comparison.fk_max < EXACT
    assert np.abs(kinematic_forms(second).modified.with_flange() - back.with_flange()).max() < EXACT


def dhscope(*args: str) -> subprocess.CompletedProcess[str]:
    return run_dhscope(*args, timeout=120)


@pytest.mark.shared
def test_cli_modified_round_trip_and_sections(tmp_path: Path) -> None:
    urdf = SHARED_URDF / "ur3" / "urdf" / "ur3_robot.urdf"
    if not urdf.is_file():
        pytest.skip(f"needs {urdf}")
    import json

    out = dhscope("identify", str(urdf), "--dh", "modified", "--format", "json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["dh_convention"] == "modified" and "flange" in doc
    assert doc["hayati"]["pairs"] == [2, 3] and len(doc["poe"]["screws"]) == 6
    rows = [[r[k] for k in ("a", "alpha", "d", "theta")] for r in doc["dh"]]
    flange = [doc["flange"][k] for k in ("a", "alpha", "d", "theta")]
    table = ModifiedTable.from_array(np.array([*rows, flange]), doc["joint_types"], doc["base"])
    nominal = tmp_path / "ur3-modified.yaml"
    nominal.write_text(table_yaml(table))
    out = dhscope("identify", str(urdf), "--nominal", str(nominal), "--format", "json")
    assert out.returncode == 0, out.stderr
    doc2 = json.loads(out.stdout)
    assert doc2["dh_convention"] == "modified"  # the nominal's convention by default
    assert max(abs(v) for row in doc2["nominal"]["difference"] for v in row.values()) < EXACT
    assert doc2["nominal"]["fk_max"] < EXACT
    text = dhscope("identify", str(urdf), "--also", "modified,poe,hayati").stdout
    for heading in ("Standard DH", "Modified DH, Craig", "Hayati rows", "Product of exponentials"):
        assert heading in text
    bad = dhscope("identify", str(urdf), "--also", "modified,nope")
    assert bad.returncode == 2 and "unknown section 'nope'" in bad.stderr
    assert "Traceback" not in bad.stderr


# --------------------------------------------------------------------------- exports


def test_modified_exports_parse_back() -> None:
    table = kinematic_forms(ur3_identification()).modified
    values = table.with_flange()
    human = values * np.array([1e3, 180 / math.pi, 1e3, 180 / math.pi])
    csv_lines = table_csv(table).splitlines()
    assert tuple(csv_lines[0].split(",")) == MODIFIED_CSV_COLUMNS
    assert [line.split(",")[0] for line in csv_lines[1:]] == [*map(str, range(1, 7)), "F"]
    got = np.array([[float(v) for v in line.split(",")[2:]] for line in csv_lines[1:]])
    assert np.abs(got - human).max() < 1e-9
    md = table_markdown(table).splitlines()
    assert "a_{i-1} (mm)" in md[0] and md[-1].startswith("| F |")
    latex = table_latex(table)
    assert "$a_{i-1}$" in latex and "Modified (Craig) DH" in latex
    assert latex.count("\\\\") == 8  # header + 6 joints + flange


def _fkine(snippet: str) -> object:
    namespace: dict[str, object] = {}
    exec(snippet, namespace)
    return namespace["robot"]


@pytest.mark.parametrize("name", ["ur3", "stanford", "scara"])
def test_rtb_code_in_both_conventions_runs_on_the_real_toolbox(name: str) -> None:
    pytest.importorskip("roboticstoolbox", reason="roboticstoolbox-python is in the test extra")
    table = {"ur3": UR3, "stanford": STANFORD, "scara": SCARA}[name]
    truth = DHTable(table.rows, table.joint_types, pose(0.2, -0.1, 0.4, (0.1, 0.2, -0.1)))
    home = np.array([0.3 if t == "R" else 0.05 for t in truth.joint_types])
    ident = identify_axes(exact_axes(truth, home), resolve_conventions(), home=home)
    forms = kinematic_forms(ident)
    standard, modified = _fkine(rtb_snippet(forms.standard)), _fkine(rtb_snippet(forms.modified))
    assert modified.mdh and not standard.mdh  # type: ignore[attr-defined]
    for q in random_q(truth.joint_types, np.random.default_rng(9), 15):
        expected = end_pose(forms.standard, q)
        assert np.abs(np.asarray(standard.fkine(q).A) - expected).max() < SAME_FK  # type: ignore[attr-defined]
        assert np.abs(np.asarray(modified.fkine(q).A) - expected).max() < SAME_FK  # type: ignore[attr-defined]


# --------------------------------------------------------------------------- viewer


def test_viewer_tables_switch_writes_the_modified_table_and_frames() -> None:
    from dhscope.app.viewer.tables import dh_markdown, modified_frames, nominal_difference_markdown

    truth = DHTable(UR3.rows, UR3.joint_types, pose(0.1, -0.2, 0.3, (0.05, -0.02, 0.1)))
    ident = ur3_identification(nominal=truth)
    standard = dh_markdown(ident, "standard", highlight=2, warnings_by_row={2: "parallel"})
    modified = dh_markdown(ident, "modified", highlight=2, warnings_by_row={2: "parallel"})
    assert "frame i on axis i+1" in standard and "| a (mm) |" in standard
    assert "frame i on axis i" in modified and "a_{i-1} (mm)" in modified
    rows = [line for line in modified.splitlines() if line.startswith("| ")][2:]
    assert [r.split("|")[1].strip().strip("*") for r in rows] == [*map(str, range(1, 7)), "F"]
    assert "**2**" in modified and "row 2: parallel" in modified
    assert "Δa (mm)" in nominal_difference_markdown(ident, "modified")
    # The modified frames: frame i on axis i (the identified axes), the last = standard n.
    frames = modified_frames(ident)
    for i, axis in enumerate(ident.axes, start=1):
        assert np.abs(np.cross(frames[i][:3, 2], axis.direction)).max() < EXACT
        off = frames[i][:3, 3] - axis.point
        assert np.linalg.norm(np.cross(off, axis.direction)) < 1e-9
    assert np.abs(frames[-1] - ident.frames[-1].pose).max() < 1e-9

"""Tests of identify.robots and the bundled robots in assets/robots/.

Truth is independent of the robot files: the nominal tables and initial positions
as printed in ../shared/data/faria2019/README.md and the paper's Table I (typed in
below from the paper), the paper's own recordings (the protocol must reproduce
their start and end points), and yourdfpy's forward kinematics of each bundled URDF.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import end_pose
from dhscope.identify.forms.modified import ModifiedTable, modified_end_pose
from dhscope.identify.io.robots import (
    MAX_ROBOT_BYTES,
    bundled_robot_names,
    load_robot,
    parse_robot,
    robot_to_yaml,
)
from dhscope.identify.io.urdf import load_chain
from tests.hang_guard import no_hang

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
DATA = SHARED / "data" / "faria2019"

S = math.sin(math.radians(30)) / math.sin(math.radians(60))
"""MICO's s, as the README writes it."""

# The README's nominal tables: (a m, alpha deg, d m, theta deg).
NOMINAL = {
    "irb140": [
        (0.070, 90, 0.352, 0),
        (0.360, 0, 0, 90),
        (0, 90, 0, 0),
        (0, -90, 0.380, 0),
        (0, 90, 0, 0),
        (0, 0, 0.065, 0),
    ],
    "ur3": [
        (0, -90, 0.1519, 0),
        (0.24365, 0, 0, 0),
        (0.21325, 0, 0, 0),
        (0, -90, 0.11235, 0),
        (0, 90, 0.08535, 0),
        (0, 0, 0.0819, 0),
    ],
    "mico": [
        (0, -90, 0.2755, 0),
        (0.2900, 180, 0, -90),
        (0, 90, -0.007, -90),
        (0, -60, -(0.1233 + 0.0741 * S), 0),
        (0, -60, -S * (0.0741 + 0.0741), 0),
        (0, 0, -(0 + 0.0741 * S), 0),
    ],
    "cobra650": [(0.400, 0, 0.205, 0), (0.250, 0, 0, 0), (0, 0, 0, 0), (0, 0, 0, 0)],
    "iiwa7": [
        (0, -90, 0.340, 0),
        (0, 90, 0, 0),
        (0, 90, 0.400, 0),
        (0, -90, 0, 0),
        (0, -90, 0.400, 0),
        (0, 90, 0, 0),
        (0, 0, 0.126, 0),
    ],
    "sawyer": [
        (0.081, -90, 0.317, 0),
        (0, 90, 0.1925, 90),
        (0, -90, 0.400, 0),
        (0, 90, -0.1685, 0),
        (0, -90, 0.400, 0),
        (0, 90, 0.1363, 0),
        (0, 0, 0.13375, 0),
    ],
}
JOINT_TYPES = {
    "irb140": "RRRRRR",
    "ur3": "RRRRRR",
    "mico": "RRRRRR",
    "cobra650": "RRPR",
    "iiwa7": "R" * 7,
    "sawyer": "R" * 7,
}
# Initial positions (README; deg, mm for COBRA's J3) and Table I start/end (deg; mm for COBRA's J3).
HOME = {
    "irb140": [0, 0, 0, 0, 0, 0],
    "ur3": [0, 0, -90, 0, 90, 0],
    "mico": [0, 90, 90, 0, 0, 0],
    "cobra650": [0, 0, 0, 0],
    "iiwa7": [90, -90, 0, -90, 0, 90, 0],
    "sawyer": [90, -90, 0, -90, 0, 90, 0],
}
TABLE_I = {
    "irb140": ([-90, -60, -30, -90, -90, -90], [90, 60, 90, 90, 90, 90]),
    "ur3": ([-90, -115, -145, -90, -90, -90], [90, 0, 0, 90, 90, 90]),
    # MICO's row is the simulator's readings: the nominal's joint values + 180 deg.
    "mico": ([90, 180, 90, 90, 90, 90], [270, 270, 270, 270, 270, 270]),
    "cobra650": ([-115, -135, -200, -160], [115, 135, 0, 160]),
    "iiwa7": ([-35, -105, -70, -110, -70, -35, -70], [105, 35, 70, 30, 70, 105, 70]),
    "sawyer": ([-35, -105, -70, -110, -70, -35, -70], [105, 35, 70, 30, 70, 105, 70]),
}
READING_OFFSET_DEG = {"mico": 180.0}
DATA_FOLDER = {
    "irb140": "ABB",
    "ur3": "UR3",
    "mico": "MICO",
    "cobra650": "COBRA",
    "iiwa7": "KUKA",
    "sawyer": "SAWYER1",
}

EXACT = 1e-12
"""Numbers typed in the files against the same numbers typed here (m, rad)."""

PROTOCOL_ENDS = 0.013
"""The protocol's start and end poses against the first and last recorded points (m):
the dynamic simulator settles within ~1 deg of the command (ABB j2: 10.6 mm at 0.7 m);
a wrong sign or offset is off by 0.1-1 m."""

MICO_J3_START_DEG = -44.0
"""MICO joint 3's recording starts here, not at Table I's -90 (reading 90): see mico.yaml."""

URDF_FK = 1e-9
"""A bundled URDF's forward kinematics against its nominal DH's (m, rotation entries)."""


def si(values: list[float], types: str, offset_deg: float = 0.0) -> np.ndarray:
    return np.array(
        [
            v / 1000 if t == "P" else math.radians(v - offset_deg)
            for v, t in zip(values, types, strict=True)
        ]
    )


def test_bundled_names_and_aliases() -> None:
    # The paper's six, and Franka's Panda (in modified DH: tests/test_forms.py).
    assert bundled_robot_names() == sorted([*NOMINAL, "panda"])
    for alias, name in {
        "ABB": "irb140",
        "kuka": "iiwa7",
        "COBRA": "cobra650",
        "sawyer1": "sawyer",
        "UR3": "ur3",
    }.items():
        assert load_robot(alias).name == name
    with pytest.raises(InputError, match=r"unknown robot 'nao'.*ur3"):
        load_robot("nao")


@pytest.mark.parametrize("name", sorted(NOMINAL))
def test_bundled_robot_matches_the_paper(name: str) -> None:
    robot = load_robot(name)
    types = JOINT_TYPES[name]
    nominal = np.array(
        [(a, math.radians(al), d, math.radians(th)) for a, al, d, th in NOMINAL[name]]
    )
    assert robot.joint_types == types
    assert np.abs(robot.dh.as_array() - nominal).max() < EXACT
    assert np.abs(robot.dh.base - np.eye(4)).max() == 0
    offset = READING_OFFSET_DEG.get(name, 0.0)
    start, end = TABLE_I[name]
    assert np.abs(robot.home - si(HOME[name], types)).max() < EXACT
    assert np.abs(robot.start - si(start, types, offset)).max() < EXACT
    assert np.abs(robot.end - si(end, types, offset)).max() < EXACT
    assert robot.description and robot.sources and robot.urdf is not None and robot.urdf.is_file()
    limits = robot.limits
    assert np.all(limits[:, 0] < limits[:, 1])
    assert np.all((limits[:, 0] <= robot.home) & (robot.home <= limits[:, 1]))
    if robot.tracked_point is not None:
        assert robot.tracked_point.shape == (3,)


def test_cobra_tracked_offset_is_the_readmes() -> None:
    robot = load_robot("cobra650")
    assert list(robot.tracked_offsets) == [3]
    assert np.abs(robot.tracked_offsets[3] - [0.1, 0, 0]).max() < EXACT


@pytest.mark.shared
@pytest.mark.parametrize("name", sorted(NOMINAL))
def test_protocol_reproduces_the_papers_recordings(name: str, faria_data: Path) -> None:
    """The nominal, home, start and end put the tracked point where the paper recorded it."""
    from dhscope.identify.io.readers import read_recording

    robot = load_robot(name)
    recording = read_recording([faria_data / DATA_FOLDER[name]], units="m")
    pts = [j.points for j in recording.joints]
    # The point at home: every sweep passes through it. Take the recorded sample
    # nearest to all the other recordings (the densest sweep gives it best).
    thin = [p[:: max(1, len(p) // 1000)] for p in pts]
    best = (math.inf, None)
    for k, candidates in enumerate(thin):
        cost = sum(
            np.min(np.linalg.norm(candidates[:, None] - other[None], axis=2), axis=1)
            for m, other in enumerate(thin)
            if m != k
        )
        if cost.min() < best[0]:
            best = (cost.min(), candidates[np.argmin(cost)])
    at_home = best[1]
    local = np.linalg.inv(end_pose(robot.dh, robot.home)) @ np.append(at_home, 1.0)
    for i in range(robot.n):
        q = np.tile(robot.home, (2, 1))
        q[:, i] = robot.start[i], robot.end[i]
        if name == "mico" and i == 2:
            q[0, i] = math.radians(MICO_J3_START_DEG)
        first, last = (end_pose(robot.dh, q) @ local)[:, :3]
        assert np.linalg.norm(first - pts[i][0]) < PROTOCOL_ENDS, f"joint {i + 1} start"
        assert np.linalg.norm(last - pts[i][-1]) < PROTOCOL_ENDS, f"joint {i + 1} end"
    if robot.tracked_point is not None:
        assert np.linalg.norm(robot.tracked_point - local[:3]) < 2e-3


@pytest.mark.parametrize("name", sorted(NOMINAL))
def test_bundled_urdf_follows_the_nominal(name: str) -> None:
    """yourdfpy's FK of the robot's URDF = the nominal DH's, up to a constant end offset,
    at random joint values inside the limits (same joint values, same base)."""
    robot = load_robot(name)
    chain = load_chain(robot.urdf)
    assert chain.joint_names == robot.joint_names and chain.joint_types == robot.joint_types
    model = chain.model.urdf

    def urdf_pose(q: np.ndarray) -> np.ndarray:
        model.update_cfg(dict(zip(chain.joint_names, q, strict=True)))
        return model.get_transform(chain.end_link, chain.base_link)

    offset = np.linalg.inv(urdf_pose(robot.home)) @ end_pose(robot.dh, robot.home)
    lim = robot.limits
    for q in np.random.default_rng(0).uniform(lim[:, 0], lim[:, 1], size=(30, robot.n)):
        assert np.abs(urdf_pose(q) @ offset - end_pose(robot.dh, q)).max() < URDF_FK


def test_generated_urdfs_are_up_to_date() -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "generate_urdfs", REPO / "assets/robots/generate_urdfs.py"
    )
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    generated = module.generated_urdfs()
    assert len(generated) == 5
    for path, text in generated.items():
        assert path.read_text() == text, f"{path.name}: run assets/robots/generate_urdfs.py"


def test_ur3_licence_is_shipped() -> None:
    licence = (REPO / "assets/robots/urdf/ur3/LICENSE").read_text()
    assert "BSD" in licence and "Redistribution and use in source and binary forms" in licence
    assert "ROS-Industrial" in licence and "Universal Robots" in licence


# --------------------------------------------------------------------------- robot files


MINIMAL = (
    b"joint_types: RRPR\ndh:\n  - [0.4, 0, 0.2, 0]\n  - [0.25, 0, 0, 0]\n"
    b"  - [0, 0, 0, 0]\n  - [0, 0, 0, 0]\n"
)


def test_minimal_nominal_file_and_defaults(tmp_path: Path) -> None:
    path = tmp_path / "scara.yaml"
    path.write_bytes(MINIMAL)
    robot = load_robot(str(path))
    assert robot.name == "scara" and robot.joint_types == "RRPR"
    assert robot.joint_names == ("j1", "j2", "j3", "j4")
    assert robot.dh.rows[0].a == 0.4 and robot.dh.rows[0].d == 0.2
    assert robot.limits[0].tolist() == [-math.pi, math.pi]
    # Default sweep: the middle third of the range around home.
    assert robot.start[0] == pytest.approx(-math.pi / 3) and robot.end[0] == pytest.approx(
        math.pi / 3
    )


def test_exponents_without_a_dot_are_numbers() -> None:
    """YAML 1.1 reads ``1e-3`` as text; robot files take it as the number people mean."""
    robot = parse_robot(b"joint_types: R\ndh: [[1e-3, 0, 2E+1, 0]]\n", "e.yaml")
    assert robot.dh.rows[0].a == 1e-3 and robot.dh.rows[0].d == 20.0


def test_units_mm_deg_equal_m_rad() -> None:
    in_mm = parse_robot(
        b"units: {length: mm, angle: deg}\njoint_types: RP\n"
        b"dh: [[100, 90, 50, 30], [0, 0, 20, 0]]\n"
        b"base: [[1, 0, 0, 10], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n"
        b"joints: [{lower: -90, upper: 90, home: 10}, {lower: 0, upper: 200, home: 50}]\n"
        b"tracked_point: [100, 0, 0]\ntracked_offsets: {2: [5, 0, 0]}\n",
        "mm.yaml",
    )
    in_m = parse_robot(
        f"joint_types: RP\ndh: [[0.1, {math.pi / 2!r}, 0.05, {math.pi / 6!r}], [0, 0, 0.02, 0]]\n"
        "base: [[1, 0, 0, 0.01], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n"
        f"joints: [{{lower: {-math.pi / 2!r}, upper: {math.pi / 2!r}, home: {math.radians(10)!r}}},"
        " {lower: 0, upper: 0.2, home: 0.05}]\n"
        "tracked_point: [0.1, 0, 0]\ntracked_offsets: {2: [0.005, 0, 0]}\n",
        "m.yaml",
    )
    assert np.abs(in_mm.dh.as_array() - in_m.dh.as_array()).max() < EXACT
    assert np.abs(in_mm.dh.base - in_m.dh.base).max() < EXACT
    assert np.abs(in_mm.limits - in_m.limits).max() < EXACT
    assert np.abs(in_mm.home - in_m.home).max() < EXACT
    assert np.abs(in_mm.tracked_point - in_m.tracked_point).max() < EXACT
    assert np.abs(in_mm.tracked_offsets[2] - in_m.tracked_offsets[2]).max() < EXACT


@pytest.mark.parametrize("name", sorted(NOMINAL))
def test_robot_to_yaml_round_trips(name: str) -> None:
    robot = load_robot(name)
    back = parse_robot(robot_to_yaml(robot), "back.yaml")
    assert np.abs(back.dh.as_array() - robot.dh.as_array()).max() < EXACT
    assert back.joint_names == robot.joint_names and back.joint_types == robot.joint_types
    for field in ("limits", "home", "start", "end"):
        assert np.abs(getattr(back, field) - getattr(robot, field)).max() < EXACT
    assert back.sources == robot.sources


BAD = {
    "not a mapping": (b"- 1\n- 2\n", "must be a mapping"),
    "empty": (b"", "must be a mapping"),
    "not yaml": (b"dh: [1, 2\n", "not valid YAML"),
    "missing dh": (b"joint_types: RR\n", "missing dh"),
    "row length": (b"joint_types: RR\ndh: [[0, 0, 0, 0], [0, 0, 0]]\n", "dh row 2 must be"),
    "row count": (b"joint_types: RRR\ndh: [[0, 0, 0, 0], [0, 0, 0, 0]]\n", "2 rows for 3"),
    "nan": (b"joint_types: R\ndh: [[.nan, 0, 0, 0]]\n", "finite"),
    "inf": (b"joint_types: R\ndh: [[0, 0, .inf, 0]]\n", "finite"),
    "huge": (b"joint_types: R\ndh: [[1e300, 0, 0, 0]]\n", "out of range"),
    "text number": (b"joint_types: R\ndh: [[zero, 0, 0, 0]]\n", "must be a number"),
    "bool number": (b"joint_types: R\ndh: [[true, 0, 0, 0]]\n", "must be a number"),
    "joint type": (
        b"joint_types: RXR\ndh: [[0,0,0,0],[0,0,0,0],[0,0,0,0]]\n",
        "unknown joint type 'X'",
    ),
    "unknown key": (b"joint_types: R\ndh: [[0, 0, 0, 0]]\nnominal: 3\n", "unknown key 'nominal'"),
    "units": (b"units: {length: inch}\njoint_types: R\ndh: [[0, 0, 0, 0]]\n", "units.length"),
    "base": (
        b"joint_types: R\ndh: [[0, 0, 0, 0]]\n"
        b"base: [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
        "rigid",
    ),
    "limits": (
        b"joint_types: R\ndh: [[0, 0, 0, 0]]\njoints: [{lower: 1, upper: -1}]\n",
        "lower limit",
    ),
    "offset joint": (
        b"joint_types: R\ndh: [[0, 0, 0, 0]]\ntracked_offsets: {2: [0, 0, 0]}\n",
        "joint number",
    ),
    "urdf escape": (
        b"joint_types: R\ndh: [[0, 0, 0, 0]]\nurdf: ../../etc/passwd\n",
        "inside the robot",
    ),
    "urdf absolute": (
        b"joint_types: R\ndh: [[0, 0, 0, 0]]\nurdf: /etc/passwd\n",
        "inside the robot",
    ),
    "binary": (b"\xff\xfe\x00garbage", "UTF-8"),
    # Python's int() raises ValueError beyond 4300 digits (was a traceback).
    "huge int": (b"joint_types: R\ndh: [[0, 0, " + b"9" * 5000 + b", 0]]\n", "5000 digits"),
    "convention": (
        b"joint_types: R\ndh: [[0, 0, 0, 0]]\nconvention: craig\n",
        "convention must be one of standard, modified, not 'craig'",
    ),
    "joint key": (
        b"joint_types: R\ndh: [[0, 0, 0, 0]]\njoints: [{nmae: j1}]\n",
        "joint 1: unknown key 'nmae'",
    ),
    "urdf empty": (b"joint_types: R\ndh: [[0, 0, 0, 0]]\nurdf: '  '\n", "urdf must be a relative"),
    "row value": (b"joint_types: RR\ndh: [[0, 0, 0, 0], [0, 0, 0, '1']]\n", "dh row 2: theta"),
    # Billion laughs: aliases are shared by safe_load, and the row checks stop at the first list.
    "alias bomb": (
        b"a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
        b"c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
        b"joint_types: R\ndh: [*d]\n",
        "unknown key 'a'",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_malformed_robot_files_are_one_line_errors(case: str, tmp_path: Path) -> None:
    data, message = BAD[case]
    path = tmp_path / "bad.yaml"
    path.write_bytes(data)
    with pytest.raises(InputError) as info, no_hang(f"loading the {case} robot file"):
        load_robot(path)
    text = str(info.value)
    assert message in text and "\n" not in text and str(path) in text


def test_dh_convention_is_carried() -> None:
    """``convention: modified`` is read and kept; standard is the default."""
    text = b"joint_types: RR\ndh: [[0.1, 90, 0, 0], [0.2, 0, 0, 0]]\nunits: {angle: deg}\n"
    assert parse_robot(text, "std.yaml").dh_convention == "standard"
    modified = parse_robot(text + b"convention: modified\n", "mod.yaml")
    assert modified.dh_convention == "modified"
    # dh is the standard table of the same chain (row 1's a_0, alpha_0 went into the base).
    written = ModifiedTable.from_array([[0.1, math.pi / 2, 0, 0], [0.2, 0, 0, 0]], "RR")
    q = np.random.default_rng(0).uniform(-3, 3, (10, 2))
    assert np.abs(end_pose(modified.dh, q) - modified_end_pose(written, q)).max() < EXACT
    back = parse_robot(robot_to_yaml(modified), "back.yaml")
    assert back.dh_convention == "modified"
    assert np.abs(end_pose(back.dh, q) - modified_end_pose(written, q)).max() < EXACT
    assert load_robot("ur3").dh_convention == "standard"


def test_error_lines_point_at_the_field(tmp_path: Path) -> None:
    path = tmp_path / "lines.yaml"
    path.write_bytes(b"joint_types: R\ndh: [[0, 0, 0, 0]]\njoints:\n  - name: a\n    home: x\n")
    with pytest.raises(InputError, match=r"line 5: joint 1: home must be a number"):
        load_robot(path)


def test_huge_robot_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "huge.yaml"
    path.write_bytes(b"#" * (MAX_ROBOT_BYTES + 1))
    with pytest.raises(InputError, match="over the limit"):
        load_robot(path)


def test_line_numbers_in_errors(tmp_path: Path) -> None:
    path = tmp_path / "lines.yaml"
    path.write_bytes(b"joint_types: RR\ndh:\n  - [0, 0, 0, 0]\n  - [0, 0, .nan, 0]\n")
    with pytest.raises(InputError, match="line 4"):
        load_robot(path)


def test_dh_table_values_are_si() -> None:
    robot = load_robot("cobra650")
    assert isinstance(robot.dh, DHTable)
    j3 = robot.joints[2]
    assert (j3.type, j3.lower, j3.upper, j3.start, j3.end) == ("P", -0.21, 0.0, -0.2, 0.0)

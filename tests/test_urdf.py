"""Tests of identify.urdf: safe loading, chain selection, exact axes, the model's DH table.

Truth is independent of the module: yourdfpy's own forward kinematics (its scene
graph) for poses and axes, the makers' joint names for chain selection, and the UR3
and LBR iiwa datasheet DH tables (as printed in the paper's data set README) for the
model DH.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from dhscope.identify.errors import InputError, UrdfError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import end_pose
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.io import urdf as urdf_module
from dhscope.identify.io.urdf import load_chain, load_urdf, model_identification, serial_chain
from tests.hang_guard import no_hang

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
URDF_DIR = SHARED / "urdf"
SHARED_URDFS = (
    sorted(str(p.relative_to(URDF_DIR)) for p in URDF_DIR.rglob("*.urdf"))
    if URDF_DIR.is_dir()
    else []
)

EXACT = 1e-9
"""Chain poses against yourdfpy's (m and rotation entries): both compose the same
4x4 matrices in double precision; 1e-9 leaves room for summation order only."""

DH_EXACT = 1e-9
"""Model DH against a datasheet table (m, rad): exact axes give the table to rounding."""

# Datasheet tables as printed in ../shared/data/faria2019/README.md:
# rows (a m, alpha deg, d m, theta deg).
UR3_DATASHEET = [
    (0, -90, 0.1519, 0),
    (0.24365, 0, 0, 0),
    (0.21325, 0, 0, 0),
    (0, -90, 0.11235, 0),
    (0, 90, 0.08535, 0),
    (0, 0, 0.0819, 0),
]
IIWA_DATASHEET = [
    (0, -90, 0.340, 0),
    (0, 90, 0, 0),
    (0, 90, 0.400, 0),
    (0, -90, 0, 0),
    (0, -90, 0.400, 0),
    (0, 90, 0, 0),
    (0, 0, 0.126, 0),
]

# The arm joints of each robot, as their makers name them (the chain the default must find).
ARM_JOINTS = {
    "ur3/urdf/ur3_robot.urdf": [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ],
    "iiwa7.urdf": [f"iiwa_joint_{i}" for i in range(1, 8)],
    "sawyer.urdf": [f"right_j{i}" for i in range(7)],
    "jaco_j2n6s300.urdf": [f"j2n6s300_joint_{i}" for i in range(1, 7)],
    "panda.urdf": [f"panda_joint{i}" for i in range(1, 8)],
}


def table_from_degrees(rows: list[tuple[float, float, float, float]]) -> DHTable:
    arr = np.array([(a, math.radians(al), d, math.radians(th)) for a, al, d, th in rows])
    return DHTable.from_array(arr, "R" * len(rows))


def shared_path(rel: str) -> Path:
    if not URDF_DIR.is_dir():
        pytest.skip(f"needs {URDF_DIR} (real URDFs, in ../shared/ beside the repo)")
    return URDF_DIR / rel


def yourdfpy_pose(chain, q: np.ndarray, link: str | None = None) -> np.ndarray:
    """The URDF's own forward kinematics: ``link`` (default the end link) in the base link."""
    model = chain.model.urdf
    model.update_cfg(dict(zip(chain.joint_names, q, strict=True)))
    return model.get_transform(link or chain.end_link, chain.base_link)


def random_configurations(chain, count: int, seed: int = 0) -> np.ndarray:
    lim = chain.limits
    return np.random.default_rng(seed).uniform(lim[:, 0], lim[:, 1], size=(count, chain.n))


# --------------------------------------------------------------------------- real URDFs


@pytest.mark.shared
@pytest.mark.parametrize("rel", sorted(ARM_JOINTS))
def test_default_chain_is_the_arm(rel: str) -> None:
    chain = load_chain(shared_path(rel))
    assert list(chain.joint_names) == ARM_JOINTS[rel]
    assert chain.joint_types == "R" * len(ARM_JOINTS[rel])


@pytest.mark.shared
@pytest.mark.parametrize("rel", SHARED_URDFS or ["(none)"])
def test_chain_kinematics_follow_yourdfpy(rel: str) -> None:
    chain = load_chain(shared_path(rel))
    qs = random_configurations(chain, 25)
    batch = chain.end_pose(qs)
    frames = chain.joint_frames(qs)
    for k, q in enumerate(qs):
        assert np.abs(batch[k] - yourdfpy_pose(chain, q)).max() < EXACT
        axes = chain.joint_axes(q)
        for i, joint in enumerate(chain.joints[:-1]):
            child = yourdfpy_pose(chain, q, joint.child)
            # The axis passes through the child link's origin, along the child's axis.
            direction = child[:3, :3] @ joint.axis
            assert np.abs(axes[i].direction - direction).max() < EXACT
            offset = child[:3, 3] - axes[i].point
            assert np.linalg.norm(np.cross(offset, direction)) < EXACT
            assert np.abs(frames[k, i] - child).max() < EXACT or joint.type == "R"


@pytest.mark.shared
def test_ur3_model_dh_is_the_datasheet() -> None:
    nominal = table_from_degrees(UR3_DATASHEET)
    chain = load_chain(shared_path("ur3/urdf/ur3_robot.urdf"))
    ident = model_identification(chain, resolve_conventions(has_nominal=True), nominal=nominal)
    assert np.abs(ident.table.as_array() - nominal.as_array()).max() < DH_EXACT
    assert np.abs(ident.table.base - np.eye(4)).max() < DH_EXACT
    assert ident.comparison is not None and ident.comparison.fk_max < DH_EXACT


@pytest.mark.shared
def test_iiwa_model_dh_is_the_datasheet_without_a_nominal() -> None:
    chain = load_chain(shared_path("iiwa7.urdf"))
    ident = model_identification(chain, resolve_conventions())
    assert (
        np.abs(ident.table.as_array() - table_from_degrees(IIWA_DATASHEET).as_array()).max()
        < DH_EXACT
    )


@pytest.mark.shared
@pytest.mark.parametrize("rel", SHARED_URDFS or ["(none)"])
@pytest.mark.parametrize("rules", ["recommended", "paper-signs"])
def test_model_dh_reproduces_the_urdf(rel: str, rules: str) -> None:
    """At any home, with other sign and parallel rules: the table's FK is the URDF's
    up to a constant end offset. (The paper preset itself snaps near-aligned x axes
    and assumes axis 1 is base z, so it is exact only where nothing needs snapping.)"""
    chain = load_chain(shared_path(rel))
    home = random_configurations(chain, 1, seed=3)[0]
    overrides = {"sign_rule": "paper", "parallel_origin": "paper"} if rules == "paper-signs" else {}
    point = np.array([0.03, -0.02, 0.05])
    conv = resolve_conventions("recommended", **overrides)
    ident = model_identification(chain, conv, home=home, tracked_point=point)
    offset = np.linalg.inv(yourdfpy_pose(chain, home)) @ end_pose(ident.table, home)
    # Frame n sits at the foot of the tracked point on the last axis.
    foot = end_pose(ident.table, home)[:3, 3]
    last = chain.joint_axes(home)[-1]
    world = (yourdfpy_pose(chain, home) @ np.append(point, 1.0))[:3]
    assert np.linalg.norm(np.cross(world - foot, last.direction)) == pytest.approx(
        np.linalg.norm(np.cross(world - last.point, last.direction)), abs=EXACT
    )
    assert abs((world - foot) @ last.direction) < EXACT
    for q in random_configurations(chain, 25, seed=4):
        assert np.abs(yourdfpy_pose(chain, q) @ offset - end_pose(ident.table, q)).max() < 1e-8


@pytest.mark.shared
def test_explicit_links_and_mimic_and_prismatic() -> None:
    path = shared_path("panda.urdf")
    flange = load_chain(path, end_link="panda_link8")
    assert flange.n == 7 and flange.end_link == "panda_link8"
    finger = load_chain(path, end_link="panda_leftfinger")
    assert finger.joint_types == "RRRRRRRP"
    for q in random_configurations(finger, 5):
        assert np.abs(finger.end_pose(q) - yourdfpy_pose(finger, q)).max() < EXACT
    with pytest.raises(UrdfError, match="mimics"):
        load_chain(path, end_link="panda_rightfinger")
    with pytest.raises(UrdfError, match="not below"):
        load_chain(path, base_link="panda_link5", end_link="panda_link2")
    with pytest.raises(UrdfError, match="no link 'nowhere'"):
        load_chain(path, end_link="nowhere")
    wrist = load_chain(path, base_link="panda_link4")
    assert wrist.joint_names == ("panda_joint5", "panda_joint6", "panda_joint7")


@pytest.mark.shared
def test_meshes_found_or_left_out_with_one_note() -> None:
    ur3 = load_urdf(shared_path("ur3/urdf/ur3_robot.urdf"), load_meshes=False)
    assert ur3.notes == ()  # package:// names found beside urdf/ by their tail
    panda = load_urdf(shared_path("panda.urdf"), load_meshes=False)
    assert len(panda.notes) == 1 and "not found" in panda.notes[0]
    upload = load_urdf(shared_path("ur3/urdf/ur3_robot.urdf").read_bytes(), name="ur3.urdf")
    assert len(upload.notes) == 1 and "upload" in upload.notes[0]
    same = serial_chain(upload)
    path_chain = load_chain(shared_path("ur3/urdf/ur3_robot.urdf"))
    assert same.joint_names == path_chain.joint_names
    assert np.abs(same.end_pose(np.ones(6)) - path_chain.end_pose(np.ones(6))).max() == 0


# --------------------------------------------------------------------------- trees


def tree_joint(name: str, kind: str, parent: str, child: str, xyz: str, **extra: str) -> str:
    """One URDF joint element (``rpy``, ``axis``, ``limit`` = "lower upper", ``mimic``)."""
    parts = [
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>',
        f'<origin xyz="{xyz}" rpy="{extra.get("rpy", "0 0 0")}"/>',
    ]
    if "axis" in extra:
        parts.append(f'<axis xyz="{extra["axis"]}"/>')
    if "limit" in extra:
        lower, upper = extra["limit"].split()
        parts.append(f'<limit lower="{lower}" upper="{upper}" effort="1" velocity="1"/>')
    if "mimic" in extra:
        parts.append(f'<mimic joint="{extra["mimic"]}"/>')
    return "".join(parts) + "</joint>"


TREE_LINKS = "base wheel_l wheel_r torso head_pan head_tilt a1 a2 a3 a4 hand tcp finger_l finger_r"
TREE = (
    '<?xml version="1.0"?><robot name="mobile">'
    + "".join(f'<link name="{name}"/>' for name in TREE_LINKS.split())
    + tree_joint(
        "wheel_l_joint",
        "continuous",
        "base",
        "wheel_l",
        "0 0.2 0.1",
        rpy="-1.5708 0 0",
        axis="0 0 1",
    )
    + tree_joint(
        "wheel_r_joint",
        "continuous",
        "base",
        "wheel_r",
        "0 -0.2 0.1",
        rpy="-1.5708 0 0",
        axis="0 0 1",
    )
    + tree_joint(
        "torso_lift", "prismatic", "base", "torso", "-0.1 0 0.4", axis="0 0 1", limit="0 0.4"
    )
    + tree_joint(
        "head_pan_joint", "revolute", "torso", "head_pan", "0 0 0.5", axis="0 0 1", limit="-1.5 1.5"
    )
    + tree_joint(
        "head_tilt_joint",
        "revolute",
        "head_pan",
        "head_tilt",
        "0.05 0 0.05",
        axis="0 1 0",
        limit="-1 1",
    )
    + tree_joint("shoulder", "revolute", "torso", "a1", "0.1 0 0.3", axis="0 0 1", limit="-2 2")
    + tree_joint("upper", "revolute", "a1", "a2", "0.1 0 0", axis="0 1 0", limit="-2 2")
    + tree_joint("elbow", "revolute", "a2", "a3", "0.3 0 0", axis="0 1 0", limit="-2 2")
    + tree_joint("wrist", "revolute", "a3", "a4", "0.25 0 0", axis="1 0 0", limit="-2 2")
    + tree_joint("hand_mount", "fixed", "a4", "hand", "0.05 0 0")
    + tree_joint("tcp_joint", "fixed", "hand", "tcp", "0.12 0 0")
    + tree_joint(
        "finger_l_joint", "prismatic", "hand", "finger_l", "0.08 0 0", axis="0 1 0", limit="0 0.04"
    )
    + tree_joint(
        "finger_r_joint",
        "prismatic",
        "hand",
        "finger_r",
        "0.08 0 0",
        axis="0 -1 0",
        limit="0 0.04",
        mimic="finger_l_joint",
    )
    + "</robot>"
)


def test_tree_default_chain_passes_wheels_and_head_and_stops_at_the_gripper() -> None:
    chain = load_chain(TREE.encode(), name="mobile.urdf")
    assert chain.joint_names == ("torso_lift", "shoulder", "upper", "elbow", "wrist")
    assert chain.joint_types == "PRRRR"
    assert chain.end_link == "tcp"
    for q in random_configurations(chain, 10):
        assert np.abs(chain.end_pose(q) - yourdfpy_pose(chain, q)).max() < EXACT
    # Continuous joints are R with one turn as their range.
    wheel = load_chain(TREE.encode(), end_link="wheel_l")
    assert wheel.joint_types == "R" and tuple(wheel.limits[0]) == (-math.pi, math.pi)


# --------------------------------------------------------------------------- hostile input


def link_joint(name: str, parent: str, child: str, kind: str = "revolute", extra: str = "") -> str:
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>{extra}</joint>'
    )


BOMB = (
    b'<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
    + b"".join(
        f'<!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">'.encode()
        for i in range(1, 10)
    )
    + b']><robot name="&lol9;"><link name="a"/></robot>'
)

HOSTILE = {
    "not xml": (b"this is not xml", "not XML"),
    "binary": (bytes(range(256)), "not XML"),
    "xml bomb": (BOMB, "DOCTYPE or ENTITY"),
    "external entity": (
        b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        b'<robot name="&x;"><link name="a"/></robot>',
        "DOCTYPE or ENTITY",
    ),
    "doctype only": (
        b'<!DOCTYPE robot SYSTEM "http://example.com/r.dtd"><robot name="r"/>',
        "DOCTYPE",
    ),
    "not a robot": (b"<html><body/></html>", "not a URDF"),
    "no joints": (b'<robot name="r"><link name="a"/></robot>', "no joints"),
    "no links": (b'<robot name="r"/>', "no links"),
    "undefined link": (
        b'<robot name="r"><link name="a"/>' + link_joint("j", "a", "b").encode() + b"</robot>",
        "not defined",
    ),
    "loop": (
        b'<robot name="r"><link name="a"/><link name="b"/><link name="c"/>'
        + link_joint("j1", "a", "b").encode()
        + link_joint("j2", "b", "c").encode()
        + link_joint("j3", "c", "b").encode()
        + b"</robot>",
        "two parent joints",
    ),
    "cycle without root": (
        b'<robot name="r"><link name="a"/><link name="b"/>'
        + link_joint("j1", "a", "b").encode()
        + link_joint("j2", "b", "a").encode()
        + b"</robot>",
        "loop",
    ),
    "two trees": (
        b'<robot name="r"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>'
        + link_joint("j1", "a", "b").encode()
        + link_joint("j2", "c", "d").encode()
        + b"</robot>",
        "not one tree",
    ),
    "non-finite origin": (
        b'<robot name="r"><link name="a"/><link name="b"/>'
        + link_joint("j", "a", "b", extra='<origin xyz="nan 0 0"/>').encode()
        + b"</robot>",
        "not finite",
    ),
    "zero axis": (
        b'<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
        b'<parent link="a"/><child link="b"/><axis xyz="0 0 0"/></joint></robot>',
        "no direction",
    ),
    "bad number": (
        b'<robot name="r"><link name="a"/><link name="b"/>'
        + link_joint("j", "a", "b", extra='<origin xyz="one two three"/>').encode()
        + b"</robot>",
        "not a valid URDF",
    ),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_urdfs_are_one_line_errors(case: str) -> None:
    data, message = HOSTILE[case]
    with pytest.raises(UrdfError) as info, no_hang(f"loading the {case} URDF"):
        load_chain(data, name="evil.urdf")
    text = str(info.value)
    assert message in text and "\n" not in text and text.startswith("evil.urdf")
    assert isinstance(info.value, InputError)


def test_too_large_and_missing_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(urdf_module, "MAX_URDF_BYTES", 100)
    big = tmp_path / "big.urdf"
    big.write_bytes(b"<robot>" + b" " * 200 + b"</robot>")
    with pytest.raises(UrdfError, match="over the limit"):
        load_urdf(big)
    with pytest.raises(UrdfError, match="over the limit"):
        load_urdf(big.read_bytes())
    with pytest.raises(UrdfError, match="does not exist"):
        load_urdf(tmp_path / "absent.urdf")
    with pytest.raises(UrdfError, match="folder"):
        load_urdf(tmp_path)


def test_floating_joint_on_the_path_is_refused() -> None:
    doc = (
        '<robot name="r"><link name="a"/><link name="b"/><link name="c"/>'
        + link_joint("float", "a", "b", kind="floating")
        + link_joint("j", "b", "c")
        + "</robot>"
    )
    with pytest.raises(UrdfError, match="floating"):
        load_chain(doc.encode(), end_link="c")


def test_uploaded_meshes_stay_inside_mesh_dir(tmp_path: Path) -> None:
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "inside.stl").write_bytes(b"solid x\nendsolid x\n")
    outside = tmp_path / "outside.stl"
    outside.write_bytes(b"solid x\nendsolid x\n")
    doc = (
        '<robot name="r"><link name="a"><visual><geometry><mesh filename="'
        + str(outside)
        + '"/></geometry></visual><visual><geometry><mesh filename="../outside.stl"/></geometry>'
        '</visual><visual><geometry><mesh filename="package://pkg/inside.stl"/></geometry></visual>'
        '</link><link name="b"/>' + link_joint("j", "a", "b") + "</robot>"
    )
    model = load_urdf(doc.encode(), mesh_dir=tmp_path / "m", load_meshes=False)
    visuals = model.urdf.robot.links[0].visuals
    assert [v.geometry.mesh.filename for v in visuals] == ["package://pkg/inside.stl"]
    assert "2 meshes not found" in model.notes[0]

"""Tests of identify.urdf_export: DH -> URDF -> yourdfpy forward kinematics = DH forward kinematics.

Truth: the exported document is read back by yourdfpy (not by dhscope) and its own
scene-graph forward kinematics is compared with the DH product; rotations from
``matrix_to_rpy`` are rebuilt with scipy's independent Euler conversion.
"""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
import yourdfpy
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable, table_difference
from dhscope.identify.forms.kinematics import end_pose, frame_poses
from dhscope.identify.forms.urdf_export import BASE_LINK, FLANGE_LINK, dh_to_urdf, matrix_to_rpy
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.io.robots import bundled_robot_names, load_robot
from dhscope.identify.io.urdf import load_chain, model_identification

EXACT = 1e-9
"""Poses through the URDF against the DH product (m, rotation entries): rpy and
repr-printed floats round-trip to ~1e-15; 1e-9 leaves room for the composition."""


def load(text: str) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.BytesIO(text.encode()))


def random_table(rng: np.random.Generator, n: int, prismatic: bool = True) -> DHTable:
    types = "".join(rng.choice(["R", "P"]) if prismatic else "R" for _ in range(n))
    rows = np.column_stack(
        [
            rng.uniform(-0.4, 0.4, n),
            rng.choice([0, math.pi / 2, -math.pi / 2, math.pi, 0.3], n),
            rng.uniform(-0.4, 0.4, n),
            rng.uniform(-math.pi, math.pi, n),
        ]
    )
    base = np.eye(4)
    base[:3, :3] = Rotation.from_euler("xyz", rng.uniform(-math.pi, math.pi, 3)).as_matrix()
    base[:3, 3] = rng.uniform(-1, 1, 3)
    return DHTable.from_array(rows, types, base)


def check_round_trip(table: DHTable, rng: np.random.Generator, count: int = 20) -> None:
    model = load(dh_to_urdf(table, name="t"))
    names = [f"joint{i}" for i in range(1, table.n + 1)]
    assert model.actuated_joint_names == names
    for _ in range(count):
        q = rng.uniform(-2, 2, table.n) * np.where(np.array(list(table.joint_types)) == "R", 1, 0.1)
        model.update_cfg(dict(zip(names, q, strict=True)))
        assert (
            np.abs(model.get_transform(FLANGE_LINK, BASE_LINK) - end_pose(table, q)).max() < EXACT
        )
        frames = frame_poses(table, q)
        # Link i+1 at q_{i+1} = 0 is DH frame i; with q it is frame i moved by joint i+1.
        for i in range(table.n - 1):
            link = model.get_transform(f"link{i + 2}", BASE_LINK)
            assert np.abs(link[:3, 2] - frames[i + 1][:3, 2]).max() < EXACT
            assert (
                np.linalg.norm(np.cross(link[:3, 3] - frames[i + 1][:3, 3], frames[i + 1][:3, 2]))
                < EXACT
            )


@pytest.mark.parametrize("name", bundled_robot_names())
def test_round_trip_bundled_nominals(name: str) -> None:
    check_round_trip(load_robot(name).dh, np.random.default_rng(0))


@pytest.mark.parametrize("seed", range(6))
def test_round_trip_random_tables_with_base_and_prismatic_joints(seed: int) -> None:
    rng = np.random.default_rng(seed)
    check_round_trip(random_table(rng, int(rng.integers(1, 8))), rng)


def test_model_dh_of_the_export_is_the_table() -> None:
    """The export read by dhscope's URDF chain gives the same table back (revolute arm).

    The identification puts frame n on the last axis (at the foot of the tracked
    point), so a table can come back only if its a_n is 0, as real tables' are."""
    for seed in range(4):
        random = random_table(np.random.default_rng(seed), 6, prismatic=False)
        rows = random.as_array()
        rows[-1, 0] = 0.0
        table = DHTable.from_array(rows, random.joint_types, random.base)
        chain = load_chain(dh_to_urdf(table, name="t").encode())
        assert chain.end_link == FLANGE_LINK
        ident = model_identification(chain, resolve_conventions(has_nominal=True), nominal=table)
        assert np.abs(table_difference(ident.table, table)).max() < 1e-8
        assert ident.comparison is not None and ident.comparison.fk_max < 1e-8


def test_limits_names_and_visible_geometry() -> None:
    table = load_robot("cobra650").dh
    limits = [(-1.0, 1.0), (-2.0, 2.0), (-0.21, 0.0), (-3.0, 3.0)]
    text = dh_to_urdf(table, name='odd <&"> name', limits=limits, joint_names=["a", "b", "c", "d"])
    model = load(text)
    assert model.robot.name == 'odd <&"> name'
    for name, (lo, hi), kind in zip(
        "abcd", limits, ["revolute", "revolute", "prismatic", "revolute"], strict=True
    ):
        joint = model.joint_map[name]
        assert joint.type == kind and (joint.limit.lower, joint.limit.upper) == (lo, hi)
    # Every moving link and the base and flange carry visible geometry.
    for link in ["link0", "link1", "link2", "link3", "link4", FLANGE_LINK]:
        assert model.link_map[link].visuals, link
    assert len(model.scene.geometry) >= table.n + 2
    with pytest.raises(InputError, match="limits"):
        dh_to_urdf(table, name="x", limits=[(0, 1)])
    with pytest.raises(InputError, match="not an interval"):
        dh_to_urdf(table, name="x", limits=[(0, 1), (1, 0), (0, 1), (0, 1)])
    with pytest.raises(InputError, match="joint names"):
        dh_to_urdf(table, name="x", joint_names=["a", "a", "b", "c"])


def test_viser_loads_the_export() -> None:
    viser = pytest.importorskip("viser")
    from viser.extras import ViserUrdf

    model = load(dh_to_urdf(load_robot("ur3").dh, name="ur3"))
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        robot = ViserUrdf(server, model, root_node_name="/robot")
        assert list(robot.get_actuated_joint_names()) == [f"joint{i}" for i in range(1, 7)]
        robot.update_cfg(np.full(6, 0.3))
    finally:
        server.stop()


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-math.pi, math.pi),
    st.one_of(st.floats(-math.pi / 2, math.pi / 2), st.sampled_from([math.pi / 2, -math.pi / 2])),
    st.floats(-math.pi, math.pi),
)
def test_rpy_round_trip_including_gimbal_lock(roll: float, pitch: float, yaw: float) -> None:
    matrix = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
    back = Rotation.from_euler("ZYX", matrix_to_rpy(matrix)[::-1]).as_matrix()
    assert np.abs(back - matrix).max() < 1e-12

"""Files that lead elsewhere, URDF extensions and absurd URDF numbers.

Truth: files made here, whose content is known (a "secret" outside the folder must
never be read back), and URDFs whose chain is known.
"""

from __future__ import annotations

import numpy as np
import pytest

from dhscope.identify.errors import InputError, UrdfError
from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.urdf import load_chain, load_urdf
from tests.test_cli import dhscope

SECRET = "hunter2-secret-token"


def arc_csv(radius: float = 0.2, n: int = 30) -> str:
    t = np.linspace(0, 2, n)
    return "\n".join(f"{radius * np.cos(a):.6f},{radius * np.sin(a):.6f},0.1" for a in t)


@pytest.fixture
def outside(tmp_path):
    secret = tmp_path / "private" / "passwd"
    secret.parent.mkdir()
    secret.write_text(f"{SECRET} 1 2\n" * 5)
    return secret


def test_a_folder_file_linked_outside_is_refused_unread(tmp_path, outside):
    rec = tmp_path / "rec"
    rec.mkdir()
    (rec / "j1.csv").write_text(arc_csv())
    (rec / "j2.csv").symlink_to(outside)
    with pytest.raises(InputError) as info:
        read_recording([rec])
    text = str(info.value)
    assert "outside its folder" in text and "j2.csv" in text and SECRET not in text
    # The CLI: exit 2, one line, nothing of the target quoted.
    done = dhscope("identify", str(rec))
    assert done.returncode == 2 and SECRET not in done.stderr + done.stdout
    assert len(done.stderr.strip().splitlines()) == 1


def test_a_recording_yaml_linked_outside_is_refused(tmp_path, outside):
    rec = tmp_path / "rec"
    rec.mkdir()
    (rec / "recording.yaml").symlink_to(outside)
    with pytest.raises(InputError) as info:
        read_recording([rec])
    assert "outside its folder" in str(info.value) and SECRET not in str(info.value)


def test_a_file_listed_by_recording_yaml_linked_outside_is_refused(tmp_path, outside):
    rec = tmp_path / "rec"
    rec.mkdir()
    (rec / "j1.csv").symlink_to(outside)
    (rec / "recording.yaml").write_text("joints:\n  - {file: j1.csv, type: R}\n")
    with pytest.raises(InputError) as info:
        read_recording([rec / "recording.yaml"])
    assert "outside" in str(info.value) and SECRET not in str(info.value)


def test_links_inside_the_folder_are_fine(tmp_path):
    rec = tmp_path / "rec"
    (rec / "raw").mkdir(parents=True)
    (rec / "raw" / "a.csv").write_text(arc_csv())
    (rec / "j1.csv").symlink_to(rec / "raw" / "a.csv")
    (rec / "j2.csv").write_text(arc_csv(0.3))
    assert read_recording([rec]).n_joints == 2


# --------------------------------------------------------------------------- URDF


def joint(name, parent, child, kind="revolute", origin="0 0 0.1", extra=""):
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{origin}"/><axis xyz="0 0 1"/>'
        f'<limit lower="-1" upper="1" effort="1" velocity="1"/>{extra}</joint>'
    )


TWO_JOINTS = (
    '<link name="a"/><link name="b"/><link name="c"/>'
    + joint("j1", "a", "b")
    + joint("j2", "b", "c", origin="0.3 0 0")
)

GAZEBO = (
    '<gazebo reference="c"><sensor:camera name="head"><sensor:imageSize>640 480'
    '</sensor:imageSize><controller:gazebo_ros_camera name="cam" plugin="x.so">'
    "<alwaysOn>true</alwaysOn></controller:gazebo_ros_camera></sensor:camera></gazebo>"
)


def test_gazebo_extensions_with_undeclared_prefixes_are_ignored():
    """Like the official Fetch URDF: ROS's parser accepts it, so does dhscope."""
    doc = f'<robot name="fetchy">{TWO_JOINTS}{GAZEBO}</robot>'.encode()
    chain = load_chain(doc, name="fetchy.urdf")
    assert chain.joint_names == ("j1", "j2")
    np.testing.assert_allclose(chain.end_pose(np.zeros(2))[:3, 3], [0.3, 0, 0.1])


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        # A real syntax error beside the prefixes is still a syntax error.
        (f'<robot name="r">{TWO_JOINTS}{GAZEBO}<link name="x"></robot>', "not XML"),
        # Entities stay refused, prefixes or not.
        (
            '<!DOCTYPE r [<!ENTITY x "y">]><robot name="r">' + TWO_JOINTS + GAZEBO + "</robot>",
            "DOCTYPE or ENTITY",
        ),
    ],
)
def test_prefix_tolerance_forgives_nothing_else(doc, message):
    with pytest.raises(UrdfError, match=message):
        load_chain(doc.encode(), name="bad.urdf")


@pytest.mark.parametrize(
    ("origin", "extra"),
    [("1e308 0 0", ""), ("0 1e150 0", ""), ("0 0 2000", "")],
)
def test_absurd_urdf_lengths_are_one_line_errors(origin, extra):
    doc = (
        '<robot name="r"><link name="a"/><link name="b"/>'
        + joint("j", "a", "b", origin=origin, extra=extra)
        + "</robot>"
    )
    with pytest.raises(UrdfError) as info:
        load_chain(doc.encode(), name="big.urdf")
    text = str(info.value)
    assert "beyond 1000 m" in text and "\n" not in text and text.startswith("big.urdf")


def test_absurd_prismatic_limit_is_refused():
    doc = (
        '<robot name="r"><link name="a"/><link name="b"/><joint name="p" type="prismatic">'
        '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        '<limit lower="0" upper="1e150" effort="1" velocity="1"/></joint></robot>'
    )
    with pytest.raises(UrdfError, match="beyond 1000 m"):
        load_chain(doc.encode(), name="p.urdf")


def test_urdf_cli_1e308_origin_exit_2(tmp_path):
    doc = '<robot name="r"><link name="a"/><link name="b"/>'
    doc += joint("j", "a", "b", origin="1e308 0 0") + "</robot>"
    (tmp_path / "big.urdf").write_text(doc)
    done = dhscope("identify", str(tmp_path / "big.urdf"), "--format", "json")
    assert done.returncode == 2 and "beyond 1000 m" in done.stderr and not done.stdout


STL = (
    b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
    b"endloop\nendfacet\nendsolid x\n"
)


def mesh_doc(*names: str) -> str:
    visuals = "".join(
        f'<visual><geometry><mesh filename="{n}"/></geometry></visual>' for n in names
    )
    return (
        f'<robot name="r"><link name="a">{visuals}</link><link name="b"/>'
        + joint("j", "a", "b")
        + "</robot>"
    )


def test_meshes_only_from_below_the_urdf_or_a_named_package_root(tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    pkg = tmp_path / "pkg"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    (pkg / "meshes" / "in.stl").write_bytes(STL)
    (tmp_path / "secret.stl").write_bytes(STL)
    other = tmp_path / "other_pkg"
    (other / "meshes").mkdir(parents=True)
    (other / "meshes" / "o.stl").write_bytes(STL)
    (pkg / "meshes" / "link.stl").symlink_to(tmp_path / "secret.stl")
    urdf = pkg / "urdf" / "r.urdf"
    urdf.write_text(
        mesh_doc(
            "package://pkg/meshes/in.stl",  # its package: found
            str(tmp_path / "secret.stl"),  # absolute, outside: not found
            "../../secret.stl",  # climbs out: not found
            "meshes/link.stl",  # a symlink leading out: not found
            "package://other_pkg/meshes/o.stl",  # another package, not named: not found
        )
    )
    model = load_urdf(urdf, load_meshes=False)
    kept = [v.geometry.mesh.filename for v in model.urdf.robot.links[0].visuals]
    assert kept == ["package://pkg/meshes/in.stl"]
    assert "4 meshes not found" in model.notes[0]
    # The user names the other package's root: its mesh is found too.
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "other_pkg"))
    model = load_urdf(urdf, load_meshes=False)
    kept = [v.geometry.mesh.filename for v in model.urdf.robot.links[0].visuals]
    assert kept == ["package://pkg/meshes/in.stl", "package://other_pkg/meshes/o.stl"]

"""Rebuild the bundled robots' URDFs in ``assets/robots/urdf/``.

Robots whose YAML points at ``urdf/NAME.urdf`` get a URDF generated from their
nominal DH table by dhscope's own export (:func:`identify.urdf_export.dh_to_urdf`):
simple link geometry, the table's joint values, names and limits. The UR3 ships the
real ROS-Industrial model instead; ``--ur3-from DIR`` rebuilds that copy from the
shared folder (``../shared/urdf/ur3``): mesh paths made relative to the URDF,
collision elements (whose meshes are not shipped) removed, the licence notice kept.

Usage (from the repository root)::

    python assets/robots/generate_urdfs.py [--ur3-from ../shared/urdf/ur3] [--check]

``--check`` writes nothing and exits 1 if a generated file differs from what is there.
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from dhscope.identify.forms.urdf_export import dh_to_urdf  # noqa: E402
from dhscope.identify.io.robots import parse_robot  # noqa: E402

GENERATED_PREFIX = "urdf/"
"""YAML ``urdf`` values of generated files: ``urdf/NAME.urdf`` (the UR3 points deeper)."""

UR3_URDF = Path("urdf/ur3_robot.urdf")
UR3_MESHES = Path("meshes/ur3/visual")
UR3_PACKAGE_PREFIX = "package://example-robot-data/robots/ur_description/meshes/ur3/visual/"


def generated_urdfs() -> dict[Path, str]:
    """Target path -> URDF text, for every bundled robot with a generated URDF."""
    out = {}
    for yaml_path in sorted(HERE.glob("*.yaml")):
        robot = parse_robot(yaml_path.read_bytes(), str(yaml_path), folder=None)
        target = yaml.safe_load(yaml_path.read_text()).get("urdf")
        if target != f"{GENERATED_PREFIX}{robot.name}.urdf":
            continue
        out[HERE / target] = dh_to_urdf(
            robot.dh,
            name=robot.name,
            limits=[(j.lower, j.upper) for j in robot.joints],
            joint_names=robot.joint_names,
        )
    return out


def copy_ur3(shared: Path) -> None:
    """Copy the shared UR3 model into urdf/ur3/, adapted to load from this folder."""
    target = HERE / "urdf" / "ur3"
    text = (shared / UR3_URDF).read_text()
    text = text.replace(UR3_PACKAGE_PREFIX, "../meshes/ur3/visual/")
    text = re.sub(r"\s*<collision>.*?</collision>", "", text, flags=re.DOTALL)
    note = (
        "<!-- dhscope copy: mesh paths made relative, collision elements removed "
        "(their meshes are not shipped); see ../LICENSE -->\n"
    )
    text = text.replace("<robot ", note + "<robot ", 1)
    (target / UR3_URDF.parent).mkdir(parents=True, exist_ok=True)
    (target / UR3_URDF).write_text(text)
    (target / UR3_MESHES).mkdir(parents=True, exist_ok=True)
    for mesh in sorted((shared / UR3_MESHES).glob("*.dae")):
        shutil.copyfile(mesh, target / UR3_MESHES / mesh.name)


def main(argv: list[str] | None = None) -> int:
    """Write (or check) the generated URDFs; optionally refresh the UR3 copy."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ur3-from", type=Path, help="the shared ur3 folder to copy from")
    parser.add_argument("--check", action="store_true", help="compare only; exit 1 on a difference")
    args = parser.parse_args(argv)
    stale = []
    for path, text in generated_urdfs().items():
        if args.check:
            if not path.is_file() or path.read_text() != text:
                stale.append(path)
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path.relative_to(REPO)}")
    if args.ur3_from and not args.check:
        copy_ur3(args.ur3_from)
        print(f"copied the UR3 model from {args.ur3_from}")
    for path in stale:
        print(f"out of date: {path.relative_to(REPO)}", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())

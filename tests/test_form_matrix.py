"""Every preset x format x form on arms whose axis 1 is normal to the base z: no traceback.

A 2R arm on a base turned 90 deg about x (Robotics Toolbox's TwoLink) under the
paper's identity base has a table whose row 1 twists 90 deg although axes 1 and 2 are
parallel: there is no Hayati row for that pair. Every output must still be written,
the pair kept a standard row and the reason said (text, and the JSON ``hayati``
block's ``notes``). The only refusals are ``--table hayati`` with text or json, which
carry the Hayati model already (one line, exit 2).
"""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dhscope.app.cli import build_parser
from dhscope.app.cmd_identify import (
    TABLE_EXPORT_FORMATS,
    OutputFormat,
    TableChoice,
    identify_args,
    render,
)
from dhscope.identify.errors import InputError
from dhscope.identify.forms.all_forms import kinematic_forms
from dhscope.identify.forms.dh import DHRow, DHTable
from dhscope.identify.forms.hayati import hayati_end_pose
from dhscope.identify.forms.kinematics import end_pose
from dhscope.identify.geometry.conventions import DH_CONVENTIONS, TABLE_FORMS
from dhscope.identify.io.robots import RobotJoint, dh_robot
from dhscope.identify.simulate.recordings import simulate, write_recording
from tests.conftest import REPO

FORMATS: tuple[OutputFormat, ...] = ("text", "json", "yaml", "csv", "markdown", "latex")
"""Every ``--format``."""

TABLES: tuple[TableChoice, ...] = ("dh", "hayati")
"""Every ``--table``."""

ALSO = ((), *((f,) for f in TABLE_FORMS), TABLE_FORMS)
"""``--also``: none, each form alone, all of them."""

RUNS = {
    "paper": ("--preset", "paper"),
    "paper-refined": ("--preset", "paper", "--refine"),
    "recommended": ("--preset", "recommended"),
    "recommended-identity-base": ("--preset", "recommended", "--base-frame", "identity"),
}
"""Presets, and the two rules that put frame 0 off axis 1 with or without refinement."""

TURNED_BASE = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
"""Rx(90 deg): the base of Robotics Toolbox's TwoLink, axes along -y, normal to z."""

FORMS_AGREE = 1e-9
"""The Hayati chain written from the table is the table's robot (m)."""


def two_link(folder: Path, noise: float) -> Path:
    """TwoLink (1 m + 1 m, parallel axes normal to base z), swept +-60 deg, written out."""
    table = DHTable((DHRow(1.0, 0, 0, 0), DHRow(1.0, 0, 0, 0)), "RR", TURNED_BASE)
    half = math.radians(60)
    joints = tuple(
        RobotJoint(f"j{i}", "R", -math.pi, math.pi, q, q - half, q + half)
        for i, q in ((1, 0.3), (2, 0.6))
    )
    write_recording(simulate(dh_robot(table, joints=joints), noise=noise, seed=6), folder)
    return folder


@pytest.mark.slow
@pytest.mark.parametrize("noise", [0.0, 0.05e-3], ids=["noise-free", "noise-0.05mm"])
def test_every_preset_format_and_form_writes_without_a_traceback(
    tmp_path: Path, noise: float
) -> None:
    folder = two_link(tmp_path / "twolink", noise)
    parser = build_parser()
    written = refused = 0
    for name, flags in RUNS.items():
        ident = identify_args(parser.parse_args(["identify", str(folder), *flags]))
        if ident.conventions.base_frame == "identity" and ident.conventions.refine:
            # Frame 0 held on the base z, 90 deg from axis 1: nothing to refine, said.
            assert ident.refinement is None
            assert [w for w in ident.warnings if w.startswith("refinement skipped: the identity")]
        for fmt, dh, table, also in itertools.product(FORMATS, DH_CONVENTIONS, TABLES, ALSO):
            where = f"{name} --format {fmt} --dh {dh} --table {table} --also {also}"
            if table == "hayati" and fmt not in TABLE_EXPORT_FORMATS:
                with pytest.raises(InputError, match="--table hayati writes"):
                    render(ident, fmt, dh_convention=dh, also=also, table=table)
                refused += 1
                continue
            text = render(ident, fmt, dh_convention=dh, also=also, table=table)
            assert text.strip(), where
            written += 1
        if ident.conventions.base_frame == "identity":
            forms = kinematic_forms(ident)
            (note,) = forms.hayati_notes
            assert "pair 1-2" in note and "identity base" in note
            assert "pair 1-2" in render(ident, "text", also=("hayati",))
            doc = json.loads(render(ident, "json"))
            assert doc["hayati"]["notes"] == [note] and doc["hayati"]["pairs"] == []
            q = np.random.default_rng(0).uniform(-math.pi, math.pi, (200, 2))
            gap = np.abs(hayati_end_pose(forms.hayati, q) - end_pose(ident.table, q)).max()
            assert gap < FORMS_AGREE
    assert written == len(RUNS) * 2 * 2 * len(ALSO) * len(FORMATS) - refused
    assert refused == len(RUNS) * 2 * len(ALSO) * (len(FORMATS) - len(TABLE_EXPORT_FORMATS))


@pytest.mark.parametrize(
    "flags",
    [
        ("--format", "json"),
        ("--format", "yaml"),
        ("--dh", "modified"),
        ("--also", "hayati"),
        ("--table", "hayati", "--format", "csv"),
    ],
    ids=["json", "yaml", "modified", "also-hayati", "table-hayati"],
)
def test_the_commands_that_crashed_exit_0_on_the_command_line(
    tmp_path: Path, flags: tuple[str, ...]
) -> None:
    folder = two_link(tmp_path / "twolink", 0.05e-3)
    out = subprocess.run(
        [sys.executable, "-m", "dhscope", "identify", str(folder), "--preset", "paper", *flags],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=120,
    )
    assert out.returncode == 0 and "Traceback" not in out.stderr, out.stderr
    if "--also" in flags:
        assert "pair 1-2: parallel axes, but frame 0 is the identity base" in out.stdout

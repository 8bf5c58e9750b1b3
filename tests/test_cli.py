"""``dhscope`` end to end, as a user runs it: real processes, real files.

Truth: Table II (paper preset), simulated chains (their own kinematics), and the
brief's rule for bad input: one line naming the file and the problem, exit 2,
no traceback, within seconds.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import REPO
from tests.conftest import run_dhscope as dhscope

BAD_INPUT_SECONDS = 20
"""Generous wall-clock cap for a refusal (a cold Python start is most of it)."""


def test_paper_preset_json_reproduces_table_ii_ur3(faria_data):
    out = dhscope(
        "identify",
        str(faria_data / "UR3"),
        "--preset",
        "paper",
        "--home",
        "0,0,-90,0,90,0",
        "--format",
        "json",
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["units"] == {"length": "m", "angle": "rad"}
    assert doc["joint_types"] == "RRRRRR"
    assert len(doc["frames"]) == 7 and np.array(doc["base"]).shape == (4, 4)
    d2 = doc["dh"][1]["d"]
    theta5 = math.degrees(doc["dh"][4]["theta"])
    assert d2 * 1e3 == pytest.approx(112.3699, abs=0.002)
    assert theta5 == pytest.approx(-179.9813, abs=0.002)
    kinds = [r["kind"] for r in doc["relations"]]
    assert kinds == ["intersecting", "parallel", "parallel", "intersecting", "intersecting"]
    assert all(
        set(j) >= {"point", "direction", "radius", "rms_radial", "rms_plane", "arc_deg", "samples"}
        for j in doc["joints"]
    )


def test_cobra_needs_the_tracked_offset_flag_under_the_paper_preset(faria_data):
    args = [
        "identify",
        str(faria_data / "COBRA"),
        "--preset",
        "paper",
        "--joint-types",
        "RRPR",
        "--format",
        "json",
    ]
    with_offset = json.loads(dhscope(*args, "--tracked-offset", "3:0.1,0,0").stdout)
    assert with_offset["relations"][2]["kind"] == "identical"
    assert with_offset["dh"][0]["d"] * 1e3 == pytest.approx(204.9906, abs=0.002)
    without = json.loads(dhscope(*args).stdout)
    assert without["relations"][2]["kind"] == "parallel"


def test_text_report_and_other_formats(faria_data):
    out = dhscope("identify", str(faria_data / "KUKA"))
    assert out.returncode == 0, out.stderr
    assert "a (mm)" in out.stdout and "axis pairs" in out.stdout
    for fmt, probe in [("yaml", "joint_types:"), ("csv", "a_mm"), ("markdown", "|")]:
        res = dhscope("identify", str(faria_data / "KUKA"), "--format", fmt)
        assert res.returncode == 0, res.stderr
        assert probe in res.stdout


def write_csv(path: Path, points: np.ndarray) -> None:
    np.savetxt(path, points, delimiter=",", fmt="%.9f")


BAD_CASES = {
    "empty.csv": ("", "empty"),
    "words.csv": ("0.1,0.2,0.3\n0.1,abc,0.3\n0.2,0.2,0.2\n", "line 2"),
    "nan.csv": ("0.1,0.2,0.3\n0.1,nan,0.3\n0.2,0.2,0.2\n", "line 2"),
    "ragged.csv": ("0.1,0.2,0.3\n0.1,0.3\n0.2,0.2,0.2\n", "line 2"),
    "same.csv": ("0.1,0.2,0.3\n" * 20, ""),
    "two.csv": ("0.1,0.2,0.3\n0.2,0.2,0.3\n", ""),
}


@pytest.mark.parametrize("name", list(BAD_CASES))
def test_bad_recordings_are_one_line_exit_2_no_traceback(tmp_path, name):
    text, where = BAD_CASES[name]
    good = np.column_stack(
        [np.cos(np.linspace(0, 1, 50)), np.sin(np.linspace(0, 1, 50)), np.zeros(50)]
    )
    write_csv(tmp_path / "j1.csv", good)
    (tmp_path / "j2.csv").write_text(text)
    out = dhscope(
        "identify", str(tmp_path / "j1.csv"), str(tmp_path / "j2.csv"), timeout=BAD_INPUT_SECONDS
    )
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "j2.csv" in lines[0] and where in lines[0]


def test_revolute_joint_on_a_line_is_refused(tmp_path):
    line = np.outer(np.linspace(0, 0.2, 40), [1.0, 0.5, 0.2]) + [0.1, 0.2, 0.3]
    arc = np.column_stack(
        [np.cos(np.linspace(0, 1, 50)), np.sin(np.linspace(0, 1, 50)), np.zeros(50)]
    )
    write_csv(tmp_path / "j1.csv", arc)
    write_csv(tmp_path / "j2.csv", line)
    out = dhscope("identify", str(tmp_path))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "j2.csv" in out.stderr and "line" in out.stderr
    # Declared prismatic, the same file is fine.
    ok = dhscope("identify", str(tmp_path), "--joint-types", "RP")
    assert ok.returncode == 0, ok.stderr


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--home", "0,0,0"], "--home"),
        (["--joint-types", "RX"], "--joint-types"),
        (["--tracked-offset", "9:0,0,0"], "--tracked-offset"),
        (["--nominal", "no-such-robot"], "no-such-robot"),
        (["--angle-tol", "-1"], "--angle-tol must be positive, got -1 deg"),
    ],
)
def test_bad_options_are_one_line(tmp_path, args, needle):
    for j in (1, 2):
        t = np.linspace(0, 1.5, 60)
        write_csv(tmp_path / f"j{j}.csv", np.column_stack([np.cos(t), np.sin(t), j * 0.1 + 0 * t]))
    out = dhscope("identify", str(tmp_path), *args)
    assert out.returncode == 2, out.stdout
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert needle in out.stderr


def test_missing_folder_and_empty_folder(tmp_path):
    out = dhscope("identify", str(tmp_path / "nowhere"))
    assert out.returncode == 2 and "nowhere" in out.stderr and "Traceback" not in out.stderr
    out = dhscope("identify", str(tmp_path))
    assert out.returncode == 2 and "Traceback" not in out.stderr


def test_robot_flag_needs_nothing_else_and_follows_the_nominal(faria_data):
    """--robot takes types, home and nominal: no 112 mm jump, no 180 deg flip."""
    out = dhscope("identify", str(faria_data / "UR3"), "--robot", "ur3", "--format", "json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    diff = np.array(
        [[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["nominal"]["difference"]]
    )
    assert np.abs(diff[:, [0, 2]]).max() < 1e-3  # every a and d within a millimetre
    assert np.abs(diff[:, [1, 3]]).max() < math.radians(0.5)
    assert doc["conventions"]["sign_rule"] == "nominal"
    assert doc["nominal"]["fk_max"] < 5e-3


@pytest.mark.parametrize("robot", ["cobra650", "ur3"])
def test_simulate_then_identify_needs_no_flags(tmp_path, robot):
    out = dhscope("simulate", robot, str(tmp_path), "--noise-mm", "0", "--samples", "100")
    assert out.returncode == 0, out.stderr
    for preset in ("paper", "recommended"):
        res = dhscope(
            "identify", str(tmp_path), "--preset", preset, "--nominal", robot, "--format", "json"
        )
        assert res.returncode == 0, res.stderr
        doc = json.loads(res.stdout)
        # Same joint values as the simulation: the kinematics is the nominal's.
        assert doc["nominal"]["fk_max"] < 1e-5, preset
        if robot == "cobra650":
            # The tracked offset comes from recording.yaml: axis 3 lands on axis 4.
            assert doc["relations"][2]["kind"] == "identical", preset


def test_urdf_source_gives_its_model_dh_equal_to_the_datasheet(shared_urdfs):
    """Truth: the UR3 datasheet (bundled nominal) against the URDF's exact axes."""
    out = dhscope(
        "identify",
        str(shared_urdfs / "ur3/urdf/ur3_robot.urdf"),
        "--nominal",
        "ur3",
        "--format",
        "json",
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    diff = np.array(
        [[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["nominal"]["difference"]]
    )
    assert np.abs(diff).max() < 1e-9
    text = dhscope("identify", str(shared_urdfs / "ur3/urdf/ur3_robot.urdf")).stdout
    assert "-0.0000" not in text and "243.6500" in text


def test_hostile_urdf_is_one_line(tmp_path):
    bomb = tmp_path / "bomb.urdf"
    bomb.write_text(
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;">]>'
        '<robot name="&b;"><link name="x"/></robot>'
    )
    out = dhscope("identify", str(bomb))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "bomb.urdf" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_nonsense_numbers_are_refused(tmp_path):
    t = np.linspace(0, 1.5, 60)
    write_csv(tmp_path / "j1.csv", 1e300 * np.column_stack([np.cos(t), np.sin(t), 0 * t]))
    out = dhscope("identify", str(tmp_path / "j1.csv"))
    assert out.returncode == 2 and "j1.csv" in out.stderr and "Traceback" not in out.stderr
    write_csv(tmp_path / "j1.csv", np.column_stack([np.cos(t), np.sin(t), 0 * t]))
    out = dhscope(
        "identify", str(tmp_path / "j1.csv"), "--tolerance-mode", "raw", "--raw-tol", "inf"
    )
    assert out.returncode == 2 and "--raw-tol must be a finite number, got inf" in out.stderr


def test_simulate_refuses_a_tracked_point_on_the_last_axis(tmp_path):
    out = dhscope("simulate", "ur3", str(tmp_path), "--tracked-point", "0,0,0")
    assert out.returncode == 2 and "--tracked-point" in out.stderr
    assert "Traceback" not in out.stderr


# ---------------------------------------------------------------- start-up and habits

HEAVY_MODULES = ("numpy", "scipy", "pyarrow", "yaml", "viser", "trimesh")
"""What ``--help`` and argument errors must not import (numpy alone is ~0.1 s,
scipy.optimize 0.5 s): the parser is built from numpy-free modules."""

_IMPORTS_AFTER = """
import sys
from dhscope.app.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print("imported:" + ",".join(m for m in {heavy!r} if m in sys.modules), file=sys.stderr)
"""


def heavy_imports(*args: str) -> tuple[list[str], subprocess.CompletedProcess[str]]:
    """Run the CLI in a fresh interpreter; which heavy modules did it import?"""
    out = subprocess.run(
        [sys.executable, "-c", _IMPORTS_AFTER.format(heavy=HEAVY_MODULES), *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("imported:"), out.stderr
    return [m for m in last.removeprefix("imported:").split(",") if m], out


@pytest.mark.parametrize(
    "args",
    [
        ["--help"],
        ["--version"],
        ["identify", "--help"],
        ["simulate", "--help"],
        ["serve", "--help"],
        ["plan", "--help"],
        ["identify"],  # SOURCE missing
        ["identify", "x", "--angle-tol", "-5"],
        ["identify", "x", "--format", "pdf"],
        ["serve", "--max-upload-mb", "inf"],
        ["simulate", "ur3", "out", "--samples", "many"],
    ],
)
def test_help_and_argument_errors_import_no_numpy(args):
    heavy, out = heavy_imports(*args)
    assert heavy == [], f"{args} imported {heavy}"
    assert "Traceback" not in out.stderr


_MODULES_AFTER = """
import sys
from dhscope.app.cli import main
rc = main(sys.argv[1:])
print("rc:", rc, *(m for m in ("pyarrow", "scipy", "yourdfpy", "viser") if m in sys.modules))
"""


def modules_after(*args: str) -> str:
    """Run the CLI in a fresh interpreter: its status and which optional readers it imported."""
    out = subprocess.run(
        [sys.executable, "-c", _MODULES_AFTER, *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    return out.stdout.strip().splitlines()[-1]


def test_identify_imports_what_the_chosen_path_needs(tmp_path):
    """A recording needs no URDF reader (yourdfpy, trimesh, scipy), and the default
    algebraic circle fit no scipy.optimize; a URDF needs no CSV reader (pyarrow)."""
    _two_arcs(tmp_path)
    assert modules_after("identify", str(tmp_path), "--format", "csv") == "rc: 0 pyarrow"
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        '<robot name="arm"><link name="a"/><link name="b"/><link name="c"/>'
        '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>'
        '<origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>'
        '<joint name="j2" type="revolute"><parent link="b"/><child link="c"/>'
        '<origin xyz="0.4 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1"/></joint>'
        "</robot>"
    )
    assert "pyarrow" not in modules_after("identify", str(urdf), "--format", "csv")


def test_the_command_runs_blas_on_one_thread(tmp_path):
    """BLAS threads spin for nothing on 3x3 problems (0.5-2 s of CPU per 7 x 200k
    identification under load): the command sets them to 1 unless the user chose."""
    _two_arcs(tmp_path)
    script = (
        "import os, sys\nfrom dhscope.app.cli import main\n"
        "main(sys.argv[1:])\nprint(os.environ['OPENBLAS_NUM_THREADS'])"
    )
    args = [sys.executable, "-c", script, "identify", str(tmp_path), "--format", "csv"]
    out = subprocess.run(args, capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.stdout.strip().splitlines()[-1] == "1", out.stderr
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "2"}
    out = subprocess.run(args, capture_output=True, text=True, cwd=REPO, timeout=60, env=env)
    assert out.stdout.strip().splitlines()[-1] == "2", out.stderr


def test_version():
    from dhscope import __version__

    out = dhscope("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"dhscope {__version__}"


def _all_parsers():
    import argparse

    from dhscope.app.cli import build_parser

    parser = build_parser()
    yield "dhscope", parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


def test_every_option_has_help_text():
    for name, parser in _all_parsers():
        for action in parser._actions:
            assert action.help, f"{name}: {action.option_strings or action.dest} has no help"
    identify_help = dhscope("identify", "--help").stdout
    assert ".urdf" in identify_help
    fmt = next(
        a for a in dict(_all_parsers())["identify"]._actions if "--format" in a.option_strings
    )
    assert all(choice in fmt.help for choice in fmt.choices)


def test_simulate_help_shows_the_simulators_default_samples():
    from dhscope.app.cmd_simulate import SHOWN_DEFAULT_SAMPLES
    from dhscope.identify.simulate.recordings import DEFAULT_SAMPLES

    assert SHOWN_DEFAULT_SAMPLES == DEFAULT_SAMPLES


def _two_arcs(folder: Path) -> None:
    for j in (1, 2):
        t = np.linspace(0, 1.5, 60)
        write_csv(folder / f"j{j}.csv", np.column_stack([np.cos(t), np.sin(t), j * 0.1 + 0 * t]))


def test_a_leading_minus_is_a_value_not_an_option(tmp_path):
    """``--home -23,31`` and ``--tracked-offset 2:-0.1,0,0``: the same as with ``=``."""
    _two_arcs(tmp_path)
    spaced = dhscope(
        "identify", str(tmp_path), "--home", "-23,31", "--tracked-offset", "2:-0.1,0,0",
        "--format", "json",
    )  # fmt: skip
    assert spaced.returncode == 0, spaced.stderr
    joined = dhscope(
        "identify", str(tmp_path), "--home=-23,31", "--tracked-offset=2:-0.1,0,0",
        "--format", "json",
    )  # fmt: skip
    assert joined.returncode == 0, joined.stderr
    doc, ref = json.loads(spaced.stdout), json.loads(joined.stdout)
    assert doc["dh"] == ref["dh"]
    plain = json.loads(dhscope("identify", str(tmp_path), "--format", "json").stdout)
    # -23 deg at joint 1 is compensated in theta1; the offset moves joint 2's axis.
    assert math.degrees(doc["dh"][0]["theta"] - plain["dh"][0]["theta"]) == pytest.approx(
        23.0, abs=1e-6
    )
    assert doc["joints"][1]["point"] != plain["joints"][1]["point"]


def test_join_negative_values_only_after_options_taking_a_value():
    from dhscope.app.cli import build_parser, join_negative_values

    parser = build_parser()
    argv = ["identify", "d", "--home", "-23,31", "--format", "json", "--", "--home", "-1"]
    assert join_negative_values(argv, parser) == [
        "identify", "d", "--home=-23,31", "--format", "json", "--", "--home", "-1",
    ]  # fmt: skip
    # A value that is an option stays an option: --home's missing value is reported.
    assert join_negative_values(["--home", "--units"], parser) == ["--home", "--units"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["identify", "d", "--angle-tol", "-5"], "--angle-tol must be positive, got -5 deg"),
        (["identify", "d", "--angle-tol", "120"], "--angle-tol must be at most 90 deg, got 120"),
        (["identify", "d", "--distance-tol", "0"], "--distance-tol must be positive, got 0 mm"),
        (["identify", "d", "--distance-tol", "x"], "--distance-tol must be a number in mm"),
        (["serve", "--max-upload-mb", "inf"], "--max-upload-mb must be a finite number, got inf"),
        (["serve", "--max-upload-mb", "-1"], "--max-upload-mb must be positive, got -1 MB"),
        (["serve", "--port", "70000"], "--port must be at most 65535, got 70000"),
        (["simulate", "ur3", "o", "--noise-mm", "-1"], "--noise-mm must be at least 0 mm"),
        (["simulate", "ur3", "o", "--samples", "1.5"], "--samples must be a whole number"),
        (["simulate", "ur3", "o", "--outliers", "2"], "--outliers must be at most 1, got 2"),
    ],
)
def test_argument_errors_name_the_flag_in_the_users_unit(args, message):
    out = dhscope(*args, timeout=BAD_INPUT_SECONDS)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert message in lines[0]


# ---------------------------------------------------------------- batch


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Three simulated recordings (their robots are the truth) and one broken one."""
    from dhscope.identify.io.robots import load_robot
    from dhscope.identify.simulate.recordings import simulate, write_recording

    root = tmp_path_factory.mktemp("fleet")
    out = {}
    for name in ("ur3", "cobra650", "irb140"):
        write_recording(simulate(load_robot(name), samples=80), root / name)
        out[name] = root / name
    broken = root / "broken"
    broken.mkdir()
    (broken / "j1.csv").write_text("0.1,0.2,0.3\n0.1,abc,0.3\n0.2,0.2,0.2\n")
    out["broken"] = broken
    return out


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_batch_one_json_line_per_source_failures_counted(fleet, jobs):
    sources = [fleet["ur3"], fleet["broken"], fleet["cobra650"], fleet["irb140"]]
    missing = fleet["ur3"].parent / "missing"
    out = dhscope("identify", "--batch", "--jobs", jobs, *map(str, sources), str(missing))
    assert out.returncode == 2, out.stderr  # two failures: the broken and the missing one
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    assert [d["source"] for d in lines] == [*map(str, sources), str(missing)]
    assert set(lines[1]) == {"source", "error"} and "line 2" in lines[1]["error"]
    assert "does not exist" in lines[4]["error"]
    from dhscope.identify.io.robots import load_robot

    for doc, robot in zip(
        [lines[0], lines[2], lines[3]], ["ur3", "cobra650", "irb140"], strict=True
    ):
        assert doc["joint_types"] == load_robot(robot).joint_types
        single = dhscope("identify", str(fleet[robot]), "--format", "json")
        assert {k: v for k, v in doc.items() if k != "source"} == json.loads(single.stdout)


def test_batch_exit_status_is_capped_and_other_formats_refused(tmp_path):
    from dhscope.app.batch import MAX_EXIT_STATUS

    missing = [str(tmp_path / f"m{i}") for i in range(MAX_EXIT_STATUS + 3)]
    out = dhscope("identify", "--batch", *missing)
    assert out.returncode == MAX_EXIT_STATUS == 125
    assert len(out.stdout.splitlines()) == len(missing)
    refused = dhscope("identify", "--batch", str(tmp_path), "--format", "csv")
    assert refused.returncode == 2 and "--batch writes JSON lines" in refused.stderr


def test_batch_output_file_and_options_apply_to_every_source(fleet, tmp_path):
    target = tmp_path / "fleet.jsonl"
    out = dhscope(
        "identify", "--batch", str(fleet["ur3"]), str(fleet["irb140"]),
        "--preset", "paper", "-o", str(target),
    )  # fmt: skip
    assert out.returncode == 0 and out.stdout == ""
    docs = [json.loads(line) for line in target.read_text().splitlines()]
    assert [d["conventions"]["tolerance_mode"] for d in docs] == ["raw", "raw"]


# ---------------------------------------------------------------- many at once


PARALLEL_RUNS = 30
"""identify runs in the abort test (1-3 % aborted when three ran at once)."""

PARALLEL_AT_ONCE = 3


@pytest.mark.slow
def test_identify_many_times_in_parallel_never_aborts(fleet):
    """No "terminate called without an active exception" (exit 134) at exit: the CSV
    reader starts none of pyarrow's threads."""
    from concurrent.futures import ThreadPoolExecutor

    def one(_: int) -> subprocess.CompletedProcess[str]:
        return dhscope("identify", str(fleet["ur3"]), "--format", "json")

    with ThreadPoolExecutor(PARALLEL_AT_ONCE) as pool:
        runs = list(pool.map(one, range(PARALLEL_RUNS)))
    failed = [(r.returncode, r.stderr[-200:]) for r in runs if r.returncode != 0]
    assert not failed, failed
    assert len({r.stdout for r in runs}) == 1

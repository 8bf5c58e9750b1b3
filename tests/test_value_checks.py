"""Every value checked where it enters: the probe's case list, each a one-line refusal
in the flag's or field's own terms (CLI exit 2) or a warning, never a hang, a crash
or garbage accepted.

Truth: each case is built to be out of bounds (1e308, a FIFO, a device, a unit lie by
1000x), and the refusal must name what the user typed; the accepted neighbours of the
cases (the same URDF with a unit axis, the same recording with its true unit) give
the answer the untouched input gives.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dhscope.app.cli import main
from dhscope.app.cmd_serve import check_host, listening_lines
from dhscope.identify.api import identify_recording
from dhscope.identify.errors import InputError, RecordingError
from dhscope.identify.geometry.conventions import RECOMMENDED
from dhscope.identify.io.formats import read_take
from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.robots import load_robot
from dhscope.identify.io.urdf import load_chain
from dhscope.identify.pipeline import identify
from dhscope.identify.simulate.recordings import simulate, write_recording
from tests import tracker_files as tf
from tests.conftest import REPO
from tests.hang_guard import no_hang

GEOMETRIC = replace(RECOMMENDED, refine=False)
"""The recommended conventions without the refinement (the warnings come before it)."""

URDF = REPO / "assets" / "robots" / "urdf" / "iiwa7.urdf"
"""A bundled URDF whose first axis is ``0 0 1``."""


def _refused(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """Run ``dhscope ARGV``: exit 2 with one line on stderr and no traceback; the line."""
    with no_hang(" ".join(argv)):
        code = main(list(argv))
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.fixture(scope="module")
def ur3_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulated UR3 recording folder (recording.yaml and j1..j6.csv)."""
    folder = tmp_path_factory.mktemp("ur3")
    write_recording(simulate(load_robot("ur3"), samples=60, noise=5e-5, seed=3), folder)
    return folder


def test_home_of_1e308_is_refused_in_degrees(capsys, ur3_folder):
    err = _refused(
        capsys, "identify", str(ur3_folder), "--robot", "ur3", "--home", "1e308,0,0,0,0,0"
    )
    assert "--home: joint 1: 1e+308 deg is beyond +-36000 deg" in err


def test_recording_yaml_home_of_1e308_is_refused_with_its_line(capsys, tmp_path, ur3_folder):
    for f in ur3_folder.iterdir():
        (tmp_path / f.name).write_bytes(f.read_bytes())
    yaml = tmp_path / "recording.yaml"
    text = yaml.read_text()
    first = text.index("home:")
    end = text.index(",", first) if "," in text[first : first + 40] else text.index("\n", first)
    yaml.write_text(text[:first] + "home: 1.0e+308" + text[end:])
    err = _refused(capsys, "identify", str(tmp_path))
    assert "recording.yaml: line" in err and "home 1e+308 rad is beyond +-628.319 rad" in err


def test_tracked_offset_of_1e308_is_refused_everywhere(capsys, ur3_folder):
    err = _refused(
        capsys, "identify", str(ur3_folder), "--tracked-offset", "3:1e308,0,0", "--no-refine"
    )
    assert "--tracked-offset: joint 3: 1e+308 m is beyond +-1000 m" in err
    rec = read_recording([ur3_folder])
    with pytest.raises(InputError, match=r"joint 2: 1e\+308 m is beyond"):
        identify_recording(rec, tracked_offsets={2: [1e308, 0.0, 0.0]})
    with pytest.raises(InputError, match="--home: joint 1: nan deg"):
        identify(rec, "RRRRRR", RECOMMENDED, home=np.array([np.nan, 0, 0, 0, 0, 0]))


def test_plan_noise_and_samples_out_of_bounds_answer_at_once(capsys):
    err = _refused(capsys, "plan", "ur3", "--noise-mm", "1e308")
    assert "--noise-mm: must be above 0 and at most 100 mm, not 1e+308 mm" in err
    err = _refused(capsys, "plan", "ur3", "--samples", "1000000")
    assert "--samples: must be 3..20,000 for a plan, not 1,000,000" in err


def test_motive_values_of_1e308_are_refused(tmp_path):
    angle = np.linspace(0.0, 2.0, 80)
    points = np.column_stack([0.3 * np.cos(angle), 0.3 * np.sin(angle), 0 * angle])
    points[10, 1] = 1e308
    path = tmp_path / "take.csv"
    tf.write_motive(path, angle, {"Robot:tip": points}, unit="m")
    with pytest.raises(RecordingError, match=r"take\.csv: marker Robot:tip: coordinate 1e\+308"):
        read_recording([path])


def test_non_utf8_units_metadata_is_refused(tmp_path):
    table = pa.table({"x": [0.0, 1.0, 0.0], "y": [0.0, 0.0, 1.0], "z": [0.0, 0.0, 0.0]})
    table = table.replace_schema_metadata({b"units": b"\xff\xfe mm"})
    path = tmp_path / "bad.parquet"
    pq.write_table(table, path)
    with pytest.raises(RecordingError, match=r"bad\.parquet: schema metadata 'units' is not UTF-8"):
        read_take(path, max_bytes=2**20)


def test_urdf_axis_of_1e308_is_the_direction_it_points(tmp_path):
    """``1e308 1e308 0`` is the direction (1, 1, 0): the same chain as that axis."""
    text = URDF.read_text()
    first = text.index('<axis xyz="0 0 1"')
    huge, unit = (
        text[:first] + f'<axis xyz="{value}"' + text[first + len('<axis xyz="0 0 1"') :]
        for value in ("1e308 1e308 0", "1 1 0")
    )
    chains = []
    for name, body in (("huge.urdf", huge), ("unit.urdf", unit)):
        path = tmp_path / name
        path.write_text(body)
        chains.append(load_chain(path))
    a, b = chains
    np.testing.assert_allclose(a.joints[0].axis, [2**-0.5, 2**-0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(a.joints[0].axis, b.joints[0].axis, atol=1e-15)


def test_a_header_unit_lie_is_warned_about(tmp_path):
    """Millimetre values under a header that says metres: a 1000x robot, warned; the
    same files with the true unit: no warning."""
    rec = simulate(load_robot("ur3"), samples=80, noise=5e-5, seed=1)
    paths = []
    for j, jr in enumerate(rec.joints, start=1):
        path = tmp_path / f"j{j}.trc"
        tf.write_trc(path, np.arange(len(jr.points)) * 0.01, {"tip": jr.points * 1e3}, unit="m")
        paths.append(path)
    lied = read_recording(paths)
    ident = identify(lied, "RRRRRR", GEOMETRIC)
    assert any("the recording spans" in w and "is its unit right?" in w for w in ident.warnings)
    honest = read_recording(paths, units="mm")
    ident = identify(honest, "RRRRRR", GEOMETRIC)
    assert not any("the recording spans" in w for w in ident.warnings)


@pytest.mark.parametrize("kind", ["fifo", "device", "folder"])
def test_joint_log_that_is_no_regular_file_is_refused_at_once(capsys, tmp_path, kind):
    take = tmp_path / "take.csv"
    angle = np.linspace(0.0, 2.0, 60)
    np.savetxt(
        take, np.column_stack([angle, np.cos(angle), np.sin(angle), 0 * angle]), delimiter=","
    )
    if kind == "fifo":
        log = tmp_path / "log"
        os.mkfifo(log)
    elif kind == "device":
        log = Path("/dev/zero")
    else:
        log = tmp_path
    err = _refused(capsys, "identify", str(take), "--joint-types", "R", "--joint-log", str(log))
    assert str(log) in err
    assert "not a regular file" in err or "is a folder" in err


def test_a_fifo_among_batch_sources_is_one_failed_line(capsys, tmp_path, ur3_folder):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with no_hang("batch with a FIFO"):
        code = main(["identify", "--batch", str(fifo), "--no-refine", "--robot", "ur3"])
    out = capsys.readouterr().out
    assert code != 0 and "not a regular file" in out and "internal error" not in out


@pytest.mark.parametrize(
    ("host", "said"),
    [
        ("bad..host", "is not an IP address or a host name"),
        ("", "is not an IP address or a host name"),
        ("192.0.2.77", "not an address of this machine"),
        ("nosuch.invalid", "does not resolve"),
    ],
)
def test_a_bad_host_is_refused_before_serving(host, said):
    with no_hang(f"--host {host!r}"), pytest.raises(InputError, match=said) as error:
        check_host(host)
    assert str(error.value).startswith("--host: ")


def test_a_network_host_warns_and_says_where_it_listens():
    assert check_host("127.0.0.1") is True
    assert check_host("0.0.0.0") is False
    lines = listening_lines("0.0.0.0", 8123, loopback=False, shared_sessions=False)
    assert lines[0].startswith("dhscope viewer: listening on http://0.0.0.0:8123")
    assert "http://127.0.0.1:8123" in lines[1]
    assert "warning" in lines[2] and "saving sessions is off" in lines[2]


def test_simulate_into_an_existing_recording_is_refused_unless_forced(capsys, tmp_path):
    out = tmp_path / "rec"
    assert main(["simulate", "ur3", str(out), "--samples", "20"]) == 0
    before = (out / "j1.csv").read_bytes()
    err = _refused(capsys, "simulate", "ur3", str(out), "--samples", "30", "--seed", "5")
    assert "already holds a recording (recording.yaml, j1.csv" in err and "--force" in err
    assert (out / "j1.csv").read_bytes() == before  # nothing written
    assert main(["simulate", "ur3", str(out), "--samples", "30", "--force"]) == 0
    assert (out / "j1.csv").read_bytes() != before


@pytest.mark.parametrize("command", ["identify", "plan", "simulate"])
def test_a_fifo_named_as_a_urdf_is_refused_at_once(capsys, tmp_path, command):
    fifo = tmp_path / "robot.urdf"
    os.mkfifo(fifo)
    argv = [command, str(fifo)] + ([str(tmp_path / "out")] if command == "simulate" else [])
    err = _refused(capsys, *argv)
    assert "robot.urdf: not a regular file" in err


def test_joint_types_pppppp_on_the_ur3_answers_at_once(capsys, ur3_folder):
    """Every revolute arc typed prismatic: refused from the geometric fit, naming the
    file and the flag (it ran the refinement for minutes before)."""
    err = _refused(capsys, "identify", str(ur3_folder), "--joint-types", "PPPPPP")
    assert "j1.csv: points lie on an arc (radius" in err
    assert "is this joint revolute, not prismatic? (--joint-types)" in err


@pytest.mark.parametrize("noise", [5e-5, 2e-3])
def test_a_short_noisy_prismatic_sweep_is_still_a_line(noise):
    """Noise is not curvature: a 40 mm prismatic sweep with up to 2 mm noise (5 % of its
    travel off the line) fits a circle no better than a line, and is identified."""
    from dhscope.identify.io.recording import JointRecording, Recording

    rng = np.random.default_rng(11)
    travel = np.linspace(0.0, 0.04, 300)
    line = np.array([0.5, 0.2, 0.3]) + np.outer(travel, [0.0, 0.6, 0.8])
    arc = np.linspace(0.0, 1.5, 300)
    circle = np.column_stack([0.3 * np.cos(arc), 0.3 * np.sin(arc), 0 * arc])
    rec = Recording(
        joints=(
            JointRecording(points=circle + rng.normal(0, 5e-5, circle.shape), source="j1.csv"),
            JointRecording(points=line + rng.normal(0, noise, line.shape), source="j2.csv"),
        )
    )
    ident = identify(rec, "RP", GEOMETRIC, home=np.zeros(2))
    np.testing.assert_allclose(abs(ident.axes[1].direction @ [0.0, 0.6, 0.8]), 1.0, atol=0.05)


@pytest.mark.parametrize("where", ["alone", "in a folder"])
def test_a_fifo_as_a_recording_is_refused_without_opening_it(capsys, tmp_path, where):
    """Whether a path is a ROS bag or a tracker export is read from its first bytes: a
    FIFO is never opened for that (its open blocks until a writer comes, for ever)."""
    if where == "alone":
        fifo = source = tmp_path / "take.csv"
    else:
        source = tmp_path / "takes"
        source.mkdir()
        fifo = source / "j1.csv"
    os.mkfifo(fifo)
    with no_hang(f"a FIFO {where}"):
        code = main(["identify", str(source), "--no-refine"])
    err = capsys.readouterr().err
    assert code == 2
    assert str(source) in err and len(err.strip().splitlines()) == 1

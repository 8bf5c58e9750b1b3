"""app.sessions: round trips, atomic writes, path rules, and hostile files refused in one line."""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

import dhscope.app.sessions as sessions
from dhscope.app.sessions import (
    MAX_SESSION_BYTES,
    EmbeddedRecording,
    Session,
    SimulationSettings,
    embed_recording,
    load_session,
    save_session,
    session_conventions,
    session_recording,
)
from dhscope.identify.errors import InputError
from dhscope.identify.geometry.conventions import RECOMMENDED, resolve_conventions
from dhscope.identify.io.robots import bundled_robot_names
from tests.hang_guard import no_hang
from tests.synthetic import SCARA, sweep

REPO = Path(__file__).resolve().parents[1]
ROBOT = "ur3" if "ur3" in bundled_robot_names() else bundled_robot_names()[0]


def embedded_session(**changes: object) -> Session:
    """A session with every kind of field set to something not default."""
    rng = np.random.default_rng(3)
    recordings = tuple(
        EmbeddedRecording(f"j{i}.csv", rng.normal(0.0, 0.3, (40, 3)), f"joint_{i}")
        for i in range(1, 5)
    )
    fields = {
        "recordings": recordings,
        "joint_types": "RRPR",
        # As the viewer makes them from what people type: -90 deg, 123.4 mm.
        "home": (0.0, math.radians(-90.0), 123.4 / 1000, math.radians(37.5)),
        "tracked_offsets": ((3, (100 / 1000, 0.0, -12.5 / 1000)),),
        "units": "mm",
        "preset": "recommended",
        "overrides": (
            ("parallel_origin", "paper"),
            ("angle_tolerance", math.radians(0.3)),
            ("distance_tolerance", 0.2 / 1000),
            ("copy_previous_x", True),
        ),
        "simulation": SimulationSettings(samples=321, noise=0.02 / 1000, seed=42, ranges="limits"),
        "name": "scara demo",
        "description": "Two lines:\nthe SCARA, embedded.",
        "dh_convention": "modified",
    }
    fields.update(changes)
    return Session(**fields)  # type: ignore[arg-type]


def one_line_error(excinfo: pytest.ExceptionInfo[InputError], label: str) -> str:
    message = str(excinfo.value)
    assert "\n" not in message, message
    assert label in message, message
    return message


# --------------------------------------------------------------------------- round trips


def test_round_trip_embedded(tmp_path: Path) -> None:
    session = embedded_session()
    path = save_session(session, "scara demo", sessions_dir=tmp_path / "sessions")
    assert path == tmp_path / "sessions" / "scara demo.yaml"
    loaded = load_session(path)
    assert loaded == session
    assert session_conventions(loaded) == session_conventions(session)
    assert session_conventions(loaded).parallel_origin == "paper"


def test_file_is_for_people(tmp_path: Path) -> None:
    session = embedded_session(overrides=())
    text = save_session(session, tmp_path / "s.yaml").read_text(encoding="utf-8")
    doc = yaml.safe_load(text)
    assert doc["home_deg_mm"] == [0.0, -90.0, 123.4, 37.5]  # degrees for R, mm for P
    assert doc["tracked_offsets_mm"] == {3: [100.0, 0.0, -12.5]}
    assert doc["simulation"]["noise_mm"] == 0.02
    conv = doc["conventions"]
    assert conv["angle_tolerance_deg"] == 0.5 and conv["distance_tolerance_mm"] == 0.5
    # Every convention is written, labelled.
    names = {f for f in RECOMMENDED.__dataclass_fields__ if f != "preset"}
    written = {k.removesuffix("_deg").removesuffix("_mm") for k in conv if k != "preset"}
    assert written == names
    assert "points_m: |" in text  # points as a literal block of x y z lines
    assert "&" not in text.replace("&#", "") and "*id" not in text  # no anchors or aliases


def test_dh_convention_is_saved_and_older_files_open_as_standard(tmp_path: Path) -> None:
    path = save_session(embedded_session(), tmp_path / "s.yaml")
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    assert doc["dh_convention"] == "modified"
    assert load_session(path).dh_convention == "modified"
    # A file written before the switch was saved has no such key: standard.
    del doc["dh_convention"]
    older = yaml.safe_dump(doc).encode()
    assert load_session(older, name="older.yaml").dh_convention == "standard"
    assert embedded_session(dh_convention="standard") == load_session(older, name="older.yaml")
    # Standard, the default, is not written: such a file is what older versions wrote.
    standard = save_session(embedded_session(dh_convention="standard"), tmp_path / "std.yaml")
    assert "dh_convention" not in yaml.safe_load(standard.read_text(encoding="utf-8"))
    with pytest.raises(InputError) as excinfo:
        load_session(_with("dh_convention", "craig"), name="bad.yaml")
    message = one_line_error(excinfo, "bad.yaml")
    assert "dh_convention" in message and "standard" in message and "modified" in message


def test_round_trip_files(tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir()
    rec = sweep(SCARA, np.array([0.4, -0.6, 0.03, 0.2]), np.array([0.05, 0.02, 0.0]))
    files = []
    for i, joint in enumerate(rec.joints, start=1):
        path = data / f"j{i}.csv"
        np.savetxt(path, joint.points, delimiter=",")
        files.append(path)
    urdf = data / "robot.urdf"
    urdf.write_text("<robot name='x'/>", encoding="utf-8")
    nominal = data / "nominal.yaml"
    nominal.write_text("joint_types: RRPR\n", encoding="utf-8")
    session = Session(
        urdf_path=urdf,
        recording_paths=tuple(files),
        joint_types="RRPR",
        units="m",
        nominal_file=nominal,
        preset="paper",
        overrides=(("circle_fit", "geometric"),),
    )
    path = save_session(session, tmp_path / "session.yaml")
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    assert doc["source"]["recording_files"] == [f"data/j{i}.csv" for i in range(1, 5)]
    assert doc["source"]["urdf"] == "data/robot.urdf"
    loaded = load_session(path)
    assert loaded == replace(session, name="session")  # the name defaults to the stem
    recording = session_recording(loaded)
    assert recording is not None and recording.n_joints == 4
    assert np.allclose(recording.joints[2].points, rec.joints[2].points, atol=1e-12)


def test_round_trip_robot_and_urdf_text(tmp_path: Path) -> None:
    robot = Session(robot=ROBOT, overrides=(("parallel_origin", "paper"),), name="r")
    assert load_session(save_session(robot, "robot", sessions_dir=tmp_path)) == robot
    urdf = Session(
        urdf_text="<robot name='r'>\n  <link name='a'/>\n</robot>\n",
        urdf_name="r.urdf",
        simulation=SimulationSettings(samples=50, noise=0.0, seed=7),
    )
    path = save_session(urdf, "urdf", sessions_dir=tmp_path)
    # An embedded-only session needs no folder: it loads from an upload as well.
    assert load_session(path.read_bytes(), name="upload.yaml") == replace(urdf, name="upload")
    assert load_session(path) == replace(urdf, name="urdf")


def test_conventions_follow_the_nominal_like_the_cli() -> None:
    with_robot = Session(robot=ROBOT)
    assert session_conventions(with_robot) == resolve_conventions("recommended", has_nominal=True)
    measured_only = embedded_session(overrides=())
    assert session_conventions(measured_only) == RECOMMENDED
    # An override equal to the preset's value is not an override.
    same = Session(robot=ROBOT, overrides=(("sign_rule", "nominal"),))
    assert same.overrides == ()


def test_embed_recording_of_uploads() -> None:
    rec = sweep(SCARA, np.zeros(4), np.array([0.05, 0.0, 0.0]), samples=20)
    embedded = embed_recording(rec)
    assert [r.file_name for r in embedded] == ["j1", "j2", "j3", "j4"]
    session = Session(recordings=embedded, joint_types="RRPR")
    back = session_recording(session)
    assert back is not None and back.unit == "m"
    for a, b in zip(back.joints, rec.joints, strict=True):
        assert np.array_equal(a.points, b.points)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.floats(min_value=-10.0, max_value=10.0, allow_nan=False, allow_subnormal=False),
        min_size=2,
        max_size=2,
    ),
    st.floats(min_value=1e-6, max_value=0.1),
)
def test_round_trip_keeps_any_values(home: list[float], tolerance: float) -> None:
    # Degrees and millimetres in the file, yet the same floats after loading, or (for
    # floats no decimal maps back to exactly) the next float.
    session = Session(
        robot=ROBOT,
        joint_types="RP",
        home=tuple(home),
        tracked_offsets=((1, (home[0], tolerance, -tolerance)),),
        overrides=(("angle_tolerance", tolerance), ("distance_tolerance", tolerance)),
    )
    with tempfile.TemporaryDirectory() as folder:
        loaded = load_session(save_session(session, Path(folder) / "s.yaml"))
    close = {"rtol": 2.5e-16, "atol": 0.0}
    assert loaded.home is not None and session.home is not None
    assert np.allclose(loaded.home, session.home, **close)
    assert loaded.tracked_offsets is not None and session.tracked_offsets is not None
    assert np.allclose(loaded.tracked_offsets[0][1], session.tracked_offsets[0][1], **close)
    # (An override equal to the preset's value is dropped from both.)
    assert [k for k, _ in loaded.overrides] == [k for k, _ in session.overrides]
    assert np.allclose([v for _, v in loaded.overrides], tolerance, **close)
    same = {"home": session.home, "tracked_offsets": session.tracked_offsets, "name": "s"}
    assert replace(loaded, overrides=session.overrides, **same) == replace(session, name="s")


@pytest.mark.parametrize(
    "typed", [(0.5, 0.5), (-90.0, 123.4), (37.25, 0.05), (179.999, 1e-3), (0.1, 2000.0)]
)
def test_round_trip_is_exact_for_typed_values(typed: tuple[float, float]) -> None:
    # What people type in degrees and mm, converted to SI, comes back bit for bit.
    deg, mm = typed
    session = Session(
        robot=ROBOT,
        joint_types="RP",
        home=(math.radians(deg), mm / 1000),
        overrides=(("angle_tolerance", math.radians(abs(deg))), ("distance_tolerance", mm / 1000)),
        name="s",
    )
    with tempfile.TemporaryDirectory() as folder:
        path = save_session(session, Path(folder) / "s.yaml")
        assert yaml.safe_load(path.read_text(encoding="utf-8"))["home_deg_mm"] == [deg, mm]
        assert load_session(path) == session


# --------------------------------------------------------------------------- atomic writes


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_failed_dump_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = save_session(embedded_session(), "s", sessions_dir=tmp_path)
    before = path.read_bytes()

    def half_then_fail(data: object, stream, **kwargs: object) -> None:  # type: ignore[no-untyped-def]
        stream.write("dhscope_session: 1\nsource:\n  embedded_recordings:\n  - file_na")
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(sessions.yaml, "dump", half_then_fail)
    with pytest.raises(RuntimeError, match="disk on fire"):
        save_session(embedded_session(name="new"), "s", sessions_dir=tmp_path)
    assert path.read_bytes() == before
    assert _leftovers(tmp_path) == []
    assert load_session(path) == embedded_session()


def test_failed_rename_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = save_session(embedded_session(), "s", sessions_dir=tmp_path)
    before = path.read_bytes()

    def refuse(src: object, dst: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(sessions.os, "replace", refuse)
    with pytest.raises(OSError, match="No space"):
        save_session(embedded_session(name="new"), "s", sessions_dir=tmp_path)
    assert path.read_bytes() == before
    assert _leftovers(tmp_path) == []


def test_too_big_to_load_is_never_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = save_session(Session(robot=ROBOT), "s", sessions_dir=tmp_path)
    before = path.read_bytes()
    monkeypatch.setattr(sessions, "MAX_SESSION_BYTES", 4096)
    with pytest.raises(InputError, match="beside the session") as excinfo:
        save_session(embedded_session(), "s", sessions_dir=tmp_path)
    one_line_error(excinfo, "s.yaml")
    assert path.read_bytes() == before
    assert _leftovers(tmp_path) == []


def test_saved_file_is_readable_by_others(tmp_path: Path) -> None:
    path = save_session(Session(robot=ROBOT), "s", sessions_dir=tmp_path)
    assert path.stat().st_mode & 0o777 == 0o644


# --------------------------------------------------------------------------- names and paths


@pytest.mark.parametrize(
    "name",
    [
        "../x",
        "../../etc/passwd",
        "/tmp/x",
        "a/b",
        "a\\b",
        "x\x00y",
        "..",
        ".hidden",
        "-rf",
        "trailing.",
        "CON",
        "nul.txt",
        "lpt1",
        "",
        "   ",
        " spaced ",  # refused, not trimmed: names are never changed
        "trailing ",
        "a" * 101,
        "x:y",
        "x*y",
        "what?",
        "<b>",
        "tab\there",
        "new\nline",
    ],
)
def test_unsafe_names_are_refused(name: str, tmp_path: Path) -> None:
    sessions_dir = tmp_path / "deep" / "sessions"
    with pytest.raises(InputError) as excinfo:
        save_session(Session(robot=ROBOT), name, sessions_dir=sessions_dir)
    one_line_error(excinfo, "session name")
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert written == []


@pytest.mark.parametrize(
    ("name", "file"),
    [
        ("ur3 parallel", "ur3 parallel.yaml"),
        ("ur3-parallel.yaml", "ur3-parallel.yaml"),
        ("run_2.v1", "run_2.v1.yaml"),
        ("sessão", "sessão.yaml"),
    ],
)
def test_safe_names_are_saved_in_the_sessions_folder(name: str, file: str, tmp_path: Path) -> None:
    path = save_session(Session(robot=ROBOT), name, sessions_dir=tmp_path / "sessions")
    assert path == tmp_path / "sessions" / file
    assert path.is_file()


def _session_text(source: dict) -> str:
    return yaml.safe_dump({"dhscope_session": 1, "source": source, "joint_types": "R"})


@pytest.mark.parametrize(
    "reference",
    ["../outside.csv", "/etc/passwd", "~/x.csv", "C:/x.csv", "sub/../../outside.csv", "link.csv"],
)
def test_paths_may_not_leave_the_session_folder(reference: str, tmp_path: Path) -> None:
    folder = tmp_path / "sessions"
    folder.mkdir()
    (tmp_path / "outside.csv").write_text("0,0,0\n1,0,0\n0,1,0\n", encoding="utf-8")
    (folder / "link.csv").symlink_to(tmp_path / "outside.csv")
    path = folder / "evil.yaml"
    path.write_text(_session_text({"recording_files": [reference]}), encoding="utf-8")
    with pytest.raises(InputError) as excinfo:
        load_session(path)
    message = one_line_error(excinfo, "evil.yaml")
    assert "recording_files" in message


def test_other_path_fields_follow_the_same_rule(tmp_path: Path) -> None:
    path = tmp_path / "evil.yaml"
    for key, doc in [
        ("source.urdf", {"dhscope_session": 1, "source": {"urdf": "../x.urdf"}}),
        (
            "nominal_file",
            {"dhscope_session": 1, "source": {"robot": ROBOT}, "nominal_file": "/etc/hosts"},
        ),
    ]:
        path.write_text(yaml.safe_dump(doc), encoding="utf-8")
        with pytest.raises(InputError, match=key) as excinfo:
            load_session(path)
        one_line_error(excinfo, "evil.yaml")


def test_uploads_may_not_refer_to_files(tmp_path: Path) -> None:
    (tmp_path / "j1.csv").write_text("0,0,0\n1,0,0\n0,1,0\n", encoding="utf-8")
    data = _session_text({"recording_files": ["j1.csv"]}).encode()
    with pytest.raises(InputError, match="embed") as excinfo:
        load_session(data, name="upload.yaml")
    one_line_error(excinfo, "upload.yaml")


def test_saving_refuses_files_outside_the_destination(tmp_path: Path) -> None:
    outside = tmp_path / "data" / "j1.csv"
    outside.parent.mkdir()
    outside.write_text("0,0,0\n1,0,0\n0,1,0\n", encoding="utf-8")
    (tmp_path / "sessions").mkdir()
    with pytest.raises(InputError, match="outside the session's folder"):
        save_session(Session(recording_paths=(outside,)), tmp_path / "sessions" / "s.yaml")
    assert list((tmp_path / "sessions").iterdir()) == []


def test_missing_file_is_named(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(_session_text({"recording_files": ["gone.csv"]}), encoding="utf-8")
    with pytest.raises(InputError, match=r"gone\.csv.*does not exist"):
        load_session(path)


# --------------------------------------------------------------------------- hostile files


BILLION_LAUGHS = """\
dhscope_session: 1
a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]
b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]
e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]
f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]
g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]
h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g]
i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h]
source: {robot: *i}
"""


def _valid_doc() -> dict:
    text = yaml.safe_dump(
        {
            "dhscope_session": 1,
            "source": {
                "embedded_recordings": [
                    {"file_name": "j1.csv", "samples": 3, "points_m": "0 0 0\n1 0 0\n0 1 0\n"}
                ]
            },
            "joint_types": "R",
            "home_deg_mm": [10],
        }
    )
    return yaml.safe_load(text)


def _with(path: str, value: object, *more: tuple[str, object]) -> bytes:
    """The valid document with ``path`` (dotted; list indices as numbers) set to ``value``."""
    doc = _valid_doc()
    for where, what in ((path, value), *more):
        keys = where.split(".")
        node = doc
        for key in keys[:-1]:
            node = node[int(key)] if isinstance(node, list) else node[key]
        if isinstance(node, list):
            node[int(keys[-1])] = what
        else:
            node[keys[-1]] = what
    return yaml.safe_dump(doc).encode()


HOSTILE = {
    "python object": b"dhscope_session: 1\nsource: !!python/object/apply:os.system ['echo x']\n",
    "python name": b"dhscope_session: 1\nsource:\n  robot: !!python/name:os.system ''\n",
    "python tuple": b"dhscope_session: !!python/tuple [1]\n",
    "billion laughs": BILLION_LAUGHS.encode(),
    "self alias": b"dhscope_session: 1\nsource: &s {robot: ur3, x: *s}\n",
    "deep nesting": b"dhscope_session: 1\nsource: " + b"[" * 50_000 + b"]" * 50_000 + b"\n",
    "deep blocks": b"dhscope_session: 1\n"
    + b"".join(b" " * k + b"k:\n" for k in range(1500))
    + b" " * 1500
    + b"x\n",
    "not yaml": b"dhscope_session: 1\nsource: {robot: [unclosed\n",
    "not utf-8": b"dhscope_session: 1\nname: \xff\xfe\n",
    "empty": b"",
    "a list": b"- 1\n- 2\n",
    "no marker": b"source: {robot: ur3}\n",
    "other version": b"dhscope_session: 2\nsource: {robot: ur3}\n",
    "huge int": b"dhscope_session: " + b"9" * 5000 + b"\n",
    "unknown key": _with("colour", "red"),
    "unknown source": _with("source.shell", "rm -rf /"),
    "NaN home": _with("home_deg_mm", [float("nan")]),
    "inf home": _with("home_deg_mm", [float("inf")]),
    "bool home": _with("home_deg_mm", [True]),
    "text home": _with("home_deg_mm", ["10 deg"]),
    "home count": _with("home_deg_mm", [1, 2]),
    "joint types": _with("joint_types", "RXR"),
    "joint types type": _with("joint_types", 5),
    "units": _with("units", "km"),
    "dh convention": _with("dh_convention", "craig"),
    "dh convention type": _with("dh_convention", True),
    "sign rule": _with("conventions", {"sign_rule": "bogus"}),
    "preset": _with("conventions", {"preset": "custom"}),
    "tolerance": _with("conventions", {"angle_tolerance_deg": -1}),
    "tolerance nan": _with("conventions", {"distance_tolerance_mm": float("nan")}),
    "bool convention": _with("conventions", {"copy_previous_x": "yes please"}),
    "samples": _with("simulation", {"samples": 2}),
    "seed": _with("simulation", {"seed": -1}),
    "seed bool": _with("simulation", {"seed": True}),
    "noise": _with("simulation", {"noise_mm": 1e6}),
    "offset joint": _with("tracked_offsets_mm", {9: [0, 0, 0]}),
    "offset shape": _with("tracked_offsets_mm", {1: [0, 0]}),
    "points count": _with("source.embedded_recordings.0.samples", 4),
    "points nan": _with("source.embedded_recordings.0.points_m", "0 0 0\nnan 0 0\n0 1 0\n"),
    "points shape": _with("source.embedded_recordings.0.points_m", "0 0\n1 0 0\n0 1 0\n"),
    "points text": _with("source.embedded_recordings.0.points_m", "0 0 0\n1 x 0\n0 1 0\n"),
    "points type": _with("source.embedded_recordings.0.points_m", [[0, 0, 0]]),
    "file name path": _with("source.embedded_recordings.0.file_name", "../../etc/passwd"),
    "recording count": _with("joint_types", "RR", ("home_deg_mm", [10, 20])),
    "robot name": _with("source", {"robot": "../ur3"}),
    "unknown robot": _with("source", {"robot": "hal9000"}),
    "two sources": _with("source", {"robot": "ur3", "urdf_text": "<robot/>"}),
    "no source": _with("source", {}),
    "control chars": _with("name", "evil\x1b[2Jname"),
    "date": _with("name", yaml.safe_load("2024-01-01")),
    "binary": b"dhscope_session: 1\nname: !!binary aGVsbG8=\nsource: {robot: ur3}\n",
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_files_are_refused_in_one_line(case: str, tmp_path: Path) -> None:
    data = HOSTILE[case]
    with pytest.raises(InputError) as excinfo, no_hang(f"loading the {case} session"):
        load_session(data, name=f"{case}.yaml")
    one_line_error(excinfo, f"{case}.yaml")
    # Same through a file: the message names the path.
    path = tmp_path / "hostile.yaml"
    path.write_bytes(data)
    with pytest.raises(InputError) as excinfo:
        load_session(path)
    one_line_error(excinfo, str(path))


def test_exponents_without_a_dot_are_numbers() -> None:
    # YAML 1.1 reads 1e-3 as text ("expected a number, got '1e-3'").
    data = _with("simulation", {"noise_mm": "NOISE"}).replace(b"NOISE", b"1e-3")
    session = load_session(data, name="e.yaml")
    assert session.simulation.noise == 1e-6


@pytest.mark.parametrize(
    ("block", "words"),
    [
        ({"samples": 1_000_000}, "simulation.samples = 1000000 is out of range"),
        ({"samples": sessions.MAX_SIMULATION_SAMPLES + 1}, "simulation.samples"),
        ({"seed": 2**31}, "simulation.seed"),
        ({"noise_mm": 10.5}, "simulation.noise_mm"),
    ],
)
def test_server_side_limits_are_the_browsers(block: dict, words: str) -> None:
    # A session asked for 1,000,000 samples a joint (26 s, 2.6 GB).
    with pytest.raises(InputError, match=words) as excinfo:
        load_session(_with("simulation", block), name="big.yaml")
    one_line_error(excinfo, "big.yaml")
    at_limit = {"samples": sessions.MAX_SIMULATION_SAMPLES, "seed": 2**31 - 1, "noise_mm": 10.0}
    assert load_session(_with("simulation", at_limit), name="ok.yaml").simulation.samples == (
        sessions.MAX_SIMULATION_SAMPLES
    )


def test_symlinks_out_of_the_folder_are_not_followed(tmp_path: Path) -> None:
    # A symlinked *.yaml in sessions/ was read and its first characters echoed.
    secret = tmp_path / "secret.txt"
    secret.write_text("SECRET-TOKEN-123: hunter2\n", encoding="utf-8")
    folder = tmp_path / "sessions"
    folder.mkdir()
    (folder / "evil.yaml").symlink_to(secret)
    with pytest.raises(InputError) as excinfo:
        load_session(folder / "evil.yaml")
    message = one_line_error(excinfo, "evil.yaml")
    assert "SECRET" not in message and "hunter2" not in message and "symlink" in message
    # A file that is not a session is refused without quoting it.
    (folder / "other.yaml").write_text("SECRET-TOKEN-123: hunter2\n", encoding="utf-8")
    with pytest.raises(InputError, match="not a dhscope session") as excinfo:
        load_session(folder / "other.yaml")
    assert "SECRET" not in str(excinfo.value)
    # A symlink that stays in the folder is fine.
    real = save_session(Session(robot=ROBOT), "real", sessions_dir=folder)
    (folder / "alias.yaml").symlink_to(real.name)
    assert load_session(folder / "alias.yaml").robot == ROBOT


def test_errors_name_the_line_and_the_field() -> None:
    text = b"dhscope_session: 1\nsource:\n  robot: ur3\nsimulation:\n  samples: 200\n  seed: lots\n"
    with pytest.raises(InputError) as excinfo:
        load_session(text, name="s.yaml")
    assert str(excinfo.value) == (
        "s.yaml: line 6: simulation.seed must be an integer, not text 'lots'"
    )


def test_the_valid_document_of_the_hostile_cases_loads() -> None:
    # The cases above are one change away from this: each fails for its own reason.
    session = load_session(yaml.safe_dump(_valid_doc()).encode(), name="ok.yaml")
    assert session.home == (math.radians(10),)


def test_huge_file_refused_before_reading(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "huge.yaml"
    with open(path, "wb") as f:
        f.truncate(MAX_SESSION_BYTES + 1)  # sparse: no 8 MiB actually written

    def no_open(*args: object, **kwargs: object) -> None:
        raise AssertionError("a file over the cap was opened")

    monkeypatch.setattr("builtins.open", no_open)
    with pytest.raises(InputError, match="at most") as excinfo:
        load_session(path)
    one_line_error(excinfo, "huge.yaml")


def test_huge_upload_refused() -> None:
    with pytest.raises(InputError, match="at most") as excinfo:
        load_session(b" " * (MAX_SESSION_BYTES + 1), name="big.yaml")
    one_line_error(excinfo, "big.yaml")


def test_special_files_are_refused(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)  # opening it would block forever
    with pytest.raises(InputError, match="not a regular file"):
        load_session(fifo)
    with pytest.raises(InputError, match="cannot read"):
        load_session(tmp_path / "missing.yaml")


# --------------------------------------------------------------------------- shipped sessions


SHIPPED = sorted((REPO / "sessions").glob("*.yaml"))


@pytest.mark.skipif(not SHIPPED, reason="no example sessions in sessions/ yet")
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_sessions_load(path: Path) -> None:
    session = load_session(path)
    assert session.name == path.stem
    assert session.description
    session_conventions(session)
    # Saving it again gives the same file: shipped files are in canonical form.
    with tempfile.TemporaryDirectory() as folder:
        again = save_session(session, Path(folder) / path.name)
        assert again.read_text(encoding="utf-8") == path.read_text(encoding="utf-8")


def test_ur3_parallel_session_is_the_parallel_origin_demo() -> None:
    path = REPO / "sessions" / "ur3-parallel.yaml"
    if not path.is_file():
        pytest.skip("sessions/ur3-parallel.yaml not shipped")
    conv = session_conventions(load_session(path))
    assert conv.parallel_origin == "paper" and conv.sign_rule == "nominal"

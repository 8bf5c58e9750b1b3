"""Tests of identify.readers: formats, folders, recording.yaml, units, refusals, real data.

Truth is independent of the reader: point sets are written here with ``repr`` (which
round-trips float64 exactly) and compared exactly; the paper's files are re-read with
the standard library's ``csv`` module.
"""

from __future__ import annotations

import csv
import importlib.util
import io
import os
from collections.abc import Callable
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dhscope.identify.errors import RecordingError
from dhscope.identify.io import readers
from dhscope.identify.io.readers import (
    MAX_ABS_COORDINATE,
    MAX_FILE_BYTES,
    decide_units,
    joint_files_in_folder,
    leading_repeats,
    parse_points,
    read_points_file,
    read_recording,
    recording_from_uploads,
)
from tests.hang_guard import no_hang

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data" / "faria2019"
ROBOT_JOINTS = {"ABB": 6, "COBRA": 4, "KUKA": 7, "MICO": 6, "SAWYER1": 7, "UR3": 6}
# --------------------------------------------------------------------------- helpers


def _refused(run: Callable[[], object], *, names: str, line: int | None = None) -> str:
    """Run, expect a one-line RecordingError naming ``names`` (and ``line N``); return it."""
    with pytest.raises(RecordingError) as caught:
        run()
    message = str(caught.value)
    assert "\n" not in message and "\r" not in message
    assert names in message, message
    if line is not None:
        assert f"line {line}:" in message, message
        assert caught.value.line == line
    return message


def _truth(n: int = 40, seed: int = 0, scale: float = 1.0) -> np.ndarray:
    """Distinct points of mixed magnitude and sign (m), exactly representable by repr."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-1.0, 1.0, (n, 3)) * scale
    points[::7] *= 1e-4  # small values, written in exponent notation by repr
    return points


def _rows(points: np.ndarray, n_columns: int) -> list[list[float]]:
    n = len(points)
    t = np.arange(n) * 0.05
    if n_columns == 3:
        table = points
    elif n_columns == 4:
        table = np.column_stack([t, points])
    else:
        quaternion = np.tile([0.5, -0.5, 0.5, 0.5], (n, 1))
        table = np.column_stack([t, points, quaternion])
    return table.tolist()


def _text(
    points: np.ndarray,
    n_columns: int = 3,
    separator: str = ",",
    *,
    header: str | None = None,
    newline: str = "\n",
    blank_lines: bool = False,
    bom: bool = False,
) -> str:
    lines = [separator.join(repr(v) for v in row) for row in _rows(points, n_columns)]
    if blank_lines:
        lines = ["", "   ", *lines[:3], "", "\t", *lines[3:], "", ""]
    if header is not None:
        lines.insert(2 if blank_lines else 0, header)
    return ("\ufeff" if bom else "") + newline.join(lines) + newline


def _flat(points: np.ndarray, separator: str = ", ") -> str:
    return separator.join(repr(float(v)) for v in points.ravel()) + "\n"


@pytest.fixture(params=["memfd", "stringio", "careful"])
def path_mode(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run a test through each parsing path: they must agree exactly."""
    if request.param == "memfd" and not readers._HAS_MEMFD:
        pytest.skip("no memfd_create or /proc/self/fd on this platform")
    if request.param == "stringio":
        monkeypatch.setattr(readers, "_HAS_MEMFD", False)
    if request.param == "careful":
        monkeypatch.setattr(readers, "_fast_table", lambda *args: None)
    return request.param


def _parse_all_ways(text: str, tmp_path: Path, name: str = "j1.csv") -> np.ndarray:
    """Parse text as str, as bytes and as a file; the three must agree; return one."""
    from_str = parse_points(text, name)
    from_bytes = parse_points(text.encode("utf-8"), name)
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8"))
    from_file = read_points_file(path)
    for other in (from_bytes, from_file):
        assert other.dtype == np.float64 and other.flags.c_contiguous
        np.testing.assert_array_equal(other, from_str)
    return from_str


def _write_joints(folder: Path, names: list[str], seed: int = 0) -> list[np.ndarray]:
    folder.mkdir(parents=True, exist_ok=True)
    truths = []
    for k, name in enumerate(names):
        truth = _truth(20, seed=seed + k)
        (folder / name).write_text(_text(truth))
        truths.append(truth)
    return truths


# --------------------------------------------------------------------------- row formats


@pytest.mark.parametrize("n_columns", [3, 4, 8])
@pytest.mark.parametrize("separator", [",", ";", "\t", "   ", ", ", " ; ", " \t "])
def test_columns_and_separators(
    n_columns: int, separator: str, tmp_path: Path, path_mode: str
) -> None:
    truth = _truth()
    parsed = _parse_all_ways(_text(truth, n_columns, separator), tmp_path)
    np.testing.assert_array_equal(parsed, truth)


@pytest.mark.parametrize(
    "decoration",
    [
        {"header": "x,y,z"},
        {"header": "# t x y z (s, m)"},
        {"newline": "\r\n"},
        {"newline": "\r"},
        {"blank_lines": True},
        {"bom": True},
        {"header": "time;x;y;z", "newline": "\r\n", "blank_lines": True, "bom": True},
    ],
    ids=["header", "comment-header", "crlf", "cr", "blank-lines", "bom", "all"],
)
@pytest.mark.parametrize("n_columns", [3, 4, 8])
def test_header_line_ends_blank_lines_bom(
    decoration: dict[str, object], n_columns: int, tmp_path: Path, path_mode: str
) -> None:
    truth = _truth(seed=3)
    separator = ";" if "time;x;y;z" in str(decoration.get("header")) else ","
    text = _text(truth, n_columns, separator, **decoration)  # type: ignore[arg-type]
    np.testing.assert_array_equal(_parse_all_ways(text, tmp_path), truth)


@pytest.mark.parametrize("separator", [", ", ",", " ", "\t", ";"])
def test_flat_line_of_triples(separator: str, tmp_path: Path, path_mode: str) -> None:
    truth_mm = _truth(30, seed=5, scale=800.0)
    parsed = _parse_all_ways(_flat(truth_mm, separator), tmp_path)
    np.testing.assert_array_equal(parsed, truth_mm)


def test_flat_line_with_header_and_blank_lines(tmp_path: Path, path_mode: str) -> None:
    truth_mm = _truth(10, seed=6, scale=500.0)
    text = "\n\nx y z (mm)\n\n" + _flat(truth_mm, " ") + "\n\n"
    np.testing.assert_array_equal(_parse_all_ways(text, tmp_path), truth_mm)


def test_flat_minimum_is_three_points() -> None:
    np.testing.assert_array_equal(
        parse_points("1 2 3 4 5 6 7 8 10", "f.txt"), [[1, 2, 3], [4, 5, 6], [7, 8, 10]]
    )


def test_number_spellings(path_mode: str) -> None:
    text = "+1,.5,5.\n-1E+2,2e-3,0\n3,4,1e2\n"
    np.testing.assert_array_equal(
        parse_points(text, "n.csv"), [[1, 0.5, 5], [-100, 0.002, 0], [3, 4, 100]]
    )


def test_whitespace_only_lines_in_a_comma_file(path_mode: str) -> None:
    text = "1,2,3\n   \n4,5,6\n\t\n7,8,10\n  \n"
    np.testing.assert_array_equal(parse_points(text, "w.csv"), [[1, 2, 3], [4, 5, 6], [7, 8, 10]])


def test_leading_repeats_are_kept(tmp_path: Path) -> None:
    truth = np.vstack([np.tile([0.1, 0.2, 0.3], (12, 1)), _truth(10, seed=9)])
    path = tmp_path / "j1.csv"
    path.write_text(_text(truth, 4))
    np.testing.assert_array_equal(read_points_file(path), truth)
    assert leading_repeats(truth) == 12
    recording = read_recording([path])
    assert len(recording.joints[0].points) == len(truth)
    assert "j1.csv: first 12 samples repeat the same point" in recording.notes


def test_no_repeat_note_when_the_second_sample_moves(tmp_path: Path) -> None:
    path = tmp_path / "j1.csv"
    path.write_text(_text(_truth()))
    assert read_recording([path]).notes == ()
    assert leading_repeats(_truth()) == 1
    assert leading_repeats(np.empty((0, 3))) == 0


def test_leading_repeats_longer_than_a_search_block() -> None:
    points = np.vstack([np.zeros((1000, 3)), _truth(5)])
    assert leading_repeats(points) == 1000


# --------------------------------------------------------------------------- refusals


@pytest.mark.parametrize(
    ("content", "line", "words"),
    [
        ("", None, "empty"),
        ("\n\n   \n\t\r\n", None, "empty"),
        ("x,y,z\n\n\n", 1, "no samples after the header"),
        ("1,2,3\n4,5,6\n7,abc,9\n1,1,1\n", 3, "non-numeric value 'abc' in column 2"),
        ("x,y,z\n1,2,3\nx,y,z\n4,5,6\n7,8,9\n", 3, "non-numeric value 'x'"),
        ("t,x,1\n1,2,3\n4,5,6\n7,8,9\n", 1, "non-numeric value 't'"),
        ("1,2,3\n\n4,nan,6\n7,8,9\n", 3, "not finite"),
        ("1,2,3\n4,5,6\n7,8,inf\n", 3, "not finite"),
        ("1,2,3\n4,5,6\n7,8,-1e400\n", 3, "not finite"),
        ("0.1,2,3,4\n0.2,5,6,NaN\n0.3,8,9,1\n", 2, "not finite"),
        ("1,2,3\n4,5,6\n7,8\n1,1,1\n", 3, "ragged"),
        ("1,2,3,4\n4,5,6,7\n\n7,8,9,1,2\n", 4, "ragged"),
        ("1 2 3\n4,5,6\n7 8 9\n", 2, "ragged"),
        ("1,2\n3,4\n5,6\n", 1, "2 columns per row"),
        ("x,y\n1,2,3,4,5\n3,4,5,6,7\n", 2, "5 columns per row"),
        ("1 2 3 4 5 6 7 8 9 10\n", 1, "multiple of 3"),
        ("1 2 3 4 5 6\n", 1, "at least 9 values"),
        ("1,2,3\n4,5,6\n1,2,3\n4,5,6\n", None, "only 2 distinct points"),
        ("1,2,3\n1,2,3\n1,2,3\n", None, "all 3 samples are the same point"),
        ("0.5,1,2,3\n", None, "only 1 sample"),
        ("0,5;1,2;3,3\n0,6;1,2;3,3\n0,7;1,2;3,4\n", 1, "decimal comma"),
        ("1,2,3,\n4,5,6,\n7,8,9,\n", 1, "empty value in column 4"),
        ("1,2,3\n4,5,6\n7,8,1_0\n", 3, "non-numeric value '1_0'"),
        ("1,2,3\n4,5,6\n7,8,\uff19\n", 3, "non-numeric value"),
        ('1,2,3\n4,5,6\n7,8,"9"\n', 3, "non-numeric value"),
        ("1,2,3\n4,5,6\n7,8,0x10\n", 3, "non-numeric value '0x10'"),
    ],
)
def test_refusals_name_file_and_line(
    content: str, line: int | None, words: str, tmp_path: Path, path_mode: str
) -> None:
    message = _refused(lambda: parse_points(content, "bad.csv"), names="bad.csv", line=line)
    assert words in message
    if line is None:
        assert "line " not in message
    path = tmp_path / "bad.csv"
    path.write_text(content)
    assert _refused(lambda: read_points_file(path), names=str(path), line=line).endswith(
        message.removeprefix("bad.csv")
    )


@pytest.mark.parametrize(
    ("content", "words"),
    [
        (b"1,2,3\n4,5\x00,6\n7,8,9\n", "NUL"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "NUL"),
        (b"1,2,3\n4,5,6\n\xff\xfe,1,2\n", "not UTF-8"),
        ("1,2,3\n4,5,6\n7,8,9\n".encode("utf-16"), "NUL"),
        ("x;y;z µ\n1;2;3\n4;5;6\n7;8;9\n".encode("latin-1"), "not UTF-8"),
    ],
)
def test_binary_is_refused(content: bytes, words: str, tmp_path: Path) -> None:
    assert words in _refused(lambda: parse_points(content, "blob.bin"), names="blob.bin")
    path = tmp_path / "blob.bin"
    path.write_bytes(content)
    assert words in _refused(lambda: read_points_file(path), names="blob.bin")


def test_nul_in_str_is_refused() -> None:
    assert "NUL" in _refused(lambda: parse_points("1,2,3\x00\n", "s.csv"), names="s.csv")


def test_non_utf8_error_gives_the_line() -> None:
    _refused(lambda: parse_points(b"1,2,3\n4,5,6\n\xe9,8,9\n", "l.csv"), names="l.csv", line=3)


def test_size_limit_for_bytes_and_str() -> None:
    data = b"1,2,3\n4,5,6\n7,8,9\n"
    assert len(parse_points(data, "ok.csv", max_bytes=len(data))) == 3
    message = _refused(lambda: parse_points(data, "big.csv", max_bytes=len(data) - 1), names="big")
    assert "limit" in message
    _refused(lambda: parse_points(data.decode(), "big.csv", max_bytes=5), names="big.csv")


def test_file_size_checked_before_reading(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "j1.csv"
    path.write_text("1,2,3\n4,5,6\n7,8,9\n")

    def no_open(*args: object, **kwargs: object) -> None:
        raise AssertionError("the file was opened although it is over the limit")

    monkeypatch.setattr(Path, "open", no_open)
    assert "limit" in _refused(lambda: read_points_file(path, max_bytes=10), names="j1.csv")


def test_default_limit_refuses_a_larger_file_unread(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "huge.csv"
    with path.open("wb") as handle:
        handle.truncate(MAX_FILE_BYTES + 1)  # sparse: no disk used

    def no_read(*args: object, **kwargs: object) -> None:
        raise AssertionError("the file was read although it is over the limit")

    monkeypatch.setattr(Path, "open", no_read)
    monkeypatch.setattr(Path, "read_bytes", no_read)
    assert "limit" in _refused(lambda: read_points_file(path), names="huge.csv")
    assert MAX_FILE_BYTES == 256 * 2**20


def test_size_limit_applies_to_folders_and_uploads(tmp_path: Path) -> None:
    _write_joints(tmp_path / "arm", ["j1.csv", "j2.csv"])
    _refused(lambda: read_recording([tmp_path / "arm"], max_bytes=50), names="j1.csv")
    _refused(
        lambda: recording_from_uploads([("j1.csv", b"1,2,3\n" * 20)], max_bytes=50),
        names="j1.csv",
    )


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs os.mkfifo")
def test_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "j1.csv"
    os.mkfifo(fifo)
    assert "regular file" in _refused(lambda: read_points_file(fifo), names="j1.csv")


def test_missing_paths(tmp_path: Path) -> None:
    missing = tmp_path / "nope"
    assert "does not exist" in _refused(lambda: read_recording([missing]), names="nope")
    assert "does not exist" in _refused(lambda: read_points_file(missing), names="nope")
    _refused(lambda: read_recording([missing / "j1.csv", missing / "j2.csv"]), names="nope")
    _refused(lambda: joint_files_in_folder(missing), names="nope")


def test_folder_given_as_a_file(tmp_path: Path) -> None:
    assert "folder" in _refused(lambda: read_points_file(tmp_path), names=str(tmp_path))


def test_folder_without_recordings(tmp_path: Path) -> None:
    (tmp_path / "README.md").write_text("nothing here")
    (tmp_path / "notes_j1.csv").write_text("1,2,3\n")
    message = _refused(lambda: read_recording([tmp_path]), names=str(tmp_path))
    assert "no joint recordings" in message


PATHOLOGICAL = {
    "long-token": "1" * 3_000_000 + "x\n",
    "newlines": "\n" * 5_000_000,
    "commas": "," * 3_000_000 + "\n",
    "long-header": "x" * 3_000_000 + "\n1,2,3\n",
    "flat-2": ("1 " * 1_000_000) + "\n",
    "flat-bad": "1," * 1_500_000 + "x\n",
    "exp": "1e" + "9" * 2_000_000 + ",1,2\n",
    "nan-end": "x,y,z\n" + "1,2,3\n4,5,6\n" * 200_000 + "7,8,nan\n",
    "ragged-end": "x,y,z\n" + "1,2,3\n\n  \n4,5,6\n" * 100_000 + "7,8\n",
}
"""Text that a careless parser answers slowly (backtracking, quadratic joins); all refused."""


@pytest.mark.parametrize("case", sorted(PATHOLOGICAL))
def test_pathological_inputs_are_refused_without_hanging(case: str) -> None:
    content = PATHOLOGICAL[case]
    with no_hang(f"parsing {case}"):
        _refused(lambda: parse_points(content.encode(), "evil.csv"), names="evil.csv")


def test_bad_last_line_of_a_long_file_is_named() -> None:
    n = 300_000
    content = "t,x,y,z\n" + "".join(f"{i},{i % 7},{i % 11},1.5\n" for i in range(n))
    content += "1,2,oops,4\n"
    message = _refused(lambda: parse_points(content, "long.csv"), names="long.csv", line=n + 2)
    assert "oops" in message


def test_long_values_are_shortened_in_messages() -> None:
    message = _refused(lambda: parse_points("1,2,3\n4,5," + "z" * 500 + "\n", "s.csv"), names="s")
    assert len(message) < 200


# --------------------------------------------------------------------------- hypothesis


_ALPHABET = st.sampled_from(
    [
        *"0123456789.-+eE,;\t \n\r\x0b\x0c\x1c\x85\xa0\u2028",
        "nan",
        "inf",
        "x",
        "\ufeff",
        "\x00",
        "é",
    ]
)


@pytest.mark.filterwarnings("error")
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_ALPHABET, max_size=200).map("".join))
def test_any_text_gives_points_or_one_line_error(text: str) -> None:
    try:
        points = parse_points(text.encode("utf-8"), "fuzz.csv")
    except RecordingError as error:
        assert "\n" not in str(error) and str(error).startswith("fuzz.csv")
        return
    assert points.ndim == 2 and points.shape[1] == 3 and points.dtype == np.float64
    assert np.isfinite(points).all()
    assert len(np.unique(points, axis=0)) >= 3


@pytest.mark.filterwarnings("error")
@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_any_bytes_give_points_or_one_line_error(data: bytes) -> None:
    try:
        parse_points(data, "fuzz.bin")
    except RecordingError as error:
        assert "\n" not in str(error) and str(error).startswith("fuzz.bin")


_FINITE = st.floats(-MAX_ABS_COORDINATE, MAX_ABS_COORDINATE, allow_nan=False, width=64)


@settings(max_examples=150, deadline=None)
@given(
    points=st.lists(st.tuples(_FINITE, _FINITE, _FINITE), min_size=3, max_size=30),
    n_columns=st.sampled_from([3, 4, 8]),
    separator=st.sampled_from([",", ";", "\t", " ", "  ", ", ", " ; "]),
    newline=st.sampled_from(["\n", "\r\n"]),
    header=st.sampled_from([None, "x,y,z", "t x y z"]),
    bom=st.booleans(),
)
def test_written_tables_read_back_exactly(
    points: list[tuple[float, float, float]],
    n_columns: int,
    separator: str,
    newline: str,
    header: str | None,
    bom: bool,
) -> None:
    truth = np.array(points, dtype=np.float64) + 0.0  # -0.0 -> 0.0: equal anyway
    if len(np.unique(truth, axis=0)) < 3:
        with pytest.raises(RecordingError):
            parse_points(_text(truth, n_columns, separator), "p.csv")
        return
    text = _text(truth, n_columns, separator, header=header, newline=newline, bom=bom)
    np.testing.assert_array_equal(parse_points(text.encode(), "p.csv"), truth)


@settings(max_examples=150, deadline=None)
@given(
    data=st.data(),
    n_rows=st.integers(3, 25),
    fault=st.sampled_from(["oops", "nan", "ragged"]),
    header=st.booleans(),
)
def test_error_line_numbers_with_mixed_line_ends(
    data: st.DataObject, n_rows: int, fault: str, header: bool
) -> None:
    truth = _truth(n_rows, seed=n_rows)
    rows = [",".join(repr(v) for v in row) for row in truth.tolist()]
    bad = data.draw(st.integers(0, n_rows - 1), label="bad row")
    rows[bad] = {"oops": "1,oops,3", "nan": "1,2,nan", "ragged": "1,2"}[fault]
    lines = (["x,y,z"] if header else []) + rows
    text = ""
    for line in lines:
        for _ in range(data.draw(st.integers(0, 2), label="blank lines")):
            text += data.draw(st.sampled_from(["", "  ", "\t"])) + "\n"
        text += line + data.draw(st.sampled_from(["\n", "\r\n", "\r"]), label="line end")
    expected = text.splitlines().index(rows[bad]) + 1
    for content in (text, text.encode()):
        _refused(lambda c=content: parse_points(c, "mixed.csv"), names="mixed.csv", line=expected)


# --------------------------------------------------------------------------- folders


def test_joint_order_is_numeric(tmp_path: Path) -> None:
    names = [f"j{k}.csv" for k in range(1, 13)]
    truths = _write_joints(tmp_path / "arm", names)
    files = joint_files_in_folder(tmp_path / "arm")
    assert [f.name for f in files] == names  # j10 after j9, not after j1
    recording = read_recording([tmp_path / "arm"])
    assert recording.n_joints == 12
    for joint, truth, k in zip(recording.joints, truths, range(1, 13), strict=True):
        np.testing.assert_array_equal(joint.points, truth)
        assert joint.name == f"j{k}"
        assert joint.source == str(tmp_path / "arm" / f"j{k}.csv")


@pytest.mark.parametrize(
    "names",
    [
        [f"joint{k}.log" for k in range(11)],
        [f"DH_J{k}.txt" for k in range(4)],
        ["J1.CSV", "j2.Txt", "J3.dat", "j4.LOG"],
        ["dh_j0.csv", "DH_j1.CSV", "Dh_J2.dat"],
        ["j01.csv", "j02.csv", "j3.csv"],
    ],
)
def test_families(names: list[str], tmp_path: Path) -> None:
    truths = _write_joints(tmp_path / "arm", names)
    (tmp_path / "arm" / "README.md").write_text("ignored")
    (tmp_path / "arm" / "j1.csv.bak").write_text("ignored")
    (tmp_path / "arm" / "plot_j1.png").write_bytes(b"\x89PNG")
    recording = read_recording([tmp_path / "arm"])
    assert [Path(j.source).name for j in recording.joints] == names
    for joint, truth in zip(recording.joints, truths, strict=True):
        np.testing.assert_array_equal(joint.points, truth)


def test_several_families_prefer_jn_and_say_so(tmp_path: Path) -> None:
    folder = tmp_path / "SAW"
    truths = _write_joints(folder, ["j1.csv", "j2.csv"], seed=0)
    _write_joints(folder, ["joint0.log", "joint1.log", "joint2.log"], seed=10)
    _write_joints(folder, ["DH_J0.txt"], seed=20)
    recording = read_recording([folder])
    assert recording.n_joints == 2
    np.testing.assert_array_equal(recording.joints[1].points, truths[1])
    note = next(n for n in recording.notes if "ignored" in n)
    assert "j1.csv..j2.csv" in note and "joint0.log..joint2.log" in note and "DH_J0.txt" in note


def test_joint_family_preferred_over_dh_j(tmp_path: Path) -> None:
    _write_joints(tmp_path / "a", ["DH_J0.txt", "DH_J1.txt", "joint0.log", "joint1.log"])
    assert [f.name for f in joint_files_in_folder(tmp_path / "a")] == ["joint0.log", "joint1.log"]


@pytest.mark.parametrize(
    ("names", "words"),
    [
        (["j1.csv", "j2.csv", "j4.csv"], "no file for joint 3 (j3.*) before j4.csv"),
        (["j1.csv", "j1.txt"], "both joint 1"),
        (["j01.csv", "j1.csv", "j2.csv"], "both joint 1"),
        (["j0.csv", "j1.csv"], "numbered from j1"),
        (["joint1.log", "joint2.log"], "no file for joint 1 (joint0.*)"),
    ],
)
def test_family_numbering_errors(names: list[str], words: str, tmp_path: Path) -> None:
    _write_joints(tmp_path / "arm", names)
    assert words in _refused(lambda: read_recording([tmp_path / "arm"]), names="arm")


def test_files_in_the_given_order(tmp_path: Path) -> None:
    a, b = _write_joints(tmp_path, ["a.csv", "b.txt"])
    recording = read_recording([tmp_path / "b.txt", str(tmp_path / "a.csv")])
    np.testing.assert_array_equal(recording.joints[0].points, b)
    np.testing.assert_array_equal(recording.joints[1].points, a)
    assert [j.name for j in recording.joints] == ["j1", "j2"]
    single = read_recording(str(tmp_path / "a.csv"))  # a lone str is one source
    np.testing.assert_array_equal(single.joints[0].points, a)


def test_source_mixing_is_refused(tmp_path: Path) -> None:
    _write_joints(tmp_path / "arm", ["j1.csv"])
    (tmp_path / "recording.yaml").write_text("joints: []\n")
    _refused(lambda: read_recording([tmp_path / "arm", tmp_path / "arm" / "j1.csv"]), names="arm")
    _refused(
        lambda: read_recording([tmp_path / "recording.yaml", tmp_path / "arm" / "j1.csv"]),
        names="recording.yaml",
    )
    assert "no recording given" in _refused(lambda: read_recording([]), names="")


# --------------------------------------------------------------------------- units


def test_auto_units_note_and_scaling(tmp_path: Path) -> None:
    assert decide_units([np.array([[812.1, 0.0, -3.0]])], "auto") == (
        "mm",
        "units: auto chose mm (largest coordinate 812.1)",
    )
    unit, note = decide_units([np.array([[0.5, -1.168236, 0.0]])], "auto")
    assert (unit, note) == ("m", "units: auto chose m (largest coordinate 1.168)")
    unit, note = decide_units([np.array([[7.0, 0.0, 0.0]])], "auto")
    assert unit == "m" and "uncertain" in note
    assert decide_units([np.array([[812.0, 0, 0]])], "m")[0] == "m"
    assert decide_units([np.array([[0.8, 0, 0]])], "mm")[0] == "mm"
    assert "units" in _refused(lambda: decide_units([np.ones((3, 3))], "km"), names="units")  # type: ignore[arg-type]


def test_one_unit_for_all_joints(tmp_path: Path) -> None:
    small = _truth(10, seed=1, scale=15.0)  # alone this would look like metres
    large = _truth(10, seed=2, scale=600.0)
    (tmp_path / "j1.csv").write_text(_text(small))
    (tmp_path / "j2.csv").write_text(_text(large, 4))
    recording = read_recording([tmp_path])
    assert recording.unit == "mm"
    assert recording.unit_note.startswith("units: auto chose mm")
    np.testing.assert_array_equal(recording.joints[0].points, small / 1000.0)
    np.testing.assert_array_equal(recording.joints[1].points, large / 1000.0)
    forced = read_recording([tmp_path], units="m")
    assert forced.unit == "m" and "given" in forced.unit_note
    np.testing.assert_array_equal(forced.joints[1].points, large)


def test_flat_mm_folder_reads_in_metres(tmp_path: Path) -> None:
    truth_mm = _truth(30, seed=4, scale=700.0)
    (tmp_path / "DH_J0.txt").write_text(_flat(truth_mm))
    (tmp_path / "DH_J1.txt").write_text(_flat(truth_mm[::-1]))
    recording = read_recording([tmp_path])
    assert recording.unit == "mm"
    np.testing.assert_array_equal(recording.joints[0].points, truth_mm / 1000.0)
    np.testing.assert_array_equal(recording.joints[1].points, truth_mm[::-1] / 1000.0)


# --------------------------------------------------------------------------- recording.yaml


_YAML = """\
# a simulated UR3 recording
joints:            # in joint order
  - {name: shoulder_pan_joint, type: R, home: 0.0, start: -1.57, end: 1.57, file: data/j1.csv}
  - name: shoulder_lift_joint
    type: r
    home: -1.5707963
    start: -2
    end: 0
    file: data/j2.csv
  - {name: slider, type: P, home: 0.1, file: data/j3.csv}
tracked_point: [0.1, 0.0, 0.0]
end_link: tool0
source: ur3
units: m
"""


def _yaml_folder(tmp_path: Path, text: str = _YAML) -> tuple[Path, list[np.ndarray]]:
    folder = tmp_path / "rec"
    truths = _write_joints(folder / "data", ["j1.csv", "j2.csv", "j3.csv"])
    (folder / "recording.yaml").write_text(text)
    return folder, truths


def test_yaml_recording(tmp_path: Path) -> None:
    folder, truths = _yaml_folder(tmp_path)
    _write_joints(folder, ["j1.csv"], seed=99)  # the yaml wins over files beside it
    for source in (folder, folder / "recording.yaml"):
        recording = read_recording([source])
        assert recording.n_joints == 3
        for joint, truth in zip(recording.joints, truths, strict=True):
            np.testing.assert_array_equal(joint.points, truth)
        assert [j.name for j in recording.joints] == [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "slider",
        ]
        assert recording.meta is not None
        assert [m.type for m in recording.meta] == ["R", "R", "P"]
        first, second, third = recording.meta
        assert (first.home, first.start, first.end, first.file) == (0.0, -1.57, 1.57, "data/j1.csv")
        assert (second.home, second.start, second.end) == (-1.5707963, -2.0, 0.0)
        assert (third.home, third.start, third.end) == (0.1, None, None)
        assert isinstance(recording.tracked_point, np.ndarray)
        np.testing.assert_array_equal(recording.tracked_point, [0.1, 0.0, 0.0])
        assert recording.end_link == "tool0"
        assert recording.robot == "ur3"
        assert recording.unit == "m" and "recording.yaml" in recording.unit_note


def test_yaml_minimal_with_defaults_and_notes(tmp_path: Path) -> None:
    text = (
        "joints:\n  - {type: R, file: data/j1.csv}\n"
        "  - {type: P, file: data/j2.csv, colour: red}\nextra: 1\n"
    )
    folder, _ = _yaml_folder(tmp_path, text)
    recording = read_recording([folder])
    assert recording.meta is not None and recording.meta[0].home == 0.0
    assert [j.name for j in recording.joints] == ["j1", "j2"]
    assert recording.tracked_point is None and recording.end_link is None
    assert recording.robot is None
    notes = " | ".join(recording.notes)
    assert "no home" in notes and "colour" in notes and "extra" in notes
    assert recording.unit_note.startswith("units: auto chose m")


def test_yaml_units_and_override(tmp_path: Path) -> None:
    folder = tmp_path / "rec"
    truth = _truth(10, seed=1, scale=3.0)  # auto would say m
    folder.mkdir()
    (folder / "a.csv").write_text(_text(truth))
    (folder / "recording.yaml").write_text("joints: [{type: R, file: a.csv}]\nunits: mm\n")
    recording = read_recording([folder])
    assert recording.unit == "mm"
    np.testing.assert_array_equal(recording.joints[0].points, truth / 1000.0)
    forced = read_recording([folder], units="m")
    assert forced.unit == "m" and "overrides units: mm" in forced.unit_note


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("- a\n- b\n", 1, "must be a mapping"),
        ("just text\n", 1, "must be a mapping"),
        ("", None, "must be a mapping"),
        ("source: ur3\n", None, "missing joints"),
        ("joints: []\n", 1, "joints is empty"),
        ("joints: {a: 1}\n", 1, "joints must be a list"),
        ("joints:\n  - name: a\n    type: R\n", 2, "no file"),
        ("joints:\n  - {type: R, file: ''}\n", 2, "no file"),
        ("joints:\n  - 3\n", 2, "must be a mapping like"),
        ("joints:\n  - {file: j1.csv}\n", 2, "type must be R"),
        ("joints:\n  - file: j1.csv\n    type: X\n", 3, "type must be R"),
        (
            "joints:\n  - {type: R, file: j1.csv}\n  - {type: R, file: j2.csv, home: .nan}\n",
            3,
            "finite",
        ),
        ("joints:\n  - type: R\n    file: j1.csv\n    start: .inf\n", 4, "finite"),
        ("joints:\n  - {type: R, file: j1.csv, end: '1.0'}\n", 2, "must be a number"),
        ("joints:\n  - {type: R, file: j1.csv, home: true}\n", 2, "must be a number"),
        ("joints:\n  - {type: R, file: j1.csv}\ntracked_point: [1, 2]\n", 3, "tracked_point"),
        ("joints:\n  - {type: R, file: j1.csv}\ntracked_point: [1, .nan, 2]\n", 3, "finite"),
        ("joints:\n  - {type: R, file: j1.csv}\nunits: inch\n", 3, "units must be m or mm"),
        ("joints:\n  - {type: R, file: j1.csv}\nend_link: [a]\n", 3, "end_link must be text"),
        ("joints:\n  - {type: R, file: /etc/passwd}\n", 2, "relative"),
        ("joints:\n  - {type: R, file: 'C:\\x\\j1.csv'}\n", 2, "relative"),
        ("joints:\n  - {type: R, file: ../outside.csv}\n", 2, "outside"),
        ("joints:\n  - {type: R, file: sub/../../x.csv}\n", 2, "outside"),
        ("joints:\n  - {type: R, file: '..\\\\x.csv'}\n", 2, "outside"),
        ("joints:\n  - {type: R, file: j9.csv}\n", 2, "does not exist"),
        ("joints:\n  - {type: R, file: j1.csv\n", 3, "not valid YAML"),
        ("joints: !!python/object/apply:os.system ['echo pwned']\n", 1, "not valid YAML"),
        ("joints:\n\t- x\n", 2, "not valid YAML"),
    ],
)
def test_yaml_refusals(text: str, line: int | None, words: str, tmp_path: Path) -> None:
    folder = tmp_path / "rec"
    _write_joints(folder, ["j1.csv", "j2.csv"])
    (folder / "recording.yaml").write_text(text)
    message = _refused(lambda: read_recording([folder]), names="recording.yaml", line=line)
    assert words in message


def test_yaml_symlink_out_of_the_folder_is_refused(tmp_path: Path) -> None:
    secret = tmp_path / "secret.csv"
    secret.write_text(_text(_truth()))
    folder = tmp_path / "rec"
    folder.mkdir()
    (folder / "j1.csv").symlink_to(secret)
    (folder / "recording.yaml").write_text("joints: [{type: R, file: j1.csv}]\n")
    assert "outside" in _refused(lambda: read_recording([folder]), names="recording.yaml")


def test_yaml_inner_dotdot_inside_the_folder_is_fine(tmp_path: Path) -> None:
    folder, truths = _yaml_folder(
        tmp_path, "joints: [{type: R, file: data/../data/./j2.csv}, {type: R, file: data/j3.csv}]\n"
    )
    recording = read_recording([folder])
    np.testing.assert_array_equal(recording.joints[0].points, truths[1])


def test_yaml_backslash_paths_are_opened_as_folders(tmp_path: Path) -> None:
    folder, truths = _yaml_folder(tmp_path, "joints: [{type: R, file: 'data\\j3.csv'}]\n")
    np.testing.assert_array_equal(read_recording([folder]).joints[0].points, truths[2])


def test_units_option_checked_before_reading(tmp_path: Path) -> None:
    bad = "km"
    _refused(lambda: read_recording([tmp_path / "missing"], units=bad), names="units")  # type: ignore[arg-type]
    _refused(lambda: recording_from_uploads([], units=bad), names="units")  # type: ignore[arg-type]


def test_yaml_too_large_or_too_deep(tmp_path: Path) -> None:
    folder = tmp_path / "rec"
    folder.mkdir()
    (folder / "recording.yaml").write_text("#" * (2**20 + 10) + "\n")
    assert "limit" in _refused(lambda: read_recording([folder]), names="recording.yaml")
    for deep in ("[" * 400_000 + "]" * 400_000, "{a: " * 200_000, "[" * 300 + "]" * 300):
        (folder / "recording.yaml").write_text("joints: " + deep + "\n")
        with no_hang(f"reading a {len(deep)}-character nesting"):
            _refused(lambda: read_recording([folder]), names="recording.yaml")
    (folder / "recording.yaml").write_text("joints: [[{a: [1]}]]\nx: '[[[['\n" + "#[\n" * 100)
    assert "must be a mapping like" in _refused(
        lambda: read_recording([folder]), names="recording.yaml", line=1
    )


def test_yaml_alias_bomb_is_cheap(tmp_path: Path) -> None:
    lines = ['a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for k in range(1, 9):
        prev = chr(ord("a") + k - 1)
        cur = chr(ord("a") + k)
        lines.append(f"{cur}: &{cur} [" + ", ".join([f"*{prev}"] * 9) + "]")
    lines.append("joints: *i")
    folder = tmp_path / "rec"
    folder.mkdir()
    (folder / "recording.yaml").write_text("\n".join(lines) + "\n")
    with no_hang("reading an alias bomb"):
        _refused(lambda: read_recording([folder]), names="recording.yaml")


# --------------------------------------------------------------------------- uploads


def test_uploads_in_name_order() -> None:
    truths = [_truth(15, seed=k) for k in range(11)]
    files = [(f"arm/j{k + 1}.csv", _text(t).encode()) for k, t in enumerate(truths)]
    recording = recording_from_uploads(list(reversed(files)))
    assert [j.source for j in recording.joints] == [f"j{k}.csv" for k in range(1, 12)]
    for joint, truth in zip(recording.joints, truths, strict=True):
        np.testing.assert_array_equal(joint.points, truth)


def test_uploads_several_families_and_repeats() -> None:
    moving = _truth(10)
    still = np.vstack([np.tile(moving[0], (5, 1)), moving])
    files = [
        ("joint0.log", _text(moving, 8).encode()),
        ("j1.csv", _text(still).encode()),
        ("C:\\data\\j2.csv", _text(moving).encode()),
    ]
    recording = recording_from_uploads(files)
    assert recording.n_joints == 2
    assert "upload: used j1.csv..j2.csv (2 files); ignored joint0.log" in recording.notes
    assert "j1.csv: first 6 samples repeat the same point" in recording.notes


def test_uploads_with_yaml() -> None:
    truths = [_truth(10, seed=k) for k in range(2)]
    files = [
        (
            "recording.yaml",
            b"joints:\n  - {type: R, file: a.csv}\n  - {type: P, file: sub/B.csv}\n",
        ),
        ("b.csv", _text(truths[1]).encode()),
        ("a.csv", _text(truths[0]).encode()),
    ]
    recording = recording_from_uploads(files)
    assert recording.meta is not None and [m.type for m in recording.meta] == ["R", "P"]
    np.testing.assert_array_equal(recording.joints[0].points, truths[0])
    np.testing.assert_array_equal(recording.joints[1].points, truths[1])
    files[2] = ("c.csv", files[2][1])
    message = _refused(lambda: recording_from_uploads(files), names="recording.yaml", line=2)
    assert "not uploaded" in message


def test_upload_refusals() -> None:
    ok = _text(_truth()).encode()
    _refused(lambda: recording_from_uploads([]), names="upload")
    _refused(lambda: recording_from_uploads([("data.csv", ok)]), names="upload")
    _refused(lambda: recording_from_uploads([("j1.csv", ok), ("x/j1.csv", ok)]), names="j1.csv")
    _refused(lambda: recording_from_uploads([("j1.csv", b"\x00\x01")]), names="j1.csv")
    _refused(
        lambda: recording_from_uploads([("j1.csv", b"1,2,3\n4,x,6\n7,8,9\n")]),
        names="j1.csv",
        line=2,
    )
    _refused(
        lambda: recording_from_uploads([("a.yaml", b"joints: []\n"), ("b.yml", b"")]),
        names="upload",
    )


# --------------------------------------------------------------------------- real data


@pytest.fixture
def faria() -> Path:
    if not DATA.is_dir():
        pytest.skip("needs ../shared/data/faria2019 (the paper's recordings)")
    return DATA


def _independent(path: Path) -> np.ndarray:
    """x, y, z of a paper file, read with the csv module (not the reader under test)."""
    delimiter = ";" if b";" in path.read_bytes()[:200] else ","
    with path.open(newline="") as handle:
        rows = [[float(v) for v in row] for row in csv.reader(handle, delimiter=delimiter) if row]
    table = np.array(rows)
    return table if table.shape[1] == 3 else table[:, 1:4]


@pytest.mark.shared
@pytest.mark.parametrize("robot", sorted(ROBOT_JOINTS))
def test_paper_recordings(robot: str, faria: Path) -> None:
    recording = read_recording([faria / robot])
    assert recording.n_joints == ROBOT_JOINTS[robot]
    assert recording.unit == "m" and recording.unit_note.startswith("units: auto chose m")
    for joint in recording.joints:
        path = Path(joint.source)
        assert path.name.startswith("j") and path.suffix == ".csv"
        numeric_lines = sum(1 for line in path.read_text().splitlines() if line.strip())
        assert len(joint.points) == numeric_lines
        np.testing.assert_array_equal(joint.points, _independent(path))


@pytest.mark.shared
def test_paper_leading_repeats_are_noted(faria: Path) -> None:
    sawyer = read_recording([faria / "SAWYER1"])
    for joint in sawyer.joints:
        count = leading_repeats(joint.points)
        assert count > 40
        assert f"{Path(joint.source).name}: first {count} samples repeat the same point" in (
            sawyer.notes
        )
    assert any("ignored joint0.log..joint6.log" in n for n in sawyer.notes)
    kuka = read_recording([faria / "KUKA"])
    assert "j1.csv: first 2 samples repeat the same point" in kuka.notes
    assert read_recording([faria / "UR3"]).notes == ()


@pytest.mark.shared
def test_sawyer_logs_match_csvs_at_printed_precision(faria: Path) -> None:
    """The jN.csv files are the jointK.log x, y, z printed with 5 significant digits."""
    folder = faria / "SAWYER1"
    logs = [folder / f"joint{k}.log" for k in range(7)]
    from_logs = read_recording(logs)
    from_csvs = read_recording([folder])
    for log, csv_joint in zip(from_logs.joints, from_csvs.joints, strict=True):
        assert log.points.shape == csv_joint.points.shape
        rounded = np.array([[float(f"{v:.5g}") for v in row] for row in log.points])
        np.testing.assert_array_equal(rounded, csv_joint.points)
        assert np.abs(log.points - csv_joint.points).max() <= 5e-5
        np.testing.assert_array_equal(log.points, _independent(Path(log.source)))


def _ur3_variants(clean: bytes) -> dict[str, bytes]:
    lf = clean.replace(b"\r\n", b"\n")
    rows = [line.split(b",") for line in lf.split(b"\n") if line]
    return {
        "semicolon.csv": lf.replace(b",", b";"),
        "tabs.txt": lf.replace(b",", b"\t"),
        "spaces.dat": lf.replace(b",", b"   "),
        "comma-space.csv": lf.replace(b",", b", "),
        "lf.csv": lf,
        "cr.csv": lf.replace(b"\n", b"\r"),
        "header.csv": b"t,x,y,z\r\n" + clean,
        "bom-blank.csv": b"\xef\xbb\xbf\n\n" + lf.replace(b"\n", b"\n\n") + b"\n \n",
        "xyz-only.csv": b"\n".join(b",".join(r[1:]) for r in rows) + b"\n",
    }


@pytest.mark.shared
def test_odd_variants_of_a_real_file_read_the_same(faria: Path, tmp_path: Path) -> None:
    source = faria / "UR3" / "j1.csv"
    clean = read_points_file(source)
    for name, content in _ur3_variants(source.read_bytes()).items():
        (tmp_path / name).write_bytes(content)
        np.testing.assert_array_equal(read_points_file(tmp_path / name), clean, err_msg=name)


@pytest.mark.shared
def test_real_file_as_a_flat_mm_line(faria: Path, tmp_path: Path) -> None:
    clean = read_points_file(faria / "UR3" / "j1.csv")
    path = tmp_path / "j1.txt"
    path.write_text(", ".join(repr(float(v) * 1000.0) for v in clean.ravel()))
    recording = read_recording([path])
    assert recording.unit == "mm" and "auto chose mm" in recording.unit_note
    np.testing.assert_allclose(recording.joints[0].points, clean, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------- benchmark


def test_benchmark_script_runs() -> None:
    spec = importlib.util.spec_from_file_location(
        "bench_parse", REPO / "tests" / "benchmarks" / "bench_parse.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = io.StringIO()
    with redirect_stdout(out):
        module.main(["--max-rows", "1000", "--repeats", "1"])
    printed = out.getvalue()
    assert "1,000 rows" in printed and "read_recording, 7 files" in printed

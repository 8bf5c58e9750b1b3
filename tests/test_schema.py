"""identify.schema, identify.yaml_safe and identify.recording_yaml: the shared YAML checks.

Truth: the numbers typed in the YAML text, and msgspec's own paths read back as the
field names a user sees in the file.
"""

from __future__ import annotations

from pathlib import Path

import msgspec
import numpy as np
import pytest

from dhscope.identify.errors import InputError, RecordingError
from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.recording_yaml import parse_recording_yaml
from dhscope.identify.io.schema import Finite, Vector3, convert
from dhscope.identify.io.yaml_safe import MAX_INT_DIGITS, load_yaml_nodes

POINTS = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n"


@pytest.mark.parametrize(
    ("text", "value"),
    [("1e-3", 1e-3), ("2E+1", 20.0), ("-1.5e2", -150.0), ("1.e5", 1e5), ("+3e0", 3.0)],
)
def test_exponents_without_a_dot_are_numbers(text: str, value: float) -> None:
    # YAML 1.1 reads 1e-3 (no dot) as text; people and YAML 1.2 mean a number.
    doc, _ = load_yaml_nodes(f"x: {text}\ny: '{text}'\n", "e.yaml")
    assert doc == {"x": value, "y": text}  # quoted, it stays text


def test_huge_integers_are_one_line_errors_with_the_line() -> None:
    # Python's int() raises ValueError past 4300 digits (a traceback before).
    with pytest.raises(InputError, match=r"e\.yaml: line 3: .*5000 digits") as caught:
        load_yaml_nodes("a: 1\nb: 2\nc: " + "9" * 5000 + "\n", "e.yaml")
    assert "\n" not in str(caught.value)
    assert load_yaml_nodes(f"a: {'9' * MAX_INT_DIGITS}\n", "ok.yaml")[0]["a"] == int(
        "9" * MAX_INT_DIGITS
    )


def test_recording_yaml_huge_integer_is_refused(tmp_path: Path) -> None:
    # The same 5000-digit integer in recording.yaml (a ValueError traceback).
    (tmp_path / "j1.csv").write_text(POINTS.replace(" ", ","))
    (tmp_path / "recording.yaml").write_text(
        "joints:\n  - {type: R, file: j1.csv, home: " + "9" * 5000 + "}\n"
    )
    with pytest.raises(RecordingError, match=r"recording\.yaml: line 2: .*digits"):
        read_recording([tmp_path])


def test_recording_yaml_numbers_and_notes() -> None:
    spec = parse_recording_yaml(
        "joints:\n  - {type: p, file: a.csv, home: 1e-3, colour: red}\n"
        "tracked_offsets: {1: [0.1, 0, 2E-2]}\nextra: 1\nunits: auto\n",
        "r.yaml",
    )
    assert spec.meta[0].type == "P" and spec.meta[0].home == 1e-3
    np.testing.assert_array_equal(spec.tracked_offsets[1], [0.1, 0.0, 0.02])
    assert spec.units is None
    assert spec.notes == [
        "r.yaml: ignored unknown keys: extra",
        "r.yaml: joint 1: ignored unknown keys: colour",
    ]


class _Inner(msgspec.Struct, forbid_unknown_fields=True):
    point: Vector3
    scale: Finite = 1.0


class _Outer(msgspec.Struct, forbid_unknown_fields=True):
    items: list[_Inner]
    by_joint: dict[int, Vector3] = {}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "items: [{point: [1, 2, 3]}, {point: [1, 2]}]",
            "line 1: items[1].point must have 3 values, not 2",
        ),
        (
            "items:\n  - point: [1, 2, 3]\n    scale: .nan\n",
            "line 3: items[0].scale must be finite, not nan",
        ),
        (
            "items:\n  - point: [1, 2, 3]\n    colour: red\n",
            "line 3: items[0]: unknown key 'colour' (known: point, scale)",
        ),
        (
            "items: []\nby_joint: {1: [0, 0, 0], 2: [0, x, 0]}\n",
            "line 2: by_joint[2][1] must be a number, not text 'x'",
        ),
        (
            "items: []\nby_joint: {one: [0, 0, 0]}\n",
            "line 2: by_joint: key text 'one' must be an integer",
        ),
        ("by_joint: {}\n", "missing items"),
        ("[1, 2]\n", "the file must be a mapping, not a list"),
    ],
)
def test_msgspec_paths_become_field_names_and_lines(text: str, message: str) -> None:
    doc, root = load_yaml_nodes(text, "f.yaml")
    with pytest.raises(InputError) as caught:
        convert(doc, _Outer, "f.yaml", root=root)
    assert str(caught.value).endswith(message), str(caught.value)
    assert str(caught.value).startswith("f.yaml: line ")

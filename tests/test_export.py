"""identify.export: every format is parsed back and compared with the identified table.

The tables come from real identifications (``identify_axes`` on the exact axes of
known chains, at a recording pose away from zero and with a base that is not the
identity), never from hand-written expected strings.
"""

from __future__ import annotations

import ast
import csv
import html
import io
import math
import re
import sys
import types
import unicodedata
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.export import (
    CSV_COLUMNS,
    HUMAN_DECIMALS,
    WARNING_MARKER,
    escape_markdown,
    rtb_snippet,
    table_csv,
    table_latex,
    table_markdown,
    table_yaml,
)
from dhscope.identify.forms.kinematics import end_pose, frame_poses
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.geometry.fits import JointAxis
from dhscope.identify.pipeline import Identification, identify_axes
from tests.synthetic import PUMA560, SCARA, STANFORD, pose

HUMAN_TOL = 0.51 * 10.0**-HUMAN_DECIMALS
"""Largest difference between a value and its rounding to the tables' decimals."""

BASE = pose(0.2, -0.1, 0.7, (0.3, -0.2, 0.15))
"""A base away from the identity, so that ``base`` is really exported."""

CHAINS = {
    "puma560": (PUMA560, np.radians([10, -20, 30, 15, -40, 25])),
    "stanford": (STANFORD, np.array([0.3, -0.2, 0.05, 0.4, -0.3, 0.2])),
    "scara": (SCARA, np.array([0.4, -0.6, 0.03, 0.2])),
}


def exact_axes(table: DHTable, home: np.ndarray) -> list[JointAxis]:
    """Joint axes of a chain at ``home``: axis i is z_{i-1}, through the foot of row i."""
    frames = frame_poses(table, home)
    axes = []
    for i, joint_type in enumerate(table.joint_types):
        foot = frames[i + 1][:3, 3] - table.rows[i].a * frames[i + 1][:3, 0]
        axes.append(JointAxis(joint_type, foot, frames[i][:3, 2].copy()))  # type: ignore[arg-type]
    return axes


def identification(name: str, *, with_nominal: bool = False) -> Identification:
    truth, home = CHAINS[name]
    truth = DHTable(truth.rows, truth.joint_types, BASE)
    return identify_axes(
        exact_axes(truth, home),
        resolve_conventions("recommended", has_nominal=with_nominal),
        home=home,
        nominal=truth if with_nominal else None,
    )


@pytest.fixture(params=sorted(CHAINS))
def ident(request: pytest.FixtureRequest) -> Identification:
    return identification(request.param)


def human(table: DHTable) -> np.ndarray:
    """(n, 4) in the tables' units: mm, deg, mm, deg."""
    arr = table.as_array().copy()
    arr[:, [0, 2]] *= 1000.0
    arr[:, [1, 3]] = np.degrees(arr[:, [1, 3]])
    return arr


def markdown_rows(text: str) -> list[list[str]]:
    """Cells of the body rows of the first GFM table in ``text`` (bold markers removed)."""
    lines = [ln for ln in text.splitlines() if ln.startswith("|")]
    assert re.fullmatch(r"\|( :?-+:? \|)+", lines[1]), lines[1]
    return [[c.strip().strip("*") for c in ln.strip("|").split(" | ")] for ln in lines[2:]]


def test_identifications_are_real_and_not_trivial(ident: Identification) -> None:
    # The fixture exercises what the exports must carry: a non-identity base and
    # both joint types (Stanford, SCARA) with non-zero parameters.
    assert not np.allclose(ident.table.base, np.eye(4))
    assert np.abs(ident.table.as_array()).max() > 0.1


# --------------------------------------------------------------------------- Markdown


def test_markdown_rows_values(ident: Identification) -> None:
    table = ident.table
    rows = markdown_rows(table_markdown(table))
    assert len(rows) == table.n
    for i, (cells, expected) in enumerate(zip(rows, human(table), strict=True), 1):
        assert cells[0] == str(i)
        assert cells[1] == table.joint_types[i - 1]
        assert np.allclose([float(c) for c in cells[2:6]], expected, atol=HUMAN_TOL, rtol=0)
        assert not any(c.startswith("-0.0") and float(c) == 0 for c in cells), cells


def test_markdown_header_has_units() -> None:
    header = table_markdown(identification("scara").table).splitlines()[0]
    for label in ("a (mm)", "alpha (deg)", "d (mm)", "theta (deg)"):
        assert label in header


def test_markdown_comparison_columns_and_fk_line() -> None:
    ident = identification("stanford", with_nominal=True)
    assert ident.comparison is not None
    text = table_markdown(ident.table, comparison=ident.comparison)
    rows = markdown_rows(text)
    nominal_rows = human(ident.comparison.nominal)
    for cells, row, nominal in zip(rows, human(ident.table), nominal_rows, strict=True):
        assert len(cells) == 10
        got = np.array([float(c) for c in cells[6:10]])
        expected = row - nominal
        expected[[1, 3]] = (expected[[1, 3]] + 180.0) % 360.0 - 180.0
        assert np.allclose(got, expected, atol=HUMAN_TOL, rtol=0)
    fk = re.search(r"RMS (\S+) mm, max (\S+) mm over (\d+)", text)
    assert fk is not None
    assert float(fk[1]) == pytest.approx(ident.comparison.fk_rms * 1e3, abs=HUMAN_TOL)
    assert int(fk[3]) == ident.comparison.samples


def test_markdown_highlight_and_warnings() -> None:
    ident = identification("puma560")
    hostile = "axes 2-3 parallel <img src=x onerror=alert(1)> | [x](javascript:alert(1))"
    text = table_markdown(ident.table, highlight=3, warnings_by_row={2: hostile, 5: "short arc"})
    lines = [ln for ln in text.splitlines() if ln.startswith("|")][2:]
    assert len(lines) == ident.table.n
    assert lines[2].count("**") == 2 * 6  # the 6 cells of row 3 bold; its marker cell empty
    assert all("**" not in ln for k, ln in enumerate(lines) if k != 2)
    marked = [k + 1 for k, ln in enumerate(lines) if WARNING_MARKER in ln]
    assert marked == [2, 5]
    notes = [ln for ln in text.splitlines() if ln.startswith(f"- {WARNING_MARKER}")]
    assert [re.match(r"- \S+ row (\d+):", n)[1] for n in notes] == ["2", "5"]  # type: ignore[index]
    assert "<img" not in text and "](" not in text


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"highlight": 0}, "outside"), ({"warnings_by_row": {99: "x"}}, "outside")],
)
def test_markdown_refuses_rows_out_of_range(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        table_markdown(identification("scara").table, **kwargs)


# --------------------------------------------------------------------------- escaping


def _unescape(text: str) -> str:
    return html.unescape(re.sub(r"\\(.)", r"\1", text))


def _one_line(text: str) -> str:
    """What escaping keeps of a text: control, format and bidi characters are spaces,
    whitespace runs are one space (a table cell is one line)."""
    spaced = "".join(
        " " if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") else ch for ch in text
    )
    return " ".join(spaced.split())


@given(st.text())
def test_escape_markdown_is_inert_and_lossless(text: str) -> None:
    escaped = escape_markdown(text)
    assert "<" not in escaped and ">" not in escaped
    assert "\n" not in escaped and "\r" not in escaped
    assert re.search(r"(?<!\\)[|*_`\[\]]", escaped) is None
    assert _unescape(escaped) == _one_line(text)


HOSTILE_NAMES = [
    "<script>alert(1)</script>.csv",
    '<img src=x onerror="alert(1)">',
    "[click](javascript:alert(1))",
    "![x](http://example.invalid/x.png)",
    "a|b|c\n| --- |",
    "**bold** _it_ `code` $x^2$",
    "<a href='x'>link</a>",
    "evil\u202egpj.exe",
]


@pytest.mark.parametrize("name", HOSTILE_NAMES)
def test_escape_markdown_renders_as_text(name: str) -> None:
    markdown_it = pytest.importorskip(
        "markdown_it", reason="markdown-it-py not installed: rendered check skipped"
    )
    # html=True: like viser, the renderer passes raw HTML through.
    md = markdown_it.MarkdownIt("commonmark", {"html": True}).enable("table")
    rendered = md.render(f"| file |\n| --- |\n| {escape_markdown(name)} |\n")
    cells = re.findall(r"<td>(.*?)</td>", rendered)
    assert len(cells) == 1, rendered
    assert "<" not in cells[0], rendered  # no tag of any kind inside the cell
    assert html.unescape(cells[0]) == _one_line(name)


# --------------------------------------------------------------------------- CSV


def test_csv_round_trip(ident: Identification) -> None:
    table = ident.table
    rows = list(csv.DictReader(io.StringIO(table_csv(table))))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == table.n
    for i, (row, expected) in enumerate(zip(rows, table.rows, strict=True), 1):
        assert int(row["i"]) == i
        assert row["type"] == table.joint_types[i - 1]
        # Full precision: back to SI within rounding of the unit conversion.
        assert float(row["a_mm"]) / 1000 == pytest.approx(expected.a, rel=1e-15, abs=1e-18)
        assert float(row["d_mm"]) / 1000 == pytest.approx(expected.d, rel=1e-15, abs=1e-18)
        assert math.radians(float(row["alpha_deg"])) == pytest.approx(expected.alpha, rel=1e-15)
        assert math.radians(float(row["theta_deg"])) == pytest.approx(
            expected.theta, rel=1e-15, abs=1e-18
        )


# --------------------------------------------------------------------------- LaTeX


LATEX_ROW = re.compile(
    r"^\s*(\d+) & ([RP])" + r" & \$(-?\d+\.\d+)\$" * 4 + r" \\\\$",
    re.MULTILINE,
)


def test_latex_rows_values(ident: Identification) -> None:
    table = ident.table
    text = table_latex(table)
    rows = LATEX_ROW.findall(text)
    assert len(rows) == table.n
    for i, (row, expected) in enumerate(zip(rows, human(table), strict=True), 1):
        assert (int(row[0]), row[1]) == (i, table.joint_types[i - 1])
        assert np.allclose([float(v) for v in row[2:]], expected, atol=HUMAN_TOL, rtol=0)
    for keyword in ("\\toprule", "\\midrule", "\\bottomrule", "$a_i$ (mm)", "$\\alpha_i$ (deg)"):
        assert keyword in text
    assert "\\caption" not in text


def test_latex_caption_escaped() -> None:
    caption = "UR3 & co: 100% of d_2 {x} #1 $5 ~ ^ \\ <>\nnext"
    text = table_latex(identification("scara").table, caption=caption)
    line = next(ln for ln in text.splitlines() if "\\caption" in ln)
    body = line.strip()[len("\\caption{") : -1]
    # Every special character is escaped, braces balance, one line.
    assert re.search(r"(?<!\\)[&%$#_]", body.replace("\\textbackslash{}", "")) is None
    depth = 0
    for ch in re.sub(r"\\[{}]", "", body):
        depth += {"{": 1, "}": -1}.get(ch, 0)
        assert depth >= 0
    assert depth == 0
    assert "\\textbackslash{}" in body and "\\textasciitilde{}" in body


# --------------------------------------------------------------------------- YAML


def test_yaml_round_trip(ident: Identification) -> None:
    table = ident.table
    doc = yaml.safe_load(table_yaml(table, name="ur3: copy #1"))
    assert list(doc) == ["name", "description", "units", "joint_types", "dh", "base"]
    assert doc["name"] == "ur3: copy #1"
    assert doc["units"] == {"length": "m", "angle": "rad"}
    assert doc["joint_types"] == table.joint_types
    # Bit for bit: repr precision.
    assert np.array_equal(np.array(doc["dh"]), table.as_array())
    assert np.array_equal(np.array(doc["base"]), table.base)
    back = DHTable.from_array(np.array(doc["dh"]), doc["joint_types"], np.array(doc["base"]))
    q = np.random.default_rng(1).uniform(-1, 1, (20, table.n))
    assert np.array_equal(end_pose(back, q), end_pose(table, q))


def test_yaml_has_no_aliases_or_tags(ident: Identification) -> None:
    text = table_yaml(ident.table)
    events = list(yaml.parse(text))
    assert not any(isinstance(e, yaml.AliasEvent) for e in events)
    assert "!!" not in text


def test_yaml_readable_by_robot_loader(ident: Identification, tmp_path: Path) -> None:
    # What ``dhscope identify ... --nominal exported.yaml`` reads.
    from dhscope.identify.io.robots import load_robot

    path = tmp_path / "exported.yaml"
    path.write_text(table_yaml(ident.table, name="exported"), encoding="utf-8")
    loaded = load_robot(path)
    assert loaded.name == "exported"
    assert loaded.dh.joint_types == ident.table.joint_types
    assert np.array_equal(loaded.dh.as_array(), ident.table.as_array())
    # The loader re-orthonormalises the base rotation (SVD): equal to rounding.
    assert np.allclose(loaded.dh.base, ident.table.base, rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- RTB


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [
        node
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr == name
    ]


def _keywords(call: ast.Call) -> dict[str, object]:
    return {kw.arg: ast.literal_eval(kw.value) for kw in call.keywords if kw.arg}


def test_rtb_snippet_keywords(ident: Identification) -> None:
    table = ident.table
    name = "o'brien \"arm\"\nimport os; os.system('x')"
    tree = ast.parse(rtb_snippet(table, name=name))
    links = sorted(
        _calls(tree, "RevoluteDH") + _calls(tree, "PrismaticDH"),
        key=lambda c: c.lineno,
    )
    assert len(links) == table.n
    for link, row, joint_type in zip(links, table.rows, table.joint_types, strict=True):
        kw = _keywords(link)
        assert isinstance(link.func, ast.Attribute)
        if joint_type == "R":
            assert link.func.attr == "RevoluteDH"
            assert kw == {"d": row.d, "a": row.a, "alpha": row.alpha, "offset": row.theta}
        else:
            assert link.func.attr == "PrismaticDH"
            assert kw == {"theta": row.theta, "a": row.a, "alpha": row.alpha, "offset": row.d}
    (robot,) = _calls(tree, "DHRobot")
    kw = {k.arg: k.value for k in robot.keywords}
    assert ast.literal_eval(kw["name"]) == name
    base_call = kw["base"]
    assert isinstance(base_call, ast.Call)
    matrix = ast.literal_eval(base_call.args[0].args[0])  # SE3(np.array([...]))
    assert np.array_equal(np.array(matrix), table.base)
    # The hostile name is a string literal, not code: only the expected imports exist.
    imports = [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)]
    assert len(imports) == 3


def test_rtb_snippet_qlim() -> None:
    table = identification("scara").table
    limits = np.array([(-2.0, 2.0), (-2.5, 2.5), (0.0, 0.2), (-np.inf, np.inf)])
    tree = ast.parse(rtb_snippet(table, qlim=limits))
    links = sorted(_calls(tree, "RevoluteDH") + _calls(tree, "PrismaticDH"), key=lambda c: c.lineno)
    got = [_keywords(c).get("qlim") for c in links]
    # A continuous joint (infinite limits) gets no qlim: RTB's default.
    assert got == [[-2.0, 2.0], [-2.5, 2.5], [0.0, 0.2], None]
    with pytest.raises(ValueError, match="joint limits"):
        rtb_snippet(table, qlim=limits[:2])


def _fake_rtb_modules() -> dict[str, types.ModuleType]:
    """``roboticstoolbox`` and ``spatialmath`` stand-ins with RTB's documented semantics.

    RTB's standard DH link: A(q) = Rz(q + offset) Tz(d) Tx(a) Rx(alpha) for RevoluteDH and
    Rz(theta) Tz(q + offset) Tx(a) Rx(alpha) for PrismaticDH (DHLink.A: "the joint
    offset parameter is added to q"), and fkine(q) = base . A_1(q_1) ... A_n(q_n).
    Written here from that definition, not from identify.kinematics.
    """

    def link_matrix(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        rz = np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        tz = np.eye(4)
        tz[2, 3] = d
        tx = np.eye(4)
        tx[0, 3] = a
        rx = np.array([[1, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
        return rz @ tz @ tx @ rx

    class SE3:
        def __init__(self, matrix: np.ndarray | None = None, *, check: bool = True) -> None:
            self.A = np.eye(4) if matrix is None else np.asarray(matrix, dtype=float)

    class RevoluteDH:
        def __init__(self, d=0.0, a=0.0, alpha=0.0, offset=0.0, qlim=None, flip=False):
            self.d, self.a, self.alpha, self.offset = d, a, alpha, offset

        def A(self, q: float) -> np.ndarray:
            return link_matrix(q + self.offset, self.d, self.a, self.alpha)

    class PrismaticDH:
        def __init__(self, theta=0.0, a=0.0, alpha=0.0, offset=0.0, qlim=None, flip=False):
            self.theta, self.a, self.alpha, self.offset = theta, a, alpha, offset

        def A(self, q: float) -> np.ndarray:
            return link_matrix(self.theta, q + self.offset, self.a, self.alpha)

    class DHRobot:
        def __init__(self, links, name="", base=None):
            self.links, self.name = links, name
            self.base = base if base is not None else SE3()

        def fkine(self, q) -> SE3:
            out = self.base.A.copy()
            for link, qi in zip(self.links, q, strict=True):
                out = out @ link.A(float(qi))
            return SE3(out)

    rtb = types.ModuleType("roboticstoolbox")
    rtb.RevoluteDH, rtb.PrismaticDH, rtb.DHRobot = RevoluteDH, PrismaticDH, DHRobot  # type: ignore[attr-defined]
    sm = types.ModuleType("spatialmath")
    sm.SE3 = SE3  # type: ignore[attr-defined]
    return {"roboticstoolbox": rtb, "spatialmath": sm}


def _fkine_matches(module_overrides: dict[str, types.ModuleType] | None, table: DHTable) -> None:
    namespace: dict[str, object] = {}
    if module_overrides:
        with pytest.MonkeyPatch.context() as mp:
            for name, module in module_overrides.items():
                mp.setitem(sys.modules, name, module)
            exec(rtb_snippet(table), namespace)
    else:
        exec(rtb_snippet(table), namespace)
    robot = namespace["robot"]
    rng = np.random.default_rng(7)
    for q in rng.uniform(-1.5, 1.5, (25, table.n)):
        got = np.asarray(robot.fkine(q).A)  # type: ignore[attr-defined]
        assert np.allclose(got, end_pose(table, q), atol=1e-12, rtol=0)


def test_rtb_snippet_semantics_with_documented_model(ident: Identification) -> None:
    # Always runs: RTB's documented link transform, written out in the test.
    _fkine_matches(_fake_rtb_modules(), ident.table)


def test_rtb_snippet_fkine_with_real_toolbox(ident: Identification) -> None:
    pytest.importorskip(
        "roboticstoolbox",
        reason="roboticstoolbox is not installed (optional; not a dhscope dependency)",
    )
    _fkine_matches(None, ident.table)

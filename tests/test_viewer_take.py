"""A continuous take in the viewer: uploaded (or named on ``dhscope serve``), split into
the robot's joints as the CLI splits it, drawn on the Take tab's timeline, re-cut at
edited boundaries.

Truth: a simulated take of the UR3 (``simulate/continuous_take.py``) written as a Motive CSV,
whose true sweep times are known; and the CLI's table of the same file.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest
from viewer_clients import Tab, click, open_tab, upload

from dhscope.app.cli import main
from dhscope.app.viewer.app import ServeConfig, ViewerApp
from dhscope.app.viewer.tabs.take_tab import timeline_series
from dhscope.identify.io.robots import load_robot
from dhscope.identify.simulate.continuous_take import simulate_take
from tests import tracker_files as tf

NOISE = 5e-5
"""Tracker noise per coordinate (m): 0.05 mm, as in tests/test_takes.py."""

SAME_TABLE = 1e-9
"""Viewer and CLI run the same split and the same identification on the same bytes:
their tables agree to rounding (m, rad)."""

SPLIT_TOL_S = 0.15
"""Found sweep boundaries within this (s) of the simulation's (tests/test_takes.py)."""

EDIT_S = 0.8
"""How far (s) the test moves joint 1's start into its sweep: ~100 samples fewer."""


def _asymmetric(robot) -> list[tuple[float, float]]:
    """home - 40 -> home + 80 deg: out and back, one long sweep (tests/test_takes.py)."""
    out = []
    for j in robot.joints:
        step = math.radians(40.0) if j.type == "R" else 0.04
        out.append((j.home - step, j.home + 2 * step))
    return out


@pytest.fixture(scope="module")
def take_file(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    """A UR3 take as Motive exports it (a static base marker beside the arm's)."""
    robot = load_robot("ur3")
    take = simulate_take(robot, noise=NOISE, sweeps=_asymmetric(robot), seed=6)
    base = np.array([0.3, 0.2, 0.0]) + np.zeros_like(take.points)
    path = tmp_path_factory.mktemp("take") / "Take 2026-12-15 01.00.00 AM.csv"
    tf.write_motive(path, take.times, {"Arm:tip": take.points, "Base:m1": base})
    return path, take


@pytest.fixture(scope="module")
def cli_table(take_file) -> np.ndarray:
    """The CLI's table of the take (a, alpha, d, theta per row; m, rad)."""
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["identify", str(take_file[0]), "--robot", "ur3", "--format", "json"]) == 0
    doc = json.loads(out.getvalue())
    return np.array([[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["dh"]])


def _table(tab: Tab) -> np.ndarray:
    return tab.controller.computed.ident.table.as_array()


def _upload_take(tab: Tab, path: Path) -> None:
    upload(tab.panels.source.recording_upload, path.name, path.read_bytes())
    # One tracker take: every robot is offered (it is split into the robot's joints),
    # and the loaded UR3 stays the pick.
    assert tab.panels.source.identify_as.value == "ur3"
    click(tab.panels.source.apply_uploads)


def test_an_uploaded_take_is_split_and_identified_as_the_cli_does(
    tab: Tab, take_file, cli_table: np.ndarray
) -> None:
    path, take = take_file
    _upload_take(tab, path)
    assert not tab.errors(), tab.errors()
    loaded = tab.controller.computed.loaded
    assert loaded.take is not None and loaded.recording.n_joints == 6
    np.testing.assert_allclose(_table(tab), cli_table, atol=SAME_TABLE)
    found = [(s.t_start, s.t_end) for s in loaded.take.sweeps]
    np.testing.assert_allclose(found, take.spans, atol=SPLIT_TOL_S)
    # The Take tab: the sweeps listed, one chart, a start and an end per joint.
    take_tab = tab.panels.take
    assert "| j6 |" in take_tab.info.content and "6 sweeps" in take_tab.info.content
    assert take_tab.chart is not None and len(take_tab.bounds) == 6
    assert take_tab.bounds[0][0].value == pytest.approx(found[0][0], abs=0.01)


def test_editing_a_boundary_recuts_the_take_and_changes_the_table(tab: Tab, take_file) -> None:
    path, _ = take_file
    _upload_take(tab, path)
    before = tab.controller.computed
    start = before.loaded.take.sweeps[0]
    lo, hi = tab.panels.take.bounds[0]
    lo.value = round(start.t_start + EDIT_S, 2)  # as typed in the browser
    after = tab.controller.computed
    assert after is not before and not tab.errors()
    sweep = after.loaded.take.sweeps[0]
    assert sweep.t_start == pytest.approx(start.t_start + EDIT_S, abs=0.011)
    assert sweep.end - sweep.start < start.end - start.start
    assert after.loaded.recording.joints[0].points.shape[0] == sweep.end - sweep.start
    assert "edited" in tab.panels.take.info.content
    assert not np.array_equal(_table(tab), before.ident.table.as_array())
    # Joints 2-6 are cut as before: only row 1's fit moved (its axis, a little).
    kept = zip(after.loaded.take.sweeps[1:], before.loaded.take.sweeps[1:], strict=True)
    assert all((a.start, a.end) == (b.start, b.end) for a, b in kept)
    # A span holding under 3 samples is refused in one line; the cut in use stays.
    hi.value = lo.value
    assert tab.errors() and "holds under 3 samples" in tab.errors()[-1][1]
    assert tab.controller.computed is after
    assert hi.value == pytest.approx(after.loaded.take.sweeps[0].t_end, abs=0.01)


def test_a_take_that_does_not_split_into_the_robots_joints_keeps_what_was_loaded(
    tab: Tab, take_file
) -> None:
    path, _ = take_file
    before = tab.controller.computed
    upload(tab.panels.source.recording_upload, path.name, path.read_bytes())
    tab.panels.source.identify_as.value = "iiwa7"  # 7 joints: the take has 6 sweeps
    click(tab.panels.source.apply_uploads)
    errors = tab.errors()
    assert len(errors) == 1 and "\n" not in errors[0][1]
    assert "splits into 6 sweeps, not the 7 joints expected" in errors[0][1]
    assert path.name in errors[0][1]
    assert tab.controller.computed is before  # the demo UR3 stays drawn


def test_timeline_series_colours_each_sweep_only(take_file) -> None:
    from dhscope.identify.io.readers import read_recording
    from dhscope.identify.io.segment import split_recording

    rec = read_recording([take_file[0]])
    _, split = split_recording(rec, "RRRRRR")
    data = timeline_series(split)
    assert len(data) == 3 + 6 and all(len(d) == len(data[0]) for d in data)
    for sweep, series in zip(split.sweeps, data[3:], strict=True):
        inside = (data[0] >= sweep.t_start) & (data[0] <= sweep.t_end)
        np.testing.assert_array_equal(series[inside], data[1][inside])
        assert not series[~inside].any()  # only its sweep is coloured


def test_serve_names_a_take_and_a_robot(take_file, tmp_path: Path) -> None:
    """``dhscope serve take.csv --robot ur3`` loads the take split into the UR3's joints."""
    from dhscope.app import cmd_serve

    parser = argparse.ArgumentParser()
    cmd_serve.add_parser(parser.add_subparsers())
    args = parser.parse_args(["serve", str(take_file[0]), "--robot", "ur3", "--port", "0"])
    viewer = ViewerApp(
        ServeConfig(source=args.source, port=0, sessions_dir=tmp_path, robot=args.robot)
    )
    viewer.start()
    try:
        t = open_tab(viewer)
        loaded = t.controller.computed.loaded
        assert loaded.take is not None and loaded.recording.n_joints == 6
        assert loaded.robot is not None and loaded.robot.name.lower().startswith("ur3")
        t.headless.close()
    finally:
        viewer.stop()


SESSION_TABLE = 1e-6
"""A saved take embeds each sweep's points as text (m, rad): the reloaded table agrees to
the digits written."""


def test_a_saved_edited_take_reloads_the_same_table(app: ViewerApp, tab: Tab, take_file) -> None:
    path, _ = take_file
    _upload_take(tab, path)
    start = tab.controller.computed.loaded.take.sweeps[0]
    tab.panels.take.bounds[0][0].value = round(start.t_start + EDIT_S, 2)
    edited = _table(tab)
    tab.panels.session.session_name.value = "edited take"
    click(tab.panels.session.save_session)
    assert (app.config.sessions_dir / "edited take.yaml").is_file(), tab.notes
    tab.panels.source.robot.value = "irb140"  # something else loaded in between
    tab.panels.session.session_choice.value = "edited take.yaml"
    click(tab.panels.session.load_session)
    assert not tab.errors(), tab.errors()
    loaded = tab.controller.computed.loaded
    assert loaded.recording.n_joints == 6 and not loaded.simulated
    np.testing.assert_allclose(_table(tab), edited, atol=SESSION_TABLE)


def test_the_take_order_typed_on_the_take_tab_gives_the_clis_table(
    tab: Tab, tmp_path: Path, capsys
) -> None:
    robot = load_robot("ur3")
    order = "6,5,4,3,2,1"
    take = simulate_take(
        robot, noise=NOISE, sweeps=_asymmetric(robot), order=(6, 5, 4, 3, 2, 1), seed=6
    )
    path = tmp_path / "Take reversed.csv"
    tf.write_motive(path, take.times, {"Arm:tip": take.points})
    assert (
        main(["identify", str(path), "--robot", "ur3", "--take-order", order, "--format", "json"])
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    cli = np.array([[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["dh"]])
    # Typed before the upload is applied (the demo is no take: the order waits for one).
    tab.panels.take.order.value = order
    assert not tab.errors(), tab.errors()
    _upload_take(tab, path)
    assert not tab.errors(), tab.errors()
    np.testing.assert_allclose(_table(tab), cli, atol=SAME_TABLE)
    notes = " ".join(tab.controller.computed.ident.notes)
    assert f"sweeps taken as joints {order}" in notes
    found = [(s.t_start, s.t_end) for s in tab.controller.computed.loaded.take.sweeps]
    np.testing.assert_allclose(found, take.spans, atol=SPLIT_TOL_S)  # per joint, truth's
    # Cleared: the sweeps are the joints in time order again (another table, said so).
    tab.panels.take.order.value = ""
    assert not tab.errors(), tab.errors()
    assert "sweep k taken as joint k" in " ".join(tab.controller.computed.ident.notes)
    assert not np.allclose(_table(tab), cli, atol=1e-3)
    # Not the joints each once: refused in one line, and the order in use stays.
    tab.panels.take.order.value = "1,2,2,4,5,6"
    assert tab.errors() and "is not the joints 1..6 each once" in tab.errors()[-1][1]


def test_out_and_back_signs_the_nominal_cannot_settle_are_refused_until_accepted(
    tab: Tab, tmp_path: Path
) -> None:
    robot = load_robot("ur3")
    out_and_back = [(j.home, j.home + math.radians(60.0)) for j in robot.joints]
    take = simulate_take(robot, noise=NOISE, sweeps=out_and_back, seed=3)
    path = tmp_path / "Take out and back.csv"
    tf.write_motive(path, take.times, {"Arm:tip": take.points})
    _upload_take(tab, path)
    assert not tab.errors(), tab.errors()  # the UR3's nominal settles every sign
    fits = tab.controller.computed.ident.fits or ()
    assert all(f.direction_source == "nominal" for f in fits)
    # Initial positions typed wrong: the nominal's axes at them are another arm's shape.
    tab.panels.source.home.value = "0, 0, 0, 90, 90, 0"
    refusal = tab.errors()[-1][1]
    assert "which way is positive is not in the positions" in refusal
    assert "the nominal's axes do not fit the measured ones either way" in refusal
    assert "or accept the guess (Accept unsigned axes (Load tab, Continuous take))" in refusal
    assert tab.controller.computed.loaded.inputs.home is None  # refused: not applied
    # Accepted first, the same initial positions give a table that says so at the top.
    tab.panels.take.accept_unsigned.value = True
    assert not any("which way" in w for w in tab.controller.computed.ident.warnings)
    errors = len(tab.errors())
    tab.panels.source.home.value = "0, 0, 0, 90, 90, 0"
    assert len(tab.errors()) == errors, tab.errors()
    computed = tab.controller.computed
    assert computed.loaded.inputs.accept_unsigned_axes and computed.loaded.take is not None
    assert "which way is positive is not in the positions" in computed.ident.warnings[0]
    assert "may be reversed" in computed.ident.warnings[0]

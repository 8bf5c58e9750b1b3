"""Session folders: the shipped examples from any folder, the user's saved ones per user.

Truth: the checkout's own ``sessions/*.yaml`` (the package data must be exactly these),
the XDG base directory rule, and the viewer and ``dhscope serve`` run from a folder that
is not the checkout.
"""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path

import pytest
from viewer_clients import HeadlessClient, wait_for

from dhscope.app.session_dirs import (
    examples_dir,
    find_session,
    list_sessions,
    session_path,
    user_sessions_dir,
)
from tests.conftest import REPO

SHIPPED = sorted(p.name for p in (REPO / "sessions").glob("*.yaml"))


def test_user_sessions_dir_follows_xdg(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    assert user_sessions_dir() == tmp_path / "data" / "dhscope" / "sessions"
    monkeypatch.setenv("XDG_DATA_HOME", "relative/data")  # the specification ignores it
    monkeypatch.setenv("HOME", str(tmp_path))
    assert user_sessions_dir() == tmp_path / ".local" / "share" / "dhscope" / "sessions"
    monkeypatch.delenv("XDG_DATA_HOME")
    assert user_sessions_dir() == tmp_path / ".local" / "share" / "dhscope" / "sessions"


def test_the_examples_are_the_package_data() -> None:
    assert sorted(p.name for p in examples_dir().glob("*.yaml")) == SHIPPED
    labels = [e.label for e in list_sessions(Path("/nonexistent"))]
    assert labels == [f"examples/{name}" for name in SHIPPED]


def test_saved_sessions_come_first_and_names_map_only_to_listed_files(tmp_path: Path) -> None:
    (tmp_path / "mine.yaml").write_text("dhscope_session: 1\n")
    (tmp_path / "ur3-paper.yaml").write_text("dhscope_session: 1\n")
    (tmp_path / "notes.txt").write_text("not a session")
    entries = list_sessions(tmp_path)
    assert [e.label for e in entries[:2]] == ["mine.yaml", "ur3-paper.yaml"]
    assert {e.kind for e in entries[2:]} == {"example"}
    assert session_path("mine.yaml", tmp_path) == tmp_path / "mine.yaml"
    assert session_path("examples/ur3-paper.yaml", tmp_path) == examples_dir() / "ur3-paper.yaml"
    for bad in ("../mine.yaml", "notes.txt", "/etc/passwd", "examples/../../x.yaml", ""):
        assert session_path(bad, tmp_path) is None, bad
    # Typed on the command line: the user's own first, examples/ for the shipped one.
    assert find_session("ur3-paper", tmp_path) == tmp_path / "ur3-paper.yaml"
    assert find_session("examples/ur3-paper", tmp_path) == examples_dir() / "ur3-paper.yaml"
    assert find_session("sessions/cobra650.yaml", tmp_path) == examples_dir() / "cobra650.yaml"
    assert find_session("no-such-session", tmp_path) is None


def test_list_sessions_from_any_folder(tmp_path: Path) -> None:
    data = tmp_path / "data"
    (data / "dhscope" / "sessions").mkdir(parents=True)
    (data / "dhscope" / "sessions" / "mine.yaml").write_text("dhscope_session: 1\n")
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "XDG_DATA_HOME": str(data)}
    out = subprocess.run(
        [sys.executable, "-m", "dhscope", "serve", "--list-sessions"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    for name in SHIPPED:
        assert f"examples/{name}" in out.stdout
    assert "mine.yaml" in out.stdout and str(data / "dhscope" / "sessions") in out.stdout
    other = tmp_path / "elsewhere"
    other.mkdir()
    out = subprocess.run(
        [sys.executable, "-m", "dhscope", "serve", "--list-sessions", "--sessions-dir", "x"],
        capture_output=True,
        text=True,
        cwd=other,
        env=env,
        timeout=60,
    )
    assert "(none yet)" in out.stdout and "mine.yaml" not in out.stdout


def _serve(source: str, sessions_dir: Path):
    """``dhscope serve SOURCE --port 0`` in a thread: (its viewer app, stop event, thread).

    ``run`` imports ViewerApp when it runs: a subclass put in its place records the app.
    """
    from dhscope.app import cmd_serve
    from dhscope.app.cli import build_parser

    args = build_parser().parse_args(
        ["serve", source, "--port", "0", "--sessions-dir", str(sessions_dir)]
    )
    ready, stop = threading.Event(), threading.Event()
    apps = []
    from dhscope.app.viewer import app as app_module

    class Recorder(app_module.ViewerApp):
        def __init__(self, config):
            super().__init__(config)
            apps.append(self)

    real = app_module.ViewerApp
    app_module.ViewerApp = Recorder  # type: ignore[misc]
    try:
        thread = threading.Thread(
            target=cmd_serve.run, args=(args,), kwargs={"ready": ready, "stop": stop}, daemon=True
        )
        thread.start()
        assert ready.wait(60), "the server did not start"
    finally:
        app_module.ViewerApp = real  # type: ignore[misc]
    return apps[0], stop, thread


def test_serve_a_session_by_its_checkout_path_from_another_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``dhscope serve sessions/ur3-paper.yaml`` outside the checkout opens the example,
    and the tab's session menu lists the examples, which load."""
    monkeypatch.chdir(tmp_path)
    viewer, stop, thread = _serve("sessions/ur3-paper.yaml", tmp_path / "saved")
    try:
        assert viewer.config.source == str(examples_dir() / "ur3-paper.yaml")
        headless = HeadlessClient(viewer.server)
        assert wait_for(
            lambda: (
                (s := viewer.session(headless.client_id)) is not None
                and s.controller.computed is not None
            )
        )
        session = viewer.session(headless.client_id)
        assert session.state.conventions.preset == "paper"
        options = session.panels.session.session_choice.options
        assert set(options) == {f"examples/{name}" for name in SHIPPED}
        session.panels.session.session_choice.value = "examples/cobra650.yaml"
        session.panels.session.load_session.value = True  # a click
        assert wait_for(lambda: session.controller.computed.loaded.joint_types == "RRPR"), (
            "the example session did not load"
        )
        headless.close()
    finally:
        stop.set()
        thread.join(10)


def test_an_unknown_source_is_still_refused(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "dhscope", "serve", "no-such-thing", "--port", "0"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert out.returncode == 2 and "no-such-thing" in out.stderr
    assert "Traceback" not in out.stderr

"""The viewer recovers and keeps browsers apart: a killed save's temporary file is
removed when ``serve`` starts, and a viewer served to the network neither lists,
opens nor saves the sessions folder unless ``--shared-sessions``.

Truth: a save really killed between its write and its rename (SIGKILL in a child)
leaves the temporary file; the sessions folder holds a real saved session that a
network tab must not see.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from viewer_clients import connect_tab

from dhscope.app import cmd_serve
from dhscope.app.cli import build_parser
from dhscope.app.session_dirs import STALE_SAVE_SECONDS, remove_stale_saves, session_labels
from dhscope.app.viewer import app as app_module
from dhscope.app.viewer.app import ServeConfig, ViewerApp
from dhscope.app.viewer.session_io import SAVING_OFF
from dhscope.identify.errors import InputError
from tests.conftest import REPO

KILLED_SAVE = """
import os, signal, sys
from pathlib import Path
from dhscope.app.sessions import load_session, save_session
session = load_session(Path(sys.argv[1]))
os.replace = lambda *a, **k: os.kill(os.getpid(), signal.SIGKILL)  # killed before the rename
save_session(session, "mine", sessions_dir=Path(sys.argv[2]))
"""


def _killed_save(folder: Path) -> Path:
    """A save of an example session killed after writing, before renaming: its temp."""
    example = REPO / "sessions" / "ur3-paper.yaml"
    done = subprocess.run(
        [sys.executable, "-c", KILLED_SAVE, str(example), str(folder)],
        capture_output=True,
        timeout=60,
        check=False,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert done.returncode == -9, done.stderr
    temps = [p for p in folder.iterdir() if p.name.startswith(".mine.")]
    assert len(temps) == 1 and temps[0].suffix == ".tmp" and temps[0].stat().st_size > 0
    return temps[0]


def _age(path: Path, seconds: float) -> None:
    then = time.time() - seconds
    os.utime(path, (then, then), follow_symlinks=False)


def test_a_killed_saves_temporary_file_is_removed_and_nothing_else(tmp_path):
    stale = _killed_save(tmp_path)
    _age(stale, STALE_SAVE_SECONDS + 60)
    young = tmp_path / ".other.abcd1234.tmp"  # another server's save in progress
    young.write_text("x")
    link = tmp_path / ".link.abcd1234.tmp"  # a symlink is never followed nor removed
    link.symlink_to(REPO / "README.md")
    _age(link, STALE_SAVE_SECONDS + 60)
    mine = tmp_path / "notes.tmp"  # not a save's name
    mine.write_text("keep")
    _age(mine, STALE_SAVE_SECONDS + 60)
    assert remove_stale_saves(tmp_path) == [stale]
    assert not stale.exists() and young.exists() and link.is_symlink() and mine.exists()
    assert (REPO / "README.md").exists()


def test_serve_removes_stale_saves_on_start(tmp_path, monkeypatch, capsys):
    stale = _killed_save(tmp_path)
    _age(stale, STALE_SAVE_SECONDS + 60)
    configs: list[ServeConfig] = []

    class Stub:
        """Stands in for the viewer: records its config, listens nowhere."""

        def __init__(self, config: ServeConfig) -> None:
            configs.append(config)

        def start(self) -> object:
            class Server:
                def get_port(self) -> int:
                    return 8123

            return Server()

        url = "http://127.0.0.1:8123"

        def stop(self) -> None:
            pass

    monkeypatch.setattr(app_module, "ViewerApp", Stub)
    stop = threading.Event()
    stop.set()
    for host, shared, saving in (
        ("127.0.0.1", False, True),
        ("0.0.0.0", False, False),
        ("0.0.0.0", True, True),
    ):
        argv = ["serve", "--sessions-dir", str(tmp_path), "--host", host, "--port", "0"]
        args = build_parser().parse_args(argv + (["--shared-sessions"] if shared else []))
        assert cmd_serve.run(args, stop=stop) == 0
        assert configs[-1].saved_sessions is saving
    assert not stale.exists()
    captured = capsys.readouterr()
    assert "removed 1 temporary file of interrupted saves" in captured.err
    assert "listening on http://0.0.0.0:8123" in captured.out
    assert captured.err.count("warning: --host 0.0.0.0 is reachable from the network") == 2


@pytest.fixture
def network_viewer(tmp_path: Path):
    (tmp_path / "someone-elses.yaml").write_bytes((REPO / "sessions" / "mico.yaml").read_bytes())
    viewer = ViewerApp(ServeConfig(port=0, sessions_dir=tmp_path, saved_sessions=False))
    viewer.start()
    yield viewer, tmp_path
    viewer.stop()


def test_a_network_tab_neither_lists_opens_nor_saves_the_sessions_folder(network_viewer):
    viewer, folder = network_viewer
    assert "someone-elses.yaml" in session_labels(folder)
    headless, session = connect_tab(viewer)
    try:
        files = session.controller.files
        names = files.names()
        assert "someone-elses.yaml" not in names
        assert names and all(n.startswith("examples/") for n in names)  # examples stay
        computed = session.controller.computed
        assert computed is not None
        with pytest.raises(InputError, match="saving is off") as error:
            files.save("mine", computed)
        assert SAVING_OFF in str(error.value)
        assert sorted(p.name for p in folder.iterdir()) == ["someone-elses.yaml"]
    finally:
        headless.close()


def test_a_session_in_a_folder_named_urdf_reads_no_meshes_from_its_parent(tmp_path, monkeypatch):
    """A session saved in ``home/urdf/`` with a URDF beside it: a mesh named up into
    ``home/`` is not read (``home`` is no package); a real package's meshes still are."""
    from dhscope.app.sessions import Session, load_session, save_session
    from dhscope.identify.io.urdf import load_urdf
    from tests.test_hardening_files import STL, mesh_doc

    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    home = tmp_path / "home"
    folder = home / "urdf"
    folder.mkdir(parents=True)
    (home / "secret.stl").write_bytes(STL)
    urdf = folder / "robot.urdf"
    urdf.write_text(mesh_doc("../secret.stl", "package://home/secret.stl", "meshes/in.stl"))
    save_session(Session(urdf_path=urdf), folder / "mine.yaml")
    session = load_session(folder / "mine.yaml")
    assert session.urdf_path is not None

    def kept() -> list[str]:
        model = load_urdf(session.urdf_path, load_meshes=False)
        return [v.geometry.mesh.filename for v in model.urdf.robot.links[0].visuals]

    assert kept() == []  # home/ is no package: neither of its files, nor meshes/ there
    (home / "meshes").mkdir()
    (home / "meshes" / "in.stl").write_bytes(STL)
    assert kept() == ["meshes/in.stl"]  # the meshes/ beside urdf/: a package's layout
    (home / "package.xml").write_text("<package/>")
    assert kept() == ["../secret.stl", "package://home/secret.stl", "meshes/in.stl"]

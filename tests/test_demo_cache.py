"""Tabs share what they compute alike: the startup source's identification, its
diagnosis and the URDF model's meshes; each tab keeps its own pose and its own loads.

Truth: object identity for what is shared, and a fresh yourdfpy model's own forward
kinematics for each tab's pose of the shared model.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yourdfpy
from viewer_clients import connect_tab, wait_for

from dhscope.app.viewer import demo_cache
from dhscope.app.viewer.app import ServeConfig, ViewerApp
from dhscope.app.viewer.state import Inputs
from dhscope.identify.io.robots import load_robot


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ViewerApp]:
    viewer = ViewerApp(ServeConfig(port=0, sessions_dir=tmp_path_factory.mktemp("s")))
    viewer.start()
    yield viewer
    viewer.stop()


def test_new_tabs_share_the_demos_identification_and_diagnosis(demo: ViewerApp) -> None:
    first_tab, first = connect_tab(demo)
    second_tab, second = connect_tab(demo)
    try:
        a, b = first.controller.computed, second.controller.computed
        assert a.loaded is b.loaded  # the simulated recording, loaded once at start
        assert a.ident is b.ident
        assert a.diagnoses is b.diagnoses
        # A convention change in one tab is that tab's alone.
        first.panels.conventions.inputs["parallel_origin"].value = "paper"
        assert wait_for(lambda: first.controller.computed.choice.overrides)
        assert second.controller.computed.choice.overrides == ()
        assert abs(second.controller.computed.ident.table.rows[1].d) < 1e-3
        assert abs(first.controller.computed.ident.table.rows[1].d) > 0.1  # d2 ~ 112 mm
    finally:
        first_tab.close()
        second_tab.close()


def test_what_a_tab_loads_itself_is_not_shared() -> None:
    calls = []

    def compute(inputs, choice, previous):
        calls.append(inputs)
        return object()

    mine = Inputs(robot="irb140")
    first = demo_cache.shared_compute(compute, mine, None, None)  # type: ignore[arg-type]
    second = demo_cache.shared_compute(compute, mine, None, None)  # type: ignore[arg-type]
    assert first is not second and len(calls) == 2


def _fresh_transforms(path: Path, cfg: np.ndarray, joints) -> list[np.ndarray]:
    model = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=True)
    model.update_cfg(cfg)
    return [model.get_transform(j.child, j.parent) for j in joints]


def test_each_tab_poses_its_own_view_of_one_loaded_model() -> None:
    path = Path(load_robot("ur3").urdf)
    one, two = demo_cache.urdf_model(path), demo_cache.urdf_model(path)
    assert isinstance(one.urdf, yourdfpy.URDF)  # what ViserUrdf asks for
    assert one.urdf is not two.urdf and one.urdf.scene is two.urdf.scene  # meshes once
    joints = list(one.urdf.joint_map.values())
    rng = np.random.default_rng(3)
    q1, q2 = rng.uniform(-2, 2, size=(2, one.urdf.num_actuated_joints))
    one.urdf.update_cfg(q1)
    two.urdf.update_cfg(q2)
    # Interleaved reads, as two tabs' redraws would interleave.
    got1, got2 = [], []
    for j in joints:
        got1.append(one.urdf.get_transform(j.child, j.parent))
        got2.append(two.urdf.get_transform(j.child, j.parent))
    for got, want in zip(got1, _fresh_transforms(path, q1, joints), strict=True):
        np.testing.assert_allclose(got, want, atol=1e-12)
    for got, want in zip(got2, _fresh_transforms(path, q2, joints), strict=True):
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_a_changed_urdf_file_is_loaded_again(tmp_path: Path) -> None:
    source = Path(load_robot("irb140").urdf)
    copy = tmp_path / "arm.urdf"
    copy.write_bytes(source.read_bytes())
    before = demo_cache.urdf_model(copy)
    assert demo_cache.urdf_model(copy).urdf.scene is before.urdf.scene
    copy.write_text(source.read_text().replace("<robot ", "<robot  ", 1))  # another size
    assert demo_cache.urdf_model(copy).urdf.scene is not before.urdf.scene


def test_the_shared_results_are_bounded() -> None:
    """Servers started one after another in a process (tests) do not accumulate."""

    class Source:  # what share() reads of a LoadedSource
        def __init__(self) -> None:
            self.inputs = Inputs(robot="ur3")
            self.urdf_display = None

    sources = [Source() for _ in range(demo_cache.SHARED_SOURCES + 3)]
    for source in sources:
        demo_cache.share(source, warm=False)  # type: ignore[arg-type]
        demo_cache.shared_compute(lambda i, c, p: object(), source.inputs, None, None)  # type: ignore[arg-type]
    assert len(demo_cache._results) <= demo_cache.SHARED_SOURCES
    last = sources[-1]
    again = demo_cache.shared_compute(lambda i, c, p: object(), last.inputs, None, None)  # type: ignore[arg-type]
    assert again is demo_cache.shared_compute(lambda i, c, p: 1, last.inputs, None, None)  # type: ignore[arg-type]

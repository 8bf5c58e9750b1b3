"""Every line the viewer draws has its width in screen pixels (scene_style.LINE_UNITS),
and no arrow is viser's instanced kind (app.viewer.arrows draws them as lines and cones).

One kind of line keeps the page at one line shader program: a world-unit line in viser
is drawn twice (core and antialiasing fringe) with two programs of its own, which the
first table waited for in software WebGL (see LINE_UNITS). The check walks a demo tab
through every layer and every step of the construction, then reads each line node's
own units off the scene.
"""

from __future__ import annotations

import viser

from dhscope.app.viewer.scene_style import LINE_UNITS
from dhscope.app.viewer.step_model import step_count
from tests.viewer_clients import Tab

LINE_HANDLES = (viser.LineSegmentsHandle, viser.SplineCatmullRomHandle)


def test_every_line_of_a_demo_tab_is_in_screen_pixels(tab: Tab) -> None:
    controller = tab.controller
    ident = controller.computed.ident
    scene = tab.session.client.scene
    units: dict[str, str] = {}
    instanced: set[str] = set()

    def collect() -> None:
        for name, handle in scene._handle_from_node_name.items():
            if isinstance(handle, LINE_HANDLES):
                units[name] = handle.thickness_units
            if isinstance(handle, viser.ArrowsHandle):
                instanced.add(name)

    collect()
    for step in range(step_count(ident)):
        controller.stepper.show(ident, step, 4.0)
        collect()
    kinds = {name.rsplit("/", 1)[-1].rstrip("0123456789") for name in units}
    # The layers' circles, normals, sticks and cone rims, the step's normal, the
    # construction's faded frames and the labels' leaders were all there.
    assert {"circle", "segments", "links", "outline", "normal", "shaft"} <= kinds, sorted(kinds)
    assert not instanced, sorted(instanced)
    assert set(units.values()) == {LINE_UNITS}, {n: u for n, u in units.items() if u != LINE_UNITS}

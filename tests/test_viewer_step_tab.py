"""The Step tab's text size: the step's text and the construction's labels grow together."""

from __future__ import annotations

from viewer_clients import Tab

from dhscope.app.viewer.tabs.step_tab import TEXT_SIZES


def test_projector_text_size_scales_the_text_and_the_labels(tab: Tab) -> None:
    tab.panels.step.controls.value = "Next"
    board = tab.controller.stepper.labels
    assert board.placed and all(h.font_screen_scale == 1.0 for h in board._labels.values())
    normal = {p.keys[0]: p.rect for p in board.placed}
    tab.panels.step.text_size.value = "Projector"
    scale = TEXT_SIZES["Projector"]
    assert tab.session.state.view.text_scale == scale
    assert f"font-size: {scale:g}em" in tab.panels.step.text.content
    assert all(h.font_screen_scale == scale for h in board._labels.values())
    for placed in board.placed:  # the boxes laid out are as much larger
        key = placed.keys[0]
        if key in normal:
            x0, y0, x1, y1 = normal[key]
            big = placed.rect
            assert big[2] - big[0] > (x1 - x0) * 1.5 and big[3] - big[1] > (y1 - y0) * 1.5

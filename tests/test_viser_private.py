"""The one module that touches viser's internals: checked against the installed viser.

Truth: viser's own public construction (``add_slider(marks=...)``) and its version.
"""

from __future__ import annotations

import viser

from dhscope.app.viewer.viser_private import (
    VISER_VERSION_CHECKED,
    gui_uuid,
    is_button,
    set_slider_marks,
)


def test_the_installed_viser_is_the_one_the_adapter_was_checked_on() -> None:
    # An upgrade fails here first: re-read app/viewer/viser_private.py against it.
    assert viser.__version__ == VISER_VERSION_CHECKED


def test_marks_set_later_are_the_marks_add_slider_makes() -> None:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        first = ((0.0, "a"), (1.0, "b"))
        later = ((0.0, "rot"), (0.5, "shift"), (1.0, "twist"))
        slider = server.gui.add_slider("s", 0.0, 1.0, 0.1, 0.0, marks=first)
        made = server.gui.add_slider("t", 0.0, 1.0, 0.1, 0.0, marks=later)
        set_slider_marks(slider, later)
        assert slider._marks == made._marks
        button = server.gui.add_button("b")
        assert is_button(button) and not is_button(slider)
        assert gui_uuid(slider) != gui_uuid(made)
    finally:
        server.stop()

"""The Diagnostics tab: near-parallel pairs, where d is ill-determined."""

from __future__ import annotations

import viser

from dhscope.app.viewer.tabs.base import Wiring, set_content


class DiagnosticsTab:
    """The Diagnostics tab's handles.

    Args:
        gui: The tab's GUI, inside the tab's context.
        wiring: State, controller and syncing flag.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring) -> None:
        self._gui = gui
        self._w = wiring
        self.text = gui.add_markdown("")

    def show(self, text: str) -> None:
        """The diagnosis (markdown, escaped)."""
        with self._w.syncing():
            set_content(self.text, text)


__all__ = ["DiagnosticsTab"]

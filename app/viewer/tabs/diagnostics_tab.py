"""The Diagnostics tab: one card per near-parallel pair (where d is ill-determined),
each with a button that treats the pair as parallel."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import viser

from dhscope.app.viewer.tabs.base import Wiring, set_content

if TYPE_CHECKING:  # the cards module imports the tables module, which imports the tabs
    from dhscope.app.viewer.diagnosis_cards import PairCard


class DiagnosticsTab:
    """The Diagnostics tab's handles; the cards are rebuilt when the pairs change.

    Args:
        gui: The tab's GUI, inside the tab's context.
        wiring: State, controller and syncing flag.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring) -> None:
        self._gui = gui
        self._w = wiring
        self.text = gui.add_markdown("")
        """The line above the cards."""
        self._container = gui.add_folder("Near-parallel pairs", expand_by_default=True)
        self._layout: tuple[tuple[str, str], ...] | None = None
        self.cards: list[tuple[Any, viser.GuiMarkdownHandle, viser.GuiButtonHandle | None]] = []
        """Per card: its folder, body, and "treat as parallel" button (or None)."""
        self.buttons: dict[int, viser.GuiButtonHandle] = {}
        """"Treat as parallel" button per pair (frame index i)."""

    def show(self, summary: str, cards: Sequence[PairCard] = ()) -> None:
        """The summary line and the cards (handles kept when only numbers changed)."""
        layout = tuple((c.title, c.button_label) for c in cards)
        with self._w.syncing():
            set_content(self.text, summary)
            if layout != self._layout:
                for folder, _, _ in self.cards:
                    folder.remove()
                self.cards, self.buttons = [], {}
                self._container.visible = bool(cards)
                with self._container:
                    for card in cards:
                        folder = self._gui.add_folder(card.title)
                        with folder:
                            body = self._gui.add_markdown(card.body)
                            button = None
                            if card.treat_as_parallel is not None:
                                button = self._gui.add_button(
                                    card.button_label, icon=viser.Icon.EQUAL
                                )
                                self._w.wire(button.on_click)(self._treat(card))
                                self.buttons[card.index] = button
                        self.cards.append((folder, body, button))
                self._layout = layout
            else:
                for (_, body, _), card in zip(self.cards, cards, strict=True):
                    set_content(body, card.body)

    def _treat(self, card: PairCard) -> Callable[[Any], None]:
        assert card.treat_as_parallel is not None
        name, value = card.treat_as_parallel
        w = self._w

        def fn(_: Any) -> None:
            with w.state.lock:
                w.state.conventions = w.state.conventions.with_override(
                    name, value, has_nominal=w.has_nominal
                )

        return fn


__all__ = ["DiagnosticsTab"]

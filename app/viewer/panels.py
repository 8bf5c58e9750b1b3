"""The GUI of one browser tab: a status line above one tab group, one class per tab.

Callbacks only record the request in :class:`~app.viewer.state.SessionState` (under its
lock) and call ``request_update()``; the controller computes, then calls each tab's
``show*`` methods, which assign handle values inside :meth:`Wiring.syncing` so that the
assignments (which fire callbacks synchronously in viser) are not taken for user edits.
Degrees and millimetres exist only in the tabs and :mod:`app.viewer.typed`.
"""

from __future__ import annotations

from collections.abc import Sequence

import viser

from dhscope.app.viewer.state import SessionState
from dhscope.app.viewer.tabs import (
    ConventionsTab,
    DiagnosticsTab,
    JointSliderSpec,
    LayersTab,
    PanelActions,
    PlanTab,
    SessionTab,
    SourceTab,
    StepTab,
    TablesTab,
    TablesText,
    TakeTab,
    Wiring,
)
from dhscope.app.viewer.tabs.base import set_content
from dhscope.app.viewer.tabs.session_tab import EXPORTS
from dhscope.app.viewer.tabs.source_tab import NO_ROBOT
from dhscope.app.viewer.typed import (
    format_home,
    format_offsets,
    parse_home,
    parse_joint_types,
    parse_offsets,
    parse_order,
)

TABLES_LABEL = "Tables"
"""The Tables tab's label when the last change moved no cell."""


class Panels:
    """Every GUI element of one tab, built on ``client.gui``, grouped by tab.

    Args:
        gui: The tab's GUI (``client.gui``).
        state: The tab's state, written by the callbacks.
        actions: The controller.
        robot_names: Bundled robots for the menu.
        session_names: Session files for the menu.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        state: SessionState,
        actions: PanelActions,
        *,
        robot_names: Sequence[str],
        session_names: Sequence[str] = (),
    ) -> None:
        self.wiring = Wiring(state, actions)
        """State, controller and the syncing flag, shared by the tabs."""
        self.status = gui.add_markdown("**dhscope**: loading...")
        """One line: what is loaded, how it was identified, the last change."""
        self.tab_group = gui.add_tab_group()
        with self.tab_group.add_tab("Load", viser.Icon.ROBOT):
            self.source = SourceTab(gui, self.wiring, robot_names)
        with self.tab_group.add_tab("Conventions", viser.Icon.ADJUSTMENTS):
            self.conventions = ConventionsTab(gui, self.wiring)
        self.tables_tab = self.tab_group.add_tab(TABLES_LABEL, viser.Icon.TABLE)
        """The Tables tab: its label says how many cells the last change moved."""
        with self.tables_tab:
            self.tables = TablesTab(gui, self.wiring)
        with self.tab_group.add_tab("Diagnostics", viser.Icon.ALERT_TRIANGLE):
            self.diagnostics = DiagnosticsTab(gui, self.wiring)
        with self.tab_group.add_tab("Take", viser.Icon.TIMELINE):
            self.take = TakeTab(gui, self.wiring)
        with self.tab_group.add_tab("Step", viser.Icon.STAIRS):
            self.step = StepTab(gui, self.wiring)
        with self.tab_group.add_tab("Plan", viser.Icon.CHART_LINE):
            self.plan = PlanTab(gui, self.wiring)
        with self.tab_group.add_tab("View", viser.Icon.EYE):
            self.layers = LayersTab(gui, self.wiring)
        with self.tab_group.add_tab("Session", viser.Icon.DEVICE_FLOPPY):
            self.session = SessionTab(gui, self.wiring, session_names)
        self.wiring.on_refused = self._show_refused

    def _show_refused(self) -> None:
        self.source.show_refused()
        self.conventions.show_refused()
        self.take.show_refused()

    def show_changed_cells(self, count: int) -> None:
        """The Tables tab's label: ``Tables (2 changed)`` until the next change."""
        label = f"{TABLES_LABEL} ({count} changed)" if count else TABLES_LABEL
        tab = self.tables_tab
        if tab._label != label:
            # viser 1.1.1 has no public setter for a tab's label: set it and resend the
            # tab group's labels, as its own icon setter does.
            tab._label = label
            tab._parent._rebuild_tab_props()

    def show_status(self, text: str) -> None:
        """The line above the tabs."""
        with self.wiring.syncing():
            set_content(self.status, text)


__all__ = [
    "EXPORTS",
    "NO_ROBOT",
    "JointSliderSpec",
    "PanelActions",
    "Panels",
    "TablesText",
    "format_home",
    "format_offsets",
    "parse_home",
    "parse_joint_types",
    "parse_offsets",
    "parse_order",
]

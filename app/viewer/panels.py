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
from dhscope.identify.io.segment import TakeSplit

TABLES_LABEL = "Tables"
"""The Tables tab's label when the last change moved no cell."""

TAB_LABELS = ("Load", "Rules", TABLES_LABEL, "Checks", "Step", "View")
"""The panel's tabs, in order. Six short labels without icons fit one row of the
large panel (384 px: 329 px of labels at viser's 12.6 px font, room for a wider
system font); nine labelled tabs with icons took two rows (724 px) at any window
size. A continuous take, planning a recording and sessions are folders of Load; the
downloads a folder of Tables."""

START_HERE = (
    "**Start here.** What is loaded is identified already: open **Step** and tick "
    "*Show the construction* to watch the DH frames built one at a time (keys ← → "
    "step, space plays), or **Tables** for the DH table. Load your own robot, URDF or "
    "recordings below."
)
"""The first lines of the Load tab (the first screen): a newcomer's first step."""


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
        load, rules, tables, checks, step, view = TAB_LABELS
        self.wiring = Wiring(state, actions)
        """State, controller and the syncing flag, shared by the tabs."""
        self.status = gui.add_markdown("**dhscope**: loading...")
        """One line: what is loaded, how it was identified, the last change."""
        self.tab_group = gui.add_tab_group()
        with self.tab_group.add_tab(load):
            self.start_here = gui.add_markdown(START_HERE)
            """A newcomer's first step (the first screen)."""
            self.source = SourceTab(gui, self.wiring, robot_names)
            self.take_folder = gui.add_folder("Continuous take", visible=False)
            """Shown while a continuous take is loaded (its timeline and cut)."""
            with self.take_folder:
                self.take = TakeTab(gui, self.wiring)
            with gui.add_folder("Plan a recording", expand_by_default=False):
                self.plan = PlanTab(gui, self.wiring)
            with gui.add_folder("Session", expand_by_default=False):
                self.session = SessionTab(gui, self.wiring, session_names)
        with self.tab_group.add_tab(rules):
            self.conventions = ConventionsTab(gui, self.wiring)
        self.tables_tab = self.tab_group.add_tab(tables)
        """The Tables tab: its label says how many cells the last change moved."""
        with self.tables_tab:
            self.tables = TablesTab(gui, self.wiring)
            with gui.add_folder("Download", expand_by_default=False):
                self.session.add_exports(gui)
        with self.tab_group.add_tab(checks):
            self.diagnostics = DiagnosticsTab(gui, self.wiring)
        with self.tab_group.add_tab(step):
            self.step = StepTab(gui, self.wiring)
        with self.tab_group.add_tab(view):
            self.layers = LayersTab(gui, self.wiring)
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

    def show_take(self, split: TakeSplit | None) -> None:
        """The continuous take's folder (shown only while a take is loaded) and its content."""
        self.take_folder.visible = split is not None
        self.take.update(split)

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

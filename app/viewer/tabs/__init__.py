"""One small class per panel tab; each owns its handles and shows what the controller
computed. Callbacks only record requests (:class:`~app.viewer.tabs.base.Wiring`)."""

from dhscope.app.viewer.tabs.base import PanelActions, Wiring
from dhscope.app.viewer.tabs.conventions_tab import ConventionsTab
from dhscope.app.viewer.tabs.diagnostics_tab import DiagnosticsTab
from dhscope.app.viewer.tabs.layers_tab import JointSliderSpec, LayersTab
from dhscope.app.viewer.tabs.plan_tab import PlanTab
from dhscope.app.viewer.tabs.session_tab import SessionTab
from dhscope.app.viewer.tabs.source_tab import SourceTab
from dhscope.app.viewer.tabs.step_tab import StepTab
from dhscope.app.viewer.tabs.tables_tab import TablesTab, TablesText
from dhscope.app.viewer.tabs.take_tab import TakeTab

__all__ = [
    "ConventionsTab",
    "DiagnosticsTab",
    "JointSliderSpec",
    "LayersTab",
    "PanelActions",
    "PlanTab",
    "SessionTab",
    "SourceTab",
    "StepTab",
    "TablesTab",
    "TablesText",
    "TakeTab",
    "Wiring",
]

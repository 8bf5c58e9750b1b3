"""One small class per panel tab; each owns its handles and shows what the controller
computed. Callbacks only record requests (:class:`~app.viewer.tabs.base.Wiring`)."""

from dhscope.app.viewer.tabs.base import PanelActions, Wiring
from dhscope.app.viewer.tabs.conventions import ConventionsTab
from dhscope.app.viewer.tabs.diagnostics import DiagnosticsTab
from dhscope.app.viewer.tabs.layers import JointSliderSpec, LayersTab
from dhscope.app.viewer.tabs.plan import PlanTab
from dhscope.app.viewer.tabs.session import SessionTab
from dhscope.app.viewer.tabs.source import SourceTab
from dhscope.app.viewer.tabs.step import StepTab
from dhscope.app.viewer.tabs.tables import TablesTab, TablesText
from dhscope.app.viewer.tabs.take import TakeTab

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

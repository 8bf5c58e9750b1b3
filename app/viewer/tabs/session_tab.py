"""Sessions (a folder of the Load tab): save, load and upload them; and the downloads
(a folder of the Tables tab, built by :meth:`SessionTab.add_exports`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import viser

from dhscope.app.viewer.state import ExportKind, SessionLoad
from dhscope.app.viewer.tabs.base import Wiring
from dhscope.app.viewer.tabs.step_tab import assign
from dhscope.identify.errors import InputError

EXPORTS: tuple[tuple[ExportKind, str], ...] = (
    ("yaml", "DH table (YAML)"),
    ("csv", "DH table (CSV)"),
    ("markdown", "DH table (Markdown)"),
    ("latex", "DH table (LaTeX)"),
    ("urdf", "Identified robot (URDF)"),
    ("rtb", "Robotics Toolbox DHRobot"),
    ("lecture", "Step-by-step lecture (offline HTML)"),
)
"""Export buttons: kind and label."""

MIME_SESSION = ".yaml,.yml"
"""File types offered by the session upload."""


class SessionTab:
    """The session folder's handles, and the download buttons once :meth:`add_exports` ran.

    Args:
        gui: The tab's GUI, inside the session folder's context.
        wiring: State, controller and syncing flag.
        session_names: Session files for the menu.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring, session_names: Sequence[str]) -> None:
        self._w = wiring
        w = wiring
        self.export_buttons: dict[ExportKind, viser.GuiButtonHandle] = {}
        self.session_name = gui.add_text(
            "Name", "my-session", hint="Saved as sessions/<name>.yaml on the server."
        )
        self.save_session = gui.add_button("Save session", icon=viser.Icon.DEVICE_FLOPPY)
        self.session_choice = gui.add_dropdown(
            "Saved sessions", tuple(session_names) or ("",), initial_value=None
        )
        self.load_session = gui.add_button("Load session", icon=viser.Icon.FOLDER_OPEN)
        self.session_upload = gui.add_upload_button(
            "Open session file", icon=viser.Icon.UPLOAD, mime_type=MIME_SESSION
        )

        @w.wire(self.save_session.on_click)
        def _(_: Any) -> None:
            name = self.session_name.value
            w.edit(lambda s: setattr(s.requests, "save", name))

        @w.wire(self.load_session.on_click)
        def _(_: Any) -> None:
            name = self.session_choice.value
            if not name:
                raise InputError("no saved session chosen", "session")
            w.edit(lambda s: setattr(s.requests, "load", SessionLoad(name=name)))

        @w.wire(self.session_upload.on_upload)
        def _(event: Any) -> None:
            upload = w.uploaded(event.target)
            w.edit(lambda s: setattr(s.requests, "load", SessionLoad(upload=upload)))

    def add_exports(self, gui: viser.GuiApi) -> None:
        """The download buttons (:data:`EXPORTS` and the session), where ``gui`` adds now."""
        for kind, label in (*EXPORTS, ("session", "Session (YAML)")):
            button = gui.add_button(label, icon=viser.Icon.DOWNLOAD)
            self.export_buttons[kind] = button
            self._w.wire(button.on_click)(self._export_callback(kind))

    def _export_callback(self, kind: ExportKind) -> Callable[[Any], None]:
        def fn(_: Any) -> None:
            self._w.edit(lambda s: s.requests.exports.append(kind))

        return fn

    def show_sessions(self, names: Sequence[str]) -> None:
        """The saved sessions menu."""
        options = tuple(names) or ("",)
        with self._w.syncing():
            if tuple(self.session_choice.options) != options:
                current = self.session_choice.value
                self.session_choice.options = options
                if current in options:
                    assign(self.session_choice, current)


__all__ = ["EXPORTS", "SessionTab"]

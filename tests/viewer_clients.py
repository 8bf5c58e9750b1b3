"""What the viewer's tests and benchmarks share: headless tabs and independent truth.

A :class:`HeadlessClient` opens viser's websocket with the matching protocol
version, sends the first camera message (viser registers a client only then),
and drains whatever the server sends, so that the server's per-tab code
(``on_client_connect``, ``client.gui``, ``client.scene``) runs exactly as for a
browser tab. :func:`open_tab` wraps one in a :class:`Tab` that records the tab's
notifications and downloads; :func:`upload` and :func:`click` act on its handles
as viser does for a browser. :func:`library_table` is the truth a tab's table is
checked against, computed by the library outside the viewer.
"""

from __future__ import annotations

import html
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import msgspec
import numpy as np
import viser
from viser import GuiEvent, _messages
from viser._gui_handles import UploadedFile
from websockets.sync.client import connect

from dhscope.app.viewer.app import ClientSession, ViewerApp
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.pipeline import identify

CONNECT_TIMEOUT = 10.0
"""Seconds to wait for the server to register a client (it takes ~0.1 s)."""


class HeadlessClient:
    """One fake browser tab connected to ``server``."""

    def __init__(self, server: viser.ViserServer) -> None:
        before = set(server.get_clients())
        url = f"ws://127.0.0.1:{server.get_port()}"
        self._ws = connect(url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
        self.received_bytes = 0
        """Bytes the server sent this tab (the drain counts them)."""
        self._closed = False
        self._drain = threading.Thread(target=self._read, daemon=True)
        self._drain.start()
        camera = _messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0),
            position=(1.0, -1.0, 1.0),
            fov=1.0,
            near=0.01,
            far=100.0,
            image_height=720,
            image_width=1280,
            look_at=(0.0, 0.0, 0.3),
            up_direction=(0.0, 0.0, 1.0),
        )
        self._ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
        deadline = time.monotonic() + CONNECT_TIMEOUT
        while time.monotonic() < deadline:
            new = set(server.get_clients()) - before
            if new:
                self.client_id = new.pop()
                self.client = server.get_clients()[self.client_id]
                return
            time.sleep(0.01)
        raise TimeoutError("the viser server did not register the headless client")

    def _read(self) -> None:
        try:
            while not self._closed:
                message = self._ws.recv()
                self.received_bytes += len(message)
        except Exception:
            return

    def send_update(self, uuid: str, value: object) -> None:
        """What a browser sends when the user edits an input (viser's GuiUpdateMessage)."""
        message = _messages.GuiUpdateMessage(uuid, {"value": value})
        self._ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def close(self) -> None:
        """Disconnect (the server runs its disconnect callbacks)."""
        self._closed = True
        self._ws.close()


def wait_for(
    predicate: Callable[[], object], timeout: float = 20.0, interval: float = 0.02
) -> bool:
    """Poll ``predicate()`` until true or ``timeout`` seconds passed."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())


@dataclass
class Tab:
    """One headless tab: its client, session, and what it was notified of / sent."""

    headless: HeadlessClient
    session: ClientSession
    notes: list[tuple[str, str, dict]] = field(default_factory=list)
    downloads: list[tuple[str, bytes]] = field(default_factory=list)

    @property
    def panels(self):
        return self.session.panels

    @property
    def controller(self):
        return self.session.controller

    @property
    def table(self) -> np.ndarray:
        """The identified table in mm and degrees."""
        arr = self.controller.computed.ident.table.as_array().copy()
        arr[:, [0, 2]] *= 1e3
        arr[:, [1, 3]] = np.degrees(arr[:, [1, 3]])
        return arr

    def errors(self) -> list[tuple[str, str, dict]]:
        return [n for n in self.notes if n[2].get("color") == "red"]


def connect_tab(app: ViewerApp) -> tuple[HeadlessClient, ClientSession]:
    """A new headless tab of ``app`` and its session, once its first identification
    and its diagnosis are drawn."""
    headless = HeadlessClient(app.server)

    def built() -> ClientSession | None:
        session = app.session(headless.client_id)
        computed = None if session is None else session.controller.computed
        return session if computed is not None and computed.diagnoses is not None else None

    assert wait_for(built), "the tab's session was not built"
    session = built()
    assert session is not None
    return headless, session


def open_tab(app: ViewerApp) -> Tab:
    """A new tab of ``app``, once its first identification is drawn."""
    headless, session = connect_tab(app)
    tab = Tab(headless, session)
    client = session.client
    client.add_notification = lambda title, body, **kw: tab.notes.append((title, body, kw))  # type: ignore[method-assign]
    client.send_file_download = lambda name, data, **kw: tab.downloads.append((name, data))  # type: ignore[method-assign]
    return tab


def plain(markdown: str) -> str:
    """Markdown as read on screen: escapes undone (``\\.`` -> ``.``, ``&#39;`` -> ``'``)."""
    return html.unescape(markdown).replace("\\", "")


def upload(handle, name: str, content: bytes) -> None:
    """What viser does when a browser finishes an upload: set the value, fire the callbacks."""
    handle._impl.value = UploadedFile(name=name, content=content)
    for cb in list(handle._impl.update_cb):
        cb(GuiEvent(client=None, client_id=None, target=handle))


def click(button) -> None:
    """A button press (viser: assigning a button's value fires on_click)."""
    button.value = True


def library_table(loaded: Any, preset: str = "recommended", **overrides: Any) -> DHTable:
    """The library's own identification of a viewer source's recording (``loaded``, a
    ``LoadedSource``) under ``preset`` and ``overrides``: the truth a tab's table is
    checked against, computed outside the viewer."""
    has_nominal = loaded.nominal is not None or loaded.chain is not None
    conv = resolve_conventions(preset, has_nominal=has_nominal, **overrides)
    return identify(
        loaded.recording,
        loaded.joint_types,
        conv,
        home=loaded.home if getattr(loaded, "home_given", True) else None,
        nominal=loaded.nominal,
        tracked_offsets=loaded.tracked_offsets,
    ).table


def human_rows(table: DHTable) -> np.ndarray:
    """(n, 4) a mm, alpha deg, d mm, theta deg: a DH table as the viewer shows it."""
    return np.array(
        [[r.a * 1e3, np.degrees(r.alpha), r.d * 1e3, np.degrees(r.theta)] for r in table.rows]
    )


def compute_afresh(session: Any, monkeypatch: Any) -> None:
    """Every convention change of ``session`` (a ``ClientSession``) computed anew, with
    no per-tab cache and no results shared between tabs: races with the compute are
    then there to see on every change (for tests that time edits against it)."""
    from dhscope.app.viewer import controller

    session.controller.computer.cached = lambda *args: None
    demo = getattr(controller, "demo_cache", None)
    if demo is not None:  # the startup source's results, shared by every tab
        monkeypatch.setattr(demo, "shared_compute", lambda compute, *args: compute(*args))

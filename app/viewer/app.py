"""The viser server of ``dhscope serve``, and one :class:`ClientSession` per browser tab.

The server's own scene and GUI (shared by every tab) stay empty: each tab gets its
state, panels, controller and scene nodes in ``on_client_connect``, built on
``client.gui`` and ``client.scene``, so that nothing one tab loads or changes reaches
another. The startup source is loaded once and shared read-only by the tabs.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import logging
import sys
import threading
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import viser

from dhscope.app.sessions import SESSIONS_DIR_DEFAULT
from dhscope.app.viewer import demo_cache, icon_cache
from dhscope.app.viewer.controller import Controller
from dhscope.app.viewer.panels import Panels
from dhscope.app.viewer.sources import (
    DEFAULT_MAX_UPLOAD_BYTES,
    LoadedSource,
    load_source,
    resolve_source,
)
from dhscope.app.viewer.state import ConventionChoice, Inputs, SessionState
from dhscope.app.viewer.upload_notices import UploadNotices
from dhscope.app.viewer.uploads import UploadGuard
from dhscope.identify.geometry.conventions import DHConvention
from dhscope.identify.io.robots import bundled_robot_names

log = logging.getLogger(__name__)

DEFAULT_HOST = "127.0.0.1"
"""Listen on this machine only: the viewer reads uploads and writes sessions, so
exposing it to a network is the user's explicit choice (``--host``)."""

DEFAULT_PORT = 8080
"""viser's usual port (a busy port moves to the next free one)."""

BRAND_COLOR = (31, 119, 180)
"""Accent colour of the panel (the first joint's colour)."""

CONTROL_WIDTH: Literal["small", "medium", "large"] = "large"
"""Panel width: the DH tables have six columns of numbers."""

GRID_EXTENTS = 3.0
"""Floor grid side, in multiples of the recording's extent."""

GRID_CELL = 0.05
"""Floor grid cell (m): 5 cm cells, 25 cm sections, readable at arm scale."""


def return_memory() -> None:
    """Collect a closed tab's cycles now and hand freed heap back to the system.

    A tab's session is a web of cycles (handles, callbacks, controller), freed by the
    cycle collector, not at once; and glibc keeps what each connect thread freed in
    that thread's arena (~12 MB a tab, in RSS, though free). ``malloc_trim`` gives it
    back, so that the server's memory comes back when tabs close. Best effort: other
    C libraries have no ``malloc_trim`` and are left alone.
    """
    gc.collect()
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            libc.malloc_trim(0)
        except (OSError, AttributeError):
            pass


@dataclass(frozen=True)
class ServeConfig:
    """How ``dhscope serve`` runs."""

    source: str | None = None
    """Bundled robot, URDF, recordings or session; None: the demo (UR3, simulated)."""
    host: str = DEFAULT_HOST
    """Interface to listen on."""
    port: int = DEFAULT_PORT
    """Port (0: any free one)."""
    sessions_dir: Path = field(default_factory=lambda: SESSIONS_DIR_DEFAULT)
    """Folder of saved sessions."""
    saved_sessions: bool = True
    """Tabs list, open and save the folder's sessions (``serve`` turns it off for a
    host other than loopback unless ``--shared-sessions``)."""
    max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES
    """Largest accepted upload."""
    verbose: bool = False
    """Let viser print its own connection messages."""
    robot: str | None = None
    """Bundled robot whose protocol goes with recordings given as ``source`` (``serve
    take.csv --robot ur3``: a continuous take is split into its joints)."""
    dh: DHConvention | None = None
    """The DH convention every new tab opens in (``--dh``; the Standard / Modified
    switch); None: the one a session source was saved in, else standard."""


class ClientSession:
    """Everything of one browser tab: state, controller, panels, scene.

    Args:
        client: The tab.
        config: Server settings.
        inputs: The startup inputs (immutable, shared).
        conventions: The startup conventions.
        shared: Sources already loaded (read-only).
        dh: The DH convention the tab opens in.
        description: The startup session's description (shown on the Load tab).
    """

    def __init__(
        self,
        client: viser.ClientHandle,
        config: ServeConfig,
        inputs: Inputs,
        conventions: ConventionChoice,
        shared: tuple[LoadedSource, ...] = (),
        dh: DHConvention = "standard",
        *,
        description: str = "",
    ) -> None:
        self.client = client
        self.state = SessionState(inputs=inputs, conventions=conventions)
        self.state.view.dh = dh
        self.notices = UploadNotices(client)
        """Notifications of uploads, in place of viser's."""
        self.controller = Controller(
            client,
            self.state,
            sessions_dir=config.sessions_dir,
            saved_sessions=config.saved_sessions,
            max_upload_bytes=config.max_upload_bytes,
            shared=shared,
            notices=self.notices,
        )
        client.gui.configure_theme(
            show_share_button=False, brand_color=BRAND_COLOR, control_width=CONTROL_WIDTH
        )
        self.panels = Panels(
            client.gui,
            self.state,
            self.controller,
            robot_names=bundled_robot_names(),
            session_names=self.controller.session_names(),
        )
        self.panels.wiring.transfer_of = self.notices.transfer_of
        for button in (
            self.panels.source.recording_upload,
            self.panels.source.urdf_upload,
            self.panels.session.session_upload,
            self.panels.tables.compare_upload,
        ):
            self.notices.watch(button)
        self.controller.attach(self.panels)
        self.uploads = UploadGuard(
            client,
            config.max_upload_bytes,
            self.notices.refuse_dropped,
        )
        """The upload cap, enforced while the parts arrive."""
        self.controller.on_new_source = self._aim_camera
        self.controller.describe_session(inputs, description)
        self.controller.request_update()
        self._aim_camera()

    def _aim_camera(self) -> None:
        """Look at the robot from the front-right, above (z up), and lay a floor grid."""
        scale = self.controller.layers.scale
        if scale is None:
            return
        centre = (scale.lo + scale.hi) / 2
        # Framed left of the panel (a quarter of the canvas is under it).
        self.controller.director.aim()
        size = GRID_EXTENTS * scale.extent
        self.client.scene.add_grid(
            "/dhscope_grid",
            width=size,
            height=size,
            cell_size=GRID_CELL,
            section_size=GRID_CELL * 5,
            position=(centre[0], centre[1], min(float(scale.lo[2]), 0.0)),
        )

    def close(self) -> None:
        """The tab is gone."""
        self.controller.close()
        self.panels.plan.worker.close()


class ViewerApp:
    """The viewer server.

    Args:
        config: How to run.

    Raises:
        InputError: (from :meth:`start`) a startup source that cannot be loaded.
    """

    def __init__(self, config: ServeConfig) -> None:
        self.config = config
        self.server: viser.ViserServer | None = None
        self.sessions: dict[int, ClientSession] = {}
        """Live tabs by client id."""
        self._lock = threading.Lock()
        self._building: set[int] = set()
        """Tabs whose session is being built (connect handler running)."""
        self._gone: set[int] = set()
        """Tabs that disconnected while their session was being built: the connect
        handler closes and drops the session it finishes, instead of storing it."""
        self.dropped_while_building = 0
        """Sessions closed by the connect handler because their tab had gone."""
        self._inputs: Inputs | None = None
        self._conventions = ConventionChoice()
        self._dh: DHConvention = "standard"
        self._description = ""
        """The startup session's description (empty for any other source)."""
        self._shared: tuple[LoadedSource, ...] = ()

    def start(self) -> viser.ViserServer:
        """Load the startup source (fails before listening if it is bad), then serve."""
        startup = resolve_source(self.config.source)
        self._inputs, self._conventions = startup.inputs, startup.conventions
        self._dh = self.config.dh or startup.dh or "standard"
        self._description = startup.description
        if self.config.robot is not None:
            self._inputs = replace(self._inputs, robot=self.config.robot)
        loaded = load_source(self._inputs, max_bytes=self.config.max_upload_bytes)
        self._shared = (demo_cache.share(loaded),)  # tabs share what they compute of it
        server = viser.ViserServer(
            host=self.config.host,
            port=self.config.port,
            label="dhscope",
            verbose=self.config.verbose,
        )
        server.gui.configure_theme(
            show_share_button=False, brand_color=BRAND_COLOR, control_width=CONTROL_WIDTH
        )
        # A technical scene needs neither shadows nor image-based lighting; both cost
        # the most to render (software WebGL: 2 fps with them, 45 fps without).
        server.scene.configure_environment_map(None)
        server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)
        icon_cache.warm()  # before the first tab needs them (0.7-3 s of its GUI)
        self.server = server
        return server

    @property
    def url(self) -> str:
        """Where the viewer is served."""
        assert self.server is not None, "start() first"
        host = self.server.get_host()
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
        if ":" in shown:  # IPv6
            shown = f"[{shown}]"
        return f"http://{shown}:{self.server.get_port()}"

    def _connect(self, client: viser.ClientHandle) -> None:
        """Build the tab's session; if the tab closed meanwhile, close it and drop it.

        viser may run the disconnect handler while this one is still building (the
        build takes ~0.1-1 s): a session stored after that would never be removed.
        Both handlers meet under the lock: whichever runs second cleans up.
        """
        assert self._inputs is not None
        cid = client.client_id
        with self._lock:
            self._building.add(cid)
        try:
            session = ClientSession(
                client,
                self.config,
                self._inputs,
                self._conventions,
                self._shared,
                self._dh,
                description=self._description,
            )
        except Exception:
            with self._lock:
                self._building.discard(cid)
                gone = cid in self._gone
                self._gone.discard(cid)
            if not gone:
                log.exception("could not build the session of client %s", cid)
                client.add_notification(
                    "Internal error", "the viewer could not start for this tab", color="red"
                )
            return
        with self._lock:
            self._building.discard(cid)
            gone = cid in self._gone
            self._gone.discard(cid)
            if not gone:
                self.sessions[cid] = session
            else:
                self.dropped_while_building += 1
        if gone:
            session.close()
            del session
            return_memory()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        with self._lock:
            session = self.sessions.pop(cid, None)
            if session is None and cid in self._building:
                self._gone.add(cid)
        if session is not None:
            session.close()
            del session
            return_memory()

    @property
    def building(self) -> int:
        """Tabs whose session is being built right now (for tests and monitoring)."""
        with self._lock:
            return len(self._building)

    def session(self, client_id: int) -> ClientSession | None:
        """The session of a tab, once built."""
        with self._lock:
            return self.sessions.get(client_id)

    def stop(self) -> None:
        """Stop serving and every tab's player."""
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for session in sessions:
            session.close()
        if self.server is not None:
            self.server.stop()
            self.server = None


__all__ = [
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "ClientSession",
    "ServeConfig",
    "ViewerApp",
    "return_memory",
]

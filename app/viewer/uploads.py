"""The upload cap, enforced while a tab's file chunks arrive.

viser 1.1.1 has no upload limit: ``GuiApi._handle_file_transfer_start`` records
the transfer the browser announces (name, ``part_count``, ``size_bytes``) and
``_handle_file_transfer_part`` keeps every 512 KiB part in memory until all have
arrived, then joins them and fires ``on_upload``. A cap checked in ``on_upload``
comes after the whole file (a 200 MB upload: +311 MB of server memory) and a
client announcing 1000 parts holds them all.

:class:`UploadGuard` wraps those two handlers of one tab, in the tab's connection's
handler list (:func:`~app.viewer.viser_private.incoming_handlers`: viser registers
the bound methods there when the tab's ``client.gui`` is made; the wrappers take
their places, so dispatch order is unchanged). A transfer announced over the cap,
or beyond :data:`MAX_UPLOADS_IN_FLIGHT`, is never recorded; one whose parts add up
to more than the cap (or than it announced) is dropped, parts and all, at the first
part over. The guard counts the bytes it let through per transfer under its own lock
(:data:`_RECEIVED`, kept in viser's record of the transfer), never from viser's count,
which a part reaches only after the guard has passed it. (viser 1.1.1 calls these
handlers one message at a time on its event loop; the lock keeps the count right if a
later version, or a test, calls them from several threads.) The tab is told in a
notification; its other state is untouched. If
viser's internals differ (another version), the guard says so in the log and the
post-upload check in the controller still refuses oversize files.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

import viser

from dhscope.app.viewer.viser_private import (
    FileTransferPart,
    FileTransferStartUpload,
    incoming_handlers,
    release_upload,
    upload_handlers,
    upload_states,
)

log = logging.getLogger(__name__)

MAX_UPLOADS_IN_FLIGHT = 2
"""Transfers one tab may have under way at once: the upload button sends one file
per click, so more is a crafted client multiplying the cap."""


_RECEIVED = "dhscope_received_bytes"
"""Key, in viser's record of a transfer, of the bytes the guard has let through."""


def _mb(n: int) -> str:
    return f"{n / 2**20:.1f} MB"


def _safe_name(name: object) -> str:
    """An upload name for a notification: printable, short, no markup characters."""
    text = "".join(c for c in str(name) if c.isprintable() and c not in "<>&[]()`*_")
    return text[:80] or "upload"


class UploadGuard:
    """Enforce ``max_bytes`` on one tab's uploads as their parts arrive.

    Args:
        client: The tab.
        max_bytes: Largest accepted upload (bytes).
        notify: Called with (title, body) when an upload is refused.
    """

    def __init__(
        self,
        client: viser.ClientHandle,
        max_bytes: int,
        notify: Callable[[str, str], None],
    ) -> None:
        self._gui: Any = client.gui
        self._max = int(max_bytes)
        self._notify = notify
        self._lock = threading.Lock()
        self.refused = 0
        """Uploads refused or dropped so far (for tests and monitoring)."""
        self.installed = False
        """Both handlers were found and wrapped."""
        try:
            handlers = incoming_handlers(client)
            start = handlers[FileTransferStartUpload]
            part = handlers[FileTransferPart]
            start_handler, part_handler = upload_handlers(self._gui)
            i = start.index(start_handler)
            j = part.index(part_handler)
        except (AttributeError, KeyError, ValueError):
            log.warning("viser's upload handlers not found: the upload cap applies after upload")
            return
        self._start_orig = start[i]
        self._part_orig = part[j]
        start[i] = self._start
        part[j] = self._part
        self.installed = True

    def _refuse(self, name: object, why: str) -> None:
        self.refused += 1
        try:
            self._notify("Upload refused", f"{_safe_name(name)}: {why}")
        except Exception:  # the tab may be gone
            log.debug("upload refusal not sent", exc_info=True)

    def _release(self, component: str | None, transfer: str, size: int) -> None:
        """Let the browser's upload button go: it stays disabled until the server
        acknowledges every byte, and a refused transfer is never acknowledged.

        The acknowledgement of the whole size re-enables it at once; viser's own
        "File uploaded successfully" notification, which that acknowledgement would
        complete, is removed first (an update of a removed notification is a no-op
        in the client), so the refusal is the only word about the file.
        """
        try:
            release_upload(self._gui, component, transfer, size)
        except Exception:  # the tab may be gone
            log.debug("upload release not sent", exc_info=True)

    def _start(self, client_id: Any, message: FileTransferStartUpload) -> None:
        size, parts = int(message.size_bytes), int(message.part_count)
        states = upload_states(self._gui)
        if size < 0 or parts < 0 or size > self._max:
            self._refuse(
                message.filename,
                f"{_mb(size)} is over the upload limit of {_mb(self._max)}",
            )
            self._release(message.source_component_uuid, message.transfer_uuid, size)
            return
        while len(states) >= MAX_UPLOADS_IN_FLIGHT:
            # A transfer the browser abandoned would block the tab: the oldest goes.
            stale = states.pop(next(iter(states)))
            self._refuse(stale["filename"], "not finished before newer uploads: dropped")
        self._start_orig(client_id, message)

    def _part(self, client_id: Any, message: FileTransferPart) -> None:
        states = upload_states(self._gui)
        with self._lock:
            state = states.get(message.transfer_uuid)
            if state is not None:
                total = int(state.get(_RECEIVED, 0)) + len(message.content)
                over = total > min(self._max, int(state["total_bytes"]))
                if over:
                    # More than allowed, or than announced: drop what was buffered.
                    states.pop(message.transfer_uuid, None)
                else:
                    state[_RECEIVED] = total
        if state is not None and over:
            self._refuse(
                state["filename"],
                f"{_mb(total)} sent, over the upload limit of {_mb(self._max)} "
                f"or the {_mb(int(state['total_bytes']))} announced: dropped",
            )
            self._release(
                message.source_component_uuid,
                message.transfer_uuid,
                int(state["total_bytes"]),
            )
            return
        self._part_orig(client_id, message)


__all__ = ["MAX_UPLOADS_IN_FLIGHT", "UploadGuard"]

"""One notification per upload that says what became of the file, in place of viser's.

viser's client shows "File uploaded successfully" when the last chunk is acknowledged,
before the server has looked at the file: a refusal then contradicts it. For the
upload buttons it watches, this module hides viser's notification as soon as the
transfer starts (its id is ``upload-<transfer uuid>``; later updates of a hidden
notification are no-ops in the client) and shows its own "Receiving j1.csv" instead,
which the controller turns into the outcome: staged (green, closes itself) or
refused (red, stays). Uploads made without a transfer (tests assigning values in
Python) have no notice; the controller notifies those as before.
"""

from __future__ import annotations

import threading
from typing import Any

import viser

from dhscope.app.viewer.viser_private import (
    FileTransferStartUpload,
    gui_uuid,
    hide_notification,
    incoming_handlers,
    is_removed,
    upload_states,
)

NOTICE_SECONDS = 6.0
"""Seconds an accepted upload's notification stays."""


class UploadNotices:
    """The upload notifications of one tab.

    Args:
        client: The tab.
    """

    def __init__(self, client: viser.ClientHandle) -> None:
        self._client = client
        self._lock = threading.Lock()
        self._watched: set[str] = set()
        self._latest: dict[str, str] = {}
        self._notices: dict[str, viser.NotificationHandle] = {}
        self._names: dict[str, str] = {}
        self._last_ok: viser.NotificationHandle | None = None
        # Right after viser's own start handler (which the upload cap wraps in place):
        # when this one runs, the transfer is recorded, or refused at its start.
        handlers = incoming_handlers(client).setdefault(FileTransferStartUpload, [])
        gui = client.gui
        at = next(
            (k + 1 for k, h in enumerate(handlers) if getattr(h, "__self__", None) is gui),
            len(handlers),
        )
        handlers.insert(at, self._on_start)

    def watch(self, handle: Any) -> None:
        """Replace viser's notification for uploads through this button."""
        self._watched.add(gui_uuid(handle))

    def _on_start(self, client_id: int, message: FileTransferStartUpload) -> None:
        uuid = message.source_component_uuid
        if uuid not in self._watched:
            return
        transfer = message.transfer_uuid
        hide_notification(self._client, f"upload-{transfer}")
        if transfer not in self._states():
            return  # refused at its start (the upload cap): that refusal is the notice
        size = message.size_bytes
        shown = f"{size / 2**20:.1f} MB" if size >= 2**20 else f"{size / 2**10:.1f} KB"
        # Notification text is plain text in viser (no markdown): the name as given.
        notice = self._client.add_notification(
            f"Receiving {message.filename[:80]}",
            shown,
            loading=True,
            with_close_button=False,
        )
        if notice is None:  # a stand-in client (tests) keeps no handle
            return
        with self._lock:
            self._latest[uuid] = transfer
            self._notices[transfer] = notice
            self._names[transfer] = message.filename

    def _states(self) -> dict[str, Any]:
        """viser's transfers under way for this tab (by transfer uuid)."""
        return upload_states(self._client.gui)

    def refuse_dropped(self, title: str, body: str) -> None:
        """A transfer dropped while its parts arrived (the upload cap): its notice says
        so; any other refusal is a notification of its own."""
        states = self._states()
        with self._lock:
            dropped = [
                t
                for t, name in self._names.items()
                if t in self._notices and t not in states and body.startswith(name[:20])
            ]
        if dropped:
            self.finish(dropped[-1], title, body, ok=False)
        else:
            self._client.add_notification(title, body, color="red")

    def transfer_of(self, handle: Any) -> str:
        """The transfer of the upload just finished on ``handle`` ("" if none)."""
        with self._lock:
            return self._latest.pop(gui_uuid(handle), "")

    def finish(self, transfer: str, title: str, body: str, *, ok: bool) -> bool:
        """Turn an upload's notice into its outcome; False when it has none."""
        with self._lock:
            notice = self._notices.pop(transfer, None) if transfer else None
            self._names.pop(transfer, None)
        if notice is None:
            return False
        with self._lock:
            # One "received" at a time: seven files one per click are one growing
            # story ("staged: 7 files"), not seven notifications.
            previous, self._last_ok = self._last_ok, notice if ok else self._last_ok
        if ok and previous is not None and not is_removed(previous):
            previous.remove()
        notice.title = title
        notice.body = body
        notice.loading = False
        notice.with_close_button = True
        notice.color = "green" if ok else "red"
        notice.auto_close_seconds = NOTICE_SECONDS if ok else None
        return True

    def drop(self, transfer: str) -> None:
        """Remove an upload's notice (its outcome is notified otherwise)."""
        with self._lock:
            notice = self._notices.pop(transfer, None) if transfer else None
            self._names.pop(transfer, None)
        if notice is not None:
            notice.remove()


__all__ = ["NOTICE_SECONDS", "UploadNotices"]

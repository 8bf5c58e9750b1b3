"""Every use of viser's private internals, in one module: a viser upgrade touches this file.

Checked against viser 1.1.1 (the version pyproject.toml pins), whose public API has no
way to do these:

* a GUI element's id (``handle._impl.uuid``: upload messages and the tabs' bookkeeping
  name elements by it), whether it is a button, whether a notification was removed;
* a slider's marks after it is made (``handle._marks``; ``add_slider(marks=...)`` only);
* a tab's incoming message handlers (``client._websock_connection._incoming_handlers``),
  where the upload cap and the upload notices take their places, and sending a tab a
  raw message (hiding viser's own upload notification);
* the uploads under way (``client.gui._current_file_upload_states``), viser's own
  handlers of upload messages (``GuiApi._handle_file_transfer_start`` / ``_part``), and
  acknowledging a refused upload so that its button is enabled again
  (``GuiApi._websock_interface``);
* moving every client's camera at once, recordings included
  (``ViserServer._websock_server``);
* the message types those handlers receive (``viser._messages``), and the type of a
  command's hotkey (``HotkeyKey``: ``add_command(hotkey=...)`` is public, its type is not).

If an upgrade moves one of these, fix it here; the callers say what they fall back to
when a lookup fails (``AttributeError``, ``KeyError``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import viser
from viser._messages import (
    FileTransferPart,
    FileTransferPartAck,
    FileTransferStartUpload,
    GuiSliderMark,
    HotkeyKey,
    RemoveNotificationMessage,
    SetCameraLookAtMessage,
    SetCameraPositionMessage,
)

VISER_VERSION_CHECKED = "1.1.1"
"""The viser release every access here was read against and tested with."""

MessageHandler = Callable[[Any, Any], Any]
"""A handler of one tab's incoming messages: (client id, message) -> None."""


def gui_uuid(handle: Any) -> str:
    """The id viser gives a GUI element (upload messages name their button by it)."""
    return str(handle._impl.uuid)


def is_button(handle: Any) -> bool:
    """Whether a GUI element is a button (its ``on_update`` is a click, not a value)."""
    return bool(handle._impl.is_button)


def is_removed(handle: viser.NotificationHandle) -> bool:
    """Whether a notification was removed already."""
    return bool(handle._impl.removed)


def set_slider_marks(handle: Any, marks: Sequence[tuple[float, str]]) -> None:
    """Replace a slider's marks (``(value, label)`` each), as ``add_slider`` builds them."""
    handle._marks = tuple(GuiSliderMark(value=float(v), label=label) for v, label in marks)


def incoming_handlers(client: viser.ClientHandle) -> dict[type, list[MessageHandler]]:
    """One tab's message handlers by message type (viser calls them in list order).

    Raises:
        AttributeError: this viser keeps them elsewhere.
    """
    handlers: dict[type, list[MessageHandler]] = client._websock_connection._incoming_handlers
    return handlers


def hide_notification(client: viser.ClientHandle, notification_id: str) -> None:
    """Remove the notification ``notification_id`` from a tab (viser's own included)."""
    client._websock_connection.queue_message(RemoveNotificationMessage(notification_id))


def upload_states(gui: Any) -> dict[str, dict[str, Any]]:
    """A tab's uploads under way, by transfer id (``filename``, ``total_bytes``,
    ``transferred_bytes``...); empty for a stand-in client (tests) that keeps none."""
    states: dict[str, dict[str, Any]] = getattr(gui, "_current_file_upload_states", {})
    return states


def release_upload(gui: Any, component: str | None, transfer: str, size: int) -> None:
    """Let a tab's upload button go after a refused transfer: viser's own upload
    notification removed first, then the whole ``size`` acknowledged (the button stays
    disabled until every byte is)."""
    socket = gui._websock_interface
    socket.queue_message(RemoveNotificationMessage(f"upload-{transfer}"))
    socket.queue_message(
        FileTransferPartAck(
            source_component_uuid=component,
            transfer_uuid=transfer,
            transferred_bytes=max(size, 0),
            total_bytes=max(size, 0),
        )
    )


def move_every_camera(server: viser.ViserServer, look_at: np.ndarray, position: np.ndarray) -> None:
    """Move the camera of every client, and of any recording of the scene (viser moves
    cameras per client only: ``client.camera``), with the messages a client's camera
    handle sends."""
    x, y, z = (float(v) for v in look_at)
    px, py, pz = (float(v) for v in position)
    queue = server._websock_server.queue_message
    queue(SetCameraLookAtMessage((x, y, z)))
    queue(SetCameraPositionMessage((px, py, pz)))


def upload_handlers(gui: Any) -> tuple[MessageHandler, MessageHandler]:
    """viser's handlers of a tab's upload start and upload part messages.

    Raises:
        AttributeError: this viser handles uploads otherwise.
    """
    return gui._handle_file_transfer_start, gui._handle_file_transfer_part


def read_icon(icon: Any) -> None:
    """Read ``icon``'s SVG into viser's icon cache (viser re-parses its 4 MB icon zip for
    each icon first used; it has no public warm-up). ImportError on another viser."""
    from viser._icons import svg_from_icon

    svg_from_icon(icon)


__all__ = [
    "VISER_VERSION_CHECKED",
    "FileTransferPart",
    "FileTransferStartUpload",
    "HotkeyKey",
    "MessageHandler",
    "gui_uuid",
    "hide_notification",
    "incoming_handlers",
    "is_button",
    "is_removed",
    "move_every_camera",
    "read_icon",
    "release_upload",
    "set_slider_marks",
    "upload_handlers",
    "upload_states",
]

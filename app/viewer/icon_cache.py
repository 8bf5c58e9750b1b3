"""viser's icons read once per server, before the first tab asks for them.

viser reads each icon from its 4 MB tabler-icons zip on first use, re-parsing the zip's
whole directory every time (~5,000 entries: 50-165 ms an icon, 22 icons here), and keeps
the result in a 32-entry cache. A server's first tab paid all of it while building its
GUI: 0.7-3 s of its first table. :func:`warm` fills that cache from a background thread
at start-up, while no page is waiting yet.
"""

from __future__ import annotations

import logging
import threading

import viser

from dhscope.app.viewer.viser_private import read_icon

log = logging.getLogger(__name__)

ICONS: tuple[viser.IconName, ...] = (
    viser.Icon.ADJUSTMENTS,
    viser.Icon.ALERT_TRIANGLE,
    viser.Icon.CHART_LINE,
    viser.Icon.DEVICE_FLOPPY,
    viser.Icon.DOWNLOAD,
    viser.Icon.EQUAL,
    viser.Icon.EYE,
    viser.Icon.FILE_UPLOAD,
    viser.Icon.FOLDER_OPEN,
    viser.Icon.HOME,
    viser.Icon.MATH_FUNCTION,
    viser.Icon.PLAYER_PAUSE,
    viser.Icon.PLAYER_PLAY,
    viser.Icon.PLAYER_TRACK_NEXT,
    viser.Icon.PLAYER_TRACK_PREV,
    viser.Icon.ROBOT,
    viser.Icon.STAIRS,
    viser.Icon.TABLE,
    viser.Icon.TIMELINE,
    viser.Icon.TRASH,
    viser.Icon.UPLOAD,
    viser.Icon.ZOOM_PAN,
)
"""The icons the viewer's GUI uses (buttons and tabs in app/viewer; a test checks the
list): at most viser's 32 cached."""


def _read_all() -> None:
    for icon in ICONS:
        try:
            read_icon(icon)
        except ImportError:  # another viser: its first tab pays, nothing breaks
            return
        except Exception:  # a missing icon is viser's to report, when it is used
            log.debug("icon %s not warmed", icon, exc_info=True)


def warm() -> threading.Thread:
    """Read the icons into viser's cache on a daemon thread; returns it (tests join it)."""
    thread = threading.Thread(target=_read_all, name="dhscope-icons", daemon=True)
    thread.start()
    return thread


__all__ = ["ICONS", "warm"]

"""Where sessions live: the examples shipped with dhscope, and the user's own saved ones.

- The example sessions are package data (:mod:`dhscope.sessions`): found wherever
  dhscope is installed and whatever folder it is run from. They are listed as
  ``examples/NAME.yaml`` and never written to.
- Sessions the user saves go to a per-user data folder by default
  (:func:`user_sessions_dir`: ``$XDG_DATA_HOME/dhscope/sessions``, else
  ``~/.local/share/dhscope/sessions``), or to the folder ``--sessions-dir`` names.

Only names that a listing returned are turned back into paths, so a name typed in the
browser never reaches the file system unchecked. Standard library only: imported by
``dhscope serve --help``.
"""

from __future__ import annotations

import os
import re
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal

EXAMPLES_PREFIX = "examples/"
"""Label prefix of an example session in listings and in ``dhscope serve examples/NAME``."""

SESSION_SUFFIXES = (".yaml", ".yml")
"""File suffixes of session files."""

_CHECKOUT_PREFIX = "sessions/"
"""``dhscope serve sessions/NAME.yaml``, as typed in the checkout: found from any folder."""

SessionKind = Literal["example", "saved"]


@dataclass(frozen=True)
class SessionEntry:
    """One session file in a listing."""

    label: str
    """How listings show it and the viewer asks for it: ``NAME.yaml`` (saved) or
    ``examples/NAME.yaml``."""
    path: Path
    """The file."""
    kind: SessionKind
    """Shipped example, or saved by the user."""


def examples_dir() -> Path:
    """The folder of the example sessions shipped with dhscope (package data)."""
    return Path(str(resources.files("dhscope.sessions")))


def user_sessions_dir() -> Path:
    """The per-user folder of saved sessions (the XDG base directory rule).

    ``$XDG_DATA_HOME/dhscope/sessions`` when XDG_DATA_HOME is an absolute path (the
    specification ignores a relative one), else ``~/.local/share/dhscope/sessions``.
    """
    xdg = os.environ.get("XDG_DATA_HOME", "")
    base = Path(xdg) if os.path.isabs(xdg) else Path.home() / ".local" / "share"
    return base / "dhscope" / "sessions"


def _files(folder: Path) -> list[Path]:
    if not folder.is_dir():
        return []
    return sorted(
        p for p in folder.iterdir() if p.suffix in SESSION_SUFFIXES and p.is_file()
    )  # is_file follows symlinks; loading refuses what leaves the folder


def list_sessions(sessions_dir: Path) -> list[SessionEntry]:
    """The saved sessions in ``sessions_dir``, then the examples."""
    saved = [SessionEntry(p.name, p, "saved") for p in _files(Path(sessions_dir))]
    examples = [
        SessionEntry(EXAMPLES_PREFIX + p.name, p, "example") for p in _files(examples_dir())
    ]
    return saved + examples


def session_labels(sessions_dir: Path) -> list[str]:
    """Labels of :func:`list_sessions`, for the viewer's menu."""
    return [entry.label for entry in list_sessions(sessions_dir)]


def session_path(label: str, sessions_dir: Path) -> Path | None:
    """The file of a label :func:`list_sessions` returned; None for any other text."""
    for entry in list_sessions(sessions_dir):
        if entry.label == label:
            return entry.path
    return None


def find_session(text: str, sessions_dir: Path) -> Path | None:
    """A session named on the command line: ``NAME``, ``NAME.yaml``, ``examples/NAME``
    or ``sessions/NAME.yaml`` (the checkout's path, from any folder).

    Saved sessions are looked up before the examples (the user's own ``ur3-paper``
    wins); ``examples/`` asks for the example alone. None when nothing matches.
    """
    name = text.replace("\\", "/")
    only_examples = name.startswith(EXAMPLES_PREFIX)
    name = name.removeprefix(EXAMPLES_PREFIX).removeprefix(_CHECKOUT_PREFIX)
    if not name.endswith(SESSION_SUFFIXES):
        name += ".yaml"
    for entry in list_sessions(sessions_dir):
        if entry.path.name == name and (entry.kind == "example" or not only_examples):
            return entry.path
    return None


STALE_SAVE_SECONDS = 600.0
"""A save's temporary file older than this (s) belongs to a save that was killed: a
save writes and renames it within seconds (sessions are at most a few MB), so a
younger one may be another server's save in progress, and is left alone."""

_SAVE_TEMP_RE = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp$")
"""``.NAME.xxxxxxxx.tmp``: what :func:`app.sessions.save_session` writes before its
rename (``tempfile.mkstemp`` with that prefix and suffix: 8 random characters)."""


def remove_stale_saves(sessions_dir: Path, *, now: float | None = None) -> list[Path]:
    """Remove the temporary files interrupted saves left in ``sessions_dir``.

    Only regular files (not symlinks) named as a save's temporary file and older than
    :data:`STALE_SAVE_SECONDS`; anything else is never touched. Best effort: a file
    that cannot be removed stays.

    Returns:
        The files removed.
    """
    folder = Path(sessions_dir)
    if not folder.is_dir():
        return []
    now = time.time() if now is None else now
    removed = []
    for entry in os.scandir(folder):
        if not _SAVE_TEMP_RE.match(entry.name) or not entry.is_file(follow_symlinks=False):
            continue
        try:
            if now - entry.stat(follow_symlinks=False).st_mtime < STALE_SAVE_SECONDS:
                continue
            os.unlink(entry.path)
        except OSError:
            continue
        removed.append(Path(entry.path))
    return removed


def format_listing(sessions_dir: Path) -> str:
    """``dhscope serve --list-sessions``: the examples and the saved sessions, with paths."""
    entries = list_sessions(sessions_dir)
    width = max((len(e.label) for e in entries), default=0) + 2
    lines = [f"Example sessions ({examples_dir()}):"]
    lines += [f"  {e.label:<{width}}{e.path}" for e in entries if e.kind == "example"]
    saved = [e for e in entries if e.kind == "saved"]
    lines.append(f"Saved sessions ({sessions_dir}):")
    lines += [f"  {e.label:<{width}}{e.path}" for e in saved] or ["  (none yet)"]
    lines.append("Open one with: dhscope serve LABEL")
    return "\n".join(lines) + "\n"


__all__ = [
    "EXAMPLES_PREFIX",
    "STALE_SAVE_SECONDS",
    "SessionEntry",
    "examples_dir",
    "find_session",
    "format_listing",
    "list_sessions",
    "remove_stale_saves",
    "session_labels",
    "session_path",
    "user_sessions_dir",
]

"""Reading a file a user named, safely: regular files only, within a size limit.

A path on the command line or in a session can name a FIFO (``open`` blocks until a
writer comes, for ever), a device (``/dev/zero`` never ends; ``/dev/random``) or a
file that grows while it is read. :func:`read_regular` opens without blocking,
checks what the open descriptor is (no race between a check and the open), refuses
anything but a regular file, and never reads more than the limit.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from dhscope.identify.errors import InputError, RecordingError


def _open_regular(
    path: str | Path, what: str, source: str, error: type[InputError]
) -> tuple[int, os.stat_result]:
    """A descriptor of ``path`` opened without blocking, and what it is: a regular file.

    Raises:
        InputError: (``error``) missing, unreadable, a folder, a FIFO or a device.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise error(f"cannot read the {what}: {exc.strerror or exc}", source) from None
    info = os.fstat(fd)
    if stat.S_ISREG(info.st_mode):
        return fd, info
    os.close(fd)
    if stat.S_ISDIR(info.st_mode):
        raise error(f"the {what} is a folder, not a file", source)
    raise error(f"the {what} is not a regular file (a FIFO or device?)", source)


def check_regular(path: str | Path, *, what: str = "file") -> None:
    """Refuse a path that is no regular file before any other check of the inputs: a
    FIFO named as a joint log is the refusal a user needs first, whatever else is wrong.

    Raises:
        RecordingError: As :func:`read_regular` would for the same path.
    """
    fd, _ = _open_regular(path, what, str(path), RecordingError)
    os.close(fd)


def read_regular(
    path: str | Path,
    *,
    max_bytes: int,
    what: str = "file",
    source: str | None = None,
    error: type[InputError] = RecordingError,
) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``.

    Args:
        path: The file; its string form names it in messages.
        max_bytes: Largest accepted size.
        what: What the file is, for messages (``joint log``).
        source: How messages name it (default: the path).
        error: The error type raised (the caller's: ``UrdfError`` for a URDF).

    Raises:
        RecordingError: (or ``error``) missing, unreadable, not a regular file, or too
            large.
    """
    source = str(path) if source is None else source
    fd, info = _open_regular(path, what, source, error)
    try:
        if info.st_size > max_bytes:
            raise error(
                f"the {what} is {info.st_size} bytes: larger than the {max_bytes} byte limit",
                source,
            )
        with os.fdopen(fd, "rb", closefd=False) as handle:
            data = handle.read(max_bytes + 1)  # +1: notice a file that grew since fstat
    except OSError as exc:
        raise error(f"cannot read the {what}: {exc.strerror or exc}", source) from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise error(f"the {what} grew past the {max_bytes} byte limit", source)
    return data


__all__ = ["check_regular", "read_regular"]

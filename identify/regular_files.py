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

from dhscope.identify.errors import RecordingError


def read_regular(path: str | Path, *, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most ``max_bytes``.

    Args:
        path: The file; its string form names it in messages.
        max_bytes: Largest accepted size.
        what: What the file is, for messages (``joint log``).

    Raises:
        RecordingError: missing, unreadable, not a regular file, or too large.
    """
    source = str(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise RecordingError(f"cannot read the {what}: {exc.strerror or exc}", source) from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise RecordingError(f"the {what} is a folder, not a file", source)
        if not stat.S_ISREG(info.st_mode):
            raise RecordingError(f"the {what} is not a regular file (a FIFO or device?)", source)
        if info.st_size > max_bytes:
            raise RecordingError(
                f"the {what} is {info.st_size} bytes: larger than the {max_bytes} byte limit",
                source,
            )
        with os.fdopen(fd, "rb", closefd=False) as handle:
            data = handle.read(max_bytes + 1)  # +1: notice a file that grew since fstat
    except OSError as exc:
        raise RecordingError(f"cannot read the {what}: {exc.strerror or exc}", source) from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise RecordingError(f"the {what} grew past the {max_bytes} byte limit", source)
    return data


__all__ = ["read_regular"]

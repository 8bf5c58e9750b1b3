"""Which tracker format a file is, by its content first and its extension second.

Content decides (exports get renamed, ``.csv`` is everyone's extension); an extension
that promises a binary format the content does not have is refused, naming both.
Plain point files (``x,y,z`` rows) are no tracker format: :func:`sniff` returns None
and the plain readers take them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats import motive, qtm, trc
from dhscope.identify.io.formats._text import header_lines
from dhscope.identify.io.formats.vicon import is_vicon

Format = Literal["motive", "vicon", "qtm", "trc", "c3d", "parquet", "feather", "npy"]
"""The tracker formats read."""

BINARY_EXTENSIONS: dict[str, Format] = {
    ".c3d": "c3d",
    ".parquet": "parquet",
    ".pq": "parquet",
    ".feather": "feather",
    ".arrow": "feather",
    ".npy": "npy",
}
"""Extensions of the binary formats."""

TEXT_EXTENSIONS: tuple[str, ...] = (".trc", ".tsv")
"""Extensions only tracker text formats use (a plain file there is refused)."""

TRACKER_EXTENSIONS: tuple[str, ...] = (*BINARY_EXTENSIONS, *TEXT_EXTENSIONS)
"""Extensions that always go to the tracker readers."""

SNIFF_BYTES = 4096
"""Bytes read to decide."""


def sniff_bytes(head: bytes, name: str = "") -> Format | None:
    """The format of a file from its first bytes (and its name's extension)."""
    if head.startswith(b"PAR1"):
        return "parquet"
    if head.startswith((b"ARROW1", b"FEA1")):
        return "feather"
    if head.startswith(b"\x93NUMPY"):
        return "npy"
    if len(head) >= 2 and head[1] == 0x50 and Path(name).suffix.lower() == ".c3d":
        return "c3d"  # byte 2 of every C3D is 0x50 (its parameter-section key)
    lines = header_lines(head, 16)
    first = lines[0].lstrip() if lines else ""
    if first.startswith(motive.MAGIC):
        return "motive"
    if first.startswith(qtm.MAGIC):
        return "qtm"
    if first.startswith(trc.MAGIC):
        return "trc"
    if is_vicon(lines):
        return "vicon"
    return None


def sniff(path: str | Path) -> Format | None:
    """The tracker format of a file, or None for a plain point file.

    Raises:
        RecordingError: an extension of a tracker format on other content.
    """
    path = Path(path)
    if not path.is_file():  # a FIFO's open blocks for ever: the reader that follows refuses
        return None
    try:
        with path.open("rb") as handle:
            head = handle.read(SNIFF_BYTES)
    except OSError:
        return None  # the reader that follows names the problem
    found = sniff_bytes(head, path.name)
    check_extension(found, path.name, str(path))
    return found


def check_extension(found: Format | None, name: str, source: str) -> None:
    """Refuse content that is no tracker format under a tracker-only extension
    (``.c3d``, ``.parquet``, ``.npy``, ``.trc``...), naming both: files and uploads alike.

    Raises:
        RecordingError: the extension promises a format the content does not have.
    """
    suffix = Path(name).suffix.lower()
    expected = BINARY_EXTENSIONS.get(suffix)
    if found is None and (expected or suffix in TEXT_EXTENSIONS):
        what = expected or suffix.lstrip(".").upper()
        raise RecordingError(f"named {suffix} but its content is not a {what} file", source)


__all__ = [
    "BINARY_EXTENSIONS",
    "TRACKER_EXTENSIONS",
    "Format",
    "check_extension",
    "sniff",
    "sniff_bytes",
]

"""The row count a Feather v2 (Arrow IPC) file declares, read from its footer without
decoding (or decompressing) a single record batch.

pyarrow offers no way to learn a record batch's length before decoding it, and a
zstd-compressed batch of constant columns decodes to thousands of times its size.
The file's footer lists every record batch the reader will decode (a block: offset
and sizes); each block's message header, a small flatbuffer, declares the batch's
``length`` in rows. Only those few bytes are read here, with a minimal flatbuffer
walk, every offset bounds-checked: a damaged footer is an error, never a large read.
"""

from __future__ import annotations

import struct
from typing import BinaryIO

IPC_MAGIC = b"ARROW1"
"""Arrow IPC files start and end with this."""

BLOCK_BYTES = 24
"""A footer Block struct: offset (int64), metaDataLength (int32, padded), bodyLength
(int64)."""

MAX_MESSAGE_HEADER_BYTES = 1 << 20
"""A record batch's message header is a few hundred bytes per column; more is damage."""


class IpcFooterError(ValueError):
    """The footer or a block's message header is malformed."""


def declared_rows(handle: BinaryIO) -> int:
    """Sum of the ``length`` of every record batch the footer lists.

    Raises:
        IpcFooterError: no IPC footer, or a malformed one.
    """
    size = handle.seek(0, 2)
    if size < 2 * len(IPC_MAGIC) + 4:
        raise IpcFooterError("too short for an Arrow IPC file")
    handle.seek(size - len(IPC_MAGIC) - 4)
    tail = handle.read(len(IPC_MAGIC) + 4)
    if tail[4:] != IPC_MAGIC:
        raise IpcFooterError("no Arrow IPC footer")
    (footer_len,) = struct.unpack("<i", tail[:4])
    footer_start = size - len(IPC_MAGIC) - 4 - footer_len
    if footer_len <= 0 or footer_start < len(IPC_MAGIC):
        raise IpcFooterError(f"footer length {footer_len} does not fit the file")
    handle.seek(footer_start)
    footer = _Flat(handle.read(footer_len))
    total = 0
    first, count = footer.blocks(footer.root(), 3)  # Footer.recordBatches
    for k in range(count):
        position, meta_len, _body = struct.unpack_from(
            "<qi4xq", footer.buf, first + k * BLOCK_BYTES
        )
        total += _batch_length(handle, position, meta_len, size)
    return total


def _batch_length(handle: BinaryIO, position: int, meta_len: int, size: int) -> int:
    """The ``length`` of the record batch whose message starts at ``position``."""
    if position < 0 or meta_len <= 0 or meta_len > MAX_MESSAGE_HEADER_BYTES:
        raise IpcFooterError(f"record batch block at {position} is malformed")
    if position + meta_len > size:
        raise IpcFooterError(f"record batch block at {position} is past the end of the file")
    handle.seek(position)
    raw = handle.read(meta_len)
    skip = 8 if raw[:4] == b"\xff\xff\xff\xff" else 4  # continuation marker (Arrow >= 0.15)
    message = _Flat(raw[skip:])
    root = message.root()
    header = message.table(root, 2)  # Message.header: the RecordBatch table
    if header is None:
        raise IpcFooterError(f"record batch block at {position} has no header")
    length = message.scalar(header, 0, "<q")  # RecordBatch.length
    if length < 0:
        raise IpcFooterError(f"record batch at {position} declares {length} rows")
    return length


class _Flat:
    """Read-only access to one flatbuffer's tables, every offset checked."""

    def __init__(self, buf: bytes) -> None:
        self.buf = buf

    def _u32(self, at: int) -> int:
        if at < 0 or at + 4 > len(self.buf):
            raise IpcFooterError("offset outside the flatbuffer")
        return int(struct.unpack_from("<I", self.buf, at)[0])

    def root(self) -> int:
        """Position of the root table."""
        return self._u32(0)

    def _field(self, table: int, index: int) -> int | None:
        """Position of a table's field, or None when absent."""
        if table < 0 or table + 4 > len(self.buf):
            raise IpcFooterError("table outside the flatbuffer")
        (soffset,) = struct.unpack_from("<i", self.buf, table)
        vtable = table - soffset
        if vtable < 0 or vtable + 4 > len(self.buf):
            raise IpcFooterError("vtable outside the flatbuffer")
        vt_size = struct.unpack_from("<H", self.buf, vtable)[0]
        slot = 4 + 2 * index
        if slot + 2 > vt_size or vtable + slot + 2 > len(self.buf):
            return None
        offset = struct.unpack_from("<H", self.buf, vtable + slot)[0]
        return None if offset == 0 else table + offset

    def scalar(self, table: int, index: int, fmt: str) -> int:
        """A scalar field (0 when absent, the flatbuffer default)."""
        at = self._field(table, index)
        if at is None:
            return 0
        if at + struct.calcsize(fmt) > len(self.buf):
            raise IpcFooterError("field outside the flatbuffer")
        return int(struct.unpack_from(fmt, self.buf, at)[0])

    def table(self, table: int, index: int) -> int | None:
        """The table a field refers to, or None when absent."""
        at = self._field(table, index)
        return None if at is None else at + self._u32(at)

    def blocks(self, table: int, index: int) -> tuple[int, int]:
        """A vector field of Block structs: (position of its first element, count)."""
        at = self._field(table, index)
        if at is None:
            return 0, 0
        start = at + self._u32(at)
        count = self._u32(start)
        if start + 4 + count * BLOCK_BYTES > len(self.buf):
            raise IpcFooterError("vector outside the flatbuffer")
        return start + 4, count


__all__ = ["IpcFooterError", "declared_rows"]

"""How much memory a tracker file may make its reader allocate: a bounded multiple of
its own size.

Binary containers declare their shape before their data: a ``.npy`` header, a Parquet
footer's row counts, a Feather schema's record batches, a C3D header's frame and point
counts. A few kilobytes can declare a billion rows (run-length encoded constants,
zstd, or a plain lie), so every reader checks what the file declares against
:func:`check_decoded` *before* anything is decoded, and refuses in one line.
"""

from __future__ import annotations

from dhscope.identify.errors import RecordingError

DECODED_PER_FILE_BYTE = 32
"""Decoded bytes allowed per byte of the file. An honest recording decodes to 1-8x its
size (float64 from float32 or int16 storage: 2-4x; zstd on noisy float64: under 2x);
32x leaves room for compressed constant columns (a fixed z, a status flag) and is still
far below the 2,000-17,000x of the run-length-encoded bombs that took servers down."""

DECODED_FLOOR_BYTES = 64 * 2**20
"""Any file may decode to this much (64 MiB): small files never hit the ratio."""

DECODED_MAX_BYTES = 4 * 2**30
"""And no file decodes to more than this (4 GiB), whatever its size: a server holds
several tabs' recordings at once."""


def decoded_budget(file_bytes: int) -> int:
    """The most a file of ``file_bytes`` bytes may decode to (bytes)."""
    return min(DECODED_MAX_BYTES, max(DECODED_FLOOR_BYTES, DECODED_PER_FILE_BYTE * file_bytes))


def check_decoded(declared_bytes: int, file_bytes: int, source: str, what: str) -> None:
    """Refuse a file whose declared content would decode to more than its budget.

    Args:
        declared_bytes: What decoding would allocate (rows x columns x 8 for float64).
        file_bytes: The file's size.
        source: The file, for the message.
        what: What was declared, in the format's terms (``300000000 rows``).

    Raises:
        RecordingError: over budget.
    """
    budget = decoded_budget(file_bytes)
    if declared_bytes > budget:
        raise RecordingError(
            f"declares {what} ({_mib(declared_bytes)} decoded) in {_mib(file_bytes)}: over "
            f"the {_mib(budget)} a file this size may decode to (a damaged or hostile file?)",
            source,
        )


def _mib(count: int) -> str:
    """A byte count as people read it."""
    if count < 2**20:
        return f"{count} bytes"
    return f"{count / 2**20:.0f} MiB"


__all__ = [
    "DECODED_FLOOR_BYTES",
    "DECODED_MAX_BYTES",
    "DECODED_PER_FILE_BYTE",
    "check_decoded",
    "decoded_budget",
]

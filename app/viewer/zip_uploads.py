"""A zip of recordings, uploaded in one go: its members, checked before any is read.

A zip from a browser is hostile until proven otherwise. Refused, with one line naming
the zip and the member: more than :data:`MAX_ZIP_MEMBERS` entries, a total
uncompressed size over the upload limit (as declared, and as actually read: a lying
header cannot inflate past it), absolute paths or ``..`` (paths out of the zip),
symbolic links, encrypted members, two members of one name. Folders inside the zip
are flattened (members are named by their file name); entries that are not
recordings by their name (images, ``__MACOSX/``, dotfiles) are listed and skipped, and
the stager skips those whose content is none either (a ``README.txt``, ``notes.txt``).
"""

from __future__ import annotations

import io
import stat
import zipfile
from dataclasses import dataclass
from pathlib import PurePosixPath

from dhscope.app.viewer.state import UploadedBytes
from dhscope.identify.errors import InputError
from dhscope.identify.io.formats.rosbag import BAG_SUFFIXES
from dhscope.identify.io.formats.sniff import TRACKER_EXTENSIONS

MAX_ZIP_MEMBERS = 64
"""Most entries in an uploaded zip: a robot has at most a few dozen joints, and a
recording set with a ``recording.yaml`` one file more."""

RECORDING_SUFFIXES = (
    ".csv",
    ".txt",
    ".log",
    ".dat",
    ".yaml",
    ".yml",
    *TRACKER_EXTENSIONS,
    *BAG_SUFFIXES,
)
"""Member suffixes that may be recordings (point files, tracker exports, a ROS bag or a
ROS 2 bag folder's files); their content decides (:mod:`app.viewer.staging`)."""

READ_CHUNK = 1 << 16
"""Bytes read from a member at a time (the size cap is checked as they come)."""


@dataclass(frozen=True)
class ZipContents:
    """The recordings of a zip, and what was skipped."""

    files: tuple[UploadedBytes, ...]
    """Recording members, by file name."""
    ignored: tuple[str, ...]
    """Members that are not recordings."""


def is_zip(upload: UploadedBytes) -> bool:
    """The upload is a zip (by name, or by its magic number)."""
    return upload.name.lower().endswith(".zip") or upload.content[:4] == b"PK\x03\x04"


def _unsafe_path(name: str) -> bool:
    path = PurePosixPath(name.replace("\\", "/"))
    return path.is_absolute() or ".." in path.parts or (len(name) > 1 and name[1] == ":")


def read_zip(upload: UploadedBytes, max_bytes: int) -> ZipContents:
    """The recording members of an uploaded zip, checked (see the module docstring).

    Raises:
        InputError: A zip refused, naming the zip and the member.
    """
    where = upload.name or "upload.zip"
    try:
        archive = zipfile.ZipFile(io.BytesIO(upload.content))
    except (zipfile.BadZipFile, OSError, ValueError):
        raise InputError("not a readable zip file", where) from None
    with archive:
        infos = archive.infolist()
        if len(infos) > MAX_ZIP_MEMBERS:
            raise InputError(f"{len(infos)} entries: at most {MAX_ZIP_MEMBERS}", where)
        declared = sum(i.file_size for i in infos)
        if declared > max_bytes:
            raise InputError(
                f"{declared / 2**20:.1f} MB uncompressed is over the upload limit of "
                f"{max_bytes / 2**20:.0f} MB",
                where,
            )
        files: list[UploadedBytes] = []
        ignored: list[str] = []
        seen: set[str] = set()
        total = 0
        for info in infos:
            name = info.filename
            if _unsafe_path(name):
                raise InputError(f"member {name!r} points out of the zip", where)
            if stat.S_ISLNK(info.external_attr >> 16):
                raise InputError(f"member {name!r} is a symbolic link", where)
            if info.is_dir():
                continue
            base = PurePosixPath(name.replace("\\", "/")).name
            parts = PurePosixPath(name.replace("\\", "/")).parts
            hidden = any(p.startswith(".") or p == "__MACOSX" for p in parts)
            if hidden or not base.lower().endswith(RECORDING_SUFFIXES):
                # Finder's resource forks are listed once, as their folder.
                shown = "__MACOSX/" if "__MACOSX" in parts else base
                if shown not in ignored:
                    ignored.append(shown)
                continue
            if info.flag_bits & 0x1:
                raise InputError(f"member {name!r} is encrypted", where)
            if base in seen:
                raise InputError(f"two members named {base!r}", where)
            seen.add(base)
            chunks: list[bytes] = []
            try:
                with archive.open(info) as member:
                    while chunk := member.read(READ_CHUNK):
                        total += len(chunk)
                        if total > max_bytes:
                            raise InputError(
                                f"over the upload limit of {max_bytes / 2**20:.0f} MB "
                                "once uncompressed",
                                where,
                            )
                        chunks.append(chunk)
            except (zipfile.BadZipFile, OSError, NotImplementedError, EOFError) as exc:
                raise InputError(f"member {name!r} cannot be read ({exc})", where) from None
            files.append(UploadedBytes(base, b"".join(chunks)))
        if not files:
            raise InputError(
                "no recordings in the zip (.csv, .txt, .log, .dat, .yaml, tracker exports, "
                "a ROS bag)",
                where,
            )
    return ZipContents(tuple(files), tuple(ignored))


__all__ = ["MAX_ZIP_MEMBERS", "RECORDING_SUFFIXES", "ZipContents", "is_zip", "read_zip"]

"""Safe path resolution: a file named inside a folder must really be inside it.

This module owns one rule, used wherever dhscope opens a file that another file
(or a folder listing) named rather than the user: recordings found in a folder or
listed by a ``recording.yaml``, and URDF meshes. Symlinks are followed first
(``Path.resolve``), then the result must lie below one of the allowed roots; a
link that leaves them is refused with a one-line error that names the link, never
the target's content (a symlinked ``/etc/passwd`` is not parsed, so none of it can
be quoted back). Files the user names on the command line are the user's choice
and are not confined.

The check is made on the resolved path, and callers open that resolved path, so a
link cannot be swapped between the check and the open of its last component.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from dhscope.identify.errors import InputError

PACKAGE_PATH_VARIABLE = "ROS_PACKAGE_PATH"
"""Environment variable whose folders (``:``-separated) the user names as package
roots, as ROS does: URDF meshes may come from below them."""

URDF_FOLDER_NAME = "urdf"
"""A URDF inside a folder of this name may sit in a ROS package (``<pkg>/urdf/x.urdf``
beside ``<pkg>/meshes/``): see :func:`urdf_roots` for when the parent is its root."""

PACKAGE_MANIFEST = "package.xml"
"""A ROS package's manifest: a folder holding it is a package (its root)."""

MESH_FOLDER_NAME = "meshes"
"""The meshes folder beside a package's ``urdf/`` folder."""


def resolve_inside(path: str | os.PathLike[str], roots: Sequence[Path]) -> Path | None:
    """``path`` with every symlink resolved, if that lies below one of ``roots``; else None.

    Args:
        path: The path as named (may be a symlink, or hold ``..``).
        roots: Allowed folders (resolved here too).
    """
    try:
        resolved = Path(path).resolve(strict=True)
    except (OSError, RuntimeError):  # missing, unreadable, or a symlink loop
        return None
    for root in roots:
        try:
            if resolved.is_relative_to(Path(root).resolve(strict=True)):
                return resolved
        except (OSError, RuntimeError):
            continue
    return None


def confined(path: str | os.PathLike[str], folder: str | os.PathLike[str], source: str) -> Path:
    """``path`` resolved, or an :class:`InputError` if it leads outside ``folder``.

    Args:
        path: A file named inside ``folder`` (an entry of its listing, or a name a
            file in it gave).
        folder: The folder it must stay in (symlinks in ``folder`` itself are fine).
        source: What to name in the error (the link, or the file that named it).

    Raises:
        InputError: The path (after symlinks) is outside ``folder``, or cannot be
            resolved (missing, a loop). The target is never named or read.
    """
    resolved = resolve_inside(path, [Path(folder)])
    if resolved is None:
        if not os.path.lexists(path):
            raise InputError("does not exist", source)
        raise InputError(
            f"{Path(path).name} leads outside its folder {Path(folder).name}/ (a symlink or "
            "..): refused; copy the file into the folder",
            source,
        )
    return resolved


def package_roots(environ: dict[str, str] | os._Environ[str] | None = None) -> list[Path]:
    """The package roots the user named in :data:`PACKAGE_PATH_VARIABLE` (existing folders)."""
    env = os.environ if environ is None else environ
    out = []
    for part in env.get(PACKAGE_PATH_VARIABLE, "").split(os.pathsep):
        if part and Path(part).is_dir():
            out.append(Path(part))
    return out


def urdf_roots(urdf: Path, extra: Sequence[Path] = ()) -> list[Path]:
    """Where a URDF file's meshes may come from: its folder (its package when the folder
    is ``urdf/``), the user's package roots, and ``extra`` folders given explicitly.

    A ``urdf/`` folder's parent counts as its package only when it looks like one:
    the whole parent when it holds a ``package.xml``, else only the ``meshes/`` folder
    beside ``urdf/``. Any folder may be named ``urdf/`` (a session saved there): its
    parent (a home folder) is not thereby a source of meshes.
    """
    folder = urdf.resolve().parent
    own = [folder]
    if folder.name == URDF_FOLDER_NAME:
        package = folder.parent
        if (package / PACKAGE_MANIFEST).is_file():
            own = [package]
        elif (package / MESH_FOLDER_NAME).is_dir():
            own = [folder, package / MESH_FOLDER_NAME]
    return [*own, *package_roots(), *extra]


__all__ = [
    "MESH_FOLDER_NAME",
    "PACKAGE_MANIFEST",
    "PACKAGE_PATH_VARIABLE",
    "URDF_FOLDER_NAME",
    "confined",
    "package_roots",
    "resolve_inside",
    "urdf_roots",
]

"""Bundled data: robots (nominal DH, joint types, limits, recording protocol, URDFs).

Holds no code beyond locating itself, so that ``importlib.resources`` finds the
files both from a regular and from an editable install.
"""

from pathlib import Path

ASSETS_DIR: Path = Path(__file__).resolve().parent
"""Folder of the bundled data files."""

ROBOTS_DIR: Path = ASSETS_DIR / "robots"
"""One ``NAME.yaml`` per bundled robot, URDFs in ``robots/urdf/``."""

__all__ = ["ASSETS_DIR", "ROBOTS_DIR"]

"""The icons warmed at start-up are every icon the viewer's GUI uses, and warming fills
viser's own cache (so a first tab reads no icon from the zip)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from dhscope.app.viewer import icon_cache

VIEWER = Path(__file__).resolve().parents[1] / "app" / "viewer"


def test_every_icon_the_viewer_uses_is_warmed():
    used = set()
    for path in VIEWER.rglob("*.py"):
        if path.name != "icon_cache.py":
            used |= set(re.findall(r"viser\.Icon\.([A-Z0-9_]+)", path.read_text()))
    assert used, "the scan must find the viewer's icons"
    import viser

    assert {getattr(viser.Icon, name) for name in used} <= set(icon_cache.ICONS), used


def test_warming_fills_visers_cache():
    svg = pytest.importorskip("viser._icons").svg_from_icon
    svg.cache_clear()
    icon_cache.warm().join(timeout=60)
    info = svg.cache_info()
    assert info.currsize == len(icon_cache.ICONS) <= info.maxsize

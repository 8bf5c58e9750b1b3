"""Load: tabs that close while their session is being built leave nothing behind.

Bounded and local: one ViewerApp on 127.0.0.1, 30 headless viser clients (real
websockets, tests/viewer_clients.py) opened and closed one after another, each
closed right after the server registered it, while its session is being built.
"""

from __future__ import annotations

import gc
import os
import weakref
from collections.abc import Iterator
from pathlib import Path

import pytest
from viewer_clients import HeadlessClient, wait_for

from dhscope.app.viewer import app as app_module
from dhscope.app.viewer.app import ServeConfig, ViewerApp

TABS = 30
"""Tabs opened and closed mid-build (the issue's loop leaked 60 of 60, ~12 MB each)."""

LEAK_BOUND_MB = 80.0
"""Resident memory may grow this much over the whole loop (caches, allocator slack
the server's malloc_trim cannot return); 30 leaked sessions are ~360 MB, and without
the trim glibc keeps ~250 MB of freed arenas."""


def rss_mb() -> float:
    with open(f"/proc/{os.getpid()}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


@pytest.fixture
def viewer(tmp_path: Path) -> Iterator[ViewerApp]:
    app = ViewerApp(ServeConfig(port=0, sessions_dir=tmp_path))
    app.start()
    try:
        yield app
    finally:
        app.stop()


def test_tabs_closed_mid_build_leave_no_session(
    viewer: ViewerApp, monkeypatch: pytest.MonkeyPatch
) -> None:
    built: list[weakref.ref] = []
    real_init = app_module.ClientSession.__init__

    def tracking_init(self, *args, **kwargs):
        built.append(weakref.ref(self))
        real_init(self, *args, **kwargs)

    monkeypatch.setattr(app_module.ClientSession, "__init__", tracking_init)
    # Warm up once (imports, caches, the shared source's first draw), then measure.
    warm = HeadlessClient(viewer.server)
    warm_id = warm.client_id
    assert wait_for(lambda: viewer.session(warm_id) is not None)
    warm.close()
    assert wait_for(lambda: not viewer.sessions and viewer.building == 0)
    del warm  # it holds its ClientHandle, whose callbacks reach the session
    gc.collect()
    before = rss_mb()

    for _ in range(TABS):
        HeadlessClient(viewer.server).close()  # registered, then gone at once
    assert wait_for(lambda: viewer.building == 0, timeout=120)
    assert wait_for(lambda: not viewer.server.get_clients(), timeout=30)
    assert viewer.sessions == {}
    # The race was really run: some tabs were gone before their session was built.
    assert viewer.dropped_while_building > 0

    def alive() -> list[weakref.ref]:
        gc.collect()  # a session is a web of cycles; each client's drain thread ends late
        return [r for r in built if r() is not None]

    wait_for(lambda: not alive(), timeout=30, interval=0.5)
    left = alive()
    assert not left, f"{len(left)} sessions still referenced after their tabs closed"
    grown = rss_mb() - before
    print(f"{TABS} tabs opened and closed mid-build: RSS {grown:+.1f} MB")
    assert grown < LEAK_BOUND_MB

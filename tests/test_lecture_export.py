"""The Session tab's "Step-by-step lecture (offline HTML)": the same file as
``dhscope export-html``, recorded on a thread of its own and sent for download.

Decoded from viser's recording format (:mod:`tests.lecture_files`): every frame of the
demo's UR3 labelled, 20 s or more of playback, and the modified construction's file
when the tab shows modified DH (its flange row F).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from viewer_clients import Tab, click, wait_for

from tests.lecture_files import read_lecture

MIN_SECONDS = 20.0
"""A lecture pauses on each step: 20 s of playback or more in all."""


@pytest.mark.slow
def test_the_session_tab_sends_the_lecture_file(tab: Tab, tmp_path: Path) -> None:
    click(tab.panels.session.export_buttons["lecture"])
    assert wait_for(lambda: dict(tab.downloads).get("ur3_construction.html"), timeout=120)
    path = tmp_path / "ur3_construction.html"
    path.write_bytes(dict(tab.downloads)["ur3_construction.html"])
    recording = read_lecture(path)
    assert recording.seconds >= MIN_SECONDS
    texts = recording.label_texts()
    for k in range(7):
        assert any(re.search(rf"\bframe {k}\b", t) for t in texts), k
    tab.panels.tables.dh_switch.value = "Modified"
    tab.downloads.clear()
    click(tab.panels.session.export_buttons["lecture"])
    assert wait_for(lambda: dict(tab.downloads).get("ur3_construction.html"), timeout=120)
    path.write_bytes(dict(tab.downloads)["ur3_construction.html"])
    modified = read_lecture(path).label_texts()
    assert any("flange row F" in t for t in modified)
    assert any(re.search(r"\bframe F\b", t) for t in modified)


def test_a_bad_source_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dhscope.app.cli import main

    out = tmp_path / "x.html"
    assert main(["export-html", str(tmp_path / "missing"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing" in err and "Traceback" not in err
    assert not out.exists()

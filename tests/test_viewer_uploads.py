"""The upload cap holds while the parts arrive, against a client that lies.

A real viser websocket client (tests/viewer_clients.py) sends viser 1.1.1's own
upload messages by hand: what a browser sends, and what a crafted client could.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import msgspec
import pytest
from viewer_clients import HeadlessClient, wait_for
from viser import _messages

from dhscope.app.viewer.app import ServeConfig, ViewerApp
from dhscope.app.viewer.uploads import MAX_UPLOADS_IN_FLIGHT

CAP = 2**20
"""A 1 MiB cap: the check, without 50 MB of test data."""

PART = 512 * 1024
"""viser's part size."""


@pytest.fixture(scope="module")
def viewer(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ViewerApp]:
    app = ViewerApp(
        ServeConfig(port=0, sessions_dir=tmp_path_factory.mktemp("s"), max_upload_bytes=CAP)
    )
    app.start()
    yield app
    app.stop()


class Uploader:
    """A tab that sends uploads part by part, and what it was told."""

    def __init__(self, viewer: ViewerApp) -> None:
        self.headless = HeadlessClient(viewer.server)
        cid = self.headless.client_id
        assert wait_for(lambda: viewer.session(cid) is not None)
        self.session = viewer.session(cid)
        self.notes: list[tuple[str, str]] = []
        self.session.client.add_notification = (  # type: ignore[method-assign]
            lambda title, body, **kw: self.notes.append((title, body))
        )
        self.button = self.session.panels.source.recording_upload._impl.uuid
        self.states = self.session.client.gui._current_file_upload_states

    def refusals(self) -> list[tuple[str, str]]:
        """The refusals among the notifications (each upload also gets a "Receiving")."""
        return [n for n in self.notes if n[0] == "Upload refused"]

    def send(self, message: _messages.Message) -> None:
        self.headless._ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def start(self, name: str, size: int, parts: int) -> str:
        transfer = str(uuid.uuid4())
        self.send(
            _messages.FileTransferStartUpload(self.button, transfer, name, "text/csv", parts, size)
        )
        return transfer

    def part(self, transfer: str, index: int, content: bytes) -> None:
        self.send(_messages.FileTransferPart(self.button, transfer, index, content))

    def close(self) -> None:
        self.headless.close()


@pytest.fixture
def tab(viewer: ViewerApp) -> Iterator[Uploader]:
    t = Uploader(viewer)
    assert t.session.uploads.installed
    yield t
    t.close()


def test_an_upload_announced_over_the_cap_is_never_buffered(tab: Uploader) -> None:
    transfer = tab.start("big.csv", 200 * 2**20, 400)
    tab.part(transfer, 0, b"0" * PART)
    assert wait_for(lambda: tab.refusals())
    title, body = tab.refusals()[-1]
    assert title == "Upload refused" and "big.csv" in body and "over the upload limit" in body
    assert transfer not in tab.states


def test_a_client_sending_more_than_it_announced_is_cut_off_and_dropped(tab: Uploader) -> None:
    transfer = tab.start("liar.csv", 1000, 1000)  # a small file in 1000 parts, it says
    for index in range(5):  # 2.5 MB of parts
        tab.part(transfer, index, b"1" * PART)
    assert wait_for(lambda: tab.refusals())
    assert "liar.csv" in tab.refusals()[-1][1] and "dropped" in tab.refusals()[-1][1]
    assert wait_for(lambda: transfer not in tab.states)
    assert not tab.states  # nothing of it is held
    assert tab.session.uploads.refused == 1


def test_parts_adding_up_over_the_cap_are_dropped_at_the_first_part_over(tab: Uploader) -> None:
    transfer = tab.start("grows.csv", CAP, 4)
    tab.part(transfer, 0, b"2" * PART)
    tab.part(transfer, 1, b"2" * PART)
    assert wait_for(lambda: len(tab.states.get(transfer, {}).get("parts", {})) == 2)
    tab.part(transfer, 2, b"2" * 10)  # 10 bytes past both the cap and the announced size
    assert wait_for(lambda: tab.refusals()) and transfer not in tab.states


def test_too_many_uploads_at_once_drop_the_oldest(tab: Uploader) -> None:
    transfers = [tab.start(f"u{k}.csv", 100, 2) for k in range(MAX_UPLOADS_IN_FLIGHT + 1)]
    assert wait_for(lambda: transfers[-1] in tab.states)
    assert transfers[0] not in tab.states and len(tab.states) == MAX_UPLOADS_IN_FLIGHT
    assert wait_for(lambda: tab.refusals())
    assert "u0.csv" in tab.refusals()[-1][1]


def test_an_honest_upload_under_the_cap_still_arrives(tab: Uploader, faria_data: Path) -> None:
    content = (faria_data / "UR3" / "j1.csv").read_bytes()
    assert len(content) < CAP
    parts = [content[k : k + PART] for k in range(0, len(content), PART)]
    transfer = tab.start("j1.csv", len(content), len(parts))
    for index, chunk in enumerate(parts):
        tab.part(transfer, index, chunk)
    staged = tab.session.state
    assert wait_for(lambda: any(f.name == "j1.csv" for f in staged.staged.files))
    assert not [n for n in tab.notes if n[0] == "Upload refused"]


def _sent(tab: Uploader) -> list[_messages.Message]:
    """Record every message the server queues for this tab from now on."""
    connection = tab.session.client._websock_connection
    sent: list[_messages.Message] = []
    queue = connection.queue_message

    def recording(message: _messages.Message) -> None:
        sent.append(message)
        queue(message)

    connection.queue_message = recording  # type: ignore[method-assign]
    return sent


def _button_released(sent: list[_messages.Message], transfer: str, button: str) -> bool:
    """viser's upload button is disabled while ``uploadedBytes < totalBytes`` of its last
    acknowledgement (client/src/components/UploadButton.tsx): released when the server
    acknowledges the whole transfer, after removing viser's own "uploaded" notice."""
    acks = [
        m
        for m in sent
        if isinstance(m, _messages.FileTransferPartAck) and m.transfer_uuid == transfer
    ]
    removed = [
        k
        for k, m in enumerate(sent)
        if isinstance(m, _messages.RemoveNotificationMessage) and m.uuid == f"upload-{transfer}"
    ]
    if not acks or not removed:
        return False
    last = acks[-1]
    return (
        last.source_component_uuid == button
        and last.transferred_bytes >= last.total_bytes
        and removed[0] < sent.index(last)
    )


def test_a_refused_upload_releases_its_button_at_once(tab: Uploader) -> None:
    """Over the cap at the start, and over it while the parts arrive: either way the
    button is usable again without reloading the page, and nothing is buffered."""
    sent = _sent(tab)
    transfer = tab.start("big.csv", 200 * 2**20, 400)
    assert wait_for(lambda: _button_released(sent, transfer, tab.button))
    transfer = tab.start("grows.csv", CAP, 4)
    # Parts of 400 KiB: the two accepted ones (800 KiB) never reach the announced size,
    # so viser's own acknowledgement of them cannot release the button before the third
    # part is refused (with 512 KiB parts, the second one's did: a flaky test).
    for index in range(3):
        tab.part(transfer, index, b"3" * (400 * 1024))
    assert wait_for(lambda: _button_released(sent, transfer, tab.button))
    assert not tab.states
    assert not any("successfully" in str(getattr(m, "body", "")) for m in sent)


def test_parts_checked_at_once_cannot_pass_the_cap_together(tab: Uploader) -> None:
    """viser handles a tab's messages on a thread pool: three parts of a 1 MiB transfer
    announced as 1 MiB, checked while none has reached viser's buffer yet (the buffering
    held back here), are still two that fit and one refused; nothing of it is kept."""
    guard = tab.session.uploads
    transfer = tab.start("together.csv", CAP, 4)
    assert wait_for(lambda: transfer in tab.states)
    buffer = guard._part_orig

    def slow_buffer(client_id, message):  # the parts in flight, not yet counted by viser
        time.sleep(0.3)
        buffer(client_id, message)

    guard._part_orig = slow_buffer
    try:
        threads = [
            threading.Thread(
                target=guard._part,
                args=(0, _messages.FileTransferPart(tab.button, transfer, k, b"4" * PART)),
            )
            for k in range(3)
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        guard._part_orig = buffer
    assert [b for _, b in tab.refusals() if "together.csv" in b and "dropped" in b]
    assert wait_for(lambda: transfer not in tab.states)
    assert not tab.states

"""Reading a lecture file (``dhscope export-html``) back: viser's embedded recording.

The file embeds ``window.__VISER_EMBED_DATA__``: base64 of an 8-byte size, then a
zstd frame of [8-byte msgpack length][msgpack {durationSeconds, messages, ...}][binary
buffers] (viser 1.1.1's ``StateSerializer.serialize``). Decoded here from that format,
not through dhscope: the check of what the file holds.
"""

from __future__ import annotations

import base64
import re
from dataclasses import dataclass
from pathlib import Path

import msgspec
import zstandard

EMBED = re.compile(r'window\.__VISER_EMBED_DATA__="([A-Za-z0-9+/=]+)"')
"""Where the client finds the recording."""


@dataclass(frozen=True)
class Recording:
    """What a lecture file plays."""

    seconds: float
    """Playback length (s)."""
    messages: list[tuple[float, dict]]
    """(time s, message) in order."""

    def label_texts(self) -> set[str]:
        """Every text a label shows at some time: as created, and as updated."""
        texts: set[str] = set()
        for _, message in self.messages:
            if message.get("type") == "LabelMessage":
                texts.add(message["props"]["text"])
            elif message.get("type") == "SceneNodeUpdateMessage":
                text = message.get("updates", {}).get("text")
                if isinstance(text, str):
                    texts.add(text)
        return texts


def read_lecture(path: Path) -> Recording:
    """Decode the recording embedded in the HTML file at ``path``."""
    found = EMBED.search(path.read_text(encoding="utf-8"))
    assert found, f"{path}: no embedded viser recording"
    raw = base64.b64decode(found.group(1))
    size = int.from_bytes(raw[:8], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[8:], max_output_size=size)
    length = int.from_bytes(inner[:8], "little")
    doc = msgspec.msgpack.decode(inner[8 : 8 + length])
    return Recording(float(doc["durationSeconds"]), [(float(t), m) for t, m in doc["messages"]])

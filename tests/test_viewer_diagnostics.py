"""The Diagnostics tab: one card per near-parallel pair, one length format, and the
"treat as parallel" button. Truth: the demo UR3's pair 2-3 is about 0.004
deg from parallel; under a tolerance below that it is skew and its strict normal sits
hundreds of metres away; just above it, parallel again with the table's d2 back."""

from __future__ import annotations

import math
import re

from viewer_clients import Tab, click, plain, wait_for

from dhscope.app.viewer.tables import fmt_length

ONE_FORMAT = re.compile(r"-?\d+\.\d\d (mm|m|km)\b")


def test_one_length_format_mm_then_m_then_km() -> None:
    assert fmt_length(0.11237) == "112.37 mm"
    assert fmt_length(9.99) == "9990.00 mm"
    assert fmt_length(914.55) == "914.55 m"
    assert fmt_length(-1290.0) == "-1.29 km"
    assert fmt_length(-1e-7) == "0.00 mm"


def wait_diagnosed(tab: Tab) -> None:
    assert wait_for(lambda: tab.controller.computed.diagnoses is not None)


def test_cards_of_the_demo_and_treat_as_parallel(tab: Tab) -> None:
    wait_diagnosed(tab)
    diag = tab.panels.diagnostics
    titles = [f.label for f, _, _ in diag.cards]
    assert titles[0].startswith("Axes 2-3 · parallel")
    body = plain(diag.cards[0][1].content)
    assert "d2 now" in body and "Other rules" in body and "paper" in body
    assert not diag.buttons  # parallel already: no button
    angle = tab.controller.computed.diagnoses[1].angle
    # Below the pair's angle: skew, d2 at the strict normal, hundreds of metres away.
    tab.panels.conventions.inputs["angle_tolerance"].value = "0.003"
    assert math.degrees(angle) > 0.003
    wait_diagnosed(tab)
    assert tab.controller.computed.ident.relations[1].kind == "skew"
    card = diag.cards[0]
    body = plain(card[1].content)
    assert card[0].label.startswith("Axes 2-3 · skew")
    assert "d2 strict" in body and "d2 at ±0.0100 deg" in body and "As parallel" in body
    for text in (body, *(plain(b.content) for _, b, _ in diag.cards)):
        assert "e+" not in text and "e-" not in text  # no scientific lengths
        assert ONE_FORMAT.search(text)
    assert re.search(r"d2 strict\*?\*? -?\d+\.\d\d (m|km)\b", body), body
    # The button sets the tolerance just above the pair's angle: parallel again.
    button = diag.buttons[2]
    assert "Treat 2-3 as parallel" in button.label
    click(button)
    wait_diagnosed(tab)
    conv = tab.controller.computed.conventions
    assert angle < conv.angle_tolerance < angle * 1.2
    assert tab.controller.computed.ident.relations[1].kind == "parallel"
    assert tab.panels.conventions.inputs["angle_tolerance"].value == (
        f"{math.degrees(conv.angle_tolerance):.9g}"
    )
    assert abs(tab.table[1, 2]) < 1.0  # the nominal rule's d2 = 0 again

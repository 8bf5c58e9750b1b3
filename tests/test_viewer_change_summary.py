"""What a convention change says: why the forward kinematics moved, and which cells.

On the demo (the UR3 simulated by the paper's protocol) a 0.003 deg angle tolerance
turns pair 2-3, fitted ~0.004 deg apart, skew: its frame goes to the strict common
normal hundreds of metres away and the refined table is ill-conditioned. The change
summary must say so with the table's condition number and predicted FK error, the
figures the library's refinement computed (the CLI prints the same ones).
"""

from __future__ import annotations

import re

from viewer_clients import Tab

from dhscope.app.viewer.tables import ILL_CONDITIONED
from dhscope.identify.numbers import fmt_count


def test_an_ill_conditioned_change_says_why_the_fk_moved(tab: Tab) -> None:
    tab.panels.conventions.inputs["angle_tolerance"].value = "0.003"
    ident = tab.controller.computed.ident
    assert ident.relations[1].kind == "skew"
    assert ident.refinement is not None
    cond = ident.refinement.uncertainty.condition_number
    assert cond >= ILL_CONDITIONED  # the CLI figure: 117,449
    details = tab.panels.conventions.change_info.content
    assert f"condition number {fmt_count(cond)}" in details, details
    assert "Ill-conditioned" in details and "predicted FK error" in details
    fk_mm = float(re.search(r"max FK difference (\d+\.\d+) mm", details).group(1))  # type: ignore[union-attr]
    if fk_mm > 1.0:  # moved beyond the residuals: the header says why, in one line
        assert "ill-conditioned table (condition number" in tab.controller.last_change
    # No number is written in scientific notation or with a signed zero.
    assert not re.search(r"\de[+-]\d", details), details
    assert not re.search(r"-0\.0+\b(?!\d)", details), details

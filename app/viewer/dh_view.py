"""The Standard / Modified switch's contents: the Tables tab's DH table and nominal
comparison, and the downloads, in the convention the user picked.

One identification, two ways of writing it (:mod:`identify.modified`): the
modified table is derived from the standard frames, never identified on its own.
"""

from __future__ import annotations

from dhscope.app.viewer.compute import Computed
from dhscope.app.viewer.tables import dh_markdown, nominal_difference_markdown
from dhscope.identify.forms.all_forms import kinematic_forms, modified_comparison
from dhscope.identify.forms.export import AnyTable, table_markdown
from dhscope.identify.geometry.conventions import DHConvention

CONVENTION_LABELS: dict[str, DHConvention] = {"Standard": "standard", "Modified": "modified"}
"""The switch's labels (what people read) and the convention each stands for."""


def table_in(computed: Computed, convention: DHConvention) -> AnyTable:
    """The identified table written in ``convention`` (exports, tests)."""
    if convention == "modified":
        return kinematic_forms(computed.ident).modified
    return computed.ident.table


def dh_table_text(
    computed: Computed, convention: DHConvention, *, highlight: int | None = None
) -> str:
    """The Tables tab's DH table in ``convention`` (heading with the formula first)."""
    return dh_markdown(
        computed.ident,
        convention,
        highlight=highlight,
        warnings_by_row=computed.warnings_by_row or None,
    )


def comparison_text(computed: Computed, convention: DHConvention) -> str:
    """The nominal comparison in ``convention`` ("" without a nominal).

    Standard: the text computed with the identification. Modified: identified minus
    nominal with both written in modified DH (a modified nominal compares against a
    modified table), then the nominal's modified rows. The differences alone, as in
    standard (five columns: the identified rows are the DH table above), so that the
    table fits the panel.
    """
    if convention == "standard":
        return computed.tables.comparison
    ident = computed.ident
    comp = modified_comparison(ident)
    if comp is None:
        return ""
    what = "the robot's nominal" if computed.loaded.nominal is not None else "the URDF model DH"
    return (
        f"Identified minus {what}, both in modified DH (row i: a_{{i-1}}, alpha_{{i-1}}, "
        "d_i, theta_i; F: the flange row):\n\n"
        + nominal_difference_markdown(ident, "modified")
        + f"\n\n{what[0].upper()}{what[1:]} in modified DH:\n\n"
        + table_markdown(comp.nominal)
    )


def export_comparison(computed: Computed, convention: DHConvention):
    """The comparison the Markdown download carries, in ``convention`` (None: none)."""
    if convention == "modified":
        return modified_comparison(computed.ident)
    return computed.ident.comparison


__all__ = [
    "CONVENTION_LABELS",
    "comparison_text",
    "dh_table_text",
    "export_comparison",
    "table_in",
]

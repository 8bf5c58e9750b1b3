"""The Diagnostics tab's contents: one card per near-parallel pair of axes.

A card says, inside the panel's width (no wide table): the angle and distance of
the axes, the margin of the parallel test, row i's d now, at the strict common
normal and with axis i+1 tilted by ±0.01 deg, what the other rule gives (and what it
does to the forward kinematics: nothing only for exactly parallel axes), and the
tolerance that would treat the pair as parallel (the card's button sets it). Pairs
far from parallel get one line: their d follows from the geometry. Lengths use one
format (:func:`~app.viewer.tables.fmt_length`: mm below 10 m, then m, km).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np

from dhscope.app.viewer.step_model import (
    FK_CHECK_SAMPLES,
    FK_CHECK_SEED,
    FK_SAME,
    pair_scatter,
)
from dhscope.app.viewer.tables import fmt_angle, fmt_length
from dhscope.identify.forms.dh import table_from_frames
from dhscope.identify.forms.kinematics import fk_deviation
from dhscope.identify.geometry.conventions import Conventions, ParallelOrigin
from dhscope.identify.geometry.frames import build_frames
from dhscope.identify.geometry.parallel_diagnostics import PairDiagnosis
from dhscope.identify.identification import Identification
from dhscope.identify.numbers import FINE_DECIMALS

TOLERANCE_ABOVE = 1.05
""""Treat as parallel" sets the tolerance this factor above the pair's own figure
(then rounded up to two significant digits): just enough to pass the test."""


@dataclass(frozen=True)
class PairCard:
    """One near-parallel pair, as the Diagnostics tab shows it."""

    index: int
    """Frame i: the pair is axes i and i+1, its d is row i's."""
    title: str
    """Folder title: ``Axes 2-3 · skew · 0.0041 deg``."""
    body: str
    """The card's markdown (numbers only, no user text)."""
    treat_as_parallel: tuple[str, float] | None
    """(convention field, SI value) the button sets; None when already parallel."""
    button_label: str
    """The button's text (empty without a button)."""


def _round_up(value: float) -> float:
    """Round up to two significant digits (0.004123 -> 0.0042)."""
    if value <= 0:
        return value
    exp = math.floor(math.log10(value)) - 1
    step = 10.0**exp
    return math.ceil(value / step - 1e-9) * step


def parallel_tolerance_for(diag: PairDiagnosis, conv: Conventions) -> tuple[str, float]:
    """The convention field and value (SI) just above what the pair needs to be parallel."""
    if conv.tolerance_mode == "metric":
        return "angle_tolerance", math.radians(
            _round_up(math.degrees(diag.angle) * TOLERANCE_ABOVE)
        )
    quantity = 1.0 - abs(diag.real)  # the raw test on the dual dot product's real part
    return "raw_tolerance", _round_up(max(quantity, 1e-15) * TOLERANCE_ABOVE)


def _d_as_parallel(ident: Identification, diag: PairDiagnosis, field: str, value: float) -> float:
    """Row i's d once the pair is treated as parallel (every other convention unchanged)."""
    tolerance: dict[str, Any] = {field: value}  # one of the float tolerance fields
    conv = replace(ident.conventions, **tolerance)
    nominal = ident.comparison.nominal if ident.comparison is not None else None
    frames = build_frames(ident.axes, conv, home=ident.home, nominal=nominal)
    joint_types = "".join(ax.joint_type for ax in ident.axes)
    table = table_from_frames([f.pose for f in frames], joint_types, ident.home)
    return table.rows[diag.index - 1].d


def _rule_fk_change(ident: Identification, rule: str) -> float:
    """Largest end-point distance (m) between the table under parallel-origin ``rule``
    and the identified one, over :data:`FK_CHECK_SAMPLES` random configurations: 0 up
    to rounding when the pairs are exactly parallel, not for near-parallel ones."""
    conv = replace(ident.conventions, parallel_origin=cast(ParallelOrigin, rule))
    nominal = ident.comparison.nominal if ident.comparison is not None else None
    frames = build_frames(ident.axes, conv, home=ident.home, nominal=nominal)
    joint_types = "".join(ax.joint_type for ax in ident.axes)
    table = table_from_frames([f.pose for f in frames], joint_types, ident.home)
    rng = np.random.default_rng(FK_CHECK_SEED)
    lo = np.array([-math.pi if t == "R" else -0.1 for t in joint_types])
    q = rng.uniform(lo, -lo, size=(FK_CHECK_SAMPLES, len(joint_types)))
    return float(fk_deviation(table, ident.table, q).max())


def _kinematics_said(change: float, scatter: float) -> str:
    """What another rule's table does to the forward kinematics, in the card's words:
    nothing, less than the points' ``scatter`` (m), or more (another robot)."""
    figure, noise = fmt_length(change, FINE_DECIMALS), fmt_length(scatter, FINE_DECIMALS)
    if change <= FK_SAME:
        return f"same kinematics: FK within {fmt_length(FK_SAME, FINE_DECIMALS)}"
    if change <= scatter:
        return f"FK moves by {figure}, under the points' scatter {noise}"
    return f"**another robot: FK moves by {figure}, more than the points' scatter {noise}**"


def _margin(diag: PairDiagnosis) -> str:
    if diag.tolerance_mode == "metric":
        tol = fmt_angle(diag.parallel_tolerance)
        return f"{fmt_angle(diag.parallel_margin)} (tolerance {tol})"
    return f"{diag.parallel_margin:.3g} (tolerance {diag.parallel_tolerance:.3g} on 1 - |cos|)"


def pair_cards(diags: tuple[PairDiagnosis, ...], ident: Identification) -> list[PairCard]:
    """A card per near-parallel pair, in pair order."""
    cards = []
    conv = ident.conventions
    for dg in diags:
        if not dg.near_parallel:
            continue
        i, j = dg.pair
        lines = [
            f"**Angle** {fmt_angle(dg.angle)} · **distance** {fmt_length(dg.distance)}",
            f"**Parallel margin** {_margin(dg)}: "
            + ("passed" if dg.parallel_margin > 0 else "failed"),
            f"**d{i} now** {fmt_length(dg.table_d)} ({dg.kind}: {dg.rule})",
        ]
        if dg.strict == "defined" and dg.strict_d is not None:
            lines.append(f"**d{i} strict** {fmt_length(dg.strict_d)} (the strict common normal)")
        elif dg.strict == "undefined":
            lines.append(f"**d{i} strict** undefined (parallel to machine precision)")
        if dg.d_tilt_plus is not None and dg.d_tilt_minus is not None:
            lines.append(
                f"**d{i} at ±{fmt_angle(dg.tilt)}** {fmt_length(dg.d_tilt_plus)} / "
                f"{fmt_length(dg.d_tilt_minus)}"
            )
        button: tuple[str, float] | None = None
        label = ""
        if dg.kind == "parallel":
            others = [
                f"`{rule}` d{i} = {fmt_length(d)} "
                f"({_kinematics_said(_rule_fk_change(ident, rule), pair_scatter(ident, i))})"
                for rule, d in dg.d_by_rule.items()
                if rule != conv.parallel_origin
            ]
            if others:
                lines.append("**Other rules** " + " · ".join(others))
        else:
            field, value = parallel_tolerance_for(dg, conv)
            d_par = _d_as_parallel(ident, dg, field, value)
            shown = fmt_angle(value) if field == "angle_tolerance" else f"raw tolerance {value:.3g}"
            lines.append(
                f"**As parallel** (`{conv.parallel_origin}` rule): d{i} = {fmt_length(d_par)}"
            )
            button = (field, value)
            label = f"Treat {i}-{j} as parallel (tolerance {shown})"
        cards.append(
            PairCard(
                index=i,
                title=f"Axes {i}-{j} · {dg.kind} · {fmt_angle(dg.angle)}",
                body="\n\n".join(lines),
                treat_as_parallel=button,
                button_label=label,
            )
        )
    return cards


def summary_markdown(diags: tuple[PairDiagnosis, ...]) -> str:
    """The line above the cards: which pairs are near parallel, and the others in one line."""
    if not diags:
        return "_No pairs of axes to diagnose (fewer than two joints)._"
    near = [f"{d.index}-{d.index + 1}" for d in diags if d.near_parallel]
    far = [f"{d.index}-{d.index + 1}" for d in diags if not d.near_parallel]
    parts = []
    if near:
        parts.append(
            f"**Near parallel: axes {', '.join(near)}.** Their d is a choice, not a measurement."
        )
    else:
        parts.append("No pair of axes is near parallel: every d follows from the geometry.")
    if far:
        parts.append(f"Far from parallel (d from the geometry): {', '.join(far)}.")
    return " ".join(parts)


__all__ = [
    "TOLERANCE_ABOVE",
    "PairCard",
    "pair_cards",
    "parallel_tolerance_for",
    "summary_markdown",
]

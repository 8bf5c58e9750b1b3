"""One complete identification of a tab, computed before anything is drawn.

:class:`Computer` turns inputs and a convention choice into a :class:`Computed`: it
reuses a loaded source when the inputs are the same object, a source's fits when
``Conventions.fit_key()`` is unchanged, and keeps the last few identifications of a
source so that switching back to conventions seen before redraws without recomputing.
No viser here: the controller draws what this returns.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from dhscope.app.viewer.diagnosis_cards import PairCard
from dhscope.app.viewer.sources import DEFAULT_MAX_UPLOAD_BYTES, LoadedSource, load_source
from dhscope.app.viewer.state import ConventionChoice, Inputs
from dhscope.app.viewer.tables import (
    difference_markdown,
    fit_quality_markdown,
    refined_std,
    refinement_markdown,
    relations_markdown,
    warnings_markdown,
)
from dhscope.app.viewer.tabs.tables_tab import TablesText
from dhscope.identify.errors import InputError
from dhscope.identify.forms.export import table_markdown
from dhscope.identify.geometry.conventions import Conventions
from dhscope.identify.geometry.parallel_diagnostics import (
    NEAR_PARALLEL_DIAGNOSE,
    PairDiagnosis,
    fmt_deg,
)
from dhscope.identify.inputs import nominal_words, settle_signs
from dhscope.identify.io.urdf import model_identification
from dhscope.identify.pipeline import Identification, fit_axes, identify
from dhscope.identify.report import flagged_row_notes

RESULT_CACHE_SIZE = 8
"""Identifications kept per source, by conventions: switching back to conventions
seen before (comparing two rules) redraws without recomputing."""

DIAGNOSIS_PENDING = "_Diagnosing the pairs..._"
"""Shown in the diagnostics for the few ms between the redraw and the diagnosis."""


@dataclass(frozen=True, eq=False)
class Computed:
    """One complete identification of a tab, ready to draw."""

    loaded: LoadedSource
    """The source."""
    choice: ConventionChoice
    """The conventions as asked for."""
    conventions: Conventions
    """The conventions as resolved."""
    ident: Identification
    """The identification of the recording."""
    model: Identification | None
    """The URDF's exact model DH, when the source has a URDF and no robot nominal."""
    diagnoses: tuple[PairDiagnosis, ...] | None
    """Parallel-axis diagnostics per pair; None until computed, just after the redraw
    (they rebuild the frames under every parallel-origin rule: ~30 ms for 6 joints)."""
    warnings_by_row: dict[int, str]
    """DH table rows with a parallel-axis warning."""
    tables: TablesText
    """The Tables tab's markdown (DH table without highlight)."""
    seconds: float
    """Time the computation took (s)."""
    cards: tuple[PairCard, ...] = ()
    """The Diagnostics tab's cards (with the diagnoses)."""

    @property
    def has_nominal(self) -> bool:
        """A nominal table (robot or URDF) decides the free choices of "nominal" rules."""
        return self.loaded.nominal is not None or self.loaded.chain is not None


def pair_warnings(ident: Identification) -> dict[int, str]:
    """Row -> warning for pairs whose d the geometry does not determine (from the
    relations), and for the rows a flagged joint's axis enters."""
    out: dict[int, str] = {}
    for step in ident.frames[1:-1]:
        rel = step.relation
        if rel is None:
            continue
        i, j = step.index, step.index + 1
        if rel.kind == "parallel":
            out[i] = f"axes {i}-{j} parallel: d{i} is set by the parallel-origin rule, not measured"
        elif rel.kind == "identical":
            out[i] = f"axes {i}-{j} coincide: d{i} is a convention, not measured"
        elif rel.angle < NEAR_PARALLEL_DIAGNOSE:
            out[i] = (
                f"axes {i}-{j} only {fmt_deg(rel.angle)} from parallel but classified {rel.kind}: "
                f"d{i} is ill-determined"
            )
    for i, said in flagged_row_notes(ident).items():
        out[i] = f"{out[i]}; {said}" if i in out else said
    return out


class Computer:
    """Loads sources and identifies them, with the caches a tab needs.

    Args:
        max_upload_bytes: Largest accepted upload.
        loader: Loads a source (tests may count calls).
        shared: Sources already loaded (the startup source, shared read-only by tabs).
    """

    def __init__(
        self,
        *,
        max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES,
        loader: Callable[..., LoadedSource] = load_source,
        shared: Sequence[LoadedSource] = (),
    ) -> None:
        self.max_bytes = int(max_upload_bytes)
        """Largest accepted upload (bytes)."""
        self._loader = loader
        self._shared = tuple(shared)
        self.results: dict[tuple[int, ConventionChoice], Computed] = {}
        """Recent identifications by (source id, choice), most recent last."""

    def load(self, inputs: Inputs, previous: Computed | None) -> LoadedSource:
        """The source of ``inputs`` (the previous or a shared one when the same object)."""
        if previous is not None and previous.loaded.inputs is inputs:
            return previous.loaded
        for loaded in self._shared:
            if loaded.inputs is inputs:
                return loaded
        return self._loader(inputs, max_bytes=self.max_bytes)

    def cached(
        self, inputs: Inputs, choice: ConventionChoice, previous: Computed | None
    ) -> Computed | None:
        """An identification of the same source under ``choice`` seen before."""
        if previous is None or previous.loaded.inputs is not inputs:
            return None
        hit = self.results.get((id(previous.loaded), choice))
        return hit if hit is not None and hit.loaded is previous.loaded else None

    def remember(self, computed: Computed) -> None:
        """Keep ``computed`` for its source and conventions (a few, most recent last)."""
        key = (id(computed.loaded), computed.choice)
        cache = self.results
        if cache and next(iter(cache.values())).loaded is not computed.loaded:
            cache.clear()  # another source: the old results are no use
        cache.pop(key, None)
        cache[key] = computed
        while len(cache) > RESULT_CACHE_SIZE:
            cache.pop(next(iter(cache)))

    def compute(
        self, inputs: Inputs, choice: ConventionChoice, previous: Computed | None
    ) -> Computed:
        """The identification of ``inputs`` under ``choice`` (no drawing).

        Raises:
            InputError: Inputs or conventions that cannot be used.
        """
        start = time.perf_counter()
        loaded = self.load(inputs, previous)
        has_nominal = loaded.nominal is not None or loaded.chain is not None
        try:
            conv = choice.resolve(has_nominal=has_nominal)
        except ValueError as exc:
            raise InputError(str(exc), "conventions") from None
        key = conv.fit_key()
        fits = loaded.fits_cache.get(key)
        if fits is None:
            # A joint too short for its noise is seeded from the nominal (or URDF) and
            # flagged when these conventions refine, as on the command line.
            fitted = fit_axes(
                loaded.recording,
                loaded.joint_types,
                conv,
                loaded.tracked_offsets,
                reference=loaded.settled.reference_axes(),
                nominal_names=nominal_words(loaded.settled.names),
            )
            # Signs the positions cannot settle are settled here (nominal, URDF) or refused.
            fits = settle_signs(loaded.settled, fitted)
            loaded.fits_cache[key] = fits
        nominal, model = loaded.nominal, None
        if loaded.chain is not None and loaded.chain.n == loaded.n:
            tracked = loaded.recording.tracked_point if loaded.simulated else None
            model = model_identification(
                loaded.chain, conv, home=loaded.home, nominal=nominal, tracked_point=tracked
            )
            if nominal is None:
                nominal = model.table
        ident = identify(
            loaded.recording,
            loaded.joint_types,
            conv,
            home=loaded.home if loaded.home_given else None,
            nominal=nominal,
            tracked_offsets=loaded.tracked_offsets,
            fits=fits[0],
        )
        if fits[1]:
            ident = replace(ident, warnings=(*fits[1], *ident.warnings))
        warned = pair_warnings(ident)
        comparison = ""
        if ident.comparison is not None:
            what = "the robot's nominal" if loaded.nominal is not None else "the URDF model DH"
            comparison = (
                f"Identified minus {what}:\n\n"
                + difference_markdown(ident.comparison)
                + f"\n\n{what[0].upper()}{what[1:]}:\n\n"
                + table_markdown(ident.comparison.nominal)
            )
        extra = [*loaded.recording.notes] if loaded.recording.notes else []
        tables = TablesText(
            dh=table_markdown(ident.table, warnings_by_row=warned or None, std=refined_std(ident)),
            comparison=comparison,
            fits=fit_quality_markdown(ident, loaded.sources),
            relations=relations_markdown(ident),
            diagnosis=DIAGNOSIS_PENDING,
            refinement=refinement_markdown(ident),
            warnings=warnings_markdown(ident, [n for n in extra if n not in ident.notes]),
        )
        return Computed(
            loaded=loaded,
            choice=choice,
            conventions=conv,
            ident=ident,
            model=model,
            diagnoses=None,
            warnings_by_row=warned,
            tables=tables,
            seconds=time.perf_counter() - start,
        )


__all__ = ["DIAGNOSIS_PENDING", "RESULT_CACHE_SIZE", "Computed", "Computer", "pair_warnings"]

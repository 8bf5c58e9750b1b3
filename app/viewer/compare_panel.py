"""The Tables tab's Compare panel, computed: the identification shown against the
robot's nominal, a second recording of the arm, or the previous identification of
the tab (before the last convention or input change).

The comparison is the library's repeat test
(:func:`identify.calibrate.compare.compare_identifications`, as ``dhscope compare``):
per DH parameter the difference in the two reports' combined standard deviations,
the tracked point's RMS distance between the two models over the workspace against
what the reports predict, and the verdict, whose sentence is the library's own. This
module only chooses the two identifications and writes the numbers in the Tables
tab's format (mm and degrees to :data:`~identify.forms.export.HUMAN_DECIMALS`).

A second recording goes through the viewer's own loading path: the loaded source's
inputs with the recording replaced (an upload, a zip read as the Load tab reads one,
or the same robot simulated again with the next seed), loaded and identified by the
tab's :class:`~app.viewer.compute.Computer` under the conventions in use, so that the
robot, the joint data, the nominal and the conventions are the loaded one's and the
parameters compare one by one. Bad input is refused as on the Load tab: one line, in
the upload's notification (else a red one), said in the panel too; the server goes on.

:class:`Comparer` is the controller's: the panel's callbacks only record a
:class:`~app.viewer.tabs.tables_tab.CompareRequest`, and the controller calls
:meth:`Comparer.view` while it redraws (inside ``client.atomic()``). It computes only
when the request, the identification or the conventions changed. Identifying a second
recording takes about as long as the first (~1 s with the refinement): it runs on a
thread of its own, as the Plan tab's curves do, the panel saying so meanwhile, and asks
the controller to redraw when it is done; the comparison itself takes ~10 ms.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass, replace

from dhscope.app.viewer.compute import Computed, Computer
from dhscope.app.viewer.sources import LoadedSource, natural_order
from dhscope.app.viewer.state import ConventionChoice, Inputs, UploadedBytes
from dhscope.app.viewer.tabs.tables_tab import (
    CompareRequest,
    CompareTarget,
    CompareText,
)
from dhscope.app.viewer.upload_notices import UploadNotices
from dhscope.app.viewer.zip_uploads import is_zip, read_zip
from dhscope.identify.calibrate.compare import Comparison, compare_identifications
from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.export import HUMAN_DECIMALS, MM_PER_M, escape_markdown
from dhscope.identify.identification import Identification
from dhscope.identify.io.readers import is_recording_content
from dhscope.identify.numbers import FINE_DECIMALS, fmt_length, fmt_plain

SIGMA_DECIMALS = 1
"""Decimals of a difference in standard deviations (``dhscope compare``'s too): the
ratio of one pair scatters by tens of percent, a tenth is all it says."""

SIGMA_FLAG = 3.0
"""Differences of this many combined standard deviations or more (as shown) are bold:
under Gaussian errors 0.3 % of parameters get there, so a bold cell is worth a look."""

SECOND_CACHE_SIZE = 4
"""Second identifications kept (by recording and conventions): going back and forth
between the conventions compared redraws without identifying the recording again."""

PENDING = "_Identifying the second recording..._"
"""The panel while the second recording is identified (off the redraw)."""

COMPARE_THREAD = "dhscope-compare"
"""The thread that identifies a second recording."""

REFUSED = "Not compared"
"""The notification's title (and the panel line's lead) when a comparison is refused."""

UPLOADED = "Uploaded: "
"""Prefix of an uploaded second recording in the menu."""

SIMULATED_AGAIN = "Simulated again, seed {seed}"
"""The loaded robot's protocol simulated with the next seed: a second recording of the
same arm, whose noise alone differs (the repeat test on a simulation)."""

OTHER_NAMES: dict[CompareTarget, str] = {
    "nominal": "nominal",
    "recording": "second",
    "previous": "previous",
}
"""The other identification's column heading."""

ReportError = Callable[[str, BaseException], None]
"""The controller's ``report_error(title, exc)``."""


def _cell(name: str, value: float, *, signed: bool = False) -> str:
    """A DH parameter (m, rad) in mm or degrees, as the Tables tab writes them."""
    shown = math.degrees(value) if name.startswith(("alpha", "theta")) else value * MM_PER_M
    text = fmt_plain(shown, HUMAN_DECIMALS)
    return f"+{text}" if signed and not text.startswith("-") and float(text) != 0 else text


def _sigmas(value: float) -> str:
    if math.isnan(value):
        return "–"
    text = fmt_plain(value, SIGMA_DECIMALS)
    return f"**{text}**" if float(text) >= SIGMA_FLAG else text


def comparison_markdown(comparison: Comparison, other: str, against: str) -> str:
    """The library's comparison as the Compare panel shows it.

    Args:
        comparison: ``compare_identifications(shown, other)``.
        other: The other identification's column heading (``nominal``, ``second``...).
        against: What the other one is, in a few words (plain text: escaped here).
    """
    what = escape_markdown(other)
    biggest = fmt_length(comparison.fk_difference_max, FINE_DECIMALS)
    lines = [
        f"This identification against **{escape_markdown(against)}**.",
        "",
        f"**Verdict: {comparison.verdict}.** {escape_markdown(comparison.summary)}. Tracked "
        f"point over the workspace at most {biggest} apart.",
        "",
        f"Difference = {what} − this, in mm and deg (standard DH rows); σ: the difference "
        "in the two reports' standard deviations combined (– where neither has one).",
        "",
        f"| | this | {what} | difference | σ |",
        "| :--- | ---: | ---: | ---: | ---: |",
    ]
    for p in comparison.parameters:
        unit = "deg" if p.name.startswith(("alpha", "theta")) else "mm"
        lines.append(
            f"| {p.name} ({unit}) | {_cell(p.name, p.first)} | {_cell(p.name, p.second)} "
            f"| {_cell(p.name, p.difference, signed=True)} | {_sigmas(p.sigmas)} |"
        )
    return "\n".join(lines)


@dataclass(frozen=True)
class Second:
    """A second recording the panel can offer."""

    label: str
    """Its menu option."""
    inputs: Inputs
    """The loaded source's inputs with this recording in place of theirs."""
    transfer: str = ""
    """The upload's transfer id (its notification says the outcome)."""


def upload_files(upload: UploadedBytes, max_bytes: int) -> tuple[UploadedBytes, ...]:
    """An uploaded second recording as the files of one recording, in joint order: a
    zip's recordings (checked as the Load tab checks one, by name order), or the file.

    Raises:
        InputError: A zip that is refused or holds no recording.
    """
    if not is_zip(upload):
        return (upload,)
    contents = read_zip(upload, max_bytes)
    members = [
        f for f in contents.files if is_recording_content(f.name, f.content, max_bytes=max_bytes)
    ]
    if not members:
        raise InputError("no recordings in the zip", upload.name or "upload.zip")
    by_name = {f.name: f for f in members}
    return tuple(by_name[name] for name in natural_order(list(by_name)))


class Comparer:
    """What the Compare panel shows, for one tab.

    Args:
        computer: The tab's computer (loads and identifies a second recording).
        report_error: Notifies the tab of a refusal.
        request_update: Asks the controller to redraw (a second identification is done).
        notices: The tab's upload notifications (None: plain notifications).
    """

    def __init__(
        self,
        computer: Computer,
        report_error: ReportError,
        request_update: Callable[[], None],
        notices: UploadNotices | None = None,
    ) -> None:
        self._computer = computer
        self._report = report_error
        self._request_update = request_update
        self._notices = notices
        self._lock = threading.Lock()
        self._jobs: set[Hashable] = set()
        self._done = 0
        """Second identifications finished (a new one makes the panel recompute)."""
        self._current: Identification | None = None
        self._previous: Identification | None = None
        self._shown: tuple[Hashable, CompareText] | None = None
        self._seconds: OrderedDict[Hashable, Computed | InputError] = OrderedDict()
        self.last: Comparison | None = None
        """The comparison shown last (None: none); tests check it against the library."""

    @property
    def previous(self) -> Identification | None:
        """The identification shown before the current one (None: none yet)."""
        return self._previous

    def view(self, computed: Computed | None, request: CompareRequest) -> CompareText:
        """The panel for ``computed`` (None: nothing loaded) and the user's request."""
        if computed is None:
            self._current, self._previous, self._shown, self.last = None, None, None, None
            return CompareText("_Nothing identified yet._", request.target)
        if computed.ident is not self._current:
            self._previous, self._current = self._current, computed.ident
        seconds = self._second_sources(computed.loaded, request)
        labels = tuple(s.label for s in seconds)
        second = next((s for s in seconds if s.label == request.source), None)
        if second is None and seconds:
            second = seconds[0]
        with self._lock:
            done = self._done
        key = (
            done,
            request.target,
            id(computed.ident),
            id(self._previous) if request.target == "previous" else None,
            None if second is None or request.target != "recording" else second.label,
            id(request.upload),
        )
        if self._shown is not None and self._shown[0] == key:
            return self._shown[1]
        markdown = self._markdown(computed, request.target, second)
        text = CompareText(markdown, request.target, labels, "" if second is None else second.label)
        self._shown = (key, text)
        return text

    def _second_sources(self, loaded: LoadedSource, request: CompareRequest) -> list[Second]:
        base = replace(loaded.inputs, take_spans=None)
        out = []
        if request.upload is not None:
            up = request.upload
            label = UPLOADED + (up.name[:60] or "upload")
            # The files are read when compared (refused there, in the upload's notice).
            out.append(Second(label, replace(base, uploads=(up,)), transfer=up.transfer))
        if loaded.simulated:
            sim = base.simulation
            again = replace(base, simulation=replace(sim, seed=sim.seed + 1))
            out.append(Second(SIMULATED_AGAIN.format(seed=sim.seed + 1), again))
        return out

    def _markdown(self, computed: Computed, target: CompareTarget, second: Second | None) -> str:
        self.last = None
        try:
            other = self._other(computed, target, second)
            if isinstance(other, str):
                return other
            if other is None:
                return PENDING
            comparison = compare_identifications(computed.ident, other)
        except InputError as exc:
            transfer = second.transfer if target == "recording" and second is not None else ""
            if not self._finish(transfer, REFUSED, str(exc), ok=False):
                self._report(REFUSED, exc)
            return f"⚠ {REFUSED}: {escape_markdown(str(exc))}."
        except Exception as exc:  # a bug here must not cost the tab its redraw
            self._report("Internal error", exc)
            return "_The comparison failed (logged on the server)._"
        if target == "recording" and second is not None and second.transfer:
            self._finish(second.transfer, f"{second.label} compared", comparison.summary, ok=True)
        self.last = comparison
        against = {
            "nominal": f"the {self._nominal_kind(computed)}",
            "recording": "a second recording" if second is None else second.label,
            "previous": "the previous identification",
        }[target]
        return comparison_markdown(comparison, OTHER_NAMES[target], against)

    @staticmethod
    def _nominal_kind(computed: Computed) -> str:
        return "robot's nominal" if computed.loaded.nominal is not None else "URDF model DH"

    def _finish(self, transfer: str, title: str, body: str, *, ok: bool) -> bool:
        if not transfer or self._notices is None:
            return False
        return self._notices.finish(transfer, title, body, ok=ok)

    def _other(
        self, computed: Computed, target: CompareTarget, second: Second | None
    ) -> Identification | DHTable | str | None:
        """The identification (or nominal table) to compare with, why there is none, or
        None while it is being identified."""
        if target == "nominal":
            nominal = computed.ident.comparison
            if nominal is None:
                return (
                    "_No nominal for this source: pick a bundled robot or open a URDF on the "
                    "Load tab, or compare with a second recording._"
                )
            return nominal.nominal
        if target == "previous":
            if self._previous is None:
                return (
                    "_No previous identification in this tab yet: after the next convention "
                    "or input change, the one shown now is the previous._"
                )
            return self._previous
        if second is None:
            return (
                "_Upload a second recording of the arm (a zip of one file per joint, or one "
                "take): it is identified as the loaded one and compared._"
            )
        return self._identify(second, computed.choice)

    def _identify(self, second: Second, choice: ConventionChoice) -> Identification | None:
        """The second recording identified as the loaded one (cached a few); None while
        its thread identifies it.

        Raises:
            InputError: The recording is refused.
        """
        uploads = tuple(id(u) for u in second.inputs.uploads)  # held by the request
        key = (second.label, uploads, second.inputs.simulation, choice)
        with self._lock:
            done = self._seconds.get(key)
            if done is None:
                if key not in self._jobs:
                    self._jobs.add(key)
                    threading.Thread(
                        target=self._run,
                        args=(key, second, choice),
                        name=COMPARE_THREAD,
                        daemon=True,
                    ).start()
                return None
            self._seconds.move_to_end(key)
        if isinstance(done, InputError):
            raise done
        return done.ident

    def _run(self, key: Hashable, second: Second, choice: ConventionChoice) -> None:
        """Identify ``second`` (on its thread), keep it, and ask for a redraw."""
        result: Computed | InputError
        try:
            inputs = second.inputs
            if inputs.uploads:
                files = upload_files(inputs.uploads[0], self._computer.max_bytes)
                inputs = replace(inputs, uploads=files, recording_paths=(), embedded=())
            result = self._computer.compute(inputs, choice, None)
        except InputError as exc:  # said on the redraw, as the panel's refusal
            result = exc
        except Exception as exc:  # a bug: notified and logged, the tab goes on
            self._report("Internal error", exc)
            result = InputError("the comparison failed (logged on the server)", "compare")
        with self._lock:
            self._jobs.discard(key)
            self._seconds[key] = result
            while len(self._seconds) > SECOND_CACHE_SIZE:
                self._seconds.popitem(last=False)
            self._done += 1
        self._request_update()


__all__ = [
    "OTHER_NAMES",
    "SIGMA_FLAG",
    "Comparer",
    "Second",
    "comparison_markdown",
    "upload_files",
]

"""A continuous take loaded in the viewer, re-cut at the boundaries edited on the Take tab.

The take is split by the library's settle (:func:`identify.inputs.settle_inputs`, as on
the command line: by its motion, in the take order); here only the viewer's own input,
the boundaries typed on the Take tab's timeline
(:attr:`~app.viewer.state.Inputs.take_spans`), re-cuts it
(:func:`identify.segment.split_at`). A span that holds too few samples raises the
library's one-line :class:`~identify.errors.RecordingError`: the controller notifies it
and keeps what was loaded before.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from dhscope.identify.errors import RecordingError
from dhscope.identify.inputs import SettledInputs
from dhscope.identify.io.segment import split_at

if TYPE_CHECKING:
    from dhscope.app.viewer.state import Inputs


def recut_at_spans(settled: SettledInputs, inputs: Inputs) -> SettledInputs:
    """The settled take re-cut at the edited spans (unchanged without a take or edits).

    Raises:
        RecordingError: As many spans as joints are needed, each holding 3 samples.
    """
    spans = inputs.take_spans
    if spans is None or settled.take is None or settled.take_recording is None:
        return settled
    take = settled.take_recording
    if len(spans) != settled.n:
        raise RecordingError(
            f"{len(spans)} edited sweeps for {settled.n} joints", take.joints[0].source
        )
    recording, split = split_at(take, settled.take, list(spans))
    return replace(settled, recording=recording, take=split)


__all__ = ["recut_at_spans"]

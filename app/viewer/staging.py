"""Recording uploads: checked one by one as they arrive, staged, and identified together
once there is one per joint (or when the user asks).

The stager writes only :class:`~app.viewer.state.SessionState` (under its lock): the
controller takes it from there, like any other input change.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

from dhscope.app.viewer.sources import natural_order
from dhscope.app.viewer.state import Requests, SessionState, StagedRecordings, UploadedBytes
from dhscope.identify.errors import InputError
from dhscope.identify.readers import parse_points

ReportError = Callable[[str, BaseException], None]
"""The controller's ``report_error(title, exc)``."""


class UploadStager:
    """Stages the recording uploads of one tab.

    Args:
        state: The tab's state.
        report_error: Notifies the tab of a refused upload.
        max_bytes: Largest accepted upload.
    """

    def __init__(self, state: SessionState, report_error: ReportError, max_bytes: int) -> None:
        self._state = state
        self._report = report_error
        self.max_bytes = max_bytes
        """Largest accepted upload (bytes)."""
        self._tried: tuple[tuple[int, ...], tuple[str, ...]] | None = None

    def stage(self, requests: Requests, expected: int | None) -> bool:
        """Check and stage the uploads of ``requests``; identify the staged files once
        there is one per joint (``expected``; again when the joint order is edited), or
        when asked to. Returns whether the staged list changed (the panel shows it)."""
        for upload in requests.recording_uploads:
            try:
                self.check(upload)
            except InputError as exc:
                self._report("Upload refused", exc)
                continue
            with self._state.lock:
                staged = self._state.staged
                staged.files = [f for f in staged.files if f.name != upload.name] + [upload]
                staged.order = tuple(natural_order([f.name for f in staged.files]))
        with self._state.lock:
            if requests.clear_staged:
                self._state.staged = StagedRecordings()
                self._tried = None
            staged = self._state.staged
            files, order = list(staged.files), staged.order
            in_use = self._state.inputs.uploads
            if self._state.inputs.joint_types:
                expected = len(self._state.inputs.joint_types)
        changed = bool(requests.recording_uploads or requests.clear_staged)
        if not files:
            return changed
        attempt = (tuple(id(f) for f in files), order)
        complete = len(files) == expected and attempt != self._tried
        if not (requests.apply_staged or complete):
            return changed
        self._tried = attempt  # a refused set is not retried on every update
        try:
            ordered = tuple(self.ordered(files, order))
        except InputError as exc:
            self._report("Uploads not identified", exc)
            with self._state.lock:  # the field goes back to the order from the names
                self._state.staged.order = tuple(natural_order([f.name for f in files]))
            return True
        if len(ordered) == len(in_use) and all(
            a is b for a, b in zip(ordered, in_use, strict=True)
        ):
            return changed
        with self._state.lock:
            self._state.inputs = replace(
                self._state.inputs,
                uploads=ordered,
                recording_paths=(),
                embedded=(),
                urdf_path=None if self._state.inputs.robot else self._state.inputs.urdf_path,
            )
        return changed

    def check(self, upload: UploadedBytes) -> None:
        """Refuse an upload that is too large or not a recording.

        Raises:
            InputError: Naming the file and the problem.
        """
        if len(upload.content) > self.max_bytes:
            raise InputError(
                f"{len(upload.content) / 2**20:.1f} MB is over the upload limit of "
                f"{self.max_bytes / 2**20:.0f} MB",
                upload.name or "upload",
            )
        if upload.name.lower().endswith((".yaml", ".yml")):
            return  # a recording.yaml: checked with the files it names
        parse_points(upload.content, upload.name or "upload", max_bytes=self.max_bytes)

    @staticmethod
    def ordered(files: list[UploadedBytes], order: Sequence[str]) -> list[UploadedBytes]:
        """The files in ``order``.

        Raises:
            InputError: ``order`` does not name every file exactly once.
        """
        by_name = {f.name: f for f in files}
        if sorted(order) != sorted(by_name):
            missing = sorted(set(by_name) - set(order))
            unknown = sorted(set(order) - set(by_name))
            problem = "joint order must list every uploaded file once"
            if missing:
                problem += f"; missing {', '.join(missing)}"
            if unknown:
                problem += f"; not uploaded: {', '.join(unknown)}"
            raise InputError(problem, "joint order")
        return [by_name[name] for name in order]


__all__ = ["UploadStager"]

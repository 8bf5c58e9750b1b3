"""Files a tab reads and writes: saved sessions (folder and uploads) and exports.

No viser here: the controller notifies and sends the downloads.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from dhscope.app import session_dirs
from dhscope.app.sessions import Session, embed_recording, load_session, save_session
from dhscope.app.viewer.compute import Computed
from dhscope.app.viewer.dh_view import export_comparison, table_in
from dhscope.app.viewer.sources import inputs_from_session
from dhscope.app.viewer.state import ConventionChoice, ExportKind, Inputs, SessionLoad
from dhscope.identify.errors import InputError
from dhscope.identify.forms.export import (
    rtb_snippet,
    table_csv,
    table_latex,
    table_markdown,
    table_yaml,
)
from dhscope.identify.forms.urdf_export import dh_to_urdf
from dhscope.identify.geometry.conventions import DHConvention

EXPORT_STEM_CHARS = 40
"""Longest robot-name part of a downloaded file's name."""


@dataclass(frozen=True)
class OpenedSession:
    """What a loaded session sets in a tab."""

    inputs: Inputs
    """What is identified."""
    conventions: ConventionChoice
    """How it is identified."""
    dh: DHConvention = "standard"
    """How the DH table is written (the Standard / Modified switch; ``view.dh``)."""
    description: str = ""
    """The session's description (plain text; the Load tab shows it)."""


def safe_stem(text: str) -> str:
    """A file-name part from any text: letters, digits, ``_ - .`` only."""
    kept = "".join(ch if ch.isascii() and (ch.isalnum() or ch in "_-.") else "_" for ch in text)
    return kept.strip("._-")[:EXPORT_STEM_CHARS] or "robot"


SAVING_OFF = (
    "saving is off: this viewer is served to the network (--host), where every browser "
    "would see and overwrite every other's sessions; download the session instead, or "
    "restart with --shared-sessions"
)
"""What a save says when the sessions folder is not shared (one line)."""


class SessionFiles:
    """Sessions and exports of one tab.

    Args:
        sessions_dir: Folder of saved sessions.
        max_bytes: Largest accepted session upload.
        saved_sessions: Whether the tab may list, open and save the folder's sessions
            (off when the viewer is served to a network without ``--shared-sessions``:
            every browser would read and overwrite every other's); the examples,
            uploads and downloads stay.
    """

    def __init__(self, sessions_dir: Path, max_bytes: int, *, saved_sessions: bool = True) -> None:
        self.sessions_dir = Path(sessions_dir)
        """Folder of saved sessions."""
        self.max_bytes = max_bytes
        """Largest accepted upload (bytes)."""
        self.saved_sessions = saved_sessions
        """Whether the sessions folder is listed, opened and written."""

    def names(self) -> list[str]:
        """Session files: the saved ones (when :attr:`saved_sessions`), then the examples."""
        labels = session_dirs.session_labels(self.sessions_dir)
        if self.saved_sessions:
            return labels
        return [n for n in labels if n.startswith(session_dirs.EXAMPLES_PREFIX)]

    def load(self, request: SessionLoad) -> OpenedSession:
        """The inputs, conventions and DH convention of a saved or uploaded session
        (standard for a session saved before the switch was stored).

        Raises:
            InputError: Not a session, over the limit, or not in the sessions folder.
        """
        if request.upload is not None:
            upload = request.upload
            if len(upload.content) > self.max_bytes:
                raise InputError("over the upload limit", upload.name or "session upload")
            session = load_session(upload.content, name=upload.name or "session upload")
        else:
            if request.name not in self.names():
                raise InputError("no such session in the sessions folder", request.name)
            path = session_dirs.session_path(request.name, self.sessions_dir)
            if path is None:  # removed since it was listed
                raise InputError("no such session in the sessions folder", request.name)
            session = load_session(path)
        inputs, choice = inputs_from_session(session)
        return OpenedSession(inputs, choice, session.dh_convention, session.description)

    def session_of(
        self,
        computed: Computed,
        name: str,
        *,
        embed_files: bool = False,
        dh: DHConvention = "standard",
    ) -> Session:
        """The tab's inputs and conventions as a session (measured recordings embedded),
        with the DH convention the tab shows (``dh``)."""
        inputs, loaded = computed.loaded.inputs, computed.loaded
        urdf_path, urdf_text, urdf_name = inputs.urdf_path, None, ""
        if inputs.urdf_upload is not None or (
            urdf_path is not None and (embed_files or not self._inside_sessions(urdf_path))
        ):
            if inputs.urdf_upload is not None:
                raw, source_name = inputs.urdf_upload.content, inputs.urdf_upload.name
            else:
                assert urdf_path is not None  # the condition above
                raw, source_name = Path(urdf_path).read_bytes(), Path(urdf_path).name
            try:
                urdf_text = raw.decode("utf-8")
            except UnicodeDecodeError:
                raise InputError("the URDF is not UTF-8 text: cannot embed it", "session") from None
            urdf_name = safe_stem(Path(source_name).stem) + ".urdf"
            urdf_path = None
        recordings = () if loaded.simulated else embed_recording(loaded.recording)
        needs_types = bool(recordings) or inputs.home is not None
        return Session(
            robot=inputs.robot,
            urdf_path=urdf_path,
            urdf_text=urdf_text,
            urdf_name=urdf_name,
            recordings=recordings,
            joint_types=loaded.joint_types if needs_types else inputs.joint_types,
            home=inputs.home,
            tracked_offsets=inputs.tracked_offsets,
            units="auto",
            nominal=inputs.nominal_robot,
            nominal_file=inputs.nominal_file,
            preset=computed.choice.preset,
            overrides=computed.choice.overrides,
            simulation=inputs.simulation,
            name=name,
            dh_convention=dh,
        )

    def _inside_sessions(self, path: Path) -> bool:
        return Path(path).resolve().is_relative_to(self.sessions_dir.resolve())

    def save(self, name: str, computed: Computed, dh: DHConvention = "standard") -> Path:
        """Save the session in the sessions folder, with the DH convention ``dh`` the
        tab shows (it opens in it again).

        Raises:
            InputError: A refused name, or the file cannot be written.
        """
        if not self.saved_sessions:
            raise InputError(SAVING_OFF, "session")
        try:
            session = self.session_of(computed, name.strip(), dh=dh)
            return save_session(session, name, sessions_dir=self.sessions_dir)
        except OSError as exc:
            raise InputError(f"cannot write: {exc.strerror or exc}", "session") from None

    def export(
        self, kind: ExportKind, computed: Computed, convention: DHConvention = "standard"
    ) -> tuple[str, bytes]:
        """A download: file name and contents, tables written in ``convention`` (the
        URDF is the same robot either way; the session opens in ``convention``).

        Raises:
            InputError: The identification cannot be written in that format.
        """
        loaded, table = computed.loaded, table_in(computed, convention)
        robot = loaded.robot.name if loaded.robot else loaded.chain.name if loaded.chain else ""
        stem = safe_stem(robot or "identified")
        desc = f"Identified by dhscope from {robot or 'recordings'} ({computed.choice.preset})."
        try:
            if kind == "yaml":
                return f"{stem}_dh.yaml", table_yaml(table, name=stem, description=desc).encode()
            if kind == "csv":
                return f"{stem}_dh.csv", table_csv(table).encode()
            if kind == "markdown":
                text = table_markdown(table, comparison=export_comparison(computed, convention))
                return f"{stem}_dh.md", text.encode()
            if kind == "latex":
                return f"{stem}_dh.tex", table_latex(table, caption=desc).encode()
            if kind == "urdf":
                text = dh_to_urdf(
                    computed.ident.table, name=f"{stem}_identified", limits=loaded.limits
                )
                return f"{stem}_identified.urdf", text.encode()
            if kind == "lecture":
                from dhscope.app.viewer.lecture_export import lecture_title, record_lecture

                title = lecture_title(loaded.label, computed.choice.preset)
                lecture = record_lecture(computed.ident, title=title, dh=convention)
                return f"{stem}_construction.html", lecture.html.encode()
            if kind == "rtb":
                text = rtb_snippet(table, name=f"{stem}_identified", qlim=loaded.limits)
                return f"{stem}_dhrobot.py", text.encode()
            with tempfile.TemporaryDirectory() as tmp:
                session = self.session_of(computed, stem, embed_files=True, dh=convention)
                path = save_session(session, Path(tmp) / f"{stem}_session.yaml")
                return path.name, path.read_bytes()
        except ValueError as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(str(exc), kind) from None


__all__ = ["EXPORT_STEM_CHARS", "SAVING_OFF", "OpenedSession", "SessionFiles", "safe_stem"]

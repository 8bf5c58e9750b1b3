"""What every tab shares: the tab's state, the controller to call back, and the
"syncing" flag that tells a user's edit from the program's own assignment.

In viser, assigning ``handle.value`` fires the handle's callbacks synchronously. The
``show_*`` / ``update`` methods of the tabs assign inside :meth:`Wiring.syncing`, and
callbacks registered with :meth:`Wiring.wire` skip those; a user's edit is recorded in
the :class:`~app.viewer.state.SessionState` and the controller asked to update.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import Any, Protocol

from dhscope.app.viewer.state import SessionState, UploadedBytes
from dhscope.app.viewer.viser_private import gui_uuid, is_button
from dhscope.identify.errors import InputError
from dhscope.identify.forms.export import escape_markdown


class PanelActions(Protocol):
    """What the panels need from the controller."""

    def request_update(self) -> None:
        """Recompute and redraw whatever the recorded requests need."""

    def report_error(self, title: str, exc: BaseException) -> None:
        """Show a failure to the user (and log it if it is a bug)."""


class Wiring:
    """The state, the controller and the syncing flag of one browser tab.

    Args:
        state: The tab's state, written by the callbacks.
        actions: The controller.
    """

    def __init__(self, state: SessionState, actions: PanelActions) -> None:
        self.state = state
        self.actions = actions
        self._sync = threading.local()
        self.has_nominal = False
        """The loaded source has a nominal (the "nominal" rules resolve to it)."""
        self.transfer_of: Callable[[Any], str] = lambda handle: ""
        """The transfer id of the upload just finished on an upload button (set by the
        tab's :class:`~app.viewer.upload_notices.UploadNotices`)."""
        self.refused: dict[str, tuple[str, str]] = {}
        """Text fields (uuid) holding a refused text: (text, why). Shown next to them;
        the field keeps the text until the user corrects it or the source changes."""
        self.on_refused: Callable[[], None] = lambda: None
        """Called when :attr:`refused` changed (the panels show it)."""
        self._recorded: dict[str, float] = {}
        """Per input (uuid): ``update_timestamp`` of the last value recorded in the state
        or shown by the program. A newer timestamp is a user's edit not yet recorded."""
        self._known: dict[str, Any] = {}
        """Per input (uuid): the value last recorded in the state or shown by the program.
        Another value in the input is a user's edit not yet recorded, even before its
        timestamp says so: viser stores an edit's value first and its timestamp after."""

    @contextlib.contextmanager
    def syncing(self) -> Iterator[None]:
        """Assignments made inside are the program's, not the user's: callbacks skip them."""
        previous = getattr(self._sync, "active", False)
        self._sync.active = True
        try:
            yield
        finally:
            self._sync.active = previous

    def user(self) -> bool:
        """The callback running now is a user's edit."""
        return not getattr(self._sync, "active", False)

    def wire(self, register: Callable[[Callable[[Any], None]], Any]) -> Callable:
        """Decorator: ``register`` a callback that runs only for user edits, never raises.

        A refused value (:class:`InputError`) is notified and the panels are redrawn
        from the state, so that the field shows the value in use again. Text fields
        are the exception: viser sends them at every keystroke, and "0.00" on the way
        to "0.003" is no mistake. A refused text is kept in its field and said next
        to it (:attr:`refused`), never notified nor replaced while the user types.
        """

        handle: Any = getattr(register, "__self__", None)
        # Inputs whose latest value is all that matters (not buttons, not uploads):
        # browser callbacks run concurrently on viser's thread pool and may record
        # out of order; a callback older than the value recorded last is skipped.
        latest_wins = (
            handle is not None
            and getattr(register, "__name__", "") == "on_update"
            and not is_button(handle)
        )

        if latest_wins:
            self._recorded.setdefault(gui_uuid(handle), handle.update_timestamp)
            self._known.setdefault(gui_uuid(handle), handle.value)
        typed = latest_wins and isinstance(handle.value, str) and not hasattr(handle, "options")

        def decorate(fn: Callable[[Any], None]) -> Callable[[Any], None]:
            def callback(event: Any) -> None:
                if not self.user():
                    if latest_wins:  # the program's own assignment: shown, so recorded
                        self._recorded[gui_uuid(handle)] = handle.update_timestamp
                        self._known[gui_uuid(handle)] = handle.value
                    return
                try:
                    if latest_wins:
                        with self.state.lock:
                            stamp = handle.update_timestamp
                            uuid = gui_uuid(handle)
                            if stamp < self._recorded.get(uuid, 0.0):
                                return  # a later edit of this input is recorded already
                            self._recorded[uuid] = stamp
                            self._known[uuid] = handle.value
                            fn(event)  # reads the input's value now: the latest one
                            if self.refused.pop(uuid, None) is not None:
                                self.on_refused()
                    else:
                        fn(event)
                except InputError as exc:
                    if typed:
                        with self.state.lock:
                            self.refused[gui_uuid(handle)] = (handle.value, str(exc))
                        self.on_refused()
                        return
                    self.actions.report_error("Not applied", exc)
                    self.actions.request_update()  # redraw the panels from the state
                except Exception as exc:
                    self.actions.report_error("Internal error", exc)
                    return
                self.actions.request_update()

            register(callback)
            return fn

        return decorate

    def forget_refused(self, handles: Any) -> None:
        """Drop the refused texts of ``handles`` (the source changed: show its values)."""
        uuids = {gui_uuid(h) for h in handles}
        with self.state.lock:
            dropped = [u for u in self.refused if u in uuids]
            for u in dropped:
                del self.refused[u]
        if dropped:
            self.on_refused()

    def refused_markdown(self, labelled: dict[str, str]) -> str:
        """The refused texts among ``labelled`` (uuid -> label), one line each."""
        with self.state.lock:
            items = [(labelled[u], t, why) for u, (t, why) in self.refused.items() if u in labelled]
        # The error names the field already ("Angle tol. (deg): must be ...").
        return "\n\n".join(f"⚠ Not applied: {escape_markdown(why)}." for _, _, why in items)

    def uploaded(self, handle: Any) -> UploadedBytes:
        """The file an upload button just received, with its transfer id."""
        value = handle.value
        return UploadedBytes(value.name, value.content, transfer=self.transfer_of(handle))

    def set(self, handle: Any, value: Any) -> None:
        """Show ``value`` in an input, unless the user edited it since the state was
        taken: that edit's callback is still to record it, and the update it asks for
        will show it (overwriting it here would make the last choice lose)."""
        uuid = gui_uuid(handle)
        with self.state.lock:
            if uuid in self.refused:
                return  # the user's refused text stays until corrected
            seen = self._recorded.get(uuid)
            edited = seen is not None and (
                handle.update_timestamp > seen or handle.value != self._known.get(uuid)
            )
            if edited and handle.value != value:
                return
            with self.syncing():
                handle.value = value
            self._known[uuid] = handle.value

    def edit(self, fn: Callable[[SessionState], None]) -> None:
        """Change the state under its lock."""
        with self.state.lock:
            fn(self.state)

    def edit_inputs(self, **changes: Any) -> None:
        """Replace fields of the (frozen) inputs under the lock."""
        with self.state.lock:
            self.state.inputs = replace(self.state.inputs, **changes)


def set_content(handle: Any, content: str) -> None:
    """Replace a markdown's content, sending nothing when it is unchanged."""
    if handle.content != content:
        handle.content = content


__all__ = ["PanelActions", "Wiring", "set_content"]

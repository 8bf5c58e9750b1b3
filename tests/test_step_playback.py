"""Play in time, and the construction's model and text without viser.

The thread (:class:`~app.viewer.step_playback.PlaybackThread`) runs at real speed on
the UR3's exact chain: at speed 1 a step is held :data:`STEP_HOLD_SECONDS` and each
motion takes :data:`MOTION_SECONDS`, so after a fraction of a second it must still be
on the first steps (the thread once took the last step's index for the previous
tick's time, and jumped to the end in one tick).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from dhscope.app.viewer import step_model
from dhscope.app.viewer.state import SessionState
from dhscope.app.viewer.step_model import step_count
from dhscope.app.viewer.step_playback import PlaybackThread
from dhscope.app.viewer.step_schedule import MOTION_SECONDS, STEP_HOLD_SECONDS
from dhscope.identify.pipeline import Identification
from tests.synthetic import UR3
from tests.test_stepper import chain_ident

VIEWER_DIR = Path(step_model.__file__).parent
"""Where the viewer's modules are."""

PURE_MODULES = (
    "step_model",
    "step_text",
    "step_schedule",
    "modified_step_model",
    "modified_step_text",
)
"""The construction's model, text and schedule: no viser."""

WATCH_SECONDS = 0.8
"""How long the thread plays in the test: under the first step's hold plus one motion,
so at speed 1 it cannot have passed step 1."""


def _play(ident: Identification, speed: float, seconds: float) -> tuple[int, float, bool]:
    state = SessionState()
    state.view.stepping, state.view.playing, state.view.speed = True, True, speed
    thread = PlaybackThread(state, lambda: ident, lambda: None, lambda: False)
    thread.start()
    try:
        time.sleep(seconds)
        with state.lock:
            return state.view.step, state.view.phase, state.view.playing
    finally:
        with state.lock:
            state.view.playing = False
        thread.join(timeout=2.0)


def test_play_at_speed_one_keeps_time() -> None:
    ident = chain_ident(UR3)
    assert WATCH_SECONDS < STEP_HOLD_SECONDS + MOTION_SECONDS
    step, phase, playing = _play(ident, 1.0, WATCH_SECONDS)
    assert playing, "Play stopped after a fraction of a second"
    assert step <= 1 and phase < 1.0, (step, phase)


def test_play_at_speed_four_is_not_at_the_end_after_a_second() -> None:
    ident = chain_ident(UR3)
    step, _, playing = _play(ident, 4.0, 1.0)
    # At speed 4 a step with four motions lasts (1.5 + 4 x 1.2) / 4 s: about 1.6 s.
    assert playing and step <= 2, step
    assert step < step_count(ident) - 1


def test_model_text_and_schedule_import_without_viser() -> None:
    # The package's __init__ builds the server (viser); the modules themselves must not
    # need it: the package is stood in for by a bare one, and importing viser fails.
    code = f"""
import importlib.abc, sys, types
import dhscope.app
class NoViser(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "viser" or name.startswith("viser."):
            raise ImportError("viser is blocked")
        return None
sys.meta_path.insert(0, NoViser())
package = types.ModuleType("dhscope.app.viewer")
package.__path__ = [{str(VIEWER_DIR)!r}]
sys.modules["dhscope.app.viewer"] = package
for name in {PURE_MODULES!r}:
    __import__("dhscope.app.viewer." + name)
print("ok")
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]

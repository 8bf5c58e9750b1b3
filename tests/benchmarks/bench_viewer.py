"""Milliseconds from a convention change to the redraw sent, on the paper's UR3 recording.

Run from the repository root (needs ``../shared/data/faria2019/UR3``)::

    python tests/benchmarks/bench_viewer.py            # 40 changes per case
    python tests/benchmarks/bench_viewer.py --changes 10

It serves the viewer on a free port with the paper's UR3 recording, opens one headless
tab (a real viser client over the websocket: ``tests/viewer_clients.py``), and changes
conventions the way a browser does: by assigning the panel's dropdown value, which runs
the callback and the controller's update synchronously. For each change it prints:

* **redraw**: from the assignment to the redraw (scene, DH/comparison/fit/relation
  tables, change summary) flushed to the websocket (the target: under 50 ms);
* **1st bytes**: until the first bytes of the change arrive at the headless tab;
* **complete**: until the parallel-axis diagnosis, computed just after the redraw,
  is flushed too.

First, the **Plan tab**: seconds to compute both curves for a few robots,
the time Predict takes to return (the curves compute on the tab's plan worker), and
the redraw times of convention changes made while the worker computes.

Then, **new tabs** of the demo (``dhscope serve``, no SOURCE): server-side time from a
tab's connection to its first identification drawn (its session built: panels, scene,
tables, the URDF model), for the first tab and for the tabs after it, which take the
demo's identification, diagnosis and URDF meshes from ``app/viewer/demo_cache.py``
(the issue's target: under 1 s). ``--cold-tabs`` measures without that cache.

Cases: the recording alone, and with the bundled UR3 selected (a nominal table: the
comparison and the ``nominal`` rules add work). Each change is measured cold (the
identification under those conventions was never computed: the fits are reused, the
rest is recomputed) and warm (switching back to conventions seen before, from the
tab's small result cache). Nothing is asserted; the figures are printed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from viewer_clients import HeadlessClient, wait_for  # noqa: E402

from dhscope.app.viewer.app import ClientSession, ServeConfig, ViewerApp  # noqa: E402

UR3 = REPO.parent / "shared" / "data" / "faria2019" / "UR3"
"""The paper's UR3 recording (six files, 237-370 samples each)."""

CHANGES: tuple[tuple[str, str], ...] = (
    ("parallel_origin", "paper"),
    ("parallel_origin", "previous-origin"),
    ("sign_rule", "paper"),
    ("sign_rule", "continuity"),
)
"""Convention changes cycled through (none changes the fits' key: no refit)."""

POLL_S = 0.0002
"""Polling interval for the first bytes at the client (s)."""

TARGET_MS = 50.0
"""The issue's target for a change to the redraw being sent."""


def _stats(label: str, values: list[float]) -> str:
    ordered = sorted(values)
    p90 = ordered[min(len(ordered) - 1, int(0.9 * len(ordered)))]
    return (
        f"  {label:<11} median {statistics.median(values):6.1f} ms   p90 {p90:6.1f} ms   "
        f"max {max(values):6.1f} ms"
    )


def _measure(session: ClientSession, tab: HeadlessClient, changes: int, cold: bool) -> None:
    panels, controller = session.panels, session.controller
    redraw, at_client, complete = [], [], []
    for k in range(changes):
        name, value = CHANGES[k % len(CHANGES)]
        if cold:
            controller.computer.results.clear()  # nothing cached but the fits
        received = tab.received_bytes
        widget = panels.conventions.inputs[name]
        worker = threading.Thread(target=lambda w=widget, v=value: setattr(w, "value", v))
        start = time.perf_counter()
        worker.start()  # the change, as a browser's callback would run it
        wait_for(lambda r=received: tab.received_bytes > r, timeout=5, interval=POLL_S)
        at_client.append((time.perf_counter() - start) * 1e3)
        worker.join()
        complete.append((time.perf_counter() - start) * 1e3)
        redraw.append(controller.last_redraw_seconds * 1e3)
    print(_stats("redraw", redraw))
    print(_stats("1st bytes", at_client) + "   (first message of the change at the tab)")
    print(_stats("complete", complete))
    share = sum(v < TARGET_MS for v in redraw) / len(redraw)
    print(f"  redraw under {TARGET_MS:.0f} ms: {share:.0%} of {len(redraw)} changes")


WARM_UP_S = 3.0
"""Seconds between the server's start and the first tab of the warm case (a person
opens the printed URL after a few seconds; the URDF meshes load meanwhile)."""


def new_tabs(count: int, *, cached: bool) -> None:
    """Server-side seconds from a tab's connection to its session drawn, per tab."""
    from dhscope.app.viewer import app as app_module
    from dhscope.app.viewer import demo_cache

    seconds: list[float] = []
    original = app_module.ClientSession.__init__

    def timed(self, *args, **kwargs) -> None:
        start = time.perf_counter()
        original(self, *args, **kwargs)
        seconds.append(time.perf_counter() - start)

    demo_cache.clear()
    app_module.ClientSession.__init__ = timed  # type: ignore[method-assign]
    real_compute, real_model = demo_cache.shared_compute, demo_cache.urdf_model
    if not cached:  # every tab computes and loads for itself, as before the cache
        demo_cache.shared_compute = lambda compute, *a: compute(*a)  # type: ignore[assignment]
        demo_cache.urdf_model = demo_cache.load_urdf  # type: ignore[assignment]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            app = ViewerApp(ServeConfig(port=0, sessions_dir=Path(tmp)))
            app.start()
            time.sleep(WARM_UP_S)
            try:
                for _ in range(count):
                    tab = HeadlessClient(app.server)
                    wait_for(
                        lambda t=tab: (
                            (s := app.session(t.client_id)) is not None
                            and s.controller.computed is not None
                            and s.controller.computed.diagnoses is not None
                        ),
                        timeout=60,
                    )
                    tab.close()
            finally:
                app.stop()
    finally:
        app_module.ClientSession.__init__ = original  # type: ignore[method-assign]
        demo_cache.shared_compute, demo_cache.urdf_model = real_compute, real_model
    ms = [v * 1e3 for v in seconds]
    what = "shared cache" if cached else "no cache (each tab alone)"
    print(f"New tabs of the demo, {what}, {WARM_UP_S:.0f} s after start:")
    print(f"  first tab  {ms[0]:7.0f} ms")
    rest = ms[1:]
    print(
        f"  next {len(rest)} tabs: median {statistics.median(rest):7.0f} ms, "
        f"max {max(rest):7.0f} ms   (target: under 1000 ms)"
    )


PLAN_ROBOTS: tuple[str, ...] = ("ur3", "irb140", "panda")
"""Robots whose Plan-tab curves are timed (6, 6 and 7 joints)."""


def plan_panel(changes: int) -> None:
    """The Plan tab: seconds per plan (both curves, default axes), and what the tab's
    redraws cost while the worker computes one (they must not wait for it)."""
    from dhscope.app.viewer.plan_plot import (
        DEFAULT_SAMPLES_RANGE,
        DEFAULT_SWEEP_PERCENT,
        PlanAxes,
        plan_curves,
        plan_target,
    )
    from dhscope.app.viewer.sources import load_source
    from dhscope.app.viewer.state import Inputs
    from dhscope.identify.geometry.conventions import resolve_conventions

    print("Plan tab, both curves at the default axes (samples 50..100k, sweeps 50..200 %):")
    for robot in PLAN_ROBOTS:
        target = plan_target(load_source(Inputs(robot=robot)), resolve_conventions())
        for samples in (200, 2000):
            axes = PlanAxes(samples, DEFAULT_SWEEP_PERCENT, DEFAULT_SAMPLES_RANGE)
            start = time.perf_counter()
            curves = plan_curves(target, axes)
            seconds = time.perf_counter() - start
            points = len(curves.sweep_percent) + len(curves.samples)
            print(f"  {robot:<7} {samples:>5} samples/joint: {seconds:5.2f} s ({points} points)")
    with tempfile.TemporaryDirectory() as tmp:
        app = ViewerApp(ServeConfig(port=0, sessions_dir=Path(tmp)))
        app.start()
        tab = HeadlessClient(app.server)
        try:
            assert wait_for(
                lambda: (s := app.session(tab.client_id)) and s.controller.computed, timeout=60
            )
            session = app.session(tab.client_id)
            assert session is not None
            panel, controller = session.panels.plan, session.controller
            start = time.perf_counter()
            panel.predict.value = True  # the click, as a browser's callback runs it
            clicked = (time.perf_counter() - start) * 1e3
            busy: list[float] = []
            widget = session.panels.conventions.inputs["sign_rule"]
            k = 0
            while panel.worker.busy or panel.samples_chart is None:
                widget.value = ("paper", "continuity")[k % 2]  # redraws while it computes
                busy.append(controller.last_redraw_seconds * 1e3)
                k += 1
                if k >= changes:
                    break
            wait_for(lambda: panel.samples_chart is not None, timeout=120)
            drawn = time.perf_counter() - start
            print(f"  demo tab: Predict returns in {clicked:.1f} ms, charts drawn at {drawn:.2f} s")
            if busy:
                print(_stats("redraw", busy) + f"   ({len(busy)} convention changes meanwhile)")
            idle = []
            for k in range(len(busy)):
                widget.value = ("paper", "continuity")[k % 2]
                idle.append(controller.last_redraw_seconds * 1e3)
            if idle:
                print(_stats("redraw", idle) + "   (the same changes, the worker idle)")
            start = time.perf_counter()
            panel.noise.value = 0.1  # cached curves, rescaled
            wait_for(lambda: panel.request.noise_mm == 0.1 and "0.1 mm" in panel.advice.content)
            rescaled = (time.perf_counter() - start) * 1e3
            print(f"  noise changed, the cached curves rescaled and redrawn: {rescaled:.1f} ms")
        finally:
            tab.close()
            app.stop()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--changes", type=int, default=40, help="changes per case")
    parser.add_argument("--tabs", type=int, default=8, help="new tabs opened (demo)")
    parser.add_argument("--cold-tabs", action="store_true", help="also without the cache")
    parser.add_argument("--plan-only", action="store_true", help="only the Plan tab's figures")
    args = parser.parse_args()
    plan_panel(args.changes)
    if args.plan_only:
        return 0
    new_tabs(args.tabs, cached=True)
    if args.cold_tabs:
        new_tabs(args.tabs, cached=False)
    if not UR3.is_dir():
        print(f"needs {UR3} (the paper's recordings, in ../shared/ beside the repo)")
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        app = ViewerApp(ServeConfig(source=str(UR3), port=0, sessions_dir=Path(tmp)))
        app.start()
        tab = HeadlessClient(app.server)
        try:
            assert wait_for(lambda: (s := app.session(tab.client_id)) and s.controller.computed)
            session = app.session(tab.client_id)
            assert session is not None
            for robot in (None, "ur3"):
                if robot:
                    session.panels.source.robot.value = robot
                what = "with the bundled ur3 (nominal)" if robot else "recording alone"
                n = session.controller.computed.loaded.n
                print(f"UR3 recording ({n} joints), {what}:")
                for cold in (True, False):
                    print(
                        f" {'cold' if cold else 'warm'} (conventions {'new' if cold else 'seen'}):"
                    )
                    _measure(session, tab, args.changes, cold)
        finally:
            tab.close()
            app.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())

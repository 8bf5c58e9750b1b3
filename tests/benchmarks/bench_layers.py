"""Benchmark: from a convention change to the redraw being sent, on the paper's UR3.

Project target: < 50 ms from a convention change to the redraw being sent. The
fits are cached across convention changes (they depend on ``fit_key()`` only),
so a change costs ``identify_axes`` + ``SceneLayers.update`` (+ the diagnostics
text). Figures printed, nothing asserted:

* Python side: each piece, median and 95th percentile over alternating changes
  of ``parallel_origin`` (paper <-> previous-origin), inside ``server.atomic()``;
* end to end: the same, until a raw websocket client (the viser wire protocol,
  no browser) has received the window carrying the redraw. This includes
  viser's own send cadence (it coalesces messages into windows at up to 60 Hz).

Run: ``python tests/benchmarks/bench_layers.py``.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import viser
import zstandard
from websockets.sync.client import connect

from dhscope.app.viewer.layers import SceneLayers
from dhscope.app.viewer.step_scene import FrameStepper
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.geometry.parallel_diagnostics import diagnose, diagnosis_markdown
from dhscope.identify.io.recording import JointRecording, Recording
from dhscope.identify.pipeline import fit_axes, identify_axes

UR3 = Path(__file__).resolve().parents[3] / "shared" / "data" / "faria2019" / "UR3"
"""The paper's UR3 recording (``t,x,y,z`` CSV files, metres)."""

HOME = np.radians([0.0, 0.0, -90.0, 0.0, 90.0, 0.0])
"""UR3 joint values during the recording (the data set's README)."""

REPEATS = 40
"""Convention changes timed (alternating), for median and 95th percentile."""

TARGET_MS = 50.0
"""The project's budget from a convention change to the redraw being sent."""

RECV_TIMEOUT = 5.0
"""Seconds to wait for the websocket client to see a redraw before giving up."""


def load_recording() -> tuple[Recording, str]:
    """The UR3 recording, through the project's reader when it is there."""
    try:
        from dhscope.identify.io.readers import read_recording

        return read_recording([UR3]), "identify.readers.read_recording"
    except ImportError:
        joints = tuple(
            JointRecording(np.loadtxt(UR3 / f"j{j}.csv", delimiter=",")[:, 1:], f"j{j}.csv")
            for j in range(1, 7)
        )
        return Recording(joints), "numpy.loadtxt (identify.readers missing)"


def stats(samples: list[float]) -> str:
    """Median and 95th percentile in ms."""
    ms = sorted(s * 1e3 for s in samples)
    p95 = ms[min(len(ms) - 1, round(0.95 * (len(ms) - 1)))]
    return f"median {statistics.median(ms):7.2f} ms   p95 {p95:7.2f} ms"


def timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


class WireClient:
    """A minimal viser websocket client: receives windows and looks for a token."""

    def __init__(self, port: int) -> None:
        self._ws = connect(
            f"ws://127.0.0.1:{port}",
            subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
            max_size=None,
        )
        self._zstd = zstandard.ZstdDecompressor()

    def wait_for(self, token: bytes) -> None:
        """Receive windows until one carries ``token`` (a label text)."""
        deadline = time.perf_counter() + RECV_TIMEOUT
        while time.perf_counter() < deadline:
            data = self._ws.recv(timeout=RECV_TIMEOUT)
            assert isinstance(data, bytes)
            inner_len = int.from_bytes(data[0:8], "little")
            comp_len = int.from_bytes(data[8:16], "little")
            inner = self._zstd.decompress(data[16 : 16 + comp_len], max_output_size=inner_len)
            if token in inner:
                return
        raise TimeoutError(f"no window carried {token!r}")

    def close(self) -> None:
        self._ws.close()


def main() -> None:
    recording, how = load_recording()
    print(f"UR3: {sum(len(j.points) for j in recording.joints)} points, read with {how}")
    conv = {
        rule: resolve_conventions("paper", parallel_origin=rule)
        for rule in ("paper", "previous-origin")
    }
    fits = fit_axes(recording, "RRRRRR", conv["paper"])
    axes = [f.axis for f in fits]

    def identify(rule: str):
        return identify_axes(axes, conv[rule], home=HOME, fits=fits)

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    client: WireClient | None = None
    try:
        layers = SceneLayers(server.scene, "/dh")
        stepper = FrameStepper(server.scene, "/stepper")
        sentinel = server.scene.add_label("/bench_sentinel", "start")
        ident = identify("paper")
        with server.atomic():
            cold = timed(lambda: layers.update(ident))
        print(f"first draw (creates every node):      {cold * 1e3:7.2f} ms")

        t_ident, t_update, t_diag, t_total = [], [], [], []
        rules = ["previous-origin", "paper"]
        for k in range(REPEATS):
            t0 = time.perf_counter()
            ident = identify(rules[k % 2])
            t1 = time.perf_counter()
            with server.atomic():
                layers.update(ident)
            t2 = time.perf_counter()
            diagnosis_markdown(diagnose(ident))
            t3 = time.perf_counter()
            t_ident.append(t1 - t0)
            t_update.append(t2 - t1)
            t_diag.append(t3 - t2)
            t_total.append(t3 - t0)
        print(f"identify_axes (fits cached):          {stats(t_ident)}")
        print(f"SceneLayers.update after the change:  {stats(t_update)}")
        print(f"diagnose + diagnosis_markdown:        {stats(t_diag)}")
        print(f"convention change, Python side total: {stats(t_total)}   (target {TARGET_MS} ms)")

        t_q = []
        for k in range(REPEATS):
            q = HOME.copy()
            q[1] += 0.01 * (k + 1)
            t_q.append(timed(lambda q=q: layers.update(ident, q)))
        print(f"joint slider (chains only redrawn):   {stats(t_q)}")

        t_step, t_tick = [], []
        for k in range(REPEATS):
            step = 1 + k % 6
            t_step.append(timed(lambda step=step: stepper.show(ident, step, 0.0)))
            t_tick.append(timed(lambda step=step: stepper.show(ident, step, 1.5)))
        print(f"stepper, new step:                    {stats(t_step)}")
        print(f"stepper, play tick (phase change):    {stats(t_tick)}")

        client = WireClient(server.get_port())
        client.wait_for(b"start")  # the backlog
        t_wire = []
        for k in range(REPEATS):
            token = f"redraw-{k}"
            t0 = time.perf_counter()
            ident = identify(rules[k % 2])
            with server.atomic():
                layers.update(ident)
                sentinel.text = token
            client.wait_for(token.encode())
            t_wire.append(time.perf_counter() - t0)
        print(f"convention change -> window received: {stats(t_wire)}   (target {TARGET_MS} ms)")
    finally:
        if client is not None:
            client.close()
        server.stop()


if __name__ == "__main__":
    main()

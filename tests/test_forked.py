"""The forked child that runs the held-out validation beside the refinement.

Against independent truth: the same function run in the caller (the values, the
exception), and the command's own output with forking switched off (byte-identical
JSON). The fork path runs in fresh interpreters, as the command line runs it (with
nothing else of the test run in the process).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

from dhscope.identify import forked, pipeline
from dhscope.identify.io.robots import load_robot
from dhscope.identify.simulate.recordings import simulate, write_recording

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks on Linux only")


def _python(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    environment = {k: v for k, v in os.environ.items() if k != forked.NO_FORK_VARIABLE}
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**environment, **env},
        check=False,
    )


def test_a_forked_call_returns_the_callers_value_and_raises_its_exception() -> None:
    out = _python(
        """
        import os
        import numpy as np
        from dhscope.identify import forked

        parent = os.getpid()

        def work(n, *, scale):
            assert os.getpid() != parent, "ran in the parent"
            return np.arange(n) * scale, os.getpid()

        def fails():
            raise ValueError("no circle: 2 points")

        def dies():
            if os.getpid() != parent:
                os._exit(3)  # a child killed before its answer
            return "computed by the parent"

        assert forked.may_fork()
        p = forked.start(work, 5, scale=2.0)
        assert p.forked
        values, child = p.result()
        assert child != parent and values.tolist() == [0, 2, 4, 6, 8]
        try:
            forked.start(fails).result()
        except ValueError as exc:
            assert str(exc) == "no circle: 2 points"
        else:
            raise AssertionError("no exception")
        assert forked.start(dies).result() == "computed by the parent"
        c = forked.start(work, 3, scale=1.0)
        c.cancel()  # killed and reaped: no zombie left
        try:
            os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            print("ok")
        """
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_no_fork_where_a_thread_runs_or_the_variable_says_so(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    release = threading.Event()
    worker = threading.Thread(target=release.wait)
    worker.start()
    try:
        pending = forked.start(os.getpid)
        assert not pending.forked  # a second thread: no fork
        assert pending.result() == os.getpid()  # run in the caller
    finally:
        release.set()
        worker.join()
    monkeypatch.setenv(forked.NO_FORK_VARIABLE, "1")
    assert not forked.may_fork()
    out = _python(
        "from dhscope.identify import forked; print(forked.may_fork())",
        DHSCOPE_NO_FORK="1",
    )
    assert out.stdout.strip() == "False", out.stderr


def test_identify_forks_the_validation_and_prints_what_one_process_prints(
    tmp_path: Path,
) -> None:
    write_recording(simulate(load_robot("ur3"), samples=1500, noise=5e-5, seed=3), tmp_path)
    code = f"""
        import sys
        from dhscope.identify import forked
        taken = []
        start = forked.start
        def recording_start(*a, **k):
            p = start(*a, **k)
            taken.append(p.forked)
            return p
        forked.start = recording_start
        from dhscope.app.cli import main
        sys.argv = ["dhscope", "identify", {str(tmp_path)!r}, "--format", "json"]
        code = main()
        print("forked:", taken, file=sys.stderr)
        sys.exit(code)
        """
    forking = _python(code)
    single = _python(code, DHSCOPE_NO_FORK="1")
    assert forking.returncode == 0 and single.returncode == 0, forking.stderr + single.stderr
    parts = pipeline.VALIDATION_PARTS
    assert f"forked: {[True] * parts}" in forking.stderr
    assert f"forked: {[False] * parts}" in single.stderr
    assert forking.stdout == single.stdout
    notes = json.loads(forking.stdout)["notes"]
    assert any(n.startswith("held-out validation") for n in notes)

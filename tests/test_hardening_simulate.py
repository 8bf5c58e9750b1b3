"""Simulation limits: a default tracked point off every axis, a server-side sample cap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.io.robots import RobotJoint
from dhscope.identify.pipeline import identify
from dhscope.identify.simulate.recordings import (
    INTERACTIVE_MAX_SAMPLES,
    TRACK_CLEARANCE,
    simulate,
)


def _joints(types: str, home: np.ndarray) -> tuple[RobotJoint, ...]:
    return tuple(
        RobotJoint(f"j{k}", t, -math.pi, math.pi, float(h), float(h) - 1.0, float(h) + 1.0)
        for k, (t, h) in enumerate(zip(types, home, strict=True), start=1)
    )


# Frame n = frame n-1 (row 3), whose origin is 0.1 m behind axis 2 along x (row 2):
# the usual default, 0.1 m along frame n's x, is exactly on axis 2 (Talos-like).
ON_AXIS_2 = DHTable.from_array(
    [[0.0, math.pi / 2, 0.3, 0.0], [-0.1, math.pi / 2, 0.0, 0.0], [0.0, -math.pi / 2, 0.0, 0.0]],
    "RRR",
)
# Flange 0.1 m off the last axis along -x: the usual default is on the last axis.
ON_LAST_AXIS = DHTable.from_array(
    [[0.0, math.pi / 2, 0.3, 0.0], [0.25, 0.0, 0.0, 0.0], [-0.1, 0.0, 0.0, 0.0]], "RRR"
)


@pytest.mark.parametrize("table", [ON_AXIS_2, ON_LAST_AXIS], ids=["axis-2", "last-axis"])
def test_default_tracked_point_is_off_every_axis(table):
    home = np.array([0.3, 0.4, 0.0])
    rec = simulate((table, _joints("RRR", home)))
    # Independent: the point in world at home from the truth's frame n, against each axis.
    frames = frame_poses(table, home)
    world = (frames[-1] @ np.append(rec.tracked_point, 1.0))[:3]
    for i in range(3):
        v = world - frames[i, :3, 3]
        z = frames[i, :3, 2]
        assert np.linalg.norm(v - (v @ z) * z) >= TRACK_CLEARANCE - 1e-12
    ident = identify(rec, "RRR", resolve_conventions(), home=home)
    assert ident.table.n == 3


def test_simulation_samples_are_capped_where_people_wait():
    home = np.array([0.3, 0.4, 0.0])
    with pytest.raises(InputError, match=r"samples must be 3\.\.20,000, not 1,000,000"):
        simulate(
            (ON_LAST_AXIS, _joints("RRR", home)),
            samples=1_000_000,
            max_samples=INTERACTIVE_MAX_SAMPLES,
        )


def test_viewer_passes_the_interactive_cap():
    """A session (or crafted message) asking for a million samples gets one line, fast."""
    from dataclasses import replace

    from dhscope.app.viewer.sources import load_source
    from dhscope.app.viewer.state import Inputs

    inputs = Inputs(robot="ur3")
    crafted = replace(inputs, simulation=replace(inputs.simulation, samples=1_000_000))
    with pytest.raises(InputError, match="20,000"):
        load_source(crafted)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"noise": 1e300}, "at most 100 mm"),
        ({"jitter": 3.0}, "at most 10 deg"),
        ({"seed": -1}, "seed must be a whole number"),
        ({"seed": 2**80}, "seed must be a whole number"),
    ],
)
def test_simulation_settings_have_server_side_bounds(kwargs, message):
    """What the panel's widgets bound, a crafted message or session may not exceed."""
    home = np.array([0.3, 0.4, 0.0])
    with pytest.raises(InputError, match=message):
        simulate((ON_LAST_AXIS, _joints("RRR", home)), samples=10, **kwargs)

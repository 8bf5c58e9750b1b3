"""Simulated recordings with correlated noise whose statistics are known (test helper).

The truth is the simulated robot; the noise along each sweep is a stationary
first-order autoregression per coordinate (``e_k = rho e_(k-1) + sqrt(1 - rho^2) w_k``,
marginal std ``noise``), optionally plus white noise: what a controller's or a
filtered tracker's positions look like, with a correlation the test sets. Or an error
that is a function of where along the arc the arm is (:func:`arc_ripple`), which the
fit partly absorbs.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from dhscope.identify.forms.dh import DHTable
from dhscope.identify.io.recording import Recording
from tests.synthetic import sweep, tracked_point_local


def ar1_noise(rng: np.random.Generator, samples: int, rho: float, noise: float) -> np.ndarray:
    """(samples, 3) stationary AR(1) noise with lag-1 ``rho`` and marginal std ``noise``."""
    w = rng.normal(0.0, noise, (samples, 3))
    out = np.empty_like(w)
    out[0] = w[0]
    innovation = math.sqrt(1.0 - rho * rho)
    for k in range(1, samples):
        out[k] = rho * out[k - 1] + innovation * w[k]
    return out


def correlated_sweep(
    table: DHTable,
    home: np.ndarray,
    *,
    rho: float,
    noise: float,
    white: float = 0.0,
    seed: int = 0,
    samples: int = 200,
) -> tuple[Recording, np.ndarray]:
    """The paper's protocol on ``table`` with AR(1) noise (plus ``white``) on every sweep;
    and the tracked point (frame n)."""
    point = tracked_point_local(table, home)
    exact = sweep(table, home, point, samples=samples)
    rng = np.random.default_rng(seed)
    joints = []
    for jr in exact.joints:
        e = ar1_noise(rng, len(jr.points), rho, noise)
        if white:
            e = e + rng.normal(0.0, white, e.shape)
        joints.append(replace(jr, points=jr.points + e))
    return replace(exact, joints=tuple(joints)), point


def arc_ripple(
    rng: np.random.Generator, samples: int, modes: tuple[int, ...], amplitude: float
) -> np.ndarray:
    """(samples, 3) an error that is a function of where along the arc the arm is: per
    coordinate a sum of sines of ``modes`` half-periods over the sweep, each of std
    ``amplitude`` and a random phase (a load-dependent deflection, a slow gear error)."""
    k = np.arange(samples)[:, None] / samples
    out = np.zeros((samples, 3))
    for m in modes:
        phase = rng.uniform(0.0, 2.0 * math.pi, 3)[None, :]
        out += rng.normal(0.0, amplitude, 3)[None, :] * np.sin(math.pi * m * k + phase)
    return out


def ripple_sweep(
    table: DHTable,
    home: np.ndarray,
    *,
    modes: tuple[int, ...],
    amplitude: float,
    white: float,
    seed: int,
    samples: int = 400,
) -> Recording:
    """The paper's protocol on ``table`` with :func:`arc_ripple` (its generator seeded
    100 + ``seed``) on every sweep, plus white noise of std ``white``."""
    point = tracked_point_local(table, home)
    rng = np.random.default_rng(100 + seed)
    rec = sweep(table, home, point, noise=white, seed=seed, samples=samples)
    joints = tuple(
        replace(jr, points=jr.points + arc_ripple(rng, len(jr.points), modes, amplitude))
        for jr in rec.joints
    )
    return replace(rec, joints=joints)


def standstill_sweep(
    table: DHTable,
    home: np.ndarray,
    *,
    repeats: int,
    noise: float,
    seed: int,
    samples: int = 200,
) -> Recording:
    """The paper's protocol on ``table`` with white noise, each sweep starting and ending
    with ``repeats`` copies of its first and last reading (a stopped controller's)."""
    rec = sweep(
        table, home, tracked_point_local(table, home), noise=noise, seed=seed, samples=samples
    )
    joints = tuple(
        replace(
            jr,
            points=np.concatenate(
                [
                    np.repeat(jr.points[:1], repeats, 0),
                    jr.points,
                    np.repeat(jr.points[-1:], repeats, 0),
                ]
            ),
        )
        for jr in rec.joints
    )
    return replace(rec, joints=joints)

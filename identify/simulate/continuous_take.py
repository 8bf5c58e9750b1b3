"""A simulated continuous take: what an engineer records with a tracker.

The robot stands at home; each joint in turn goes out and back (home -> start ->
end -> home) with smooth (cosine) velocity profiles and short dwells at the turns,
then a pause before the next joint. The tracked point (and the end link's
orientation, as a rigid-body export has it) is sampled at a tracker's rate, with
Gaussian noise on positions and rotations, and optional gross outliers.

This is the truth the take tests check :mod:`identify.segment` and the robust fits
against; the per-joint protocol of the paper stays in :mod:`identify.simulate`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from dhscope.identify.forms.kinematics import end_pose
from dhscope.identify.io.robots import RobotModel

TAKE_RATE = 100.0
"""Samples per second (optical trackers export 100-360 Hz)."""

LEG_SECONDS = 2.0
"""Duration of the start -> end leg (s); the home legs take in proportion."""

DWELL_SECONDS = 0.3
"""Pause at each turn (s)."""

PAUSE_SECONDS = 1.0
"""Still time at home before each joint and at the end (s)."""

DEFAULT_TRACK = np.array([0.1, 0.0, 0.05])
"""Tracked point in frame n when the robot has none (m): off the last axis."""


@dataclass(frozen=True)
class SimulatedTake:
    """A simulated take and its truth."""

    times: np.ndarray
    """(N,) s."""
    points: np.ndarray
    """(N, 3) tracked point (m), with noise and outliers."""
    quaternions: np.ndarray
    """(N, 4) end-link orientation (x, y, z, w), with noise."""
    q: np.ndarray
    """(N, n) joint values (rad, m)."""
    moving_joint: np.ndarray
    """(N,) 1-based joint moving at each sample, 0 when still."""
    spans: tuple[tuple[float, float], ...]
    """Per joint (in joint order, whatever order they moved in), true (t_start, t_end)
    of its motion (s)."""


def _leg(a: float, b: float, seconds: float, rate: float) -> np.ndarray:
    count = max(2, round(seconds * rate))
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, count))
    return a + (b - a) * s


def simulate_take(
    robot: RobotModel,
    *,
    noise: float = 0.0,
    rotation_noise: float = 0.0,
    outlier_fraction: float = 0.0,
    outlier_range: tuple[float, float] = (0.005, 0.05),
    tracked_point: np.ndarray | None = None,
    rate: float = TAKE_RATE,
    out_and_back: bool = True,
    sweeps: Sequence[tuple[float, float]] | None = None,
    order: Sequence[int] | None = None,
    seed: int = 0,
) -> SimulatedTake:
    """Simulate a continuous take of a robot's protocol (its home, start, end).

    Args:
        robot: A bundled robot or robot YAML (nominal DH and protocol).
        noise: Position noise, per coordinate (m).
        rotation_noise: Orientation noise, per axis (rad).
        outlier_fraction: Fraction of samples moved by a gross error.
        outlier_range: Size of those errors (m).
        tracked_point: Point in frame n (m); default the robot's, else
            :data:`DEFAULT_TRACK`.
        rate: Samples per second.
        out_and_back: home -> start -> end -> home (True) or start -> end (False,
            the joint jumps to start during the pause before).
        sweeps: Per joint (start, end) replacing the robot's protocol (rad, m).
        order: The joints (1-based) in the order they are moved; default 1..n.
        seed: Seed of every random draw.
    """
    rng = np.random.default_rng(seed)
    home = np.asarray(robot.home, dtype=float)
    pieces: list[np.ndarray] = []
    moving: list[np.ndarray] = []
    spans: dict[int, tuple[float, float]] = {}
    t_now = 0.0

    def still(q: np.ndarray, seconds: float) -> None:
        nonlocal t_now
        count = round(seconds * rate)
        pieces.append(np.tile(q, (count, 1)))
        moving.append(np.zeros(count, dtype=int))
        t_now += count / rate

    def move(j: int, base: np.ndarray, a: float, b: float, seconds: float) -> np.ndarray:
        nonlocal t_now
        values = _leg(a, b, seconds, rate)
        q = np.tile(base, (len(values), 1))
        q[:, j] = values
        pieces.append(q)
        moving.append(np.full(len(values), j + 1))
        t_now += len(values) / rate
        return q[-1]

    moved = range(len(robot.joints)) if order is None else [k - 1 for k in order]
    for j in moved:
        joint = robot.joints[j]
        start, end = (joint.start, joint.end) if sweeps is None else sweeps[j]
        sweep = abs(end - start)
        if out_and_back:
            still(home, PAUSE_SECONDS)
            t0 = t_now
            q = home
            if abs(start - home[j]) > 0:  # a protocol may start (or end) at home
                q = move(j, home, home[j], start, LEG_SECONDS * abs(start - home[j]) / sweep + 0.3)
                still(q, DWELL_SECONDS)
            q = move(j, home, start, end, LEG_SECONDS)
            if abs(end - home[j]) > 0:
                still(q, DWELL_SECONDS)
                move(j, home, end, home[j], LEG_SECONDS * abs(end - home[j]) / sweep + 0.3)
        else:
            base = home.copy()
            base[j] = start
            still(base, PAUSE_SECONDS)
            t0 = t_now
            move(j, home, start, end, LEG_SECONDS)
        spans[j] = (t0, t_now)
    still(home if out_and_back else pieces[-1][-1], PAUSE_SECONDS)

    q = np.concatenate(pieces)
    times = np.arange(len(q)) / rate
    point = (
        np.asarray(tracked_point, dtype=float)
        if tracked_point is not None
        else (robot.tracked_point if robot.tracked_point is not None else DEFAULT_TRACK)
    )
    poses = end_pose(robot.dh, q)
    points = (poses[:, :3, :3] @ point) + poses[:, :3, 3]
    rotation = Rotation.from_matrix(poses[:, :3, :3])
    if rotation_noise > 0:
        rotation = Rotation.from_rotvec(rng.normal(0.0, rotation_noise, (len(q), 3))) * rotation
    if noise > 0:
        points = points + rng.normal(0.0, noise, points.shape)
    count = round(outlier_fraction * len(q))
    if count:
        picked = rng.choice(len(q), size=count, replace=False)
        direction = rng.normal(size=(count, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        points[picked] += direction * rng.uniform(*outlier_range, size=(count, 1))
    return SimulatedTake(
        times=times,
        points=points,
        quaternions=rotation.as_quat(),
        q=q,
        moving_joint=np.concatenate(moving),
        spans=tuple(spans[j] for j in sorted(spans)),
    )


__all__ = ["SimulatedTake", "simulate_take"]

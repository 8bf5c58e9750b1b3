"""Circle and line fits against known geometry, and their refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dhscope.identify.errors import GeometryError
from dhscope.identify.geometry.fits import fit_circle, fit_line


def arc(centre, normal, radius, start, stop, n=200, noise=0.0, seed=0):
    """Points on a circle, moving right-handed about ``normal`` from start to stop (rad)."""
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    u = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    t = np.linspace(start, stop, n)
    pts = np.asarray(centre) + radius * (np.outer(np.cos(t), u) + np.outer(np.sin(t), v))
    return pts + np.random.default_rng(seed).normal(0, noise, pts.shape) if noise else pts


@pytest.mark.parametrize("method", ["algebraic", "geometric"])
@pytest.mark.parametrize("span_deg", [30, 120, 179, 181, 270, 350, 720])
def test_circle_fit_recovers_centre_normal_radius(method, span_deg):
    centre, normal = np.array([0.3, -0.2, 0.5]), np.array([0.2, -0.4, 0.9])
    pts = arc(centre, normal, 0.25, -0.3, -0.3 + math.radians(span_deg))
    fit = fit_circle(pts, method, "robust")
    assert np.allclose(fit.axis.point, centre, atol=1e-9)
    assert np.allclose(fit.axis.direction, normal / np.linalg.norm(normal), atol=1e-9)
    assert fit.radius == pytest.approx(0.25, abs=1e-9)
    assert fit.span == pytest.approx(math.radians(span_deg), rel=1e-6)
    assert fit.rms_radial < 1e-9 and fit.rms_plane < 1e-9


def test_paper_direction_rule_fails_where_robust_rule_holds():
    """The centroid-based rule of the public code flips on arcs close to a full turn."""
    normal = np.array([0.0, 0, 1])
    for span_deg in (20, 90, 180, 300):
        pts = arc([0, 0, 0], normal, 0.2, 0, math.radians(span_deg))
        assert fit_circle(pts, direction_rule="paper").axis.direction @ normal > 0
        assert fit_circle(pts, direction_rule="robust").axis.direction @ normal > 0
    # Two full turns and a bit: the swept angle still says which way it turned.
    pts = arc([0, 0, 0], normal, 0.2, 0, math.radians(740))
    assert fit_circle(pts, direction_rule="robust").axis.direction @ normal > 0


def test_geometric_fit_beats_algebraic_on_a_short_noisy_arc():
    centre = np.array([0.0, 0, 0])
    errs = {"algebraic": [], "geometric": []}
    for seed in range(20):
        pts = arc(centre, [0, 0, 1], 0.3, 0, math.radians(25), n=400, noise=2e-4, seed=seed)
        for method in errs:
            errs[method].append(np.linalg.norm(fit_circle(pts, method).axis.point - centre))
    assert np.mean(errs["geometric"]) < np.mean(errs["algebraic"])


def test_line_fit_direction_follows_motion():
    d = np.array([0.1, 0.2, -0.9])
    d /= np.linalg.norm(d)
    pts = np.array([0.1, 0.0, 0.4]) + np.outer(np.linspace(0, 0.2, 50), d)
    fit = fit_line(pts)
    assert np.allclose(fit.axis.direction, d, atol=1e-12)
    assert fit.span == pytest.approx(0.2)
    assert fit.rms_radial < 1e-12


def test_refusals_name_the_source():
    line = np.outer(np.linspace(0, 1, 30), [1.0, 2.0, 3.0])
    with pytest.raises(GeometryError, match=r"^j2\.csv: points lie on a line"):
        fit_circle(line, source="j2.csv")
    same = np.tile([0.1, 0.2, 0.3], (10, 1))
    with pytest.raises(GeometryError, match="same point"):
        fit_circle(same, source="j1.csv")
    with pytest.raises(GeometryError, match="same point"):
        fit_line(same, source="j3.csv")


def test_arc_too_short_for_its_noise_is_refused_not_guessed():
    """A 2 deg arc of 100 mm radius under 0.05 mm noise: the plane is noise."""
    pts = arc([0, 0, 0], [0, 0, 1], 0.1, 0, math.radians(2), n=400, noise=5e-5, seed=1)
    with pytest.raises(GeometryError, match=r"^j4\.csv: arc too short for its noise"):
        fit_circle(pts, source="j4.csv")
    # Swept further, the same noise is fine and the axis comes back.
    pts = arc([0, 0, 0], [0, 0, 1], 0.1, 0, math.radians(90), n=400, noise=5e-5, seed=1)
    fit = fit_circle(pts)
    assert fit.axis.direction @ [0, 0, 1] > math.cos(math.radians(0.2))


@pytest.mark.parametrize(
    ("back_to", "samples"), [(0.0, 3_000), (0.9, 3_000), (0.1, 200_000), (1.3, 200_000)]
)
def test_fit_keeps_the_sweep_test_the_sign_check_would_measure(back_to, samples):
    """The fit keeps whether its sweep was ambiguous (out 1 rad and back to ``back_to``),
    so that the sign's check does not unwrap the sweep again: it must be what the
    check measures from the fitted axis (strided as it strides, the last sample kept)."""
    from dataclasses import replace

    from dhscope.identify.geometry.axis_signs import sign_is_unsettled

    centre, normal = np.array([0.1, 0.2, 0.3]), np.array([0.3, 0.1, 0.9])
    out = arc(centre, normal, 0.2, 0.0, 1.0, n=samples // 2, noise=5e-5, seed=1)
    back = arc(centre, normal, 0.2, 1.0, back_to, n=samples // 2, noise=5e-5, seed=2)
    fit = fit_circle(np.vstack([out, back]), "algebraic", "robust")
    measured = sign_is_unsettled(replace(fit, sweep_ambiguous=None))
    assert fit.sweep_ambiguous is measured
    assert sign_is_unsettled(fit) is measured
    # Out 1 rad and back by 0.9 or more is a guess; back by 0.1 is not (nor is a sweep on).
    assert measured is (abs(1.0 - back_to) >= 0.8)


def test_one_way_sweep_is_the_zigzag_filters_answer():
    """The array shortcut for a motion that never turns back gives exactly what the
    zigzag filter gives, on noisy one-way sweeps, out-and-back takes, standstills with
    noise and short series; and it hands every motion that turns back to the filter."""
    from dhscope.identify.geometry.fits import _one_way_sweep, _zigzag_sweep

    rng = np.random.default_rng(7)
    shortcut = 0
    for case in range(600):
        n = int(rng.integers(2, 400))
        kind = case % 4
        t = np.linspace(0.0, 1.0, n)
        if kind == 0:  # one way, up or down, with noise
            v = rng.choice([-1.0, 1.0]) * t + rng.normal(0, 10 ** rng.uniform(-4, -1), n)
        elif kind == 1:  # out and back, by a random share
            v = np.where(t < 0.5, t, 1.0 - rng.uniform(0, 1.2) * (t - 0.5))
        elif kind == 2:  # a standstill: noise alone
            v = rng.normal(0, 1e-3, n)
        else:  # a random walk
            v = np.cumsum(rng.normal(0, 1, n))
        h = float(rng.choice([0.0, 1e-3, 0.05, 0.3]))
        h = max(h, 0.05 * float(v.max() - v.min()))
        fast = _one_way_sweep(v, h)
        slow = _zigzag_sweep(v.tolist(), h)
        if fast is None:
            assert slow.count >= 2  # handed on only when the motion turns back
        else:
            shortcut += 1
            assert fast == slow
    assert shortcut > 200  # the shortcut is taken (the one-way and standstill cases)

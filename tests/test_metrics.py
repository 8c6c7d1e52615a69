"""metrics.path_summary (what every PlanResult reports) against a plain
per-vertex loop with math.hypot, on random polylines of every scale."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hevc_otpa import metrics


def _reference(p):
    segs = [math.hypot(*(b - a)) for a, b in zip(p[:-1], p[1:], strict=True)]
    length = sum(segs)
    q = [p[0]] + [b for b, s in zip(p[1:], segs, strict=True) if s > 0]
    seg = [math.hypot(*(b - a)) for a, b in zip(q[:-1], q[1:], strict=True)]
    theta = []
    for k in range(1, len(q) - 1):
        u, v = q[k] - q[k - 1], q[k + 1] - q[k]
        u, v = u / np.abs(u).max(), v / np.abs(v).max()
        cross = np.cross(u, v) if len(u) == 3 else np.array([u[0] * v[1] - u[1] * v[0]])
        theta.append(math.atan2(math.hypot(*cross), float(u @ v)))  # well conditioned
    if len(q) < 2:
        return length, 0.0, 0.0
    w = [0.0] * len(q)
    for k, s in enumerate(seg):
        w[k] += s / 2
        w[k + 1] += s / 2
    th = [0.0, *theta, 0.0]
    try:
        kap = [t / x for t, x in zip(th, w, strict=True)]
        total = sum(w)
        mean = sum(a * b for a, b in zip(kap, w, strict=True)) / total
    except (OverflowError, ZeroDivisionError):
        return length, sum(theta), math.nan
    try:
        var = sum(x * (a - mean) ** 2 for a, x in zip(kap, w, strict=True)) / total
    except (OverflowError, ZeroDivisionError):  # curvature ~1/scale leaves float64
        var = math.nan
    return length, sum(theta), var


@pytest.mark.filterwarnings("ignore:overflow encountered")
@pytest.mark.parametrize("scale", [1e-300, 1e-9, 1.0, 123.4, 1e12, 1e300])
@pytest.mark.parametrize("dim", [2, 3])
def test_summary_matches_reference(scale, dim):
    rng = np.random.default_rng(int(dim * 7 + math.log10(scale) + 400))
    for k in range(40):
        n = int(rng.integers(1, 9))
        p = rng.integers(-5, 6, size=(n, dim)).astype(float) * scale
        if n > 3 and k % 3 == 0:
            p[2] = p[1]  # a repeated waypoint
        got = metrics.path_summary(p)
        want = _reference(p)
        assert got[0] == pytest.approx(want[0], rel=1e-12)
        # arccos near 0 and π: ~1e-8 rad per vertex
        assert got[1] == pytest.approx(want[1], abs=1e-7 * n)
        if 1e-9 <= scale <= 1e12:  # curvature ~ 1/scale: its variance ~ 1/scale²
            assert got[2] == pytest.approx(want[2], rel=1e-6, abs=1e-12 / scale**2), (p, got)
        # and the three functions the summary stands for
        assert got[0] == pytest.approx(metrics.path_length(p), rel=1e-12)
        assert got[1] == pytest.approx(metrics.turn_total(p), rel=1e-12, abs=1e-15)
        assert got[2] == pytest.approx(metrics.curvature_var(p), rel=1e-9, abs=1e-300)

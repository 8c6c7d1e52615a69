"""Path and trajectory metrics (paper §13), defined once and reused everywhere.

Polyline curvature is concentrated at the vertices: vertex i turns by θ_i
(radians) and owns the length w_i = (ℓ_{i-1} + ℓ_i)/2 around it (the end
vertices own half of their one segment and have θ = 0), so the weights sum
to the path length L. Its discrete curvature is κ_i = θ_i / w_i (rad/m).

* ``turn_total``      Σ θ_i (rad)
* ``mean_curvature``  Σ w_i κ_i / L = Σ θ_i / L (rad/m), the paper's "average curvature"
* ``curvature_var``   Σ w_i (κ_i − κ̄)² / L ((rad/m)²), the paper's Var(κ) with
  arc length in place of time; for a densely sampled smooth curve both converge
  to the continuous definitions.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "curvature_profile",
    "curvature_var",
    "mean_curvature",
    "path_length",
    "resample",
    "turn_angles",
    "turn_total",
]


def _clean(path) -> np.ndarray:
    p = np.asarray(path, dtype=np.float64)
    if len(p) < 2:
        return p
    keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 0]
    return p[keep]


def path_length(path) -> float:
    """Euclidean length of a (K, d) polyline."""
    p = np.asarray(path, dtype=np.float64)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def turn_angles(path) -> np.ndarray:
    """(K-2,) turn angle at each interior vertex, radians in [0, π]."""
    p = _clean(path)
    if len(p) < 3:
        return np.zeros(0)
    a = np.diff(p, axis=0)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    cos = np.clip(np.einsum("ij,ij->i", a[:-1], a[1:]), -1.0, 1.0)
    return np.arccos(cos)


def turn_total(path) -> float:
    """Sum of turn angles, radians."""
    return float(turn_angles(path).sum())


def curvature_profile(path) -> tuple[np.ndarray, np.ndarray]:
    """(κ_i, w_i) for every vertex (module docstring), each (K,)."""
    p = _clean(path)
    if len(p) < 2:
        return np.zeros(len(p)), np.zeros(len(p))
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    w = np.zeros(len(p))
    w[:-1] += seg / 2
    w[1:] += seg / 2
    theta = np.r_[0.0, turn_angles(p), 0.0]
    return theta / w, w


def mean_curvature(path) -> float:
    """Length-weighted mean curvature, rad/m."""
    k, w = curvature_profile(path)
    total = w.sum()
    return float((k * w).sum() / total) if total > 0 else 0.0


def curvature_var(path) -> float:
    """Length-weighted variance of the curvature along the path, (rad/m)²."""
    k, w = curvature_profile(path)
    total = w.sum()
    if total <= 0:
        return 0.0
    mean = (k * w).sum() / total
    return float((w * (k - mean) ** 2).sum() / total)


def resample(path, step: float | None = None, *, segments: int | None = None) -> np.ndarray:
    """The polyline resampled uniformly by arc length, ends kept → (M, d): at
    spacing at most ``step``, or into exactly ``segments`` equal pieces.

    Use it before comparing curvature statistics of paths that were sampled
    differently: the discrete curvature of a corner grows as 1/spacing.
    """
    p = _clean(path)
    if len(p) < 2:
        return p.copy()
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
    n = int(segments) if segments is not None else max(1, int(np.ceil(cum[-1] / float(step))))
    s = np.linspace(0.0, cum[-1], n + 1)
    return np.stack([np.interp(s, cum, p[:, j]) for j in range(p.shape[1])], axis=1)

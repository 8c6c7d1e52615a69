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

Execution metrics (a robot following a path; positions and velocities
recorded every ``dt`` seconds, the velocity constant over each step):

* ``cross_track``        distance of each recorded position to the planned
  polyline (m); ``tracking_error`` is its RMS over time, ``precision_error``
  its maximum
* ``max_acceleration``   max_k ‖v_k − v_{k−1}‖ / dt (m/s²)
* ``mechanical_energy``  Σ_k |½ m ‖v_k‖² − ½ m ‖v_{k−1}‖²| (J; positive and
  negative work both cost — no regeneration)

:data:`METRICS` lists every metric the paper's tables use (the columns of
``hevc_otpa.reproduction``'s results) with its unit, formula and source.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "METRICS",
    "Metric",
    "cross_track",
    "curvature_profile",
    "curvature_var",
    "max_acceleration",
    "mean_curvature",
    "mechanical_energy",
    "path_length",
    "path_summary",
    "precision_error",
    "resample",
    "tracking_error",
    "turn_angles",
    "turn_total",
]


def _norms(d: np.ndarray) -> np.ndarray:
    """Row norms of (N, d), scaled so that huge or tiny coordinates (resolution
    1e300 or 1e-300) neither overflow nor underflow the squares."""
    scale = np.max(np.abs(d), axis=1) if d.size else np.zeros(len(d))
    safe = np.where(scale > 0, scale, 1.0)
    return np.linalg.norm(d / safe[:, None], axis=1) * scale


def _clean(path) -> np.ndarray:
    p = np.asarray(path, dtype=np.float64)
    if len(p) < 2:
        return p
    keep = np.r_[True, _norms(np.diff(p, axis=0)) > 0]
    return p[keep]


def path_length(path) -> float:
    """Euclidean length of a (K, d) polyline."""
    p = np.asarray(path, dtype=np.float64)
    return float(_norms(np.diff(p, axis=0)).sum()) if len(p) > 1 else 0.0


def turn_angles(path) -> np.ndarray:
    """(K-2,) turn angle at each interior vertex, radians in [0, π]."""
    p = _clean(path)
    if len(p) < 3:
        return np.zeros(0)
    a = np.diff(p, axis=0)
    a /= np.max(np.abs(a), axis=1, keepdims=True)  # scaled: no overflow, no underflow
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
    seg = _norms(np.diff(p, axis=0))
    w = np.zeros(len(p))
    w[:-1] += seg / 2
    w[1:] += seg / 2
    theta = np.r_[0.0, turn_angles(p), 0.0]
    return theta / w, w


def path_summary(path) -> tuple[float, float, float]:
    """``(path_length, turn_total, curvature_var)`` of a (K, d) polyline in
    one pass (what every :class:`~hevc_otpa.PlanResult` reports): the same
    values as the three functions, with plain norms where no square can
    overflow or underflow and the scaled ones otherwise."""
    p = np.asarray(path, dtype=np.float64)
    if len(p) < 2:
        return 0.0, 0.0, 0.0
    d = np.diff(p, axis=0)
    big = np.abs(d).max(axis=1)
    nz = big[big > 0]
    if nz.size and nz.min() > 1e-150 and nz.max() < 1e150:
        seg = np.sqrt(np.einsum("ij,ij->i", d, d))
    else:
        seg = _norms(d)
    length = float(seg.sum())
    keep = seg > 0
    if not keep.all():
        d, seg, big = d[keep], seg[keep], big[keep]
    if len(seg) < 1:
        return length, 0.0, 0.0
    if len(seg) >= 2:
        # unit directions as turn_angles computes them (max-scaled first)
        a = d / big[:, None]
        a /= np.linalg.norm(a, axis=1, keepdims=True)
        theta = np.arccos(np.clip(np.einsum("ij,ij->i", a[:-1], a[1:]), -1.0, 1.0))
    else:
        theta = np.zeros(0)
    w = np.zeros(len(seg) + 1)
    w[:-1] += seg / 2
    w[1:] += seg / 2
    th = np.r_[0.0, theta, 0.0]
    k = th / w
    total = w.sum()
    if total > 0:
        mean = (k * w).sum() / total
        var = float((w * (k - mean) ** 2).sum() / total)
    else:
        var = 0.0
    return length, float(theta.sum()), var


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
    cum = np.r_[0.0, np.cumsum(_norms(np.diff(p, axis=0)))]
    n = int(segments) if segments is not None else max(1, int(np.ceil(cum[-1] / float(step))))
    s = np.linspace(0.0, cum[-1], n + 1)
    return np.stack([np.interp(s, cum, p[:, j]) for j in range(p.shape[1])], axis=1)


def cross_track(points, path) -> np.ndarray:
    """Distance (m) of each of the (N, d) ``points`` to the (K, d) polyline
    ``path`` → (N,)."""
    x = np.atleast_2d(np.asarray(points, dtype=np.float64))
    p = _clean(path)
    if len(p) == 1:
        return np.linalg.norm(x - p[0], axis=1)
    a, v = p[:-1], np.diff(p, axis=0)  # (S, d)
    vv = np.einsum("ij,ij->i", v, v)
    out = np.full(len(x), np.inf)
    for lo in range(0, len(x), 512):  # bounded (chunk × S) temporaries
        rel = x[lo : lo + 512, None, :] - a[None]  # (n, S, d)
        t = np.clip(np.einsum("nsd,sd->ns", rel, v) / vv, 0.0, 1.0)
        d = np.linalg.norm(rel - t[..., None] * v[None], axis=-1)
        out[lo : lo + 512] = d.min(axis=1)
    return out


def tracking_error(points, path) -> float:
    """RMS over the (uniformly timed) samples of :func:`cross_track`, metres."""
    d = cross_track(points, path)
    return float(np.sqrt(np.mean(d * d)))


def precision_error(points, path) -> float:
    """Maximum of :func:`cross_track`, metres."""
    return float(cross_track(points, path).max())


def max_acceleration(velocity, dt: float) -> float:
    """max_k ‖v_k − v_{k−1}‖ / dt for (N, d) velocities (m/s) → m/s²."""
    v = np.asarray(velocity, dtype=np.float64)
    if len(v) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(v, axis=0), axis=1).max() / float(dt))


def mechanical_energy(velocity, mass: float = 1.0) -> float:
    """Σ_k |ΔE_kin| over (N, d) step velocities (m/s), joules for ``mass`` kg."""
    v = np.asarray(velocity, dtype=np.float64)
    ke = 0.5 * float(mass) * np.einsum("ij,ij->i", v, v)
    return float(np.abs(np.diff(ke)).sum())


@dataclass(frozen=True)
class Metric:
    """One column of the evaluation: ``name`` (the column), ``unit``,
    ``formula``, ``source`` (the paper's section/table, or "our choice" with
    the reason), ``better`` ("lower" / "higher")."""

    name: str
    unit: str
    formula: str
    source: str
    better: str = "lower"


METRICS: dict[str, Metric] = {
    m.name: m
    for m in (
        Metric(
            "length_m", "m", "L = Σ ‖x_{i+1} − x_i‖ over the returned waypoints", "§13 path length"
        ),
        Metric(
            "nodes_expanded",
            "nodes",
            "N_exp: nodes taken off the open list (RRT*: vertices in OMPL's tree)",
            "§13 N_exp; for RRT* our choice (it expands no open list)",
        ),
        Metric(
            "runtime_ms",
            "ms",
            "T_plan: the planner's own search time, per-grid preprocessing (EDT, lattice) "
            "excluded for every planner",
            "§13 T_plan; Table 3's per-density runtime is the same measure",
        ),
        Metric(
            "min_clearance_m",
            "m",
            "S = min over every point of the path of D(x), exact (segment-to-box)",
            "§13 S",
            "higher",
        ),
        Metric(
            "precision_error_cm",
            "cm",
            "max_t dist(x(t), planned path) of the disc robot executing the path "
            "(no moving obstacles)",
            "our choice: the paper gives no formula; 'precision' = how closely the "
            "executed motion realises the plan, worst case",
        ),
        Metric(
            "curvature_mean",
            "rad/m",
            "κ̄ = Σ θ_i / L of the executed path resampled every 5 cm (arm: the end "
            "effector's path)",
            "§13 / Table 2 'average curvature'",
        ),
        Metric(
            "curvature_var",
            "(rad/m)²",
            "Var(κ) = Σ w_i (κ_i − κ̄)² / L, same resampling (arc length in place of time)",
            "§13 Var(κ)",
        ),
        Metric(
            "max_acceleration",
            "m/s²",
            "max_k ‖v_k − v_{k−1}‖ / dt of the executed motion (arm: end effector, "
            "from the retimed trajectory)",
            "Table 2",
        ),
        Metric(
            "tracking_error_cm",
            "cm",
            "RMS over time of dist(x(t), planned path) (arm: RMS of the end effector's "
            "error to the reference under computed-torque control with 10 % model error)",
            "Table 2; the formula is our choice",
        ),
        Metric(
            "energy_j",
            "J",
            "Σ_k |ΔE_kin,k| for a 1 kg disc (arm: ∫ |τᵀ q̇| dt of the applied torque)",
            "Table 3 text (−22 %); the formula is our choice (no regeneration)",
        ),
        Metric(
            "cycle_time_s",
            "s",
            "time from the start until the goal is reached (arm: trajectory duration)",
            "Table 3 text (−27 %)",
        ),
        Metric(
            "success",
            "%",
            "goal within tolerance in the time limit with true clearance ≥ R at every "
            "instant of the continuous motion",
            "§13 success rate under perturbations",
            "higher",
        ),
    )
}

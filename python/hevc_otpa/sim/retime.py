"""Retiming of a 2D polyline under speed and acceleration limits, identical for
every planner.

Every interior vertex turning by θ is rounded by a circular fillet that
deviates from the vertex by at most the corner tolerance ε (radius
``r = ε sin φ / (1 − sin φ)``, φ = (π − θ)/2, shrunk when the adjacent
segments are short), so the reference is a curve of bounded curvature the
robot can follow without cutting corners by more than ε. The curve is
sampled at most ``ds`` apart; every sample gets a speed cap (``v_max``; on
an arc ``sqrt(0.7 a r)``, so the centripetal acceleration stays within
0.7 a; at least 5 cm/s). A forward pass (accelerate at ``a``) and a backward
pass (brake at ``a``, stop at the end) give the speed at every sample;
between samples the acceleration along the path is constant, so ``s(t)`` is
piecewise quadratic and sampled exactly. ``a`` is a fraction of ``a_max``
so the tracking feedback has headroom.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["TimedPath", "retime"]

#: lowest corner speed, m/s (reversals)
V_FLOOR = 0.05
#: share of the retiming acceleration allowed as centripetal acceleration on arcs
CENTRIPETAL = 0.7


@dataclass
class TimedPath:
    """A polyline with a time law.

    Attributes
    ----------
    points : (K, 2) float64
        Densified path, metres; ``s`` (K,) arc length, ``v`` (K,) speed,
        ``t`` (K,) time of each sample (``t[0] = 0``), seconds.
    """

    points: np.ndarray
    s: np.ndarray
    v: np.ndarray
    t: np.ndarray

    def __post_init__(self):
        # per-segment constants of the time law, computed once: every control
        # step samples the reference several times
        k = len(self.t)
        if k > 1:
            ds = np.diff(self.s)
            dt = np.diff(self.t)
            self._acc = np.where(dt > 0, np.diff(self.v) / np.where(dt > 0, dt, 1), 0.0)
            self._dt = dt
            self._ds = ds
            self._tang = np.diff(self.points, axis=0) / np.where(ds > 0, ds, 1)[:, None]

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def _state(self, times):
        k = len(self.t)
        i = np.minimum(np.maximum(np.searchsorted(self.t, times, side="right") - 1, 0), k - 2)
        ds = self._ds[i]
        dt = self._dt[i]
        acc = self._acc[i]
        tau = np.minimum(np.maximum(times - self.t[i], 0.0), dt)
        s = np.minimum(self.s[i] + self.v[i] * tau + 0.5 * acc * tau * tau, self.s[i + 1])
        v = self.v[i] + acc * tau
        end = times >= self.t[-1]
        s = np.where(end, self.s[-1], s)
        v = np.where(end, 0.0, v)
        tang = self._tang[i]
        frac = np.where(ds > 0, (s - self.s[i]) / np.where(ds > 0, ds, 1), 1.0)
        pos = self.points[i] + frac[:, None] * (self.points[i + 1] - self.points[i])
        return pos, v[:, None] * tang, s

    def sample(self, times, accel: bool = True):
        """Reference at ``times`` (T,) seconds → position (T, 2), velocity (T, 2),
        acceleration (T, 2) (central difference of the velocity over ±25 ms, so it
        includes the centripetal part; zeros if not ``accel``), arc length (T,)."""
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        if len(times) == 1 and len(self.t) > 1:  # the controller's per-step call
            return self._sample1(float(times[0]), accel)
        if len(self.t) == 1:
            z = np.zeros((len(times), 2))
            return np.repeat(self.points, len(times), 0), z, z.copy(), np.zeros(len(times))
        if not accel:
            pos, vel, s = self._state(times)
            return pos, vel, np.zeros_like(vel), s
        h = 0.025
        n = len(times)
        # one pass over [t, t + h, max(t − h, 0)]
        pos, vel, s = self._state(np.concatenate([times, times + h, np.maximum(times - h, 0.0)]))
        v1, v0 = vel[n : 2 * n], vel[2 * n :]
        span = np.where(times - h >= 0, 2 * h, h + times)[:, None]
        return pos[:n], vel[:n], (v1 - v0) / span, s[:n]

    def _state1(self, t: float) -> tuple[float, float, float, float, float]:
        """:meth:`_state` at one time, in scalar arithmetic → (x, y, vx, vy, s)."""
        k = len(self.t)
        i = min(max(int(np.searchsorted(self.t, t, side="right")) - 1, 0), k - 2)
        dt = float(self._dt[i])
        acc = float(self._acc[i])
        t0, s0, s1, v0 = float(self.t[i]), float(self.s[i]), float(self.s[i + 1]), float(self.v[i])
        tau = min(max(t - t0, 0.0), dt)
        s = min(s0 + v0 * tau + 0.5 * acc * tau * tau, s1)
        v = v0 + acc * tau
        if t >= float(self.t[-1]):
            s, v = float(self.s[-1]), 0.0
        ds = float(self._ds[i])
        frac = (s - s0) / ds if ds > 0 else 1.0
        p0, p1 = self.points[i], self.points[i + 1]
        x = float(p0[0]) + frac * (float(p1[0]) - float(p0[0]))
        y = float(p0[1]) + frac * (float(p1[1]) - float(p0[1]))
        tx, ty = float(self._tang[i, 0]), float(self._tang[i, 1])
        return x, y, v * tx, v * ty, s

    def _sample1(self, t: float, accel: bool):
        x, y, vx, vy, s = self._state1(t)
        pos, vel = np.array([[x, y]]), np.array([[vx, vy]])
        if not accel:
            return pos, vel, np.zeros((1, 2)), np.array([s])
        h = 0.025
        _, _, ax, ay, _ = self._state1(t + h)
        _, _, bx, by, _ = self._state1(max(t - h, 0.0))
        span = 2 * h if t - h >= 0 else h + t
        return pos, vel, np.array([[(ax - bx) / span, (ay - by) / span]]), np.array([s])

    def locate(self, s) -> np.ndarray:
        """Points at arc lengths ``s`` (T,) → (T, 2)."""
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=np.float64)), 0.0, self.s[-1])
        if len(self.s) == 1:
            return np.repeat(self.points, len(s), 0)
        i = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        ds = self.s[i + 1] - self.s[i]
        frac = np.where(ds > 0, (s - self.s[i]) / np.where(ds > 0, ds, 1), 0.0)
        return self.points[i] + frac[:, None] * (self.points[i + 1] - self.points[i])


def _fillet(path: np.ndarray, eps: float, ds: float) -> tuple[np.ndarray, np.ndarray]:
    """Round every interior vertex with a circular arc deviating at most ``eps``
    from it (less when the adjacent segments are short) → dense points (K, 2)
    at most ``ds`` apart and each point's radius of curvature (K,) (inf on
    straight parts)."""
    seg = np.diff(path, axis=0)
    length = np.linalg.norm(seg, axis=1)
    unit = seg / length[:, None]
    n = len(path)
    # tangent points and arcs per interior vertex
    arcs = []
    for i in range(1, n - 1):
        u0, u1 = unit[i - 1], unit[i]
        theta = float(np.arccos(np.clip(u0 @ u1, -1.0, 1.0)))
        if theta < 1e-6:
            arcs.append(None)
            continue
        phi = (np.pi - theta) / 2
        sphi, tphi = np.sin(phi), np.tan(phi)
        r = eps * sphi / max(1 - sphi, 1e-12)
        lt = r / max(tphi, 1e-12)
        lt_max = 0.5 * min(length[i - 1], length[i])
        if lt > lt_max:
            lt = lt_max
            r = lt * tphi
        arcs.append((path[i] - lt * u0, path[i] + lt * u1, r, u0, u1, theta))
    pts = [path[:1]]
    rad = [np.array([np.inf])]
    cur = path[0]
    for i in range(1, n):
        arc = arcs[i - 1] if i < n - 1 else None
        end = arc[0] if arc is not None else path[i]
        m = max(1, int(np.ceil(np.linalg.norm(end - cur) / ds)))
        f = np.arange(1, m + 1)[:, None] / m
        pts.append(cur + f * (end - cur))
        rad.append(np.full(m, np.inf))
        cur = end
        if arc is not None:
            a, b, r, u0, u1, theta = arc
            cross = u0[0] * u1[1] - u0[1] * u1[0]
            normal = np.array([-u0[1], u0[0]]) * (1.0 if cross > 0 else -1.0)
            centre = a + r * normal
            k = max(2, int(np.ceil(max(r * theta / ds, theta / np.deg2rad(10)))))
            ang = np.arange(1, k + 1) / k * theta * (1.0 if cross > 0 else -1.0)
            v0 = a - centre
            c, s_ = np.cos(ang), np.sin(ang)
            rot = np.stack([c * v0[0] - s_ * v0[1], s_ * v0[0] + c * v0[1]], 1)
            arc_pts = centre + rot
            arc_pts[-1] = b
            pts.append(arc_pts)
            rad.append(np.full(k, r))
            rad[-2][-1] = r  # the tangent point starts the arc
            cur = b
    return np.concatenate(pts), np.concatenate(rad)


def retime(
    path,
    v_max: float,
    a: float,
    corner_tolerance: float,
    v0: float = 0.0,
    ds: float = 0.05,
) -> TimedPath:
    """Time-parameterise the (K, 2) polyline ``path`` (metres) starting at speed
    ``v0`` (m/s, along the path) and stopping at its end. See the module
    docstring."""
    p = np.asarray(path, dtype=np.float64)
    keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-12]
    p = p[keep]
    if len(p) == 1:
        return TimedPath(p.copy(), np.zeros(1), np.zeros(1), np.zeros(1))
    pts, radius = _fillet(p, corner_tolerance, ds)
    keep = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-12]
    pts, radius = pts[keep], radius[keep]
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    # on arcs the centripetal part stays within CENTRIPETAL x a
    cap = np.minimum(float(v_max), np.maximum(np.sqrt(CENTRIPETAL * a * radius), V_FLOOR))
    cap[-1] = 0.0
    v = cap.copy()
    v[0] = min(max(float(v0), 0.0), float(v_max))
    for i in range(1, len(v)):
        v[i] = min(v[i], np.sqrt(v[i - 1] ** 2 + 2 * a * seg[i - 1]))
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2 * a * seg[i]))
    vsum = v[:-1] + v[1:]
    dt = np.where(vsum > 0, 2 * seg / np.where(vsum > 0, vsum, 1), 0.0)
    if np.any((vsum <= 0) & (seg > 0)):  # cannot happen unless v0 = 0 and a = 0
        raise ValueError("retime: zero speed on a segment of positive length")
    return TimedPath(pts, s, v, np.r_[0.0, np.cumsum(dt)])

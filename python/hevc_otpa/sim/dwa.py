"""The dynamic window approach (Fox, Burgard & Thrun 1997) as a local planner.

The robot is a differential drive, driven as a unicycle (signed speed v ∈ [−reverse_speed,
v_max] along its heading θ — backing up, as ROS's DWA allows with a
negative minimum speed, is how a unicycle dodges without turning — turn
rate ω) inside the same limits as every other executor: ``v ≤ v_max``,
``|ω| ≤ omega_max``, ``|dω/dt| ≤ alpha_max`` and — the 2D bound all robots
share — the change of the velocity *vector* over a step at most
``a_max · dt``. Every control step the window of reachable (v, ω) is
sampled — the window always contains the in-place rotations (v = 0) and
the straight motions (ω = 0) it reaches, and backing up down to
``−reverse_speed`` — each pair is rolled out at constant (v, ω) over ``horizon``
seconds, rollouts whose clearance (static map exact via ``grid.clearance``,
discs predicted at constant velocity; minus half the sample spacing, since
D is 1-Lipschitz) falls below the robot radius, or that could not stop
before it (``v ≤ sqrt(2 a_max · (clearance − R))``), are rejected, and the
rest are scored by progress to the carrot point on the global path (how
much closer the rollout's end is than the robot now, over the distance a
full-speed rollout could cover — ROS's "goal distance" term, which unlike the
heading term of the original paper rewards getting there fast), the
rollout's final heading to the carrot, clearance and speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DWAConfig", "dwa_command"]


@dataclass(frozen=True)
class DWAConfig:
    """DWA parameters. Weights are on terms normalised to [0, 1].

    horizon, step : float
        Rollout duration and sample spacing, seconds.
    n_v, n_w : int
        Samples of the window in speed and turn rate.
    heading, clearance, velocity : float
        Fox et al.'s weights α, β, γ.
    progress : float
        Weight δ of the progress-to-carrot term (0: the original objective).
    clearance_cap : float
        Clearance above ``R + clearance_cap`` (metres) scores 1.
    lookahead : float
        Carrot distance along the global path, metres.
    reverse_speed : float
        Largest backing-up speed, m/s (0: forward only).
    """

    horizon: float = 1.5
    step: float = 0.1
    n_v: int = 6
    n_w: int = 11
    progress: float = 1.0
    heading: float = 0.3
    clearance: float = 0.2
    velocity: float = 0.3
    clearance_cap: float = 0.6
    lookahead: float = 1.0
    reverse_speed: float = 0.3


def dwa_command(
    p, theta, v, w, carrot, goal, grid, discs, radius, limits, dt, cfg: DWAConfig
) -> tuple[float, float, bool]:
    """One DWA decision → (v', ω', ok). ``ok`` False: no admissible rollout;
    (v', ω') is then the rollout with the largest clearance (the caller
    compares it with braking)."""
    a, vmax = limits.a_max, limits.v_max
    v_lo, v_hi = max(-cfg.reverse_speed, v - a * dt), min(vmax, v + a * dt)
    vs = np.linspace(v_lo, v_hi, cfg.n_v)
    if v_lo < 0.0 < v_hi:  # in-place rotation
        vs = np.union1d(vs, [0.0])
    w_lo = max(-limits.omega_max, w - limits.alpha_max * dt)
    w_hi = min(limits.omega_max, w + limits.alpha_max * dt)
    ws = np.linspace(w_lo, w_hi, cfg.n_w)
    if w_lo < 0.0 < w_hi:  # straight motion
        ws = np.union1d(ws, [0.0])
    V, W = (x.ravel() for x in np.meshgrid(vs, ws, indexing="ij"))
    # the 2D acceleration bound over this step (the same bound every robot has)
    th1 = theta + W * dt
    dvx = V * np.cos(th1) - v * np.cos(theta)
    dvy = V * np.sin(th1) - v * np.sin(theta)
    ok = np.hypot(dvx, dvy) <= a * dt * (1 + 1e-9)
    if not ok.any():
        return 0.0, 0.0, False
    V, W = V[ok], W[ok]
    n = len(V)
    taus = np.arange(1, int(round(cfg.horizon / cfg.step)) + 1) * cfg.step  # (T,)
    # exact unicycle arcs from the current pose; heading after the first step th0 + W dt
    ang = theta + W[:, None] * taus[None]  # (n, T)
    small = np.abs(W) < 1e-9
    Wsafe = np.where(small, 1.0, W)
    x = np.where(
        small[:, None],
        p[0] + V[:, None] * taus * np.cos(theta),
        p[0] + V[:, None] / Wsafe[:, None] * (np.sin(ang) - np.sin(theta)),
    )
    y = np.where(
        small[:, None],
        p[1] + V[:, None] * taus * np.sin(theta),
        p[1] - V[:, None] / Wsafe[:, None] * (np.cos(ang) - np.cos(theta)),
    )
    pts = np.stack([x, y], -1)  # (n, T, 2)
    clr = grid.clearance(pts.reshape(-1, 2)).reshape(n, len(taus))
    if len(discs):
        cpred = discs.predict(taus)  # (T, M, 2)
        dd = np.linalg.norm(pts[:, :, None, :] - cpred[None], axis=-1) - discs.r
        clr = np.minimum(clr, dd.min(axis=-1))
    slack = 0.5 * np.abs(V)[:, None] * cfg.step  # 1-Lipschitz between samples
    mclr = (clr - slack).min(axis=1) - radius  # (n,) margin over the robot radius
    admissible = (mclr >= 0) & (np.abs(V) <= np.sqrt(2 * a * np.maximum(mclr, 0.0)) + 1e-9)
    if not admissible.any():  # no safe rollout: the one that keeps the most clearance
        k = int(np.argmax(mclr))
        return float(V[k]), float(W[k]), False
    end = pts[:, -1]
    to = np.asarray(carrot) - end
    bearing = np.arctan2(to[:, 1], to[:, 0]) - ang[:, -1]
    bearing = np.abs((bearing + np.pi) % (2 * np.pi) - np.pi)
    dist_goal = float(np.linalg.norm(np.asarray(goal) - p))
    v_goal = np.sqrt(2 * a * 0.7 * dist_goal)  # slow down for the goal
    d_now = float(np.linalg.norm(np.asarray(carrot) - p))
    gain = (d_now - np.linalg.norm(to, axis=1)) / (vmax * cfg.horizon)
    score = (
        cfg.progress * np.clip(gain, -1, 1)
        + cfg.heading * (1 - bearing / np.pi)
        + cfg.clearance * np.clip(mclr / cfg.clearance_cap, 0, 1)
        + cfg.velocity * np.minimum(V, v_goal) / vmax
    )
    score = np.where(admissible, score, -np.inf)
    k = int(np.argmax(score))
    return float(V[k]), float(W[k]), True

"""``plot_episode``: one PNG of an episode (matplotlib, imported on use)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_episode"]


def plot_episode(episode, path, title: str | None = None, dpi: int = 120) -> Path:
    """Draw the static map, the discs' tracks (and their final footprint), the
    planned and replanned paths, the replan points and the executed path
    (coloured by speed); the collision point if any. Returns the PNG path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle

    ep = episode
    g = ep.grid
    lo, hi = g.bounds
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    ax.imshow(
        np.asarray(g.occupied).T,
        origin="lower",
        extent=(lo[0], hi[0], lo[1], hi[1]),
        cmap="Greys",
        vmin=0,
        vmax=1.6,
        interpolation="nearest",
    )
    obs = ep.obstacle_positions
    for j in range(obs.shape[1]):
        ax.plot(obs[:, j, 0], obs[:, j, 1], "-", color="tab:red", lw=0.8, alpha=0.6)
        ax.add_patch(Circle(obs[-1, j], ep.obstacle_radii[j], color="tab:red", alpha=0.35))
        ax.plot(*obs[0, j], "x", color="tab:red", ms=5)
    first = True
    for e in ep.events:
        if e.success and e.path is not None:
            style = (
                dict(color="tab:blue", lw=1.4, alpha=0.9)
                if first
                else dict(color="tab:cyan", lw=0.9, alpha=0.7, ls="--")
            )
            ax.plot(e.path[:, 0], e.path[:, 1], **style, label="plan" if first else None)
            first = False
    rp = [e.position for e in ep.events if e.kind != "initial"]
    if rp:
        rp = np.array(rp)
        ax.plot(rp[:, 0], rp[:, 1], "o", mfc="none", color="tab:orange", ms=6, label="replans")
    p = ep.position
    seg = np.stack([p[:-1], p[1:]], 1)
    speed = np.linalg.norm(ep.velocity[1:], axis=1)
    lc = LineCollection(seg, array=speed, cmap="viridis", lw=2.2)
    lc.set_clim(0, ep.limits.v_max)
    ax.add_collection(lc)
    fig.colorbar(lc, ax=ax, fraction=0.04, pad=0.02, label="speed (m/s)")
    ax.add_patch(Circle(p[-1], ep.robot_radius, fill=False, color="k", lw=1.2))
    ax.plot(*ep.start, "s", color="tab:green", ms=7, label="start")
    ax.plot(*ep.goal, "*", color="tab:green", ms=12, label="goal")
    if ep.collided:
        ax.plot(*p[-1], "X", color="red", ms=12, label="collision")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        title
        or f"{ep.planner}/{ep.local}: {ep.reason}, t={ep.t[-1]:.1f} s, replans={ep.replans}, "
        f"min clr={ep.min_clearance:+.3f} m",
        fontsize=9,
    )
    ax.legend(loc="upper right", fontsize=7)
    out = Path(path)
    fig.savefig(out, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return out

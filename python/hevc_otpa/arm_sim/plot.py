"""The 3D HTML view of an :class:`~hevc_otpa.arm_sim.Execution`, animated
with the moving obstacles (plotly; the static view is
:func:`hevc_otpa.report.scene_html`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .obstacles import MovingObstacle, _hull_mesh

__all__ = ["execution_html"]


def _obstacle_mesh(ob: MovingObstacle, t: float) -> tuple[np.ndarray, np.ndarray]:
    from ..report import _uv_sphere, object_mesh

    if ob.shape == "box":
        return object_mesh(ob.scene_object(t))
    u, _ = _uv_sphere(6, 12)
    p = ob.position(t)
    pts = (p + ob._support)[:, None, :] + ob._radius * u[None]
    v, f = _hull_mesh(pts.reshape(-1, 3))
    return v, f


def execution_html(
    robot: Any,
    scene: Any,
    execution: Any,
    obstacles: Any,
    path: str | Path,
    *,
    frames: int = 80,
    title: str | None = None,
) -> Path:
    """Self-contained HTML: the scene, the executed end-effector path, the
    robot's spheres and the moving obstacles at ``frames`` instants under a
    time slider and a play button (an obstacle not present is drawn far away)."""
    import plotly.graph_objects as go

    from ..report import _PLAY_JS, _mesh_xyz, _robot_mesh, _uv_sphere, object_mesh

    ex = execution
    obs = list(obstacles)
    data: list[Any] = []
    for i, o in enumerate(scene.objects() if scene is not None else []):
        v, f = object_mesh(o)
        data.append(
            go.Mesh3d(**_mesh_xyz(v, f), color="#8c8c8c", opacity=0.4, name=o.name or f"obj{i}")
        )
    idx = np.unique(np.linspace(0, len(ex.t) - 1, max(2, frames)).round().astype(int))
    ee = np.array([robot.fk(ex.q[i])[:3, 3] for i in idx])
    data.append(
        go.Scatter3d(
            x=ee[:, 0], y=ee[:, 1], z=ee[:, 2], mode="lines",
            line=dict(color="royalblue", width=6), name="executed end-effector path",
        )
    )  # fmt: skip
    unit = _uv_sphere(5, 8)
    i_robot = len(data)
    v, f = _robot_mesh(robot, ex.q[idx[0]], unit)
    data.append(go.Mesh3d(**_mesh_xyz(v, f), color="#1f5fbf", opacity=0.7, name="robot"))
    i_obs = []
    far = np.array([0.0, 0.0, -100.0])
    for o in obs:
        t0 = float(ex.t[idx[0]])
        v, f = _obstacle_mesh(o, t0)
        if not o.present(t0):
            v = v - o.position(t0) + far
        i_obs.append(len(data))
        data.append(go.Mesh3d(**_mesh_xyz(v, f), color="#d62728", opacity=0.6, name=o.name))
    steps = []
    for i in idx:
        t = float(ex.t[i])
        vr, _ = _robot_mesh(robot, ex.q[i], unit)
        xs, ys, zs = [vr[:, 0].tolist()], [vr[:, 1].tolist()], [vr[:, 2].tolist()]
        for o in obs:
            v, _ = _obstacle_mesh(o, t)
            if not o.present(t):
                v = v - o.position(t) + far
            xs.append(v[:, 0].tolist())
            ys.append(v[:, 1].tolist())
            zs.append(v[:, 2].tolist())
        mode = ("track", "stop", "hold")[int(ex.mode[i])]
        steps.append(
            dict(
                method="restyle",
                label=f"{t:.2f} {mode}",
                args=[{"x": xs, "y": ys, "z": zs}, [i_robot, *i_obs]],
            )
        )
    fig = go.Figure(data=data)
    fig.update_layout(
        title=dict(text=title or repr(ex), x=0.5, font=dict(size=11)),
        scene=dict(
            aspectmode="data", xaxis_title="x (m)", yaxis_title="y (m)", zaxis_title="z (m)"
        ),
        margin=dict(l=0, r=0, t=40, b=0),
        sliders=[dict(active=0, currentvalue=dict(prefix="t = ", suffix=" s"), steps=steps)],
    )
    out = Path(path)
    fig.write_html(out, include_plotlyjs=True, full_html=True, post_script=_PLAY_JS)
    return out

"""Reports of an arm plan: summary table, ``report.json``, PNG plots and a 3D HTML view.

Used by ``hevc-otpa demo`` and ``hevc-otpa plan SCENE.yaml`` (``cli.py``);
usable on its own::

    traj = ho.plan_trajectory(robot, scene, q0, goal, clearance=0.02)
    tr = ho.track(robot, traj, model_error=0.1, seed=0)
    rep = report.build_report(robot, scene, traj, tr, clearance=0.02)
    print(report.format_summary(rep))
    report.write_outputs("out/", robot, scene, traj, tr, rep)

Plots use matplotlib's Agg backend; the 3D view is a self-contained plotly
HTML file (plotly.js embedded: it opens offline). matplotlib and plotly are
imported on first use.

Units: metres, radians, seconds, N·m; the table shows mm and ms where that
reads better (the JSON keeps SI units, names carry a ``_ms``/``_mm`` suffix
when they do not).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "build_report",
    "format_summary",
    "write_outputs",
    "clearance_series",
    "object_mesh",
    "plot_joint_limits",
    "plot_joint_values",
    "plot_clearance",
    "plot_ee_path",
    "plot_tracking",
    "scene_html",
]

_STAGES = ("grid", "search", "ik", "smoothing", "retiming", "certification")


# ------------------------------------------------------------------ numbers
def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, (np.integer, np.bool_)):
        return x.item()
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    return x


def clearance_series(robot: Any, world: Any, Q: np.ndarray) -> np.ndarray:
    """Exact clearance (m) of the robot's collision geometry to ``world`` at
    every row of ``Q`` (T, nq) → (T,) (:func:`hevc_otpa.pipeline.sampled_clearance`)."""
    from .pipeline import sampled_clearance

    return sampled_clearance(robot, world, np.asarray(Q, dtype=np.float64))


def build_report(
    robot: Any,
    scene: Any,
    traj: Any,
    tracking: Any,
    *,
    clearance: float,
    goal: Any = None,
    goal_kind: str | None = None,
    q_start: Any = None,
    scene_name: str | None = None,
    scene_source: str | None = None,
    resolution: float | None = None,
    seed: int | None = None,
    model_error: float | None = None,
    tracking_time_s: float | None = None,
    clearance_planned: np.ndarray | None = None,
    clearance_tracked: np.ndarray | None = None,
) -> dict[str, Any]:
    """Everything the summary table shows, as a JSON-serialisable dict.

    ``clearance_planned`` / ``clearance_tracked`` (T,) m: exact clearance at
    every trajectory / tracking sample (computed with
    :func:`clearance_series` when omitted). Non-finite numbers become ``None``.
    """
    delta = float(clearance)
    grid = traj.grid
    world = getattr(traj, "world", grid)
    cl = clearance_series(robot, world, traj.q) if clearance_planned is None else clearance_planned
    cl_tr = (
        clearance_series(robot, grid, tracking.q)
        if clearance_tracked is None and tracking is not None
        else clearance_tracked
    )
    m = traj.metrics
    lim = traj.limits
    stages_ms = {k: 1e3 * float(traj.stages[k]) for k in _STAGES if k in traj.stages}
    stages_ms["planning_total"] = 1e3 * float(traj.stages.get("total", 0.0))
    if tracking_time_s is not None:
        stages_ms["tracking"] = 1e3 * float(tracking_time_s)
    peaks = {
        "velocity": np.abs(traj.qd).max(axis=0),
        "acceleration": np.abs(traj.qdd).max(axis=0),
        "torque": np.abs(traj.tau).max(axis=0),
    }
    limits = {}
    for k in ("velocity", "acceleration", "torque"):
        lk = lim.get(k)
        arr = np.asarray(lk, dtype=np.float64) if lk is not None else None
        ratio = peaks[k] / arr if arr is not None else None
        limits[k] = {
            "limit": arr,
            "peak": peaks[k],
            "peak_ratio": ratio,
            "peak_ratio_max": float(ratio.max()) if ratio is not None else None,
            "peak_ratio_joint": (
                robot.joint_names[int(ratio.argmax())] if ratio is not None else None
            ),
        }
    pos = lim.get("position") or {"lower": robot.lower, "upper": robot.upper}
    lo, hi = np.asarray(pos["lower"], float), np.asarray(pos["upper"], float)
    margin = np.minimum(traj.q.min(axis=0) - lo, hi - traj.q.max(axis=0))
    limits["position"] = {"lower": lo, "upper": hi, "min_margin": margin}
    limits["scales"] = {k: lim.get(f"{k}_scale") for k in ("velocity", "acceleration", "torque")}
    dt = np.diff(traj.t)
    rep: dict[str, Any] = {
        "robot": robot.name,
        "joint_names": list(robot.joint_names),
        "scene": {
            "name": scene_name,
            "source": scene_source,
            "objects": len(scene) if scene is not None else None,
        },
        "task": {
            "q_start": q_start,
            "goal": goal,
            "goal_kind": goal_kind,
            "clearance": delta,
            "resolution": resolution,
            "grid_shape": list(grid.shape),
            "seed": seed,
        },
        "stages_ms": stages_ms,
        "trajectory": {
            "duration": float(traj.t[-1] - traj.t[0]),
            "samples": len(traj.t),
            "rate_hz": float(1.0 / np.median(dt)) if len(dt) else None,
            "min_clearance": float(cl.min()),
            "min_clearance_time": float(traj.t[int(cl.argmin())]),
            "clearance_margin": float(cl.min() - delta),
            "certified_clearance": m.get("certified_clearance"),
            "path_length": m.get("length"),
            "search_path_length": m.get("search_length"),
            "search_method": m.get("search_method"),
            "curvature_var": m.get("curvature_var"),
            "curvature_max": m.get("curvature_max"),
            "max_ee_acceleration": m.get("max_ee_acceleration"),
            "energy": m.get("energy"),
            "final_ee_error": m.get("final_ee_error"),
            "joint_route": m.get("joint_route"),
        },
        "limits": limits,
        "tracking": None,
        "metrics": m,
        "stages_s": dict(traj.stages),
        "units": {
            "length": "m",
            "angle": "rad",
            "time": "s",
            "torque": "N*m",
            "energy": "J",
            "stages_ms": "ms",
            "curvature_var": "(rad/m)^2",
        },
    }
    if tracking is not None:
        rep["tracking"] = {
            "controller": "computed torque",
            "kp": tracking.info.get("kp"),
            "kd": tracking.info.get("kd"),
            "model_error": model_error
            if model_error is not None
            else tracking.info.get("model_error"),
            "seed": seed,
            "ee_error_rms": tracking.ee_error_rms,
            "ee_error_max": tracking.ee_error_max,
            "final_error": tracking.final_error,
            "joint_error_rms": tracking.joint_error_rms,
            "joint_error_max": tracking.joint_error_max,
            "energy": tracking.energy,
            "max_ee_acceleration": tracking.max_ee_acceleration,
            "saturation_fraction": tracking.saturation_fraction,
            "min_clearance": float(cl_tr.min()) if cl_tr is not None else None,
        }
    return _jsonable(rep)


def _f(x: Any, fmt: str, missing: str = "-") -> str:
    return missing if x is None else format(x, fmt)


def format_summary(rep: dict[str, Any], title: str | None = None) -> str:
    """The human-readable summary table of :func:`build_report`'s dict."""
    tk, tr, st = rep["task"], rep["trajectory"], rep["stages_ms"]
    lines = []
    scene = rep["scene"]
    lines.append(
        title or f"{rep['robot']} in scene {scene.get('name') or scene.get('source') or '?'}"
    )
    goal = tk.get("goal")
    if goal is not None:
        g = np.asarray(goal, dtype=float).reshape(-1)
        gtxt = "(" + ", ".join(f"{v:.3f}" for v in g[:16]) + ")"
        lines.append(f"goal ({tk.get('goal_kind')}): {gtxt}")
    gs = "x".join(str(s) for s in tk["grid_shape"])
    lines.append(
        f"margin Δ = {tk['clearance']:.3f} m, grid {_f(tk.get('resolution'), '.3f')} m ({gs} cells)"
    )
    lines.append("")
    lines.append("stage timings (ms)")
    notes = {
        "grid": "scene grid + HEVC lattice, once per scene (cached)",
        "search": f"{tr.get('search_method')} end-effector path",
        "ik": f"route: {tr.get('joint_route')}",
        "planning_total": "search..certification, excl. grid",
        "tracking": "computed-torque simulation",
    }
    for k in (*_STAGES, "planning_total", "tracking"):
        if k in st:
            label = "planning total" if k == "planning_total" else k
            lines.append(f"  {label:<16}{st[k]:>10.1f}   {notes.get(k, '')}".rstrip())
    lines.append("")
    ok = tr["min_clearance"] >= tk["clearance"] - 1e-9
    rows = [
        ("duration", _f(tr["duration"], ".3f"), "s", f"{tr['samples']} samples"),
        (
            "min clearance",
            f"{1e3 * tr['min_clearance']:.1f}",
            "mm",
            f"{'>=' if ok else '< !!'} Δ = {1e3 * tk['clearance']:.1f} mm "
            f"(margin {1e3 * tr['clearance_margin']:+.1f} mm, at t = "
            f"{tr['min_clearance_time']:.3f} s)",
        ),
        (
            "EE path length",
            _f(tr["path_length"], ".3f"),
            "m",
            f"HEVC path {_f(tr['search_path_length'], '.3f')} m",
        ),
        (
            "curvature var",
            _f(tr["curvature_var"], ".2f"),
            "(rad/m)²",
            f"max curvature {_f(tr['curvature_max'], '.1f')} rad/m",
        ),
        ("max EE accel", _f(tr["max_ee_acceleration"], ".2f"), "m/s²", ""),
        ("energy", _f(tr["energy"], ".2f"), "J", "∫|τᵀq̇|dt, nominal model"),
        ("final EE error", _f(tr["final_ee_error"], ".2e"), "m", "planned end vs goal"),
    ]
    lines.append("trajectory")
    for a, b, u, c in rows:
        lines.append(f"  {a:<16}{b:>10} {u:<9} {c}".rstrip())
    lines.append("")
    lim = rep["limits"]
    sc = lim.get("scales") or {}
    sctxt = ", ".join(
        f"{k[:3]}. {_f(sc.get(k), 'g')}" for k in ("velocity", "acceleration", "torque")
    )
    lines.append(f"limits used (URDF limits x scale: {sctxt}) and peak |x| / limit")
    lines.append(
        f"  {'joint':<16}{'vel rad/s':>10}{'peak':>7}{'acc rad/s²':>12}{'peak':>7}"
        f"{'torque N·m':>12}{'peak':>7}"
    )

    def col(kind: str, j: int) -> tuple[str, str]:
        d = lim[kind]
        if d["limit"] is None:
            return "-", "-"
        return f"{d['limit'][j]:.4g}", f"{d['peak_ratio'][j]:.3f}"

    for j, name in enumerate(rep["joint_names"]):
        (vl, vp), (al, ap), (tl, tp) = (col(k, j) for k in ("velocity", "acceleration", "torque"))
        lines.append(f"  {name:<16}{vl:>10}{vp:>7}{al:>12}{ap:>7}{tl:>12}{tp:>7}")
    mx = [_f(lim[k]["peak_ratio_max"], ".3f") for k in ("velocity", "acceleration", "torque")]
    lines.append(f"  {'max':<16}{'':>10}{mx[0]:>7}{'':>12}{mx[1]:>7}{'':>12}{mx[2]:>7}")
    trk = rep.get("tracking")
    if trk:
        lines.append("")
        kp = trk.get("kp") or [None]
        kd = trk.get("kd") or [None]
        lines.append(
            f"tracking (computed torque, kp = {_f(kp[0], 'g')}, kd = {_f(kd[0], 'g')}, "
            f"link inertia error ±{100 * float(trk['model_error']):.0f} %, seed {trk['seed']})"
        )
        rows = [
            ("EE error RMS", f"{1e3 * trk['ee_error_rms']:.2f}", "mm", ""),
            ("EE error max", f"{1e3 * trk['ee_error_max']:.2f}", "mm", ""),
            ("final EE error", f"{1e3 * trk['final_error']:.2f}", "mm", "at the end time"),
            ("energy", f"{trk['energy']:.2f}", "J", "applied torque, simulated arm"),
            ("max EE accel", f"{trk['max_ee_acceleration']:.2f}", "m/s²", ""),
            ("torque saturated", f"{100 * trk['saturation_fraction']:.1f}", "%", "of periods"),
        ]
        if trk.get("min_clearance") is not None:
            rows.append(
                ("min clearance", f"{1e3 * trk['min_clearance']:.1f}", "mm", "executed motion")
            )
        for a, b, u, c in rows:
            lines.append(f"  {a:<16}{b:>10} {u:<9} {c}".rstrip())
    return "\n".join(lines)


# ------------------------------------------------------------------ geometry
def _uv_sphere(n_lat: int = 6, n_lon: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Unit sphere: vertices (2 + (n_lat-1) n_lon, 3), triangles (F, 3) int."""
    verts = [(0.0, 0.0, 1.0)]
    for a in range(1, n_lat):
        th = math.pi * a / n_lat
        for b in range(n_lon):
            ph = 2 * math.pi * b / n_lon
            verts.append((math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)))
    verts.append((0.0, 0.0, -1.0))
    faces = []
    ring = lambda a, b: 1 + (a - 1) * n_lon + (b % n_lon)  # noqa: E731
    for b in range(n_lon):
        faces.append((0, ring(1, b), ring(1, b + 1)))
    for a in range(1, n_lat - 1):
        for b in range(n_lon):
            p, q = ring(a, b), ring(a, b + 1)
            r, s = ring(a + 1, b), ring(a + 1, b + 1)
            faces += [(p, r, s), (p, s, q)]
    last = len(verts) - 1
    for b in range(n_lon):
        faces.append((last, ring(n_lat - 1, b + 1), ring(n_lat - 1, b)))
    return np.array(verts), np.array(faces, dtype=np.int64)


def _cylinder_mesh(n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Unit cylinder (radius 1, z in [-1/2, 1/2]) with capped ends."""
    ang = 2 * math.pi * np.arange(n) / n
    ring = np.column_stack([np.cos(ang), np.sin(ang)])
    bottom = np.column_stack([ring, np.full(n, -0.5)])
    top = np.column_stack([ring, np.full(n, 0.5)])
    verts = np.vstack([bottom, top, [[0, 0, -0.5], [0, 0, 0.5]]])
    cb, ct = 2 * n, 2 * n + 1
    faces = []
    for k in range(n):
        k1 = (k + 1) % n
        faces += [(k, k1, n + k1), (k, n + k1, n + k), (cb, k1, k), (ct, n + k, n + k1)]
    return verts, np.array(faces, dtype=np.int64)


_BOX_V = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
_BOX_F = np.array(
    [
        (0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5),  # x = -, +
        (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6),  # y = -, +
        (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3),  # z = -, +
    ],
    dtype=np.int64,
)  # fmt: skip


def object_mesh(obj: Any) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of one scene object (Box, Sphere, Cylinder, Mesh):
    world vertices (V, 3) m and faces (F, 3) int, for display."""
    kind = type(obj).__name__
    if kind == "Box":
        v = (_BOX_V * np.asarray(obj.size)) @ np.asarray(obj.rotation).T + obj.center
        return v, _BOX_F
    if kind == "Sphere":
        v, f = _uv_sphere(10, 16)
        return v * obj.radius + np.asarray(obj.center), f
    if kind == "Cylinder":
        v, f = _cylinder_mesh(32)
        v = v * np.array([obj.radius, obj.radius, obj.height])
        return v @ np.asarray(obj.rotation).T + obj.center, f
    if kind == "Mesh":
        return obj.triangles()
    raise TypeError(f"unknown scene object {kind}")


def _name(obj: Any, i: int) -> str:
    return obj.name or f"{type(obj).__name__.lower()}{i}"


# ------------------------------------------------------------------ plots
def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_joint_limits(traj: Any, path: str | Path) -> Path:
    """PNG: position, velocity, acceleration and torque of every joint over
    time, each divided by its limit (positions mapped to [-1, 1] between the
    lower and upper limits), with the ±1 limit lines."""
    plt = _plt()
    lim = traj.limits
    pos = lim.get("position") or {}
    lo = np.asarray(pos.get("lower", traj.q.min(axis=0)), float)
    hi = np.asarray(pos.get("upper", traj.q.max(axis=0)), float)
    rows = [
        ("position", (traj.q - 0.5 * (lo + hi)) / (0.5 * (hi - lo)), "(q − mid) / half range"),
    ]
    for key, x in (("velocity", traj.qd), ("acceleration", traj.qdd), ("torque", traj.tau)):
        if lim.get(key) is not None:
            rows.append((key, x / np.asarray(lim[key], float), f"{key[:3]}. / limit"))
    fig, axes = plt.subplots(len(rows), 1, figsize=(10, 2.2 * len(rows) + 0.9), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (key, r, ylabel) in zip(axes, rows, strict=True):
        peak = np.abs(r).max(axis=0)
        for j, name in enumerate(traj.joint_names):
            ax.plot(traj.t, r[:, j], lw=1.2, label=name)
        ax.axhline(1.0, color="r", ls="--", lw=1)
        ax.axhline(-1.0, color="r", ls="--", lw=1)
        ax.set_ylim(-1.15, 1.15)
        ax.set_ylabel(ylabel)
        j = int(peak.argmax())
        ax.set_title(
            f"{key}: peak {peak[j]:.3f} of the limit ({traj.joint_names[j]}); per joint "
            + " ".join(f"{p:.2f}" for p in peak),
            fontsize=9,
        )
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="upper center",
        ncol=min(7, len(labels)),
        fontsize=7.5,
        bbox_to_anchor=(0.5, 0.965),
    )
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("joint motion against the limits it was timed for (dashed)")
    fig.tight_layout(rect=(0, 0, 1, 0.955))
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def plot_joint_values(traj: Any, path: str | Path) -> Path:
    """PNG: q (rad), q̇ (rad/s), q̈ (rad/s²), τ (N·m) per joint over time, with
    each joint's limits as dashed lines of the same colour."""
    plt = _plt()
    lim = traj.limits
    pos = lim.get("position") or {}
    rows = [("q (rad)", traj.q, None), ("q̇ (rad/s)", traj.qd, lim.get("velocity"))]
    rows += [("q̈ (rad/s²)", traj.qdd, lim.get("acceleration"))]
    rows += [("τ (N·m)", traj.tau, lim.get("torque"))]
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (ax, (ylabel, x, limit)) in enumerate(zip(axes, rows, strict=True)):
        for j, name in enumerate(traj.joint_names):
            c = colors[j % len(colors)]
            ax.plot(traj.t, x[:, j], color=c, lw=1.2, label=name)
            if limit is not None:
                for s in (1, -1):
                    ax.axhline(s * limit[j], color=c, ls="--", lw=0.7, alpha=0.7)
            elif k == 0 and pos:
                # position limits: only those within reach of the motion, to keep the scale
                span = max(float(np.ptp(x)), 0.2)
                for b in (pos["lower"][j], pos["upper"][j]):
                    if x.min() - span <= b <= x.max() + span:
                        ax.axhline(b, color=c, ls="--", lw=0.7, alpha=0.7)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=4, fontsize=7)
    axes[0].set_title("joint trajectory; dashed: limits (position limits when near)", fontsize=10)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def plot_clearance(
    t: np.ndarray,
    clearance: np.ndarray,
    delta: float,
    path: str | Path,
    *,
    t_tracked: np.ndarray | None = None,
    clearance_tracked: np.ndarray | None = None,
) -> Path:
    """PNG: sphere clearance (mm) over time against Δ (planned, and executed if given)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t, 1e3 * clearance, lw=1.6, label="planned")
    if clearance_tracked is not None:
        ax.plot(t_tracked, 1e3 * clearance_tracked, lw=1.0, ls=":", label="executed (tracking sim)")
    ax.axhline(1e3 * delta, color="r", ls="--", lw=1.2, label=f"Δ = {1e3 * delta:.1f} mm")
    ax.axhspan(min(0.0, 1e3 * clearance.min()), 1e3 * delta, color="r", alpha=0.08)
    i = int(np.argmin(clearance))
    ax.plot(t[i], 1e3 * clearance[i], "kv")
    ax.annotate(
        f"min {1e3 * clearance[i]:.1f} mm",
        (t[i], 1e3 * clearance[i]),
        textcoords="offset points",
        xytext=(6, 6),
        fontsize=8,
    )
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("min sphere clearance (mm)")
    ax.set_title("robot–obstacle clearance (exact, every sample; capped at 500 mm)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def _hull(points: np.ndarray) -> np.ndarray | None:
    from scipy.spatial import ConvexHull, QhullError

    try:
        h = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    return points[h.vertices]


def plot_ee_path(
    robot: Any,
    scene: Any,
    traj: Any,
    path: str | Path,
    *,
    tracking: Any = None,
) -> Path:
    """PNG: the end-effector path in top (x–y), front (x–z) and side (y–z)
    views over the obstacles' footprints (convex hull of each object's
    projection) and the robot's spheres at the start."""
    plt = _plt()
    from matplotlib.patches import Circle, Polygon

    ee = np.asarray(traj.ee_path)
    sp = np.asarray(traj.search_path)
    views = [((0, 1), "top (x–y)"), ((0, 2), "front (x–z)"), ((1, 2), "side (y–z)")]
    objs = list(scene.objects()) if scene is not None else []
    meshes = [object_mesh(o) for o in objs]
    c0, r0, _ = robot.link_spheres(traj.q[0])
    pts = np.vstack([ee, sp, c0, np.zeros((1, 3))])
    # view box: the motion and the robot, grown to show the obstacles within 0.4 m of them
    mlo, mhi = pts.min(axis=0), pts.max(axis=0)
    lo, hi = mlo - 0.1, mhi + 0.1
    for v, _ in meshes:
        olo, ohi = v.min(axis=0), v.max(axis=0)
        if np.all(olo <= mhi + 0.4) and np.all(ohi >= mlo - 0.4):
            lo = np.minimum(lo, np.maximum(olo, mlo - 0.4) - 0.02)
            hi = np.maximum(hi, np.minimum(ohi, mhi + 0.4) + 0.02)
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.4))
    for ax, ((a, b), title) in zip(axes, views, strict=True):
        other = 3 - a - b
        # draw the far objects first (lower z for the top view, larger y / x otherwise)
        order = np.argsort([m[0][:, other].max() * (1 if other == 2 else -1) for m in meshes])
        for k in order:
            hull = _hull(meshes[k][0][:, [a, b]])
            if hull is not None:
                ax.add_patch(
                    Polygon(hull, closed=True, fc="0.55", ec="0.25", alpha=0.3, lw=0.8, zorder=1)
                )
        for c, r in zip(c0, r0, strict=True):
            ax.add_patch(Circle((c[a], c[b]), r, fc="tab:blue", alpha=0.08, ec="none", zorder=2))
        ax.plot(sp[:, a], sp[:, b], "--", color="tab:orange", lw=1.3, label="HEVC path", zorder=3)
        ax.plot(ee[:, a], ee[:, b], "-", color="tab:blue", lw=2.0, label="planned EE", zorder=4)
        if tracking is not None:
            ax.plot(
                tracking.ee[:, a],
                tracking.ee[:, b],
                "-",
                color="k",
                lw=0.6,
                label="executed EE",
                zorder=5,
            )
        ax.plot(ee[0, a], ee[0, b], "go", ms=7, zorder=6, label="start")
        ax.plot(ee[-1, a], ee[-1, b], "r*", ms=11, zorder=6, label="goal")
        ax.set_xlim(lo[a], hi[a])
        ax.set_ylim(lo[b], hi[b])
        ax.set_aspect("equal")
        ax.set_xlabel("xyz"[a] + " (m)")
        ax.set_ylabel("xyz"[b] + " (m)")
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle("end-effector path; grey: obstacle footprints; blue discs: robot at start")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def plot_tracking(tracking: Any, joint_names: Sequence[str], path: str | Path) -> Path:
    """PNG: end-effector tracking error (mm) and per-joint error (mrad) over time."""
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    err = 1e3 * tracking.ee_error
    ax1.plot(tracking.t, err, lw=1.4)
    ax1.axhline(1e3 * tracking.ee_error_rms, color="k", ls=":", lw=1, label="RMS")
    ax1.set_ylabel("EE error (mm)")
    ax1.set_title(
        f"computed-torque tracking, ±{100 * tracking.info.get('model_error', 0):.0f} % inertia "
        f"error: RMS {1e3 * tracking.ee_error_rms:.2f} mm, "
        f"max {err.max():.2f} mm",
        fontsize=10,
    )
    ax1.grid(True, alpha=0.3)
    ax1.legend(fontsize=8)
    je = 1e3 * (tracking.q - tracking.q_desired)
    for j, name in enumerate(joint_names):
        ax2.plot(tracking.t, je[:, j], lw=1.0, label=name)
    ax2.set_ylabel("joint error (mrad)")
    ax2.set_xlabel("t (s)")
    ax2.grid(True, alpha=0.3)
    ax2.legend(ncol=4, fontsize=7)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


# ------------------------------------------------------------------ 3D view
_PLAY_JS = """
var gd = document.getElementById('{plot_id}');
var btn = document.createElement('button');
btn.textContent = 'play';
btn.style.cssText = 'position:absolute;z-index:10;margin:8px;padding:4px 12px;';
gd.parentNode.insertBefore(btn, gd);
var timer = null;
function show(k) {
  var st = gd.layout.sliders[0].steps[k];
  Plotly.restyle(gd, st.args[0], st.args[1]);
  Plotly.relayout(gd, {'sliders[0].active': k});
}
btn.onclick = function () {
  if (timer) { clearInterval(timer); timer = null; btn.textContent = 'play'; return; }
  var n = gd.layout.sliders[0].steps.length;
  var k = gd.layout.sliders[0].active || 0;
  if (k >= n - 1) { k = -1; }
  btn.textContent = 'pause';
  timer = setInterval(function () {
    k += 1;
    if (k >= n) { clearInterval(timer); timer = null; btn.textContent = 'play'; return; }
    show(k);
  }, 80);
};
"""


def _mesh_xyz(v: np.ndarray, f: np.ndarray) -> dict[str, np.ndarray]:
    """Vertices (V, 3) and triangles (F, 3) as plotly ``Mesh3d`` keyword arguments."""
    return dict(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2])


def _robot_mesh(robot: Any, q: np.ndarray, unit: tuple) -> tuple[np.ndarray, np.ndarray]:
    v0, f0 = unit
    c, r, _ = robot.link_spheres(q)
    v = (c[:, None, :] + r[:, None, None] * v0[None]).reshape(-1, 3)
    f = (f0[None] + len(v0) * np.arange(len(c))[:, None, None]).reshape(-1, 3)
    return v, f


def scene_html(
    robot: Any,
    scene: Any,
    traj: Any,
    path: str | Path,
    *,
    clearance: float | None = None,
    key_frames: int = 4,
    slider_steps: int = 40,
    title: str | None = None,
) -> Path:
    """A self-contained HTML 3D view (plotly): obstacles as meshes, the planned
    end-effector path and the HEVC path, the robot's collision spheres at
    ``key_frames`` times (faint) and one robot driven by a time slider (and a
    play button)."""
    import plotly.graph_objects as go

    data: list[Any] = []
    objs = list(scene.objects()) if scene is not None else []
    for i, o in enumerate(objs):
        v, f = object_mesh(o)
        nm = _name(o, i)
        ext = v.max(axis=0) - v.min(axis=0)
        floor = bool(max(ext[0], ext[1]) > 1.0 and ext[2] < 0.1)  # a table top or a floor
        data.append(
            go.Mesh3d(
                **_mesh_xyz(v, f),
                color="#c8b89a" if floor else "#8c8c8c",
                opacity=0.35 if floor else 0.55,
                flatshading=True,
                name=nm,
                legendgroup="obstacles",
                legendgrouptitle_text="obstacles" if i == 0 else None,
                showlegend=True,
                hovertemplate=f"{nm}<extra></extra>",
            )
        )
    ee = np.asarray(traj.ee_path)
    sp = np.asarray(traj.search_path)
    data.append(
        go.Scatter3d(
            x=sp[:, 0],
            y=sp[:, 1],
            z=sp[:, 2],
            mode="lines+markers",
            line=dict(color="orange", width=5, dash="dash"),
            marker=dict(size=2.5, color="orange"),
            name=f"HEVC path ({len(sp)} waypoints)",
        )
    )
    data.append(
        go.Scatter3d(
            x=ee[:, 0],
            y=ee[:, 1],
            z=ee[:, 2],
            mode="lines",
            line=dict(color="royalblue", width=7),
            name="planned end-effector path",
        )
    )
    data.append(
        go.Scatter3d(
            x=[ee[0, 0], ee[-1, 0]],
            y=[ee[0, 1], ee[-1, 1]],
            z=[ee[0, 2], ee[-1, 2]],
            mode="markers+text",
            marker=dict(size=5, color=["green", "red"]),
            text=["start", "goal"],
            name="start / goal",
        )
    )
    unit = _uv_sphere(5, 8)
    n = len(traj.t)
    for k, idx in enumerate(
        np.unique(np.linspace(0, n - 1, max(2, key_frames)).round().astype(int))
    ):
        v, f = _robot_mesh(robot, traj.q[idx], unit)
        data.append(
            go.Mesh3d(
                **_mesh_xyz(v, f),
                color="#5b8cc9",
                opacity=0.18,
                name=f"spheres t = {traj.t[idx]:.2f} s",
                legendgroup="keyframes",
                legendgrouptitle_text="robot at key frames" if k == 0 else None,
                showlegend=True,
                hoverinfo="skip",
            )
        )
    steps_idx = np.unique(np.linspace(0, n - 1, max(2, slider_steps)).round().astype(int))
    v, f = _robot_mesh(robot, traj.q[0], unit)
    i_robot = len(data)
    data.append(
        go.Mesh3d(
            **_mesh_xyz(v, f),
            color="#1f5fbf",
            opacity=0.7,
            flatshading=True,
            name="robot (time slider)",
            hoverinfo="skip",
        )
    )
    i_marker = len(data)
    data.append(
        go.Scatter3d(
            x=[ee[0, 0]],
            y=[ee[0, 1]],
            z=[ee[0, 2]],
            mode="markers",
            marker=dict(size=6, color="black", symbol="diamond"),
            name="end effector (slider)",
        )
    )
    ee_t = np.empty((len(steps_idx), 3))
    steps = []
    for s, idx in enumerate(steps_idx):
        v, _ = _robot_mesh(robot, traj.q[idx], unit)
        ee_t[s] = robot.fk(traj.q[idx])[:3, 3]
        vr = np.round(v, 4)
        steps.append(
            dict(
                method="restyle",
                label=f"{traj.t[idx]:.2f}",
                args=[
                    {
                        "x": [vr[:, 0].tolist(), [float(ee_t[s, 0])]],
                        "y": [vr[:, 1].tolist(), [float(ee_t[s, 1])]],
                        "z": [vr[:, 2].tolist(), [float(ee_t[s, 2])]],
                    },
                    [i_robot, i_marker],
                ],
            )
        )
    ttl = title or "hevc-otpa plan"
    if clearance is not None:
        ttl += f" — margin Δ = {1e3 * clearance:.0f} mm, duration {traj.duration:.2f} s"
    fig = go.Figure(data=data)
    fig.update_layout(
        title=dict(text=ttl, x=0.5),
        scene=dict(
            aspectmode="data",
            xaxis_title="x (m)",
            yaxis_title="y (m)",
            zaxis_title="z (m)",
            camera=dict(eye=dict(x=-1.2, y=-1.6, z=0.9)),
        ),
        legend=dict(groupclick="toggleitem", itemsizing="constant"),
        margin=dict(l=0, r=0, t=40, b=0),
        sliders=[
            dict(
                active=0,
                currentvalue=dict(prefix="t = ", suffix=" s"),
                pad=dict(t=10),
                steps=steps,
            )
        ],
    )
    out = Path(path)
    fig.write_html(out, include_plotlyjs=True, full_html=True, post_script=_PLAY_JS)
    return out


# ------------------------------------------------------------------ everything
def write_outputs(
    out: str | Path,
    robot: Any,
    scene: Any,
    traj: Any,
    tracking: Any,
    rep: dict[str, Any],
    *,
    clearance_planned: np.ndarray | None = None,
    clearance_tracked: np.ndarray | None = None,
    html: bool = True,
    title: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write ``report.json``, ``trajectory.csv``, ``joint_trajectory.json``,
    the PNG plots and (``html=True``) ``scene.html`` into ``out``; returns the paths."""
    say = progress or (lambda s: None)
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    delta = float(rep["task"]["clearance"])
    grid = traj.grid
    world = getattr(traj, "world", grid)
    cl = clearance_series(robot, world, traj.q) if clearance_planned is None else clearance_planned
    cl_tr = clearance_tracked
    if cl_tr is None and tracking is not None:
        cl_tr = clearance_series(robot, grid, tracking.q)
    files = []
    say("writing trajectory.csv, joint_trajectory.json")
    traj.to_csv(d / "trajectory.csv")
    files.append(d / "trajectory.csv")
    (d / "joint_trajectory.json").write_text(json.dumps(traj.to_joint_trajectory()))
    files.append(d / "joint_trajectory.json")
    say("plotting joints, clearance, end-effector path, tracking")
    files.append(plot_joint_limits(traj, d / "joints_vs_limits.png"))
    files.append(plot_joint_values(traj, d / "joint_values.png"))
    files.append(
        plot_clearance(
            traj.t,
            cl,
            delta,
            d / "clearance.png",
            t_tracked=None if tracking is None else tracking.t,
            clearance_tracked=cl_tr,
        )
    )
    files.append(plot_ee_path(robot, scene, traj, d / "ee_path.png", tracking=tracking))
    if tracking is not None:
        files.append(plot_tracking(tracking, robot.joint_names, d / "tracking.png"))
    if html:
        say("writing the 3D view scene.html")
        files.append(scene_html(robot, scene, traj, d / "scene.html", clearance=delta, title=title))
    rep = dict(rep)
    rep["files"] = [f.name for f in files] + ["report.json"]
    (d / "report.json").write_text(json.dumps(_jsonable(rep), indent=1))
    files.append(d / "report.json")
    return files

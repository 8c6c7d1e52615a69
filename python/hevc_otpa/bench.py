"""The package's own benchmarks: ``hevc-otpa bench SUITE [--quick]``.

Every suite measures ours against a baseline *in the same process*, reports
medians and ratios as a markdown table, and writes ``<out>/<suite>.md``,
``<out>/<suite>.json`` and a PNG plot. Absolute times drift on shared
machines; the ratios are the figures to quote.

Suites
------
``edt``        ``ho.edt`` vs scipy and the ``edt`` package (seung-lab, parallel=2)
               on a 1024² street grid and a 256³ random grid (10% occupied).
``search``     A*, Theta*, Lazy Theta* (Rust) vs ``pyastar2d`` and the pure-Python
               reference planners on the 100 longest queries of a 512 street map.
``plan-many``  ``plan_many`` (all cores) vs a serial loop of single queries.
``street``     every query of the street maps: A* against the ``.scen`` optimum,
               any-angle planners not longer than it.
``hevc``       HEVC vs A*, Theta* (and visgraph at Δ = 0) on 1,020 street queries
               and 300 per density on generated maps, Δ = 0 and 1 cell.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from . import maps
from .grid import OccupancyGrid, edt

__all__ = ["SUITES", "main", "mbm_report", "mbm_summary", "motionbenchmaker"]


def _median_time(fn: Callable[[], object], runs: int) -> tuple[float, object]:
    out = fn()  # warm-up, also the value checked for accuracy
    ts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def _table(rows: list[dict], cols: list[str]) -> str:
    def fmt(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(r.get(c, "")) for c in cols) + " |" for r in rows]
    return "\n".join(lines)


def _progress(iterable, desc: str, total: int | None = None):
    from tqdm import tqdm

    return tqdm(iterable, desc=desc, total=total, leave=False, disable=None)


def _bar_plot(
    path: Path, title: str, labels: list[str], series: dict[str, list[float]], ylabel: str
):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.2))
    x = np.arange(len(labels))
    width = 0.8 / max(1, len(series))
    for k, (name, vals) in enumerate(series.items()):
        vals = [np.nan if v is None else v for v in vals]
        ax.bar(x + (k - (len(series) - 1) / 2) * width, vals, width, label=name)
    ax.set_xticks(x, labels)
    ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend()
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------- edt
def _street_1024() -> np.ndarray:
    occ = maps.load_movingai(maps.street_map("Berlin_0_512")[0])
    return np.ascontiguousarray(np.repeat(np.repeat(occ, 2, axis=0), 2, axis=1))


def bench_edt(quick: bool, out: Path) -> str:
    """EDT: ours vs scipy vs the ``edt`` package on the same grids."""
    from scipy import ndimage

    try:
        import edt as seung
    except ImportError:
        seung = None
    grids = [
        ("street 1024²", _street_1024(), (1.0, 1.0), 3 if quick else 7),
        (
            "random 256³ 10%",
            np.random.default_rng(42).random((256,) * 3) < 0.1,
            (1.0,) * 3,
            1 if quick else 3,
        ),
    ]
    if quick:
        grids[1] = (
            "random 128³ 10%",
            np.random.default_rng(42).random((128,) * 3) < 0.1,
            (1.0,) * 3,
            3,
        )
    rows = []
    for name, occ, samp, runs in _progress(grids, "edt"):
        free = ~occ
        t_ours, ours = _median_time(lambda occ=occ, samp=samp: edt(occ, samp), runs)
        t_sc, ref = _median_time(
            lambda free=free, samp=samp: ndimage.distance_transform_edt(free, sampling=samp), runs
        )
        row = {
            "grid": name,
            "ours_ms": 1e3 * t_ours,
            "scipy_ms": 1e3 * t_sc,
            "scipy/ours": t_sc / t_ours,
            "max_err_vs_scipy": float(np.max(np.abs(ours - ref))),
        }
        if seung is not None:
            t_e, _ = _median_time(
                lambda free=free, samp=samp: seung.edt(free, anisotropy=samp, parallel=2), runs
            )
            row.update({"edt_pkg_ms": 1e3 * t_e, "edt_pkg/ours": t_e / t_ours})
        rows.append(row)
    _bar_plot(
        out / "edt.png",
        "Euclidean distance transform (median, log scale)",
        [r["grid"] for r in rows],
        {
            "ours (f64, exact)": [r["ours_ms"] for r in rows],
            "scipy": [r["scipy_ms"] for r in rows],
            "edt pkg (f32, parallel=2)": [r.get("edt_pkg_ms") for r in rows],
        },
        "ms",
    )
    _save(out, "edt", rows)
    return _table(
        rows,
        [
            "grid",
            "ours_ms",
            "scipy_ms",
            "edt_pkg_ms",
            "scipy/ours",
            "edt_pkg/ours",
            "max_err_vs_scipy",
        ],
    )


# ------------------------------------------------------------------ search
def _longest(name: str, n: int):
    m, s = maps.street_map(name)
    g = OccupancyGrid.from_movingai(m)
    sc = sorted(maps.load_scen(s), key=lambda q: -q.optimal)[:n]
    return g, sc


def bench_search(quick: bool, out: Path, map_name: str = "Berlin_0_512") -> str:
    """Grid searches on the longest queries of a 512 street map, interleaved per query."""
    from . import reference

    try:
        import pyastar2d
    except ImportError:
        pyastar2d = None
    n = 20 if quick else 100
    n_ref_theta = 3 if quick else 8
    g, sc = _longest(map_name, n)
    core = g._core
    weights = np.where(g.occupied, np.inf, 1.0).astype(np.float32)
    times: dict[str, list[float]] = {}
    expansions: dict[str, list[int]] = {}

    def timed(key, fn):
        t0 = time.perf_counter()
        r = fn()
        times.setdefault(key, []).append(time.perf_counter() - t0)
        return r

    for i, q in enumerate(_progress(sc, "search")):
        a = [q.start[0] + 0.5, q.start[1] + 0.5]
        b = [q.goal[0] + 0.5, q.goal[1] + 0.5]
        for m in ("astar", "theta*", "lazy-theta*"):
            r = timed(m, lambda m=m, a=a, b=b: core.plan(m, a, b, 0.0))
            expansions.setdefault(m, []).append(r[1])
        if pyastar2d is not None:
            timed(
                "pyastar2d",
                lambda q=q: pyastar2d.astar_path(weights, q.start, q.goal, allow_diagonal=True),
            )
        r = timed("reference astar", lambda a=a, b=b: reference.astar(g, a, b))
        expansions.setdefault("reference astar", []).append(r.nodes_expanded)
        if i < n_ref_theta:
            timed("reference theta*", lambda a=a, b=b: reference.theta_star(g, a, b))
    med = {k: statistics.median(v) for k, v in times.items()}
    # ratios on the same queries
    rows = []
    for k, v in times.items():
        row = {"method": k, "queries": len(v), "median_ms": 1e3 * med[k]}
        if k in expansions:
            row["median_expanded"] = int(statistics.median(expansions[k]))
        rows.append(row)
    ratios = {
        "pyastar2d / ours A*": (med.get("pyastar2d", np.nan) / med["astar"]),
        "reference A* / ours A*": med["reference astar"] / med["astar"],
        "reference Theta* / ours Theta* (first queries)": (
            statistics.median(times["reference theta*"])
            / statistics.median(times["theta*"][:n_ref_theta])
        ),
    }
    _bar_plot(
        out / "search.png",
        f"{map_name}: {n} longest queries (median per query)",
        [r["method"] for r in rows],
        {"median ms": [r["median_ms"] for r in rows]},
        "ms",
    )
    _save(out, "search", {"rows": rows, "ratios": ratios, "map": map_name})
    text = _table(rows, ["method", "queries", "median_ms", "median_expanded"])
    text += "\n\n" + "\n".join(f"- {k}: **{v:.2f}×**" for k, v in ratios.items())
    return text


# --------------------------------------------------------------- plan-many
def bench_plan_many(quick: bool, out: Path, map_name: str = "Berlin_0_512") -> str:
    """Throughput of plan_many (all cores) against a serial loop of the same queries."""
    from ._core import num_threads

    m, s = maps.street_map(map_name)
    g = OccupancyGrid.from_movingai(m)
    sc = maps.load_scen(s)[:: 20 if quick else 5]
    starts = np.array([[q.start[0] + 0.5, q.start[1] + 0.5] for q in sc])
    goals = np.array([[q.goal[0] + 0.5, q.goal[1] + 0.5] for q in sc])
    rows = []
    for method in ("astar", "theta*"):
        if method == "theta*":
            starts_m, goals_m = starts[::4], goals[::4]
        else:
            starts_m, goals_m = starts, goals
        reps = []
        for _ in range(3):
            t0 = time.perf_counter()
            for a, b in zip(starts_m, goals_m, strict=True):
                g._core.plan(method, list(a), list(b), 0.0)
            t_serial = time.perf_counter() - t0
            t0 = time.perf_counter()
            g._core.plan_many(method, starts_m, goals_m, 0.0)
            t_par = time.perf_counter() - t0
            reps.append((t_serial, t_par))
        ts = statistics.median(r[0] for r in reps)
        tp = statistics.median(r[1] for r in reps)
        rows.append(
            {
                "method": method,
                "queries": len(starts_m),
                "threads": num_threads(),
                "serial_q_per_s": len(starts_m) / ts,
                "plan_many_q_per_s": len(starts_m) / tp,
                "speedup": ts / tp,
            }
        )
    _save(out, "plan-many", rows)
    return _table(
        rows, ["method", "queries", "threads", "serial_q_per_s", "plan_many_q_per_s", "speedup"]
    )


# ------------------------------------------------------------------ street
def bench_street(quick: bool, out: Path) -> str:
    """Conformance sweep over every street query (the figures of the core issue)."""
    rows = []
    exceptions = []
    for size, every in ((256, 10 if quick else 1), (512, 100 if quick else 13)):
        tot = {
            "maps": size,
            "queries": 0,
            "astar_mismatch": 0,
            "theta*_longer": 0,
            "lazy-theta*_longer": 0,
            "theta*/optimum": [],
            "lazy-theta*/optimum": [],
        }
        for path in _progress(maps.street_maps(size), f"street {size}"):
            g = OccupancyGrid.from_movingai(path)
            sc = maps.load_scen(path.with_name(path.name + ".scen"))[::every]
            starts = np.array([[q.start[0] + 0.5, q.start[1] + 0.5] for q in sc])
            goals = np.array([[q.goal[0] + 0.5, q.goal[1] + 0.5] for q in sc])
            opt = np.array([q.optimal for q in sc])
            tot["queries"] += len(sc)
            for method in ("astar", "theta*", "lazy-theta*"):
                res = g._core.plan_many(method, starts, goals, 0.0)
                lengths = np.array(
                    [np.linalg.norm(np.diff(r[0], axis=0), axis=1).sum() for r in res]
                )
                if method == "astar":
                    bad = np.abs(lengths - opt) > 1e-6
                    tot["astar_mismatch"] += int(bad.sum())
                else:
                    bad = lengths > opt + 1e-6
                    tot[f"{method}_longer"] += int(bad.sum())
                    tot[f"{method}/optimum"].extend((lengths / np.maximum(opt, 1e-12)).tolist())
                for k in np.flatnonzero(bad):
                    exceptions.append(f"{path.stem} {sc[k]} {method} {lengths[k]:.9f}")
        for m in ("theta*", "lazy-theta*"):
            r = tot.pop(f"{m}/optimum")
            tot[f"mean {m}/optimum"] = float(np.mean(r))
        rows.append(tot)
    _save(out, "street", {"rows": rows, "exceptions": exceptions})
    text = _table(
        rows,
        [
            "maps",
            "queries",
            "astar_mismatch",
            "theta*_longer",
            "lazy-theta*_longer",
            "mean theta*/optimum",
            "mean lazy-theta*/optimum",
        ],
    )
    if exceptions:
        text += "\n\nExceptions:\n" + "\n".join(f"- {e}" for e in exceptions[:50])
    return text


# -------------------------------------------------------------------- hevc
def _street_sample(per_map: int, delta: float):
    """``per_map`` queries per 512 street map, evenly spread over the .scen
    file (so every difficulty bucket is represented), ends with D ≥ delta."""
    for path in maps.street_maps(512):
        g = OccupancyGrid.from_movingai(path)
        sc = maps.load_scen(path.with_name(path.name + ".scen"))
        pts = np.array([[c[0] + 0.5, c[1] + 0.5] for q in sc for c in (q.start, q.goal)])
        d = g.clearance(pts)
        ok = [i for i in range(len(sc)) if min(d[2 * i], d[2 * i + 1]) >= delta]
        pick = [ok[int(k)] for k in np.linspace(0, len(ok) - 1, per_map)]
        yield path.stem, g, [(pts[2 * i], pts[2 * i + 1]) for i in pick]


def _generated_sample(density: str, maps_n: int, per_map: int, delta: float, seed: int):
    for k in range(maps_n):
        g = OccupancyGrid(maps.random_map(density, (256, 256), seed=seed + k), 1.0)
        st, go = maps.random_queries(g, per_map, clearance=max(delta, 0.5), seed=seed + k)
        yield f"{density}-{k}", g, list(zip(st, go, strict=True))


def bench_hevc(quick: bool, out: Path) -> str:
    """HEVC against A*, Theta* (and the exact visgraph at Δ = 0) on the same queries."""
    methods = ["astar", "theta*", "hevc"]
    per_map = 4 if quick else 34
    gen_maps, gen_per = (2, 10) if quick else (10, 30)
    rows, records = [], []
    workloads = [("street-512", lambda d: _street_sample(per_map, d))] + [
        (dens, lambda d, dens=dens: _generated_sample(dens, gen_maps, gen_per, d, 100))
        for dens in ("sparse", "moderate", "dense")
    ]
    for name, make in workloads:
        for delta in (0.0, 1.0):
            ms = methods + (["visgraph"] if delta == 0 else [])
            recs = []
            for _, g, qs in _progress(list(make(delta)), f"hevc {name} Δ={delta:g}"):
                for a, b in qs:
                    r = {}
                    for m in ms:
                        try:
                            path, exp, _, _, t = g._core.plan(
                                m, list(a), list(b), delta, None, 30.0
                            )
                            length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
                            r[m] = (length, exp, t)
                        except Exception as e:  # noqa: BLE001 - a failed query is a recorded outcome
                            r[m] = (type(e).__name__,)
                    recs.append(r)
            ok = [r for r in recs if all(len(r[m]) == 3 for m in ms)]

            def ratio(m, ref, k, ok=ok):
                v = np.array([r[m][k] / r[ref][k] for r in ok if r[ref][k] > 0])
                return float(np.mean(v)), float(np.median(v))

            row = {"workload": name, "Δ cells": delta, "queries": len(recs), "all solved": len(ok)}
            for ref in ("astar", "theta*"):
                row[f"len/{ref}"] = ratio("hevc", ref, 0)[0]
                row[f"exp/{ref}"] = ratio("hevc", ref, 1)[1]
                tot_h = sum(r["hevc"][2] for r in ok)
                tot_r = sum(r[ref][2] for r in ok)
                row[f"time/{ref}"] = tot_h / tot_r
            if delta == 0:
                row["len/visgraph"] = ratio("hevc", "visgraph", 0)[0]
            row["hevc median ms"] = 1e3 * float(np.median([r["hevc"][2] for r in ok]))
            row["failures"] = {m: sum(len(r[m]) != 3 for r in recs) for m in ms}
            rows.append(row)
            records.append({"workload": name, "delta": delta, "records": recs})
    _save(out, "hevc", {"rows": rows})
    cols = [
        "workload",
        "Δ cells",
        "queries",
        "all solved",
        "len/astar",
        "len/theta*",
        "len/visgraph",
        "exp/astar",
        "exp/theta*",
        "time/astar",
        "time/theta*",
        "hevc median ms",
        "failures",
    ]
    return (
        _table(rows, cols)
        + "\n\nlen/X: mean per-query length ratio; exp/X: median per-query expansion ratio;"
        " time/X: ratio of total search time; default weights."
    )


# --------------------------------------------------------------------- mbm
#: Per-problem stage keys reported by :func:`motionbenchmaker` (seconds).
MBM_STAGES = ("path", "smoothing", "retiming", "certification", "total")


def _ours(planner: str, timeout: float) -> Callable[..., dict]:
    """``plan_trajectory`` with the given joint planner, as a benchmark method."""

    def run(robot, scene, q0, qg, *, clearance: float, seed: int) -> dict:
        from .pipeline import plan_trajectory

        t0 = time.perf_counter()
        try:
            tr = plan_trajectory(
                robot, scene, q0, qg, clearance, seed=seed, planner=planner,
                joint_space_time_limit=timeout,
            )  # fmt: skip
        except Exception as e:  # noqa: BLE001 — a failure is a result here
            return {
                "ok": False,
                "error": f"{type(e).__name__}: {e}",
                "stages": {"total": time.perf_counter() - t0},
            }
        st = dict(tr.stages)
        st["path"] = st.get("search", 0.0) + st.get("ik", 0.0)
        return {
            "ok": True, "stages": st, "Q": np.asarray(tr.joint_path), "t": tr.t, "q": tr.q,
            "qd": tr.qd, "qdd": tr.qdd, "duration": float(tr.duration),
            "certified": float(tr.metrics["certified_clearance"]),
        }  # fmt: skip

    return run


def _evaluate(robot, scene, q0, qg, rec: dict, clearance: float) -> dict:
    """The checks every method's trajectory gets, whoever produced it: ends at
    rest on the requested states, limits at the samples, and the exact
    clearance on the robot's meshes at 100 Hz."""
    from .retiming import resolve_limits

    out = {"ok": rec["ok"], "error": rec.get("error", "")}
    out.update({f"{k}_s": float(rec["stages"].get(k, np.nan)) for k in MBM_STAGES})
    if not rec["ok"]:
        return out
    t, q, qd, qdd = (np.asarray(rec[k]) for k in ("t", "q", "qd", "qdd"))
    Q = np.asarray(rec["Q"])
    lim = resolve_limits(robot, torque=False)
    stride = max(1, round(0.01 / max(float(t[1] - t[0]), 1e-12)))
    Q100 = np.vstack([q[::stride], q[-1:]])
    world_d = robot.clearance_many(Q100, scene)
    safe = robot.is_safe_many(Q100, scene, clearance)
    out.update(
        duration_s=float(rec["duration"]),
        joint_length_rad=float(np.linalg.norm(np.diff(Q, axis=0), axis=1).sum()),
        waypoints=len(Q),
        min_clearance_m=float(world_d.min()),
        safe_at_100hz=bool(safe.all()),
        end_error_rad=float(max(np.abs(q[0] - q0).max(), np.abs(q[-1] - qg).max())),
        end_speed=float(max(np.abs(qd[0]).max(), np.abs(qd[-1]).max())),
        velocity_ratio=float((np.abs(qd).max(axis=0) / lim.velocity).max()),
        acceleration_ratio=float((np.abs(qdd).max(axis=0) / lim.acceleration).max()),
    )
    return out


def motionbenchmaker(
    scenarios: Any = None,
    per_scenario: int | None = None,
    *,
    clearance: float = 0.0,
    seed: int = 1,
    methods: Any = ("ours", "ompl"),
    extra_methods: dict[str, Callable[..., dict]] | None = None,
    timeout: float = 5.0,
    progress: bool = True,
) -> list[dict]:
    """Plan the bundled MotionBenchMaker problems with each method, same process.

    Parameters
    ----------
    scenarios : sequence of str, optional
        Default: every bundled scenario (:data:`hevc_otpa.motionbenchmaker.SCENARIOS`).
    per_scenario : int, optional
        The first this many problems of each (default: all 100).
    clearance : float
        Δ (m) for the methods that take one.
    methods : sequence of {"ours", "ompl"}
        ``"ours"``: ``plan_trajectory`` (Rust RRT-Connect, smoothing, retiming,
        certification); ``"ompl"``: the same pipeline with OMPL's RRT-Connect
        and simplifier on the same certified checker.
    extra_methods : dict name -> callable, optional
        ``fn(robot, scene, q0, qg, clearance=, seed=) -> dict`` with ``ok``,
        ``stages`` (s; ``path`` and ``total`` at least), and when ``ok``:
        ``Q`` (waypoints), ``t``, ``q``, ``qd``, ``qdd`` (samples), ``duration``.
    timeout : float
        Joint-space planning budget per problem, s.

    Returns
    -------
    list of dict
        One row per (problem, method): ``scenario``, ``index``, ``method``,
        ``ok``, ``error``, ``<stage>_s``, and for solved problems
        ``duration_s``, ``joint_length_rad``, ``min_clearance_m`` (exact, robot
        meshes, 100 Hz samples), ``safe_at_100hz``, ``end_error_rad``,
        ``end_speed``, ``velocity_ratio``, ``acceleration_ratio``.
    """
    from . import motionbenchmaker as mbm

    names = list(mbm.SCENARIOS if scenarios is None else scenarios)
    table = {"ours": _ours("rrt-connect", timeout), "ompl": _ours("ompl-rrt-connect", timeout)}
    unknown = set(methods) - set(table)
    if unknown:
        raise ValueError(f"unknown methods {sorted(unknown)}; built in: {sorted(table)}")
    run = {m: table[m] for m in methods}
    run.update(extra_methods or {})
    robot = mbm.robot()
    jobs = [
        (sc, i)
        for sc in names
        for i in mbm._index(sc)[: per_scenario if per_scenario is not None else None]
    ]
    rows: list[dict] = []
    bar = _progress(jobs, "MotionBenchMaker", total=len(jobs)) if progress else jobs
    for sc, i in bar:
        p = mbm.problem(sc, i)
        q0, qg = p.request.start_q(robot), p.request.goal_q(robot)
        for name, fn in run.items():
            rec = fn(robot, p.scene, q0, qg, clearance=clearance, seed=seed)
            row = {"scenario": sc, "index": i, "method": name}
            row.update(_evaluate(robot, p.scene, q0, qg, rec, clearance))
            rows.append(row)
    return rows


def _q(x: list[float], p: float) -> float:
    return float(np.percentile(x, p)) if x else float("nan")


def mbm_summary(rows: list[dict], reference: str = "ours") -> tuple[list[dict], list[dict]]:
    """Per (scenario, method) summary rows, and per-method speed-up rows
    (baseline time / ``reference`` time per problem both solved)."""
    methods = list(dict.fromkeys(r["method"] for r in rows))
    scen = list(dict.fromkeys(r["scenario"] for r in rows)) + ["all"]
    summary = []
    for sc in scen:
        for m in methods:
            rs = [r for r in rows if r["method"] == m and (sc == "all" or r["scenario"] == sc)]
            ok = [r for r in rs if r["ok"]]
            summary.append({
                "scenario": sc, "method": m, "problems": len(rs),
                "solved": f"{len(ok)}/{len(rs)}",
                "safe": sum(r["safe_at_100hz"] for r in ok),
                "path_ms": 1e3 * _q([r["path_s"] for r in ok], 50),
                "path_p95_ms": 1e3 * _q([r["path_s"] for r in ok], 95),
                "smooth_ms": 1e3 * _q([r["smoothing_s"] for r in ok], 50),
                "retime_ms": 1e3 * _q([r["retiming_s"] for r in ok], 50),
                "total_ms": 1e3 * _q([r["total_s"] for r in ok], 50),
                "total_p95_ms": 1e3 * _q([r["total_s"] for r in ok], 95),
                "duration_s": _q([r["duration_s"] for r in ok], 50),
                "length_rad": _q([r["joint_length_rad"] for r in ok], 50),
                "min_clear_mm": 1e3 * min((r["min_clearance_m"] for r in ok), default=np.nan),
            })  # fmt: skip
    ratios = []
    by = {(r["scenario"], r["index"], r["method"]): r for r in rows}
    for m in methods:
        if m == reference:
            continue
        pairs = [
            (by[k[:2] + (m,)], r)
            for k, r in by.items()
            if k[2] == reference and r["ok"] and by.get(k[:2] + (m,), {}).get("ok")
        ]
        if not pairs:
            continue
        rp = [b["path_s"] / a["path_s"] for b, a in pairs]
        rt = [b["total_s"] / a["total_s"] for b, a in pairs]
        rd = [a["duration_s"] / b["duration_s"] for b, a in pairs]
        ratios.append({
            "baseline": m, "both_solved": len(pairs),
            "path_speedup_median": _q(rp, 50), "path_speedup_p5": _q(rp, 5),
            "total_speedup_median": _q(rt, 50), "total_speedup_p5": _q(rt, 5),
            "duration_ours_over_baseline_median": _q(rd, 50),
        })  # fmt: skip
    return summary, ratios


def mbm_plots(rows: list[dict], out: Path, stem: str = "mbm") -> list[Path]:
    """Success and median total time per scenario, and the distribution of
    total times (CDF), one line per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary, _ = mbm_summary(rows)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    x = np.arange(len(scen))
    w = 0.8 / len(methods)
    for k, m in enumerate(methods):
        s = [next(r for r in summary if r["scenario"] == sc and r["method"] == m) for sc in scen]
        solved = [int(r["solved"].split("/")[0]) / max(1, r["problems"]) for r in s]
        safe = [r["safe"] / max(1, r["problems"]) for r in s]
        off = (k - (len(methods) - 1) / 2) * w
        bars = axes[0].bar(x + off, [100 * f for f in safe], w, label=f"{m}: Δ kept")
        axes[0].bar(
            x + off, [100 * (a - b) for a, b in zip(solved, safe, strict=True)], w,
            bottom=[100 * f for f in safe], color=bars[0].get_facecolor(), alpha=0.3,
            hatch="//", label=f"{m}: returned, Δ violated",
        )  # fmt: skip
        axes[1].bar(x + off, [r["total_ms"] for r in s], w, label=m)
        tt = np.sort([1e3 * r["total_s"] for r in rows if r["method"] == m and r["ok"]])
        if tt.size:
            axes[2].plot(tt, np.arange(1, tt.size + 1) / tt.size, label=m)
    for ax, title, yl in (
        (axes[0], "problems solved (exact check at 100 Hz)", "%"),
        (axes[1], "median whole-trajectory time", "ms"),
    ):
        ax.set_xticks(x, scen, fontsize=8)
        ax.set_title(title)
        ax.set_ylabel(yl)
        ax.grid(axis="y", alpha=0.3)
    axes[1].set_yscale("log")
    axes[2].set_xscale("log")
    axes[2].set_xlabel("whole-trajectory time (ms)")
    axes[2].set_ylabel("fraction of solved problems")
    axes[2].set_title("time distribution")
    axes[2].grid(alpha=0.3)
    axes[0].set_ylim(0, 125)
    axes[0].legend(fontsize=7, loc="upper center", ncol=2)
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    path = out / f"{stem}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def mbm_report(rows: list[dict], out: Path, stem: str = "mbm") -> str:
    """Markdown tables (written with the rows as JSON and the plot)."""
    summary, ratios = mbm_summary(rows)
    cols = [
        "scenario", "method", "solved", "safe", "path_ms", "path_p95_ms", "smooth_ms",
        "retime_ms", "total_ms", "total_p95_ms", "duration_s", "length_rad", "min_clear_mm",
    ]  # fmt: skip
    text = _table(summary, cols)
    if ratios:
        text += "\n\n" + _table(ratios, list(ratios[0]))
    fails = [r for r in rows if not r["ok"]]
    if fails:
        text += "\n\nFailures:\n" + "\n".join(
            f"- {r['method']} {r['scenario']}/{r['index']:04d}: {r['error'][:160]}" for r in fails
        )
    text += (
        "\n\nTimes are medians over the solved problems (ms); `safe` counts solved "
        "trajectories whose 100 Hz samples keep Δ on the meshes (exact core); speed-ups "
        "are per-problem ratios baseline / ours on problems both solved (median and "
        "5th percentile); duration ratio ours / baseline."
    )
    _save(out, stem, rows)
    mbm_plots(rows, out, stem)
    return text


def bench_mbm(quick: bool, out: Path) -> str:
    """MotionBenchMaker: ``plan_trajectory`` vs OMPL RRT-Connect on the same checker."""
    rows = motionbenchmaker(per_scenario=3 if quick else None, timeout=2.0 if quick else 5.0)
    return mbm_report(rows, out)


SUITES: dict[str, Callable[..., str]] = {
    "hevc": bench_hevc,
    "edt": bench_edt,
    "search": bench_search,
    "plan-many": bench_plan_many,
    "street": bench_street,
    "mbm": bench_mbm,
}


def _save(out: Path, name: str, data) -> None:
    (out / f"{name}.json").write_text(json.dumps(data, indent=2, default=str))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="hevc-otpa bench", description=__doc__.split("\n")[0])
    p.add_argument("suites", nargs="*", default=["all"], help=f"any of {sorted(SUITES)} or all")
    p.add_argument("--quick", action="store_true", help="smaller workloads (for CI smoke runs)")
    p.add_argument("--out", default="bench_out", help="output directory (default: bench_out)")
    a = p.parse_args(argv)
    names = list(SUITES) if a.suites == ["all"] else a.suites
    unknown = set(names) - set(SUITES)
    if unknown:
        p.error(f"unknown suite(s) {sorted(unknown)}; choose from {sorted(SUITES)}")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        t0 = time.perf_counter()
        text = SUITES[name](a.quick, out)
        header = f"## {name}  ({time.perf_counter() - t0:.1f} s, {os.cpu_count()} CPUs)\n\n"
        (out / f"{name}.md").write_text(header + text + "\n")
        print(header + text + "\n", flush=True)
    return 0

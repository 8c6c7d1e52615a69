"""The paper's numbers and its quantitative claims, each with the rows that test it.

:data:`PAPER` holds Tables 1–3 as printed. :data:`CLAIMS` lists every
quantitative claim of the text as a relative change of one metric between
HEVC-OTPA and a baseline on *paired* rows (the same query, execution or arm
task, solved by both), or as a success-rate gap on the same episodes.
:func:`evaluate` measures each on a results table and gives a verdict:

* **exceeded** — the 95 % interval lies entirely beyond the paper's value
  (a larger improvement than claimed),
* **reproduced** — the interval contains the paper's value,
* **not reproduced** — the interval lies entirely short of it; the claim's
  ``reason`` says why where it is known.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from . import stats

__all__ = ["CLAIMS", "PAPER", "Claim", "evaluate", "paired"]

#: the paper's Tables 1–3 as printed (units in the column names)
PAPER = {
    "table1": {
        "columns": (
            "length_m",
            "nodes_expanded",
            "runtime_ms",
            "min_clearance_m",
            "precision_error_cm",
        ),
        "astar": (14.3, 1342, 62.1, 0.5, 3.4),
        "theta*": (13.1, 1210, 59.3, 0.4, 2.8),
        "rrt*": (12.8, 1056, 57.6, 0.6, 2.6),
        "hybrid-astar": (12.6, 1018, 51.2, 0.7, 2.3),
        "hevc": (11.9, 872, 44.5, 1.0, 1.9),
    },
    "table2": {
        "columns": ("curvature_mean", "curvature_var", "max_acceleration", "tracking_error_cm"),
        "astar": (0.42, 0.19, 1.8, 3.5),
        "theta*": (0.39, 0.16, 1.7, 3.1),
        "rrt*": (0.36, 0.14, 1.6, 2.7),
        "hybrid-astar": (0.33, 0.11, 1.5, 2.4),
        "hevc": (0.29, 0.08, 1.3, 1.9),
    },
    "table3": {
        "columns": ("sparse_ms", "moderate_ms", "dense_ms", "success_pct"),
        "astar": (43.2, 62.1, 91.5, 82.4),
        "theta*": (41.6, 59.3, 87.2, 85.1),
        "rrt*": (39.8, 57.6, 85.7, 87.9),
        "hybrid-astar": (37.4, 51.2, 78.6, 91.6),
        "hevc": (32.8, 44.5, 66.9, 96.8),
    },
}

_OPTIMUM = (
    "the exact any-angle optimum (visibility graph) is itself only ≈ 5 % shorter than the "
    "octile optimum that A* returns on these maps, and Theta* is within ≈ 0.5 % of it "
    "(`hevc-otpa bench hevc`), so no planner can be 17 % shorter than an optimal A* or "
    "10 % shorter than Theta*; the paper's baselines must have been far from optimal"
)
_MARGIN = (
    "every planner here enforces the same certified margin Δ, so every path's minimum "
    "clearance is ≥ Δ and close to it: clearance is a constraint shared by all methods, "
    "not an advantage of HEVC (the paper's baselines apparently ran without the margin)"
)
_EXECUTOR = (
    "every method's path is executed by the same retiming (corner fillets within 2 cm), "
    "tracking controller and limits, so the executed motions differ only where the paths "
    "differ: against A* (an 8-connected path with many 45° corners) an any-angle path "
    "gains a lot, against Theta* (any-angle too, within ≈ 0.5 % of HEVC's length) there is "
    "little to gain and the sign of the difference is whatever the rows show"
)


@dataclass(frozen=True)
class Claim:
    """One quantitative claim: ``metric`` of HEVC vs ``baseline`` changes by
    ``paper`` (a fraction: −0.17 = 17 % less) on rows of ``kind``
    (``"success"``: a gap in success rate, in points/100)."""

    id: str
    text: str
    kind: str  # plan / execute / arm / episode
    metric: str
    baseline: str
    paper: float
    reason: str = ""
    where: str = ""  # a filter: "delta>0" (Δ > 0 rows only)


CLAIMS: tuple[Claim, ...] = (
    Claim("length-astar", "path length −17 % vs A*", "plan", "length_m", "astar", -0.17, _OPTIMUM),
    Claim(
        "length-theta", "path length −10 % vs Theta*", "plan", "length_m", "theta*", -0.10, _OPTIMUM
    ),
    Claim("nodes-astar", "nodes expanded −33.7 % vs A*", "plan", "nodes_expanded", "astar", -0.337),
    Claim(
        "nodes-theta",
        "nodes expanded −26.4 % vs Theta*",
        "plan",
        "nodes_expanded",
        "theta*",
        -0.264,
    ),
    Claim(
        "runtime-astar",
        "runtime −32 % vs A*",
        "plan",
        "runtime_ms",
        "astar",
        -0.32,
        "on open maps A* with the octile heuristic is nearly exact and needs ~0.1 ms, while "
        "HEVC pays ~1 µs per long certified line-of-sight check",
    ),
    Claim("runtime-theta", "runtime −28.8 % vs Theta*", "plan", "runtime_ms", "theta*", -0.288),
    Claim(
        "clearance-astar",
        "minimum clearance +100 % vs A* (1.0 vs 0.5 m)",
        "plan",
        "min_clearance_m",
        "astar",
        1.0,
        _MARGIN,
        "delta>0",
    ),
    Claim(
        "clearance-theta",
        "minimum clearance +100 % vs Theta* (text; Table 1 implies +150 %)",
        "plan",
        "min_clearance_m",
        "theta*",
        1.0,
        _MARGIN,
        "delta>0",
    ),
    Claim(
        "curvvar-astar",
        "curvature variance −41 % vs A*",
        "execute",
        "curvature_var",
        "astar",
        -0.41,
        _EXECUTOR,
    ),
    Claim(
        "curvvar-theta",
        "curvature variance −29 % vs Theta*",
        "execute",
        "curvature_var",
        "theta*",
        -0.29,
        _EXECUTOR,
    ),
    Claim(
        "tracking-astar",
        "tracking error −42 % vs A*",
        "execute",
        "tracking_error_cm",
        "astar",
        -0.42,
        _EXECUTOR,
    ),
    Claim(
        "tracking-theta",
        "tracking error −31 % vs Theta*",
        "execute",
        "tracking_error_cm",
        "theta*",
        -0.31,
        _EXECUTOR,
    ),
    Claim("energy-astar", "energy −22 % vs A*", "execute", "energy_j", "astar", -0.22, _EXECUTOR),
    Claim(
        "energy-theta", "energy −16 % vs Theta*", "execute", "energy_j", "theta*", -0.16, _EXECUTOR
    ),
    Claim(
        "cycle-astar",
        "cycle time −27 % vs A*",
        "execute",
        "cycle_time_s",
        "astar",
        -0.27,
        "cycle time is bounded below by path length / v_max: with paths only ≈ 5 % shorter "
        "than A*'s, 27 % less time is out of reach for the same robot and limits",
    ),
    Claim(
        "cycle-theta",
        "cycle time −18 % vs Theta*",
        "execute",
        "cycle_time_s",
        "theta*",
        -0.18,
        "HEVC's and Theta*'s paths are within ≈ 0.5 % of each other in length",
    ),
    *(
        Claim(
            f"arm-{metric.split('_')[0]}-{b.rstrip('*')}",
            f"arm: {what} {100 * paper:+.0f} % vs {'A*' if b == 'astar' else 'Theta*'}".replace(
                "-", "−"
            ),
            "arm",
            metric,
            b,
            paper,
            "the arm's end-effector path goes through the same IK, smoothing QP "
            "(min ∫‖θ''‖², which reshapes the joint path whatever the search returned) and "
            "TOPP-RA retiming for every planner, so the search's path shape is mostly smoothed "
            "away",
        )
        for metric, what, pa_, pt in (
            ("curvature_var", "curvature variance", -0.41, -0.29),
            ("tracking_error_cm", "tracking error", -0.42, -0.31),
            ("energy_j", "energy", -0.22, -0.16),
            ("cycle_time_s", "cycle time", -0.27, -0.18),
        )
        for b, paper in (("astar", pa_), ("theta*", pt))
    ),
    *(
        Claim(
            f"success-{b}",
            f"success {PAPER['table3']['hevc'][3]} % vs {PAPER['table3'][b][3]} % ({b})",
            "episode",
            "success",
            b,
            (PAPER["table3"]["hevc"][3] - PAPER["table3"][b][3]) / 100,
            "the gap depends on the baselines' executors: here every planner gets the same "
            "executor (monitoring, replanning, emergency manoeuvres), so the planners differ "
            "only in the paths they return",
        )
        for b in ("astar", "theta*", "rrt*", "hybrid-astar")
    ),
)

_KEYS = {
    "plan": ("workload", "map_id", "seed", "delta_m"),
    "execute": ("workload", "seed"),
    "episode": ("workload", "seed"),
    "arm": ("seed",),
}


def _ok(kind: str) -> str:
    return "solved" if kind == "plan" else "success"


def paired(table: pa.Table, kind: str, metric: str, a: str, b: str, where: str = ""):
    """The values of ``metric`` for methods ``a`` and ``b`` on the rows of
    ``kind`` both completed (success: on every episode) → (va, vb) arrays."""
    rows = [r for r in table.to_pylist() if r["kind"] == kind and r["config"] == ""]
    if where == "delta>0":
        rows = [r for r in rows if r["delta_m"] > 0]
    keys = _KEYS[kind]
    ok = _ok(kind)

    def index(method):
        out = {}
        for r in rows:
            if r["method"] != method:
                continue
            if metric == "success":
                out[tuple(r[k] for k in keys)] = float(bool(r["success"]))
            elif r[ok] and r[metric] is not None:
                out[tuple(r[k] for k in keys)] = float(r[metric])
        return out

    ia, ib = index(a), index(b)
    common = sorted(set(ia) & set(ib))
    return np.array([ia[k] for k in common]), np.array([ib[k] for k in common])


def verdict(paper: float, lo: float, hi: float) -> str:
    """Compare the paper's relative change with a 95 % interval (module docstring)."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "not measured"
    if lo <= paper <= hi:
        return "reproduced"
    improvement_beyond = hi < paper if paper < 0 else lo > paper
    return "exceeded" if improvement_beyond else "not reproduced"


def evaluate(table: pa.Table) -> list[dict]:
    """Every claim of :data:`CLAIMS` measured on ``table`` → a list of dicts
    (claim, paper, measured, lo, hi, n, verdict, reason)."""
    out = []
    for c in CLAIMS:
        y, x = paired(table, c.kind, c.metric, "hevc", c.baseline, c.where)
        if c.metric == "success":
            m, lo, hi = stats.paired_diff(y, x)
        else:
            m, lo, hi = stats.ratio_change(y, x)
        v = verdict(c.paper, lo, hi) if len(x) else "not measured"
        out.append(
            {
                "id": c.id,
                "claim": c.text,
                "kind": c.kind,
                "metric": c.metric,
                "baseline": c.baseline,
                "paper": c.paper,
                "measured": m,
                "lo": lo,
                "hi": hi,
                "n": int(len(x)),
                "verdict": v,
                "reason": c.reason if v == "not reproduced" else "",
                "where": c.where,
            }
        )
    return out

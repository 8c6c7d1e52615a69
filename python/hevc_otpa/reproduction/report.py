"""``report.md``, ``report.html`` and the figures, computed from ``results.parquet`` alone.

Every number in the report is an aggregate of rows of the results table —
means over the rows a method completed, success rates over every episode,
and the claims' paired comparisons (:mod:`hevc_otpa.reproduction.claims`) —
so anyone can recompute it from the Parquet file.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
import pyarrow as pa

from ..metrics import METRICS
from . import stats
from .claims import PAPER, evaluate
from .workloads import ARM_METHODS, DENSITIES, LABELS, METHODS

__all__ = ["build", "success_table", "summary"]


def _f(x, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    if isinstance(x, (int, np.integer)):
        return f"{int(x):,}"
    ax = abs(x)
    if ax != 0 and (ax < 10 ** (-digits) or ax >= 1e5):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}" if ax >= 1 else f"{x:.{digits}f}"


def _pct(x) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{100 * x:.1f} %"


def _mean(vals) -> float:
    v = [float(x) for x in vals if x is not None]
    return float(np.mean(v)) if v else math.nan


def _median(vals) -> float:
    v = [float(x) for x in vals if x is not None]
    return float(np.median(v)) if v else math.nan


def _unit(claim: dict) -> str:
    return "points" if claim["metric"] == "success" else "%"


def _workers(w) -> str:
    if w == 0:
        return "serial, one process"
    if w == "scheduler":
        return "a Dask scheduler"
    return f"Dask LocalCluster, {w} worker processes"


def _rows(table: pa.Table) -> list[dict]:
    return [r for r in table.to_pylist() if r["config"] == ""]


def _select(rows, **kw):
    return [r for r in rows if all(r[k] == v for k, v in kw.items())]


# ----------------------------------------------------------------- tables


def table1(rows) -> list[tuple[str, list[str], list[list[str]]]]:
    """Blocks of Table 1, one per (workload, Δ)."""
    blocks = []
    plan = _select(rows, kind="plan")
    execute = _select(rows, kind="execute")
    for w in ("street", *DENSITIES):
        deltas = sorted({r["delta_m"] for r in plan if r["workload"] == w})
        for d in deltas:
            sel = [r for r in plan if r["workload"] == w and r["delta_m"] == d]
            if not sel:
                continue
            base = {
                (r["map_id"], r["seed"]): r["length_m"]
                for r in sel
                if r["method"] == "astar" and r["solved"]
            }
            body = []
            for m in METHODS:
                rs = [r for r in sel if r["method"] == m]
                ok = [r for r in rs if r["solved"]]
                ratio = [
                    r["length_m"] / base[(r["map_id"], r["seed"])]
                    for r in ok
                    if (r["map_id"], r["seed"]) in base
                ]
                ex = [r for r in execute if r["workload"] == w and r["method"] == m]
                prec = _mean(r["precision_error_cm"] for r in ex if r["success"])
                body.append(
                    [
                        LABELS[m],
                        f"{len(ok)}/{len(rs)}",
                        _f(_mean(r["length_m"] for r in ok)),
                        _f(_mean(ratio), 4),
                        _f(_mean(r["nodes_expanded"] for r in ok), 4),
                        _f(_mean(r["runtime_ms"] for r in ok)),
                        _f(_median(r["runtime_ms"] for r in ok)),
                        _f(min((r["min_clearance_m"] for r in ok), default=math.nan)),
                        _f(_mean(r["min_clearance_m"] for r in ok)),
                        _f(prec) if w != "street" else "—",
                    ]
                )
            head = [
                "method",
                "solved",
                "length (m)",
                "length / A*",
                "nodes expanded",
                "runtime mean (ms)",
                "runtime median (ms)",
                "min clearance, min (m)",
                "min clearance, mean (m)",
                "precision error (cm)",
            ]
            blocks.append((f"{w}, Δ = {d:g} m", head, body))
    return blocks


def table2(rows, kind: str) -> list[tuple[str, list[str], list[list[str]]]]:
    """Table 2 blocks: per density for the disc robot, one for the arm."""
    cols = ["curvature_mean", "curvature_var", "max_acceleration", "tracking_error_cm"]
    extra = ["precision_error_cm", "energy_j", "cycle_time_s"]
    blocks = []
    groups = DENSITIES if kind == "execute" else ("lab-bench",)
    methods = METHODS if kind == "execute" else ARM_METHODS
    for w in groups:
        sel = _select(rows, kind=kind, workload=w)
        if not sel:
            continue
        body = []
        for m in methods:
            rs = [r for r in sel if r["method"] == m]
            ok = [r for r in rs if r["success"]]
            body.append(
                [LABELS[m], f"{len(ok)}/{len(rs)}"]
                + [_f(_mean(r[c] for r in ok)) for c in cols]
                + [_f(_mean(r[c] for r in ok)) for c in (extra if kind == "execute" else extra[1:])]
            )
        head = ["method", "completed"] + [f"{c} ({METRICS[c].unit})" for c in cols]
        head += [f"{c} ({METRICS[c].unit})" for c in (extra if kind == "execute" else extra[1:])]
        blocks.append((w, head, body))
    return blocks


def success_table(rows) -> dict:
    """Success per (method, density) and overall: {(m, d): dict(n, k, p, lo, hi, coll, tout)}."""
    eps = _select(rows, kind="episode")
    out = {}
    for m in METHODS:
        for d in (*DENSITIES, "all"):
            rs = [r for r in eps if r["method"] == m and (d == "all" or r["workload"] == d)]
            if not rs:
                continue
            k = sum(bool(r["success"]) for r in rs)
            p, lo, hi = stats.wilson(k, len(rs))
            out[(m, d)] = {
                "n": len(rs),
                "k": k,
                "p": p,
                "lo": lo,
                "hi": hi,
                "collisions": sum(bool(r["collision"]) for r in rs),
                "timeouts": sum(r["reason"] == "timeout" for r in rs),
                "limit_hits": sum(int(r["limit_hits"] or 0) for r in rs),
                "min_clearance": min(r["min_clearance_m"] for r in rs),
                "plan_median_ms": _median(r["plan_median_ms"] for r in rs),
            }
    return out


def table3(rows) -> tuple[list, list]:
    """(runtime rows per density, success rows)."""
    plan = _select(rows, kind="plan")
    rt = []
    for m in METHODS:
        line = [LABELS[m]]
        for d in DENSITIES:
            ok = [r for r in plan if r["method"] == m and r["workload"] == d and r["solved"]]
            paper = PAPER["table3"][m][DENSITIES.index(d)]
            line.append(f"{_f(_mean(r['runtime_ms'] for r in ok))} ({paper})")
        rt.append(line)
    st = success_table(rows)
    sr = []
    for m in METHODS:
        line = [LABELS[m]]
        for d in (*DENSITIES, "all"):
            s = st.get((m, d))
            line.append(
                "—"
                if s is None
                else f"{_pct(s['p'])} [{100 * s['lo']:.1f}, {100 * s['hi']:.1f}] "
                f"({s['collisions']} coll., {s['timeouts']} t/o, n = {s['n']})"
            )
        line.append(f"{PAPER['table3'][m][3]} %")
        sr.append(line)
    return rt, sr


def goals(rows) -> list[list[str]]:
    """The issue's goals for HEVC, each with what was measured."""
    st = success_table(rows)
    eps = _select(rows, kind="episode")
    out = []
    h = st.get(("hevc", "all"))
    if h is None:
        return out
    out.append(
        [
            "HEVC success ≥ 98 % overall",
            f"{_pct(h['p'])} [{100 * h['lo']:.1f}, {100 * h['hi']:.1f}], n = {h['n']}",
            "met" if h["p"] >= 0.98 else "not met",
        ]
    )
    out.append(
        [
            "HEVC: 0 collisions",
            f"{h['collisions']} collisions",
            "met" if h["collisions"] == 0 else "not met",
        ]
    )
    for d in DENSITIES:
        for b in METHODS[:-1]:
            ya = {
                r["seed"]: float(r["success"])
                for r in eps
                if r["method"] == "hevc" and r["workload"] == d
            }
            yb = {
                r["seed"]: float(r["success"])
                for r in eps
                if r["method"] == b and r["workload"] == d
            }
            common = sorted(set(ya) & set(yb))
            if not common:
                continue
            m, lo, hi = stats.paired_diff([ya[k] for k in common], [yb[k] for k in common])
            out.append(
                [
                    f"HEVC ahead of {LABELS[b]} beyond the CI, {d}",
                    f"{100 * m:+.1f} points [{100 * lo:+.1f}, {100 * hi:+.1f}], n = {len(common)}",
                    "met" if lo > 0 else "not met",
                ]
            )
    return out


def certified(rows) -> list[list[str]]:
    """Δ-safety of every returned path (plan rows) and execution (episode rows)."""
    out = []
    for m in METHODS:
        ok = [r for r in _select(rows, kind="plan", method=m) if r["solved"]]
        gap = min((r["min_clearance_m"] - r["delta_m"] for r in ok), default=math.nan)
        out.append([LABELS[m], str(len(ok)), _f(gap), "yes" if ok and gap >= -1e-9 else "NO"])
    return out


def energy_table(rows) -> list[list[str]]:
    """Per method: energy and cycle time of the static executions, the episodes, the arm."""
    body = []
    for m in METHODS:
        line = [LABELS[m]]
        for kind in ("execute", "episode", "arm"):
            ok = [r for r in rows if r["kind"] == kind and r["method"] == m and r["success"]]
            line += [_f(_mean(r["energy_j"] for r in ok)), _f(_mean(r["cycle_time_s"] for r in ok))]
        body.append(line)
    return body


def cpu_table(rows) -> list[list[str]]:
    """Minutes of row wall time per (kind, method)."""
    body = []
    total = {m: 0.0 for m in METHODS}
    for kind in ("plan", "execute", "arm", "episode"):
        line = [kind]
        for m in METHODS:
            t = sum(r["wall_ms"] or 0.0 for r in rows if r["kind"] == kind and r["method"] == m)
            total[m] += t
            line.append(f"{t / 6e4:.1f}")
        line.append(f"{sum(float(x) for x in line[1:]):.1f}")
        body.append(line)
    body.append(
        ["all", *[f"{total[m] / 6e4:.1f}" for m in METHODS], f"{sum(total.values()) / 6e4:.1f}"]
    )
    return body


def summary(table: pa.Table) -> dict:
    """The headline figures (README, report intro)."""
    rows = _rows(table)
    st = success_table(rows)
    claims = evaluate(table)
    return {
        "success": {f"{m}/{d}": v for (m, d), v in st.items()},
        "claims": claims,
        "goals": goals(rows),
        "rows": len(rows),
    }


# ----------------------------------------------------------------- figures


def _figures(rows, out: Path, sweep_rows) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = []
    st = success_table(rows)
    if st:
        fig, ax = plt.subplots(figsize=(8, 3.8))
        w = 0.16
        x = np.arange(len(DENSITIES) + 1)
        for k, m in enumerate(METHODS):
            vals = [st.get((m, d)) for d in (*DENSITIES, "all")]
            p = [100 * v["p"] if v else np.nan for v in vals]
            err = [
                [100 * (v["p"] - v["lo"]) if v else 0 for v in vals],
                [100 * (v["hi"] - v["p"]) if v else 0 for v in vals],
            ]
            ax.bar(x + (k - 2) * w, p, w, yerr=err, capsize=2, label=LABELS[m])
            ax.plot([x[-1] + (k - 2) * w], [PAPER["table3"][m][3]], "k_", ms=10)
        ax.set_xticks(x, [*DENSITIES, "all (— paper)"])
        lo = min((100 * v["lo"] for v in st.values()), default=0)
        ax.set_ylim(max(0, lo - 5), 100.5)
        ax.set_ylabel("success rate (%), 95 % CI")
        ax.set_title("Table 3: success under moving discs", fontsize=10)
        ax.legend(fontsize=7, ncol=5, loc="lower center")
        fig.savefig(out / "success_rate.png", dpi=120, bbox_inches="tight")
        plt.close(fig)
        figs.append(("success_rate.png", "Success rate per density with 95 % Wilson intervals"))
    plan = [r for r in rows if r["kind"] == "plan" and r["solved"]]
    if plan:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
        groups = ("street", *DENSITIES)
        x = np.arange(len(groups))
        for k, m in enumerate(METHODS):
            med = [
                _median(r["runtime_ms"] for r in plan if r["method"] == m and r["workload"] == g)
                for g in groups
            ]
            axes[0].bar(x + (k - 2) * 0.16, med, 0.16, label=LABELS[m])
        axes[0].set_yscale("log")
        axes[0].set_xticks(x, groups)
        axes[0].set_ylabel("median search time per query (ms)")
        axes[0].legend(fontsize=7)
        base = {
            (r["workload"], r["map_id"], r["seed"], r["delta_m"]): r["length_m"]
            for r in plan
            if r["method"] == "astar"
        }
        for m in METHODS[1:]:
            ratio = [
                r["length_m"] / base[(r["workload"], r["map_id"], r["seed"], r["delta_m"])]
                for r in plan
                if r["method"] == m
                and (r["workload"], r["map_id"], r["seed"], r["delta_m"]) in base
            ]
            if ratio:
                axes[1].hist(
                    ratio, bins=40, histtype="step", label=LABELS[m], color=f"C{METHODS.index(m)}"
                )
        axes[1].axvline(0.83, color="k", ls="--", lw=1, label="paper: −17 %")
        axes[1].set_xlabel("path length / A*'s on the same query")
        axes[1].legend(fontsize=7)
        fig.suptitle("Table 1: runtime and path length", fontsize=10)
        fig.savefig(out / "table1.png", dpi=120, bbox_inches="tight")
        plt.close(fig)
        figs.append(
            ("table1.png", "Search time per workload (log scale) and length relative to A*")
        )
    ex = [r for r in rows if r["kind"] == "execute" and r["success"]]
    if ex:
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
        x = np.arange(len(DENSITIES))
        for ax, c in zip(axes, ("curvature_var", "tracking_error_cm", "energy_j"), strict=True):
            for k, m in enumerate(METHODS):
                v = [
                    _mean(r[c] for r in ex if r["method"] == m and r["workload"] == d)
                    for d in DENSITIES
                ]
                ax.bar(x + (k - 2) * 0.16, v, 0.16, label=LABELS[m])
            ax.set_xticks(x, DENSITIES)
            ax.set_title(f"{c} ({METRICS[c].unit})", fontsize=9)
        axes[0].legend(fontsize=7)
        fig.suptitle("Table 2 (disc robot): the executed motion", fontsize=10)
        fig.savefig(out / "table2.png", dpi=120, bbox_inches="tight")
        plt.close(fig)
        figs.append(("table2.png", "Executed motion of the disc robot (means over completed runs)"))
    if sweep_rows:
        figs.append(_sweep_figure(sweep_rows, out, plt))
    return figs


def sweep_summary(sweep_rows) -> list[dict]:
    """Per DWA configuration: success over all its episodes (Wilson CI), collisions."""
    out = []
    for cfg in sorted({r["config"] for r in sweep_rows}):
        rs = [r for r in sweep_rows if r["config"] == cfg]
        k = sum(bool(r["success"]) for r in rs)
        p, lo, hi = stats.wilson(k, len(rs))
        out.append(
            {
                "config": cfg,
                "n": len(rs),
                "p": p,
                "lo": lo,
                "hi": hi,
                "collisions": sum(bool(r["collision"]) for r in rs),
                "timeouts": sum(r["reason"] == "timeout" for r in rs),
            }
        )
    return sorted(out, key=lambda s: -s["p"])


def _sweep_figure(sweep_rows, out: Path, plt):
    s = sweep_summary(sweep_rows)
    fig, ax = plt.subplots(figsize=(8, 0.3 * len(s) + 1.2))
    y = np.arange(len(s))[::-1]
    p = np.array([100 * v["p"] for v in s])
    ax.errorbar(
        p,
        y,
        xerr=[p - [100 * v["lo"] for v in s], [100 * v["hi"] for v in s] - p],
        fmt="o",
        capsize=2,
    )
    ax.set_yticks(y, [v["config"] or "defaults" for v in s], fontsize=6)
    ax.set_xlabel("Hybrid A*-DWA success (%), 95 % CI, tuning episodes")
    ax.set_title("DWA sweep", fontsize=10)
    fig.savefig(out / "dwa_sweep.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return (
        "dwa_sweep.png",
        "The DWA sweep on the tuning episodes (disjoint from the evaluation seeds)",
    )


# ----------------------------------------------------------------- documents


def build(results: Path, out: Path, meta: dict | None = None, sweep: Path | None = None) -> dict:
    """Write ``report.md``, ``report.html`` and the figures into ``out`` → summary dict."""
    from . import store

    out = Path(out)
    table = store.read(results)
    rows = _rows(table)
    sweep_rows = []
    if sweep is not None and Path(sweep).exists():
        sweep_rows = [r for r in store.read(sweep).to_pylist() if r["kind"] == "sweep"]
    blocks: list[tuple] = []
    meta = meta or {}
    blocks.append(("h1", "HEVC-OTPA: the paper's Tables 1–3, reproduced"))
    blocks.append(
        (
            "p",
            f"Command: `{meta.get('command', 'hevc-otpa reproduce')}`. "
            f"{len(rows):,} rows in `results.parquet` (one per query, execution, arm task or "
            "episode, with its seed); every number below is computed from those rows "
            "(`hevc_otpa.reproduction.report`). "
            + (
                f"Run time {meta['wall_s'] / 60:.1f} min over {meta.get('invocations', 1)} "
                f"invocation(s) (last: {_workers(meta.get('workers'))}). "
                if meta.get("wall_s")
                else ""
            ),
        )
    )
    blocks.append(
        (
            "p",
            "Every planner gets the same deterministic budget per call (about 60 ms here: "
            "RRT* 800 iterations, Hybrid A* 12,000 expansions, grid planners 250,000 expansions) "
            "and, for execution, the same executor and limits (`hevc_otpa.sim`). "
            "Runtimes are the planners' own search times; per-grid preprocessing "
            "(EDT, HEVC lattice) is excluded for all.",
        )
    )
    if meta.get("chunks_done", 0) < meta.get("chunks_total", 0):
        blocks.append(
            (
                "p",
                f"**Partial run: {meta['chunks_done']} of {meta['chunks_total']} chunks "
                "finished** (chunks run round robin over the workload × method cells, so "
                "every cell is sampled evenly); rerun the same command to resume.",
            )
        )
    claims = evaluate(table)
    blocks.append(("h2", "Claims and verdicts"))
    blocks.append(
        (
            "table",
            [
                "claim",
                "paper",
                "measured [95 % CI]",
                "pairs",
                "verdict",
                "why (when not reproduced)",
            ],
            [
                [
                    c["claim"],
                    f"{100 * c['paper']:+.1f} %"
                    if c["metric"] != "success"
                    else f"{100 * c['paper']:+.1f} points",
                    (
                        f"{100 * c['measured']:+.1f} {_unit(c)} "
                        f"[{100 * c['lo']:+.1f}, {100 * c['hi']:+.1f}]"
                    )
                    if c["n"]
                    else "—",
                    str(c["n"]),
                    f"**{c['verdict']}**",
                    c["reason"],
                ]
                for c in claims
            ],
        )
    )
    blocks.append(
        (
            "p",
            "Relative changes are ȳ/x̄ − 1 over pairs (the same query / execution / episode, "
            "completed by both; delta-method interval); success gaps are mean paired "
            "differences in points. Plan claims pool every plan row (street and generated maps, "
            "both Δ); clearance claims use the Δ > 0 rows; execution claims the disc robot's "
            "static executions; success claims the episodes under moving discs.",
        )
    )
    gl = goals(rows)
    if gl:
        blocks.append(("h2", "Goals for HEVC (issue 13)"))
        blocks.append(("table", ["goal", "measured", "status"], gl))
    blocks.append(("h2", "Δ-safety of every returned path"))
    blocks.append(
        ("table", ["method", "paths", "min (clearance − Δ) (m)", "all ≥ Δ"], certified(rows))
    )
    blocks.append(("h2", "Table 1: path planning"))
    blocks.append(
        (
            "table",
            ["method", *[f"{c} (paper)" for c in PAPER["table1"]["columns"]]],
            [[LABELS[m], *map(str, PAPER["table1"][m])] for m in METHODS],
        )
    )
    for title, head, body in table1(rows):
        blocks.append(("h3", title))
        blocks.append(("table", head, body))
    blocks.append(("h2", "Table 2: smoothness and dynamic feasibility"))
    blocks.append(
        (
            "table",
            ["method", *[f"{c} (paper)" for c in PAPER["table2"]["columns"]]],
            [[LABELS[m], *map(str, PAPER["table2"][m])] for m in METHODS],
        )
    )
    blocks.append(("h3", "Disc robot: every path through the same executor (no moving discs)"))
    for title, head, body in table2(rows, "execute"):
        blocks.append(("h4", title))
        blocks.append(("table", head, body))
    arm = table2(rows, "arm")
    if arm:
        blocks.append(
            ("h3", "Panda arm: `ho.plan_trajectory(..., method=m)` + `ho.track` (10 % model error)")
        )
        for _, head, body in arm:
            blocks.append(("table", head, body))
    blocks.append(("h2", "Table 3: scalability and success under moving obstacles"))
    rt, sr = table3(rows)
    blocks.append(
        ("p", "Mean search time per query on the generated maps (ms; the paper's in brackets):")
    )
    blocks.append(("table", ["method", *DENSITIES], rt))
    blocks.append(("p", "Success under four moving discs, 95 % Wilson interval:"))
    blocks.append(("table", ["method", *DENSITIES, "all", "paper"], sr))
    blocks.append(
        (
            "p",
            "Energy and cycle time (means over completed runs): the disc robot's static "
            "executions (all densities), its episodes under moving discs (successful ones) "
            "and the arm:",
        )
    )
    blocks.append(
        (
            "table",
            [
                "method",
                "disc energy (J)",
                "disc cycle time (s)",
                "episodes: energy (J)",
                "episodes: cycle time (s)",
                "arm energy (J)",
                "arm cycle time (s)",
            ],
            energy_table(rows),
        )
    )
    if sweep_rows:
        blocks.append(("h2", "The DWA sweep (Hybrid A*-DWA's tuning)"))
        blocks.append(
            (
                "table",
                ["configuration", "episodes", "success [95 % CI]", "collisions", "timeouts"],
                [
                    [
                        s["config"] or "defaults",
                        str(s["n"]),
                        f"{_pct(s['p'])} [{100 * s['lo']:.1f}, {100 * s['hi']:.1f}]",
                        str(s["collisions"]),
                        str(s["timeouts"]),
                    ]
                    for s in sweep_summary(sweep_rows)
                ],
            )
        )
    blocks.append(("h2", "Where the time goes"))
    blocks.append(
        (
            "p",
            "Sum of the rows' wall time (`wall_ms`, one process each; minutes) per workload and "
            "method — the CPU the run needs, whatever the number of workers:",
        )
    )
    blocks.append(("table", ["workload", *[LABELS[m] for m in METHODS], "all"], cpu_table(rows)))
    blocks.append(("h2", "Metric definitions (`hevc_otpa.metrics.METRICS`)"))
    blocks.append(
        (
            "table",
            ["column", "unit", "formula", "source"],
            [[m.name, m.unit, m.formula, m.source] for m in METRICS.values()],
        )
    )
    figs = _figures(rows, out, sweep_rows)
    blocks.append(("h2", "Figures"))
    for name, caption in figs:
        blocks.append(("img", name, caption))
    (out / "report.md").write_text(_markdown(blocks))
    (out / "report.html").write_text(_html(blocks))
    return {"claims": claims, "goals": gl, "figures": [f for f, _ in figs]}


def _markdown(blocks) -> str:
    lines = []
    for b in blocks:
        if b[0] in ("h1", "h2", "h3", "h4"):
            lines += ["#" * int(b[0][1]) + " " + b[1], ""]
        elif b[0] == "p":
            lines += [b[1], ""]
        elif b[0] == "table":
            _, head, body = b
            lines.append("| " + " | ".join(head) + " |")
            lines.append("|" + "---|" * len(head))
            lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in body]
            lines.append("")
        elif b[0] == "img":
            lines += [f"![{b[2]}]({b[1]})", "", f"*{b[2]}*", ""]
    return "\n".join(lines)


def _inline(text: str) -> str:
    """Markdown's `code` and **bold** → HTML (the only inline markup used)."""
    import re

    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)


def _html(blocks) -> str:
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>HEVC-OTPA reproduction</title>",
        "<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse;margin:1em 0;font-size:13px}"
        "td,th{border:1px solid #ccc;padding:3px 6px;text-align:left}th{background:#f0f0f0}"
        "img{max-width:100%}code{background:#f4f4f4}</style></head><body>",
    ]
    for b in blocks:
        if b[0] in ("h1", "h2", "h3", "h4"):
            parts.append(f"<{b[0]}>{_inline(b[1])}</{b[0]}>")
        elif b[0] == "p":
            parts.append(f"<p>{_inline(b[1])}</p>")
        elif b[0] == "table":
            _, head, body = b
            parts.append("<table><tr>" + "".join(f"<th>{_inline(h)}</th>" for h in head) + "</tr>")
            parts += [
                "<tr>" + "".join(f"<td>{_inline(str(c))}</td>" for c in r) + "</tr>" for r in body
            ]
            parts.append("</table>")
        elif b[0] == "img":
            parts.append(
                f"<figure><img src='{b[1]}' alt='{html.escape(b[2])}'>"
                f"<figcaption>{_inline(b[2])}</figcaption></figure>"
            )
    parts.append("</body></html>")
    return "\n".join(parts)

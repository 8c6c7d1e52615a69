"""The paper's evaluation (Tables 1–3) as one reproducible, resumable run.

``ho.reproduce(out)`` (or ``hevc-otpa reproduce``) runs every workload of
:mod:`hevc_otpa.reproduction.workloads` for the five methods, as (method,
workload, seed range) chunks on Dask (:mod:`~hevc_otpa.reproduction.runner`),
streams the rows into ``<out>/parts/`` (:mod:`~hevc_otpa.reproduction.store`),
merges them into ``<out>/results.parquet`` and writes ``report.md``,
``report.html`` and the figures (:mod:`~hevc_otpa.reproduction.report`), with
the paper's numbers and a verdict per claim (:mod:`~hevc_otpa.reproduction.claims`).

The rows do not depend on the number of workers or on the order chunks run
in: every random draw is seeded by the row's seed, and every planner's
budget is counted in iterations/expansions, not seconds. Only the measured
times (:data:`~hevc_otpa.reproduction.store.TIMING_COLUMNS`) differ between runs.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

from ..errors import InvalidInputError
from . import report, store
from .runner import run_chunks
from .sweep import SWEEP, sweep_chunks
from .workloads import BUDGET, METHODS, Chunk, Sizes, chunks, run_chunk

__all__ = [
    "BUDGET",
    "METHODS",
    "SWEEP",
    "Chunk",
    "Sizes",
    "chunks",
    "reproduce",
    "run_chunk",
    "sweep_dwa",
]


def _meta(out: Path, key: str, info: dict) -> dict:
    path = out / "run.json"
    meta = json.loads(path.read_text()) if path.exists() else {}
    runs = meta.setdefault(key, [])
    runs.append(info)
    meta[f"{key}_wall_s"] = sum(r["wall_s"] for r in runs)
    path.write_text(json.dumps(meta, indent=1))
    return meta


def reproduce(
    out="reproduce_out",
    *,
    quick: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    seed: int = 0,
    sizes: Sizes | None = None,
    methods=METHODS,
    progress: bool = True,
    report_only: bool = False,
) -> dict:
    """Run (or resume) the paper's evaluation into ``out`` and write the report.

    Parameters
    ----------
    out : path
        Output folder (created); a folder from an interrupted run resumes.
    quick : bool
        A small sample of every workload (≈ 1 min on 2 cores) instead of the
        full run (≥ 1,000 episodes per method and density).
    workers : int, optional
        Dask ``LocalCluster`` processes (default: one per core); 0 runs in
        this process, serially.
    scheduler : str, optional
        Address of a running Dask scheduler (instead of ``workers``).
    seed : int
        Base seed of every workload.
    sizes : Sizes, optional
        Explicit workload sizes (overrides ``quick``).
    methods : sequence of str
        A subset of :data:`METHODS` (default: all five); a later run with
        more methods in the same ``out`` reuses the finished chunks.
    report_only : bool
        Only rebuild the report from an existing ``results.parquet``.

    Returns
    -------
    dict
        ``results`` (path), ``report`` (path), ``claims``, ``goals``,
        ``counts`` (chunks total / done before / ran), ``wall_s``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if sizes is None:
        sizes = Sizes.quick() if quick else Sizes()
    if not isinstance(sizes, Sizes):
        raise InvalidInputError(f"sizes must be a reproduce.Sizes, got {type(sizes).__name__}")
    try:
        seed = int(seed)
    except (TypeError, ValueError):
        raise InvalidInputError(f"seed must be an integer, got {seed!r}") from None
    methods = tuple(methods)
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InvalidInputError(f"methods must be a non-empty subset of {METHODS}, got {methods}")
    todo = chunks(sizes, seed, methods)
    t0 = time.perf_counter()
    counts = {"total": len(todo), "done_before": len(todo), "ran": 0}
    if not report_only:
        counts = run_chunks(
            todo, sizes, out, workers=workers, scheduler=scheduler, progress=progress
        )
    keys = [c.key for c in todo]
    done = sum(store.part_path(out, k).exists() for k in keys)
    if report_only and done == 0:
        raise InvalidInputError(
            f"report_only: no finished chunk in {out / 'parts'} "
            "(results.parquet does not exist yet)"
        )
    # report_only on a run in progress: the chunks finished so far
    results = store.merge(out, keys, partial=report_only)
    wall = time.perf_counter() - t0
    meta = _meta(
        out,
        "runs",
        {
            "command": " ".join(["hevc-otpa", *sys.argv[1:]])
            if "hevc-otpa" in sys.argv[0]
            else "ho.reproduce",
            "quick": bool(quick),
            "workers": "scheduler"
            if scheduler
            else (os.cpu_count() if workers is None else workers),
            "chunks_run": counts["ran"],
            "wall_s": wall,
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
    )
    last = meta["runs"][-1]
    info = report.build(
        results,
        out,
        meta={
            "command": "hevc-otpa reproduce" + (" --quick" if quick else ""),
            "wall_s": meta["runs_wall_s"],
            "workers": last["workers"],
            "chunks_done": done if report_only else len(keys),
            "chunks_total": len(keys),
        },
        sweep=out / "dwa_sweep.parquet",
    )
    return {
        "results": results,
        "report": out / "report.md",
        "claims": info["claims"],
        "goals": info["goals"],
        "counts": counts,
        "wall_s": wall,
    }


def sweep_dwa(
    out="reproduce_out",
    *,
    episodes: int = 30,
    workers: int | None = None,
    scheduler: str | None = None,
    seed: int = 0,
    progress: bool = True,
) -> Path:
    """Run the DWA sweep (:mod:`hevc_otpa.reproduction.sweep`) into
    ``<out>/dwa_sweep.parquet`` (resumable like :func:`reproduce`) → its path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    todo = sweep_chunks(int(episodes), seed)
    t0 = time.perf_counter()
    try:
        run_chunks(todo, Sizes(), out, workers=workers, scheduler=scheduler, progress=progress)
    finally:  # an interrupted sweep still shows what it finished
        path = store.merge(out, [c.key for c in todo], partial=True, name="dwa_sweep.parquet")
    _meta(out, "sweeps", {"episodes": int(episodes), "wall_s": time.perf_counter() - t0})
    return path

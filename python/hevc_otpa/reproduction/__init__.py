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


class _RunLog:
    """``<out>/run.json``: one entry per invocation under ``key``, its wall time
    updated after every finished chunk (so a killed run keeps its time)."""

    def __init__(self, out: Path, key: str, info: dict):
        self.path, self.key, self.t0 = out / "run.json", key, time.perf_counter()
        meta = self.read()
        self.index = len(meta.setdefault(key, []))
        meta[key].append({**info, "wall_s": 0.0, "chunks_run": 0})
        self.write(meta)

    def read(self) -> dict:
        return json.loads(self.path.read_text()) if self.path.exists() else {}

    def write(self, meta: dict) -> None:
        meta[f"{self.key}_wall_s"] = sum(r["wall_s"] for r in meta[self.key])
        tmp = self.path.with_name(".run.json.tmp")
        tmp.write_text(json.dumps(meta, indent=1))
        os.replace(tmp, self.path)

    def tick(self, _key: str = "") -> dict:
        meta = self.read()
        entry = meta[self.key][self.index]
        entry["wall_s"] = time.perf_counter() - self.t0
        entry["chunks_run"] += bool(_key)
        self.write(meta)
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
    keys = [c.key for c in todo]
    counts = {"total": len(todo), "done_before": 0, "ran": 0}
    if not report_only:
        log = _RunLog(
            out,
            "runs",
            {
                "command": " ".join(["hevc-otpa", *sys.argv[1:]])
                if "hevc-otpa" in sys.argv[0]
                else "ho.reproduce",
                "quick": bool(quick),
                "methods": list(methods),
                "workers": "scheduler"
                if scheduler
                else (os.cpu_count() if workers is None else workers),
                "cpus": os.cpu_count(),
                "python": platform.python_version(),
            },
        )
        counts = run_chunks(
            todo,
            sizes,
            out,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
            on_part=log.tick,
        )
        log.tick()
    done = sum(store.part_path(out, k).exists() for k in keys)
    if report_only:
        if done == 0:
            raise InvalidInputError(
                f"report_only: no finished chunk in {out / 'parts'} "
                "(results.parquet does not exist yet)"
            )
        counts["done_before"] = done
    # report_only on a run in progress: the chunks finished so far
    results = store.merge(out, keys, partial=report_only)
    wall = time.perf_counter() - t0
    meta = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
    runs = meta.get("runs", [])
    info = report.build(
        results,
        out,
        meta={
            "command": "hevc-otpa reproduce" + (" --quick" if quick else ""),
            "wall_s": meta.get("runs_wall_s"),
            "workers": runs[-1]["workers"] if runs else None,
            "invocations": len(runs),
            "chunks_done": done,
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
    log = _RunLog(out, "sweeps", {"episodes": int(episodes)})
    try:
        run_chunks(
            todo,
            Sizes(),
            out,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
            on_part=log.tick,
        )
    finally:  # an interrupted sweep still shows what it finished
        path = store.merge(out, [c.key for c in todo], partial=True, name="dwa_sweep.parquet")
    return path

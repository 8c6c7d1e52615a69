"""Run chunks serially or on Dask, streaming each chunk's rows into the store.

``workers=0`` runs the chunks in this process, in order. Otherwise the
chunks go to a ``dask.distributed`` cluster — a ``LocalCluster`` of
``workers`` single-threaded processes (default: one per core), or the
scheduler at ``scheduler`` (``"tcp://host:8786"``) — one task per chunk;
rows are written as tasks complete. Finished chunks (their part exists) are
skipped, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

from ..errors import InvalidInputError
from . import store
from .workloads import Chunk, Sizes, run_chunk

__all__ = ["run_chunks"]


def _task(chunk: Chunk, sizes: Sizes) -> tuple[str, list[dict]]:
    return chunk.key, run_chunk(chunk, sizes)


def run_chunks(
    chunks: Sequence[Chunk],
    sizes: Sizes,
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    on_part: Callable[[str], None] | None = None,
) -> dict:
    """Run every chunk whose part is missing → counts ``{"total", "done_before", "ran"}``."""
    if workers is not None and scheduler is not None:
        raise InvalidInputError("give workers or scheduler, not both")
    if workers is not None and int(workers) < 0:
        raise InvalidInputError(f"workers must be >= 0, got {workers}")
    out = Path(out)
    keys = [c.key for c in chunks]
    if len(set(keys)) != len(keys):
        raise InvalidInputError("chunk keys must be unique")
    todo = [c for c in chunks if not store.part_path(out, c.key).exists()]
    # round robin over the (workload, method) cells, big chunks first within a
    # round: a run stopped early has every cell sampled evenly, and the last
    # chunks to finish are short. The order only changes when rows are
    # written, never what they contain.
    todo.sort(key=lambda c: (c.lo, -_cost(c)))
    counts = {"total": len(chunks), "done_before": len(chunks) - len(todo), "ran": 0}
    if not todo:
        return counts
    from tqdm.auto import tqdm

    bar = tqdm(
        total=len(chunks),
        initial=counts["done_before"],
        desc="reproduce",
        unit="chunk",
        disable=not progress,
    )

    def finished(key: str, rows: list[dict]) -> None:
        store.write_part(out, key, rows)
        counts["ran"] += 1
        bar.update(1)
        bar.set_postfix_str(key.split("__")[0], refresh=False)
        if on_part is not None:
            on_part(key)

    try:
        if workers == 0:
            for c in todo:
                finished(*_task(c, sizes))
        else:
            _run_dask(todo, sizes, workers, scheduler, finished)
    finally:
        bar.close()
    return counts


def _run_dask(todo, sizes, workers, scheduler, finished) -> None:
    from dask.distributed import Client, LocalCluster, as_completed

    if scheduler is not None:
        client = Client(scheduler)
        cluster = None
    else:
        n = (os.cpu_count() or 1) if workers is None else int(workers)
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,  # logging.ERROR
        )
        client = Client(cluster)
    try:
        order = todo
        futures = [
            client.submit(_task, c, sizes, key=f"reproduce-{c.key}", pure=False) for c in order
        ]
        for fut in as_completed(futures):
            key, rows = fut.result()
            finished(key, rows)
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _cost(c: Chunk) -> float:
    """A rough CPU cost of a chunk (seconds), to schedule long chunks first."""
    kind = c.workload.split("/")[0]
    per = {"plan": 0.05, "execute": 0.4, "episode": 0.8, "arm": 2.0, "sweep": 1.5}[kind]
    if c.method in ("rrt*", "hybrid-astar"):
        per *= 2
    return per * (c.hi - c.lo)

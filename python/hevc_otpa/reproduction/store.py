"""The Parquet store: one part file per finished chunk, merged into ``results.parquet``.

A chunk's rows are written to ``<out>/parts/<chunk key>.parquet`` the moment
the chunk finishes (written to a temporary name, then renamed, so a killed
run leaves only whole parts); a later run with the same ``--out`` skips the
chunks whose part exists. :func:`merge` concatenates the parts of a run
into ``results.parquet`` sorted by (table, workload, method, config, seed,
Δ), so its content does not depend on the order the chunks finished in.
"""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

__all__ = ["SCHEMA", "TIMING_COLUMNS", "merge", "part_path", "read", "write_part"]

_F, _I, _S, _B = pa.float64(), pa.int64(), pa.string(), pa.bool_()

#: every column of ``results.parquet`` (metric definitions: ``hevc_otpa.metrics.METRICS``)
SCHEMA = pa.schema(
    [
        ("table", _S),  # "1", "2", "2-arm", "3", "sweep"
        ("kind", _S),  # plan, execute, arm, episode, sweep
        ("workload", _S),  # street / sparse / moderate / dense / lab-bench
        ("method", _S),
        ("config", _S),  # the DWA sweep's configuration ("" otherwise)
        ("run_seed", _I),
        ("seed", _I),  # the row's seed index within its workload
        ("map_id", _S),
        ("delta_m", _F),
        ("solved", _B),  # plan rows: a path was returned
        ("success", _B),  # executions, episodes, arm tasks
        ("collision", _B),
        ("reason", _S),
        ("failure", _S),
        ("length_m", _F),
        ("nodes_expanded", _I),
        ("runtime_ms", _F),
        ("min_clearance_m", _F),
        ("turn_total_rad", _F),
        ("precision_error_cm", _F),
        ("curvature_mean", _F),
        ("curvature_var", _F),
        ("max_acceleration", _F),
        ("tracking_error_cm", _F),
        ("energy_j", _F),
        ("cycle_time_s", _F),
        ("distance_m", _F),
        ("replans", _I),
        ("planner_calls", _I),
        ("limit_hits", _I),
        ("joint_route", _S),
        ("plan_median_ms", _F),
        ("plan_max_ms", _F),
        ("prep_ms", _F),
        ("wall_ms", _F),
    ]
)

#: measured wall-clock columns: the only ones that differ between two runs
TIMING_COLUMNS = ("runtime_ms", "plan_median_ms", "plan_max_ms", "prep_ms", "wall_ms")

SORT_KEYS = [
    ("table", "ascending"),
    ("workload", "ascending"),
    ("method", "ascending"),
    ("config", "ascending"),
    ("run_seed", "ascending"),
    ("seed", "ascending"),
    ("delta_m", "ascending"),
]


def part_path(out: Path, key: str) -> Path:
    return Path(out) / "parts" / f"{key}.parquet"


def write_part(out: Path, key: str, rows: list[dict]) -> Path:
    """Write one chunk's rows atomically → the part's path."""
    unknown = {k for r in rows for k in r} - set(SCHEMA.names)
    if unknown:
        raise ValueError(f"rows have columns not in the schema: {sorted(unknown)}")
    path = part_path(out, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pylist(rows, schema=SCHEMA)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def read(path) -> pa.Table:
    return pq.read_table(path, schema=SCHEMA)


def merge(out: Path, keys: list[str], partial: bool = False, name: str = "results.parquet") -> Path:
    """Concatenate the parts ``keys`` into ``<out>/<name>`` (sorted);
    ``partial``: skip the parts that do not exist yet (a run in progress)."""
    if partial:
        keys = [k for k in keys if part_path(out, k).exists()]
    tables = [read(part_path(out, k)) for k in keys]
    table = pa.concat_tables(tables) if tables else SCHEMA.empty_table()
    table = table.sort_by(SORT_KEYS)
    path = Path(out) / name
    tmp = path.with_name(f".{name}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path

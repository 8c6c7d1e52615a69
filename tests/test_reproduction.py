"""``hevc-otpa reproduce``: same rows on a 2-worker Dask cluster and serially,
resume after a killed run, and the report's numbers recomputed from the rows.

The serial quick run is the reference (a module fixture); the independent
truth for the report is this file's own aggregation of the Parquet rows
(plain dictionaries and scipy's Wilson interval), not the report's code.
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy import stats as sps

import hevc_otpa as ho
from hevc_otpa import metrics
from hevc_otpa.reproduction import Sizes, claims, store
from hevc_otpa.reproduction.stats import ratio_change, wilson
from hevc_otpa.reproduction.workloads import ARM_METHODS, DENSITIES, METHODS

CLI = [sys.executable, "-m", "hevc_otpa.cli"]


def content(path: Path):
    """results.parquet without the measured wall-clock columns."""
    return pq.read_table(path).drop_columns(list(store.TIMING_COLUMNS))


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    res = ho.reproduce(out, quick=True, workers=0, progress=False)
    return out, res


def test_row_count_and_seeds(serial):
    out, _ = serial
    t = pq.read_table(out / "results.parquet").to_pylist()
    q = Sizes.quick()
    plan = len(METHODS) * 2 * (q.street_maps * q.street_queries + 3 * q.plan_maps * q.plan_queries)
    expected = {
        "plan": plan,
        "execute": len(METHODS) * len(DENSITIES) * q.execute,
        "arm": len(ARM_METHODS) * q.arm,
        "episode": len(METHODS) * len(DENSITIES) * q.episodes,
    }
    got = {k: sum(r["kind"] == k for r in t) for k in expected}
    assert got == expected
    assert all(r["seed"] is not None for r in t)
    # every returned path is Δ-safe (the planners' own certificate, rechecked here)
    for r in t:
        if r["kind"] == "plan" and r["solved"]:
            assert r["min_clearance_m"] >= r["delta_m"] - 1e-9


def test_two_workers_same_rows_as_serial(serial, tmp_path):
    out, _ = serial
    p = subprocess.run(
        [*CLI, "reproduce", "--quick", "--workers", "2", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert "54 chunks run" in p.stdout
    a, b = content(out / "results.parquet"), content(tmp_path / "results.parquet")
    assert a.num_rows == b.num_rows > 0
    assert a.equals(b)
    for f in ("report.md", "report.html", "success_rate.png", "table1.png", "table2.png"):
        assert (tmp_path / f).stat().st_size > 0


def test_resume_after_kill(serial, tmp_path):
    out, _ = serial
    proc = subprocess.Popen(
        [*CLI, "reproduce", "--quick", "--workers", "0", "--out", str(tmp_path)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    parts = tmp_path / "parts"
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and proc.poll() is None:
        if parts.exists() and len(list(parts.glob("*.parquet"))) >= 20:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "results.parquet").exists()
    done = {p.name: p.stat().st_mtime_ns for p in parts.glob("*.parquet")}
    assert 20 <= len(done) < 54
    res = ho.reproduce(tmp_path, quick=True, workers=0, progress=False)
    assert res["counts"] == {"total": 54, "done_before": len(done), "ran": 54 - len(done)}
    for name, mtime in done.items():  # finished chunks were not recomputed
        assert (parts / name).stat().st_mtime_ns == mtime
    assert content(tmp_path / "results.parquet").equals(content(out / "results.parquet"))


def _report_cells(md: str, title_start: str) -> list[list[str]]:
    """The body rows of the first markdown table after a heading/paragraph."""
    lines = md.splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith(title_start))
    j = next(k for k in range(i, len(lines)) if lines[k].startswith("|"))
    rows = []
    for ln in lines[j + 2 :]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in ln.strip("|").split(" | ")])
    return rows


def test_report_recomputed_from_rows(serial):
    out, _ = serial
    rows = pq.read_table(out / "results.parquet").to_pylist()
    md = (out / "report.md").read_text()

    # success per (method, density): k/n and scipy's Wilson interval
    cells = _report_cells(md, "Success under four moving discs")
    labels = {"A*": "astar", "Theta*": "theta*", "RRT* (smoothed)": "rrt*"}
    labels.update({"Hybrid A*-DWA": "hybrid-astar", "HEVC-OTPA": "hevc"})
    assert len(cells) == len(METHODS)
    for line in cells:
        m = labels[line[0]]
        for d, cell in zip([*DENSITIES, "all"], line[1:5], strict=True):
            eps = [r for r in rows if r["kind"] == "episode" and r["method"] == m]
            eps = [r for r in eps if d == "all" or r["workload"] == d]
            k = sum(r["success"] for r in eps)
            ci = sps.binomtest(k, len(eps)).proportion_ci(0.95, method="wilson")
            want = f"{100 * k / len(eps):.1f} % [{100 * ci.low:.1f}, {100 * ci.high:.1f}]"
            assert cell.startswith(want), (m, d, cell, want)
            assert f"n = {len(eps)}" in cell

    # every claim: paired relative change of means (or success gap) and its interval
    lines = _report_cells(md, "## Claims and verdicts")
    assert len(lines) == len(claims.CLAIMS)
    for c, line in zip(claims.CLAIMS, lines, strict=True):
        assert line[0] == c.text
        key = {"plan": ("workload", "map_id", "seed", "delta_m")}.get(c.kind, ("workload", "seed"))

        def values(method, c=c, key=key):
            vals = {}
            for r in rows:
                if r["kind"] != c.kind or r["method"] != method or r["config"]:
                    continue
                if c.where == "delta>0" and not r["delta_m"] > 0:
                    continue
                if c.metric == "success":
                    vals[tuple(r[k] for k in key)] = 1.0 if r["success"] else 0.0
                elif r["solved" if c.kind == "plan" else "success"] and r[c.metric] is not None:
                    vals[tuple(r[k] for k in key)] = float(r[c.metric])
            return vals

        h, b = values("hevc"), values(c.baseline)
        common = sorted(set(h) & set(b))
        assert line[3] == str(len(common))
        if not common:
            continue
        y = [h[k] for k in common]
        x = [b[k] for k in common]
        n = len(x)
        nums = [float(v) for v in re.findall(r"[-+]?\d+\.\d", line[2])]
        if n < 2:  # no interval from one pair
            assert "inf" in line[2] and line[4] == "**not measured**"
            continue
        if c.metric == "success":
            d = [p - q for p, q in zip(y, x, strict=True)]
            m = sum(d) / n
            sd = math.sqrt(sum((v - m) ** 2 for v in d) / (n - 1)) if n > 1 else math.inf
            lo, hi = m - 1.96 * sd / math.sqrt(n), m + 1.96 * sd / math.sqrt(n)
        else:
            mx, my = sum(x) / n, sum(y) / n
            r = my / mx
            m = r - 1
            sxx = sum((v - mx) ** 2 for v in x) / (n - 1)
            syy = sum((v - my) ** 2 for v in y) / (n - 1)
            sxy = sum((p - mx) * (q - my) for p, q in zip(x, y, strict=True)) / (n - 1)
            se = math.sqrt(max(0.0, syy - 2 * r * sxy + r * r * sxx) / n) / mx
            lo, hi = m - 1.96 * se, m + 1.96 * se
        assert nums[0] == pytest.approx(100 * m, abs=0.051), (c.id, line[2])
        if math.isfinite(lo):
            assert nums[1] == pytest.approx(100 * lo, abs=0.06), (c.id, line[2])
            assert nums[2] == pytest.approx(100 * hi, abs=0.06), (c.id, line[2])
        verdict = line[4].strip("*")
        if math.isfinite(lo) and math.isfinite(hi):
            if lo <= c.paper <= hi:
                assert verdict == "reproduced"
            elif (hi < c.paper) if c.paper < 0 else (lo > c.paper):
                assert verdict == "exceeded"
            else:
                assert verdict == "not reproduced"
                assert line[5], "a claim that is not reproduced says why"


def test_cli_rejects_bad_arguments(tmp_path):
    p = subprocess.run(
        [*CLI, "reproduce", "--workers", "-1", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2 and "--workers must be >= 0" in p.stderr
    p = subprocess.run(
        [*CLI, "reproduce", "--report-only", "--out", str(tmp_path / "none")],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2 and "results.parquet" in p.stderr and "does not exist" in p.stderr
    p = subprocess.run(
        [*CLI, "reproduce", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2 and "not allowed with argument" in p.stderr


# ----------------------------------------------------------------- the pieces


def test_wilson_matches_scipy():
    for k, n in [(0, 10), (3, 10), (10, 10), (968, 1000), (1, 3)]:
        p, lo, hi = wilson(k, n)
        ci = sps.binomtest(k, n).proportion_ci(0.95, method="wilson")
        assert p == k / n
        assert lo == pytest.approx(ci.low, abs=1e-12) and hi == pytest.approx(ci.high, abs=1e-12)


def test_ratio_change_interval_covers_the_truth():
    """Seeded Monte Carlo: the delta-method interval of ȳ/x̄ − 1 covers the true
    change in about 95 % of samples."""
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(400):
        x = rng.gamma(4.0, 2.0, 200)
        y = 0.8 * x * rng.lognormal(0.0, 0.1, 200)
        true = 0.8 * math.exp(0.005) - 1  # E[y]/E[x] − 1
        _, lo, hi = ratio_change(y, x)
        hits += lo <= true <= hi
    assert 0.92 <= hits / 400 <= 0.98


def test_execution_metrics_against_brute_force():
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 3, (300, 2))
    dense = metrics.resample(path, 1e-4)
    brute = np.linalg.norm(pts[:, None] - dense[None], axis=-1).min(axis=1)
    np.testing.assert_allclose(metrics.cross_track(pts, path), brute, atol=1e-4)
    assert metrics.precision_error(pts, path) == pytest.approx(brute.max(), abs=1e-4)
    assert metrics.tracking_error(pts, path) == pytest.approx(np.sqrt(np.mean(brute**2)), abs=1e-4)
    # a 1 kg disc accelerated to 2 m/s and braked to rest: 2 J + 2 J of work
    v = np.r_[np.linspace(0, 2, 21), np.linspace(2, 0, 21)[1:]][:, None] * np.array([[0.6, 0.8]])
    assert metrics.mechanical_energy(v) == pytest.approx(4.0, abs=1e-12)
    assert metrics.max_acceleration(v, 0.05) == pytest.approx(0.1 / 0.05, abs=1e-12)
    for name in store.SCHEMA.names:
        if name in ("length_m", "runtime_ms", "curvature_var", "energy_j", "success"):
            assert name in metrics.METRICS

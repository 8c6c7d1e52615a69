"""Compare Euclidean distance transforms in one process: scipy, `edt`, ours.

Run from the repository root:

    .venv/bin/python benches/bench_edt.py            # full run
    .venv/bin/python benches/bench_edt.py --quick    # fewer repetitions

Grids (the same ones as `benches/edt.rs`, up to the random generator):

* street 1024x1024: MovingAI `Berlin_0_512.map` upscaled 2x (25% blocked),
  as `occupied[x, y]` (the `from_movingai` convention);
* random 256^3: 10% of the cells occupied at random.

Timed: `scipy.ndimage.distance_transform_edt(~occ, sampling=...)`,
`edt.edt(~occ, anisotropy=..., parallel=2)` (seung-lab, float32 output) and
`hevc_otpa.edt(occ, sampling)` (float64, exact). Each reports the median of
several runs after one untimed call (used for the accuracy check). "ours" is
skipped when `hevc_otpa` cannot be imported (bindings not built yet);
`--module NAME` times `NAME.edt(occ, sampling)` instead.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

try:
    import edt as seung_edt
except ImportError:  # pragma: no cover - optional comparison
    seung_edt = None

ROOT = Path(__file__).resolve().parent.parent
BERLIN = ROOT / "data" / "movingai-street" / "512" / "Berlin_0_512.map"


def load_movingai(path: Path) -> np.ndarray:
    """MovingAI map as ``occupied[x, y]`` (x = column, y = row)."""
    lines = path.read_text().splitlines()[4:]
    rows = [r for r in lines if r]
    text = np.array([list(r) for r in rows])
    blocked = np.isin(text, ["@", "O", "T", "W"])
    return np.ascontiguousarray(blocked.T)


def street_grid() -> np.ndarray:
    occ = load_movingai(BERLIN)
    return np.ascontiguousarray(np.repeat(np.repeat(occ, 2, axis=0), 2, axis=1))


def random_grid(n: int = 256, density: float = 0.1, seed: int = 42) -> np.ndarray:
    return np.random.default_rng(seed).random((n, n, n)) < density


def median_time(fn, runs: int) -> tuple[float, object]:
    """Untimed first call (returned), then the median of `runs` timed calls."""
    first = fn()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), first


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--module", default="hevc_otpa", help="module providing edt(occ, sampling)")
    args = parser.parse_args()

    try:
        ours_fn = importlib.import_module(args.module).edt
        ours_fn(np.eye(3, dtype=bool), (1.0, 1.0))  # a stale build may still be a stub
    except Exception as exc:  # noqa: BLE001 - any failure means "not available"
        print(f"note: {args.module}.edt unavailable ({exc!r}); skipping 'ours'", file=sys.stderr)
        ours_fn = None

    cases = [
        ("street 1024x1024 (Berlin_0_512 x2)", street_grid(), (1.0, 1.0), 3 if args.quick else 7),
        ("random 256^3, 10% occupied", random_grid(), (1.0, 1.0, 1.0), 3),
    ]

    rows = []
    for name, occ, sampling, runs in cases:
        free = ~occ
        t_scipy, ref = median_time(
            lambda free=free, sampling=sampling: ndimage.distance_transform_edt(
                free, sampling=sampling
            ),
            runs,
        )
        row = {"name": name, "scipy": t_scipy}
        if seung_edt is not None:
            t_edt, out = median_time(
                lambda free=free, sampling=sampling: seung_edt.edt(
                    free, anisotropy=sampling, parallel=2
                ),
                runs,
            )
            row["edt"] = t_edt
            row["edt_err"] = float(np.max(np.abs(out.astype(np.float64) - ref)))
        if ours_fn is not None:
            t_ours, out = median_time(
                lambda occ=occ, sampling=sampling: ours_fn(occ, sampling), runs
            )
            row["ours"] = t_ours
            row["ours_err"] = float(np.max(np.abs(np.asarray(out) - ref)))
            # Anisotropic spacing, accuracy only.
            aniso = tuple(0.05 * (1.0 + 0.37 * i) for i in range(occ.ndim))
            ref_a = ndimage.distance_transform_edt(free, sampling=aniso)
            row["ours_err_aniso"] = float(np.max(np.abs(np.asarray(ours_fn(occ, aniso)) - ref_a)))
        row["runs"] = runs
        rows.append(row)

    def ms(row, key):
        return f"{row[key] * 1e3:.1f}" if key in row else "n/a"

    def ratio(row, num, den):
        return f"{row[num] / row[den]:.1f}x" if num in row and den in row else "n/a"

    def err(row, key):
        return f"{row[key]:.1e}" if key in row else "n/a"

    print(
        "| grid | runs | scipy ms | edt(parallel=2) ms | ours ms "
        "| scipy/ours | edt/ours | max abs diff ours-scipy (aniso) | max abs diff edt-scipy |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['name']} | {r['runs']} | {ms(r, 'scipy')} | {ms(r, 'edt')} | {ms(r, 'ours')} "
            f"| {ratio(r, 'scipy', 'ours')} | {ratio(r, 'edt', 'ours')} "
            f"| {err(r, 'ours_err')} ({err(r, 'ours_err_aniso')}) | {err(r, 'edt_err')} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Scene rasterisation timings: ``Scene.to_grid`` on the lab-bench example.

    .venv/bin/python benches/bench_scene.py [--quick] [--backend auto|rust|numpy]

For each resolution it reports the grid shape, the occupied cells, the time of
the rasterisation alone (``hevc_otpa.scene.rasterize``) and of the whole
``to_grid`` (rasterisation + building the ``OccupancyGrid``), best and median
of several runs. A second scene adds a 20 480-triangle closed mesh (an
icosphere written to a temporary STL) to time the triangle and solid-fill
passes.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from hevc_otpa import _core
from hevc_otpa.scene import Mesh, Scene, rasterize

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "examples" / "scenes" / "lab_bench.yaml"


def _times(fn, repeat: int) -> tuple[float, float]:
    fn()  # warm-up (mesh cache, thread pool)
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts), statistics.median(ts)


def bench(name: str, scene: Scene, resolutions, backend: str, repeat: int) -> None:
    for s in resolutions:
        shape, origin = scene.grid_geometry(s)
        occ = rasterize(scene, shape, origin, s, backend=backend)

        def raster(shape=shape, origin=origin, s=s):
            return rasterize(scene, shape, origin, s, backend=backend)

        def to_grid(s=s):
            return scene.to_grid(s, backend=backend)

        r_best, r_med = _times(raster, repeat)
        g_best, g_med = _times(to_grid, repeat)
        print(
            f"{name:<22} {s * 100:5.1f} cm  {str(shape):>18} {np.prod(shape) / 1e6:7.1f} M"
            f" {int(occ.sum()):>9}   {r_best * 1e3:8.1f} {r_med * 1e3:8.1f}"
            f"   {g_best * 1e3:8.1f} {g_med * 1e3:8.1f}"
        )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 cm only, fewer repeats")
    ap.add_argument("--backend", default="auto", choices=["auto", "rust", "numpy"])
    ap.add_argument("--repeat", type=int, default=None)
    args = ap.parse_args(argv)
    backend = args.backend
    if backend == "auto":
        backend = "rust" if hasattr(_core, "rasterize_scene") else "numpy"
    repeat = args.repeat or (3 if args.quick else 7)
    res = [0.02] if args.quick else [0.02, 0.01]
    print(f"backend: {backend}; rayon threads: {_core.num_threads()}; best/median of {repeat}")
    print(
        f"{'scene':<22} {'cell':>8}  {'shape':>18} {'cells':>9} {'occupied':>9}"
        f"   {'raster ms':>17}   {'to_grid ms':>17}"
    )
    lab = Scene.load(LAB)
    bench("lab_bench", lab, res, backend, repeat)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ico.stl"
        trimesh.creation.icosphere(subdivisions=5, radius=0.08).export(path)
        mesh = Mesh(path=path, pose=((0.45, 0.3, 0.25), (0.0, 0.0, 0.0)))
        heavy = Scene(lab.boxes, lab.spheres, lab.cylinders, (mesh,))
        bench("lab_bench + 20k tris", heavy, res, backend, repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

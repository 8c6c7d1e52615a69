"""``hevc-otpa`` command line: ``demo``, ``plan``, ``bench``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["main"]


def _plot_plans(grid, results: dict, start, goal, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    field = grid.distance_field()
    lo, hi = grid.bounds
    extent = (lo[0], hi[0], lo[1], hi[1])
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2))
    axes[0].imshow(
        grid.occupied.T, origin="lower", extent=extent, cmap="Greys", interpolation="nearest"
    )
    axes[0].set_title("occupancy and paths")
    im = axes[1].imshow(
        field.T, origin="lower", extent=extent, cmap="viridis", interpolation="nearest"
    )
    fig.colorbar(im, ax=axes[1], fraction=0.046, label="clearance D (m)")
    axes[1].set_title("exact distance field D")
    for ax in axes:
        for name, r in results.items():
            ax.plot(r.path[:, 0], r.path[:, 1], lw=1.6, label=f"{name} ({r.length:.1f} m)")
        ax.plot(*start, "go", ms=7)
        ax.plot(*goal, "r*", ms=11)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    axes[0].legend(loc="lower left", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def demo(args) -> int:
    """Plan the longest query of a street map with every planner at Δ, plot, summarise."""
    import hevc_otpa as ho

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    m, s = ho.maps.street_map(args.map)
    t0 = time.perf_counter()
    grid = ho.OccupancyGrid.from_movingai(m, resolution=args.resolution)
    t_grid = time.perf_counter() - t0
    delta = args.clearance * args.resolution
    # the longest benchmark query whose both ends keep the margin
    scen = sorted(ho.maps.load_scen(s), key=lambda q: -q.optimal)
    ends = grid.clearance(grid.cell_to_world([c for q in scen for c in (q.start, q.goal)]))
    k = int(np.argmax(np.minimum(ends[0::2], ends[1::2]) >= delta))
    q = scen[k]
    start = grid.cell_to_world([q.start])[0]
    goal = grid.cell_to_world([q.goal])[0]
    results = {}
    methods = ["hevc", "astar", "theta*", "lazy-theta*"] + (["visgraph"] if delta == 0 else [])
    for method in methods:
        try:
            results[method] = ho.plan(grid, start, goal, method=method, clearance=delta, timeout=60)
        except ho.PlanningError as e:
            print(f"{method}: {e}")
    print(
        f"map {args.map} {grid.shape}, resolution {args.resolution} m, "
        f"grid build {1e3 * t_grid:.1f} ms"
    )
    print(
        f"query {tuple(start.tolist())} -> {tuple(goal.tolist())}, margin Δ = {delta:g} m, "
        f"octile optimum at Δ=0: {q.optimal * args.resolution:.3f} m\n"
    )
    print(
        f"{'method':<13}{'length m':>10}{'expanded':>10}{'search ms':>11}{'min clear m':>13}"
        f"{'turn rad':>10}"
    )
    for name, r in results.items():
        print(
            f"{name:<13}{r.length:>10.3f}{r.nodes_expanded:>10}{1e3 * r.runtime_s:>11.2f}"
            f"{r.min_clearance:>13.4f}{r.turn_total:>10.2f}"
        )
    png = out / "paths.png"
    _plot_plans(grid, results, start, goal, png, f"{args.map}: Δ = {delta:g} m")
    print(f"\nwrote {png}")
    return 0


def plan(args) -> int:
    """Plan on a MovingAI map or a PNG image between two world points."""
    import hevc_otpa as ho

    src = Path(args.map)
    if src.suffix == ".png":
        grid = ho.OccupancyGrid.from_image(src, resolution=args.resolution)
    else:
        grid = ho.OccupancyGrid.from_movingai(src, resolution=args.resolution)
    try:
        r = ho.plan(
            grid,
            args.start,
            args.goal,
            method=args.method,
            clearance=args.clearance,
            timeout=args.timeout,
        )
    except (ValueError, ho.PlanningError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(
        f"length {r.length:.4f} m, min clearance {r.min_clearance:.4f} m, "
        f"{r.nodes_expanded} expanded, {1e3 * r.runtime_s:.2f} ms"
    )
    if args.out:
        np.savetxt(
            args.out, r.path, delimiter=",", header="x_m,y_m" if grid.ndim == 2 else "x_m,y_m,z_m"
        )
        print(f"wrote {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="hevc-otpa", description="HEVC-OTPA certified-clearance planning"
    )
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("demo", help="the main job on the built-in default scene")
    d.add_argument("--map", default="Berlin_0_256", help="street map name (default Berlin_0_256)")
    d.add_argument("--resolution", type=float, default=1.0, help="cell side, m")
    d.add_argument("--clearance", type=float, default=2.0, help="margin Δ in cells (default 2)")
    d.add_argument("--out", default="hevc_otpa_demo", help="output directory")
    d.set_defaults(fn=demo)
    pl = sub.add_parser("plan", help="plan on a .map or .png between two world points")
    pl.add_argument("map")
    pl.add_argument("--start", type=float, nargs="+", required=True)
    pl.add_argument("--goal", type=float, nargs="+", required=True)
    pl.add_argument("--method", default="theta*")
    pl.add_argument("--clearance", type=float, default=0.0, help="margin Δ, m")
    pl.add_argument("--resolution", type=float, default=1.0)
    pl.add_argument("--timeout", type=float, default=None, help="seconds")
    pl.add_argument("--out", help="write the path as CSV")
    pl.set_defaults(fn=plan)
    b = sub.add_parser("bench", help="benchmarks (see hevc_otpa.bench)", add_help=False)
    b.set_defaults(fn=None)
    args, rest = p.parse_known_args(argv)
    if args.cmd == "bench":
        from .bench import main as bench_main

        return bench_main(rest)
    if rest:
        p.error(f"unrecognised arguments: {' '.join(rest)}")
    return args.fn(args)


if __name__ == "__main__":
    raise SystemExit(main())

"""``hevc-otpa`` command line: ``demo``, ``plan``, ``street-demo``, ``bench``.

``hevc-otpa demo`` plans, times and simulates a Panda sampling task on the
built-in lab-bench scene and writes a report folder; ``hevc-otpa plan
SCENE.yaml`` does the same for a user's scene (``plan MAP.map|.png`` plans
on a 2D grid map); ``hevc-otpa street-demo`` is the 2D street-map demo;
``hevc-otpa bench`` runs the benchmarks (:mod:`hevc_otpa.bench`).

Exit codes: 0 success, 1 planning failed (the message names the stage), 2
bad input (argparse's usage errors, or one line ``error: ...``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["main"]

#: Demo task: from the Panda's ready pose to a point 18 cm above the specimen tray
#: floor, between the vials and the lens (metres, robot base frame).
DEMO_GOAL = (0.45, -0.1, 0.22)
_SCENE_SUFFIXES = (".yaml", ".yml", ".json")


class _UsageError(Exception):
    """Bad command-line input found after parsing: printed as ``error: ...``, exit 2."""


def _say(msg: str) -> None:
    """A progress line (stderr, so that stdout holds the summary only)."""
    print(msg, file=sys.stderr, flush=True)


def _default_scene() -> tuple[Path, str]:
    """The packaged lab-bench scene file (works from an installed wheel)."""
    ref = resources.files("hevc_otpa") / "data" / "scenes" / "lab_bench.yaml"
    return Path(str(ref)), "lab_bench.yaml (built-in)"


def _scene_name(path: Path) -> str | None:
    """The optional free-text ``name:`` of a scene file (Scene does not keep it)."""
    try:
        import yaml

        data = yaml.safe_load(path.read_text())
        name = data.get("name") if isinstance(data, dict) else None
        return str(name) if name else None
    except Exception:  # a cosmetic read: Scene.load reports real problems
        return None


def _check_positive(value: float, flag: str, allow_zero: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise _UsageError(
            f"{flag} must be a finite number {'>=' if allow_zero else '>'} 0, got {value}"
        )
    return v


def _parse_goal(values: list[float], nq: int) -> tuple[str, np.ndarray]:
    """--goal: 3 numbers (position, m), nq (joints, rad) or 16 (pose, row-major)."""
    g = np.asarray(values, dtype=np.float64)
    if not np.isfinite(g).all():
        raise _UsageError(f"--goal must be finite numbers, got {values}")
    if len(g) == 3 and nq != 3:
        return "position", g
    if len(g) == nq:
        return "joints", g
    if len(g) == 16:
        return "pose", g.reshape(4, 4)
    raise _UsageError(
        f"--goal takes 3 numbers (position x y z, m), {nq} (joint angles, rad) or 16 "
        f"(4x4 pose, row-major), got {len(g)}: {' '.join(f'{v:g}' for v in g)}"
    )


def _parse_start(robot, values: list[float] | None) -> np.ndarray:
    if values is None:
        return np.array(robot.ready, dtype=np.float64)
    q = np.asarray(values, dtype=np.float64)
    if len(q) != robot.nq or not np.isfinite(q).all():
        raise _UsageError(
            f"--start takes {robot.nq} finite joint angles (rad) for {robot.name}, got "
            f"{len(q)}: {' '.join(f'{v:g}' for v in q)}"
        )
    if not robot.within_limits(q):
        raise _UsageError(
            f"--start is outside the joint limits of {robot.name} "
            f"(lower {np.round(robot.lower, 4).tolist()}, "
            f"upper {np.round(robot.upper, 4).tolist()})"
        )
    return q


def _check_goal(robot, scene, kind: str, goal: np.ndarray) -> None:
    """Catch the goals that are user errors before planning: out of joint limits,
    out of reach, or inside an obstacle."""
    if kind == "joints":
        bad = [
            f"{n} = {v:g} not in [{lo:g}, {hi:g}]"
            for n, v, lo, hi in zip(robot.joint_names, goal, robot.lower, robot.upper, strict=True)
            if not lo <= v <= hi
        ]
        if bad:
            raise _UsageError("--goal joints outside the limits: " + "; ".join(bad))
        return
    p = goal if kind == "position" else goal[:3, 3]
    ptxt = "(" + ", ".join(f"{v:g}" for v in p) + ")"
    dist = float(np.linalg.norm(p - robot.reach_center))
    if dist > robot.reach:
        raise _UsageError(
            f"--goal {ptxt} is out of reach of {robot.name}: {dist:.3f} m from its shoulder "
            f"{tuple(np.round(robot.reach_center, 3).tolist())}, reach {robot.reach:.3f} m"
        )
    for i, o in enumerate(scene.objects()):
        if float(o.distance(p[None])[0]) <= 0.0:
            name = o.name or f"{type(o).__name__.lower()} #{i}"
            raise _UsageError(f"--goal {ptxt} lies inside the obstacle {name!r}")


def _run_arm(robot, scene, q0, goal, kind, args, *, scene_name, scene_source, title) -> int:
    """plan_trajectory → track → summary table and report folder (demo and plan)."""
    import hevc_otpa as ho

    from . import report

    delta = _check_positive(args.clearance, "--clearance", allow_zero=True)
    res = _check_positive(args.resolution, "--resolution")
    _check_goal(robot, scene, kind, goal)
    model_error = float(args.model_error)
    if not (math.isfinite(model_error) and 0.0 <= model_error < 1.0):
        raise _UsageError(f"--model-error must be in [0, 1), got {args.model_error}")
    _say(
        f"[2/5] planning: grid ({res:g} m) + HEVC lattice, search, IK, smoothing, retiming, "
        f"certification (Δ = {delta:g} m) ..."
    )
    t0 = time.perf_counter()
    try:
        traj = ho.plan_trajectory(
            robot, scene, q0, goal, clearance=delta, goal_kind=kind, resolution=res, seed=args.seed
        )
    except ho.InvalidInputError as e:
        msg = str(e).replace("q_start", "the start (--start, default: the ready pose)")
        raise _UsageError(msg) from None
    except ho.PlanningError as e:
        print(f"error: planning failed at stage {e.stage!r}: {e}", file=sys.stderr)
        return 1
    st = traj.stages
    _say(
        f"      done in {time.perf_counter() - t0:.2f} s ("
        + ", ".join(f"{k} {1e3 * v:.0f} ms" for k, v in st.items() if k != "total")
        + ")"
    )
    _say(f"[3/5] tracking simulation: computed torque, ±{100 * model_error:g} % inertia error ...")
    t0 = time.perf_counter()
    tr = ho.track(
        robot, traj, controller=ho.ComputedTorque(), model_error=model_error, seed=args.seed
    )
    t_track = time.perf_counter() - t0
    _say("[4/5] exact clearance of the planned and the executed motion ...")
    cl = report.clearance_series(robot, traj.world, traj.q)
    cl_tr = report.clearance_series(robot, traj.world, tr.q)
    rep = report.build_report(
        robot,
        scene,
        traj,
        tr,
        clearance=delta,
        goal=goal,
        goal_kind=kind,
        q_start=q0,
        scene_name=scene_name,
        scene_source=scene_source,
        resolution=res,
        seed=args.seed,
        model_error=model_error,
        tracking_time_s=t_track,
        clearance_planned=cl,
        clearance_tracked=cl_tr,
    )
    _say(f"[5/5] writing {args.out}/ ...")
    files = report.write_outputs(
        args.out,
        robot,
        scene,
        traj,
        tr,
        rep,
        clearance_planned=cl,
        clearance_tracked=cl_tr,
        html=not args.no_html,
        title=title,
        progress=lambda s: _say("      " + s),
    )
    print(report.format_summary(rep, title=title))
    print(f"\nwrote {args.out}/: " + " ".join(f.name for f in files))
    return 0


def demo(args) -> int:
    """The arm demo: a Panda at the built-in lab bench, ready pose → above the specimen."""
    import hevc_otpa as ho

    path, source = _default_scene()
    _say(f"[1/5] loading the Panda and the scene {source} ...")
    scene = ho.Scene.load(path)
    robot = ho.Robot.panda()
    goal = np.array(args.goal if args.goal is not None else DEMO_GOAL, dtype=np.float64)
    if len(goal) != 3 or not np.isfinite(goal).all():
        raise _UsageError(f"--goal takes 3 finite numbers x y z (m), got {args.goal}")
    name = _scene_name(path) or "lab bench"
    title = (
        f"hevc-otpa demo: Panda at the {name}, ready pose -> "
        f"({', '.join(f'{v:.3f}' for v in goal)}) m"
    )
    return _run_arm(
        robot,
        scene,
        np.array(robot.ready),
        goal,
        "position",
        args,
        scene_name=name,
        scene_source=source,
        title=title,
    )


def _plan_arm(args) -> int:
    import hevc_otpa as ho

    src = Path(args.scene)
    _say(f"[1/5] loading {args.robot} and the scene {src} ...")
    scene = ho.Scene.load(src)  # InvalidInputError names the file and the entry
    robot = ho.Robot.panda() if args.robot == "panda" else ho.Robot.ur5()
    q0 = _parse_start(robot, args.start)
    kind, goal = _parse_goal(args.goal, robot.nq)
    name = _scene_name(src) or src.stem
    title = f"hevc-otpa plan: {robot.name} in {name}, {kind} goal"
    return _run_arm(
        robot, scene, q0, goal, kind, args, scene_name=name, scene_source=str(src), title=title
    )


def plan(args) -> int:
    """``plan SCENE.yaml|.json`` (arm) or ``plan MAP.map|.png`` (grid path)."""
    import hevc_otpa as ho

    if Path(args.scene).suffix.lower() in _SCENE_SUFFIXES:
        for flag, val in (("--method", args.method), ("--timeout", args.timeout)):
            if val is not None:
                raise _UsageError(f"{flag} applies to .map/.png grid plans only")
        args.clearance = 0.02 if args.clearance is None else args.clearance
        args.resolution = 0.02 if args.resolution is None else args.resolution
        args.out = args.out or "hevc_otpa_plan"
        return _plan_arm(args)
    if args.start is None:
        raise _UsageError("--start (x y, world m) is required for a .map/.png plan")
    args.map = args.scene
    args.clearance = 0.0 if args.clearance is None else args.clearance
    args.resolution = 1.0 if args.resolution is None else args.resolution
    args.method = args.method or "theta*"
    try:
        return _plan_map(args)
    except (OSError, ho.InvalidInputError) as e:
        raise _UsageError(str(e)) from None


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


def street_demo(args) -> int:
    """2D: plan the longest query of a street map with every planner at Δ, plot, summarise."""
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


def _plan_map(args) -> int:
    """2D/3D grid: plan on a MovingAI map or a PNG image between two world points."""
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


def reproduce(args) -> int:
    from .reproduction import reproduce as run
    from .reproduction import sweep_dwa

    if args.workers is not None and args.workers < 0:
        raise _UsageError(f"--workers must be >= 0, got {args.workers}")
    if args.sweep_dwa is not None:
        if args.sweep_dwa < 1:
            raise _UsageError(f"--sweep-dwa must be >= 1 episodes, got {args.sweep_dwa}")
        path = sweep_dwa(
            args.out,
            episodes=args.sweep_dwa,
            workers=args.workers,
            scheduler=args.scheduler,
            seed=args.seed,
        )
        _say(f"DWA sweep: {path}")
    from .reproduction import METHODS

    methods = METHODS if args.methods is None else tuple(args.methods.split(","))
    res = run(
        args.out,
        quick=args.quick,
        methods=methods,
        workers=args.workers,
        scheduler=args.scheduler,
        seed=args.seed,
        report_only=args.report_only,
    )
    c = res["counts"]
    if args.report_only:
        print(f"report only: {c['done_before']} of {c['total']} chunks finished")
    else:
        print(
            f"{c['ran']} chunks run, {c['done_before']} of {c['total']} were already done "
            f"({res['wall_s']:.0f} s)"
        )
    verdicts: dict[str, int] = {}
    for cl in res["claims"]:
        verdicts[cl["verdict"]] = verdicts.get(cl["verdict"], 0) + 1
    print("claims: " + ", ".join(f"{n} {v}" for v, n in sorted(verdicts.items())))
    for g in res["goals"][:2]:
        print(f"{g[0]}: {g[1]} ({g[2]})")
    met = sum(g[2] == "met" for g in res["goals"][2:])
    print(f"HEVC ahead of a baseline beyond the CI: {met} of {len(res['goals'][2:])} cells")
    print(f"wrote {res['results']}, {res['report']}, report.html and the figures")
    return 0


def main(argv: list[str] | None = None) -> int:
    for stream in (sys.stdout, sys.stderr):  # Δ, τ, ² on a non-UTF-8 terminal
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            try:
                reconfigure(errors="replace")
            except (ValueError, OSError):
                pass
    p = argparse.ArgumentParser(
        prog="hevc-otpa",
        description="HEVC-OTPA: safe, smooth, dynamically feasible arm trajectories with a "
        "certified clearance margin Δ.",
        epilog="hevc-otpa demo: the arm demo on the built-in lab-bench scene; "
        "hevc-otpa street-demo: the 2D street-map demo. Exit codes: 0 ok, 1 planning failed, "
        "2 bad input.",
    )
    sub = p.add_subparsers(dest="cmd", required=True)

    def arm_options(sp, what: str) -> None:
        sp.add_argument(
            "--clearance",
            type=float,
            default=None if what == "plan" else 0.02,
            help="margin Δ between every robot sphere and every obstacle, m (default 0.02"
            + ("; for a .map/.png plan: 0)" if what == "plan" else ")"),
        )
        sp.add_argument(
            "--resolution",
            type=float,
            default=None if what == "plan" else 0.02,
            help="grid cell side, m (default 0.02"
            + ("; for a .map/.png plan: 1.0)" if what == "plan" else ")"),
        )
        sp.add_argument(
            "--seed", type=int, default=0, help="seeds planning and the simulated model error"
        )
        sp.add_argument(
            "--model-error",
            type=float,
            default=0.1,
            help="relative link-inertia error of the simulated arm, in [0, 1) (default 0.1)",
        )
        sp.add_argument("--no-html", action="store_true", help="skip the 3D view scene.html")

    d = sub.add_parser(
        "demo",
        help="the arm demo: a Panda on the built-in lab-bench scene",
        description="Plan a Panda sampling task on the built-in lab-bench scene (ready pose "
        "-> a point above the specimen tray, margin Δ), simulate computed-torque tracking "
        "with a model error, print a summary and write a report folder: report.json, "
        "trajectory.csv, joint_trajectory.json (ROS JointTrajectory shape), PNG plots and "
        "scene.html (3D view with a time slider). The 2D street-map demo is "
        "`hevc-otpa street-demo`.",
    )
    d.add_argument(
        "--goal",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        default=None,
        help=f"end-effector target, m, base frame (default {' '.join(map(str, DEMO_GOAL))})",
    )
    arm_options(d, "demo")
    d.add_argument("--out", default="hevc_otpa_demo", help="output directory (hevc_otpa_demo)")
    d.set_defaults(fn=demo)

    pl = sub.add_parser(
        "plan",
        help="plan on your scene (.yaml/.json) or on a 2D map (.map/.png)",
        description="SCENE.yaml/.yml/.json: plan an arm trajectory (same report as `demo`). "
        "MAP.map/.png: plan a grid path between two world points (--start and --goal x y; "
        "--out writes the path as CSV).",
    )
    pl.add_argument("scene", metavar="SCENE", help="scene .yaml/.yml/.json, or a .map/.png grid")
    pl.add_argument(
        "--start",
        type=float,
        nargs="+",
        default=None,
        help="arm: nq joint angles, rad (default: the robot's ready pose); map: x y",
    )
    pl.add_argument(
        "--goal",
        type=float,
        nargs="+",
        required=True,
        help="arm: 3 numbers (position x y z, m), nq (joints, rad) or 16 (4x4 pose, "
        "row-major); map: x y",
    )
    pl.add_argument("--robot", choices=("panda", "ur5"), default="panda", help="arm (panda)")
    arm_options(pl, "plan")
    pl.add_argument("--method", default=None, help="map only: planner (default theta*)")
    pl.add_argument("--timeout", type=float, default=None, help="map only: seconds")
    pl.add_argument(
        "--out", help="arm: output directory (default hevc_otpa_plan); map: path CSV file"
    )
    pl.set_defaults(fn=plan)

    sd = sub.add_parser("street-demo", help="the 2D street-map demo (every planner at Δ)")
    sd.add_argument("--map", default="Berlin_0_256", help="street map name (default Berlin_0_256)")
    sd.add_argument("--resolution", type=float, default=1.0, help="cell side, m")
    sd.add_argument("--clearance", type=float, default=2.0, help="margin Δ in cells (default 2)")
    sd.add_argument("--out", default="hevc_otpa_street_demo", help="output directory")
    sd.set_defaults(fn=street_demo)

    rp = sub.add_parser(
        "reproduce",
        help="the paper's Tables 1-3 for all five methods (Dask; resumable)",
        description="Run the paper's evaluation (hevc_otpa.reproduction): Tables 1-3 for A*, "
        "Theta*, RRT* (smoothed), Hybrid A*-DWA and HEVC-OTPA, as (method, workload, seed) "
        "chunks on a Dask cluster. Writes OUT/results.parquet (one row per query, execution, "
        "arm task or episode), OUT/report.md, OUT/report.html and the figures. Rerun with "
        "the same --out to resume an interrupted run.",
    )
    rp.add_argument("--quick", action="store_true", help="a small sample (about a minute)")
    rp.add_argument("--out", default="reproduce_out", help="output directory (reproduce_out)")
    grp = rp.add_mutually_exclusive_group()
    grp.add_argument(
        "--workers",
        type=int,
        default=None,
        help="LocalCluster processes (default: one per core); 0 = serial, in this process",
    )
    grp.add_argument("--scheduler", default=None, help="address of a running Dask scheduler")
    rp.add_argument("--seed", type=int, default=0, help="base seed of every workload (0)")
    rp.add_argument(
        "--methods",
        default=None,
        help="comma-separated subset of astar,theta*,rrt*,hybrid-astar,hevc (default: all)",
    )
    rp.add_argument(
        "--sweep-dwa",
        type=int,
        default=None,
        metavar="EPISODES",
        help="first run the DWA sweep with EPISODES episodes per configuration and density",
    )
    rp.add_argument(
        "--report-only", action="store_true", help="rebuild the report from OUT/results.parquet"
    )
    rp.set_defaults(fn=reproduce)

    b = sub.add_parser("bench", help="benchmarks (see hevc_otpa.bench)", add_help=False)
    b.set_defaults(fn=None)
    args, rest = p.parse_known_args(argv)
    if args.cmd == "bench":
        from .bench import main as bench_main

        return bench_main(rest)
    if rest:
        p.error(f"unrecognised arguments: {' '.join(rest)}")
    try:
        return args.fn(args)
    except _UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ValueError as e:  # InvalidInputError from loading a scene / map
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())

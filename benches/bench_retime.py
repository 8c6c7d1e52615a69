"""Retiming and tracking benchmark on seeded Panda paths.

Workload (seeded, reproducible): ``--paths`` joint paths, each a random walk
of ``--waypoints`` waypoints from the Panda's ready pose
``[0, -π/4, 0, -3π/4, 0, π/2, π/4]``, steps uniform in ±0.6 rad per joint
(``numpy.random.default_rng(seed)``, seeds 0..paths-1), clipped 0.2 rad
inside the URDF limits. Limits: URDF velocity, Franka datasheet
accelerations, URDF effort; output at 1 kHz.

Reported, per path and as medians over ``--repeat`` timed calls (after one
warm-up; fixtures built outside the timed region; ``time.perf_counter``):

- ``retime`` with and without the torque constraint (ms), the TOPP-RA
  tightening rounds needed and the overshoot of the first TOPP-RA solution;
- ``trapezoidal_timing`` (stop at every waypoint) and the duration ratio
  retime / trapezoidal;
- ``track`` (computed torque, 10 % model error, RK4 at 0.5 ms) of the
  retimed trajectory (ms), the simulation speed (simulated s per wall s) and
  the EE RMS error at model error 0 and 0.1.

Run: ``/work/main/.venv/bin/python benches/bench_retime.py [--paths 5] [--repeat 10]``
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

from hevc_otpa.control import track
from hevc_otpa.retiming import retime, trapezoidal_timing
from hevc_otpa.robot import Robot


def median_ms(fn, repeat: int) -> tuple[float, object]:
    out = fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=5)
    ap.add_argument("--waypoints", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=10)
    args = ap.parse_args()

    robot = Robot.panda(load_geometry=False)
    paths = [robot.random_walk(args.waypoints, seed=s) for s in range(args.paths)]
    print(
        f"# bench_retime: Panda, {args.paths} paths x {args.waypoints} waypoints, "
        f"median of {args.repeat}; {platform.python_version()}, {platform.machine()}"
    )
    head = (
        "seed",
        "T_retime",
        "T_trap",
        "ratio",
        "retime_ms",
        "no_tau_ms",
        "trap_ms",
        "rounds",
        "overshoot",
        "track_ms",
        "sim_x",
        "rms0_mm",
        "rms10_mm",
    )
    print(" ".join(f"{h:>10}" for h in head))
    rows = []
    for seed, w in enumerate(paths):
        ms_tau, traj = median_ms(lambda w=w: retime(robot, w), args.repeat)
        ms_free, _ = median_ms(lambda w=w: retime(robot, w, torque=False), args.repeat)
        ms_trap, trap = median_ms(lambda w=w: trapezoidal_timing(robot, w), args.repeat)
        ms_track, run = median_ms(
            lambda traj=traj: track(robot, traj, model_error=0.1), max(1, args.repeat // 2)
        )
        exact = track(robot, traj, model_error=0.0)
        overshoot = max(traj.metrics["initial_peak_ratio"].values()) - 1.0
        row = (
            seed,
            traj.duration,
            trap.duration,
            traj.duration / trap.duration,
            ms_tau,
            ms_free,
            ms_trap,
            traj.metrics["tighten_iterations"],
            100 * overshoot,
            ms_track,
            traj.duration / (ms_track / 1e3),
            1e3 * exact.ee_error_rms,
            1e3 * run.ee_error_rms,
        )
        rows.append(row)
        print(
            f"{row[0]:>10d} "
            + " ".join(f"{v:>10d}" if isinstance(v, int) else f"{v:>10.4g}" for v in row[1:])
        )
    med = [statistics.median(r[i] for r in rows) for i in range(1, len(head))]
    print(f"{'median':>10} " + " ".join(f"{v:>10.4g}" for v in med))
    print(
        "# T_* s; ratio = T_retime / T_trap; overshoot = first TOPP-RA solution's peak excess "
        "over the tightest limit, %; sim_x = simulated s per wall s; rms*_mm = EE RMS tracking "
        "error at model error 0 / 0.1 with the default gains (kp 400, kd 40), mm"
    )


if __name__ == "__main__":
    main()

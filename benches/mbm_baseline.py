"""The baseline a Python user would build today for a MoveIt problem.

OMPL RRT-Connect in the joint box, with

- state validity by coal through Pinocchio (``pin.computeCollisions`` on the
  URDF collision meshes against the scene's primitives, stopping at the first
  contact; self pairs: every pair minus the SRDF's disabled ones, as MoveIt's
  allowed-collision matrix does; the scene's allowed contacts skipped),
- OMPL's discrete motion validator at MoveIt's default resolution
  (``longest_valid_segment_fraction = 0.005`` of the joint box's extent),
- OMPL's simplifier (``SimpleSetup.simplifySolution``, its default budget),
- TOPP-RA (``toppra`` 0.6, seidel, ``ParametrizeConstAccel``) on a cubic
  spline through the simplified waypoints (``SplineInterpolator`` over the
  cumulative joint-space chord), with the same URDF velocity and datasheet
  acceleration limits as ours (no torque limits: cheaper, and they do not
  bind on these problems), sampled at 1 kHz.

Only Δ = 0 makes sense here (coal's boolean check; the discrete motion
validator certifies nothing between its samples, and the spline leaves the
checked polyline). ``benches/bench_mbm.py`` runs it beside ``plan_trajectory``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from hevc_otpa.ompl_backend import _import_ompl, seed_ompl
from hevc_otpa.retiming import resolve_limits

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from arm_reference import add_scene_objects  # noqa: E402  (the tests' coal scene, one definition)

MOVEIT_SEGMENT_FRACTION = 0.005


class CoalChecker:
    """Boolean collision check of ``robot`` at ``q`` against ``scene`` by coal."""

    def __init__(self, robot: Any, scene: Any) -> None:
        self.robot = robot
        gm = robot.collision_model.copy()
        links = {
            k: str(robot.model.frames[go.parentFrame].name)
            for k, go in enumerate(gm.geometryObjects)
        }
        n_robot = len(gm.geometryObjects)
        gm.removeAllCollisionPairs()
        # self pairs: all, minus the SRDF's disabled pairs (MoveIt's ACM)
        gm.addAllCollisionPairs()
        if robot.srdf_path is not None:
            pin.removeCollisionPairs(robot.model, gm, str(robot.srdf_path))
        self_pairs = [
            (cp.first, cp.second) for cp in gm.collisionPairs if links[cp.first] != links[cp.second]
        ]
        gm.removeAllCollisionPairs()
        objs = add_scene_objects(gm, scene)
        allowed = set(scene.allowed_contacts)
        for k in range(n_robot):
            for j, name in objs:
                if (links[k], name) not in allowed:
                    gm.addCollisionPair(pin.CollisionPair(k, j))
        for a, b in self_pairs:
            gm.addCollisionPair(pin.CollisionPair(a, b))
        self.gm, self.gd = gm, pin.GeometryData(gm)
        self.data = robot.model.createData()
        self.calls = 0

    def valid(self, q: np.ndarray) -> bool:
        self.calls += 1
        return not pin.computeCollisions(self.robot.model, self.data, self.gm, self.gd, q, True)


def plan(robot: Any, scene: Any, q0: Any, qg: Any, *, seed: int = 1, timeout: float = 5.0) -> dict:
    """Plan and time ``q0 → qg``; a record with ``ok``, stage times (s),
    ``Q`` (simplified waypoints), ``t``/``q`` (1 kHz samples), ``duration``."""
    ob, og, ou = _import_ompl()
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    t_all = time.perf_counter()
    checker = CoalChecker(robot, scene)
    n = robot.nq
    lo, hi = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    seed_ompl(seed)
    ss = og.SimpleSetup(space)

    def valid(s: Any) -> bool:
        return bool(checker.valid(np.array([s[i] for i in range(n)])))

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(MOVEIT_SEGMENT_FRACTION)
    a, b = space.allocState(), space.allocState()
    for i in range(n):
        a[i], b[i] = float(q0[i]), float(qg[i])
    ss.setStartAndGoalStates(a, b)
    ss.setPlanner(og.RRTConnect(si))
    rec: dict = {"ok": False, "stages": {}}
    t0 = time.perf_counter()
    ss.solve(float(timeout))
    rec["stages"]["plan"] = time.perf_counter() - t0
    if not ss.haveExactSolutionPath():
        rec["error"] = f"OMPL RRT-Connect found no path in {timeout:g} s"
        rec["stages"]["total"] = time.perf_counter() - t_all
        return rec
    t0 = time.perf_counter()
    ss.simplifySolution()
    rec["stages"]["simplify"] = time.perf_counter() - t0
    p = ss.getSolutionPath()
    Q = np.array([[p.getState(k)[i] for i in range(n)] for k in range(p.getStateCount())])
    rec["stages"]["path"] = rec["stages"]["plan"] + rec["stages"]["simplify"]
    t0 = time.perf_counter()
    try:
        t, q, qd, qdd = _toppra(robot, Q)
    except RuntimeError as e:
        rec["error"] = f"toppra: {e}"
        rec["stages"]["total"] = time.perf_counter() - t_all
        return rec
    rec["stages"]["retiming"] = time.perf_counter() - t0
    rec["stages"]["total"] = time.perf_counter() - t_all
    rec.update(ok=True, Q=Q, t=t, q=q, qd=qd, qdd=qdd, duration=float(t[-1]), checks=checker.calls)
    return rec


def _toppra(robot: Any, Q: np.ndarray, rate: float = 1000.0):
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ta.setup_logging("WARNING")
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])
    path = ta.SplineInterpolator(chord / chord[-1], Q)
    lim = resolve_limits(robot, torque=False)
    v, acc = lim.velocity, lim.acceleration
    cons = [
        constraint.JointVelocityConstraint(np.stack([-v, v], axis=1)),
        constraint.JointAccelerationConstraint(np.stack([-acc, acc], axis=1)),
    ]
    inst = algo.TOPPRA(
        cons, path, parametrizer="ParametrizeConstAccel", gridpoints=np.linspace(0, 1, 101)
    )
    jnt = inst.compute_trajectory()
    if jnt is None:
        raise RuntimeError("TOPP-RA found no parameterisation")
    T = float(jnt.duration)
    t = np.linspace(0.0, T, max(2, int(np.ceil(T * rate)) + 1))
    return t, jnt(t), jnt(t, 1), jnt(t, 2)

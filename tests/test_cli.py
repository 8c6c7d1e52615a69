"""``hevc-otpa demo`` / ``plan`` end to end: exit codes, the report folder, and the
report's numbers recomputed independently from the written trajectory.csv."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import hevc_otpa as ho
from arm_reference import CoalReference
from hevc_otpa import pipeline, report
from hevc_otpa.cli import DEMO_GOAL, main

# the demo's scene ships inside the package (so it works from a wheel) ...
PACKAGED_SCENE = Path(str(resources.files("hevc_otpa") / "data" / "scenes" / "lab_bench.yaml"))
# ... as a copy of the example
EXAMPLE_SCENE = Path(__file__).resolve().parents[1] / "examples" / "scenes" / "lab_bench.yaml"

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PNGS = ("joints_vs_limits.png", "joint_values.png", "clearance.png", "ee_path.png", "tracking.png")

USER_SCENE = """\
name: my cell
allowed_contacts: [[panda_link0, table]]  # the base stands on the table
boxes:
  - {name: table, center: [0.4, 0.0, -0.02], size: [1.2, 1.0, 0.04]}
  - {name: crate, center: [0.45, 0.25, 0.1], size: [0.15, 0.15, 0.2], rpy: [0, 0, 0.3]}
cylinders:
  - {name: post, center: [0.55, -0.05, 0.15], radius: 0.03, height: 0.3}
"""


@pytest.fixture(scope="module")
def panda():
    return ho.Robot.panda()


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "out"
    rc = main(["demo", "--out", str(out)])
    return rc, out


@pytest.fixture(scope="module")
def demo_report(demo):
    return json.loads((demo[1] / "report.json").read_text())


@pytest.fixture(scope="module")
def demo_csv(demo):
    return ho.Trajectory.from_csv(demo[1] / "trajectory.csv")


@pytest.fixture(scope="module")
def user_scene(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "cell.yaml"
    path.write_text(USER_SCENE)
    return path


def test_demo_exits_zero_and_writes_every_file(demo):
    rc, out = demo
    assert rc == 0
    for name in ("report.json", "trajectory.csv", "joint_trajectory.json", "scene.html", *PNGS):
        assert (out / name).is_file(), name
    for name in PNGS:
        data = (out / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE), name
        assert len(data) > 20_000, name  # a real plot, not an empty canvas
    html = (out / "scene.html").read_text()
    assert len(html) > 1_000_000  # plotly.js is embedded: opens offline
    assert "plotly" in html.lower()
    assert '"type":"mesh3d"' in html and '"type":"scatter3d"' in html
    assert '"sliders"' in html and "Plotly.restyle" in html


def test_demo_summary_printed(tmp_path, capsys):
    # a second run reuses the cached grid; --no-html keeps it short
    rc = main(["demo", "--out", str(tmp_path), "--no-html", "--seed", "3"])
    cap = capsys.readouterr()
    assert rc == 0
    for text in ("stage timings (ms)", "grid", "min clearance", "curvature var", "EE error RMS"):
        assert text in cap.out
    assert "[2/5] planning" in cap.err  # progress goes to stderr
    assert not (tmp_path / "scene.html").exists()
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["task"]["seed"] == 3 and rep["tracking"]["seed"] == 3


def test_report_matches_trajectory_csv(demo_report, demo_csv, panda):
    rep, traj = demo_report, demo_csv
    tr, task = rep["trajectory"], rep["task"]
    assert task["goal"] == list(DEMO_GOAL) and task["goal_kind"] == "position"
    assert task["clearance"] == 0.02
    assert traj.joint_names == panda.joint_names == rep["joint_names"]
    assert tr["samples"] == len(traj.t)
    assert tr["duration"] == pytest.approx(traj.t[-1] - traj.t[0], abs=1e-12)
    assert traj.t[0] == 0.0
    np.testing.assert_allclose(traj.q[0], panda.ready, atol=1e-9)
    # the end effector reaches the goal
    assert np.linalg.norm(panda.fk(traj.q[-1])[:3, 3] - np.array(DEMO_GOAL)) < 1e-3


def test_report_clearance_recomputed(demo_report, demo_csv, panda):
    scene = ho.Scene.load(PACKAGED_SCENE)
    delta = demo_report["task"]["clearance"]
    grid = pipeline.scene_grid(
        scene, demo_report["task"]["resolution"], pipeline.reach_bounds(panda)
    )
    assert list(grid.shape) == demo_report["task"]["grid_shape"]
    # the report's figure is the exact clearance at every sample
    cl = pipeline.sampled_clearance(panda, scene, demo_csv.q)
    assert demo_report["trajectory"]["min_clearance"] == pytest.approx(cl.min(), abs=1e-9)
    assert demo_report["trajectory"]["clearance_margin"] == pytest.approx(cl.min() - delta)
    # independently: coal on the collision meshes, every 5th sample, keeps Δ
    ref = CoalReference(panda, scene)
    worst = ref.worst(demo_csv.q[::5])
    assert worst >= delta - 1e-6
    k = int(np.argmin(cl))
    assert cl[k] == pytest.approx(ref.distances(demo_csv.q[k])[0], abs=2e-6)


def test_report_limits_recomputed(demo_report, demo_csv, panda):
    lim = demo_report["limits"]
    qd, qdd, tau = (np.abs(x).max(axis=0) for x in (demo_csv.qd, demo_csv.qdd, demo_csv.tau))
    # the limits used are the URDF's (scale 1 in the demo)
    np.testing.assert_allclose(lim["velocity"]["limit"], panda.velocity_limit)
    np.testing.assert_allclose(lim["torque"]["limit"], panda.effort_limit)
    assert np.all(qd <= panda.velocity_limit * 1.01)
    assert np.all(tau <= panda.effort_limit * 1.01)
    assert np.all(qdd <= np.array(lim["acceleration"]["limit"]) * 1.01)
    for key, peak in (("velocity", qd), ("acceleration", qdd), ("torque", tau)):
        np.testing.assert_allclose(lim[key]["peak"], peak, rtol=1e-12)
        ratio = peak / np.array(lim[key]["limit"])
        assert lim[key]["peak_ratio_max"] == pytest.approx(ratio.max(), rel=1e-12)
    lo, hi = np.array(lim["position"]["lower"]), np.array(lim["position"]["upper"])
    assert np.all(demo_csv.q >= lo - 1e-9) and np.all(demo_csv.q <= hi + 1e-9)


def test_report_path_and_tracking(demo_report, demo_csv, panda):
    tr = demo_report["trajectory"]
    ee = np.array([panda.fk(q)[:3, 3] for q in demo_csv.q])
    length = float(np.linalg.norm(np.diff(ee, axis=0), axis=1).sum())
    assert tr["path_length"] == pytest.approx(length, rel=0.01)
    for key in ("curvature_var", "max_ee_acceleration", "energy"):
        assert tr[key] > 0
    stages = demo_report["stages_ms"]
    for key in ("grid", "search", "ik", "smoothing", "retiming", "certification", "tracking"):
        assert stages[key] >= 0
    trk = demo_report["tracking"]
    assert trk["model_error"] == 0.1 and trk["seed"] == 0
    assert 0 < trk["ee_error_rms"] <= trk["ee_error_max"]
    assert trk["final_error"] <= trk["ee_error_max"]
    assert trk["ee_error_max"] < 0.05  # a tracking error of mm, not of the path's size


def test_joint_trajectory_json(demo, demo_csv):
    msg = json.loads((demo[1] / "joint_trajectory.json").read_text())
    assert msg["joint_names"] == demo_csv.joint_names
    assert len(msg["points"]) == len(demo_csv.t)
    last = msg["points"][-1]
    t_last = last["time_from_start"]["secs"] + 1e-9 * last["time_from_start"]["nsecs"]
    assert t_last == pytest.approx(demo_csv.t[-1], abs=1e-9)
    np.testing.assert_allclose(last["positions"], demo_csv.q[-1])
    back = ho.Trajectory.from_joint_trajectory(msg)
    np.testing.assert_allclose(back.qd, demo_csv.qd)


def test_packaged_scene_is_the_example():
    assert ho.Scene.load(PACKAGED_SCENE) == ho.Scene.load(EXAMPLE_SCENE)


def test_object_mesh_vertices_on_the_surface():
    scene = ho.Scene.load(PACKAGED_SCENE)
    for obj in scene.objects():
        v, f = report.object_mesh(obj)
        assert f.min() >= 0 and f.max() < len(v)
        assert np.abs(obj.distance(v)).max() < 1e-9, obj.name  # rpy applied like the raster


def test_plan_user_scene(user_scene, tmp_path, panda, capsys):
    out = tmp_path / "plan"
    goal = [0.4, -0.25, 0.25]
    rc = main(["plan", str(user_scene), "--goal", *map(str, goal), "--out", str(out), "--no-html"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "my cell" in cap.out
    rep = json.loads((out / "report.json").read_text())
    assert rep["scene"]["name"] == "my cell" and rep["scene"]["objects"] == 3
    assert rep["trajectory"]["min_clearance"] >= 0.02 - 1e-9
    traj = ho.Trajectory.from_csv(out / "trajectory.csv")
    np.testing.assert_allclose(traj.q[0], panda.ready, atol=1e-9)
    assert np.linalg.norm(panda.fk(traj.q[-1])[:3, 3] - np.array(goal)) < 1e-3
    for name in PNGS:
        assert (out / name).read_bytes().startswith(PNG_SIGNATURE)


@pytest.mark.parametrize(
    ("goal", "message"),
    [
        (["0.4", "0.1"], "error: --goal takes 3 numbers (position x y z, m), 7 (joint"),
        (
            ["0.45", "0.25", "0.1"],
            "error: --goal (0.45, 0.25, 0.1) lies inside the obstacle 'crate'",
        ),
        (["3", "0", "0.3"], "error: --goal (3, 0, 0.3) is out of reach of panda"),
        (["0"] * 7, "error: --goal joints outside the limits: panda_joint4 = 0 not in"),
    ],
)
def test_plan_bad_goal(user_scene, tmp_path, capsys, goal, message):
    rc = main(["plan", str(user_scene), "--goal", *goal, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert message in err
    assert "Traceback" not in err
    assert not (tmp_path / "report.json").exists()


def test_plan_bad_input_messages(user_scene, tmp_path, capsys):
    cases = [
        (["plan", str(tmp_path / "missing.yaml"), "--goal", "0.4", "0", "0.3"], "cannot read"),
        (["plan", str(user_scene), "--start", "0", "0", "0", "--goal", "0.4", "0", "0.3"],
         "error: --start takes 7 finite joint angles"),
        (["plan", str(user_scene), "--goal", "0.4", "0", "0.3", "--clearance", "-1"],
         "error: --clearance must be a finite number >= 0, got -1.0"),
        (["demo", "--out", str(tmp_path), "--resolution", "0"],
         "error: --resolution must be a finite number > 0"),
    ]  # fmt: skip
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err
    with pytest.raises(SystemExit) as exc:  # argparse: usage and exit code 2
        main(["plan", str(user_scene), "--goal", "0.4", "0", "0.3", "--robot", "abb"])
    assert exc.value.code == 2
    assert "invalid choice: 'abb'" in capsys.readouterr().err

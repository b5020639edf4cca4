"""`closerange bench`: the quick run end to end through `python -m closerange` (speed is
reported, not tested), and the pieces it is made of."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from closerange import bench

ROOT = Path(__file__).resolve().parents[2]


def run_cli(*args, timeout=300):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "python"))
    return subprocess.run(
        [sys.executable, "-m", "closerange", *args], capture_output=True, text=True, env=env, timeout=timeout
    )


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "out.json"
    proc = run_cli("bench", "--quick", "--json", str(out))
    return proc, out


def test_quick_bench_runs_and_prints_the_table(quick):
    proc, _ = quick
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    for stage in ("reachability", "self_filter", "sensor_sets", "fusion", "octree", "distance", "whole frame"):
        assert stage in text
    assert "0.10 m" in text and "≤ 5" in text  # the resolution and its SPEC §4 target
    assert "paper" in text and "283" in text  # the paper's figures beside ours
    assert "load average" in text and "cores" in text
    assert "ratio" in text and "traversal's O ⊆ ours" in text
    assert "peak memory" in text
    assert "the stream" in text and "p95" in text
    assert "the moving stream" in text and "velocity limits" in text and "SPEC §4 right" in text
    assert "C(t) swept" in text and "frames measured" in text
    assert "Traceback" not in proc.stderr


def test_quick_bench_json_has_all_figures(quick):
    proc, out = quick
    assert proc.returncode == 0, proc.stderr
    report = json.loads(out.read_text())
    for key in ("machine", "scenario", "resolutions", "paper_ms", "containment_check", "memory", "stages"):
        assert key in report
    assert report["machine"]["cores"] >= 1 and report["machine"]["cpu"]
    assert len(report["machine"]["load_average"]) == 3
    assert report["scenario"]["sample_points"] >= 462
    assert report["scenario"]["sensors"] == ["kinect_left", "kinect_right", "laser_front_left", "laser_rear_right"]
    assert list(report["resolutions"]) == ["0.10"]
    run = report["resolutions"]["0.10"]
    assert run["frames"] >= 1
    for method in ("projection_ms", "traversal_ms"):
        assert set(run[method]) == set(bench.STAGES)
        for stage in ("reachability", "self_filter", "sensor_sets", "total"):
            assert run[method][stage] > 0, (method, stage)
        assert run[method]["total"] >= run[method]["sensor_sets"]
    assert run["ratio"] > 0
    # the containment check ran on every frame, and the fused obstacles are not empty
    assert report["containment_check"] == "per sensor and fused"
    c = run["containment"]
    assert c["frames"] == run["frames"] and c["traversal_voxels"] > 0 and c["projection_voxels"] > 0
    assert c["contained"] is True and c["missing_voxels"] == 0
    assert set(c["per_sensor_missing"]) == {"kinect_left", "kinect_right", "laser_front_left", "laser_rear_right"}
    assert not any(c["per_sensor_missing"].values())
    stream = run["stream"]
    assert report["scenario"]["stream"]["seconds"] == bench.QUICK_STREAM_SECONDS
    assert stream["frames"] == stream["of"] == report["scenario"]["stream"]["stamps"] - 10  # less the 0.1 s lead-in
    assert set(stream["median_ms"]) == set(bench.STAGES) and stream["median_ms"]["total"] > 0
    assert stream["median_ms"]["total"] <= stream["total_p95_ms"] <= stream["total_max_ms"]
    assert 1 <= stream["swept_frames"] <= stream["frames"] and stream["meets_target"] in (True, False)
    # p50 / p95 / max per stage of the stream, and every frame's row
    for stage in bench.STAGES:
        x = stream["stats_ms"][stage]
        assert x["p50"] <= x["p95"] <= x["max"] and x["frames"] == stream["frames"]
    assert len(stream["per_frame"]) == stream["frames"]
    # the moving stream: every frame measured here (0.2 s), p50 / p95 / max per stage, the right-hand target
    moving = run["moving"]
    assert report["scenario"]["moving"]["seconds"] == bench.QUICK_MOVING_SECONDS
    assert moving["frames"] == moving["of"] == len(moving["per_frame"]) >= 20
    for stage in bench.STAGES:
        x = moving["stats_ms"][stage]
        assert 0 <= x["p50"] <= x["p95"] <= x["max"] and x["frames"] == moving["frames"]
    assert moving["target_max_ms"] == 10.0 and moving["meets_target"] == (moving["stats_ms"]["total"]["max"] <= 10.0)
    assert moving["swept_frames"] >= moving["joint_state_frames"] // 6 >= 3
    # with two cores: the sweep thread, then two sensor threads beside it, over the same frames
    if report["machine"]["allowed_cores"] >= 2:
        for key, threads in (("moving_sweep_thread", 1), ("moving_two_threads", 2)):
            x = run[key]
            assert x["threads"] == threads and x["background_sweep"] is True
            assert x["frames"] == moving["frames"] and x["swept_frames"] == moving["swept_frames"]
        assert "two sensor threads" in proc.stdout
    mem = report["memory"]
    assert mem["resolution"] == 0.10 and mem["projection_peak_mb"] > 0 and mem["meets_target"] is None
    assert 0 < mem["before_pipeline_mb"] <= mem["after_build_mb"] <= mem["projection_peak_mb"] <= mem["peak_mb"]


def test_frames_are_the_default_scene_with_every_sensor_new():
    frame_set = bench.simulate_frames(1)
    (frame,) = frame_set.frames
    assert frame.stamp == bench.FRAME_START
    assert frame.joint_stamps[-1] == frame.stamp and np.all(np.diff(frame.joint_stamps) > 0)
    assert frame.joint_positions.shape == (len(frame.joint_stamps), len(frame_set.joint_names))
    assert frame.ranges["kinect_left"].shape == (480, 640) and frame.ranges["kinect_left"].dtype == np.float32
    assert frame.ranges["laser_front_left"].shape == (541,)
    # the person is in view: a good part of the image has depth
    assert np.isfinite(frame.ranges["kinect_left"]).mean() > 0.3
    setup = bench.setup_at(0.05)
    assert setup.close_range.resolution == 0.05 and bench.setup_at(0.10).close_range.resolution == 0.10
    data = bench.messages(setup, frame.ranges)
    image = data["kinect_right"]
    assert (image.width, image.height, image.encoding, image.step) == (640, 480, "32FC1", 2560)
    assert np.array_equal(image.array(), frame.ranges["kinect_right"], equal_nan=True)


def test_stream_is_the_default_scene_at_its_own_rates():
    steps = bench.simulate_stream(0.2)
    stamps = [s.stamp for s in steps]
    assert stamps == sorted(set(stamps)) and stamps[0] == pytest.approx(bench.STREAM_START - bench.JOINT_LEAD)
    joints = [s for s in steps if s.q is not None]
    assert len(joints) == 30 and all(s.q.shape == (7,) for s in joints)  # 100 Hz over 0.3 s
    seen = {}
    for s in steps:
        for name in s.ranges:
            seen.setdefault(name, []).append(s.stamp)
    assert sorted(seen) == ["kinect_left", "kinect_right", "laser_front_left", "laser_rear_right"]

    def expected(rate):  # stamps k / rate in [start, start + 0.2)
        return sum(1 for k in range(2000) if bench.STREAM_START - 1e-9 <= k / rate < bench.STREAM_START + 0.2 - 1e-9)

    assert len(seen["kinect_left"]) == expected(15.0) and len(seen["laser_front_left"]) == expected(12.5)
    assert all(t >= bench.STREAM_START for ts in seen.values() for t in ts)
    # cameras at 15 Hz fall between joint states at 100 Hz: those stamps have sensor data only
    assert any(s.q is None and s.ranges for s in steps)


def test_stream_survives_the_file_handed_to_the_subprocess(tmp_path):
    stream = [
        bench.StreamStep(4.4, np.zeros(2)),
        bench.StreamStep(4.5, None, {"a": np.ones(3, np.float32)}),
        bench.StreamStep(4.51, np.ones(2), {"b": np.zeros((2, 2), np.float32)}),
    ]
    path = tmp_path / "frames.npz"
    bench.save_frames(bench.FrameSet([], ["j1", "j2"], 500, 0.0, stream), path)
    back = bench.load_stream(np.load(path))
    assert [s.stamp for s in back] == [4.4, 4.5, 4.51]
    assert back[1].q is None and np.array_equal(back[2].q, np.ones(2)) and np.array_equal(back[0].q, np.zeros(2))
    assert sorted(back[1].ranges) == ["a"] and np.array_equal(back[2].ranges["b"], np.zeros((2, 2)))


def test_frames_survive_the_file_handed_to_the_subprocess(tmp_path):
    frames = [
        bench.Frame(
            4.5 + k,
            np.array([4.4 + k, 4.5 + k]),
            np.full((2, 3), float(k)),
            {"a": np.arange(6, dtype=np.float32).reshape(2, 3) + k, "b": np.array([np.inf, 1.0], np.float32)},
        )
        for k in range(2)
    ]
    path = tmp_path / "frames.npz"
    bench.save_frames(bench.FrameSet(frames, ["j1", "j2", "j3"], 500, 0.0), path)
    npz = np.load(path)
    assert int(npz["count"]) == 2 and [str(n) for n in npz["joint_names"]] == ["j1", "j2", "j3"]
    for k, frame in enumerate(frames):
        back = bench.load_frame(npz, k)
        assert back.stamp == frame.stamp and np.array_equal(back.joint_stamps, frame.joint_stamps)
        assert np.array_equal(back.joint_positions, frame.joint_positions)
        assert sorted(back.ranges) == ["a", "b"]
        assert np.array_equal(back.ranges["a"], frame.ranges["a"]) and np.array_equal(
            back.ranges["b"], frame.ranges["b"]
        )


def test_peak_memory_is_the_childs_own_not_the_parents():
    ballast = np.ones(200 * 2**20 // 8)  # 200 MB resident in this (parent) process
    code = "from closerange.bench import _maxrss_mb; print(_maxrss_mb())"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "python"))
    child = float(
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    )
    assert ballast.sum() > 0 and 0 < child < 150


def test_medians_discard_the_warm_up_frame():
    timings = [dict.fromkeys(bench.STAGES, 100.0)] + [{s: float(v) for s in bench.STAGES} for v in (1, 3, 2)]
    assert bench.medians(timings) == dict.fromkeys(bench.STAGES, 2.0)
    assert bench.medians(timings[:1]) == dict.fromkeys(bench.STAGES, 100.0)  # one frame: nothing to discard


def test_paper_figures_add_up_to_about_280_ms():
    assert bench.PAPER_MS["total"] == pytest.approx(283.0)


def test_bad_arguments_are_one_line_errors():
    proc = run_cli("bench", "--frames", "0", "--no-traversal")
    assert proc.returncode != 0 and "--frames" in proc.stderr and "Traceback" not in proc.stderr
    proc = run_cli("bench", "--only", "-0.1")
    assert proc.returncode != 0 and "--only" in proc.stderr and "Traceback" not in proc.stderr


def test_moving_stream_is_admissible_and_at_the_velocity_limits():
    """Every arm joint within its position limits and at most at its velocity limit, one at it at
    every step (the transfer time between joint states is the time between them); the platform at
    its maximum x, y and yaw velocities in B at once."""
    sim = bench.moving_simulator(0.5)
    joints = {j.name: j for j in sim.robot.joints}
    names = sim.joint_names
    limits = np.array([[joints[n].lower, joints[n].upper, joints[n].max_velocity] for n in names])
    dt = 0.01
    ts = bench.STREAM_START - bench.JOINT_LEAD + dt * np.arange(300)  # 3 s: joints reverse at their limits
    q = np.array([sim.scene.joints.positions(names, t) for t in ts])
    assert np.all(q >= limits[:, 0] - 1e-9) and np.all(q <= limits[:, 1] + 1e-9)
    speed = np.abs(np.diff(q, axis=0)) / dt
    assert np.all(speed <= limits[:, 2] * (1 + 1e-9))
    assert np.allclose((speed / limits[:, 2]).max(axis=1), 1.0)  # some joint at its limit in every step
    assert np.any(np.isclose(q, limits[:, 0]) | np.isclose(q, limits[:, 1]), axis=0).sum() >= 1  # reversed at a limit
    platform = sim.setup.robot.platform
    for t in ts[:50]:
        T0, T1 = sim.scene.platform.T_world_base(t), sim.scene.platform.T_world_base(t + 1e-4)
        step = np.linalg.inv(T0) @ T1  # the motion in B
        v = np.array([step[0, 3], step[1, 3], np.arctan2(step[1, 0], step[0, 0])]) / 1e-4
        assert np.allclose(v, [platform.max_velocity_x, platform.max_velocity_y, platform.max_velocity_yaw], rtol=1e-3)


def test_moving_stream_sweeps_c_t_and_moves_every_sensor_at_every_joint_state():
    """Fused as the bench fuses it: C(t) is swept anew at least once per reach_slack of motion, and
    at every frame with new odometry every sensor is classified anew (its frame moved in B)."""
    steps = bench.simulate_moving_stream(0.15)
    assert all(s.odom is not None for s in steps if s.q is not None)
    rows, of = bench.fuse_stream(steps, list(bench.moving_simulator(0.15).joint_names), bench.setup_at(0.10))
    assert len(rows) == of >= 15
    joint_rows = [r for r in rows if r["joint_state"]]
    swept = [r["reach_swept"] for r in joint_rows]
    # τ = 10 ms per joint state at the limits, reach_slack 50 ms: a new sweep at least every 6th (the
    # next one, started at half the slack, takes over every third; where the first falls depends on
    # the lead-in's joint states)
    assert all(any(swept[k : k + 6]) for k in range(len(swept) - 5))
    assert sum(r["reach_background"] for r in joint_rows) >= len(joint_rows) // 4
    assert all(r["reachable_voxels"] > 0 for r in rows)
    sensors = 4
    for r in joint_rows:
        if r["stale_sensors"]:
            continue
        assert r["sensors_classified"] == sensors, r
    # a frame with a new sensor frame filters it; a frame without filters nothing
    assert all(r["sensors_filtered"] == r["new_sensors"] for r in rows)


def test_moving_stream_with_the_sweep_thread_gives_the_same_frames():
    """The next sweep of C(t) on its own thread, and that with two sensor threads: the same rows as
    one thread without it, timings aside (which sweep serves a frame follows from the joint states
    alone), and the next sweep takes over."""
    steps = bench.simulate_moving_stream(0.15)
    names = list(bench.moving_simulator(0.15).joint_names)
    rows = {bg: bench.fuse_stream(steps, names, bench.setup_at(0.10), background_sweep=bg)[0] for bg in (False, True)}
    two = bench.fuse_stream(steps, names, bench.setup_at(0.10), background_sweep=True, threads=2)[0]
    strip = {
        bg: [{k: v for k, v in r.items() if k not in ("timings_ms", "reach_waited")} for r in rows[bg]] for bg in rows
    }
    assert strip[True] == strip[False]
    assert [{k: v for k, v in r.items() if k not in ("timings_ms", "reach_waited")} for r in two] == strip[False]
    assert sum(r["reach_background"] for r in rows[True]) >= 3
    assert not any(r["reach_waited"] for r in rows[False])
    assert all(0.0 <= r["timings_ms"]["reach_wait"] <= r["timings_ms"]["reachability"] for r in rows[True])


def test_work_flags_of_the_standing_stream():
    """The stream as it is (the platform stands): a frame that brings only a joint state and does
    not sweep C(t) filters and classifies nothing; a sweep classifies every sensor that has a
    frame; a new sensor frame is filtered and classified."""
    steps = bench.simulate_stream(0.25)
    from closerange.sim import Simulator, default_scene_path, load_scene

    names = list(Simulator(load_scene(default_scene_path())).joint_names)
    rows, _ = bench.fuse_stream(steps, names, bench.setup_at(0.10))
    have = 0
    seen: set = set()
    for r, step in zip(rows, [s for s in steps if s.stamp >= bench.STREAM_START - 1e-9]):
        seen |= set(step.ranges)
        assert r["sensors_filtered"] == len(step.ranges)
        if r["reach_swept"]:
            assert r["sensors_classified"] == len(seen) - len(r["stale_sensors"])
        else:
            assert r["sensors_classified"] == len(step.ranges)
        have += not r["reach_swept"] and not step.ranges
    assert have > 5  # frames that did neither


def test_stream_stats_take_percentiles_over_the_frames():
    rows = [
        {"timings_ms": {s: float(v) for s in bench.STAGES}, "reach_swept": v % 10 == 0, "new_sensors": v % 5 == 0}
        for v in range(1, 101)
    ]
    stats = bench.stream_stats(rows)
    assert stats["total"] == {"p50": 50.5, "p95": 96.0, "max": 100.0, "frames": 100}
    assert stats["reachability_swept"]["frames"] == 10 and stats["reachability_swept"]["max"] == 100.0
    assert stats["reachability_advanced"]["max"] == 99.0
    assert stats["total_new_sensor_data"]["p50"] == 52.5 and stats["total_new_sensor_data"]["p95"] == 100.0
    assert bench.spread([]) is None

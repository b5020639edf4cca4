"""closerange coverage (SPEC §3.3): the definitions on scenes whose answer is known, the bag path
against `closerange run`, candidates, greedy choice, engines (processes, a real Dask LocalCluster)
and one-line errors. Small sensors, short scenes, 0.1 m voxels in a small box: seconds per test."""

import json
import math
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from closerange import coverage as cv
from closerange.errors import CloserangeError
from closerange.monitor import Monitor
from closerange.setup import load_setup

DATA = Path(__file__).resolve().parents[2] / "python" / "closerange" / "data"
FORWARD = [-math.pi / 2, 0.0, -math.pi / 2]  # optical z along B's x
DOWN = [math.pi, 0.0, 0.0]  # optical z along −z


def camera(name, xyz, rpy, *, width=64, height=48, fov=(60.0, 45.0), invalid="free", rng=(0.1, 7.0), rate=20.0):
    return {
        "name": name,
        "type": "depth_camera",
        "frame": "base_link",
        "pose": {"xyz": list(xyz), "rpy": list(rpy)},
        "width": width,
        "height": height,
        "fov": {"horizontal": fov[0], "vertical": fov[1]},
        "range": {"min": rng[0], "max": rng[1]},
        "topic": f"/{name}/depth/image_raw",
        "invalid": invalid,
        "noise": {"sigma": [0.0, 0.0, 0.0], "k": 0.0},
        "rate": rate,
    }


def laser(name, xyz, yaw, rate=20.0):
    return {
        "name": name,
        "type": "laser_scanner",
        "frame": "base_link",
        "pose": {"xyz": list(xyz), "rpy": [0.0, 0.0, yaw]},
        "angle": {"min": -135.0, "max": 135.0, "increment": 2.0},
        "range": {"min": 0.05, "max": 8.0},
        "topic": f"/{name}/scan",
        "invalid": "free",
        "noise": {"sigma": [0.0, 0.0, 0.0], "k": 0.0},
        "rate": rate,
    }


def write_setup(tmp_path, sensors, name="setup.yaml", bounds=((-1.6, -1.6, 0.0), (1.6, 1.6, 2.2)), odometry=None):
    text = {
        "robot": {
            "urdf": str(DATA / "robots" / "omni_lwr.urdf"),
            "base_frame": "base_link",
            "platform": {"max_velocity": {"x": 1.0, "y": 1.0, "yaw": 1.5}},
        },
        "close_range": {"resolution": 0.1, "bounds": {"min": list(bounds[0]), "max": list(bounds[1])}},
        "sensors": sensors,
    }
    if odometry:
        text["topics"] = {"odometry": odometry}
    path = tmp_path / name
    path.write_text(json.dumps(text))  # JSON is YAML
    return path


def write_scene(tmp_path, body, name="scene.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


EMPTY = """\
duration: 0.15
floor: false
noise: {enabled: false}
"""


# ---------------------------------------------------------------------------------------------
# Closed form: one camera, an empty room, a fixed arm


def _pyramid_counts(setup, reachable):
    """Counts of C voxels (a) whose whole cube lies inside the camera's field of view (one pixel in
    from its edge rays), (b) that a cube within r√3/2 of it could touch: the projection's free space
    must lie between the two."""
    s = setup.sensors[0]
    lattice = Monitor(setup).lattice
    r = lattice.resolution
    nx, ny, nz = lattice.dims
    z, y, x = np.nonzero(reachable)
    centres = (np.stack([x, y, z], 1) + np.asarray(lattice.min_cell) + 0.5) * r
    T = np.linalg.inv(np.asarray(s.T_frame_sensor))
    tan_h, tan_v = ((s.width - 1) / 2) / s.fx, ((s.height - 1) / 2) / s.fy

    def halfspaces(p, shrink_h=0.0, shrink_v=0.0):
        q = p @ T[:3, :3].T + T[:3, 3]
        th, tv = tan_h - shrink_h, tan_v - shrink_v
        nh, nv = math.hypot(1, th), math.hypot(1, tv)
        return np.stack(
            [
                (q[:, 0] - th * q[:, 2]) / nh,
                (-q[:, 0] - th * q[:, 2]) / nh,
                (q[:, 1] - tv * q[:, 2]) / nv,
                (-q[:, 1] - tv * q[:, 2]) / nv,
                s.range_min - q[:, 2],
                q[:, 2] - s.range_max,
            ],
            1,
        )

    corners = np.array([[i, j, k] for i in (-0.5, 0.5) for j in (-0.5, 0.5) for k in (-0.5, 0.5)]) * r
    inside = np.ones(len(centres), bool)
    for c in corners:
        inside &= (halfspaces(centres + c, 1.0 / s.fx, 1.0 / s.fy) <= 0).all(axis=1)
    near = (halfspaces(centres) <= r * math.sqrt(3) / 2).all(axis=1)
    return int(inside.sum()), int(near.sum())


def test_closed_form_one_camera_empty_room_fixed_arm(tmp_path):
    setup = load_setup(write_setup(tmp_path, [camera("cam", (0.65, 0.0, 0.3), FORWARD, fov=(100.0, 80.0))]))
    entry = cv.evaluate_scene(setup, scene_path=str(write_scene(tmp_path, EMPTY)))
    monitor = Monitor(setup)
    monitor.add_joint_state(0.0, monitor.joint_names, np.zeros(len(monitor.joint_names)))
    reachable = monitor.update(0.0).reachable_mask()
    inner, outer = _pyramid_counts(setup, reachable)
    assert inner > 100 and outer < 0.8 * reachable.sum()  # a real part of C(t) in view, and a real part not
    frames = entry["per_frame"][0]
    assert entry["frames"] == len(frames["stamp"]) == 15
    for n, observed, two, hidden in zip(
        frames["reachable_voxels"], frames["observed"], frames["observed_2plus"], frames["robot_hidden"]
    ):
        assert n == int(reachable.sum())  # the arm is fixed: C(t) is the same in every frame
        assert inner <= observed <= outer
        assert two == 0 and hidden == 0  # one sensor; the robot is behind it
    assert inner / reachable.sum() <= entry["observed"] <= outer / reachable.sum()
    assert entry["unknown"] == pytest.approx(1 - entry["observed"])
    assert entry["per_sensor"]["cam"]["observed"] == pytest.approx(entry["observed"])
    assert entry["per_sensor"]["cam"]["unique"] == pytest.approx(entry["observed"])
    # the weights are 1 / (1 + d / 0.5 m): every weighted fraction lies in (0, 1), and the far half of
    # the field of view pulls the weighted observed fraction below the plain one here
    assert 0 < entry["weighted"]["observed"] < entry["observed"]


def test_sensor_looking_away_contributes_nothing_and_removing_sensors_never_increases(tmp_path):
    sensors = [
        camera("front", (0.65, 0.0, 0.3), FORWARD),
        laser("scan", (0.62, 0.0, 0.2), 0.0),
        camera("away", (1.55, 0.0, 1.0), FORWARD),
    ]  # at the box's edge, looking out of it
    setup = load_setup(write_setup(tmp_path, sensors))
    scene = write_scene(
        tmp_path,
        """\
    duration: 0.15
    floor: true
    noise: {enabled: false}
    static:
      - {type: box, name: crate, size: [0.3, 0.3, 0.6], pose: {xyz: [1.1, 0.2, 0.3]}}
    robot:
      joints:
        sinusoids: {lwr_joint_1: {amplitude: 0.2, period: 1.0}}
    """,
    )
    full = cv.evaluate_scene(setup, scene_path=str(scene))
    assert full["per_sensor"]["away"] == {
        "observed": 0.0,
        "unique": 0.0,
        "weighted_observed": 0.0,
        "weighted_unique": 0.0,
    }
    without = cv.evaluate_scene(setup, ["front", "scan"], scene_path=str(scene))
    for key in ("observed", "observed_2plus", "robot_hidden"):
        assert without[key] == full[key]
        assert without["weighted"][key] == full["weighted"][key]
    assert full["observed_2plus"] > 0  # the camera and the scanner overlap
    for subset in (["front"], ["scan"]):
        part = cv.evaluate_scene(setup, subset, scene_path=str(scene))
        a, b = part["per_frame"][0], without["per_frame"][0]
        assert a["stamp"] == b["stamp"]  # every sensor at 20 Hz: the same fused frames
        assert all(x <= y for x, y in zip(a["observed"], b["observed"]))
        assert all(x <= y + 1e-12 for x, y in zip(a["weighted_observed"], b["weighted_observed"]))
        assert part["observed"] <= without["observed"]
        assert part["observed_2plus"] == 0
        assert part["per_sensor"][subset[0]]["observed"] == pytest.approx(part["observed"])
        # unique: what the other one does not see; own + other's unique ≤ observed of both
        other = "scan" if subset == ["front"] else "front"
        assert without["per_sensor"][subset[0]]["unique"] == pytest.approx(
            without["observed"] - without["per_sensor"][other]["observed"]
        )


def test_blind_spot_found_where_planted(tmp_path):
    # A wide camera high above the robot looking down sees everything down to a backdrop below the
    # box; a dark crate (no depth) beside the robot leaves the column of its rays unknown.
    eye, crate = np.array([0.0, 0.0, 2.8]), np.array([0.05, 1.1, 0.15])
    sensors = [camera("top", eye, DOWN, width=96, height=96, fov=(120.0, 120.0), invalid="unknown", rng=(0.1, 5.0))]
    setup = load_setup(write_setup(tmp_path, sensors))
    backdrop = """\
    duration: 0.05
    floor: false
    noise: {enabled: false}
    static:
      - {type: box, name: backdrop, size: [40.0, 40.0, 0.2], pose: {xyz: [0.0, 0.0, -0.2]}}
    """
    plain = cv.evaluate_scene(setup, scene_path=str(write_scene(tmp_path, backdrop, "plain.yaml")))
    planted = cv.evaluate_scene(
        setup,
        scene_path=str(
            write_scene(
                tmp_path,
                backdrop
                + (
                    f"  - {{type: box, name: dark_crate, dark: true, size: [0.2, 0.2, 0.3], pose: {{xyz: {crate.tolist()}}}}}\n"
                ),
                "planted.yaml",
            )
        ),
    )

    def near_crate(entry):
        """Spots whose centroid lies within 0.2 m of the crate's line of sight."""
        axis = (crate - eye) / np.linalg.norm(crate - eye)
        out = []
        for spot in entry["blind_spots"]:
            offset = np.asarray(spot["centroid"]) - eye
            if np.linalg.norm(offset - offset.dot(axis) * axis) < 0.2:
                out.append(spot)
        return out

    assert not near_crate(plain)
    found = near_crate(planted)
    assert found, planted["blind_spots"]
    spot = found[0]
    assert spot["voxels"] >= 4 and spot["frames_seen"] == planted["frames"]  # there in every frame
    assert spot["nearest_distance"] < 0.8  # beside the robot
    assert planted["observed"] < plain["observed"]


# ---------------------------------------------------------------------------------------------
# A recording: the same fractions as `closerange run` implies, frame by frame


MOVING = """\
duration: 0.3
seed: 3
people:
  - name: visitor
    waypoints: [[0.0, 1.3, 0.9, 3.14], [0.3, 1.1, 0.8, 3.0]]
robot:
  joints:
    sinusoids: {lwr_joint_1: {amplitude: 0.3, period: 1.0}, lwr_joint_2: {amplitude: 0.2, period: 0.8}}
"""


def test_bag_fractions_equal_what_run_implies_and_equal_the_simulation(tmp_path, run_cli):
    from closerange.run import run
    from closerange.sim import simulate

    sensors = [
        camera("front", (0.65, 0.0, 0.5), FORWARD, invalid="unknown", rate=15.0),
        laser("scan", (0.62, 0.3, 0.2), 0.7, rate=12.5),
    ]
    setup_path = write_setup(tmp_path, sensors)
    setup = load_setup(setup_path)
    scene = write_scene(tmp_path, MOVING)
    simulate(scene, tmp_path / "bag", progress=False, setup=setup)
    run(setup_path, tmp_path / "bag", tmp_path / "run", progress=False)
    records = [json.loads(line) for line in (tmp_path / "run" / "results.jsonl").read_text().splitlines()]

    from_bag = cv.evaluate_bag(setup, tmp_path / "bag")
    frames = from_bag["per_frame"][0]
    assert from_bag["frames"] == len(records) == len(frames["stamp"]) > 30  # 100 Hz joints + 15 Hz camera
    for record, stamp, reach, observed in zip(records, frames["stamp"], frames["reachable_voxels"], frames["observed"]):
        assert stamp == record["stamp"]
        assert reach == record["reachable_voxels"]
        # observed = ∪ (P_i ∪ O_i ∪ F_i) ∩ C(t) = O(t) ∪ F(t) of the fusion
        assert observed == record["obstacle_voxels"] + record["free_voxels"]
    assert any(o > 0 for o in frames["observed"])

    result = run_cli("coverage", setup_path, "--bag", tmp_path / "bag", "--workers", "1", "--out", tmp_path / "cov")
    assert result.returncode == 0, result.stderr
    entry = json.loads((tmp_path / "cov" / "coverage.json").read_text())["sets"][0]
    assert entry["name"] == "setup" and entry["per_frame"][0]["observed"] == frames["observed"]
    assert entry["weighted"] == from_bag["weighted"]

    simulated = cv.evaluate_scene(setup, scene_path=str(scene))
    assert simulated["per_frame"][0] == dict(frames, scene=simulated["per_frame"][0]["scene"])
    for key in ("observed", "observed_2plus", "robot_hidden", "unknown", "weighted", "per_sensor"):
        assert simulated[key] == from_bag[key]


# ---------------------------------------------------------------------------------------------
# Candidates, ranking, greedy choice, engines


CANDIDATES = """\
sensors:
  - {like: front, name: left_cam, pose: {xyz: [0.0, 0.4, 0.5], rpy: [-1.5708, 0.0, 0.0]}}
  - {like: front, name: sky_cam, pose: {xyz: [0.0, 0.0, 2.1], rpy: [0.0, 0.0, 0.0]}}
sets:
  - {name: front_only, sensors: [front]}
  - {name: both_cams, sensors: [front, left_cam]}
choose: {k: 2, base: [scan]}
"""


@pytest.fixture(scope="module")
def candidate_inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("candidates")
    setup = write_setup(d, [camera("front", (0.65, 0.0, 0.5), FORWARD), laser("scan", (0.62, 0.3, 0.2), 0.7)])
    scene_a = write_scene(d, "duration: 0.05\nfloor: true\nnoise: {enabled: false}\n", "a.yaml")
    scene_b = write_scene(
        d,
        """\
    duration: 0.05
    noise: {enabled: false}
    people:
      - {name: p, waypoints: [[0.0, 0.2, 1.2, 0.0], [0.1, 0.25, 1.2, 0.0]]}
    """,
        "b.yaml",
    )
    cand = d / "candidates.yaml"
    cand.write_text(CANDIDATES)
    return setup, [str(scene_a), str(scene_b)], cand


def _numbers(report):
    keep = (
        "name",
        "sensors",
        "frames",
        "observed",
        "observed_2plus",
        "robot_hidden",
        "unknown",
        "weighted",
        "per_sensor",
        "blind_spots",
        "per_frame",
    )
    return [{k: s[k] for k in keep} for s in report["sets"]], report.get("ranking"), report.get("choice")


@pytest.fixture(scope="module")
def one_worker(candidate_inputs, tmp_path_factory):
    setup, scenes, cand = candidate_inputs
    return cv.coverage(
        setup, scenes, candidates=cand, out=tmp_path_factory.mktemp("w1"), workers=1, progress=False, pictures=False
    )


def test_candidates_ranking_and_greedy_choice(one_worker):
    report = one_worker
    names = [s["name"] for s in report["sets"]]
    assert names == ["setup", "front_only", "both_cams", "choice"]
    by_name = {s["name"]: s for s in report["sets"]}
    assert report["ranking"][0] in names and sorted(report["ranking"]) == sorted(names)
    weighted = [by_name[n]["weighted"]["observed"] for n in report["ranking"]]
    assert weighted == sorted(weighted, reverse=True)
    picks = report["choice"]
    assert len(picks) == 2 and picks[0]["sensor"] != picks[1]["sensor"]
    assert all(p["marginal_gain"] >= 0 for p in picks)
    assert picks[-1]["weighted_observed"] == by_name["choice"]["weighted"]["observed"]
    assert by_name["choice"]["sensors"][0] == "scan"  # the base comes first, then the picks
    assert picks[0]["weighted_observed"] == max(picks[0]["candidates"].values())
    # a camera looking up out of the box adds nothing: it is never the best pick while another adds something
    assert picks[0]["sensor"] != "sky_cam"
    assert picks[0]["candidates"]["sky_cam"] == min(picks[0]["candidates"].values())
    assert by_name["setup"]["frames"] == 10  # two scenes of 0.05 s at 100 Hz
    assert [p["scene"] for p in by_name["setup"]["per_frame"]] == report["source"]["scenes"]


def test_results_do_not_depend_on_the_number_of_workers_or_the_engine(candidate_inputs, one_worker, tmp_path):
    setup, scenes, cand = candidate_inputs
    pooled = cv.coverage(setup, scenes, candidates=cand, out=tmp_path / "w2", workers=2, progress=False, pictures=False)
    assert pooled["engine"] == "processes"
    assert _numbers(pooled) == _numbers(one_worker)
    dask = cv.coverage(
        setup,
        scenes,
        candidates=cand,
        out=tmp_path / "dask",
        workers=2,
        scheduler="local",
        progress=False,
        pictures=False,
    )
    assert dask["engine"] == "dask LocalCluster"
    assert _numbers(dask) == _numbers(one_worker)


def test_cli_writes_json_plots_pictures_and_recording(run_cli, tmp_path):
    setup = write_setup(tmp_path, [camera("front", (0.65, 0.0, 0.5), FORWARD), laser("scan", (0.62, 0.3, 0.2), 0.7)])
    scene = write_scene(tmp_path, "duration: 0.1\nnoise: {enabled: false}\n")
    cand = tmp_path / "c.yaml"
    cand.write_text("sensors:\n  - {like: front, name: left_cam, pose: {xyz: [0.0, 0.4, 0.5], rpy: [-1.5708, 0, 0]}}\n")
    out = tmp_path / "out"
    result = run_cli("coverage", setup, scene, "--candidates", cand, "-k", "1", "--workers", "1", "--out", out)
    assert result.returncode == 0, result.stderr
    assert "choice 1: left_cam" in result.stdout
    report = json.loads((out / "coverage.json").read_text())
    assert report["choice"][0]["sensor"] == "left_cam"
    for name in ("coverage_time.png", "per_sensor.png", "choice.png", "coverage.rrd"):
        assert (out / name).stat().st_size > 1000, name
    assert list((out / "blind_spots").glob("setup_1.png"))
    assert not list(out.glob(".renders-*"))  # the shared renders are removed


@pytest.mark.parametrize(
    "text, key",
    [
        ("sensors: [{like: nope, name: a}]\n", "sensors[0].like"),
        ("sensors: [{like: front, name: a, frame: no_link}]\n", "sensors[0].frame"),
        ("sensors: [{like: front, name: a, colour: red}]\n", "sensors[0].colour"),
        ("sensors: [{like: front, name: front}]\n", "sensors[0].name"),
        ("sets: [{name: s, sensors: [front, ghost]}]\n", "sets[0].sensors[1]"),
        ("sets: [{name: setup, sensors: [front]}]\n", "sets[0].name"),
        ("choose: {k: 0}\n", "choose.k"),
        ("choose: {k: 1, from: [front], base: [front]}\n", "choose.from"),
        ("pick: 2\n", "pick"),
    ],
)
def test_bad_candidate_file_is_one_line_naming_the_key(run_cli, tmp_path, text, key):
    setup = write_setup(tmp_path, [camera("front", (0.65, 0.0, 0.5), FORWARD)])
    cand = tmp_path / "c.yaml"
    cand.write_text(text)
    result = run_cli("coverage", setup, "--candidates", cand, "--out", tmp_path / "out")
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{cand}: {key}:" in lines[0], result.stderr


@pytest.mark.parametrize(
    "text, key",
    [
        ("duration: 1\ncolour: red\n", "colour"),
        ("duration: 1\nstatic: [{type: cone}]\n", "static[0].type"),
        ("duration: 1\nstatic: [{type: box, size: [1, 1]}]\n", "static[0].size"),
        ("duration: 1\npeople: [{waypoints: [[0, 1]]}]\n", "people[0].waypoints[0]"),
        (
            "duration: 1\npeople: [{waypoints: [[0, 1, 1, 0]], reach: [{t_start: 1, t_end: 0, target: [0, 0, 1]}]}]\n",
            "people[0].reach[0].t_end",
        ),
        (
            "duration: 1\nrobot: {joints: {sinusoids: {lwr_joint_1: {amplitude: 0.1}}}}\n",
            "robot.joints.sinusoids.lwr_joint_1.period",
        ),
        ("duration: 1\nnoise: {laser: {sigma: -1}}\n", "noise.laser.sigma"),
        ("duration: -1\n", "duration"),
    ],
)
def test_bad_scene_key_is_one_line_naming_the_key(run_cli, tmp_path, text, key):
    setup = write_setup(tmp_path, [camera("front", (0.65, 0.0, 0.5), FORWARD)])
    scene = tmp_path / "s.yaml"
    scene.write_text(text)
    result = run_cli("coverage", setup, scene, "--out", tmp_path / "out")
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and f": {key}:" in lines[0] and "s.yaml" in lines[0], result.stderr


def test_bag_and_candidates_are_exclusive(tmp_path):
    setup = write_setup(tmp_path, [camera("front", (0.65, 0.0, 0.5), FORWARD)])
    with pytest.raises(CloserangeError, match="--candidates"):
        cv.coverage(setup, bag=tmp_path, candidates=tmp_path / "c.yaml", out=tmp_path / "o")


def _mesh_distances(points, meshes):
    """Exact distances from points (N, 3) to triangle meshes [(vertices, faces)], by brute force: per triangle the
    nearest of its plane's foot (when inside) and of its three edges."""
    tris = np.concatenate([np.asarray(v, np.float64)[np.asarray(f)] for v, f in meshes if len(f)])  # (T, 3, 3)
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    ab, ac = b - a, c - a
    d00, d01, d11 = (ab * ab).sum(1), (ab * ac).sum(1), (ac * ac).sum(1)
    den = d00 * d11 - d01 * d01
    out = np.empty(len(points))
    for i, q in enumerate(np.asarray(points, np.float64)):
        ap = q - a
        d20, d21 = (ap * ab).sum(1), (ap * ac).sum(1)
        with np.errstate(divide="ignore", invalid="ignore"):
            v, w = (d11 * d20 - d01 * d21) / den, (d00 * d21 - d01 * d20) / den
        inside = (v >= 0) & (w >= 0) & (v + w <= 1)
        foot = np.where(inside, np.linalg.norm(ap - v[:, None] * ab - w[:, None] * ac, axis=1), np.inf)
        edges = [foot.min()]
        for p0, p1 in ((a, b), (b, c), (a, c)):
            e = p1 - p0
            t = np.clip(((q - p0) * e).sum(1) / np.maximum((e * e).sum(1), 1e-300), 0, 1)
            edges.append(np.linalg.norm(q - p0 - t[:, None] * e, axis=1).min())
        out[i] = min(edges)
    return out


def test_robot_distances_are_exact_or_within_the_tolerance(tmp_path):
    """The robot distances for the weights (coverage::RobotDistance) against brute-force exact distances to the
    collision meshes at random cells of C(t), frame by frame with the arm moving and the platform driving: exact
    (to rounding) with tolerance 0, and within DISTANCE_TOLERANCE · (WEIGHT_LENGTH + d) with the default — some of
    them off, so the reuse is exercised — while a test of the bound at twice the tolerance would still hold."""
    from closerange import run as run_io
    from closerange.sim import simulate

    setup, scene, _ = _driving_job(tmp_path)
    simulate(scene, tmp_path / "bag", progress=False, setup=setup)
    monitor = Monitor(setup)
    exact, default = cv._RobotDistance(monitor, 0.0, shared=False), cv._RobotDistance(monitor, shared=False)
    rng = np.random.default_rng(3)
    checked = {"cells": 0, "off": 0}
    tol = cv.DISTANCE_TOLERANCE

    def on_frame(frame, result):
        flat = np.flatnonzero(result.reachable_mask().ravel())
        a, b = exact.distances(result, flat), default.distances(result, flat)
        pick = rng.choice(len(flat), min(len(flat), 40), replace=False)
        brute = _mesh_distances(cv._cell_centres(monitor.lattice, flat[pick]), result.robot_meshes())
        assert np.all(np.abs(a[pick] - brute) <= 1e-9)
        assert np.all(np.abs(b[pick] - brute) <= tol * (cv.WEIGHT_LENGTH + b[pick]) + 1e-9)
        assert np.all(np.abs(b - a) <= tol * (cv.WEIGHT_LENGTH + b) + 1e-9)  # every cell, against the exact engine
        checked["cells"] += len(pick)
        checked["off"] += int(np.count_nonzero(np.abs(b - a) > 1e-9))

    run_io.replay(setup, tmp_path / "bag", monitor, on_frame, progress=False, warn=lambda w: None)
    assert checked["cells"] > 500 and checked["off"] > 0
    assert default.searches < exact.searches / 2  # the reuse saves searches


DRIVING = """\
duration: 0.25
seed: 5
people:
  - name: visitor
    waypoints: [[0.0, 1.3, 0.9, 3.14], [0.25, 1.1, 0.8, 3.0]]
robot:
  joints:
    sinusoids: {lwr_joint_1: {amplitude: 0.2, period: 1.0}, lwr_joint_2: {amplitude: 0.2, period: 0.8}}
  platform: [[0.0, 0.0, 0.0, 0.0], [0.25, 0.12, 0.03, 0.15]]
"""


def test_fast_paths_equal_the_whole_box_reference_with_the_platform_driving(tmp_path):
    """The accumulator's restricted classification (and its cache over fused frames), its bounding-box
    blind-spot labelling and its robot distances against the whole-box sets of
    FrameResult.sensor_sets, a whole-box labelling and brute-force exact mesh distances, frame by frame,
    on a bag whose platform drives (sensor frames are placed anew in B every fused frame)."""
    from scipy import ndimage

    from closerange import run as run_io
    from closerange.sim import simulate

    sensors = [
        camera("front", (0.65, 0.0, 0.5), FORWARD, invalid="unknown", rate=15.0),
        laser("scan", (0.62, 0.3, 0.2), 0.7, rate=12.5),
    ]
    setup = load_setup(write_setup(tmp_path, sensors, odometry="/odom"))
    simulate(write_scene(tmp_path, DRIVING), tmp_path / "bag", progress=False, setup=setup)
    monitor = Monitor(setup, keep_sensor_sets=True, coverage_sets=True)
    acc = cv._Accumulator(monitor, 0, False)
    checked = {"frames": 0, "observed": 0, "spots": 0}
    labelled = []
    original = acc._blind_spots

    def blind_spots(frame, result, unknown_flat, unknown_d, tracker, detail):
        labelled.append(unknown_flat.copy())
        assert np.array_equal(unknown_d, acc._frame_d(unknown_flat))  # the cells' own d
        return original(frame, result, unknown_flat, unknown_d, tracker, detail)

    acc._blind_spots = blind_spots

    def on_frame(frame, result):
        acc(frame, result)
        reachable = result.reachable_mask().ravel()
        flat = np.flatnonzero(reachable)
        count = np.zeros(len(flat), int)
        for i in range(len(sensors)):
            sets = result.sensor_sets(i)
            if sets is None:
                continue
            fast = acc._sensor_masks(result, i, reachable)
            assert np.array_equal(fast[0][flat], (sets["P"] | sets["O"] | sets["F"]).ravel()[flat])
            assert np.array_equal(fast[1][flat], sets["R"].ravel()[flat])
            count += fast[0][flat]
        assert (
            acc.per_frame["observed"][-1]
            == int((count >= 1).sum())
            == result.raw.obstacle_voxels + result.raw.free_voxels
        )
        checked["observed"] += int((count >= 1).sum())
        # distances: within the documented bound of the exact distance to the collision meshes
        pick = flat[:: max(1, len(flat) // 30)]
        brute = _mesh_distances(cv._cell_centres(monitor.lattice, pick), result.robot_meshes())
        d = acc._frame_d(pick)
        assert np.all(np.abs(d - brute) <= cv.DISTANCE_TOLERANCE * (cv.WEIGHT_LENGTH + d) + 1e-9)
        checked["frames"] += 1

    placements = {}

    def placed(frame, result):
        for i in range(len(sensors)):
            rays = result.sensor_rays(i)
            if rays is not None:
                placements.setdefault((i, result._generations[i]), set()).add(rays[2].tobytes())
        on_frame(frame, result)

    run_io.replay(setup, tmp_path / "bag", monitor, placed, progress=False, warn=lambda w: None)
    assert checked["frames"] > 20 and checked["observed"] > 0
    assert any(len(p) > 1 for p in placements.values())  # frames were placed anew as the platform drove
    # the blind spots' bounding-box labelling gives the whole box's components, in the same order
    nx, ny, nz = (int(v) for v in monitor.lattice.dims)
    for unknown_flat in labelled[:40]:
        grid = np.zeros(nx * ny * nz, bool)
        grid[unknown_flat] = True
        labels, count = ndimage.label(grid.reshape(nz, ny, nx))
        whole = labels.ravel()[unknown_flat]
        x, y, z = unknown_flat % nx, (unknown_flat // nx) % ny, unknown_flat // (nx * ny)
        box = np.zeros((z.max() - z.min() + 1, y.max() - y.min() + 1, x.max() - x.min() + 1), bool)
        box[z - z.min(), y - y.min(), x - x.min()] = True
        local, local_count = ndimage.label(box)
        assert local_count == count
        assert np.array_equal(local[z - z.min(), y - y.min(), x - x.min()], whole)
        checked["spots"] += 1
    assert checked["spots"] > 0


def _identical(a, b):
    """Equal values of nested dicts, lists and arrays (arrays element for element, floats exactly)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_identical(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(map(_identical, a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return type(a) is type(b) and a == b


def test_pipeline_sets_equal_the_reclassification_path(tmp_path):
    """The accumulator reads the pipeline's own per-sensor sets within C(t) (FrameResult.sensors_in_reach);
    frame by frame they equal the reference path's classification of each sensor frame again
    (_Accumulator(reference=True)), and so do the whole run's counts and blind spots, on a bag whose
    platform drives and with a sensor that is stale between its frames. Classifying every set for
    coverage leaves the pipeline's fused sets as they are."""
    from closerange import run as run_io
    from closerange.sim import simulate

    sensors = [
        camera("front", (0.65, 0.0, 0.5), FORWARD, invalid="unknown", rate=15.0),
        camera("top", (0.0, 0.0, 1.9), DOWN, rate=20.0),
        {**laser("scan", (0.62, 0.3, 0.2), 0.7, rate=5.0), "timeout": 0.05},
    ]
    setup = load_setup(write_setup(tmp_path, sensors, odometry="/odom"))
    simulate(write_scene(tmp_path, DRIVING), tmp_path / "bag", progress=False, setup=setup)
    monitor = Monitor(setup, coverage_sets=True)
    fast = cv._Accumulator(monitor, 0, True)
    reference = cv._Accumulator(monitor, 0, True, reference=True)
    fused = []
    checked = {"frames": 0, "stale": 0, "robot": 0, "rows": 0}

    def on_frame(frame, result):
        fast(frame, result)
        reference(frame, result)
        fused.append([result.obstacle_mask().copy(), result.free_mask().copy(), result.reachable_mask().copy()])
        reachable = result.reachable_mask().ravel()
        flat = np.flatnonzero(reachable)
        present, rows, robot = result.sensors_in_reach()
        assert rows.shape == (sum(present), len(flat)) and robot.shape == (len(flat),)
        stale = set(result.raw.stale_sensors)
        row = iter(rows)
        any_robot = np.zeros(len(flat), bool)
        for i, s in enumerate(sensors):
            masks = None if s["name"] in stale else reference._sensor_masks(result, i, reachable)
            assert present[i] == (masks is not None)
            if masks is None:
                checked["stale"] += s["name"] in stale
                continue
            assert np.array_equal(next(row), masks[0][flat])
            any_robot |= masks[1][flat]
            checked["rows"] += 1
        assert np.array_equal(robot, any_robot)
        checked["robot"] += int(robot.sum())
        checked["frames"] += 1

    run_io.replay(setup, tmp_path / "bag", monitor, on_frame, progress=False, warn=lambda w: None)
    assert checked["frames"] > 20 and checked["stale"] > 0 and checked["robot"] > 0 and checked["rows"] > 0
    a, b = fast.summary(), reference.summary()
    a.pop("frame_ms"), b.pop("frame_ms")
    assert _identical(a, b)
    assert a["sums"]["observed"] > 0 and a["blind_spots"]

    plain = Monitor(setup)
    frames = iter(fused)

    def same_fusion(frame, result):
        obstacle, free, reachable = next(frames)
        assert np.array_equal(result.obstacle_mask(), obstacle)
        assert np.array_equal(result.free_mask(), free)
        assert np.array_equal(result.reachable_mask(), reachable)

    run_io.replay(setup, tmp_path / "bag", plain, same_fusion, progress=False, warn=lambda w: None)
    assert next(frames, None) is None


def test_sets_of_a_scene_share_the_robot_distances_bit_for_bit(tmp_path):
    """The robot distances for the weights depend on the robot's poses and C(t), never on the sensors:
    the second set on a scene reads the first set's (_SHARED_DISTANCES) and searches none, and every
    number of both sets (fractions, weights, per sensor, blind spots with their nearest distances) is
    bit for bit what each set gives searching alone; with the platform driving and the arm moving."""
    sensors = [
        camera("front", (0.65, 0.0, 0.5), FORWARD, invalid="unknown", rate=20.0),
        camera("top", (0.0, 0.0, 1.9), DOWN, rate=20.0),
        laser("scan", (0.62, 0.3, 0.2), 0.7, rate=10.0),
    ]
    setup = load_setup(write_setup(tmp_path, sensors, odometry="/odom"))
    scene = write_scene(tmp_path, DRIVING)
    base = {"render_setup": setup, "scene": 0, "scene_path": str(scene), "duration": None, "cache": None}
    jobs = [{**base, "sensors": names, "label": "s"} for names in (("front", "scan"), ("top",))]

    def strip(out):
        return {k: v for k, v in out.items() if k not in ("seconds", "frame_ms", "distance_searches")}

    alone = [cv._evaluate_job({**job, "share_distances": False}) for job in jobs]
    assert all(out["distance_searches"] > 0 for out in alone)
    cv._SHARED_DISTANCES.clear()
    try:
        first = cv._evaluate_job(jobs[0])
        assert cv._SHARED_DISTANCES.bytes > 0
        second = cv._evaluate_job(jobs[1])
    finally:
        cv._SHARED_DISTANCES.clear()
    assert first["distance_searches"] == alone[0]["distance_searches"]
    assert second["distance_searches"] == 0  # the same fused stamps: every state was the first set's
    assert _identical(strip(first), strip(alone[0])) and _identical(strip(second), strip(alone[1]))
    assert second["frames"] > 10 and second["wsums"]["reachable"] > 0 and second["blind_spots"]
    # bounded: a state beyond the limit is dropped, the oldest first
    shared = cv._SharedDistances(limit=16)
    shared.add(b"a", np.array([0.3, 0.1]))
    shared.add(b"b", np.array([0.2, 0.4]))
    assert shared.bytes == 16 and shared.get(b"a") is None and shared.get(b"b") is not None  # the oldest dropped


def _driving_job(tmp_path):
    """A camera and a laser on the DRIVING scene (platform driving, arm moving): its setup, scene file and one
    coverage job of both sensors that searches its own distances."""
    sensors = [camera("front", (0.65, 0.0, 0.5), FORWARD, invalid="unknown"), laser("scan", (0.62, 0.3, 0.2), 0.7)]
    setup = load_setup(write_setup(tmp_path, sensors, odometry="/odom"))
    scene = write_scene(tmp_path, DRIVING)
    job = {"render_setup": setup, "scene": 0, "scene_path": str(scene), "duration": None, "cache": None}
    job.update(sensors=("front", "scan"), label="s", share_distances=False)
    return setup, scene, job


def test_shared_distances_then_a_frame_of_its_own_change_no_number(tmp_path):
    """A job whose first frames are another job's (read from _SHARED_DISTANCES) and whose later ones are not feeds
    its engine the frames read before searching the first of its own: every number is bit for bit what it gives
    searching alone — here a shorter run of the same scene (a prefix of the frames) first, then the whole run."""
    job = _driving_job(tmp_path)[2]

    def strip(out):
        return {k: v for k, v in out.items() if k not in ("seconds", "frame_ms", "distance_searches")}

    alone = cv._evaluate_job(job)
    cv._SHARED_DISTANCES.clear()
    try:
        short = cv._evaluate_job({**job, "duration": 0.12, "share_distances": True})
        after = cv._evaluate_job({**job, "share_distances": True})
    finally:
        cv._SHARED_DISTANCES.clear()
    assert 0 < short["frames"] < after["frames"] and 0 < after["distance_searches"] < alone["distance_searches"]
    assert _identical(strip(after), strip(alone))


def test_sets_only_pipeline_changes_no_number(tmp_path):
    """Coverage runs the pipeline without its octree and minimum distance (Monitor(sets_only=True),
    PipelineConfig.octree_and_distance off), which it never reads: every number of a job is bit for bit the
    whole pipeline's, with the platform driving and the arm moving; such a frame has the same C(t) and fused
    sets, no distance, speed factor 0, and no octree to write."""
    from closerange import run as run_io
    from closerange.errors import CloserangeError
    from closerange.sim import simulate

    sensors = [camera("front", (0.65, 0.0, 0.5), FORWARD, invalid="unknown"), laser("scan", (0.62, 0.3, 0.2), 0.7)]
    setup = load_setup(write_setup(tmp_path, sensors, odometry="/odom"))
    scene = write_scene(tmp_path, DRIVING)
    job = {"render_setup": setup, "scene": 0, "scene_path": str(scene), "duration": None, "cache": None}
    job.update(sensors=("front", "scan"), label="s", share_distances=False)

    def strip(out):
        return {k: v for k, v in out.items() if k not in ("seconds", "frame_ms")}

    fast, whole = cv._evaluate_job(job), cv._evaluate_job({**job, "sets_only": False})
    assert _identical(strip(fast), strip(whole))
    assert whole["frames"] > 10 and whole["sums"]["observed"] > 0 and whole["blind_spots"]

    simulate(scene, tmp_path / "bag", progress=False, setup=setup)
    frames: list[list[np.ndarray]] = []
    run_io.replay(
        setup,
        tmp_path / "bag",
        Monitor(setup),
        lambda frame, r: frames.append([r.reachable_mask(), r.obstacle_mask(), r.free_mask()]),
        progress=False,
        warn=lambda w: None,
    )
    expected = iter(frames)

    def same_sets(frame, result):
        assert all(
            np.array_equal(a, b)
            for a, b in zip(next(expected), [result.reachable_mask(), result.obstacle_mask(), result.free_mask()])
        )
        assert result.raw.min_distance_bound is None and result.raw.separation["speed_factor"] == 0.0
        with pytest.raises((CloserangeError, ValueError)):
            result.write_octree(tmp_path / "none.bt")

    monitor = Monitor(setup, coverage_sets=True, sets_only=True)
    run_io.replay(setup, tmp_path / "bag", monitor, same_sets, progress=False, warn=lambda w: None)
    assert next(expected, None) is None and len(frames) > 10


def test_blind_spot_components_equal_scipy_label_and_numpy_centroids():
    """The blind spots' labelling (C++ union-find over the unknown cells alone, `_core.coverage_blind_spots`)
    numbers the components as scipy.ndimage.label does on the whole box, picks the same largest ones (ties:
    the first), and gives their centroids bit for bit as numpy's mean of the cells' centres."""
    from scipy import ndimage

    from closerange import _core

    setup = load_setup(DATA / "default_setup.yaml")
    lattice = Monitor(setup).lattice
    nx, ny, nz = (int(v) for v in lattice.dims)
    rng = np.random.default_rng(5)
    for trial in range(12):
        grid = rng.random((nz, ny, nx)) < (0.2 + 0.05 * trial)
        cells = np.flatnonzero(grid)
        expected, count = ndimage.label(grid)
        members = expected.ravel()[cells]
        labels, top, sizes, centroids = _core.coverage_blind_spots(cells, lattice, 3)
        assert np.array_equal(labels + 1, members)
        want_sizes = np.bincount(members, minlength=count + 1)[1:]
        want = np.argsort(-want_sizes, kind="stable")[:3]
        assert top.tolist() == want.tolist() and sizes.tolist() == want_sizes[want].tolist()
        for label, centroid in zip(top, centroids):
            mean = cv._cell_centres(lattice, cells[labels == label]).mean(axis=0)
            assert centroid.tobytes() == mean.tobytes()
    assert len(_core.coverage_blind_spots(np.zeros(0, np.int64), lattice, 3)[1]) == 0
    with pytest.raises(ValueError):
        _core.coverage_blind_spots(np.array([5, 3], np.int64), lattice, 3)


def test_recording_id_follows_what_the_recording_shows(tmp_path):
    """coverage.rrd's store id is made of the spots it shows, not drawn at random: two runs that show the same
    spots write the same id (the bytes still differ where Rerun stamps its own chunk and row ids), other spots
    another one."""
    from closerange import coverage_plots

    def spot(voxels):
        vertices = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
        return {
            "scene": 0,
            "frame": 3,
            "stamp": 0.3,
            "voxels": voxels,
            "centres": np.array([[0.05, 0.05, 0.05]] * voxels),
            "link_names": ["base_link"],
            "robot_meshes": [(vertices, np.array([[0, 1, 2]]))],
            "sensor_poses": {},
        }

    def store_ids(path):
        text = path.read_bytes()
        return {m.decode() for m in re.findall(rb"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}", text)}

    paths = [tmp_path / f"{i}.rrd" for i in range(3)]
    for path, voxels in zip(paths, (2, 2, 3)):
        coverage_plots.blind_spot_recording([("setup", "blind spot 1", spot(voxels))], {}, 0.1, path)
    first, again, other = (store_ids(p) for p in paths)
    assert len(first) == 1 and first == again
    assert other and other != first


def test_scene_doc_names_every_key_the_scene_loader_accepts(tmp_path, monkeypatch):
    """docs/scene.md documents the scene format: every key any mapping of a scene file allows (as the loader
    itself lists them, recorded while it reads a scene using every section) appears there in backquotes."""
    from closerange.sim import schema
    from closerange.sim.scene import load_scene

    allowed: set[str] = set()
    mapping = schema.Node.mapping

    def recording(self, keys, required=frozenset()):
        allowed.update(keys)
        return mapping(self, keys, required)

    monkeypatch.setattr(schema.Node, "mapping", recording)
    scene = tmp_path / "every.yaml"
    scene.write_text(
        textwrap.dedent(
            """\
            duration: 1.0
            seed: 2
            depth_encoding: 16UC1
            floor: true
            joint_rate: 50
            static:
              - {type: box, name: b, size: [0.2, 0.2, 0.2], pose: {xyz: [1, 0, 0.1], rpy: [0, 0, 0]}, dark: true}
              - {type: cylinder, radius: 0.1, length: 1.0, pose: {xyz: [-1, 1, 0.5]}}
              - {type: sphere, radius: 0.2, pose: {xyz: [0, -1.5, 0.2]}}
            people:
              - name: p
                waypoints: [[0.0, 2.0, 2.0, 0.0], [1.0, 2.0, 1.5, 0.0]]
                reach: {t_start: 0.2, t_end: 0.8, target: [1.5, 1.2, 1.0], arm: left}
                dark_clothing: false
                height: 1.7
            robot:
              joints:
                keyframes: [[0.0, {lwr_joint_1: 0.0}], [1.0, {lwr_joint_1: 0.1}]]
                sinusoids: {lwr_joint_2: {amplitude: 0.1, period: 2.0, phase: 0.0, offset: 0.3}}
            noise:
              enabled: true
              depth_camera: {baseline: 0.075, focal: 580, disparity_sigma: 0.06, disparity_step: 0.125, grazing_angle: 75}
              laser: {sigma: 0.01}
              lidar: {sigma: 0.02}
            """
        )
    )
    load_scene(scene)
    doc = (Path(__file__).resolve().parents[2] / "docs" / "scene.md").read_text()
    quoted = " ".join(re.findall(r"`([^`]*)`", doc))
    missing = sorted(k for k in allowed if not re.search(rf"(?<![\w]){re.escape(k)}(?![\w])", quoted))
    assert len(allowed) > 30 and not missing, missing

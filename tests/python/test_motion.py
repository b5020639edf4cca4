"""Motion since capture (SPEC §1.10), data age, unseen space and joint-state age (§1.8, §3.1, §3.2):

- a frame moved by odometry equals the frame of a sensor mounted where it is now (fast path vs
  reference), kept sets are re-used only for the transform they were classified with;
- the margins and the null rules of min_distance_now and min_distance_unseen_bound;
- simulated bags with exact ground truth: static boxes seen by aged frames while the platform
  drives land where they are now (with odometry, not without); a person walking at 1.6 m/s toward
  the robot between sensor frames is never closer than min_distance_now, while min_distance_bound
  alone is broken;
- joint states older than robot.joint_state_timeout stop the robot;
- odometry bad input: NaN, stamps going backwards, a jump, odometry missing for a while.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import ground_truth as gt
from closerange import bags
from closerange.bags import BagWriter
from closerange.errors import CloserangeError, MessageRejected
from closerange.monitor import Monitor, box_radius_xy, pipeline_config
from closerange.odometry import OdometryHistory
from closerange.run import run
from closerange.setup import default_setup_path, load_setup, pose_matrix

URDF = default_setup_path().parent / "robots" / "omni_lwr.urdf"
JOINTS = [f"lwr_joint_{i}" for i in range(1, 8)]
FOLDED = {"lwr_joint_2": -0.3, "lwr_joint_4": 1.9, "lwr_joint_6": -1.2}  # arm folded up and back

SETUP = """\
robot:
  urdf: {urdf}
  platform: {{max_velocity: {{x: 1.0, y: 1.0, yaw: 1.5}}}}
  padding: 0.05
close_range:
  horizon: 0.5
  resolution: 0.1
  bounds: {{min: [-2.5, -2.5, 0.0], max: [2.5, 2.5, 2.2]}}
sensors:
{sensors}
{extra}
"""

LASER = """\
  - name: laser
    type: laser_scanner
    pose: {{xyz: [0.65, 0.0, 0.3]}}
    angle: {{min: {a0}, max: {a1}, increment: 1.0}}
    range: {{min: 0.05, max: 8.0}}
    topic: /laser/scan
    invalid: free
    rate: {rate}
    timeout: 1.0
"""

CAMERA = """\
  - name: cam
    type: depth_camera
    pose: {xyz: [-0.5, 0.0, 1.9], rpy: [-2.1, 0.0, -1.5708]}
    width: 160
    height: 120
    fov: {horizontal: 57.0, vertical: 43.0}
    range: {min: 0.6, max: 7.0}
    topic: /cam/depth/image_raw
    invalid: unknown
    noise: {sigma: 0.0, k: 0.0}
    rate: 2.0
    timeout: 1.0
"""


def write_setup(
    path: Path,
    sensors: str,
    extra: str = "topics: {joint_states: /joint_states, odometry: /odom}",
    platform: bool = True,
) -> Path:
    text = SETUP.format(urdf=URDF, sensors=sensors, extra=extra)
    if not platform:
        text = "\n".join(line for line in text.splitlines() if "platform:" not in line) + "\n"
    path.write_text(text)
    return path


def laser(a0: float = -135.0, a1: float = 135.0, rate: float = 2.0) -> str:
    return LASER.format(a0=a0, a1=a1, rate=rate)


def scan(setup, ranges: np.ndarray) -> bags.LaserScanMsg:
    s = setup.sensors[0]
    return bags.LaserScanMsg(s.angle_min_rad, s.angle_max_rad, s.angle_increment_rad, s.range_min, s.range_max, ranges)


def joint_keyframes(values: dict[str, float]) -> str:
    return "{" + ", ".join(f"{k}: {v}" for k, v in values.items()) + "}"


# ---------------------------------------------------------------------------------------------
# The pipeline: a moved frame equals the sensor mounted where it is now


def _pipeline_with_pose(setup, T_pose: np.ndarray):
    from closerange import _core

    moved = replace(setup.sensors[0], T_frame_sensor=T_pose @ setup.sensors[0].T_frame_sensor)
    return _core.Pipeline(pipeline_config(replace(setup, sensors=(moved,))))


def test_moved_frame_equals_the_sensor_mounted_where_it_is_now(tmp_path: Path) -> None:
    from closerange import _core

    setup = load_setup(write_setup(tmp_path / "s.yaml", laser(-45.0, 45.0)))
    beams = setup.sensors[0].count
    ranges = (1.2 + 0.4 * np.sin(np.linspace(0, 6, beams))).astype(np.float32)
    q = np.zeros(7)
    for name, value in FOLDED.items():
        q[JOINTS.index(name)] = value
    moving = _core.Pipeline(pipeline_config(setup))
    moving.set_laser_scan(0, 0.0, ranges, q)
    transforms = [
        pose_matrix((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
        pose_matrix((-0.23, 0.07, 0.0), (0.0, 0.0, 0.2)),
        pose_matrix((-0.23, 0.07, 0.0), (0.0, 0.0, 0.2)),
        pose_matrix((-0.41, -0.12, 0.0), (0.0, 0.0, -0.35)),
    ]
    for k, T in enumerate(transforms):
        stamp = 0.01 * (k + 1)
        got = moving.update_moved(stamp, q, np.zeros(7), 0.0, [T], [0.0])
        reference = _pipeline_with_pose(setup, T)
        reference.set_laser_scan(0, 0.0, ranges, q)
        want = reference.update(stamp, q, np.zeros(7))
        for which in ("obstacle", "measured", "free", "reachable"):
            a, b = moving.mask(got, which), reference.mask(want, which)
            assert np.array_equal(a, b), f"transform {k}: {which} differs in {int((a != b).sum())} cells"
        assert got.obstacle_voxels > 0
        assert got.min_distance_bound == pytest.approx(want.min_distance_bound, abs=1e-9)
        _, _, T_base_sensor = moving.sensor_points(got, 0)
        np.testing.assert_allclose(T_base_sensor, T @ setup.sensors[0].T_frame_sensor, atol=1e-12)


def test_margins_and_null_rules(tmp_path: Path) -> None:
    """m_i = human_speed·a_i + the platform's possible motion without odometry; min_distance_now =
    max(0, bound − max m_i) over sensors that are not stale, null exactly with the bound; the unseen
    bound is never above the bound (O(t) ⊆ O(t) ∪ unknown)."""
    path = write_setup(tmp_path / "s.yaml", laser(), "separation: {human_speed: 2.0}")
    setup = load_setup(path)
    monitor = Monitor(setup)
    monitor.add_joint_state(0.0, JOINTS, np.zeros(7))
    ranges = np.full(setup.sensors[0].count, 1.5, np.float32)
    monitor.add_sensor_data("laser", 0.0, scan(setup, ranges))
    rho = box_radius_xy(setup)
    assert rho == pytest.approx(math.hypot(2.5, 2.5))
    for t in (0.0, 0.03, 0.2):
        monitor.add_joint_state(t, JOINTS, np.zeros(7))
        r = monitor.update(t).record()
        margin = 2.0 * t + math.hypot(1.0, 1.0) * t + 1.5 * t * rho
        assert r["data_age"] == {"laser": pytest.approx(t, abs=1e-6)}
        assert r["age_margin"] == pytest.approx(margin, abs=1e-6)
        assert r["min_distance_bound"] is not None
        assert r["min_distance_now"] == pytest.approx(max(0.0, r["min_distance_bound"] - margin), abs=2e-6)
        assert r["min_distance_now"] <= r["min_distance_bound"]
        assert r["min_distance_unseen_bound"] is not None and r["min_distance_unseen_bound"] <= r["min_distance_bound"]
    # stale: the sensor's frame counts no more: no obstacle, no bound, no now; its age is still reported
    monitor.add_joint_state(1.5, JOINTS, np.zeros(7))
    r = monitor.update(1.5).record()
    assert r["stale_sensors"] == ["laser"] and r["data_age"] == {"laser": pytest.approx(1.5)}
    assert r["min_distance_bound"] is None and r["min_distance_now"] is None
    assert r["age_margin"] == 0.0
    assert r["min_distance_unseen_bound"] is not None  # all of C(t) is unknown now
    # no frame yet: no data_age entry
    fresh = Monitor(setup)
    fresh.add_joint_state(0.0, JOINTS, np.zeros(7))
    r = fresh.update(0.0).record()
    assert r["data_age"] == {} and r["min_distance_bound"] is None and r["min_distance_now"] is None


def test_unseen_obstacle_drives_the_speed_factor(tmp_path: Path) -> None:
    ranges = None
    factors = {}
    for unseen in ("ignore", "obstacle"):
        setup = load_setup(write_setup(tmp_path / f"{unseen}.yaml", laser(), f"separation: {{unseen: {unseen}}}"))
        ranges = np.full(setup.sensors[0].count, 2.4, np.float32)
        monitor = Monitor(setup)
        monitor.add_joint_state(0.0, JOINTS, np.zeros(7))
        monitor.add_sensor_data("laser", 0.0, scan(setup, ranges))
        r = monitor.update(0.0).record()
        factors[unseen] = r["speed_factor"]
        assert r["min_distance_unseen_bound"] < r["min_distance_now"]
    # the protective distance at rest is 1.6 m/s × 0.4 s = 0.64 m: the unseen bound is below it (the
    # robot's own surface cells are unknown), the obstacle ring 2.4 m around the laser is not
    assert factors == {"ignore": 1.0, "obstacle": 0.0}


def test_stale_joint_state_stops_the_robot(tmp_path: Path) -> None:
    setup = load_setup(write_setup(tmp_path / "s.yaml", laser(), "", platform=False))
    monitor = Monitor(setup)
    with pytest.raises(CloserangeError, match="no joint state"):
        monitor.update(0.0)
    monitor.add_joint_state(0.0, JOINTS, np.zeros(7))
    ranges = np.full(setup.sensors[0].count, 2.4, np.float32)
    monitor.add_sensor_data("laser", 0.0, scan(setup, ranges))
    r = monitor.update(0.1).record()
    assert r["joint_state_age"] == pytest.approx(0.1) and not r["joint_state_stale"] and r["speed_factor"] > 0
    r = monitor.update(0.1001).record()
    assert r["joint_state_stale"] and r["speed_factor"] == 0.0
    monitor.add_joint_state(0.15, JOINTS, np.zeros(7))
    r = monitor.update(0.15).record()
    assert r["joint_state_age"] == 0.0 and not r["joint_state_stale"]


# ---------------------------------------------------------------------------------------------
# Odometry history and its bad input


class _Platform:
    max_velocity_x = 1.0
    max_velocity_y = 1.0
    max_velocity_yaw = 1.5


def test_odometry_history_interpolates_and_bounds_gaps() -> None:
    h = OdometryHistory(_Platform(), box_radius_xy=3.0, max_gap=0.1)
    T, margin = h.motion(1.0, 0.5)
    assert np.array_equal(T, np.eye(4)) and margin == pytest.approx(h.possible_motion(0.5))
    h.add(0.0, pose_matrix((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    h.add(0.05, pose_matrix((0.04, 0.0, 0.0), (0.0, 0.0, 0.06)))
    h.add(0.10, pose_matrix((0.08, 0.02, 0.0), (0.0, 0.0, 0.10)))
    pose, gap = h.pose(0.025)
    np.testing.assert_allclose(pose, pose_matrix((0.02, 0.0, 0.0), (0.0, 0.0, 0.03)), atol=1e-12)
    assert gap == 0.0
    T, margin = h.motion(0.10, 0.05)  # T_B(t)←B(t_i) = T_odom←B(t)⁻¹ · T_odom←B(t_i)
    np.testing.assert_allclose(
        T,
        np.linalg.inv(pose_matrix((0.08, 0.02, 0.0), (0.0, 0.0, 0.10)))
        @ pose_matrix((0.04, 0.0, 0.0), (0.0, 0.0, 0.06)),
        atol=1e-12,
    )
    assert margin == 0.0
    _, margin = h.motion(0.30, 0.05)  # t beyond the newest message by 0.2 s
    assert margin == pytest.approx(0.2 * (math.sqrt(2.0) + 1.5 * 3.0))
    with pytest.raises(ValueError, match="earlier than"):
        h.add(0.09, np.eye(4))
    nan = np.eye(4)
    nan[0, 3] = math.nan
    with pytest.raises(ValueError, match="not finite"):
        h.add(0.2, nan)
    warning = h.add(0.11, pose_matrix((1.5, 0.0, 0.0), (0.0, 0.0, 0.0)))
    assert warning and "jumps" in warning and "restarted" in warning
    assert len(h) == 1
    _, margin = h.motion(0.11, 0.05)  # captured before the jump: the gap to the first pose after it
    assert margin == pytest.approx(h.possible_motion(0.06))


def test_odometry_without_a_platform_places_frames_and_stops_where_unbounded(tmp_path: Path) -> None:
    """A base that drives but is not modelled (no robot.platform): odometry places the frames, and
    where no two messages bracket a stamp nothing bounds the base's motion, so min_distance_now is 0."""
    h = OdometryHistory(None, box_radius_xy=3.0, max_gap=0.1)
    assert h.possible_motion(0.0) == 0.0 and h.possible_motion(0.01) == math.inf
    h.add(0.0, np.eye(4))
    assert h.add(0.05, pose_matrix((5.0, 0.0, 0.0), (0.0, 0.0, 0.0))) is None  # no bound: never a jump
    T, margin = h.motion(0.05, 0.0)
    np.testing.assert_allclose(T[:3, 3], (-5.0, 0.0, 0.0))
    assert margin == 0.0
    assert h.motion(0.2, 0.0)[1] == math.inf

    path = write_setup(tmp_path / "s.yaml", laser(), platform=False)
    setup = load_setup(path)
    assert setup.robot.platform is None and setup.topics.odometry == "/odom"
    monitor = Monitor(setup)
    assert any("without robot.platform" in w for w in monitor.take_warnings())
    # (a wall 1.0 m from the laser lies well inside the arm's C(t); at 1.5 m it is at C(t)'s edge:
    # the sweep before the reach branch's tighter boxes held some of its cells, the tighter none)
    ranges = np.full(setup.sensors[0].count, 1.0, np.float32)
    monitor.add_joint_state(0.0, JOINTS, np.zeros(7))
    monitor.add_odometry(0.0, bags.OdometryMsg(np.eye(4), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
    monitor.add_sensor_data("laser", 0.0, scan(setup, ranges))
    monitor.add_joint_state(0.02, JOINTS, np.zeros(7))
    monitor.add_odometry(0.02, bags.OdometryMsg(np.eye(4), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
    r = monitor.update(0.02).record()
    assert r["min_distance_bound"] is not None and r["min_distance_now"] > 0.0  # bracketed: human margin only
    assert r["min_distance_now"] == pytest.approx(max(0.0, r["min_distance_bound"] - 1.6 * 0.02), abs=2e-6)
    monitor.add_joint_state(0.3, JOINTS, np.zeros(7))  # odometry stopped at 0.02: the base may be anywhere
    r = monitor.update(0.3).record()
    assert r["min_distance_now"] == 0.0 and r["age_margin"] is None and r["speed_factor"] == 0.0


def _odometry_bag(path: Path, defects: dict[int, str]) -> None:
    """Joint states, odometry (0.2 m/s along x) and a laser scan every 0.05 s for 1 s; frame k's
    odometry per `defects`: nan, backwards, jump, missing."""
    increment = math.radians(1.0)
    with BagWriter(path) as bag:
        for k in range(20):
            t = round(0.05 * k, 9)
            bag.write_joint_state("/joint_states", t, JOINTS, np.zeros(7))
            defect = defects.get(k)
            T = pose_matrix((0.2 * t, 0.0, 0.0), (0.0, 0.0, 0.0))
            if defect == "nan":
                T[1, 3] = math.nan
            elif defect == "jump":
                T[0, 3] += 2.0
            if defect == "backwards":  # recorded now, stamped 0.2 s ago
                bag.write_odometry("/odom", t - 0.2, T, log_time=t)
            elif defect != "missing":
                bag.write_odometry("/odom", t, T)
            ranges = np.full(271, 2.4, np.float32)
            bag.write(
                "/laser/scan",
                bags.LASER_SCAN,
                t,
                bag.types[bags.LASER_SCAN](
                    header=bag.header(t, "laser"),
                    angle_min=math.radians(-135.0),
                    angle_max=math.radians(135.0),
                    angle_increment=increment,
                    time_increment=0.0,
                    scan_time=0.0,
                    range_min=0.05,
                    range_max=8.0,
                    ranges=ranges,
                    intensities=np.zeros(0, np.float32),
                ),
            )


def test_odometry_bad_input_is_a_warning(tmp_path: Path) -> None:
    setup = write_setup(tmp_path / "s.yaml", laser(rate=20.0))
    bag = tmp_path / "bag"
    defects = {3: "nan", 6: "backwards", 9: "jump"} | dict.fromkeys(range(12, 18), "missing")
    _odometry_bag(bag, defects)
    warnings: list[str] = []
    summary = run(setup, bag, tmp_path / "out", progress=False, warn=warnings.append)
    assert summary["complete"] and summary["frames"] > 0
    text = "\n".join(warnings)
    assert all("\n" not in w for w in warnings)
    assert "odometry: odometry pose is not finite" in text
    assert "earlier than" in text
    assert "odometry jumps" in text and "restarted" in text
    assert "newest odometry message is" in text and "robot.joint_state_timeout" in text
    records = [json.loads(line) for line in (tmp_path / "out" / "results.jsonl").read_text().splitlines()]
    # while the odometry is missing, the gap's possible motion is in the margin
    late = [r for r in records if r["stamp"] > 0.7 + 1e-9 and r["stamp"] < 0.85]
    assert late and all(r["age_margin"] > 1.6 * r["data_age"]["laser"] + 0.1 for r in late)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3", "ros1"])
def test_odometry_round_trip(tmp_path: Path, storage: str) -> None:
    T = pose_matrix((1.0, -2.0, 0.1), (0.0, 0.0, 2.5))
    path = tmp_path / ("b.bag" if storage == "ros1" else "b")
    with BagWriter(path, storage) as w:
        w.write_odometry("/odom", 1.25, T, "odom", "base_link", (0.3, 0.0, 0.1))
    with bags.open_bag(path) as reader:
        assert reader.topics == {"/odom": bags.ODOMETRY}
        (msg,) = list(reader.messages(["/odom"]))
    assert msg.stamp == 1.25 and (msg.data.frame_id, msg.data.child_frame_id) == ("odom", "base_link")
    np.testing.assert_allclose(msg.data.T_odom_base, T, atol=1e-12)


def test_odometry_topic_must_be_in_the_bag(tmp_path: Path) -> None:
    setup = write_setup(tmp_path / "s.yaml", laser(rate=20.0))
    bag = tmp_path / "bag"
    with BagWriter(bag) as w:
        w.write_joint_state("/joint_states", 0.0, JOINTS, np.zeros(7))
        w.write_string("/other", 0.0, "x")
    with pytest.raises(CloserangeError, match="/odom"):
        run(setup, bag, tmp_path / "out", progress=False, warn=lambda m: None)


def test_odometry_of_another_frame_is_rejected(tmp_path: Path) -> None:
    setup = load_setup(write_setup(tmp_path / "s.yaml", laser()))
    monitor = Monitor(setup)
    msg = bags.OdometryMsg(np.eye(4), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), "odom", "base_footprint")
    with pytest.raises(MessageRejected, match="base_footprint"):
        monitor.add_odometry(0.0, msg)


# ---------------------------------------------------------------------------------------------
# Simulated bags with exact ground truth

DRIVE_SCENE = """\
setup: setup.yaml
duration: {duration}
floor: false
noise: {{enabled: false}}
static:
  - {{type: box, name: a, size: [0.3, 0.3, 0.8], pose: {{xyz: [1.9, 0.7, 0.4]}}}}
  - {{type: box, name: b, size: [0.4, 0.3, 0.8], pose: {{xyz: [1.7, -0.8, 0.4], rpy: [0.0, 0.0, 0.4]}}}}
robot:
  joints: {{keyframes: [[0.0, {joints}]]}}
  platform:
    - [0.0, 0.0, 0.0, 0.0]
    - [1.6, 0.9, 0.0, 0.5]
"""


def _replay_drive(tmp_path: Path, name: str, odometry: bool) -> tuple[list[dict], list, object]:
    from closerange.sim import Simulator, load_scene

    folder = tmp_path / name
    folder.mkdir()
    extra = "topics: {joint_states: /joint_states, odometry: /odom}" if odometry else ""
    write_setup(folder / "setup.yaml", laser(rate=2.5), extra)
    (folder / "scene.yaml").write_text(DRIVE_SCENE.format(duration=1.6, joints=joint_keyframes(FOLDED)))
    sim = Simulator(load_scene(folder / "scene.yaml"))
    sim.run(folder / "bag", progress=False)
    frames: list = []
    run(
        folder / "setup.yaml",
        folder / "bag",
        folder / "out",
        progress=False,
        warn=lambda m: None,
        on_frame=lambda k, result: frames.append((result.stamp, result.measured_mask(), result.record())),
    )
    return frames, sim.scene, Monitor(sim.setup).lattice


def _box_distance(points: np.ndarray, T_base_box: np.ndarray, size) -> np.ndarray:
    local = (points - T_base_box[:3, 3]) @ T_base_box[:3, :3]
    excess = np.maximum(np.abs(local) - np.asarray(size) / 2.0, 0.0)
    return np.linalg.norm(excess, axis=1)


def test_static_boxes_seen_by_aged_frames_land_where_they_are_now(tmp_path: Path) -> None:
    """The platform drives (0.9 m and 0.5 rad in 1.6 s); the laser's frames are up to 0.4 s old.
    With odometry every measured voxel of every fused frame touches a box where it is at that
    frame's stamp; without odometry some lie where the boxes were."""
    worst = {}
    for odometry in (True, False):
        frames, scene, lattice = _replay_drive(tmp_path, f"odom_{odometry}", odometry)
        grid = gt.Grid.of(lattice)
        r = grid.resolution
        worst[odometry] = 0.0
        measured_frames = 0
        for stamp, measured, record in frames:
            cells = grid.indices(measured)
            if not len(cells):
                continue
            measured_frames += 1
            centres = grid.centres(cells)
            T_base_world = np.linalg.inv(scene.platform.T_world_base(stamp))
            d = np.min(
                [_box_distance(centres, T_base_world @ obj.T_world_object, obj.size) for obj in scene.static], axis=0
            )
            worst[odometry] = max(worst[odometry], float(d.max()))
        assert measured_frames > 20
    half_diagonal = math.sqrt(3.0) / 2.0 * r
    print(
        f"measured voxel centre farthest from the boxes now: {worst[True]:.3f} m with odometry, "
        f"{worst[False]:.3f} m without"
    )
    assert worst[True] <= half_diagonal + 1e-6, f"a measured voxel centre {worst[True]:.3f} m from the boxes"
    assert worst[False] > half_diagonal + 0.1, f"without odometry the worst is only {worst[False]:.3f} m"


WALK_SCENE = """\
setup: setup.yaml
duration: 1.5
floor: true
noise: {{enabled: false}}
people:
  - name: walker
    dark_clothing: {dark}
    waypoints: [[0.0, 3.0, 0.2, 3.1416], [1.5, 0.6, 0.2, 3.1416]]
robot:
  joints: {{keyframes: [[0.0, {joints}]]}}
"""


def _walk(tmp_path: Path, dark: bool):
    """The walking scene's records and its true robot–person distance at a time."""
    from closerange.sim import Simulator, load_scene

    write_setup(tmp_path / "setup.yaml", CAMERA, "floor: {z: 0.0, margin: 0.05}")
    (tmp_path / "scene.yaml").write_text(WALK_SCENE.format(joints=joint_keyframes(FOLDED), dark=str(dark).lower()))
    sim = Simulator(load_scene(tmp_path / "scene.yaml"))
    sim.run(tmp_path / "bag", progress=False)
    records: list[dict] = []
    run(
        tmp_path / "setup.yaml",
        tmp_path / "bag",
        tmp_path / "out",
        progress=False,
        warn=lambda m: None,
        on_frame=lambda k, result: records.append(result.record()),
    )
    robot = gt.robot_geometry(sim, 0.0)  # the robot stands still
    person = sim.scene.people[0]

    def true_distance(t: float) -> float:
        parts = [part.ground_truth(np.eye(4)) for part in person.parts(t)]
        shapes = gt.shapes_from_ground_truth(
            {"people": [{"name": "walker", "dark_clothing": dark, "parts": parts}]}, None
        )
        return min(robot.shape_distance(s) for s in shapes)

    return records, true_distance


def test_dark_clothed_person_is_never_closer_than_the_unseen_bound(tmp_path: Path) -> None:
    """The same walk in dark clothing (no depth, `invalid: unknown`): the person is not in O(t), so
    min_distance_now says nothing of them; the unseen bound never exceeds the true distance."""
    records, true_distance = _walk(tmp_path, dark=True)
    blind = 0
    for r in records:
        true = true_distance(r["stamp"])
        assert r["min_distance_unseen_bound"] is not None and r["min_distance_unseen_bound"] <= true + 1e-6
        blind += r["min_distance_now"] is None or r["min_distance_now"] > true + 1e-6
    assert len(records) > 100 and blind > 50, f"the person was visible in {len(records) - blind} frames"


def test_person_walking_at_human_speed_is_never_closer_than_min_distance_now(tmp_path: Path) -> None:
    """A person walks at 1.6 m/s toward the standing robot; the camera sees them at 2 Hz. At every
    fused frame (100 Hz) min_distance_now ≤ the true distance from the robot to the person at that
    instant; min_distance_bound alone exceeds it at some frames; the unseen bound never exceeds the
    bound nor the true distance."""
    records, true_distance = _walk(tmp_path, dark=False)
    compared, broken = 0, 0
    for r in records:
        if r["min_distance_bound"] is None:
            continue
        t = r["stamp"]
        true = true_distance(t)
        assert r["min_distance_unseen_bound"] <= true + 1e-6
        assert r["min_distance_now"] <= true + 1e-6, (
            f"t={t:.2f}: min_distance_now {r['min_distance_now']:.3f} m > true {true:.3f} m (age {r['data_age']})"
        )
        assert r["min_distance_unseen_bound"] <= r["min_distance_bound"]
        compared += 1
        broken += r["min_distance_bound"] > true + 1e-6
    print(f"{compared} frames compared; min_distance_bound above the true distance at {broken}")
    assert compared > 50
    assert broken > 10, f"min_distance_bound exceeded the true distance at only {broken} of {compared} frames"

"""The setup file (SPEC §3.1): the SPEC's example parses to the expected values; every bad
setup gives one line naming the file, the key and the rule; the default setup of SPEC §2."""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from closerange.errors import CloserangeError
from closerange.setup import (
    DepthCameraSetup,
    LaserScannerSetup,
    LidarSetup,
    default_setup_path,
    load_default_setup,
    load_setup,
    parse_setup,
    pose_matrix,
)

# SPEC §3.1's example, verbatim.
SPEC_EXAMPLE = """\
robot:
  urdf: robots/omni_lwr.urdf
  package_paths: {}              # package name -> folder, for package:// URIs
  base_frame: base_link          # frame B of the map
  platform:                      # optional: omnidirectional base (yaw + x + y)
    max_velocity: {x: 1.0, y: 1.0, yaw: 1.5}   # m/s, m/s, rad/s
  joint_velocity: {}             # optional per-joint overrides of URDF velocity limits
  padding: 0.03                  # m, self-filter inflation
  sample_spacing: 0.05           # m, robot surface sample points
  joint_state_timeout: 0.1       # s: an older joint state makes the frame report it, speed factor 0
close_range:
  horizon: 0.5                   # s
  resolution: 0.10               # m
  bounds: {min: [-2.5, -2.5, 0.0], max: [2.5, 2.5, 2.2]}   # box in base_frame, m
sensors:
  - name: kinect_left
    type: depth_camera           # depth_camera | laser_scanner | lidar
    frame: base_link             # link the sensor is mounted on
    pose: {xyz: [0.3, 0.3, 1.3], rpy: [0.0, 0.6, 0.5]}  # optical frame in `frame`
    width: 640
    height: 480
    fov: {horizontal: 57.0, vertical: 43.0}   # degrees; or intrinsics: {fx, fy, cx, cy}
    range: {min: 0.6, max: 7.0}
    topic: /kinect_left/depth/image_raw
    invalid: unknown             # unknown | free | obstacle
    noise: {sigma: [0.0, 0.0, 0.0029], k: 3.0}   # σ = s0 + s1·z + s2·z² [m]; free space ends k·σ short
    timeout: 0.2                 # s
  - name: laser_front
    type: laser_scanner
    frame: base_link
    pose: {xyz: [0.6, 0.35, 0.15], rpy: [0.0, 0.0, 0.785]}
    angle: {min: -135.0, max: 135.0, increment: 0.5}      # degrees
    range: {min: 0.05, max: 8.0}
    topic: /laser_front/scan
    invalid: free
  - name: lidar_top              # a 3D lidar, data as PointCloud2 in its frame
    type: lidar
    frame: base_link
    pose: {xyz: [0.0, 0.0, 1.0], rpy: [0.0, 0.0, 0.0]}
    angle: {min: -180.0, max: 179.0, increment: 1.0}      # azimuth about z, degrees
    elevation: {min: -15.0, max: 15.0, increment: 2.0}    # degrees above the x-y plane
    range: {min: 0.2, max: 10.0}
    topic: /lidar_top/points
    invalid: free
floor: {z: 0.0, margin: 0.05}    # optional: the floor plane in base_frame, m
fusion:
  free_space: strict             # strict | paper
separation:                      # optional: ISO/TS 15066 speed and separation monitoring
  human_speed: 1.6               # m/s, also the data-age margin of §1.10
  reaction_time: 0.1             # s
  stopping_time: 0.3             # s
  unseen: ignore                 # ignore | obstacle: what the speed factor's distance counts
topics:
  joint_states: /joint_states
  odometry: /odom                # optional: nav_msgs/Odometry of base_frame (§1.10)
"""


@pytest.fixture
def example_dir(tmp_path: Path) -> Path:
    """A folder with the SPEC example as setup.yaml and an (empty) URDF file where it points."""
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "omni_lwr.urdf").write_text("<robot name='placeholder'/>\n")
    (tmp_path / "setup.yaml").write_text(SPEC_EXAMPLE, encoding="utf-8")
    return tmp_path


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# ---------------------------------------------------------------------------------------
# The SPEC example
# ---------------------------------------------------------------------------------------


def test_spec_example_values(example_dir: Path) -> None:
    setup = load_setup(example_dir / "setup.yaml")
    assert setup.path == (example_dir / "setup.yaml").resolve()
    r = setup.robot
    assert r.urdf == (example_dir / "robots" / "omni_lwr.urdf").resolve()
    assert dict(r.package_paths) == {} and dict(r.joint_velocity) == {}
    assert r.base_frame == "base_link"
    assert (r.platform.max_velocity_x, r.platform.max_velocity_y, r.platform.max_velocity_yaw) == (1.0, 1.0, 1.5)
    assert (r.padding, r.sample_spacing, r.joint_state_timeout) == (0.03, 0.05, 0.1)
    sep = setup.separation
    assert (sep.human_speed, sep.reaction_time, sep.stopping_time, sep.unseen) == (1.6, 0.1, 0.3, "ignore")
    assert setup.topics.odometry == "/odom"
    c = setup.close_range
    assert (c.horizon, c.resolution) == (0.5, 0.10)
    assert c.bounds_min == (-2.5, -2.5, 0.0) and c.bounds_max == (2.5, 2.5, 2.2)
    assert c.min_cell == (-25, -25, 0) and c.dims == (50, 50, 22)
    assert [s.name for s in setup.sensors] == ["kinect_left", "laser_front", "lidar_top"]

    cam = setup.sensors[0]
    assert isinstance(cam, DepthCameraSetup) and cam.kind == "depth_camera"
    assert (cam.width, cam.height, cam.frame, cam.topic, cam.invalid) == (
        640,
        480,
        "base_link",
        "/kinect_left/depth/image_raw",
        "unknown",
    )
    # fx = 320 / tan(28.5°) = 320 / 0.542956 ≈ 589.367; fy = 240 / tan(21.5°) = 240 / 0.393910 ≈ 609.275.
    assert cam.fx == pytest.approx(589.3667, abs=1e-3)
    assert cam.fy == pytest.approx(609.2755, abs=1e-3)
    assert (cam.cx, cam.cy) == (319.5, 239.5)
    assert math.degrees(cam.fov_horizontal_rad) == pytest.approx(57.0, abs=1e-9)
    assert math.degrees(cam.fov_vertical_rad) == pytest.approx(43.0, abs=1e-9)
    assert (cam.range_min, cam.range_max, cam.timeout, cam.rate) == (0.6, 7.0, 0.2, None)
    assert (cam.noise.s0, cam.noise.s1, cam.noise.s2, cam.noise.k) == (0.0, 0.0, 0.0029, 3.0)
    assert cam.noise.sigma(2.0) == pytest.approx(0.0116) and cam.noise.margin(2.0) == pytest.approx(0.0348)
    # R = Rz(0.5)·Ry(0.6): the optical z axis (third column) = (cos .5 sin .6, sin .5 sin .6, cos .6).
    T = cam.T_frame_sensor
    assert T.shape == (4, 4) and T.dtype == np.float64 and not T.flags.writeable
    np.testing.assert_allclose(T[:3, 3], [0.3, 0.3, 1.3])
    np.testing.assert_allclose(T[:3, 2], [0.8775826 * 0.5646425, 0.4794255 * 0.5646425, 0.8253356], atol=1e-6)
    np.testing.assert_allclose(T[:3, :3], rz(0.5) @ ry(0.6), atol=1e-12)
    np.testing.assert_array_equal(T[3], [0, 0, 0, 1])

    laser = setup.sensors[1]
    assert isinstance(laser, LaserScannerSetup) and laser.kind == "laser_scanner"
    assert laser.count == 541
    assert laser.angle_min_rad == pytest.approx(-3 * math.pi / 4)
    assert laser.angle_max_rad == pytest.approx(3 * math.pi / 4)
    assert laser.angle_increment_rad == pytest.approx(math.radians(0.5))
    assert (laser.range_min, laser.range_max, laser.invalid, laser.timeout) == (0.05, 8.0, "free", 0.5)
    assert (laser.noise.s0, laser.noise.s1, laser.noise.s2) == (0.0, 0.0, 0.0)  # no noise unless given
    np.testing.assert_allclose(laser.T_frame_sensor[:3, :3], rz(0.785), atol=1e-12)

    lidar = setup.sensors[2]
    assert isinstance(lidar, LidarSetup) and lidar.kind == "lidar"
    assert (lidar.azimuth_count, lidar.elevation_count) == (360, 16)
    assert lidar.azimuth_min_rad == pytest.approx(-math.pi)
    assert lidar.azimuth_increment_rad == pytest.approx(math.radians(1.0))
    assert lidar.elevation_min_rad == pytest.approx(math.radians(-15.0))
    assert lidar.elevation_max_rad == pytest.approx(math.radians(15.0))
    assert lidar.elevation_increment_rad == pytest.approx(math.radians(2.0))
    assert lidar.invalid == "free"
    np.testing.assert_array_equal(lidar.T_frame_sensor, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1], [0, 0, 0, 1]])

    assert setup.floor is not None and (setup.floor.z, setup.floor.margin) == (0.0, 0.05)
    assert setup.fusion.free_space == "strict"
    assert setup.topics.joint_states == "/joint_states"
    assert setup.sensor("lidar_top") is lidar
    with pytest.raises(KeyError, match="kinect_left, laser_front, lidar_top"):
        setup.sensor("nope")


def test_rpy_is_urdf_convention() -> None:
    """R = Rz(yaw)·Ry(pitch)·Rx(roll), against hand-built elementary rotations and one case worked by hand."""
    roll, pitch, yaw = 0.3, -0.7, 2.1
    T = pose_matrix((1.0, -2.0, 3.0), (roll, pitch, yaw))
    np.testing.assert_allclose(T[:3, :3], rz(yaw) @ ry(pitch) @ rx(roll), atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [1.0, -2.0, 3.0])
    # roll = pitch = yaw = π/2: Rx takes y to z, Ry takes z to x, Rz takes x to y, so y -> y;
    # x: Rx keeps x, Ry takes x to -z, Rz keeps -z: x -> -z; z: Rx z -> -y, Ry keeps, Rz -y -> x.
    R = pose_matrix((0, 0, 0), (math.pi / 2, math.pi / 2, math.pi / 2))[:3, :3]
    np.testing.assert_allclose(R, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-12)


def test_defaults_and_relative_paths(tmp_path: Path) -> None:
    (tmp_path / "cfg" / "urdf").mkdir(parents=True)
    (tmp_path / "pkgs" / "my_robot").mkdir(parents=True)
    (tmp_path / "cfg" / "urdf" / "r.urdf").write_text("<robot name='r'/>\n")
    text = """
robot:
  urdf: urdf/r.urdf
  package_paths: {my_robot: ../pkgs/my_robot}
  joint_velocity: {joint_1: 0.5}
close_range:
  bounds: {min: [-1, -1, 0], max: [1, 1, 2]}
sensors:
  - {name: cam, type: depth_camera, pose: {xyz: [0, 0, 1]}, width: 4, height: 3,
     intrinsics: {fx: 2.0, fy: 2.5, cx: 1.5, cy: 1.0}, range: {min: 0.3, max: 5}, topic: /cam}
  - {name: scan, type: laser_scanner, pose: {}, angle: {min: -90, max: 90, increment: 1e-1},
     range: {min: 0, max: 1.0e+1}, topic: /scan, rate: 10}
  - {name: lid, type: lidar, pose: {rpy: [0, 0, 1]}, angle: {min: 0, max: 0, increment: 1},
     elevation: {min: 0, max: 0, increment: 1}, range: {min: 0.1, max: 3}, topic: /pts}
"""
    (tmp_path / "cfg" / "s.yaml").write_text(text)
    setup = load_setup(tmp_path / "cfg" / "s.yaml")
    r = setup.robot
    assert r.urdf == (tmp_path / "cfg" / "urdf" / "r.urdf").resolve()
    assert dict(r.package_paths) == {"my_robot": (tmp_path / "pkgs" / "my_robot").resolve()}
    assert dict(r.joint_velocity) == {"joint_1": 0.5}
    assert (r.base_frame, r.platform, r.padding, r.sample_spacing) == ("base_link", None, 0.03, 0.05)
    assert (setup.close_range.horizon, setup.close_range.resolution) == (0.5, 0.10)
    assert setup.floor is None and setup.fusion.free_space == "strict"
    assert setup.topics.joint_states == "/joint_states" and setup.topics.odometry is None
    assert setup.robot.joint_state_timeout == 0.1
    sep = setup.separation
    assert (sep.human_speed, sep.reaction_time, sep.stopping_time, sep.unseen) == (1.6, 0.1, 0.3, "ignore")
    cam, scan, lid = setup.sensors
    assert (cam.fx, cam.fy, cam.cx, cam.cy, cam.frame) == (2.0, 2.5, 1.5, 1.0, "base_link")
    assert (cam.invalid, scan.invalid, lid.invalid) == ("unknown", "free", "free")
    assert cam.timeout == scan.timeout == lid.timeout == 0.5
    assert (cam.noise.s0, cam.noise.s1, cam.noise.s2, cam.noise.k) == (0.0, 0.0, 0.0, 3.0)
    np.testing.assert_array_equal(scan.T_frame_sensor, np.eye(4))
    assert (scan.count, scan.rate, scan.range_min, scan.range_max) == (1801, 10.0, 0.0, 10.0)  # 1e-1 is a number
    assert (lid.azimuth_count, lid.elevation_count) == (1, 1)
    np.testing.assert_allclose(lid.T_frame_sensor[:3, :3], rz(1.0), atol=1e-12)


def test_parse_setup_from_mapping(example_dir: Path) -> None:
    mapping = yaml.safe_load(SPEC_EXAMPLE)
    setup = parse_setup(mapping, example_dir)
    assert setup.path is None and setup.sensors[1].count == 541
    assert setup == dataclasses.replace(load_setup(example_dir / "setup.yaml"), path=None)
    mapping["close_range"]["resolution"] = -1
    with pytest.raises(CloserangeError, match=r"^<setup>: close_range\.resolution: must be positive"):
        parse_setup(mapping, example_dir)
    with pytest.raises(CloserangeError, match=r"^mine: close_range\.resolution"):
        parse_setup(mapping, example_dir, source="mine")


def test_beam_count_rounds(example_dir: Path) -> None:
    """round((max − min)/increment) + 1, also when the span is not a whole number of steps."""
    for lo, hi, inc, count in [(-135, 135, 0.5, 541), (0, 10, 3, 4), (0, 10, 4, 4), (-119.9, 120, 0.25, 961)]:
        m = yaml.safe_load(SPEC_EXAMPLE)
        m["sensors"][1]["angle"] = {"min": lo, "max": hi, "increment": inc}
        assert parse_setup(m, example_dir).sensors[1].count == count


# ---------------------------------------------------------------------------------------
# Bad setups: each a change to the SPEC example, the key its message must name, and the rule
# ---------------------------------------------------------------------------------------

_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _walk(mapping: dict, key_path: str):
    keys = [int(i) if i else k for k, i in _TOKEN.findall(key_path)]
    node = mapping
    for k in keys[:-1]:
        node = node[k]
    return node, keys[-1]


def set_(key_path: str, value):
    def change(m: dict) -> None:
        node, last = _walk(m, key_path)
        node[last] = value

    return change


def del_(key_path: str):
    def change(m: dict) -> None:
        node, last = _walk(m, key_path)
        del node[last]

    return change


def _bad(mapping: dict, tmp: Path) -> str:
    path = tmp / "setup.yaml"
    path.write_text(yaml.safe_dump(mapping, sort_keys=False))
    with pytest.raises(CloserangeError) as info:
        load_setup(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: "), message
    return message


BAD_SETUPS = [
    # (id, change, key named, rule text)
    (
        "unknown_top_key",
        set_("sensor", []),
        "sensor",
        "unknown key (allowed: robot, close_range, sensors, floor, fusion, separation, topics)",
    ),
    (
        "unknown_separation_key",
        set_("separation.walking_speed", 1.6),
        "separation.walking_speed",
        "unknown key (allowed: human_speed, reaction_time, stopping_time, unseen)",
    ),
    (
        "unknown_topics_key",
        set_("topics.odom", "/odom"),
        "topics.odom",
        "unknown key (allowed: joint_states, odometry)",
    ),
    (
        "negative_human_speed",
        set_("separation.human_speed", -1.6),
        "separation.human_speed",
        "must not be negative (got -1.6)",
    ),
    ("string_reaction_time", set_("separation.reaction_time", "0.1 s"), "separation.reaction_time", "must be a number"),
    (
        "nan_stopping_time",
        set_("separation.stopping_time", math.nan),
        "separation.stopping_time",
        "must be a finite number",
    ),
    (
        "bad_unseen",
        set_("separation.unseen", "unsafe"),
        "separation.unseen",
        "must be one of ignore | obstacle (got string 'unsafe')",
    ),
    ("separation_not_mapping", set_("separation", [1.6]), "separation", "must be a mapping"),
    (
        "zero_joint_state_timeout",
        set_("robot.joint_state_timeout", 0),
        "robot.joint_state_timeout",
        "must be positive (got 0.0)",
    ),
    (
        "bool_joint_state_timeout",
        set_("robot.joint_state_timeout", True),
        "robot.joint_state_timeout",
        "must be a number (got bool true)",
    ),
    ("odometry_not_string", set_("topics.odometry", 5), "topics.odometry", "must be a string (got number 5)"),
    (
        "odometry_is_joint_states",
        set_("topics.odometry", "/joint_states"),
        "topics.odometry",
        "is also topics.joint_states",
    ),
    ("sensor_topic_is_odometry", set_("sensors[1].topic", "/odom"), "sensors[1].topic", "is also topics.odometry"),
    ("unknown_robot_key", set_("robot.paddin", 0.1), "robot.paddin", "unknown key (allowed: urdf, package_paths,"),
    (
        "unknown_fov_key",
        set_("sensors[0].fov.horizonal", 50),
        "sensors[0].fov.horizonal",
        "unknown key (allowed: horizontal, vertical)",
    ),
    (
        "unknown_platform_key",
        set_("robot.platform.max_velocity.z", 1.0),
        "robot.platform.max_velocity.z",
        "allowed: x, y, yaw",
    ),
    (
        "laser_key_on_camera",
        set_("sensors[0].angle", {"min": 0, "max": 1, "increment": 1}),
        "sensors[0].angle",
        "unknown key",
    ),
    ("unknown_floor_key", set_("floor.height", 0.0), "floor.height", "allowed: z, margin"),
    (
        "string_for_number",
        set_("close_range.resolution", "0.1m"),
        "close_range.resolution",
        "must be a number (got string '0.1m')",
    ),
    ("bool_for_number", set_("robot.padding", True), "robot.padding", "must be a number (got bool true)"),
    ("null_required", set_("close_range.bounds.max", None), "close_range.bounds.max", "required key has no value"),
    ("float_width", set_("sensors[0].width", 640.5), "sensors[0].width", "must be an integer (got number 640.5)"),
    ("string_topic", set_("sensors[1].topic", 5), "sensors[1].topic", "must be a string (got number 5)"),
    ("missing_urdf_key", del_("robot.urdf"), "robot.urdf", "required key is missing"),
    ("missing_topic", del_("sensors[1].topic"), "sensors[1].topic", "required key is missing"),
    ("missing_bounds", del_("close_range.bounds"), "close_range.bounds", "required key is missing"),
    (
        "missing_type",
        del_("sensors[2].type"),
        "sensors[2].type",
        "required key is missing (one of depth_camera | laser_scanner | lidar)",
    ),
    ("missing_elevation", del_("sensors[2].elevation"), "sensors[2].elevation", "required key is missing"),
    ("missing_sensors", del_("sensors"), "sensors", "required key is missing"),
    (
        "duplicate_name",
        set_("sensors[2].name", "kinect_left"),
        "sensors[2].name",
        "duplicate sensor name 'kinect_left' (also sensors[0])",
    ),
    (
        "duplicate_topic",
        set_("sensors[1].topic", "/kinect_left/depth/image_raw"),
        "sensors[1].topic",
        "duplicate topic '/kinect_left/depth/image_raw' (also sensors[0], kinect_left)",
    ),
    (
        "topic_is_joint_states",
        set_("sensors[2].topic", "/joint_states"),
        "sensors[2].topic",
        "is also topics.joint_states",
    ),
    (
        "unknown_type",
        set_("sensors[1].type", "sonar"),
        "sensors[1].type",
        "must be one of depth_camera | laser_scanner | lidar (got string 'sonar')",
    ),
    ("zero_resolution", set_("close_range.resolution", 0), "close_range.resolution", "must be positive (got 0.0)"),
    ("negative_horizon", set_("close_range.horizon", -0.5), "close_range.horizon", "must be positive (got -0.5)"),
    ("zero_width", set_("sensors[0].width", 0), "sensors[0].width", "must be positive (got 0)"),
    (
        "zero_increment",
        set_("sensors[1].angle.increment", 0.0),
        "sensors[1].angle.increment",
        "must be positive (got 0.0)",
    ),
    ("zero_sample_spacing", set_("robot.sample_spacing", 0), "robot.sample_spacing", "must be positive"),
    ("zero_timeout", set_("sensors[0].timeout", 0), "sensors[0].timeout", "must be positive"),
    (
        "inverted_bounds",
        set_("close_range.bounds.min", [-2.5, 3.0, 0.0]),
        "close_range.bounds.min[1]",
        "must be less than bounds.max[1] on axis y (got 3.0 >= 2.5)",
    ),
    (
        "inverted_angle",
        set_("sensors[1].angle.min", 140.0),
        "sensors[1].angle.min",
        "must not exceed angle.max (got 140.0 > 135.0)",
    ),
    (
        "bounds_beyond_octomap",
        set_("close_range.bounds.max", [2.5, 2.5, 3300.0]),
        "close_range.bounds.max[2]",
        "outside OctoMap's key range of +-32768 cells of 0.1 m on axis z",
    ),
    (
        "bounds_beyond_octomap_min",
        set_("close_range.bounds.min", [-3276.9, -2.5, 0.0]),
        "close_range.bounds.min[0]",
        "outside OctoMap's key range",
    ),
    (
        "bad_invalid",
        set_("sensors[0].invalid", "ignore"),
        "sensors[0].invalid",
        "must be one of unknown | free | obstacle (got string 'ignore')",
    ),
    (
        "bad_free_space",
        set_("fusion.free_space", "loose"),
        "fusion.free_space",
        "must be one of strict | paper (got string 'loose')",
    ),
    ("negative_padding", set_("robot.padding", -0.01), "robot.padding", "must not be negative (got -0.01)"),
    ("negative_floor_margin", set_("floor.margin", -0.05), "floor.margin", "must not be negative"),
    (
        "negative_velocity",
        set_("robot.platform.max_velocity.yaw", -1.5),
        "robot.platform.max_velocity.yaw",
        "must not be negative",
    ),
    (
        "negative_joint_velocity",
        set_("robot.joint_velocity", {"lwr_joint_1": -1}),
        "robot.joint_velocity.lwr_joint_1",
        "must not be negative",
    ),
    (
        "range_min_ge_max",
        set_("sensors[1].range.min", 9.0),
        "sensors[1].range.min",
        "must be less than range.max (got 9.0 >= 8.0)",
    ),
    (
        "camera_range_min_zero",
        set_("sensors[0].range.min", 0.0),
        "sensors[0].range.min",
        "must be positive: a depth camera's z-depth (got 0.0)",
    ),
    (
        "laser_range_min_negative",
        set_("sensors[1].range.min", -0.1),
        "sensors[1].range.min",
        "must not be negative (got -0.1)",
    ),
    (
        "fov_180",
        set_("sensors[0].fov.horizontal", 180.0),
        "sensors[0].fov.horizontal",
        "must lie in (0, 180) degrees (got 180.0)",
    ),
    (
        "fov_zero",
        set_("sensors[0].fov.vertical", 0),
        "sensors[0].fov.vertical",
        "must lie in (0, 180) degrees (got 0.0)",
    ),
    (
        "fov_and_intrinsics",
        set_("sensors[0].intrinsics", {"fx": 500, "fy": 500, "cx": 320, "cy": 240}),
        "sensors[0].fov",
        "give exactly one of fov and intrinsics (got both)",
    ),
    ("neither_fov_nor_intrinsics", del_("sensors[0].fov"), "sensors[0].fov", "give exactly one of fov and intrinsics"),
    (
        "intrinsics_negative_fx",
        lambda m: (
            m["sensors"][0].pop("fov"),
            m["sensors"][0].update(intrinsics={"fx": -5.0, "fy": 500, "cx": 320, "cy": 240}),
        ),
        "sensors[0].intrinsics.fx",
        "must be positive (got -5.0)",
    ),
    (
        "intrinsics_missing_cy",
        lambda m: (m["sensors"][0].pop("fov"), m["sensors"][0].update(intrinsics={"fx": 5.0, "fy": 500, "cx": 320})),
        "sensors[0].intrinsics.cy",
        "required key is missing",
    ),
    (
        "infinite_range",
        set_("sensors[2].range.max", math.inf),
        "sensors[2].range.max",
        "must be a finite number (got inf)",
    ),
    (
        "nan_pose",
        set_("sensors[0].pose.xyz", [0.3, math.nan, 1.3]),
        "sensors[0].pose.xyz[1]",
        "must be a finite number (got nan)",
    ),
    (
        "short_xyz",
        set_("sensors[0].pose.xyz", [0.3, 0.3]),
        "sensors[0].pose.xyz",
        "must be a list of 3 numbers (got list of 2)",
    ),
    (
        "long_rpy",
        set_("sensors[1].pose.rpy", [0, 0, 0, 1]),
        "sensors[1].pose.rpy",
        "must be a list of 3 numbers (got list of 4)",
    ),
    (
        "scalar_bounds",
        set_("close_range.bounds.min", 0.0),
        "close_range.bounds.min",
        "must be a list of 3 numbers (got number 0.0)",
    ),
    (
        "elevation_beyond_90",
        set_("sensors[2].elevation.max", 95.0),
        "sensors[2].elevation.max",
        "must be at most 90 degrees",
    ),
    (
        "azimuth_wraps",
        set_("sensors[2].angle.max", 180.0),
        "sensors[2].angle",
        "beams must not wrap onto each other: 361 beams",
    ),
    (
        "negative_sigma",
        set_("sensors[0].noise.sigma", [0.0, -0.1, 0.0029]),
        "sensors[0].noise.sigma[1]",
        "must not be negative",
    ),
    (
        "short_sigma",
        set_("sensors[0].noise.sigma", [0.0, 0.0029]),
        "sensors[0].noise.sigma",
        "must be a list [s0, s1, s2] or one number",
    ),
    ("sensors_not_list", set_("sensors", {"name": "x"}), "sensors", "must be a list of sensors (got mapping)"),
    ("sensors_empty", set_("sensors", []), "sensors", "must list at least one sensor"),
    (
        "sensor_not_mapping",
        set_("sensors[1]", "laser_front"),
        "sensors[1]",
        "must be a mapping (got string 'laser_front')",
    ),
    ("robot_not_mapping", set_("robot", "omni_lwr.urdf"), "robot", "must be a mapping (got string 'omni_lwr.urdf')"),
    ("empty_name", set_("sensors[0].name", " "), "sensors[0].name", "must not be empty"),
    ("missing_urdf_file", set_("robot.urdf", "robots/nope.urdf"), "robot.urdf", "file not found: "),
    (
        "missing_package_folder",
        set_("robot.package_paths", {"lwr": "meshes/lwr"}),
        "robot.package_paths.lwr",
        "folder not found: ",
    ),
]


@pytest.mark.parametrize("change, key, rule", [b[1:] for b in BAD_SETUPS], ids=[b[0] for b in BAD_SETUPS])
def test_bad_setup_names_key_and_rule(example_dir: Path, change, key: str, rule: str) -> None:
    mapping = yaml.safe_load(SPEC_EXAMPLE)
    change(mapping)
    message = _bad(mapping, example_dir)
    assert f": {key}: " in message, message
    assert rule in message, message


def test_missing_urdf_names_resolved_path(example_dir: Path) -> None:
    (example_dir / "robots" / "omni_lwr.urdf").unlink()
    with pytest.raises(CloserangeError) as info:
        load_setup(example_dir / "setup.yaml")
    expected = f"{example_dir / 'setup.yaml'}: robot.urdf: file not found: {(example_dir / 'robots' / 'omni_lwr.urdf').resolve()}"
    assert str(info.value) == expected


def test_yaml_syntax_error_names_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("robot:\n  urdf: r.urdf\nclose_range:\n  bounds: {min: [0, 0, 0], max: [1, 1, 1]\nsensors: []\n")
    with pytest.raises(CloserangeError, match=rf"^{re.escape(str(path))}:5: YAML syntax error: ") as info:
        load_setup(path)
    assert "\n" not in str(info.value)
    path.write_text("robot:\n  urdf: r.urdf\n   padding: 0.1\n")
    with pytest.raises(CloserangeError, match=rf"^{re.escape(str(path))}:3: YAML syntax error"):
        load_setup(path)


def test_duplicate_yaml_key_names_line(example_dir: Path) -> None:
    path = example_dir / "setup.yaml"
    path.write_text(SPEC_EXAMPLE.replace("  padding: 0.03", "  padding: 0.03\n  padding: 0.05"))
    with pytest.raises(
        CloserangeError, match=rf"^{re.escape(str(path))}:9: YAML syntax error: duplicate key 'padding'$"
    ):
        load_setup(path)


@pytest.mark.parametrize(
    "text, rule",
    [
        ("- robot\n- sensors\n", "top level: must be a mapping (got list of 2)"),
        ("just a string\n", "top level: must be a mapping (got string 'just a string')"),
        ("", "empty setup: expected a mapping with robot, close_range and sensors"),
        ("# only a comment\n", "empty setup"),
    ],
)
def test_file_that_is_not_a_mapping(tmp_path: Path, text: str, rule: str) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(CloserangeError) as info:
        load_setup(path)
    assert str(info.value).startswith(f"{path}: ") and rule in str(info.value)


def test_missing_file_and_folder(tmp_path: Path) -> None:
    with pytest.raises(CloserangeError, match=rf"^{re.escape(str(tmp_path / 'none.yaml'))}: setup file not found$"):
        load_setup(tmp_path / "none.yaml")
    with pytest.raises(CloserangeError, match=r": is a folder, not a setup file$"):
        load_setup(tmp_path)


def test_bad_setup_through_cli(example_dir: Path, run_cli) -> None:
    """`closerange run` on a bad setup: one line, no traceback, exit status ≠ 0."""
    mapping = yaml.safe_load(SPEC_EXAMPLE)
    mapping["close_range"]["resolution"] = "fine"
    (example_dir / "setup.yaml").write_text(yaml.safe_dump(mapping))
    result = run_cli("run", example_dir / "setup.yaml", example_dir / "bag", "--out", example_dir / "out")
    assert result.returncode != 0 and "Traceback" not in result.stderr
    assert "close_range.resolution: must be a number (got string 'fine')" in result.stderr


def test_dataclasses_are_frozen(example_dir: Path) -> None:
    setup = load_setup(example_dir / "setup.yaml")
    with pytest.raises(AttributeError):
        setup.close_range.resolution = 0.05  # type: ignore[misc]
    with pytest.raises(TypeError):
        setup.robot.package_paths["x"] = Path("/")  # type: ignore[index]
    with pytest.raises(ValueError):
        setup.sensors[0].T_frame_sensor[0, 0] = 2.0


# ---------------------------------------------------------------------------------------
# The default setup (SPEC §2)
# ---------------------------------------------------------------------------------------


@pytest.fixture
def default_copy(tmp_path: Path) -> Path:
    """The default setup file copied beside a placeholder URDF: its geometry needs no robot."""
    shutil.copy(default_setup_path(), tmp_path / "default_setup.yaml")
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "omni_lwr.urdf").write_text("<robot name='placeholder'/>\n")
    return tmp_path / "default_setup.yaml"


def test_default_setup_loads() -> None:
    urdf = default_setup_path().parent / "robots" / "omni_lwr.urdf"
    if not urdf.is_file():
        pytest.skip(f"the default robot {urdf} has not landed yet")
    setup = load_default_setup()
    assert setup.robot.urdf == urdf.resolve() and setup.path == default_setup_path()


def test_default_setup_is_the_papers(default_copy: Path) -> None:
    setup = load_setup(default_copy)
    assert setup.robot.base_frame == "base_link" and setup.robot.platform is not None
    assert (setup.close_range.horizon, setup.close_range.resolution) == (0.5, 0.10)
    assert setup.close_range.bounds_min == (-2.5, -2.5, 0.0) and setup.close_range.bounds_max == (2.5, 2.5, 2.2)
    assert setup.floor is not None and (setup.floor.z, setup.floor.margin) == (0.0, 0.05)
    cams = [s for s in setup.sensors if isinstance(s, DepthCameraSetup)]
    lasers = [s for s in setup.sensors if isinstance(s, LaserScannerSetup)]
    assert len(cams) == 2 and len(lasers) == 2 and len(setup.sensors) == 4
    for cam in cams:
        assert (cam.width, cam.height, cam.range_min, cam.range_max, cam.rate) == (640, 480, 0.6, 7.0, 15.0)
        assert math.degrees(cam.fov_horizontal_rad) == pytest.approx(57.0)
        assert (cam.noise.s2, cam.noise.k, cam.invalid) == (0.0029, 3.0, "unknown")
        assert 1.6 <= cam.xyz[2] <= 1.9 and cam.xyz[0] < -0.5  # high, at the rear
    for laser in lasers:
        assert (laser.count, laser.rate, laser.invalid) == (541, 12.5, "free")
        assert math.degrees(laser.angle_increment_rad) == pytest.approx(0.5)
        assert 0.01 <= laser.noise.s0 <= 0.03 and laser.xyz[2] == pytest.approx(0.15)
        # Every point of the box lies within range max, so no return can be mistaken for one.
        corners = np.array([[x, y, z] for x in (-2.5, 2.5) for y in (-2.5, 2.5) for z in (0.0, 2.2)])
        assert np.linalg.norm(corners - laser.xyz, axis=1).max() < laser.range_max


def _pixel(cam: DepthCameraSetup, p_base: np.ndarray) -> np.ndarray:
    """(N, 3) points in base_link [m] -> (N, 3) columns u, v, z-depth (SPEC §1.3 conventions)."""
    T = cam.T_frame_sensor
    p = (np.atleast_2d(p_base) - T[:3, 3]) @ T[:3, :3]
    return np.column_stack([cam.fx * p[:, 0] / p[:, 2] + cam.cx, cam.fy * p[:, 1] / p[:, 2] + cam.cy, p[:, 2]])


def _seen(cam: DepthCameraSetup, p_base: np.ndarray) -> np.ndarray:
    u, v, z = _pixel(cam, p_base).T
    return (
        (z >= cam.range_min)
        & (z <= cam.range_max)
        & (u >= -0.5)
        & (u < cam.width - 0.5)
        & (v >= -0.5)
        & (v < cam.height - 0.5)
    )


def test_default_cameras_watch_the_arm_and_each_side(default_copy: Path) -> None:
    setup = load_setup(default_copy)
    left, right = setup.sensor("kinect_left"), setup.sensor("kinect_right")
    for cam, side in ((left, 1.0), (right, -1.0)):
        assert cam.xyz[1] * side > 0
        # The stated aim point (1.2, ±0.6, 0.8) is at the image centre (rpy rounded to 1e-4 rad).
        u, v, _ = _pixel(cam, np.array([1.2, 0.6 * side, 0.8]))[0]
        assert abs(u - cam.cx) < 0.5 and abs(v - cam.cy) < 0.5
        # Upright with level rows: the optical x axis (image right) is horizontal and points to the
        # robot's right (−y) when looking forward, the optical y axis (image down) points down.
        x_axis, y_axis = cam.T_frame_sensor[:3, 0], cam.T_frame_sensor[:3, 1]
        assert abs(x_axis[2]) < 1e-4 and x_axis[1] < 0 and y_axis[2] < 0
        # A person beside the robot on this camera's side: torso and reaching arm at 0.8–1.6 m.
        person = np.array([[x, 0.9 * side, z] for x in (0.2, 0.6, 1.0) for z in (0.8, 1.2, 1.6)])
        assert _seen(cam, person).all(), _pixel(cam, person)
    # The arm's workspace above the front of the platform: seen by some camera, its centre line by both.
    workspace = np.array([[x, y, z] for x in (0.5, 0.8, 1.1) for y in (-0.3, 0.0, 0.3) for z in (0.7, 1.0, 1.3)])
    assert (_seen(left, workspace) | _seen(right, workspace)).all()
    centre_line = workspace[workspace[:, 1] == 0.0]
    assert _seen(left, centre_line).all() and _seen(right, centre_line).all()


def test_default_lasers_see_all_round(default_copy: Path) -> None:
    """Every direction around the platform at scan height, 1.5 m from B, is within some scanner's
    270° and its line of sight does not cross the 1.2 × 0.7 m platform footprint."""
    setup = load_setup(default_copy)
    lasers = [s for s in setup.sensors if isinstance(s, LaserScannerSetup)]
    half = np.array([0.6, 0.35])
    for phi in np.radians(np.arange(0.0, 360.0, 2.0)):
        target = 1.5 * np.array([math.cos(phi), math.sin(phi)])
        seen_by = []
        for laser in lasers:
            T = laser.T_frame_sensor
            d = np.linalg.solve(T[:3, :3], np.append(target, laser.xyz[2]) - T[:3, 3])
            bearing = math.atan2(d[1], d[0])
            in_fan = (
                laser.angle_min_rad - 1e-9
                <= bearing
                <= laser.angle_min_rad + (laser.count - 1) * laser.angle_increment_rad + 1e-9
            )
            along = np.linspace(0.0, 1.0, 400)[1:, None]
            path = np.asarray(laser.xyz[:2]) + along * (target - np.asarray(laser.xyz[:2]))
            blocked = (np.abs(path) < half - 1e-6).all(axis=1).any()
            if in_fan and not blocked:
                seen_by.append(laser.name)
        assert seen_by, f"direction {math.degrees(phi):.0f}° is seen by no laser scanner"


def test_close_range_agrees_with_lattice(example_dir: Path) -> None:
    """The setup accepts exactly the boxes the C++ Lattice accepts, with the same cells
    (seeded random boxes and resolutions, plus the edges of OctoMap's key range)."""
    from closerange import Lattice

    rng = np.random.default_rng(7)
    cases = [
        (0.1, [-3276.8, 0.0, 0.0], [3276.8, 1.0, 1.0]),
        (0.1, [-3276.81, 0.0, 0.0], [1.0, 1.0, 1.0]),
        (0.1, [0.0, 0.0, 0.0], [1.0, 1.0, 3276.81]),
        (0.01, [-327.68, -0.01, 0.0], [327.67, 0.01, 0.01]),
        (0.05, [0.0, 0.0, 0.0], [0.05, 0.1, 0.15]),
        (0.01, [-327.68, -1.0, 0.0], [327.67, 1.0, 0.3]),
    ]  # in the key range, 393 M cells: too many
    for _ in range(200):
        r = float(rng.choice([0.01, 0.02, 0.05, 0.1, 0.25]))
        lo = rng.uniform(-3.0, 3.0, 3).round(int(rng.integers(1, 4)))
        cases.append((r, lo.tolist(), (lo + rng.uniform(0.001, 3.0, 3)).round(3).tolist()))
    example = yaml.safe_load(SPEC_EXAMPLE)
    rejected = 0
    for r, lo, hi in cases:
        if not all(a < b for a, b in zip(lo, hi)):
            continue
        m = copy.deepcopy(example)
        m["close_range"].update(resolution=r, bounds={"min": lo, "max": hi})
        try:
            lattice = Lattice(r, lo, hi)
        except ValueError as err:
            rule = "outside OctoMap's key range" if "key range" in str(err) else "cells of .* a box may have"
            with pytest.raises(CloserangeError, match=rule):
                parse_setup(m, example_dir)
            rejected += 1
            continue
        c = parse_setup(m, example_dir).close_range
        assert c.min_cell == tuple(lattice.min_cell) and c.dims == tuple(lattice.dims), (r, lo, hi)
    assert rejected == 3

"""`closerange run` end to end (SPEC §3.2), through `python -m closerange run` on small bags made
here: a small setup with the built-in robot, a 64×48 depth camera seeing a flat wall at 2 m and a
laser scanner seeing a constant 2 m, and joint states; then bad inputs one by one. The horizon
is 0.2 s (not the default 0.5 s) only to keep the reachability sweep, and so the tests, short."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bagtools import bag_path, cut_copy, raw_point_cloud, storage_file
from closerange import bags
from closerange.bags import BagWriter
from closerange.errors import CloserangeError
from closerange.setup import default_setup_path, load_setup

SPEC_KEYS = (
    "frame",
    "stamp",
    "min_distance",
    "min_distance_bound",
    "robot_point",
    "obstacle_point",
    "link",
    "obstacle_voxels",
    "measured_voxels",
    "free_voxels",
    "reachable_voxels",
    "stale_sensors",
    "timings_ms",
)
TIMING_KEYS = ("reachability", "self_filter", "sensor_sets", "fusion", "octree", "distance", "total", "reach_wait")
JOINTS = [f"lwr_joint_{i}" for i in range(1, 8)]
POSE = np.array([0.3, 0.5, -0.2, -1.2, 0.1, 0.6, 0.0])  # rad: arm bent forward over the platform
CAMERA = "/cam/depth/image_raw"
CAMERA_INFO = "/cam/depth/camera_info"
LASER = "/laser/scan"
LIDAR = "/lidar/points"
JOINT_TOPIC = "/joint_states"
WIDTH, HEIGHT = 64, 48
BEAMS = 271  # -135°..135° in 1° steps
PERIOD = 0.1  # s between frames

SETUP = """\
robot:
  urdf: {urdf}
  base_frame: base_link
  platform: {{max_velocity: {{x: 1.0, y: 1.0, yaw: 1.5}}}}
  padding: 0.05
close_range:
  horizon: 0.2
  resolution: 0.1
  bounds: {{min: [-2.5, -2.5, 0.0], max: [2.5, 2.5, 2.2]}}
sensors:
  - name: cam
    type: depth_camera
    frame: base_link
    pose: {{xyz: [-0.55, 0.0, 1.9], rpy: [-2.1255, 0.0, -1.5708]}}
    width: {width}
    height: {height}
    fov: {{horizontal: 57.0, vertical: 43.0}}
    range: {{min: 0.6, max: 7.0}}
    topic: {camera}
    invalid: unknown
    timeout: 0.25
  - name: laser
    type: laser_scanner
    frame: base_link
    pose: {{xyz: [0.6, 0.35, 0.15], rpy: [0.0, 0.0, 0.7854]}}
    angle: {{min: -135.0, max: 135.0, increment: 1.0}}
    range: {{min: 0.05, max: 8.0}}
    topic: {laser}
    invalid: free
    timeout: 0.25
  - name: lidar
    type: lidar
    frame: base_link
    pose: {{xyz: [-0.5, 0.0, 0.8], rpy: [0.0, 0.0, 0.0]}}
    angle: {{min: -180.0, max: 170.0, increment: 10.0}}
    elevation: {{min: -10.0, max: 10.0, increment: 10.0}}
    range: {{min: 0.2, max: 10.0}}
    topic: {lidar}
    invalid: free
    timeout: 0.25
floor: {{z: 0.0, margin: 0.05}}
topics:
  joint_states: {joints}
"""


# ---------------------------------------------------------------------------------------------
# Inputs made here


@pytest.fixture
def setup_file(tmp_path) -> Path:
    path = tmp_path / "setup.yaml"
    urdf = default_setup_path().parent / "robots" / "omni_lwr.urdf"
    path.write_text(
        SETUP.format(urdf=urdf, width=WIDTH, height=HEIGHT, camera=CAMERA, laser=LASER, lidar=LIDAR, joints=JOINT_TOPIC)
    )
    return path


def stamp_of(k: int) -> float:
    return 1.0 + k * PERIOD


def raw_image(
    bag: BagWriter,
    stamp: float,
    *,
    width: int,
    height: int,
    encoding: str,
    step: int,
    data: bytes,
    frame_id: str = "cam",
):
    """A sensor_msgs/Image exactly as given (to write with ``bag.write``)."""
    return bag.types[bags.IMAGE](
        header=bag.header(stamp, frame_id),
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=0,
        step=step,
        data=np.frombuffer(data, np.uint8).copy(),
    )


def laser_message(bag: BagWriter, stamp: float, ranges: np.ndarray):
    ranges = np.asarray(ranges, np.float32)
    increment = math.radians(1.0)
    return bag.types[bags.LASER_SCAN](
        header=bag.header(stamp, "laser"),
        angle_min=math.radians(-135.0),
        angle_max=math.radians(-135.0) + (len(ranges) - 1) * increment,
        angle_increment=increment,
        time_increment=0.0,
        scan_time=0.0,
        range_min=0.05,
        range_max=8.0,
        ranges=ranges,
        intensities=np.zeros(0, np.float32),
    )


def lidar_points(range_m: float = 2.0) -> np.ndarray:
    """(36·3, 3) float64 [m]: one point at ``range_m`` on every beam of the setup's lidar."""
    azimuth, elevation = np.meshgrid(np.radians(np.arange(-180.0, 171.0, 10.0)), np.radians([-10.0, 0.0, 10.0]))
    directions = np.stack(
        [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)], axis=-1
    )
    return range_m * directions.reshape(-1, 3)


def write_run_bag(
    path: Path,
    storage: str = "mcap",
    frames: int = 4,
    *,
    first_joint_frame: int = 0,
    camera_info: bool = True,
    skip_topics: tuple[str, ...] = (),
    special=None,
) -> Path:
    """Per frame k (stamp 1 + 0.1·k): joint states (from ``first_joint_frame``), a CameraInfo,
    a flat 32FC1 depth image at 2 m, a laser scan of 2 m everywhere, a lidar cloud at 2 m. ``special(bag, k, stamp)``
    may write a message in place of frame k's depth image (returning True) or besides it."""
    setup_fx = (WIDTH / 2) / math.tan(math.radians(57.0) / 2)
    setup_fy = (HEIGHT / 2) / math.tan(math.radians(43.0) / 2)
    with BagWriter(path, storage) as bag:
        for k in range(frames):
            t = stamp_of(k)
            if k >= first_joint_frame and JOINT_TOPIC not in skip_topics:
                bag.write_joint_state(JOINT_TOPIC, t, JOINTS, POSE + 0.02 * k)
            if camera_info:
                bag.write_camera_info(
                    CAMERA_INFO, t, WIDTH, HEIGHT, setup_fx, setup_fy, (WIDTH - 1) / 2, (HEIGHT - 1) / 2, "cam"
                )
            replaced = special(bag, k, t) if special is not None else False
            if not replaced and CAMERA not in skip_topics:
                bag.write_depth_image(CAMERA, t, np.full((HEIGHT, WIDTH), 2.0, np.float32), "cam")
            if LASER not in skip_topics:
                bag.write(LASER, bags.LASER_SCAN, t, laser_message(bag, t, np.full(BEAMS, 2.0)))
            if LIDAR not in skip_topics:
                bag.write_point_cloud(LIDAR, t, lidar_points(), "lidar")
    return path


# ---------------------------------------------------------------------------------------------
# Running and checking


def closerange_run(setup, bag, out, *extra, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "closerange", "run", str(setup), str(bag), "--out", str(out), *map(str, extra)],
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )


def assert_one_line_error(result: subprocess.CompletedProcess, *needles: str) -> str:
    assert result.returncode != 0, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("closerange run: error: ")]
    assert len(errors) == 1, result.stderr
    for needle in needles:
        assert needle in errors[0], errors[0]
    return errors[0]


def warnings_of(result: subprocess.CompletedProcess) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.startswith("closerange run: warning: ")]


def read_results(out: Path) -> list[dict]:
    """Every line of results.jsonl, each whole and valid JSON with every SPEC key, frames 0, 1, …"""
    text = (out / "results.jsonl").read_text()
    assert text == "" or text.endswith("\n")
    records = [json.loads(line) for line in text.splitlines()]
    for number, record in enumerate(records):
        assert list(record)[0] == "frame"
        assert record["frame"] == number
        for key in SPEC_KEYS:
            assert key in record, (key, record)
        for key in TIMING_KEYS:
            assert isinstance(record["timings_ms"][key], (int, float))
        assert isinstance(record["stale_sensors"], list)
        for key in ("obstacle_voxels", "measured_voxels", "free_voxels", "reachable_voxels"):
            assert isinstance(record[key], int) and record[key] >= 0
        if record["obstacle_voxels"] == 0:
            for key in ("min_distance", "min_distance_bound", "robot_point", "obstacle_point", "link"):
                assert record[key] is None
        else:
            assert 0 <= record["min_distance_bound"] <= record["min_distance"] + 1e-9
            assert len(record["robot_point"]) == 3 and len(record["obstacle_point"]) == 3
    return records


def octree_files(out: Path) -> list[str]:
    return sorted(p.name for p in (out / "octrees").iterdir())


def assert_octrees(out: Path, frames: int, reach: bool = False) -> None:
    names = set(octree_files(out))
    for number in range(frames):
        bt = out / "octrees" / f"{number:06d}.bt"
        assert bt.name in names and bt.stat().st_size > 0
        assert (f"{number:06d}.reach.bt" in names) == reach
    assert not any(name.startswith(f"{frames:06d}") for name in names)  # no octree without its line


# ---------------------------------------------------------------------------------------------
# A good bag


@pytest.mark.parametrize("storage", ["mcap", "sqlite3", "ros1"])
def test_run_writes_one_line_and_one_octree_per_frame(tmp_path, setup_file, storage):
    bag = write_run_bag(bag_path(tmp_path, storage), storage, frames=4)
    out = tmp_path / "out"
    result = closerange_run(setup_file, bag, out)
    assert result.returncode == 0, result.stderr
    assert warnings_of(result) == [], result.stderr
    assert "Traceback" not in result.stderr
    records = read_results(out)
    assert [r["stamp"] for r in records] == pytest.approx([stamp_of(k) for k in range(4)])
    for record in records:
        assert record["stale_sensors"] == []
        assert record["reachable_voxels"] > 0
    assert_octrees(out, 4)
    for number in range(4):  # OctoMap .bt files, and the measured part beside each
        for name in (f"{number:06d}.bt", f"{number:06d}.measured.bt"):
            with (out / "octrees" / name).open("rb") as f:
                assert f.readline().startswith(b"# Octomap OcTree binary file"), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == 4 and summary["complete"] and summary["error"] is None
    assert summary["warnings"] == 0 and summary["skipped_messages"] == 0
    assert set(summary["timings_ms"]) == set(TIMING_KEYS)
    for key in TIMING_KEYS:
        values = [r["timings_ms"][key] for r in records]
        stats = summary["timings_ms"][key]
        assert stats["median"] == pytest.approx(float(np.median(values)))
        assert stats["mean"] == pytest.approx(float(np.mean(values)))
        assert stats["max"] == pytest.approx(max(values))
        assert stats["median"] <= stats["p95"] <= stats["max"]
    inputs = summary["inputs"]
    assert inputs["setup"] == str(setup_file.resolve()) and inputs["bag"] == str(bag.resolve())
    assert inputs["storage"] == storage
    topics = inputs["topics"]
    assert {t: v["messages"] for t, v in topics.items()} == {
        JOINT_TOPIC: 4,
        CAMERA: 4,
        LASER: 4,
        LIDAR: 4,
        CAMERA_INFO: 4,
    }
    assert topics[CAMERA_INFO]["use"] == "camera_info cam"
    assert "4 frames" in result.stdout


def test_save_reach_writes_reach_octrees(tmp_path, setup_file):
    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=2)
    out = tmp_path / "out"
    result = closerange_run(setup_file, bag, out, "--save", "reach")
    assert result.returncode == 0, result.stderr
    assert len(read_results(out)) == 2
    assert_octrees(out, 2, reach=True)
    # a second run into the same folder replaces the first one's outputs
    result = closerange_run(setup_file, write_run_bag(bag_path(tmp_path, "mcap", "short"), frames=1), out)
    assert result.returncode == 0, result.stderr
    assert len(read_results(out)) == 1
    assert_octrees(out, 1, reach=False)


def test_camera_info_that_differs_from_the_setup_is_a_warning(tmp_path, setup_file):
    def special(bag, k, t):
        bag.write_camera_info(CAMERA_INFO, t + 1e-4, WIDTH, HEIGHT, 40.0, 40.0, 31.5, 23.5, "cam")
        return False

    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=2, camera_info=False, special=special)
    out = tmp_path / "out"
    result = closerange_run(setup_file, bag, out)
    assert result.returncode == 0, result.stderr
    assert any("cam" in w and "40" in w for w in warnings_of(result)), result.stderr


# ---------------------------------------------------------------------------------------------
# Inputs that make the run impossible


def test_bad_setup_is_one_line_error(tmp_path, setup_file):
    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=1)
    bad = tmp_path / "bad.yaml"
    bad.write_text(setup_file.read_text().replace("resolution: 0.1", "resolution: -0.1"))
    assert_one_line_error(closerange_run(bad, bag, tmp_path / "out"), str(bad), "close_range.resolution")
    assert_one_line_error(closerange_run(tmp_path / "none.yaml", bag, tmp_path / "out"), "none.yaml")
    bad.write_text("robot: [unclosed\n")
    assert_one_line_error(closerange_run(bad, bag, tmp_path / "out"), "bad.yaml")


def test_unreadable_bag_is_one_line_error(tmp_path, setup_file):
    assert_one_line_error(closerange_run(setup_file, tmp_path / "missing", tmp_path / "out"), "missing")
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag at all\n" * 10)
    assert_one_line_error(closerange_run(setup_file, junk, tmp_path / "out"), "junk.bag")
    folder = tmp_path / "empty_folder"
    folder.mkdir()
    assert_one_line_error(closerange_run(setup_file, folder, tmp_path / "out"), "empty_folder")


@pytest.mark.parametrize("missing", [LASER, LIDAR, JOINT_TOPIC])
def test_missing_topic_is_an_error_listing_the_bag_topics(tmp_path, setup_file, missing):
    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=2, skip_topics=(missing,))
    line = assert_one_line_error(closerange_run(setup_file, bag, tmp_path / "out"), missing)
    present = [t for t in (CAMERA, CAMERA_INFO, LASER, LIDAR, JOINT_TOPIC) if t != missing]
    for topic in present:
        assert topic in line.split("its topics:")[1]


def test_topic_of_the_wrong_type_is_an_error(tmp_path, setup_file):
    path = bag_path(tmp_path, "mcap")
    with BagWriter(path) as bag:
        bag.write_joint_state(JOINT_TOPIC, 1.0, JOINTS, POSE)
        bag.write_depth_image(CAMERA, 1.0, np.full((HEIGHT, WIDTH), 2.0, np.float32), "cam")
        bag.write_depth_image(LASER, 1.0, np.full((HEIGHT, WIDTH), 2.0, np.float32), "laser")
        bag.write_point_cloud(LIDAR, 1.0, lidar_points(), "lidar")
    assert_one_line_error(closerange_run(setup_file, path, tmp_path / "out"), LASER, "LaserScan", "Image")


def test_output_folder_that_cannot_be_written_is_an_error(tmp_path, setup_file):
    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=1)
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert_one_line_error(closerange_run(setup_file, bag, blocker), str(blocker))


# ---------------------------------------------------------------------------------------------
# Single bad messages: a warning, skipped, the run goes on


def wrong_size(bag, k, t):
    if k != 1:
        return False
    bag.write_depth_image(CAMERA, t, np.full((HEIGHT // 2, WIDTH // 2), 2.0, np.float32), "cam")
    return True


def unknown_encoding(bag, k, t):
    if k != 1:
        return False
    bag.write(
        CAMERA,
        bags.IMAGE,
        t,
        raw_image(bag, t, width=WIDTH, height=HEIGHT, encoding="rgb8", step=3 * WIDTH, data=bytes(3 * WIDTH * HEIGHT)),
    )
    return True


def cut_short(bag, k, t):
    if k != 1:
        return False
    data = np.full((HEIGHT, WIDTH), 2.0, np.float32).tobytes()[: 4 * WIDTH * (HEIGHT - 3)]
    bag.write(
        CAMERA,
        bags.IMAGE,
        t,
        raw_image(bag, t, width=WIDTH, height=HEIGHT, encoding="32FC1", step=4 * WIDTH, data=data),
    )
    return True


def beam_count(bag, k, t):
    if k == 2:  # besides the good scan of frame 2, a second one with too few beams
        bag.write(LASER, bags.LASER_SCAN, t, laser_message(bag, t, np.full(BEAMS - 10, 2.0)))
    return False


def cloud_without_z(bag, k, t):
    if k == 2:  # besides the good cloud of frame 2, one without a z field: it cannot be decoded
        bag.write(
            LIDAR,
            bags.POINT_CLOUD,
            t,
            raw_point_cloud(
                bag,
                t,
                width=2,
                height=1,
                fields=[("x", 0, 7), ("y", 4, 7)],
                point_step=8,
                row_step=16,
                data=np.ones(4, np.float32).tobytes(),
            ),
        )
    return False


def backwards(bag, k, t):
    if k == 2:  # recorded during frame 2, stamped between frames 0 and 1
        bag.write(LASER, bags.LASER_SCAN, t, laser_message(bag, stamp_of(0) + 0.05, np.full(BEAMS, 2.0)))
    return False


@pytest.mark.parametrize(
    ("special", "topic", "words"),
    [
        (wrong_size, CAMERA, ("32",)),
        (unknown_encoding, CAMERA, ("rgb8",)),
        (cut_short, CAMERA, ()),
        (beam_count, LASER, ()),
        (cloud_without_z, LIDAR, ("no field z",)),
        (backwards, LASER, ("earlier",)),
    ],
    ids=["wrong_size", "unknown_encoding", "cut_short", "beam_count", "cloud_without_z", "backwards"],
)
def test_bad_message_is_a_warning_and_skipped(tmp_path, setup_file, special, topic, words):
    frames = 4
    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=frames, special=special)
    index = bad_indices(bag, topic)
    assert len(index) == 1
    out = tmp_path / "out"
    result = closerange_run(setup_file, bag, out)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    warnings = warnings_of(result)
    assert len(warnings) == 1, result.stderr
    assert f"topic {topic} message {index[0]}" in warnings[0] and "skipped" in warnings[0]
    for word in words:
        assert word in warnings[0]
    records = read_results(out)
    assert len(records) == frames
    assert_octrees(out, frames)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == frames and summary["warnings"] == 1 and summary["skipped_messages"] == 1
    assert summary["skipped"][0]["topic"] == topic and summary["skipped"][0]["index"] == index[0]
    assert summary["inputs"]["topics"][topic]["skipped"] == 1


def bad_indices(bag: Path, topic: str) -> list[int]:
    """Indices of the messages on ``topic`` that cannot be decoded or are not what the setup says."""
    errors: list[bags.MessageError] = []
    with bags.open_bag(bag) as reader:
        messages = list(reader.messages(on_error=errors.append))
    return sorted(
        [e.index for e in errors if e.topic == topic] + [m.index for m in messages if m.topic == topic and _is_bad(m)]
    )


def _is_bad(m: bags.BagMessage) -> bool:
    if isinstance(m.data, bags.DepthImage):
        return (m.data.width, m.data.height, m.data.encoding) != (WIDTH, HEIGHT, "32FC1") or len(
            m.data.data
        ) < m.data.step * m.data.height
    if isinstance(m.data, bags.LaserScanMsg):
        return len(m.data.ranges) != BEAMS or abs(m.stamp_ns - m.log_time_ns) > 1000
    return False


def test_joint_state_without_every_joint_is_an_error(tmp_path, setup_file):
    path = bag_path(tmp_path, "mcap")
    with BagWriter(path) as bag:
        bag.write_joint_state(JOINT_TOPIC, 1.0, JOINTS[:3], POSE[:3])
        bag.write_depth_image(CAMERA, 1.0, np.full((HEIGHT, WIDTH), 2.0, np.float32), "cam")
        bag.write(LASER, bags.LASER_SCAN, 1.0, laser_message(bag, 1.0, np.full(BEAMS, 2.0)))
        bag.write_point_cloud(LIDAR, 1.0, lidar_points(), "lidar")
    assert_one_line_error(closerange_run(setup_file, path, tmp_path / "out"), str(path), JOINTS[3])


def test_frames_before_the_first_joint_state_are_skipped(tmp_path, setup_file):
    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=4, first_joint_frame=2)
    out = tmp_path / "out"
    result = closerange_run(setup_file, bag, out)
    assert result.returncode == 0, result.stderr
    warnings = warnings_of(result)
    assert len(warnings) == 2 and all("no joint state yet" in w and JOINT_TOPIC in w for w in warnings)
    records = read_results(out)
    assert [r["stamp"] for r in records] == pytest.approx([stamp_of(2), stamp_of(3)])
    assert_octrees(out, 2)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["skipped_frames"] == 2 and summary["frames"] == 2


def test_stale_sensor_is_reported(tmp_path, setup_file):
    """The camera stops after frame 0; once its newest image is older than its timeout (0.25 s)
    the frames report it stale (SPEC §1.9)."""

    def special(bag, k, t):
        return k > 0  # no depth image after frame 0

    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=5, special=special)
    out = tmp_path / "out"
    result = closerange_run(setup_file, bag, out)
    assert result.returncode == 0, result.stderr
    records = read_results(out)
    stale = [("cam" in r["stale_sensors"]) for r in records]
    assert stale == [stamp_of(k) - stamp_of(0) > 0.25 + 1e-9 for k in range(5)]
    assert all(r["stale_sensors"] in ([], ["cam"]) for r in records)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stale_frames"] == {"cam": sum(stale)}


# ---------------------------------------------------------------------------------------------
# A bag damaged part-way; an interrupted run


@pytest.mark.parametrize("storage", ["mcap", "ros1"])
def test_truncated_bag_writes_the_frames_before_the_damage(tmp_path, setup_file, storage):
    frames = 6
    whole = write_run_bag(bag_path(tmp_path, storage, "whole"), storage, frames=frames)
    size = storage_file(whole).stat().st_size
    damaged = cut_copy(whole, bag_path(tmp_path, storage, "cut"), size // 2)
    out = tmp_path / "out"
    result = closerange_run(setup_file, damaged, out)
    assert_one_line_error(result, str(damaged), "damaged")
    records = read_results(out)
    assert 0 < len(records) < frames
    assert_octrees(out, len(records))
    # every frame whose messages all lie before the damage was fused
    with bags.open_bag(damaged) as reader:
        got = []
        with pytest.raises(CloserangeError):
            for m in reader.messages():
                got.append(m)
    stamps = sorted({m.stamp_ns for m in got})
    assert len(records) == len(stamps)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == len(records) and not summary["complete"] and "damaged" in summary["error"]


def test_interrupted_run_leaves_whole_lines(tmp_path, setup_file):
    frames = 200  # far more than the run can fuse between its first line and the signal
    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=frames)
    out = tmp_path / "out"
    process = subprocess.Popen(
        [sys.executable, "-m", "closerange", "run", str(setup_file), str(bag), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
        # A shell's background job ignores SIGINT, and a child keeps that: give the run the default.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    results = out / "results.jsonl"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and process.poll() is None:
        if results.exists() and results.stat().st_size > 0:
            break
        time.sleep(0.01)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=300)
    assert "Traceback" not in stderr, stderr
    records = read_results(out)
    assert process.returncode == 130 and "closerange run: interrupted" in stderr, stderr
    assert 0 < len(records) < frames
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == len(records) and summary["error"] == "interrupted"
    assert not summary["complete"]
    assert_octrees(out, len(records))
    assert not (out / "octrees" / ".partial").exists()


def test_run_as_a_library_function(tmp_path, setup_file):
    from closerange.run import run

    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=3, special=wrong_size)
    seen: list[str] = []
    summary = run(setup_file, bag, tmp_path / "out", save=("reach",), progress=False, warn=seen.append)
    assert summary["frames"] == 3 and len(seen) == 1 and CAMERA in seen[0]
    assert summary == {
        **json.loads((tmp_path / "out" / "summary.json").read_text()),
        "wall_time_s": summary["wall_time_s"],
    }
    with pytest.raises(CloserangeError, match="save 'everything'"):
        run(setup_file, bag, tmp_path / "out2", save=("everything",))
    assert os.path.exists(tmp_path / "out" / "octrees" / "000002.reach.bt")
    assert load_setup(setup_file).sensor("cam").width == WIDTH


def test_progress_bar_only_on_a_terminal(tmp_path, setup_file):
    import fcntl
    import pty
    import struct
    import termios

    bag = write_run_bag(bag_path(tmp_path, "mcap"), frames=2)
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a 100-column terminal
    process = subprocess.Popen(
        [sys.executable, "-m", "closerange", "run", str(setup_file), str(bag), "--out", str(tmp_path / "out")],
        stdout=subprocess.PIPE,
        stderr=slave,
        stdin=subprocess.DEVNULL,
        text=True,
    )
    os.close(slave)
    chunks = []
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(master)
    assert process.wait(timeout=300) == 0
    process.stdout.close()
    terminal = b"".join(chunks).decode(errors="replace")
    assert "msg/s" in terminal and "Traceback" not in terminal, terminal
    # on a pipe: no bar
    result = closerange_run(setup_file, bag, tmp_path / "out2")
    assert result.returncode == 0 and "msg/s" not in result.stderr and "msg]" not in result.stderr, result.stderr

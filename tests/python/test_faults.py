"""Faults planted in small simulated bags, run through `closerange run` (the CLI and its library
function `closerange.run.run`, which drives `closerange.monitor.Monitor`), each with its safe
outcome asserted on the frames' contents — the masks of every fused frame, results.jsonl and the
octrees on disk — not only on the exit status.

The scene is test_run's: the built-in robot, a 64×48 depth camera seeing a flat wall at 2 m, a
laser scanner and a lidar seeing 2 m everywhere, joint states at every frame (period 0.1 s,
sensor timeouts 0.25 s). A "reference" run is the same bag without the fault; where the fault
should make a sensor count for nothing, the reference is the bag in which that sensor sent only
one frame at the start (stale for the rest)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from bagtools import bag_path, cut_copy, raw_point_cloud, storage_file
from closerange import _core, bags
from closerange.bags import BagWriter
from closerange.setup import default_setup_path, load_setup
from test_run import (
    BEAMS,
    CAMERA,
    CAMERA_INFO,
    HEIGHT,
    JOINT_TOPIC,
    JOINTS,
    LASER,
    LIDAR,
    POSE,
    SETUP,
    WIDTH,
    assert_one_line_error,
    closerange_run,
    laser_message,
    lidar_points,
    read_results,
)

TIMEOUT = 0.25  # s, every sensor's in test_run's setup
HOUR = 3600.0
START = 3 * HOUR  # s, the first frame's stamp (so that a stamp can go back by hours)


def stamp_of(k: int) -> float:
    return START + 0.1 * k


FX = (WIDTH / 2) / math.tan(math.radians(57.0) / 2)
FY = (HEIGHT / 2) / math.tan(math.radians(43.0) / 2)


# ---------------------------------------------------------------------------------------------
# Bags with a fault planted


def normal_joints(bag, k, t):
    bag.write_joint_state(JOINT_TOPIC, t, JOINTS, POSE + 0.02 * k)


def normal_info(bag, k, t):
    bag.write_camera_info(CAMERA_INFO, t, WIDTH, HEIGHT, FX, FY, (WIDTH - 1) / 2, (HEIGHT - 1) / 2, "cam")


def normal_camera(bag, k, t):
    bag.write_depth_image(CAMERA, t, np.full((HEIGHT, WIDTH), 2.0, np.float32), "cam")


def normal_laser(bag, k, t):
    bag.write(LASER, bags.LASER_SCAN, t, laser_message(bag, t, np.full(BEAMS, 2.0)))


def normal_lidar(bag, k, t):
    bag.write_point_cloud(LIDAR, t, lidar_points(), "lidar")


def only_first(write):
    """The message of frame 0 only (the sensor is stale from TIMEOUT on)."""

    def plan(bag, k, t):
        if k == 0:
            write(bag, k, t)

    return plan


def write_bag(
    path: Path,
    frames: int,
    *,
    joints=normal_joints,
    info=normal_info,
    camera=normal_camera,
    laser=normal_laser,
    lidar=normal_lidar,
    storage: str = "mcap",
) -> Path:
    """Per frame k at stamp START + 0.1·k, in this order: joint state, camera info, depth image, scan,
    cloud — each written by its plan ``(bag, k, stamp)``, which may write nothing, something else or more."""
    with BagWriter(path, storage) as bag:
        for k in range(frames):
            t = stamp_of(k)
            for plan in (joints, info, camera, laser, lidar):
                plan(bag, k, t)
    return path


class Frames:
    """Every fused frame of a run of `closerange.run.run`: its record and its masks."""

    def __init__(self, setup: Path, bag: Path, out: Path):
        self.records: list[dict] = []
        self.masks: list[dict[str, np.ndarray]] = []
        self.warnings: list[str] = []
        self.lattice = None

        def on_frame(number, result):
            self.lattice = result._pipeline.lattice
            self.records.append(result.record())
            self.masks.append(
                {
                    "obstacle": result.obstacle_mask(),
                    "free": result.free_mask(),
                    "reachable": result.reachable_mask(),
                    "measured": result.measured_mask(),
                }
            )

        from closerange.run import run

        self.summary = run(setup, bag, out, progress=False, warn=self.warnings.append, threads=1, on_frame=on_frame)
        self.out = out

    def stamps(self) -> list[float]:
        return [r["stamp"] for r in self.records]

    def stale(self, k: int) -> list[str]:
        return self.records[k]["stale_sensors"]

    def free(self, k: int) -> np.ndarray:
        return self.masks[k]["free"]


def run_frames(tmp_path: Path, setup: Path, name: str, frames: int, **plans) -> Frames:
    bag = write_bag(bag_path(tmp_path, "mcap", name), frames, **plans)
    return Frames(setup, bag, tmp_path / f"out_{name}")


def assert_same_frame(a: Frames, i: int, b: Frames, j: int) -> None:
    for key in ("obstacle", "free", "reachable", "measured"):
        np.testing.assert_array_equal(a.masks[i][key], b.masks[j][key], err_msg=key)


def assert_on_disk(frames: Frames) -> None:
    """results.jsonl and the octrees hold what the run's frames held."""
    records = read_results(frames.out)
    assert len(records) == len(frames.masks)
    for k, (record, masks) in enumerate(zip(records, frames.masks)):
        assert record["free_voxels"] == int(masks["free"].sum())
        assert record["obstacle_voxels"] == int(masks["obstacle"].sum())
        assert record["stale_sensors"] == frames.records[k]["stale_sensors"]
        occupied, free = _core.read_bt(frames.out / "octrees" / f"{k:06d}.bt", frames.lattice)
        np.testing.assert_array_equal(occupied, masks["obstacle"])
        np.testing.assert_array_equal(free, masks["free"])


def write_setup(path: Path, **replace: str) -> Path:
    """test_run's setup (every ``old=new`` of ``replace`` applied to its text) at ``path``."""
    urdf = default_setup_path().parent / "robots" / "omni_lwr.urdf"
    text = SETUP.format(
        urdf=urdf, width=WIDTH, height=HEIGHT, camera=CAMERA, laser=LASER, lidar=LIDAR, joints=JOINT_TOPIC
    )
    for old, new in replace.values():
        assert old in text, old
        text = text.replace(old, new)
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def setup_file(tmp_path_factory) -> Path:
    return write_setup(tmp_path_factory.mktemp("setup") / "setup.yaml")


@pytest.fixture(scope="module")
def reference(tmp_path_factory, setup_file):
    """The clean run of 14 frames, and the one whose camera sent only frame 0."""
    tmp_path = tmp_path_factory.mktemp("reference")
    clean = run_frames(tmp_path, setup_file, "clean", 14)
    no_camera = run_frames(tmp_path, setup_file, "no_camera", 14, camera=only_first(normal_camera))
    assert clean.warnings == [] and no_camera.warnings == []
    for k in range(14):
        assert clean.stale(k) == []
        assert no_camera.stale(k) == (["cam"] if stamp_of(k) - stamp_of(0) > TIMEOUT + 1e-9 else [])
    # the camera certifies free space the other sensors do not: its loss is visible
    for k in range(3, 14):
        assert (clean.free(k) & ~no_camera.free(k)).any()
        assert not (no_camera.free(k) & ~clean.free(k)).any()
    return clean, no_camera


# ---------------------------------------------------------------------------------------------
# A sensor stops and resumes


def test_sensor_that_stops_loses_its_free_space_and_counts_again_when_it_resumes(tmp_path, setup_file, reference):
    clean, no_camera = reference

    def camera(bag, k, t):  # frames 0..3, silent 4..9, again from 10
        if k <= 3 or k >= 10:
            normal_camera(bag, k, t)

    faulty = run_frames(tmp_path, setup_file, "gap", 14, camera=camera)
    assert faulty.warnings == []
    for k in range(14):
        age = stamp_of(k) - stamp_of(3) if 4 <= k <= 9 else 0.0
        stale = age > TIMEOUT + 1e-9
        assert faulty.stale(k) == (["cam"] if stale else [])
        if stale:  # its free space is gone: exactly what the other sensors certify, never more
            np.testing.assert_array_equal(faulty.free(k), no_camera.free(k))
            assert not (faulty.free(k) & ~clean.free(k)).any()
        elif k >= 10:  # it counts again, exactly as if it had never stopped
            assert_same_frame(faulty, k, clean, k)
    assert faulty.summary["stale_frames"] == {
        "cam": sum(1 for k in range(4, 10) if stamp_of(k) - stamp_of(3) > TIMEOUT + 1e-9)
    }
    assert_on_disk(faulty)


def test_laser_that_stops_loses_its_free_space(tmp_path, setup_file, reference):
    clean, _ = reference
    faulty = run_frames(
        tmp_path, setup_file, "laser_gap", 8, laser=lambda bag, k, t: k <= 1 and normal_laser(bag, k, t)
    )
    no_laser = run_frames(tmp_path, setup_file, "no_laser", 8, laser=only_first(normal_laser))
    for k in range(5, 8):
        assert faulty.stale(k) == ["laser"]
        np.testing.assert_array_equal(faulty.free(k), no_laser.free(k))
        assert not (faulty.free(k) & ~clean.free(k)).any()
    assert_on_disk(faulty)


# ---------------------------------------------------------------------------------------------
# NaN and inf floods, all-zero images: no return


def test_invalid_depth_images_certify_nothing(tmp_path, setup_file, reference):
    """All-NaN, all-inf, all-zero and all-negative depth images are no returns: under the camera's
    `invalid: unknown` they add no obstacle and no free space: the frame is the one in which the
    camera is stale (a stale sensor contributes no sets at all)."""
    clean, no_camera = reference
    fills = {4: np.nan, 5: np.inf, 6: 0.0, 7: -np.inf, 8: -1.0, 9: np.nan, 10: np.nan}

    def camera(bag, k, t):
        if k in fills:
            bag.write_depth_image(CAMERA, t, np.full((HEIGHT, WIDTH), fills[k], np.float32), "cam")
        elif k == 11:
            bag.write_depth_image(CAMERA, t, np.zeros((HEIGHT, WIDTH), np.uint16), "cam")  # 16UC1 zeros
        else:
            normal_camera(bag, k, t)

    faulty = run_frames(tmp_path, setup_file, "nan", 14, camera=camera)
    assert faulty.warnings == []
    for k in range(4, 12):
        assert faulty.stale(k) == []
        np.testing.assert_array_equal(faulty.free(k), no_camera.free(k))
        np.testing.assert_array_equal(faulty.masks[k]["obstacle"], no_camera.masks[k]["obstacle"])
    assert_same_frame(faulty, 12, clean, 12)
    assert_on_disk(faulty)


def test_nan_and_inf_scans_and_clouds_follow_the_invalid_policy(tmp_path, setup_file, reference):
    """A laser scan and a lidar cloud full of NaN / inf: no return, `invalid: free` — never an
    obstacle, and the frame fuses."""
    clean, _ = reference

    def laser(bag, k, t):
        value = {3: np.nan, 4: np.inf, 5: -np.inf}.get(k)
        if value is None:
            normal_laser(bag, k, t)
        else:
            bag.write(LASER, bags.LASER_SCAN, t, laser_message(bag, t, np.full(BEAMS, value)))

    def lidar(bag, k, t):
        if k in (3, 4):
            points = lidar_points()
            points[:] = np.nan if k == 3 else np.inf
            bag.write_point_cloud(LIDAR, t, points, "lidar")
        else:
            normal_lidar(bag, k, t)

    faulty = run_frames(tmp_path, setup_file, "nan_scan", 7, laser=laser, lidar=lidar)
    assert faulty.warnings == []
    for k in range(7):
        assert faulty.stale(k) == []
        assert faulty.records[k]["reachable_voxels"] > 0
    assert_same_frame(faulty, 6, clean, 6)


# ---------------------------------------------------------------------------------------------
# Images of another size or encoding, a CameraInfo that changes mid-run


def test_images_of_another_size_from_mid_run_are_skipped_and_the_camera_goes_stale(tmp_path, setup_file, reference):
    """From frame 4 on every image is half the size: each is a warning and skipped; the camera's
    last good frame counts until its timeout, then the camera is stale and certifies nothing."""
    clean, no_camera = reference

    def camera(bag, k, t):
        if k < 4:
            normal_camera(bag, k, t)
        else:
            bag.write_depth_image(CAMERA, t, np.full((HEIGHT // 2, WIDTH // 2), 2.0, np.float32), "cam")

    faulty = run_frames(tmp_path, setup_file, "size", 8, camera=camera)
    assert len(faulty.warnings) == 4 and all(CAMERA in w and "32x24" in w for w in faulty.warnings)
    assert faulty.summary["skipped_messages"] == 4
    for k in range(8):
        stale = stamp_of(k) - stamp_of(3) > TIMEOUT + 1e-9
        assert faulty.stale(k) == (["cam"] if stale else [])
        if stale:
            np.testing.assert_array_equal(faulty.free(k), no_camera.free(k))
        if k < 4:
            assert_same_frame(faulty, k, clean, k)


def test_encoding_that_changes_mid_run_to_16UC1_means_the_same(tmp_path, setup_file, reference):
    clean, _ = reference

    def camera(bag, k, t):
        if k < 3:
            normal_camera(bag, k, t)
        else:  # REP 118: millimetres
            bag.write_depth_image(CAMERA, t, np.full((HEIGHT, WIDTH), 2000, np.uint16), "cam")

    faulty = run_frames(tmp_path, setup_file, "encoding", 6, camera=camera)
    assert faulty.warnings == []
    for k in range(6):
        assert_same_frame(faulty, k, clean, k)


def test_camera_info_that_changes_mid_run_is_used_from_then_on(tmp_path, setup_file, reference):
    """From frame 3 the CameraInfo gives other intrinsics: one warning naming the camera and the
    values; the frames before are the clean run's, the frames after those of a setup that has
    those intrinsics."""
    clean, _ = reference
    intrinsics = (40.0, 41.0, 30.0, 22.0)

    def info(bag, k, t):
        if k < 3:
            normal_info(bag, k, t)
        else:
            bag.write_camera_info(CAMERA_INFO, t, WIDTH, HEIGHT, *intrinsics, "cam")

    faulty = run_frames(tmp_path, setup_file, "info", 6, info=info)
    assert len(faulty.warnings) == 1 and "cam" in faulty.warnings[0] and "40.000" in faulty.warnings[0]
    other = write_setup(
        tmp_path / "intrinsics.yaml",
        fov=(
            "fov: {horizontal: 57.0, vertical: 43.0}",
            "intrinsics: {{fx: {!r}, fy: {!r}, cx: {!r}, cy: {!r}}}".format(*intrinsics),
        ),
    )
    calibrated = run_frames(tmp_path, other, "calibrated", 6, info=lambda bag, k, t: None)
    for k in range(3):
        assert_same_frame(faulty, k, clean, k)
    for k in range(3, 6):
        assert_same_frame(faulty, k, calibrated, k)
    assert (faulty.free(5) != clean.free(5)).any()  # the change is visible


# ---------------------------------------------------------------------------------------------
# Lidar clouds with missing or permuted fields


def cloud_bytes(points: np.ndarray, layout: list[tuple[str, int, int]], point_step: int) -> bytes:
    """``points`` (N, 3) packed as fields (name, offset, datatype 7 float32 / 8 float64) of point_step bytes."""
    data = np.zeros((len(points), point_step), np.uint8)
    for name, offset, datatype in layout:
        dtype = "<f4" if datatype == 7 else "<f8"
        column = points[:, "xyz".index(name)] if name in "xyz" else np.full(len(points), 7.0)
        size = np.dtype(dtype).itemsize
        data[:, offset : offset + size] = np.ascontiguousarray(column.astype(dtype)).view(np.uint8).reshape(-1, size)
    return data.tobytes()


def test_cloud_fields_in_another_order_or_type_mean_the_same(tmp_path, setup_file, reference):
    """Fields permuted (z, intensity, x, y), float64, with padding, organised as 3 rows: the same
    points, the same frames."""
    clean, _ = reference
    points = lidar_points()
    layouts = {
        1: ([("z", 0, 7), ("intensity", 4, 7), ("x", 8, 7), ("y", 12, 7)], 16, 1),
        2: ([("y", 0, 8), ("x", 8, 8), ("z", 16, 8)], 32, 1),
        3: ([("x", 4, 7), ("y", 12, 7), ("z", 20, 7)], 24, 3),
    }

    def lidar(bag, k, t):
        if k not in layouts:
            return normal_lidar(bag, k, t)
        layout, step, rows = layouts[k]
        width = len(points) // rows
        bag.write(
            LIDAR,
            bags.POINT_CLOUD,
            t,
            raw_point_cloud(
                bag,
                t,
                width=width,
                height=rows,
                fields=layout,
                point_step=step,
                row_step=step * width,
                data=cloud_bytes(points, layout, step),
            ),
        )

    faulty = run_frames(tmp_path, setup_file, "fields", 5, lidar=lidar)
    assert faulty.warnings == []
    for k in range(5):
        assert_same_frame(faulty, k, clean, k)


@pytest.mark.parametrize(
    "fields",
    [
        [("x", 0, 7), ("y", 4, 7)],
        [("y", 0, 7), ("z", 4, 7)],
        [("x", 0, 7), ("y", 4, 7), ("z", 8, 2)],
        [("x", 0, 7), ("y", 4, 7), ("z", 12, 7)],
    ],
    ids=["no_z", "no_x", "z_uint8", "z_outside_the_point"],
)
def test_cloud_with_missing_or_unusable_fields_is_skipped(tmp_path, setup_file, reference, fields):
    """From frame 2 on every cloud lacks a field or has one it cannot read: a warning each, the
    lidar goes stale after its timeout — never points made up from other bytes."""
    clean, _ = reference

    def lidar(bag, k, t):
        if k < 2:
            return normal_lidar(bag, k, t)
        bag.write(
            LIDAR,
            bags.POINT_CLOUD,
            t,
            raw_point_cloud(
                bag,
                t,
                width=len(lidar_points()),
                height=1,
                fields=fields,
                point_step=12,
                row_step=12 * len(lidar_points()),
                data=bytes(12 * len(lidar_points())),
            ),
        )

    faulty = run_frames(tmp_path, setup_file, "bad_fields", 6, lidar=lidar)
    assert len(faulty.warnings) == 4 and all(LIDAR in w and "skipped" in w for w in faulty.warnings)
    for k in range(6):
        stale = stamp_of(k) - stamp_of(1) > TIMEOUT + 1e-9
        assert faulty.stale(k) == (["lidar"] if stale else [])
        if k < 2:
            assert_same_frame(faulty, k, clean, k)
        if stale:
            assert not (faulty.free(k) & ~clean.free(k)).any()


# ---------------------------------------------------------------------------------------------
# Stamps: backwards or forwards by hours, shared, out of order


def logged_at(bag, log_time: float, write) -> None:
    """Runs ``write(bag)`` with every message's log time (the bag's order) set to ``log_time``,
    whatever its header stamp."""
    original = bag.write
    bag.write = lambda topic, msgtype, stamp, msg: original(topic, msgtype, log_time, msg)
    try:
        write(bag)
    finally:
        del bag.write


def test_messages_stamped_hours_back_are_skipped(tmp_path, setup_file, reference):
    clean, _ = reference

    def laser(bag, k, t):
        normal_laser(bag, k, t)
        if k == 2:  # a scan recorded now but stamped an hour ago
            logged_at(
                bag, t, lambda b: b.write(LASER, bags.LASER_SCAN, t, laser_message(b, t - HOUR, np.full(BEAMS, 0.3)))
            )

    def joints(bag, k, t):
        normal_joints(bag, k, t)
        if k == 3:  # a joint state an hour old, far from the pose
            logged_at(bag, t, lambda b: b.write_joint_state(JOINT_TOPIC, t - HOUR, JOINTS, POSE + 1.0))

    faulty = run_frames(tmp_path, setup_file, "back", 6, laser=laser, joints=joints)
    assert len(faulty.warnings) == 2 and all("earlier" in w for w in faulty.warnings), faulty.warnings
    assert faulty.summary["skipped_messages"] == 2
    assert faulty.stamps() == pytest.approx([stamp_of(k) for k in range(6)])
    for k in range(6):
        assert_same_frame(faulty, k, clean, k)


def test_a_stamp_hours_ahead_fuses_one_frame_in_the_future_then_skips_what_is_earlier(tmp_path, setup_file, reference):
    """A scan stamped an hour ahead (in frame 3): SPEC §3.2 fuses a frame at that stamp — in it
    every other sensor is stale (no free space from them: only the scan's own) — and skips every
    later message as earlier than a fused frame, each with a warning. No frame goes back."""
    clean, _ = reference

    def laser(bag, k, t):
        if k == 3:
            logged_at(
                bag, t, lambda b: b.write(LASER, bags.LASER_SCAN, t, laser_message(b, t + HOUR, np.full(BEAMS, 2.0)))
            )
        else:
            normal_laser(bag, k, t)

    faulty = run_frames(tmp_path, setup_file, "ahead", 6, laser=laser)
    stamps = faulty.stamps()
    assert stamps[:3] == pytest.approx([stamp_of(k) for k in range(3)])
    # frame 3's joint state, info, image (stamp t3) make a frame; the scan an hour ahead the next
    assert stamps[3:] == pytest.approx([stamp_of(3), stamp_of(3) + HOUR])
    future = len(stamps) - 1
    assert faulty.stale(future) == ["cam", "lidar"]
    assert not (faulty.free(future) & ~clean.free(3)).any()
    later = 1 + 5 * 2  # frame 3's cloud, then frames 4 and 5
    assert faulty.summary["skipped_messages"] == later
    assert len(faulty.warnings) == later and all("earlier" in w for w in faulty.warnings)
    for k in range(3):
        assert_same_frame(faulty, k, clean, k)


def test_two_images_sharing_a_stamp_are_one_frame_and_the_later_counts(tmp_path, setup_file):
    def near(bag, k, t):
        normal_camera(bag, k, t)
        if k == 2:  # a second image with the same stamp: a wall at 1.2 m
            bag.write_depth_image(CAMERA, t, np.full((HEIGHT, WIDTH), 1.2, np.float32), "cam")

    def near_only(bag, k, t):
        bag.write_depth_image(CAMERA, t, np.full((HEIGHT, WIDTH), 1.2 if k == 2 else 2.0, np.float32), "cam")

    twice = run_frames(tmp_path, setup_file, "twice", 4, camera=near)
    once = run_frames(tmp_path, setup_file, "once", 4, camera=near_only)
    assert twice.warnings == [] and twice.stamps() == pytest.approx([stamp_of(k) for k in range(4)])
    for k in range(4):
        assert_same_frame(twice, k, once, k)


def test_messages_out_of_order_in_the_bag_are_skipped_not_fused_backwards(tmp_path, setup_file, reference):
    """Frame 2's messages recorded after frame 3's: each is earlier than the frame already fused
    at stamp 3 — a warning, skipped; the frames' stamps only increase; frame 3 on is the clean run's."""
    clean, _ = reference
    t2 = stamp_of(2)
    plans = [normal_joints, normal_info, normal_camera, normal_laser, normal_lidar]
    path = bag_path(tmp_path, "mcap", "order")
    with BagWriter(path) as bag:
        for k in (0, 1, 3, 2, 4, 5):
            t = stamp_of(k)
            if k == 2:
                logged_at(bag, stamp_of(3) + 0.05, lambda b: [plan(b, 2, t2) for plan in plans])
            else:
                for plan in plans:
                    plan(bag, k, t)
    faulty = Frames(setup_file, path, tmp_path / "out_order")
    assert faulty.stamps() == pytest.approx([stamp_of(k) for k in (0, 1, 3, 4, 5)])
    assert len(faulty.warnings) == 5 and all("earlier" in w for w in faulty.warnings)
    assert faulty.summary["skipped_messages"] == 5
    for i, k in enumerate((0, 1, 3, 4, 5)):
        np.testing.assert_array_equal(faulty.free(i), clean.free(k))
        np.testing.assert_array_equal(faulty.masks[i]["obstacle"], clean.masks[k]["obstacle"])


# ---------------------------------------------------------------------------------------------
# Joint states: NaN, missing joints, outside the limits


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_joint_state_with_a_non_finite_position_is_skipped(tmp_path, setup_file, value):
    """A joint state whose lwr_joint_3 is NaN / ±inf (frame 2) is a warning naming the joint, and
    skipped: the frames are those of the bag without that message (the joint state before it holds)."""

    def bad(bag, k, t):
        q = POSE + 0.02 * k
        if k == 2:
            q = q.copy()
            q[2] = value
        bag.write_joint_state(JOINT_TOPIC, t, JOINTS, q)

    faulty = run_frames(tmp_path, setup_file, "joint_nan", 4, joints=bad)
    absent = run_frames(
        tmp_path, setup_file, "joint_absent", 4, joints=lambda bag, k, t: k != 2 and normal_joints(bag, k, t)
    )
    assert len(faulty.warnings) == 1 and JOINT_TOPIC in faulty.warnings[0] and "lwr_joint_3" in faulty.warnings[0]
    assert faulty.summary["skipped_messages"] == 1
    for k in range(4):
        assert_same_frame(faulty, k, absent, k)
        assert faulty.records[k]["speed_factor"] == absent.records[k]["speed_factor"]


def test_joint_state_without_some_joints_keeps_their_last_values(tmp_path, setup_file, reference):
    """ROS drivers often publish the joints in several messages: a message with joints 1-3 only
    (frame 2) moves those and keeps the others' last positions."""
    clean, _ = reference

    def partial(bag, k, t):
        if k == 2:
            bag.write_joint_state(JOINT_TOPIC, t, JOINTS[:3], (POSE + 0.02 * k)[:3])
        else:
            normal_joints(bag, k, t)

    faulty = run_frames(tmp_path, setup_file, "partial", 4, joints=partial)
    assert faulty.warnings == []
    q = POSE + 0.02 * 1
    q[:3] = (POSE + 0.02 * 2)[:3]

    def mixed(bag, k, t):
        bag.write_joint_state(JOINT_TOPIC, t, JOINTS, q if k == 2 else POSE + 0.02 * k)

    expected = run_frames(tmp_path, setup_file, "mixed", 4, joints=mixed)
    for k in range(4):
        assert_same_frame(faulty, k, expected, k)
    assert_same_frame(faulty, 3, clean, 3)


def test_joint_state_outside_the_limits_is_used_as_measured(tmp_path, setup_file):
    """lwr_joint_2 0.3 rad beyond its upper limit (the robot is where it is): the frame fuses, C(t)
    holds the robot's geometry at that pose, and the robot's own points are not obstacles."""
    from closerange.monitor import Monitor

    setup = load_setup(setup_file)
    monitor = Monitor(setup)
    import xml.etree.ElementTree as ET

    urdf = ET.parse(setup.robot.urdf).getroot()
    joint = next(j for j in urdf.iter("joint") if j.get("name") == "lwr_joint_2")
    limit = float(joint.find("limit").get("upper"))
    q = POSE.copy()
    q[1] = limit + 0.3

    def beyond(bag, k, t):
        bag.write_joint_state(JOINT_TOPIC, t, JOINTS, q)

    frames = run_frames(tmp_path, setup_file, "beyond", 3, joints=beyond)
    lattice = frames.lattice
    for k in range(3):
        reach = frames.masks[k]["reachable"]
        assert frames.records[k]["reachable_voxels"] > 0
        # every vertex of the robot's collision meshes inside the box lies in a cell of C(t)
        monitor.add_joint_state(stamp_of(k), JOINTS, q)
        result = monitor.update(stamp_of(k))
        for vertices, _ in result.robot_meshes():
            cells = np.floor(np.asarray(vertices) / lattice.resolution).astype(int) - np.asarray(lattice.min_cell)
            inside = np.all((cells >= 0) & (cells < np.asarray(lattice.dims)), axis=1)
            cells = cells[inside]
            assert reach[cells[:, 2], cells[:, 1], cells[:, 0]].all()


# ---------------------------------------------------------------------------------------------
# The bag ends part-way through a message (through the CLI)


def assert_frame_on_disk(out: Path, k: int, record: dict, expected: Frames, j: int) -> None:
    for key in (
        "stamp",
        "obstacle_voxels",
        "free_voxels",
        "reachable_voxels",
        "measured_voxels",
        "stale_sensors",
        "min_distance",
        "min_distance_bound",
    ):
        assert record[key] == expected.records[j][key], (k, key)
    occupied, free = _core.read_bt(out / "octrees" / f"{k:06d}.bt", expected.lattice)
    np.testing.assert_array_equal(occupied, expected.masks[j]["obstacle"])
    np.testing.assert_array_equal(free, expected.masks[j]["free"])


@pytest.mark.parametrize("storage", ["mcap", "sqlite3", "ros1"])
def test_bag_that_ends_inside_a_message_keeps_the_frames_before_it(tmp_path, setup_file, storage):
    """The storage file cut in the middle of frame 4's depth image (found by its bytes) and at two
    other places, through `closerange run`: whole lines only; every frame but the last equal
    (counts, octrees) to the same frame of the whole bag; the last one, at the stamp the damage
    cut, fused from the messages read before the damage (SPEC §3.2: "the frames before the damage
    are written") — for the cut inside the image exactly the frame of a bag whose frame 4 ends
    before its image; then one error line and exit ≠ 0 (or exit 0 when the storage's reader
    reads on to a clean end). A cut sqlite3 file that SQLite cannot open is refused whole: one
    error line, no output."""
    marker = np.full((HEIGHT, WIDTH), 2.5, np.float32)

    def camera(bag, k, t):
        bag.write_depth_image(CAMERA, t, marker if k == 4 else np.full((HEIGHT, WIDTH), 2.0, np.float32), "cam")

    whole = write_bag(bag_path(tmp_path, storage, "whole"), 7, camera=camera, storage=storage)
    reference = Frames(setup_file, whole, tmp_path / "out_whole")
    assert len(reference.records) == 7

    def until_4(plan):
        return lambda bag, k, t: k < 4 and plan(bag, k, t)

    ends = write_bag(
        bag_path(tmp_path, storage, "ends"),
        5,
        camera=until_4(camera),
        laser=until_4(normal_laser),
        lidar=until_4(normal_lidar),
        storage=storage,
    )
    ends_in_4 = Frames(setup_file, ends, tmp_path / "out_ends")
    data = storage_file(whole).read_bytes()
    inside = data.find(marker.tobytes()[:1024])
    assert inside > 0
    for n, size in enumerate([inside + 512, len(data) // 3, len(data) - 7]):
        cut = cut_copy(whole, bag_path(tmp_path, storage, f"cut{n}"), size)
        out = tmp_path / f"out_cut{n}"
        result = closerange_run(setup_file, cut, out, "--threads", "1")
        assert "Traceback" not in result.stderr, result.stderr
        if result.returncode != 0:
            assert_one_line_error(result, str(cut))
        if storage == "sqlite3" and not (out / "results.jsonl").exists():
            assert result.returncode != 0 and "cut short" in result.stderr  # refused whole at open
            continue
        records = read_results(out)
        summary = json.loads((out / "summary.json").read_text())
        assert summary["frames"] == len(records) and summary["complete"] == (result.returncode == 0)
        if n == 0:  # nothing of frame 4's image on is used
            assert 4 <= len(records) <= 5, (storage, len(records))
            for k, record in enumerate(records):
                assert_frame_on_disk(out, k, record, ends_in_4, k)
            continue
        assert 0 < len(records) <= 7
        for k, record in enumerate(records[:-1]):
            assert_frame_on_disk(out, k, record, reference, k)
        assert records[-1]["stamp"] == reference.records[len(records) - 1]["stamp"]
        if result.returncode == 0:
            assert_frame_on_disk(out, len(records) - 1, records[-1], reference, len(records) - 1)


# ---------------------------------------------------------------------------------------------
# Joint states that stop (SPEC §3.1 robot.joint_state_timeout, default 0.1 s)

JOINT_TIMEOUT = 0.1


@pytest.mark.parametrize("stop", ["all", "some"])
def far_camera(bag, k, t):
    bag.write_depth_image(CAMERA, t, np.full((HEIGHT, WIDTH), 6.0, np.float32), "cam")


def far_laser(bag, k, t):
    bag.write(LASER, bags.LASER_SCAN, t, laser_message(bag, t, np.full(BEAMS, 7.5)))


def far_lidar(bag, k, t):
    bag.write_point_cloud(LIDAR, t, lidar_points(9.0), "lidar")


@pytest.mark.parametrize("stop", ["all", "some"])
def test_joint_states_that_stop_set_the_speed_factor_to_0(tmp_path, setup_file, stop):
    """Joint states stop after frame 2 while the sensors go on (``some``: only joints 1-3 go on,
    4-7 stop — a joint left out ages as if its messages stopped): from the frame where the oldest
    joint's newest value is older than the timeout, joint_state_age says so and the speed factor
    is 0; when they resume (frame 7) the robot may move again. Everything is far (camera 6 m, scans 7.5 m, lidar 9 m): without
    the fault the speed factor is 1 throughout."""
    far = dict(camera=far_camera, laser=far_laser, lidar=far_lidar)
    clean = run_frames(tmp_path, setup_file, "far", 10, **far)

    def joints(bag, k, t):
        if k <= 2 or k >= 7:
            normal_joints(bag, k, t)
        elif stop == "some":
            bag.write_joint_state(JOINT_TOPIC, t, JOINTS[:3], (POSE + 0.02 * 2)[:3])

    faulty = run_frames(tmp_path, setup_file, f"joints_stop_{stop}", 10, joints=joints, **far)
    assert faulty.warnings == []
    for k in range(10):
        age = stamp_of(k) - stamp_of(2) if 3 <= k <= 6 else 0.0
        record = faulty.records[k]
        assert record["joint_state_age"] == pytest.approx(age, abs=1e-6)
        if age > JOINT_TIMEOUT + 1e-9:
            assert record["speed_factor"] == 0.0, k
        if k <= 2:
            assert record["speed_factor"] == clean.records[k]["speed_factor"]
            assert_same_frame(faulty, k, clean, k)
        if k >= 7:  # resumed: moving again (C(t) may be another kept sweep than the clean run's: both
            assert record["speed_factor"] > 0  # contain the exact one, neither need contain the other)
    assert all(clean.records[k]["speed_factor"] > 0 for k in range(10))  # the stop is the fault's doing

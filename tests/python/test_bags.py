"""ROS bag input and output (closerange.bags): round trips in MCAP, sqlite3 and ROS 1, order,
frame grouping, and every way a bag can be bad."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bagtools import STORAGES, bag_path, cut_copy, raw_point_cloud, rotation, storage_file, write_sensor_bag
from closerange.bags import (
    BagMessage,
    BagWriter,
    CameraInfoMsg,
    DepthImage,
    JointStateMsg,
    LaserScanMsg,
    MessageError,
    PointCloudMsg,
    StringMsg,
    TransformsMsg,
    check_topics,
    group_frames,
    open_bag,
)
from closerange.errors import CloserangeError


def read_all(path: Path, topics=None) -> list[BagMessage]:
    with open_bag(path) as bag:
        return list(bag.messages(topics))


# --------------------------------------------------------------------------------------------
# Round trips


@pytest.mark.parametrize("storage", STORAGES)
def test_round_trip_every_type(tmp_path, storage):
    rng = np.random.default_rng(1)
    path = bag_path(tmp_path, storage)
    depth_m = rng.uniform(0.5, 4.0, (3, 5)).astype(np.float32)
    depth_m[0, 0] = np.nan
    depth_mm = rng.integers(0, 10000, (3, 5)).astype(np.uint16)
    labels = rng.integers(0, 3, (3, 5)).astype(np.uint8)
    ranges = np.array([0.5, np.nan, np.inf, 7.5, 0.01], np.float32)
    cloud = rng.normal(size=(4, 3))
    cloud[2] = np.nan
    organised = rng.normal(size=(2, 3, 3))
    T = np.eye(4)
    T[:3, :3] = rotation(rng)
    T[:3, 3] = [0.1, -0.2, 1.3]
    with BagWriter(path, storage) as bag:
        bag.write_tf_static([("base_link", "cam", T), ("base_link", "laser", np.eye(4))], stamp=0.25)
        bag.write_depth_image("/d32", 1.0, depth_m, "cam")
        bag.write_depth_image("/d16", 1.0, depth_mm, "cam", encoding="16UC1")
        bag.write_depth_image("/d32be", 1.0, depth_m.astype(">f4"), "cam")
        bag.write_depth_image("/d16be", 1.0, depth_mm.astype(">u2"), "cam")
        bag.write_labels("/labels", 1.0, labels, "cam")
        bag.write_camera_info("/info", 1.0, 5, 3, 4.0, 4.5, 2.0, 1.0, "cam")
        bag.write_laser_scan("/scan", 1.5, -0.5, 0.25, ranges, 0.05, 8.0, "laser")
        bag.write_point_cloud("/c32", 2.0, cloud, "lidar", dtype=np.float32)
        bag.write_point_cloud("/c64", 2.0, cloud, "lidar", dtype=np.float64)
        bag.write_point_cloud("/corg", 2.0, organised, "lidar", dtype=np.float64, point_step=32)
        bag.write_point_cloud("/cbe", 2.0, cloud, "lidar", dtype=">f8")
        bag.write_joint_state("/js", 2.5, ["a", "b"], [0.1, -0.2], [1.0, 2.0])
        bag.write_joint_state("/js0", 2.5, ["a"], [0.3])
        bag.write_json("/truth", 3.0, {"boxes": [[0, 1, 2]]})
    msgs = {m.topic: m for m in read_all(path)}
    assert len(msgs) == 15

    tf = msgs["/tf_static"]
    assert isinstance(tf.data, TransformsMsg) and tf.stamp == pytest.approx(0.25)
    (p0, c0, T0), (p1, c1, T1) = tf.data.transforms
    assert (p0, c0, p1, c1) == ("base_link", "cam", "base_link", "laser")
    np.testing.assert_allclose(T0, T, atol=1e-12)
    np.testing.assert_allclose(T1, np.eye(4), atol=1e-12)

    for topic, want, encoding, big in (
        ("/d32", depth_m, "32FC1", False),
        ("/d16", depth_mm, "16UC1", False),
        ("/d32be", depth_m, "32FC1", True),
        ("/d16be", depth_mm, "16UC1", True),
        ("/labels", labels, "mono8", False),
    ):
        image = msgs[topic].data
        assert isinstance(image, DepthImage)
        assert (image.width, image.height, image.encoding, image.is_bigendian) == (5, 3, encoding, big)
        assert image.step == 5 * want.dtype.itemsize and len(image.data) == image.step * 3
        assert image.frame_id == "cam" and msgs[topic].stamp == 1.0
        got = image.array()
        assert got.dtype == want.dtype.newbyteorder("=")
        np.testing.assert_array_equal(got, want)
    raw_be = np.frombuffer(msgs["/d16be"].data.data, ">u2").reshape(3, 5)
    np.testing.assert_array_equal(raw_be, depth_mm)  # the bytes really are big-endian

    info = msgs["/info"].data
    assert isinstance(info, CameraInfoMsg) and (info.width, info.height, info.frame_id) == (5, 3, "cam")
    np.testing.assert_array_equal(info.K, [[4.0, 0, 2.0], [0, 4.5, 1.0], [0, 0, 1]])

    scan = msgs["/scan"].data
    assert isinstance(scan, LaserScanMsg) and scan.ranges.dtype == np.float32
    np.testing.assert_array_equal(scan.ranges, ranges)
    assert (scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max) == pytest.approx(
        (-0.5, 0.25, 0.05, 8.0)
    )
    assert scan.angle_max == pytest.approx(-0.5 + 4 * 0.25) and scan.frame_id == "laser"

    for topic, want in (("/c32", cloud.astype(np.float32).astype(np.float64)), ("/c64", cloud), ("/cbe", cloud)):
        pc = msgs[topic].data
        assert isinstance(pc, PointCloudMsg) and pc.points.dtype == np.float64 and pc.points.shape == (4, 3)
        np.testing.assert_array_equal(pc.points, want)  # NaN kept, in place
        assert (pc.width, pc.height, pc.frame_id) == (4, 1, "lidar")
    org = msgs["/corg"].data
    assert (org.width, org.height) == (3, 2)
    np.testing.assert_array_equal(org.points, organised.reshape(-1, 3))

    js = msgs["/js"].data
    assert isinstance(js, JointStateMsg) and js.names == ["a", "b"]
    np.testing.assert_array_equal(js.positions, [0.1, -0.2])
    np.testing.assert_array_equal(js.velocities, [1.0, 2.0])
    assert msgs["/js0"].data.velocities.shape == (0,)

    truth = msgs["/truth"]
    assert isinstance(truth.data, StringMsg) and json.loads(truth.data.text) == {"boxes": [[0, 1, 2]]}
    assert truth.stamp == 3.0  # no header: the log time

    with open_bag(path) as bag:
        assert bag.topics["/d32"] == "sensor_msgs/msg/Image" and bag.damage is None
        parent, child, T_read = {c: (p, c, t) for p, c, t in bag.tf_static()}["cam"]
        np.testing.assert_allclose(T_read, T, atol=1e-12)


@pytest.mark.parametrize("storage", STORAGES)
def test_sensor_bag_and_reading_order(tmp_path, storage):
    path = bag_path(tmp_path, storage)
    written = write_sensor_bag(path, storage, frames=4)
    with open_bag(path) as bag:
        assert bag.topics == written["topics"]
        msgs = list(bag.messages())
    assert [m.index for m in msgs] == list(range(1 + 5 * 4))
    # the bag's order: log time, ties in the order written
    assert [m.topic for m in msgs[:6]] == [
        "/tf_static",
        "/cam/depth",
        "/cam/info",
        "/scan",
        "/lidar/points",
        "/joint_states",
    ]
    stamps = [m.stamp for m in msgs[1:]]
    assert stamps == sorted(stamps)
    for k, m in enumerate(m for m in msgs if m.topic == "/joint_states"):
        np.testing.assert_array_equal(m.data.positions, written["positions"][k])
        assert m.stamp_ns == round(written["stamps"][k] * 1e9)
    # a topic filter keeps each message's index in the whole bag
    scans = read_all(path, ["/scan"])
    assert [m.index for m in scans] == [3, 8, 13, 18]


@pytest.mark.parametrize("storage", STORAGES)
def test_order_is_log_time_not_write_order(tmp_path, storage):
    path = bag_path(tmp_path, storage)
    with BagWriter(path, storage) as bag:
        for t in (3.0, 1.0, 2.0, 1.0):
            bag.write_joint_state("/js", t, ["a"], [t])
    msgs = read_all(path)
    assert [m.stamp for m in msgs] == [1.0, 1.0, 2.0, 3.0]


# --------------------------------------------------------------------------------------------
# Frames


def fake(index: int, stamp_ns: int, topic: str = "/t") -> BagMessage:
    return BagMessage(index, topic, "x", stamp_ns * 1e-9, stamp_ns, stamp_ns, None)


def test_group_frames_rule():
    s = 1_000_000_000
    msgs = [
        fake(0, s, "/a"),
        fake(1, s + 1, "/b"),
        fake(2, 2 * s, "/a"),
        fake(3, s, "/late"),
        fake(4, 2 * s, "/b"),
        fake(5, 3 * s, "/a"),
        fake(6, 2 * s + 5, "/late2"),
    ]
    warnings: list[str] = []
    frames = list(group_frames(msgs, warnings.append))
    assert [[m.index for m in f.messages] for f in frames] == [[0, 1], [2, 4], [5]]
    assert [f.index for f in frames] == [0, 1, 2]
    assert [f.stamp_ns for f in frames] == [s, 2 * s, 3 * s]
    assert len(warnings) == 2
    assert "/late message 3" in warnings[0] and "1.000000000" in warnings[0] and "2.000000000" in warnings[0]
    assert "/late2 message 6" in warnings[1]
    assert list(group_frames([], warnings.append)) == []


def test_group_frames_yields_frames_before_an_error():
    def broken():
        yield fake(0, 10)
        yield fake(1, 20)
        raise CloserangeError("bag x is damaged at message 2")

    got = []
    with pytest.raises(CloserangeError, match="message 2"):
        for frame in group_frames(broken(), lambda w: None):
            got.append(frame.stamp_ns)
    assert got == [10, 20]


def test_group_frames_on_a_bag_with_stamps_going_back(tmp_path):
    """Header stamps may disagree with log times: a message stamped before the open frame is skipped."""
    path = bag_path(tmp_path, "mcap")
    with BagWriter(path) as bag:
        for log_time, stamp in ((1.0, 1.0), (1.1, 1.0), (1.2, 2.0), (1.3, 1.5), (1.4, 2.0), (1.5, 3.0)):
            msg = bag.types["sensor_msgs/msg/JointState"](
                header=bag.header(stamp, ""),
                name=["a"],
                position=np.array([stamp]),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            bag.write("/js", "sensor_msgs/msg/JointState", log_time, msg)
    warnings: list[str] = []
    with open_bag(path) as reader:
        frames = list(group_frames(reader.messages(), warnings.append))
    assert [(f.stamp, [m.index for m in f.messages]) for f in frames] == [(1.0, [0, 1]), (2.0, [2, 4]), (3.0, [5])]
    assert len(warnings) == 1 and "/js message 3" in warnings[0]


# --------------------------------------------------------------------------------------------
# Bad bags


def test_missing_topic_lists_the_bags_topics(tmp_path):
    path = bag_path(tmp_path, "mcap")
    write_sensor_bag(path, frames=1)
    with open_bag(path) as bag:
        check_topics(bag, {"joint_states": "/joint_states", "cam": "/cam/depth"})
        with pytest.raises(CloserangeError) as err:
            check_topics(bag, {"joint_states": "/joint_states", "front": "/laser_front/scan"})
    text = str(err.value)
    assert "/laser_front/scan (front)" in text and str(path) in text
    assert "/scan [sensor_msgs/msg/LaserScan]" in text and "/joint_states" in text and "\n" not in text


def test_unreadable_inputs(tmp_path):
    with pytest.raises(CloserangeError, match="no such file"):
        open_bag(tmp_path / "missing")
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "x.txt").write_text("x")
    with pytest.raises(CloserangeError, match=r"cannot open bag .*folder"):
        open_bag(tmp_path / "folder")
    (tmp_path / "garbage.bag").write_bytes(b"\x00garbage" * 100)
    with pytest.raises(CloserangeError, match=r"cannot open bag .*garbage\.bag"):
        open_bag(tmp_path / "garbage.bag")
    (tmp_path / "empty.bag").write_bytes(b"")
    with pytest.raises(CloserangeError, match=r"empty\.bag"):
        open_bag(tmp_path / "empty.bag")
    (tmp_path / "data.txt").write_text("hello")
    with pytest.raises(CloserangeError, match=r"data\.txt.*expected a ROS 2 bag folder or a ROS 1 \.bag"):
        open_bag(tmp_path / "data.txt")
    bad_yaml = tmp_path / "badyaml"
    bad_yaml.mkdir()
    (bad_yaml / "metadata.yaml").write_text("rosbag2_bagfile_information: [\n")
    with pytest.raises(CloserangeError, match="badyaml"):
        open_bag(bad_yaml)
    # a ROS 2 folder whose storage file holds garbage
    path = bag_path(tmp_path, "mcap", "junk")
    write_sensor_bag(path, frames=1)
    storage_file(path).write_bytes(b"not an mcap file" * 10)
    with pytest.raises(CloserangeError, match="junk"):
        open_bag(path)


def expected_prefix(full: list[BagMessage], got: list[BagMessage]) -> None:
    assert [m.index for m in got] == list(range(len(got)))
    for a, b in zip(full, got):
        assert (a.topic, a.stamp_ns) == (b.topic, b.stamp_ns)
        if isinstance(a.data, JointStateMsg):
            np.testing.assert_array_equal(a.data.positions, b.data.positions)
        if isinstance(a.data, DepthImage):
            assert a.data.data == b.data.data
        if isinstance(a.data, PointCloudMsg):
            np.testing.assert_array_equal(a.data.points, b.data.points)


@pytest.mark.parametrize("storage", ["mcap", "ros1"])
def test_truncated_bag_yields_the_messages_before_the_damage(tmp_path, storage):
    path = bag_path(tmp_path, storage, "whole")
    write_sensor_bag(path, storage, frames=6)
    full = read_all(path)
    size = storage_file(path).stat().st_size
    counts = []
    for i, cut in enumerate(sorted({*range(0, size, max(1, size // 30)), size - 1, size // 2})):
        damaged = cut_copy(path, bag_path(tmp_path, storage, f"cut{i}"), cut)
        got: list[BagMessage] = []
        try:
            with open_bag(damaged) as bag:
                for m in bag.messages():
                    got.append(m)
            pytest.fail(f"cut at {cut} of {size} bytes read without an error")
        except CloserangeError as err:
            text = str(err)
            assert str(damaged) in text and "\n" not in text
            if got or "damaged" in text:
                assert f"damaged at message {len(got)}" in text
        expected_prefix(full, got)
        counts.append(len(got))
        if 0 < cut < size and storage_file(damaged).stat().st_size == cut:
            with open_bag(damaged) as bag:
                assert bag.damage  # known at open: rosbags could not read the index
                tf = bag.tf_static()  # what there is, without the damage error
                assert len(tf) == (1 if got else len(tf))
                if not bag.topics:
                    with pytest.raises(CloserangeError, match="damaged: .* has no topic /scan"):
                        check_topics(bag, {"scan": "/scan"})
    # the messages before the damage come out: the count grows with the cut, up to all of them
    assert counts == sorted(counts)
    assert 0 < counts[len(counts) // 2] < len(full)
    assert counts[-1] == len(full)


@pytest.mark.parametrize(("storage", "compression"), [("mcap", "zstd"), ("ros1", "lz4"), ("ros1", "bz2")])
def test_truncated_compressed_bag(tmp_path, storage, compression):
    """Whole compressed chunks before the cut are read; the cut chunk is lost."""
    path = bag_path(tmp_path, storage, "whole")
    rng = np.random.default_rng(3)
    with BagWriter(path, storage, compression) as bag:
        for k in range(3):  # 1.2 MB each: rosbags starts a new chunk after 1 MiB
            depth = rng.integers(0, 4, (480, 640)).astype(np.float32)
            depth[0, 0] = k
            bag.write_depth_image("/d", 1.0 + k, depth, "cam")
    assert len(read_all(path)) == 3
    size = storage_file(path).stat().st_size
    assert size < 3 * 480 * 640 * 4 / 2  # compressed
    damaged = cut_copy(path, bag_path(tmp_path, storage, "cut"), size - size // 6)
    got = []
    with pytest.raises(CloserangeError, match="damaged at message 2"), open_bag(damaged) as reader:
        for m in reader.messages():
            got.append(m.data.array()[0, 0])
    assert got == [0.0, 1.0]


def test_truncated_sqlite_bag_is_an_error(tmp_path):
    path = bag_path(tmp_path, "sqlite3", "whole")
    write_sensor_bag(path, "sqlite3", frames=3)
    size = storage_file(path).stat().st_size
    for i, cut in enumerate((0, 100, size // 3, size // 2, size - 4096, size - 1)):
        damaged = cut_copy(path, bag_path(tmp_path, "sqlite3", f"cut{i}"), cut)
        with pytest.raises(CloserangeError, match=str(damaged)), open_bag(damaged) as bag:
            list(bag.messages())


def mcap_message_records(data: bytes) -> list[int]:
    """Offsets of the message records (opcode 0x05) inside the uncompressed chunks of an MCAP file."""
    import struct

    found, pos = [], 8
    while pos < len(data) - 8:
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        if op == 0x06:
            (clen,) = struct.unpack_from("<I", data, pos + 9 + 28)
            inner = pos + 9 + 28 + 4 + clen + 8
            end = pos + 9 + length
            while inner < end:
                if data[inner] == 0x05:
                    found.append(inner)
                inner += 9 + struct.unpack_from("<Q", data, inner + 1)[0]
        pos += 9 + length
    return found


def test_damage_inside_an_indexed_mcap(tmp_path):
    """A bag whose index is whole but whose second chunk is damaged: rosbags opens it, the
    first chunk's messages come out, then the error names the file and the message."""
    import struct

    path = bag_path(tmp_path, "mcap")
    with BagWriter(path) as bag:
        for k in range(3):  # 1.2 MB each: rosbags starts a new chunk after 1 MiB
            bag.write_depth_image("/d", 1.0 + k, np.full((480, 640), k, np.float32), "cam")
    file = storage_file(path)
    data = bytearray(file.read_bytes())
    records = mcap_message_records(bytes(data))
    assert len(records) == 3
    struct.pack_into("<Q", data, records[2] + 1, 1 << 40)  # the third message's length: impossible
    file.write_bytes(bytes(data))
    got = []
    with pytest.raises(CloserangeError, match=r"bag .* is damaged at message 2"), open_bag(path) as reader:
        for m in reader.messages():
            got.append(m)
    assert [m.data.array()[0, 0] for m in got] == [0.0, 1.0]


@pytest.mark.parametrize("storage", STORAGES)
def test_bad_messages_are_message_errors(tmp_path, storage):
    path = bag_path(tmp_path, storage)
    xyz = [("x", 0, 7), ("y", 4, 7), ("z", 8, 7)]
    points = np.arange(12, dtype=np.float32)
    with BagWriter(path, storage) as bag:
        bag.write_point_cloud("/pc", 1.0, np.ones((2, 3)), "lidar")
        short = raw_point_cloud(
            bag, 2.0, width=4, height=1, fields=xyz, point_step=12, row_step=48, data=points.tobytes()[:40]
        )
        bag.write("/pc", "sensor_msgs/msg/PointCloud2", 2.0, short)
        no_z = raw_point_cloud(
            bag, 3.0, width=1, height=1, fields=xyz[:2], point_step=12, row_step=12, data=points.tobytes()[:12]
        )
        bag.write("/pc", "sensor_msgs/msg/PointCloud2", 3.0, no_z)
        int_x = raw_point_cloud(
            bag,
            3.5,
            width=1,
            height=1,
            fields=[("x", 0, 5), *xyz[1:]],
            point_step=12,
            row_step=12,
            data=points.tobytes()[:12],
        )
        bag.write("/pc", "sensor_msgs/msg/PointCloud2", 3.5, int_x)
        # padded points: an intensity field first, x y z after it, rows padded
        padded = np.zeros((2, 40), np.uint8)
        padded[:, 4:16] = np.array([[1, 2, 3], [4, 5, 6]], np.float32).view(np.uint8)
        odd = raw_point_cloud(
            bag,
            4.0,
            width=1,
            height=2,
            fields=[("intensity", 0, 7), ("x", 4, 7), ("y", 8, 7), ("z", 12, 7)],
            point_step=20,
            row_step=40,
            data=padded.tobytes(),
        )
        bag.write("/pc", "sensor_msgs/msg/PointCloud2", 4.0, odd)
        connection = bag._connections["/pc"][1]
        bag._writer.write(connection, 5_000_000_000, b"\x00\x01\x00\x00\x07")  # not a PointCloud2
        bag.write_joint_state("/js", 6.0, ["a"], [1.0])
    errors: list[MessageError] = []
    with open_bag(path) as reader:
        msgs = list(reader.messages(on_error=errors.append))
    assert [m.index for m in msgs] == [0, 4, 6]
    np.testing.assert_array_equal(msgs[1].data.points, [[1, 2, 3], [4, 5, 6]])
    assert [(e.topic, e.index) for e in errors] == [("/pc", 1), ("/pc", 2), ("/pc", 3), ("/pc", 5)]
    assert "data 40 bytes, expected row_step 48" in str(errors[0])
    assert "no field z" in str(errors[1]) and "datatype 5" in str(errors[2])
    assert all(str(e).startswith("topic /pc message ") and "\n" not in str(e) for e in errors)
    with open_bag(path) as reader, pytest.raises(MessageError, match="topic /pc message 1"):
        list(reader.messages())


def test_writer_errors(tmp_path):
    path = bag_path(tmp_path, "mcap")
    with BagWriter(path) as bag:
        with pytest.raises(CloserangeError, match="expected \\(H, W\\) float32 or uint16"):
            bag.write_depth_image("/d", 1.0, np.zeros((2, 2), np.float64), "cam")
        with pytest.raises(CloserangeError, match="encoding 16UC1 does not fit"):
            bag.write_depth_image("/d", 1.0, np.zeros((2, 2), np.float32), "cam", encoding="16UC1")
        with pytest.raises(CloserangeError, match="float32 or float64"):
            bag.write_point_cloud("/p", 1.0, np.zeros((2, 3)), "l", dtype=np.int32)
        with pytest.raises(CloserangeError, match="2 names but 1 positions"):
            bag.write_joint_state("/js", 1.0, ["a", "b"], [0.0])
        bag.write_joint_state("/js", 1.0, ["a"], [0.0])
        with pytest.raises(CloserangeError, match="holds sensor_msgs/msg/JointState"):
            bag.write_string("/js", 1.0, "x")
        with pytest.raises(CloserangeError, match="stamp"):
            bag.write_string("/s", -1.0, "x")
    with pytest.raises(CloserangeError, match="exists already"):
        BagWriter(path)
    with pytest.raises(CloserangeError, match="storage"):
        BagWriter(tmp_path / "x", "zip")

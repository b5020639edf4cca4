"""Small ROS bags for tests, made in temporary folders with closerange.bags.BagWriter.

Shared by the tests of every stage that reads bags (the run command, the simulator)::

    from bagtools import bag_path, write_sensor_bag, storage_file, cut_copy
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from closerange.bags import BagWriter

STORAGES = ("mcap", "sqlite3", "ros1")


def bag_path(folder: Path, storage: str, name: str = "bag") -> Path:
    """Where a bag of ``storage`` goes: a folder for ROS 2, ``name.bag`` for ROS 1."""
    return Path(folder) / (f"{name}.bag" if storage == "ros1" else name)


def storage_file(path: Path) -> Path:
    """The one file holding a bag's messages (the .mcap / .db3 of a ROS 2 bag, or the .bag)."""
    path = Path(path)
    if path.is_file():
        return path
    files = sorted(p for p in path.iterdir() if p.suffix in (".mcap", ".db3"))
    assert len(files) == 1, files
    return files[0]


def cut_copy(src: Path, dst: Path, size: int) -> Path:
    """A copy of bag ``src`` at ``dst`` whose storage file keeps only its first ``size`` bytes."""
    src, dst = Path(src), Path(dst)
    if src.is_dir():
        shutil.copytree(src, dst)
    else:
        shutil.copyfile(src, dst)
    data = storage_file(src).read_bytes()
    storage_file(dst).write_bytes(data[:size])
    return dst


def rotation(rng: np.random.Generator) -> np.ndarray:
    """A random rotation matrix (3, 3) (QR of a Gaussian matrix, sign-fixed)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def write_sensor_bag(
    path: Path, storage: str = "mcap", frames: int = 3, seed: int = 0, start: float = 1.0, period: float = 0.1
) -> dict:
    """A bag with, per frame (stamp start + k·period), one message on each of
    /cam/depth (32FC1, 6×4), /cam/info, /scan (9 beams), /lidar/points (5 points),
    /joint_states (2 joints); and one /tf_static (base_link → cam) at ``start`` − 0.5.
    Returns what was written: {"topics", "stamps", "depth", "ranges", "points", "positions", "T_base_cam"}."""
    rng = np.random.default_rng(seed)
    written: dict = {"stamps": [], "depth": [], "ranges": [], "points": [], "positions": []}
    T = np.eye(4)
    T[:3, :3] = rotation(rng)
    T[:3, 3] = rng.normal(size=3)
    written["T_base_cam"] = T
    with BagWriter(path, storage) as bag:
        bag.write_tf_static([("base_link", "cam", T)], stamp=start - 0.5)
        for k in range(frames):
            t = start + k * period
            depth = rng.uniform(0.5, 5.0, (4, 6)).astype(np.float32)
            ranges = rng.uniform(0.1, 8.0, 9).astype(np.float32)
            points = rng.normal(size=(5, 3))
            positions = rng.uniform(-1, 1, 2)
            bag.write_depth_image("/cam/depth", t, depth, "cam")
            bag.write_camera_info("/cam/info", t, 6, 4, 5.0, 5.0, 2.5, 1.5, "cam")
            bag.write_laser_scan("/scan", t, -1.0, 0.25, ranges, 0.05, 8.0, "laser")
            bag.write_point_cloud("/lidar/points", t, points, "lidar")
            bag.write_joint_state("/joint_states", t, ["j1", "j2"], positions)
            for key, value in (
                ("stamps", t),
                ("depth", depth),
                ("ranges", ranges),
                ("points", points),
                ("positions", positions),
            ):
                written[key].append(value)
    written["topics"] = {
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/cam/depth": "sensor_msgs/msg/Image",
        "/cam/info": "sensor_msgs/msg/CameraInfo",
        "/scan": "sensor_msgs/msg/LaserScan",
        "/lidar/points": "sensor_msgs/msg/PointCloud2",
        "/joint_states": "sensor_msgs/msg/JointState",
    }
    return written


def raw_point_cloud(
    bag: BagWriter,
    stamp: float,
    *,
    width: int,
    height: int,
    fields: list[tuple[str, int, int]],
    point_step: int,
    row_step: int,
    data: bytes,
    is_bigendian: bool = False,
    frame_id: str = "lidar",
):
    """A PointCloud2 message exactly as given (to write with ``bag.write``): ``fields`` are
    (name, offset, datatype) triples (7 = FLOAT32, 8 = FLOAT64), ``data`` the raw bytes."""
    PointField = bag.types["sensor_msgs/msg/PointField"]
    return bag.types["sensor_msgs/msg/PointCloud2"](
        header=bag.header(stamp, frame_id),
        height=height,
        width=width,
        fields=[PointField(name=n, offset=o, datatype=d, count=1) for n, o, d in fields],
        is_bigendian=is_bigendian,
        point_step=point_step,
        row_step=row_step,
        data=np.frombuffer(data, np.uint8).copy(),
        is_dense=False,
    )

"""Writing bags: `BagWriter` (ROS 2 MCAP or sqlite3, ROS 1), every message's log time its header stamp."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from closerange.errors import CloserangeError

from .messages import (
    CAMERA_INFO,
    IMAGE,
    JOINT_STATE,
    LASER_SCAN,
    ODOMETRY,
    POINT_CLOUD,
    STRING,
    TF_MESSAGE,
    _default_typestore,
    _matrix_to_quaternion,
)
from .reading import _one_line

if TYPE_CHECKING:
    from rosbags.interfaces import Connection
    from rosbags.typesys.store import MsgType


def _stamp_to_ns(stamp: float) -> int:
    if not math.isfinite(stamp) or stamp < 0:
        raise CloserangeError(f"bag stamp {stamp!r} must be a finite number of seconds ≥ 0")
    return int(round(stamp * 1e9))


class BagWriter:
    """Writes a bag: ``storage`` "mcap" (ROS 2, the default), "sqlite3" (ROS 2) or "ros1"
    (a ROS 1 .bag file); ``compression`` of the chunks "none" (default), "zstd" (mcap), "lz4" or
    "bz2" (ros1). The path must not exist. Log time = header stamp for every message.
    ``types`` are the rosbags message classes of the bag's ROS version (for `write`)."""

    def __init__(self, path: str | Path, storage: str = "mcap", compression: str = "none") -> None:
        from rosbags.rosbag1 import Writer as Writer1
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        self._writer: Writer1 | Writer2 | None

        self.path = Path(path)
        if storage not in ("mcap", "sqlite3", "ros1"):
            raise CloserangeError(f"bag storage {storage!r}: expected mcap, sqlite3 or ros1")
        allowed = {"mcap": ("none", "zstd"), "sqlite3": ("none",), "ros1": ("none", "lz4", "bz2")}[storage]
        if compression not in allowed:
            raise CloserangeError(f"bag compression {compression!r} for {storage}: expected {' or '.join(allowed)}")
        if self.path.exists():
            raise CloserangeError(f"cannot write bag {self.path}: it exists already")
        self.is_ros2 = storage != "ros1"
        self.typestore = _default_typestore(self.is_ros2)
        self.types = self.typestore.types
        try:
            if self.is_ros2:
                plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
                writer2 = self._writer = Writer2(self.path, version=8, storage_plugin=plugin)
                if compression == "zstd":  # chunk compression inside the MCAP file
                    writer2.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            else:
                writer1 = self._writer = Writer1(self.path)
                if compression != "none":
                    writer1.set_compression(Writer1.CompressionFormat[compression.upper()])
            self._writer.open()
        except Exception as err:
            raise CloserangeError(f"cannot write bag {self.path}: {_one_line(err)}") from None
        self._connections: dict[str, tuple[str, Connection]] = {}

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._writer is not None:
            writer, self._writer = self._writer, None
            try:
                writer.close()
            except Exception as err:
                raise CloserangeError(f"cannot finish bag {self.path}: {_one_line(err)}") from None

    # -- generic --------------------------------------------------------------------------------
    def header(self, stamp: float, frame_id: str) -> MsgType:
        """A std_msgs/Header for ``stamp`` [s] (ROS 1 headers get seq 0)."""
        ns = _stamp_to_ns(stamp)
        time = self.types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        if self.is_ros2:
            return self.types["std_msgs/msg/Header"](stamp=time, frame_id=frame_id)
        return self.types["std_msgs/msg/Header"](seq=0, stamp=time, frame_id=frame_id)

    def write(self, topic: str, msgtype: str, stamp: float, msg: object) -> None:
        """Writes ``msg`` (an instance of ``self.types[msgtype]``) with log time ``stamp`` [s].
        A topic keeps the type of its first message."""
        if self._writer is None:
            raise CloserangeError(f"bag {self.path} is closed")
        if topic not in self._connections:
            if msgtype not in self.types:
                raise CloserangeError(f"bag {self.path}: message type {msgtype} unknown to rosbags")
            kwargs: dict[str, Any] = {} if self.is_ros2 else {"latching": 1 if topic == "/tf_static" else None}
            self._connections[topic] = (
                msgtype,
                self._writer.add_connection(topic, msgtype, typestore=self.typestore, **kwargs),
            )
        have, connection = self._connections[topic]
        if have != msgtype:
            raise CloserangeError(f"bag {self.path}: topic {topic} holds {have}, not {msgtype}")
        try:
            raw = (
                self.typestore.serialize_cdr(msg, msgtype)
                if self.is_ros2
                else self.typestore.serialize_ros1(msg, msgtype)
            )
            self._writer.write(connection, _stamp_to_ns(stamp), raw)
        except CloserangeError:
            raise
        except Exception as err:
            raise CloserangeError(f"cannot write {msgtype} on {topic} to bag {self.path}: {_one_line(err)}") from None

    # -- sensor data ----------------------------------------------------------------------------
    def _image(
        self,
        topic: str,
        stamp: float,
        pixels: npt.NDArray[np.float32 | np.uint16 | np.uint8],
        encoding: str,
        frame_id: str,
    ) -> None:
        big = pixels.dtype.byteorder == ">" or (pixels.dtype.byteorder == "=" and np.little_endian is False)
        height, width = pixels.shape
        data = np.ascontiguousarray(pixels).view(np.uint8).reshape(-1)
        msg = self.types[IMAGE](
            header=self.header(stamp, frame_id),
            height=height,
            width=width,
            encoding=encoding,
            is_bigendian=int(big),
            step=width * pixels.dtype.itemsize,
            data=data,
        )
        self.write(topic, IMAGE, stamp, msg)

    def write_depth_image(
        self, topic: str, stamp: float, depth: npt.ArrayLike, frame_id: str, encoding: str | None = None
    ) -> None:
        """``depth``: (H, W) float32 [m] → 32FC1, or uint16 [mm] → 16UC1 (REP 118); a big-endian
        dtype (``'>f4'``, ``'>u2'``) writes a big-endian image. ``encoding`` must agree."""
        depth = np.asarray(depth)
        kinds = {("f", 4): "32FC1", ("u", 2): "16UC1"}
        have = kinds.get((depth.dtype.kind, depth.dtype.itemsize))
        if depth.ndim != 2 or have is None:
            raise CloserangeError(
                f"depth image for {topic}: expected (H, W) float32 or uint16, got {depth.shape} {depth.dtype}"
            )
        if encoding is not None and encoding != have:
            raise CloserangeError(f"depth image for {topic}: encoding {encoding} does not fit dtype {depth.dtype}")
        self._image(topic, stamp, depth, have, frame_id)

    def write_labels(self, topic: str, stamp: float, labels: npt.ArrayLike, frame_id: str = "") -> None:
        """Ground-truth labels ``(H, W) uint8`` as a mono8 sensor_msgs/Image."""
        labels = np.asarray(labels)
        if labels.ndim != 2 or labels.dtype != np.uint8:
            raise CloserangeError(f"labels for {topic}: expected (H, W) uint8, got {labels.shape} {labels.dtype}")
        self._image(topic, stamp, labels, "mono8", frame_id)

    def write_camera_info(
        self,
        topic: str,
        stamp: float,
        width: int,
        height: int,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        frame_id: str,
    ) -> None:
        """A pinhole CameraInfo without distortion (plumb_bob, zeros), P = [K | 0]."""
        K = np.array([fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0])
        P = np.array([fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0])
        roi = self.types["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        )
        fields = {"d": np.zeros(5), "k": K, "r": np.eye(3).reshape(-1), "p": P}
        if not self.is_ros2:
            fields = {name.upper(): value for name, value in fields.items()}
        msg = self.types[CAMERA_INFO](
            header=self.header(stamp, frame_id),
            height=int(height),
            width=int(width),
            distortion_model="plumb_bob",
            binning_x=0,
            binning_y=0,
            roi=roi,
            **fields,
        )
        self.write(topic, CAMERA_INFO, stamp, msg)

    def write_laser_scan(
        self,
        topic: str,
        stamp: float,
        angle_min: float,
        angle_increment: float,
        ranges: npt.ArrayLike,
        range_min: float,
        range_max: float,
        frame_id: str,
    ) -> None:
        """``ranges``: (K,) [m] (NaN/inf as given); angles [rad]; angle_max = angle_min + (K−1)·increment."""
        ranges = np.asarray(ranges, np.float32).reshape(-1)
        msg = self.types[LASER_SCAN](
            header=self.header(stamp, frame_id),
            angle_min=float(angle_min),
            angle_max=float(angle_min + (len(ranges) - 1) * angle_increment),
            angle_increment=float(angle_increment),
            time_increment=0.0,
            scan_time=0.0,
            range_min=float(range_min),
            range_max=float(range_max),
            ranges=ranges,
            intensities=np.zeros(0, np.float32),
        )
        self.write(topic, LASER_SCAN, stamp, msg)

    def point_cloud_message(
        self,
        stamp: float,
        points: npt.ArrayLike,
        frame_id: str,
        dtype: npt.DTypeLike = np.float32,
        point_step: int | None = None,
    ) -> MsgType:
        """The PointCloud2 of ``points`` (N, 3) (unorganised, height 1) or (H, W, 3) (organised),
        fields x, y, z at offsets 0, s, 2s of ``dtype`` float32/float64 (a big-endian dtype
        writes a big-endian cloud); ``point_step`` ≥ 3·s pads every point."""
        dtype = np.dtype(dtype)
        if dtype.kind != "f" or dtype.itemsize not in (4, 8):
            raise CloserangeError(f"point cloud dtype {dtype}: expected float32 or float64")
        points = np.asarray(points, np.float64)
        if points.ndim == 2 and points.shape[1] == 3:
            height, width = 1, points.shape[0]
        elif points.ndim == 3 and points.shape[2] == 3:
            height, width = points.shape[:2]
        else:
            raise CloserangeError(f"point cloud: expected (N, 3) or (H, W, 3) points, got {points.shape}")
        size = dtype.itemsize
        step = 3 * size if point_step is None else int(point_step)
        if step < 3 * size:
            raise CloserangeError(f"point cloud point_step {step} < {3 * size}")
        cells = np.zeros((height * width, step), np.uint8)
        cells[:, : 3 * size] = points.reshape(-1, 3).astype(dtype).view(np.uint8).reshape(-1, 3 * size)
        PointField = self.types["sensor_msgs/msg/PointField"]
        fields = [
            PointField(name=name, offset=i * size, datatype=7 if size == 4 else 8, count=1)
            for i, name in enumerate("xyz")
        ]
        big = dtype.byteorder == ">" or (dtype.byteorder == "=" and not np.little_endian)
        return self.types[POINT_CLOUD](
            header=self.header(stamp, frame_id),
            height=height,
            width=width,
            fields=fields,
            is_bigendian=big,
            point_step=step,
            row_step=step * width,
            data=cells.reshape(-1),
            is_dense=bool(np.isfinite(points).all()),
        )

    def write_point_cloud(
        self,
        topic: str,
        stamp: float,
        points: npt.ArrayLike,
        frame_id: str,
        dtype: npt.DTypeLike = np.float32,
        point_step: int | None = None,
    ) -> None:
        """See `point_cloud_message`."""
        self.write(topic, POINT_CLOUD, stamp, self.point_cloud_message(stamp, points, frame_id, dtype, point_step))

    def write_joint_state(
        self,
        topic: str,
        stamp: float,
        names: Sequence[str],
        positions: npt.ArrayLike,
        velocities: npt.ArrayLike | None = None,
    ) -> None:
        """``positions`` (J,) [rad or m], ``velocities`` (J,) or None (an empty field)."""
        positions = np.asarray(positions, np.float64).reshape(-1)
        if len(positions) != len(names):
            raise CloserangeError(f"joint state for {topic}: {len(names)} names but {len(positions)} positions")
        vel = np.zeros(0) if velocities is None else np.asarray(velocities, np.float64).reshape(-1)
        msg = self.types[JOINT_STATE](
            header=self.header(stamp, ""), name=list(names), position=positions, velocity=vel, effort=np.zeros(0)
        )
        self.write(topic, JOINT_STATE, stamp, msg)

    def write_odometry(
        self,
        topic: str,
        stamp: float,
        T_odom_base: npt.ArrayLike,
        frame_id: str = "odom",
        child_frame_id: str = "base_link",
        velocity: Iterable[float] = (0.0, 0.0, 0.0),
        log_time: float | None = None,
    ) -> None:
        """A nav_msgs/Odometry: the pose T_odom_base (4, 4) of ``child_frame_id`` in ``frame_id``;
        ``velocity`` (vx, vy, yaw rate) in the child frame [m/s, rad/s]; covariances zero. The log
        time is ``stamp`` unless ``log_time`` is given (a late or out-of-order message)."""
        t = self.types
        T = np.asarray(T_odom_base, np.float64)
        if T.shape != (4, 4):
            raise CloserangeError(f"odometry for {topic}: expected a (4, 4) pose, got {T.shape}")
        x, y, z, w = _matrix_to_quaternion(T[:3, :3])
        pose = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=T[0, 3], y=T[1, 3], z=T[2, 3]),
            orientation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        )
        vx, vy, wz = (float(v) for v in velocity)
        twist = t["geometry_msgs/msg/Twist"](
            linear=t["geometry_msgs/msg/Vector3"](x=vx, y=vy, z=0.0),
            angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=wz),
        )
        msg = t[ODOMETRY](
            header=self.header(stamp, frame_id),
            child_frame_id=child_frame_id,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )
        self.write(topic, ODOMETRY, stamp if log_time is None else log_time, msg)

    def write_tf_static(
        self, transforms: Sequence[tuple[str, str, npt.ArrayLike]], stamp: float = 0.0, topic: str = "/tf_static"
    ) -> None:
        """``transforms``: (parent, child, T_parent_child (4, 4)) triples, in one TFMessage."""
        t = self.types
        items = []
        for parent, child, T in transforms:
            T = np.asarray(T, np.float64)
            if T.shape != (4, 4):
                raise CloserangeError(f"transform {parent} → {child}: expected (4, 4), got {T.shape}")
            x, y, z, w = _matrix_to_quaternion(T[:3, :3])
            transform = t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=T[0, 3], y=T[1, 3], z=T[2, 3]),
                rotation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
            )
            items.append(
                t["geometry_msgs/msg/TransformStamped"](
                    header=self.header(stamp, parent), child_frame_id=child, transform=transform
                )
            )
        self.write(topic, TF_MESSAGE, stamp, t[TF_MESSAGE](transforms=items))

    def write_string(self, topic: str, stamp: float, text: str) -> None:
        """A std_msgs/String (no header: its stamp is its log time)."""
        self.write(topic, STRING, stamp, self.types[STRING](data=text))

    def write_json(self, topic: str, stamp: float, value: object) -> None:
        """Ground truth (or anything JSON) as a std_msgs/String; read it with json.loads(data.text)."""
        self.write_string(topic, stamp, json.dumps(value, separators=(",", ":")))

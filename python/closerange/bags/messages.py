"""Decoded message types (plain data, independent of rosbags), their decoding from rosbags
messages, and the rosbags type stores (SPEC §1.3, §3.2)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from rosbags.interfaces.typing import Typesdict
    from rosbags.typesys.store import Typestore

from closerange.errors import CloserangeError

STAMP_TOLERANCE_NS = 1  # stamps this close are one stamp (rounding of float seconds)

IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
POINT_CLOUD = "sensor_msgs/msg/PointCloud2"
JOINT_STATE = "sensor_msgs/msg/JointState"
ODOMETRY = "nav_msgs/msg/Odometry"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
STRING = "std_msgs/msg/String"

# ROS 1 Noetic's store in rosbags lacks tf2_msgs; this is its definition from tf2_msgs.
_TF_MESSAGE_MSG = "geometry_msgs/TransformStamped[] transforms\n"


class MessageError(CloserangeError):
    """One message cannot be decoded; the caller warns and skips it.

    Attributes: ``topic`` (str), ``index`` (int, the message's index in the bag).
    """

    def __init__(self, topic: str, index: int, reason: str) -> None:
        super().__init__(f"topic {topic} message {index}: {reason}")
        self.topic = topic
        self.index = index


# ---------------------------------------------------------------------------------------------
# Decoded message types (plain data, independent of rosbags)


@dataclass
class DepthImage:
    """A ``sensor_msgs/Image`` as stored: ``data`` is ``height`` rows of ``step`` bytes."""

    width: int
    height: int
    encoding: str  #: e.g. "32FC1" (m), "16UC1" (mm), "mono8"
    is_bigendian: bool
    step: int  #: bytes per row
    data: bytes
    frame_id: str

    def array(self) -> npt.NDArray[np.float32 | np.uint16 | np.uint8 | np.float64]:
        """The pixels as (height, width) array in native byte order: float32 for 32FC1, uint16
        for 16UC1, uint8 for mono8/8UC1. Raises ValueError on an unknown encoding or short data."""
        dtypes = {"32FC1": "f4", "16UC1": "u2", "mono16": "u2", "mono8": "u1", "8UC1": "u1", "64FC1": "f8"}
        if self.encoding not in dtypes:
            raise ValueError(f"unknown image encoding {self.encoding!r}")
        dtype = np.dtype(dtypes[self.encoding]).newbyteorder(">" if self.is_bigendian else "<")
        row_bytes = self.width * dtype.itemsize
        if self.step < row_bytes or len(self.data) < self.step * self.height:
            raise ValueError(
                f"image data {len(self.data)} bytes, step {self.step}: expected at least "
                f"{self.height} rows of {row_bytes} bytes"
            )
        rows = np.frombuffer(self.data, np.uint8, self.step * self.height).reshape(self.height, self.step)
        pixels = np.ascontiguousarray(rows[:, :row_bytes]).view(dtype).reshape(self.height, self.width)
        native: npt.NDArray[np.float32 | np.uint16 | np.uint8 | np.float64] = pixels.astype(dtype.newbyteorder("="))
        return native


@dataclass
class CameraInfoMsg:
    """Calibration of a camera: K is the 3×3 intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]."""

    width: int
    height: int
    K: npt.NDArray[np.float64]  #: (3, 3) float64 [px]
    frame_id: str


@dataclass
class LaserScanMsg:
    """A planar scan: beam k at angle_min + k·angle_increment [rad] about z, ranges [m]."""

    angle_min: float
    angle_max: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: npt.NDArray[np.float32]  #: (K,) float32 [m]; NaN/inf kept
    frame_id: str = ""


@dataclass
class PointCloudMsg:
    """A ``sensor_msgs/PointCloud2`` reduced to its x, y, z fields, in its own frame."""

    points: npt.NDArray[np.float64]  #: (N, 3) float64 [m], N = width·height, row-major; NaN kept
    frame_id: str = ""
    width: int = 0
    height: int = 1


@dataclass
class JointStateMsg:
    """Joint positions (and velocities when the message has them) by name."""

    names: list[str]
    positions: npt.NDArray[np.float64]  #: (J,) float64 [rad or m]
    velocities: npt.NDArray[np.float64]  #: (J,) float64 [rad/s or m/s], or (0,) when absent


@dataclass
class OdometryMsg:
    """A ``nav_msgs/Odometry`` reduced to its pose: the pose of ``child_frame_id`` in ``frame_id``
    (the odometry frame). Twist and covariances are not used. Values as in the message (NaN kept)."""

    T_odom_base: npt.NDArray[np.float64]  #: (4, 4) float64, rotation from the normalised quaternion
    position: tuple[float, float, float]  #: [m]
    orientation: tuple[float, float, float, float]  #: (x, y, z, w) as in the message
    frame_id: str = ""
    child_frame_id: str = ""


@dataclass
class TransformsMsg:
    """A ``tf2_msgs/TFMessage``: (parent, child, T_parent_child (4, 4) float64) triples."""

    transforms: list[tuple[str, str, npt.NDArray[np.float64]]]


@dataclass
class StringMsg:
    """A ``std_msgs/String`` (ground truth is JSON in one)."""

    text: str


@dataclass
class BagMessage:
    """One message of a bag, decoded (see the module docstring)."""

    index: int  #: position in the bag's order, from 0, counting every topic
    topic: str
    msgtype: str  #: ROS 2 style, e.g. "sensor_msgs/msg/Image"
    stamp: float  #: header stamp [s] (log time for messages without a header)
    stamp_ns: int  #: the same in nanoseconds
    log_time_ns: int  #: time the message was recorded [ns]
    data: Any


@dataclass
class Frame:
    """Messages applied together: consecutive messages that share one stamp."""

    index: int  #: from 0
    stamp: float  #: [s], the stamp of the frame's first message
    stamp_ns: int
    messages: list[BagMessage] = field(default_factory=list)


# ---------------------------------------------------------------------------------------------
# Decoding


def _time_ns(t: Any) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _get(msg: Any, *names: str) -> Any:
    """A field that ROS 1 and ROS 2 spell differently (K / k)."""
    for name in names:
        if hasattr(msg, name):
            return getattr(msg, name)
    raise AttributeError(f"no field {names[0]!r}")


_POINT_FIELD_TYPES = {7: "f4", 8: "f8"}  # sensor_msgs/PointField FLOAT32, FLOAT64


def _decode_point_cloud(msg: Any) -> PointCloudMsg:
    """Checks every claim (fields, point_step, row_step, height × row_step against the data) before
    it allocates anything: a cloud then takes at most (N, 3) float64 for N ≤ len(data) / 4."""
    height, width = int(msg.height), int(msg.width)
    point_step, row_step = int(msg.point_step), int(msg.row_step)
    data = np.asarray(msg.data, np.uint8).reshape(-1)
    fields = {f.name: f for f in msg.fields}
    missing = [name for name in "xyz" if name not in fields]
    if missing:
        raise ValueError(f"point cloud has no field {', '.join(missing)} (fields: {', '.join(fields) or 'none'})")
    order = ">" if msg.is_bigendian else "<"
    layout = []
    for name in "xyz":
        f = fields[name]
        if int(f.datatype) not in _POINT_FIELD_TYPES:
            raise ValueError(
                f"point cloud field {name} has datatype {int(f.datatype)}, expected FLOAT32 (7) or FLOAT64 (8)"
            )
        dtype = np.dtype(order + _POINT_FIELD_TYPES[int(f.datatype)])
        offset = int(f.offset)
        if offset < 0 or offset + dtype.itemsize > point_step:
            raise ValueError(f"point cloud field {name} at offset {offset} lies outside point_step {point_step}")
        layout.append((offset, dtype))
    if height < 0 or width < 0:
        raise ValueError(f"point cloud size {width} x {height} is negative")
    n = width * height
    if n and point_step * width > row_step:
        raise ValueError(f"point cloud row_step {row_step} < point_step {point_step} × width {width}")
    if len(data) < row_step * height:
        raise ValueError(f"point cloud data {len(data)} bytes, expected row_step {row_step} × height {height}")
    points = np.empty((n, 3), np.float64)
    if n == 0:
        return PointCloudMsg(points, msg.header.frame_id, width, height)
    rows = data[: row_step * height].reshape(height, row_step)[:, : point_step * width]
    cells = rows.reshape(height, width, point_step)
    for axis, (offset, dtype) in enumerate(layout):
        raw = np.ascontiguousarray(cells[:, :, offset : offset + dtype.itemsize])
        points[:, axis] = raw.view(dtype).reshape(n)
    return PointCloudMsg(points, msg.header.frame_id, width, height)


def _quaternion_to_matrix(x: float, y: float, z: float, w: float) -> npt.NDArray[np.float64]:
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not norm > 0.0:
        raise ValueError("transform rotation is a zero quaternion")
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _matrix_to_quaternion(R: npt.NDArray[np.float64]) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix (Shepperd's method, stable for every rotation)."""
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace > max(R[0, 0], R[1, 1], R[2, 2]):
        s = 2.0 * math.sqrt(1.0 + trace)
        q = ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4)
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = (s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s)
    elif R[1, 1] >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = ((R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = ((R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4, (R[1, 0] - R[0, 1]) / s)
    return tuple(float(v) for v in q)  # type: ignore[return-value]


def _decode(msgtype: str, msg: Any) -> Any:
    """The plain dataclass of a rosbags message (ValueError/AttributeError when malformed)."""
    if msgtype == IMAGE:
        data = np.asarray(msg.data, np.uint8).tobytes()
        return DepthImage(
            int(msg.width),
            int(msg.height),
            str(msg.encoding),
            bool(msg.is_bigendian),
            int(msg.step),
            data,
            str(msg.header.frame_id),
        )
    if msgtype == CAMERA_INFO:
        K = np.asarray(_get(msg, "k", "K"), np.float64)
        if K.size != 9:
            raise ValueError(f"camera info K has {K.size} values, expected 9")
        return CameraInfoMsg(int(msg.width), int(msg.height), K.reshape(3, 3).copy(), str(msg.header.frame_id))
    if msgtype == LASER_SCAN:
        return LaserScanMsg(
            float(msg.angle_min),
            float(msg.angle_max),
            float(msg.angle_increment),
            float(msg.range_min),
            float(msg.range_max),
            np.array(msg.ranges, np.float32).reshape(-1),
            str(msg.header.frame_id),
        )
    if msgtype == POINT_CLOUD:
        return _decode_point_cloud(msg)
    if msgtype == JOINT_STATE:
        names = [str(n) for n in msg.name]
        positions = np.array(msg.position, np.float64).reshape(-1)
        velocities = np.array(msg.velocity, np.float64).reshape(-1)
        if len(positions) != len(names):
            raise ValueError(f"joint state has {len(names)} names but {len(positions)} positions")
        if len(velocities) not in (0, len(names)):
            raise ValueError(f"joint state has {len(names)} names but {len(velocities)} velocities")
        return JointStateMsg(names, positions, velocities)
    if msgtype == ODOMETRY:
        p, r = msg.pose.pose.position, msg.pose.pose.orientation
        position = (float(p.x), float(p.y), float(p.z))
        orientation = (float(r.x), float(r.y), float(r.z), float(r.w))
        T = np.full((4, 4), np.nan)
        T[3] = (0.0, 0.0, 0.0, 1.0)
        if all(math.isfinite(v) for v in orientation) and any(orientation):
            T[:3, :3] = _quaternion_to_matrix(*orientation)
        T[:3, 3] = position
        return OdometryMsg(T, position, orientation, str(msg.header.frame_id), str(msg.child_frame_id))
    if msgtype == TF_MESSAGE:
        transforms = []
        for t in msg.transforms:
            T = np.eye(4)
            r, p = t.transform.rotation, t.transform.translation
            T[:3, :3] = _quaternion_to_matrix(r.x, r.y, r.z, r.w)
            T[:3, 3] = (p.x, p.y, p.z)
            transforms.append((str(t.header.frame_id), str(t.child_frame_id), T))
        return TransformsMsg(transforms)
    if msgtype == STRING:
        return StringMsg(str(msg.data))
    return msg


def _stamp_ns(msgtype: str, msg: Any, log_time_ns: int) -> int:
    header = getattr(msg, "header", None)
    if msgtype == TF_MESSAGE or header is None or not hasattr(header, "stamp"):
        return log_time_ns
    return _time_ns(header.stamp)


# ---------------------------------------------------------------------------------------------
# Type stores


def _default_typestore(is_ros2: bool) -> Typestore:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    if is_ros2:
        return get_typestore(Stores.ROS2_HUMBLE)
    store = get_typestore(Stores.ROS1_NOETIC)
    if TF_MESSAGE not in store.types:
        store.register(get_types_from_msg(_TF_MESSAGE_MSG, TF_MESSAGE))
    return store


def _typestore_from_definitions(definitions: Sequence[tuple[str, str, str]], is_ros2: bool) -> Typestore:
    """A store from the bag's own definitions (msgtype, format "msg"|"idl", text), as rosbags'
    AnyReader builds it; the standard store of the ROS version when the bag has none."""
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    types: Typesdict = {}
    for msgtype, fmt, text in definitions:
        if fmt == "msg":
            types.update(get_types_from_msg(text, msgtype))
        elif fmt == "idl":
            sep = "=" * 80 + "\n"
            if text.startswith(f"{sep}IDL: "):
                for part in text.split(sep)[1:]:
                    types.update(get_types_from_idl(part.split("\n", 1)[1]))
            else:
                types.update(get_types_from_idl(text))
    if not types:
        return _default_typestore(is_ros2)
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    return store

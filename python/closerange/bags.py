"""ROS bag input and output (SPEC §3.2, §1.9) with the `rosbags` package; no ROS needed.

Reading
-------
``open_bag(path)`` opens a ROS 2 bag (a folder with ``metadata.yaml`` and ``.mcap`` or ``.db3``
files) or a ROS 1 ``.bag`` file and returns a `BagReader` (a context manager)::

    with open_bag("run.mcap_folder") as bag:
        check_topics(bag, {"joint_states": "/joint_states", "kinect": "/kinect/depth"})
        for frame in group_frames(bag.messages(["/joint_states", "/kinect/depth"],
                                               on_error=warn), on_warning=warn):
            ...  # frame.stamp, frame.messages (BagMessage, in bag order)

Messages come in the bag's order: increasing log (receive) time, ties in file order. Each is a
`BagMessage(index, topic, msgtype, stamp, stamp_ns, log_time_ns, data)`: ``index`` counts every
message of the bag from 0 in that order (whatever the topic filter), ``stamp`` is the header
stamp in seconds (``stamp_ns`` the same in integer nanoseconds; a message without a header —
``tf2_msgs/TFMessage``, ``std_msgs/String`` — takes its log time), and ``data`` a plain
dataclass independent of rosbags: `DepthImage` (any ``sensor_msgs/Image``), `CameraInfoMsg`,
`LaserScanMsg`, `PointCloudMsg`, `JointStateMsg`, `TransformsMsg`, `StringMsg`; a message of
any other type carries the rosbags-decoded object.

Errors: a bag that cannot be opened is a `CloserangeError` naming the file; a message that
cannot be decoded is a `MessageError` (a `CloserangeError`) naming topic and index, passed to
``on_error`` (warn and skip) or raised; a bag damaged part-way (cut short, a bad chunk) yields
every message it can read and then raises `CloserangeError` naming the file and the index of
the first message it could not read. Truncated ``.mcap`` and ``.bag`` files lose their index
and summary, which rosbags needs to open them; such a file is read by a sequential scan of its
records (``BagReader.damage`` then says why) so the messages before the damage still come out.

Frames (SPEC §3.2)
------------------
`group_frames` applies the rule of the run command: see its docstring.

Writing
-------
`BagWriter(path, storage="mcap" | "sqlite3" | "ros1")` writes ROS 2 MCAP (the default),
ROS 2 sqlite3 or ROS 1 bags. Every message's log time is its header stamp. Ground-truth
geometry goes in a ``std_msgs/String`` holding JSON (`BagWriter.write_json`): every ROS store
of rosbags has it and any tool can read it.
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from closerange.errors import CloserangeError

__all__ = [
    "BagMessage",
    "BagReader",
    "BagWriter",
    "CameraInfoMsg",
    "DepthImage",
    "Frame",
    "JointStateMsg",
    "LaserScanMsg",
    "MessageError",
    "PointCloudMsg",
    "StringMsg",
    "TransformsMsg",
    "check_topics",
    "group_frames",
    "open_bag",
]

STAMP_TOLERANCE_NS = 1  # stamps this close are one stamp (rounding of float seconds)

IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
POINT_CLOUD = "sensor_msgs/msg/PointCloud2"
JOINT_STATE = "sensor_msgs/msg/JointState"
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

    def array(self) -> np.ndarray:
        """The pixels as (height, width) array in native byte order: float32 for 32FC1, uint16
        for 16UC1, uint8 for mono8/8UC1. Raises ValueError on an unknown encoding or short data."""
        dtypes = {"32FC1": "f4", "16UC1": "u2", "mono16": "u2", "mono8": "u1", "8UC1": "u1",
                  "64FC1": "f8"}
        if self.encoding not in dtypes:
            raise ValueError(f"unknown image encoding {self.encoding!r}")
        dtype = np.dtype(dtypes[self.encoding]).newbyteorder(">" if self.is_bigendian else "<")
        row_bytes = self.width * dtype.itemsize
        if self.step < row_bytes or len(self.data) < self.step * self.height:
            raise ValueError(
                f"image data {len(self.data)} bytes, step {self.step}: expected at least "
                f"{self.height} rows of {row_bytes} bytes")
        rows = np.frombuffer(self.data, np.uint8, self.step * self.height).reshape(self.height, self.step)
        pixels = np.ascontiguousarray(rows[:, :row_bytes]).view(dtype).reshape(self.height, self.width)
        return pixels.astype(dtype.newbyteorder("="))


@dataclass
class CameraInfoMsg:
    """Calibration of a camera: K is the 3×3 intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]."""

    width: int
    height: int
    K: np.ndarray  #: (3, 3) float64 [px]
    frame_id: str


@dataclass
class LaserScanMsg:
    """A planar scan: beam k at angle_min + k·angle_increment [rad] about z, ranges [m]."""

    angle_min: float
    angle_max: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray  #: (K,) float32 [m]; NaN/inf kept
    frame_id: str = ""


@dataclass
class PointCloudMsg:
    """A ``sensor_msgs/PointCloud2`` reduced to its x, y, z fields, in its own frame."""

    points: np.ndarray  #: (N, 3) float64 [m], N = width·height, row-major; NaN kept
    frame_id: str = ""
    width: int = 0
    height: int = 1


@dataclass
class JointStateMsg:
    """Joint positions (and velocities when the message has them) by name."""

    names: list[str]
    positions: np.ndarray  #: (J,) float64 [rad or m]
    velocities: np.ndarray  #: (J,) float64 [rad/s or m/s], or (0,) when absent


@dataclass
class TransformsMsg:
    """A ``tf2_msgs/TFMessage``: (parent, child, T_parent_child (4, 4) float64) triples."""

    transforms: list[tuple[str, str, np.ndarray]]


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
    height, width = int(msg.height), int(msg.width)
    point_step, row_step = int(msg.point_step), int(msg.row_step)
    data = np.asarray(msg.data, np.uint8).reshape(-1)
    fields = {f.name: f for f in msg.fields}
    missing = [name for name in "xyz" if name not in fields]
    if missing:
        raise ValueError(f"point cloud has no field {', '.join(missing)} (fields: {', '.join(fields) or 'none'})")
    n = width * height
    if n and point_step * width > row_step:
        raise ValueError(f"point cloud row_step {row_step} < point_step {point_step} × width {width}")
    if len(data) < row_step * height:
        raise ValueError(f"point cloud data {len(data)} bytes, expected row_step {row_step} × height {height}")
    order = ">" if msg.is_bigendian else "<"
    points = np.empty((n, 3), np.float64)
    if n == 0:
        return PointCloudMsg(points, msg.header.frame_id, width, height)
    rows = data[: row_step * height].reshape(height, row_step)[:, : point_step * width]
    cells = rows.reshape(height, width, point_step)
    for axis, name in enumerate("xyz"):
        f = fields[name]
        if int(f.datatype) not in _POINT_FIELD_TYPES:
            raise ValueError(f"point cloud field {name} has datatype {int(f.datatype)}, expected FLOAT32 (7) or FLOAT64 (8)")
        dtype = np.dtype(order + _POINT_FIELD_TYPES[int(f.datatype)])
        offset = int(f.offset)
        if offset + dtype.itemsize > point_step:
            raise ValueError(f"point cloud field {name} at offset {offset} lies outside point_step {point_step}")
        raw = np.ascontiguousarray(cells[:, :, offset: offset + dtype.itemsize])
        points[:, axis] = raw.view(dtype).reshape(n)
    return PointCloudMsg(points, msg.header.frame_id, width, height)


def _quaternion_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not norm > 0.0:
        raise ValueError("transform rotation is a zero quaternion")
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _matrix_to_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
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
        return DepthImage(int(msg.width), int(msg.height), str(msg.encoding), bool(msg.is_bigendian),
                          int(msg.step), data, str(msg.header.frame_id))
    if msgtype == CAMERA_INFO:
        K = np.asarray(_get(msg, "k", "K"), np.float64)
        if K.size != 9:
            raise ValueError(f"camera info K has {K.size} values, expected 9")
        return CameraInfoMsg(int(msg.width), int(msg.height), K.reshape(3, 3).copy(), str(msg.header.frame_id))
    if msgtype == LASER_SCAN:
        return LaserScanMsg(float(msg.angle_min), float(msg.angle_max), float(msg.angle_increment),
                            float(msg.range_min), float(msg.range_max),
                            np.array(msg.ranges, np.float32).reshape(-1), str(msg.header.frame_id))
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


def _default_typestore(is_ros2: bool) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    if is_ros2:
        return get_typestore(Stores.ROS2_HUMBLE)
    store = get_typestore(Stores.ROS1_NOETIC)
    if TF_MESSAGE not in store.types:
        store.register(get_types_from_msg(_TF_MESSAGE_MSG, TF_MESSAGE))
    return store


def _typestore_from_definitions(definitions: Sequence[tuple[str, str, str]], is_ros2: bool) -> Any:
    """A store from the bag's own definitions (msgtype, format "msg"|"idl", text), as rosbags'
    AnyReader builds it; the standard store of the ROS version when the bag has none."""
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    types: dict = {}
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


# ---------------------------------------------------------------------------------------------
# Sequential scanners for damaged files (the index and summary at the end are gone)


@dataclass
class _RawConnection:
    topic: str
    msgtype: str
    fmt: str  # "msg" | "idl" | ""
    definition: str


class _Damage(Exception):
    """Where a sequential scan stopped."""


def _read(f: Any, size: int, what: str) -> bytes:
    data = f.read(size)
    if len(data) != size:
        raise _Damage(f"{what} cut short ({len(data)} of {size} bytes)")
    return data


MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS1_MAGIC = b"#ROSBAG V2.0\n"


def _mcap_scan(path: Path, connections: dict[int, _RawConnection]) -> Iterator[tuple[int, int, bytes]]:
    """Yields (channel id, log time ns, raw message) in file order, filling ``connections``.
    Ends normally at the footer; raises _Damage where the file stops making sense."""
    import io

    from rosbags.rosbag2.storage_mcap import DECOMPRESSORS

    schemas: dict[int, tuple[str, str, str]] = {}

    def string(buf: memoryview, pos: int) -> tuple[str, int]:
        (n,) = struct.unpack_from("<I", buf, pos)
        if pos + 4 + n > len(buf):
            raise _Damage("string field outside its record")
        return bytes(buf[pos + 4: pos + 4 + n]).decode(), pos + 4 + n

    def records(f: Any, end: int | None, where: str) -> Iterator[tuple[int, int, bytes]]:
        while end is None or f.tell() < end:
            op = f.read(1)
            if not op:
                if end is None:
                    raise _Damage("file ends without the MCAP footer")
                raise _Damage(f"{where} cut short")
            (length,) = struct.unpack("<Q", _read(f, 8, f"record header{where}"))
            body = f.read(length)
            if len(body) != length:
                if op[0] == 0x06 and len(body) >= 36:
                    yield from partial_chunk(body)
                raise _Damage(f"record (opcode 0x{op[0]:02x}){where} cut short ({len(body)} of {length} bytes)")
            yield from record(op[0], memoryview(body))
            if op[0] == 0x02:  # footer: the file is whole
                return

    def partial_chunk(body: bytes) -> Iterator[tuple[int, int, bytes]]:
        buf = memoryview(body)
        compression, pos = string(buf, 28)
        if compression != "":
            return
        inner = io.BytesIO(bytes(buf[pos + 8:]))
        try:
            yield from records(inner, len(inner.getbuffer()), " in a chunk")
        except (_Damage, struct.error, UnicodeDecodeError):
            pass

    def record(op: int, buf: memoryview) -> Iterator[tuple[int, int, bytes]]:
        if op == 0x03:  # schema
            (sid,) = struct.unpack_from("<H", buf, 0)
            name, pos = string(buf, 2)
            encoding, pos = string(buf, pos)
            (n,) = struct.unpack_from("<I", buf, pos)
            schemas[sid] = (name, encoding, bytes(buf[pos + 4: pos + 4 + n]).decode())
        elif op == 0x04:  # channel
            cid, sid = struct.unpack_from("<HH", buf, 0)
            topic, _ = string(buf, 4)
            name, encoding, text = schemas.get(sid, ("", "", ""))
            fmt = {"ros2msg": "msg", "ros2idl": "idl"}.get(encoding, "")
            connections.setdefault(cid, _RawConnection(topic, name, fmt, text))
        elif op == 0x05:  # message
            cid, _, log_time, _ = struct.unpack_from("<HIQQ", buf, 0)
            yield cid, log_time, bytes(buf[22:])
        elif op == 0x06:  # chunk
            _, _, size, crc = struct.unpack_from("<QQQI", buf, 0)
            compression, pos = string(buf, 28)
            (csize,) = struct.unpack_from("<Q", buf, pos)
            if compression not in DECOMPRESSORS:
                raise _Damage(f"chunk compression {compression!r} unsupported")
            raw = DECOMPRESSORS[compression](bytes(buf[pos + 8: pos + 8 + csize]), size)
            if len(raw) != size or (crc and zlib.crc32(raw) != crc):
                raise _Damage("chunk checksum mismatch")
            yield from records(io.BytesIO(raw), size, " in a chunk")

    with path.open("rb") as f:
        if f.read(8) != MCAP_MAGIC:
            raise _Damage("not an MCAP file")
        yield from records(f, None, "")


def _ros1_header(buf: bytes) -> dict[str, bytes]:
    fields, pos = {}, 0
    while pos < len(buf):
        (n,) = struct.unpack_from("<I", buf, pos)
        item = buf[pos + 4: pos + 4 + n]
        if len(item) != n or b"=" not in item:
            raise _Damage("record header damaged")
        name, value = item.split(b"=", 1)
        fields[name.decode()] = value
        pos += 4 + n
    return fields


def _ros1_scan(path: Path, connections: dict[int, _RawConnection]) -> Iterator[tuple[int, int, bytes]]:
    """Yields (connection id, log time ns, raw message) in file order, filling ``connections``.
    Ends normally at the index after the last chunk; raises _Damage where the data stop (the
    readable beginning of a cut, uncompressed chunk is still yielded)."""
    import bz2
    import io

    from rosbags.typesys.msg import normalize_msgtype

    def records(f: Any, end: int | None, where: str) -> Iterator[tuple[dict[str, bytes], bytes, bool]]:
        while end is None or f.tell() < end:
            size = f.read(4)
            if not size and end is None:
                raise _Damage("file ends without the bag index")
            if len(size) != 4:
                raise _Damage(f"record{where} cut short")
            (hlen,) = struct.unpack("<I", size)
            header = _ros1_header(_read(f, hlen, f"record header{where}"))
            (dlen,) = struct.unpack("<I", _read(f, 4, f"record{where}"))
            data = f.read(dlen)
            complete = len(data) == dlen
            yield header, data, complete
            if not complete:
                raise _Damage(f"record{where} cut short ({len(data)} of {dlen} bytes)")

    def connection(h: dict[str, bytes], d: bytes) -> None:
        (cid,) = struct.unpack("<I", h["conn"])
        info = _ros1_header(d)
        msgtype = normalize_msgtype(info["type"].decode())
        connections.setdefault(cid, _RawConnection(h["topic"].decode(), msgtype, "msg",
                                                   info.get("message_definition", b"").decode()))

    def chunk_messages(header: dict[str, bytes], data: bytes, complete: bool) -> Iterator[tuple[int, int, bytes]]:
        compression = header.get("compression", b"none").decode()
        if compression == "none":
            raw = data
        elif not complete:
            return
        elif compression == "bz2":
            raw = bz2.decompress(data)
        elif compression == "lz4":
            import lz4.frame

            raw = lz4.frame.decompress(data)
        else:
            raise _Damage(f"chunk compression {compression!r} unsupported")
        try:
            for h, d, whole in records(io.BytesIO(raw), len(raw), " in a chunk"):
                op = h.get("op", b"\0")[0]
                if op == 7 and whole:
                    connection(h, d)
                elif op == 2 and whole:
                    sec, nsec = struct.unpack("<II", h["time"])
                    yield struct.unpack("<I", h["conn"])[0], sec * 1_000_000_000 + nsec, d
        except (_Damage, struct.error, KeyError):
            if complete:
                raise

    with path.open("rb") as f:
        if f.readline() != ROS1_MAGIC:
            raise _Damage("not a ROS 1 bag")
        for h, d, complete in records(f, None, ""):
            op = h.get("op", b"\0")[0]
            if op == 5:  # chunk
                yield from chunk_messages(h, d, complete)
            elif op == 7 and complete:
                connection(h, d)
            elif op == 6:  # chunk info: the index after the chunks; the data are whole
                return


# ---------------------------------------------------------------------------------------------
# Reading


class BagReader:
    """An open bag. ``topics``: {topic: msgtype}; ``messages(topics)``: decoded messages in the
    bag's order; ``damage``: None, or why the file had to be scanned sequentially (it is cut
    short or its index is damaged: the iteration ends with a CloserangeError). Not thread-safe."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.damage: str | None = None
        self._any: Any = None
        self._scan_files: list[Path] = []
        self._scan_ros2 = True
        self._scan_connections: dict[tuple[int, int], _RawConnection] = {}
        self.topics: dict[str, str] = {}

    # -- opening ------------------------------------------------------------------------------
    def open(self) -> BagReader:
        from rosbags.highlevel import AnyReader

        path = self.path
        if not path.exists():
            raise CloserangeError(f"cannot open bag {path}: no such file or folder")
        is_ros2 = path.is_dir()
        if not is_ros2 and path.suffix != ".bag":
            raise CloserangeError(f"cannot open bag {path}: expected a ROS 2 bag folder or a ROS 1 .bag file")
        if is_ros2:
            for db in sorted(path.glob("*.db3")):
                _check_sqlite_size(db)
        try:
            reader = AnyReader([path], default_typestore=_default_typestore(is_ros2))
            reader.open()
        except Exception as err:  # rosbags raises several types; every one means "cannot open"
            reason = _one_line(err)
            files = self._salvageable_files(path, is_ros2)
            if not files:
                raise CloserangeError(f"cannot open bag {path}: {reason}") from None
            self._open_scan(files, is_ros2, reason)
            return self
        self._any = reader
        self.topics = {name: info.msgtype for name, info in reader.topics.items()}
        return self

    @staticmethod
    def _salvageable_files(path: Path, is_ros2: bool) -> list[Path]:
        """The storage files of a bag rosbags cannot open that a sequential scan may read:
        ROS 1 files and MCAP files that begin as they should."""
        if not is_ros2:
            files, magic = [path], ROS1_MAGIC
        else:
            files, magic = [], MCAP_MAGIC
            try:
                import yaml

                meta = yaml.safe_load((path / "metadata.yaml").read_text())
                info = meta["rosbag2_bagfile_information"]
                if info.get("storage_identifier") != "mcap" or info.get("compression_format"):
                    return []
                files = [path / Path(name).name for name in info["relative_file_paths"]]
            except Exception:
                return []
        try:
            for f in files:
                with f.open("rb") as stream:
                    if stream.read(len(magic)) != magic:
                        return []
        except OSError:
            return []
        return files

    def _open_scan(self, files: list[Path], is_ros2: bool, reason: str) -> None:
        self._scan_files, self._scan_ros2 = files, is_ros2
        self.damage = reason
        count = 0
        for file_index, f in enumerate(files):
            conns: dict[int, _RawConnection] = {}
            scan = _mcap_scan if is_ros2 else _ros1_scan
            try:
                for _ in scan(f, conns):
                    count += 1
            except Exception as err:  # wherever the scan stops, the data before are good
                self.damage = f"{reason}; {f.name}: {_one_line(err)} after {count} messages"
            for cid, conn in conns.items():
                self._scan_connections[(file_index, cid)] = conn
        self.topics = {c.topic: c.msgtype for c in self._scan_connections.values()}

    def close(self) -> None:
        if self._any is not None:
            try:
                self._any.close()
            except Exception:
                pass
            self._any = None

    def __enter__(self) -> BagReader:
        return self.open() if self._any is None and not self._scan_files else self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- reading ------------------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None,
                 on_error: Callable[[MessageError], None] | None = None) -> Iterator[BagMessage]:
        """Decoded messages of ``topics`` (all when None) in the bag's order.

        A message that cannot be decoded: ``on_error(MessageError)`` and the message is skipped,
        or, without ``on_error``, the MessageError is raised (ending the iteration).
        Raises CloserangeError naming the file and message index where the bag is damaged."""
        wanted = None if topics is None else set(topics)
        if self._any is not None:
            raw = self._raw_any()
        elif self._scan_files:
            raw = self._raw_scan()
        else:
            raise CloserangeError(f"bag {self.path} is not open")
        for index, topic, msgtype, log_time, data, deserialize in raw:
            if wanted is not None and topic not in wanted:
                continue
            try:
                msg = deserialize(data, msgtype)
                decoded = _decode(msgtype, msg)
                stamp_ns = _stamp_ns(msgtype, msg, log_time)
            except Exception as err:
                error = MessageError(topic, index, f"cannot decode {msgtype}: {_one_line(err)}")
                if on_error is None:
                    raise error from None
                on_error(error)
                continue
            yield BagMessage(index, topic, msgtype, stamp_ns * 1e-9, stamp_ns, log_time, decoded)

    def _raw_any(self) -> Iterator[tuple]:
        reader = self._any
        store = reader.typestore
        deserialize = store.deserialize_cdr if reader.is2 else store.deserialize_ros1
        index = 0
        try:
            for connection, log_time, data in reader.messages():
                yield index, connection.topic, connection.msgtype, log_time, data, deserialize
                index += 1
        except CloserangeError:
            raise
        except Exception as err:
            raise CloserangeError(f"bag {self.path} is damaged at message {index}: {_one_line(err)}") from None

    def _raw_scan(self) -> Iterator[tuple]:
        index = 0
        for file_index, f in enumerate(self._scan_files):
            conns = {cid: c for (fi, cid), c in self._scan_connections.items() if fi == file_index}
            defs = [(c.msgtype, c.fmt, c.definition) for c in conns.values() if c.fmt]
            try:
                store = _typestore_from_definitions(defs, self._scan_ros2)
            except Exception:
                store = _default_typestore(self._scan_ros2)
            deserialize = store.deserialize_cdr if self._scan_ros2 else store.deserialize_ros1
            scan = _mcap_scan if self._scan_ros2 else _ros1_scan
            found: dict[int, _RawConnection] = {}
            try:
                for cid, log_time, data in scan(f, found):
                    conn = conns.get(cid) or found.get(cid)
                    if conn is None:
                        raise _Damage(f"message on unknown channel {cid}")
                    yield index, conn.topic, conn.msgtype, log_time, data, deserialize
                    index += 1
            except Exception as err:
                raise CloserangeError(
                    f"bag {self.path} is damaged at message {index} ({f.name}: {_one_line(err)})") from None
        raise CloserangeError(f"bag {self.path} is damaged at message {index}: {self.damage}")

    def tf_static(self, topic: str = "/tf_static") -> list[tuple[str, str, np.ndarray]]:
        """Every transform on ``topic`` (later ones replace earlier ones of the same child):
        (parent, child, T_parent_child (4, 4) float64)."""
        if topic not in self.topics:
            return []
        result: dict[str, tuple[str, str, np.ndarray]] = {}
        try:
            for msg in self.messages([topic], on_error=lambda e: None):
                for parent, child, T in msg.data.transforms:
                    result[child] = (parent, child, T)
        except CloserangeError:
            pass  # a damaged bag: the transforms before the damage; `messages` reports the damage
        return list(result.values())


def _check_sqlite_size(db: Path) -> None:
    """A cut sqlite3 file reads its missing last page as zeros, silently: refuse it at open
    (the pages of a database are not in message order, so no "messages before the damage")."""
    try:
        with db.open("rb") as f:
            head = f.read(100)
        size = db.stat().st_size
    except OSError as err:
        raise CloserangeError(f"cannot open bag file {db}: {err.strerror}") from None
    if len(head) < 100 or not head.startswith(b"SQLite format 3\0") or Path(f"{db}-wal").exists():
        return  # sqlite itself reports what is wrong
    (page_size,) = struct.unpack(">H", head[16:18])
    page_size = 65536 if page_size == 1 else page_size
    change_counter, pages = struct.unpack(">II", head[24:32])
    (valid_for,) = struct.unpack(">I", head[92:96])
    if valid_for == change_counter and size < pages * page_size:
        raise CloserangeError(f"cannot open bag file {db}: cut short ({size} of {pages * page_size} bytes)")


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text.rstrip(".")


def open_bag(path: str | Path) -> BagReader:
    """Opens a ROS 2 bag folder or a ROS 1 .bag file (use it as a context manager).
    Raises CloserangeError naming the file when it cannot be opened."""
    return BagReader(path).open()


def check_topics(reader: BagReader, required: dict[str, str]) -> None:
    """Raises CloserangeError when a configured topic is absent: ``required`` maps what the
    topic is for (a sensor name, "joint_states") to its topic; the error lists the bag's topics."""
    missing = [f"{topic} ({name})" for name, topic in required.items() if topic not in reader.topics]
    if missing:
        have = ", ".join(f"{t} [{m}]" for t, m in sorted(reader.topics.items())) or "none"
        damaged = f" (damaged: {reader.damage})" if reader.damage else ""
        raise CloserangeError(f"bag {reader.path}{damaged} has no topic {', '.join(missing)}; its topics: {have}")


def group_frames(messages: Iterable[BagMessage],
                 on_warning: Callable[[str], None]) -> Iterator[Frame]:
    """Groups messages (in the bag's order) into frames, the rule of SPEC §3.2:

    - The open frame has the stamp of its first message. A message whose stamp is within
      1 ns of the open frame's stamp joins it (so consecutive messages sharing one stamp are
      applied together, a skipped message in between notwithstanding).
    - A message with a later stamp closes the open frame — which is yielded then — and opens a
      new one. The last open frame is yielded when the messages end (and before an exception
      from the message iterator propagates, so a damaged bag still gives its frames).
    - A message stamped earlier than the open frame (so earlier than a frame fused or about to
      be: time never goes back) is skipped: ``on_warning`` gets a line naming topic, index,
      its stamp and the frame's stamp.

    Frame stamps therefore strictly increase; frames are numbered from 0."""
    current: Frame | None = None
    count = 0
    iterator = iter(messages)
    while True:
        try:
            msg = next(iterator)
        except StopIteration:
            break
        except BaseException:
            if current is not None:
                yield current
            raise
        if current is not None and abs(msg.stamp_ns - current.stamp_ns) <= STAMP_TOLERANCE_NS:
            current.messages.append(msg)
            continue
        if current is not None and msg.stamp_ns < current.stamp_ns:
            on_warning(f"topic {msg.topic} message {msg.index}: stamp {msg.stamp:.9f} s is earlier than "
                       f"frame {current.index} at {current.stamp:.9f} s; message skipped")
            continue
        if current is not None:
            yield current
            count += 1
        current = Frame(count, msg.stamp, msg.stamp_ns, [msg])
    if current is not None:
        yield current


# ---------------------------------------------------------------------------------------------
# Writing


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
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer as Writer2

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
                self._writer = Writer2(self.path, version=8, storage_plugin=plugin)
                if compression == "zstd":  # chunk compression inside the MCAP file
                    self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            else:
                self._writer = Writer1(self.path)
                if compression != "none":
                    self._writer.set_compression(Writer1.CompressionFormat[compression.upper()])
            self._writer.open()
        except Exception as err:
            raise CloserangeError(f"cannot write bag {self.path}: {_one_line(err)}") from None
        self._connections: dict[str, tuple[str, Any]] = {}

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
    def header(self, stamp: float, frame_id: str) -> Any:
        """A std_msgs/Header for ``stamp`` [s] (ROS 1 headers get seq 0)."""
        ns = _stamp_to_ns(stamp)
        time = self.types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        if self.is_ros2:
            return self.types["std_msgs/msg/Header"](stamp=time, frame_id=frame_id)
        return self.types["std_msgs/msg/Header"](seq=0, stamp=time, frame_id=frame_id)

    def write(self, topic: str, msgtype: str, stamp: float, msg: Any) -> None:
        """Writes ``msg`` (an instance of ``self.types[msgtype]``) with log time ``stamp`` [s].
        A topic keeps the type of its first message."""
        if self._writer is None:
            raise CloserangeError(f"bag {self.path} is closed")
        if topic not in self._connections:
            if msgtype not in self.types:
                raise CloserangeError(f"bag {self.path}: message type {msgtype} unknown to rosbags")
            kwargs: dict[str, Any] = {} if self.is_ros2 else {"latching": 1 if topic == "/tf_static" else None}
            self._connections[topic] = (msgtype, self._writer.add_connection(
                topic, msgtype, typestore=self.typestore, **kwargs))
        have, connection = self._connections[topic]
        if have != msgtype:
            raise CloserangeError(f"bag {self.path}: topic {topic} holds {have}, not {msgtype}")
        try:
            raw = (self.typestore.serialize_cdr(msg, msgtype) if self.is_ros2
                   else self.typestore.serialize_ros1(msg, msgtype))
            self._writer.write(connection, _stamp_to_ns(stamp), raw)
        except CloserangeError:
            raise
        except Exception as err:
            raise CloserangeError(f"cannot write {msgtype} on {topic} to bag {self.path}: {_one_line(err)}") from None

    # -- sensor data ----------------------------------------------------------------------------
    def _image(self, topic: str, stamp: float, pixels: np.ndarray, encoding: str, frame_id: str) -> None:
        big = pixels.dtype.byteorder == ">" or (pixels.dtype.byteorder == "=" and np.little_endian is False)
        height, width = pixels.shape
        data = np.ascontiguousarray(pixels).view(np.uint8).reshape(-1)
        msg = self.types[IMAGE](header=self.header(stamp, frame_id), height=height, width=width,
                                encoding=encoding, is_bigendian=int(big),
                                step=width * pixels.dtype.itemsize, data=data)
        self.write(topic, IMAGE, stamp, msg)

    def write_depth_image(self, topic: str, stamp: float, depth: np.ndarray, frame_id: str,
                          encoding: str | None = None) -> None:
        """``depth``: (H, W) float32 [m] → 32FC1, or uint16 [mm] → 16UC1 (REP 118); a big-endian
        dtype (``'>f4'``, ``'>u2'``) writes a big-endian image. ``encoding`` must agree."""
        depth = np.asarray(depth)
        kinds = {("f", 4): "32FC1", ("u", 2): "16UC1"}
        have = kinds.get((depth.dtype.kind, depth.dtype.itemsize))
        if depth.ndim != 2 or have is None:
            raise CloserangeError(f"depth image for {topic}: expected (H, W) float32 or uint16, got {depth.shape} {depth.dtype}")
        if encoding is not None and encoding != have:
            raise CloserangeError(f"depth image for {topic}: encoding {encoding} does not fit dtype {depth.dtype}")
        self._image(topic, stamp, depth, have, frame_id)

    def write_labels(self, topic: str, stamp: float, labels: np.ndarray, frame_id: str = "") -> None:
        """Ground-truth labels ``(H, W) uint8`` as a mono8 sensor_msgs/Image."""
        labels = np.asarray(labels)
        if labels.ndim != 2 or labels.dtype != np.uint8:
            raise CloserangeError(f"labels for {topic}: expected (H, W) uint8, got {labels.shape} {labels.dtype}")
        self._image(topic, stamp, labels, "mono8", frame_id)

    def write_camera_info(self, topic: str, stamp: float, width: int, height: int, fx: float, fy: float,
                          cx: float, cy: float, frame_id: str) -> None:
        """A pinhole CameraInfo without distortion (plumb_bob, zeros), P = [K | 0]."""
        K = np.array([fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0])
        P = np.array([fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0])
        roi = self.types["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        fields = {"d": np.zeros(5), "k": K, "r": np.eye(3).reshape(-1), "p": P}
        if not self.is_ros2:
            fields = {name.upper(): value for name, value in fields.items()}
        msg = self.types[CAMERA_INFO](header=self.header(stamp, frame_id), height=int(height), width=int(width),
                                      distortion_model="plumb_bob", binning_x=0, binning_y=0, roi=roi, **fields)
        self.write(topic, CAMERA_INFO, stamp, msg)

    def write_laser_scan(self, topic: str, stamp: float, angle_min: float, angle_increment: float,
                         ranges: np.ndarray, range_min: float, range_max: float, frame_id: str) -> None:
        """``ranges``: (K,) [m] (NaN/inf as given); angles [rad]; angle_max = angle_min + (K−1)·increment."""
        ranges = np.asarray(ranges, np.float32).reshape(-1)
        msg = self.types[LASER_SCAN](
            header=self.header(stamp, frame_id), angle_min=float(angle_min),
            angle_max=float(angle_min + (len(ranges) - 1) * angle_increment), angle_increment=float(angle_increment),
            time_increment=0.0, scan_time=0.0, range_min=float(range_min), range_max=float(range_max),
            ranges=ranges, intensities=np.zeros(0, np.float32))
        self.write(topic, LASER_SCAN, stamp, msg)

    def point_cloud_message(self, stamp: float, points: np.ndarray, frame_id: str, dtype: Any = np.float32,
                            point_step: int | None = None) -> Any:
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
        fields = [PointField(name=name, offset=i * size, datatype=7 if size == 4 else 8, count=1)
                  for i, name in enumerate("xyz")]
        big = dtype.byteorder == ">" or (dtype.byteorder == "=" and not np.little_endian)
        return self.types[POINT_CLOUD](
            header=self.header(stamp, frame_id), height=height, width=width, fields=fields,
            is_bigendian=big, point_step=step, row_step=step * width, data=cells.reshape(-1),
            is_dense=bool(np.isfinite(points).all()))

    def write_point_cloud(self, topic: str, stamp: float, points: np.ndarray, frame_id: str,
                          dtype: Any = np.float32, point_step: int | None = None) -> None:
        """See `point_cloud_message`."""
        self.write(topic, POINT_CLOUD, stamp, self.point_cloud_message(stamp, points, frame_id, dtype, point_step))

    def write_joint_state(self, topic: str, stamp: float, names: Sequence[str], positions: np.ndarray,
                          velocities: np.ndarray | None = None) -> None:
        """``positions`` (J,) [rad or m], ``velocities`` (J,) or None (an empty field)."""
        positions = np.asarray(positions, np.float64).reshape(-1)
        if len(positions) != len(names):
            raise CloserangeError(f"joint state for {topic}: {len(names)} names but {len(positions)} positions")
        vel = np.zeros(0) if velocities is None else np.asarray(velocities, np.float64).reshape(-1)
        msg = self.types[JOINT_STATE](header=self.header(stamp, ""), name=list(names), position=positions,
                                      velocity=vel, effort=np.zeros(0))
        self.write(topic, JOINT_STATE, stamp, msg)

    def write_tf_static(self, transforms: Sequence[tuple[str, str, np.ndarray]], stamp: float = 0.0,
                        topic: str = "/tf_static") -> None:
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
                rotation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w))
            items.append(t["geometry_msgs/msg/TransformStamped"](
                header=self.header(stamp, parent), child_frame_id=child, transform=transform))
        self.write(topic, TF_MESSAGE, stamp, t[TF_MESSAGE](transforms=items))

    def write_string(self, topic: str, stamp: float, text: str) -> None:
        """A std_msgs/String (no header: its stamp is its log time)."""
        self.write(topic, STRING, stamp, self.types[STRING](data=text))

    def write_json(self, topic: str, stamp: float, value: Any) -> None:
        """Ground truth (or anything JSON) as a std_msgs/String; read it with json.loads(data.text)."""
        self.write_string(topic, stamp, json.dumps(value, separators=(",", ":")))

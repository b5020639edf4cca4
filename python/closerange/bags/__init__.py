"""ROS bag input and output (SPEC §3.2, §1.9) with the `rosbags` package; no ROS needed.

Reading (`reading`; damaged files: `salvage`)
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
`LaserScanMsg`, `PointCloudMsg`, `JointStateMsg`, `OdometryMsg`, `TransformsMsg`, `StringMsg`; a message of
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

Writing (`writing`)
-------
`BagWriter(path, storage="mcap" | "sqlite3" | "ros1")` writes ROS 2 MCAP (the default),
ROS 2 sqlite3 or ROS 1 bags. Every message's log time is its header stamp. Ground-truth
geometry goes in a ``std_msgs/String`` holding JSON (`BagWriter.write_json`): every ROS store
of rosbags has it and any tool can read it.
"""

from __future__ import annotations

from .messages import (
    CAMERA_INFO,
    IMAGE,
    JOINT_STATE,
    LASER_SCAN,
    ODOMETRY,
    POINT_CLOUD,
    STAMP_TOLERANCE_NS,
    STRING,
    TF_MESSAGE,
    BagMessage,
    CameraInfoMsg,
    DepthImage,
    Frame,
    JointStateMsg,
    LaserScanMsg,
    MessageError,
    OdometryMsg,
    PointCloudMsg,
    StringMsg,
    TransformsMsg,
)
from .reading import BagReader, check_topics, group_frames, open_bag
from .writing import BagWriter
from .writing import _stamp_to_ns as _stamp_to_ns  # the stamp rule of every writer, also for simulated messages

__all__ = [
    "CAMERA_INFO",
    "IMAGE",
    "JOINT_STATE",
    "LASER_SCAN",
    "ODOMETRY",
    "POINT_CLOUD",
    "STAMP_TOLERANCE_NS",
    "STRING",
    "TF_MESSAGE",
    "BagMessage",
    "BagReader",
    "BagWriter",
    "CameraInfoMsg",
    "DepthImage",
    "Frame",
    "JointStateMsg",
    "LaserScanMsg",
    "MessageError",
    "OdometryMsg",
    "PointCloudMsg",
    "StringMsg",
    "TransformsMsg",
    "check_topics",
    "group_frames",
    "open_bag",
]

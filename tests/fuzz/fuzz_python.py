"""atheris harnesses for the Python layer (`make fuzz`): python tests/fuzz/fuzz_python.py HARNESS [libFuzzer flags].

- ``setup``: YAML text -> closerange.setup (`_load_yaml` + `parse_setup`, relative paths from
  the built-in setup's folder). Contract: a Setup or CloserangeError.
- ``bag``: a file -> closerange.bags (first byte: 0 a ROS 1 .bag, 1 an MCAP folder), every
  message read with on_error. Contract: messages or CloserangeError (a MessageError per bad one).
- ``messages``: CDR bytes -> one message type (first byte: Image, CameraInfo, LaserScan,
  PointCloud2, JointState, Odometry) deserialised and decoded as the bag reader does, then handed to a
  `Monitor` (a 6×4 camera `cam`, a 9-beam scanner `laser`, a lidar `lidar`) as `closerange run`
  does. Contract: any Exception from rosbags' deserialiser or the decoder (the reader turns it
  into a MessageError) except a MemoryError — a claimed size must never be allocated; a decoded
  message self-consistent; then MessageRejected only from the monitor (and ValueError only
  from `DepthImage.array`).

A finding is an exception outside the contract (atheris reports it with the input).
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import atheris
import numpy as np

with atheris.instrument_imports(include=["closerange", "rosbags", "yaml"]):
    from closerange import bags
    from closerange.bags import messages as decoding
    from closerange.errors import CloserangeError, MessageRejected
    from closerange.setup import _load_yaml, default_setup_path, parse_setup

MESSAGE_TYPES = (bags.IMAGE, bags.CAMERA_INFO, bags.LASER_SCAN, bags.POINT_CLOUD, bags.JOINT_STATE, bags.ODOMETRY)
_STORE = decoding._default_typestore(True)
_WORK = Path(tempfile.mkdtemp(prefix="closerange-fuzz-"))
SETUP = """\
robot: {urdf: %s, base_frame: base_link, platform: {max_velocity: {x: 1.0, y: 1.0, yaw: 1.5}}}
topics: {joint_states: /joint_states, odometry: /odom}
close_range: {horizon: 0.1, resolution: 0.2, bounds: {min: [-1.0, -1.0, 0.0], max: [1.0, 1.0, 1.0]}}
sensors:
  - {name: cam, type: depth_camera, frame: base_link, pose: {xyz: [0, 0, 1.5], rpy: [3.14, 0, 0]}, width: 6, height: 4,
     intrinsics: {fx: 5.0, fy: 5.0, cx: 2.5, cy: 1.5}, range: {min: 0.1, max: 8.0}, topic: /cam/depth/image_raw}
  - {name: laser, type: laser_scanner, frame: base_link, pose: {xyz: [0, 0, 0.2], rpy: [0, 0, 0]},
     angle: {min: -57.29577951, max: 57.29577951, increment: 14.32394488}, range: {min: 0.05, max: 8.0}, topic: /scan}
  - {name: lidar, type: lidar, frame: base_link, pose: {xyz: [0, 0, 1.0], rpy: [0, 0, 0]},
     angle: {min: -180.0, max: 170.0, increment: 10.0}, elevation: {min: -10.0, max: 10.0, increment: 10.0},
     range: {min: 0.2, max: 10.0}, topic: /lidar/points}
"""
_MONITOR = None


def monitor():
    global _MONITOR
    if _MONITOR is None:
        from closerange.monitor import Monitor
        from closerange.setup import load_setup

        path = _WORK / "setup.yaml"
        path.write_text(SETUP % (default_setup_path().parent / "robots" / "omni_lwr.urdf"))
        _MONITOR = Monitor(load_setup(path))
    return _MONITOR


def fuzz_setup(data: bytes) -> None:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return
    try:
        parse_setup(_load_yaml(text, "fuzz.yaml"), default_setup_path().parent, source="fuzz.yaml")
    except CloserangeError:
        pass


def fuzz_bag(data: bytes) -> None:
    if not data:
        return
    if data[0] % 2 == 0:
        path = _WORK / "fuzz.bag"
        path.write_bytes(data[1:])
    else:
        path = _WORK / "fuzz_mcap"
        path.mkdir(exist_ok=True)
        (path / "fuzz_mcap_0.mcap").write_bytes(data[1:])
    try:
        with bags.open_bag(path) as reader:
            errors: list = []
            for message in reader.messages(on_error=errors.append):
                assert isinstance(message, bags.BagMessage)
            assert all(isinstance(e, bags.MessageError) for e in errors)
    except CloserangeError:
        pass


def fuzz_messages(data: bytes) -> None:
    if not data:
        return
    msgtype = MESSAGE_TYPES[data[0] % len(MESSAGE_TYPES)]
    try:
        msg = _STORE.deserialize_cdr(data[1:], msgtype)
        decoded = decoding._decode(msgtype, msg)
        decoding._stamp_ns(msgtype, msg, 0)
    except MemoryError:
        raise
    except Exception:  # the reader's contract: a MessageError, the message skipped
        return
    if isinstance(decoded, bags.PointCloudMsg):
        assert decoded.points.shape == (decoded.width * decoded.height, 3)
    elif isinstance(decoded, bags.JointStateMsg):
        assert len(decoded.positions) == len(decoded.names)
    elif isinstance(decoded, bags.CameraInfoMsg):
        assert decoded.K.shape == (3, 3)
    elif isinstance(decoded, bags.DepthImage):
        try:
            pixels = decoded.array()
            assert pixels.shape == (decoded.height, decoded.width)
        except ValueError:
            pass
    sensor = {
        bags.DepthImage: "cam",
        bags.CameraInfoMsg: "cam",
        bags.LaserScanMsg: "laser",
        bags.PointCloudMsg: "lidar",
    }.get(type(decoded))
    try:
        if sensor is not None:
            monitor().add_sensor_data(sensor, 1.0, decoded)
        elif isinstance(decoded, bags.JointStateMsg):
            monitor().add_joint_state(1.0, decoded.names, decoded.positions)
        elif isinstance(decoded, bags.OdometryMsg):
            monitor().add_odometry(1.0, decoded)
    except MessageRejected:
        pass


HARNESSES = {"setup": fuzz_setup, "bag": fuzz_bag, "messages": fuzz_messages}


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1] not in HARNESSES:
        sys.exit(f"usage: {sys.argv[0]} {{{','.join(HARNESSES)}}} [libFuzzer flags and corpus folders]")
    harness = HARNESSES[sys.argv[1]]
    os.environ.setdefault("PYTHONHASHSEED", "0")
    np.seterr(all="ignore")
    atheris.Setup([sys.argv[0]] + sys.argv[2:], harness)
    atheris.Fuzz()


if __name__ == "__main__":
    main()

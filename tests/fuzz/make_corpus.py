"""Writes the seed corpora of tests/fuzz/corpus/<harness>/ (run once; the files are committed):
valid inputs of every kind each harness takes, so that the fuzzers start from real structure.
Inputs named regression_* are the crashes the fuzzers found (copied from out/fuzz/crashes, or
written here), kept so that every run replays them.

    PYTHONPATH=python python tests/fuzz/make_corpus.py
"""

from __future__ import annotations

import math
import struct
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "python"))

from bagtools import storage_file, write_sensor_bag  # noqa: E402
from closerange import bags  # noqa: E402
from closerange.bags import BagWriter  # noqa: E402
from closerange.setup import default_setup_path  # noqa: E402


def write(harness: str, name: str, data: bytes) -> None:
    folder = HERE / "corpus" / harness
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_bytes(data)


def conversions() -> None:
    depth = np.linspace(0.5, 6.0, 24, dtype="<f4").reshape(4, 6)
    depth[0, 0], depth[1, 1], depth[2, 2] = np.nan, np.inf, 0.0
    write("conversions", "depth_32fc1", struct.pack("<BHHiB", 0, 6, 4, 24, 0) + depth.tobytes())
    mm = np.nan_to_num(depth * 1000, nan=0.0, posinf=0.0).astype("<u2")
    write("conversions", "depth_16uc1", struct.pack("<BHHiB", 0, 6, 4, 12, 1) + mm.tobytes())
    write(
        "conversions",
        "depth_padded_bigendian",
        struct.pack("<BHHiB", 0, 6, 4, 32, 64) + b"".join(row.astype(">f4").tobytes() + bytes(8) for row in depth),
    )
    ranges = np.array([0.01, 1.0, np.nan, np.inf, 9.0, 2.0, -1.0, 3.0, 4.0], "<f4")
    write("conversions", "scan", struct.pack("<BHfff", 1, 9, -1.0, 0.25, 8.0) + ranges.tobytes())
    points = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.1], [-3.0, 0.0, -0.2], [np.nan, 0, 0], [0.0, -1.0, 5.0]], "<f8")
    write(
        "conversions",
        "cloud",
        struct.pack("<BHBfffff", 2, 36, 3, -math.pi, math.radians(10), math.radians(-10), math.radians(10), 10.0)
        + points.tobytes(),
    )


def meshes() -> None:
    robots = default_setup_path().parent / "robots"
    write("mesh", "platform_binary.stl", b"\x00" + (robots / "omni_lwr_meshes" / "platform_body.stl").read_bytes())
    write(
        "mesh",
        "cube_ascii.stl",
        b"\x00"
        + (
            b"solid c\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
            b"endsolid c\n"
        ),
    )
    write("mesh", "triangle.dae", b"\x01" + TRIANGLE_DAE.encode())
    write("mesh", "quad.obj", b"\x02" + b"v 0 0 0\nv 1 0 0\nv 0 2 0\nv 0 0 3\nf 1 2 3\nf 1 2 4 3\n")


TRIANGLE_DAE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Y_UP</up_axis></asset>
  <library_geometries><geometry id="tri" name="tri"><mesh>
    <source id="p"><float_array id="pa" count="9">0 0 0 1 0 0 0 2 0</float_array>
      <technique_common><accessor source="#pa" count="3" stride="3"><param name="X" type="float"/>
      <param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><matrix>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</matrix>
    <instance_geometry url="#tri"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""

TINY_URDF = """<?xml version="1.0"?>
<robot name="tiny">
  <link name="world"/>
  <joint name="mount" type="fixed"><parent link="world"/><child link="base_link"/><origin xyz="0 0 0.5" rpy="0 0 1.57"/></joint>
  <link name="base_link"><collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision></link>
  <joint name="rev" type="revolute"><parent link="base_link"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="2"/></joint>
  <link name="arm"><collision><geometry><mesh filename="package://pkg/cube.stl" scale="0.1 0.2 0.3"/></geometry></collision></link>
  <joint name="slide" type="prismatic"><parent link="arm"/><child link="slider"/><origin xyz="1 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.5" effort="1" velocity="0.25"/></joint>
  <link name="slider"><collision><geometry><mesh filename="meshes/cube.stl"/></geometry></collision></link>
  <joint name="spin" type="continuous"><parent link="slider"/><child link="wheel"/><axis xyz="0 0 1"/></joint>
  <link name="wheel"><collision><geometry><cylinder radius="0.1" length="0.05"/></geometry></collision></link>
  <joint name="finger" type="prismatic"><parent link="arm"/><child link="finger_link"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="5"/><mimic joint="slide" multiplier="-2" offset="0.1"/></joint>
  <link name="finger_link"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
</robot>
"""


def urdfs() -> None:
    write("urdf", "tiny.urdf", TINY_URDF.encode())
    write("urdf", "omni_lwr.urdf", (default_setup_path().parent / "robots" / "omni_lwr.urdf").read_bytes())


def setups() -> None:
    write("setup", "default_setup.yaml", default_setup_path().read_bytes())
    sys.path.insert(0, str(HERE.parent / "python"))
    from test_run import SETUP

    write(
        "setup",
        "three_sensors.yaml",
        SETUP.format(
            urdf="robots/omni_lwr.urdf",
            width=64,
            height=48,
            camera="/cam/depth/image_raw",
            laser="/laser/scan",
            lidar="/lidar/points",
            joints="/joint_states",
        ).encode(),
    )


def bag_files() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for flag, storage, path in ((b"\x00", "ros1", Path(tmp) / "b.bag"), (b"\x01", "mcap", Path(tmp) / "b")):
            write_sensor_bag(path, storage, frames=1)
            write("bag", f"sensor_{storage}", flag + storage_file(path).read_bytes())


def message_bytes() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m"
        with BagWriter(path, "mcap") as bag:
            store = bag.typestore
            header = bag.header(1.5, "cam")
            depth = np.linspace(0.5, 6.0, 24, dtype="<f4")
            samples = {
                bags.IMAGE: bag.types[bags.IMAGE](
                    header=header,
                    height=4,
                    width=6,
                    encoding="32FC1",
                    is_bigendian=0,
                    step=24,
                    data=depth.view(np.uint8).copy(),
                ),
                bags.LASER_SCAN: bag.types[bags.LASER_SCAN](
                    header=header,
                    angle_min=-1.0,
                    angle_max=1.0,
                    angle_increment=0.25,
                    time_increment=0.0,
                    scan_time=0.0,
                    range_min=0.05,
                    range_max=8.0,
                    ranges=np.linspace(0.1, 9.0, 9).astype(np.float32),
                    intensities=np.zeros(0, np.float32),
                ),
            }
            PointField = bag.types["sensor_msgs/msg/PointField"]
            samples[bags.POINT_CLOUD] = bag.types[bags.POINT_CLOUD](
                header=header,
                height=1,
                width=3,
                fields=[PointField(name=n, offset=o, datatype=7, count=1) for n, o in (("x", 0), ("y", 4), ("z", 8))],
                is_bigendian=False,
                point_step=12,
                row_step=36,
                data=np.arange(9, dtype="<f4").view(np.uint8).copy(),
                is_dense=False,
            )
            # regression (found by the messages harness, 2026-12-18): a uint32 step beyond C++'s int
            # reached the conversion binding as a TypeError, not a rejected message
            samples["regression_image_step"] = bag.types[bags.IMAGE](
                header=header,
                height=4,
                width=6,
                encoding="32FC1",
                is_bigendian=0,
                step=3_000_000_000,
                data=depth.view(np.uint8).copy(),
            )
            JointState = bag.types[bags.JOINT_STATE]
            samples[bags.JOINT_STATE] = JointState(
                header=header, name=["a", "b"], position=np.array([0.1, 0.2]), velocity=np.zeros(0), effort=np.zeros(0)
            )
            bag.write_camera_info("/info", 1.5, 6, 4, 5.0, 5.0, 2.5, 1.5, "cam")
            T = np.eye(4)
            T[:3, 3] = (0.5, -0.2, 0.0)
            bag.write_odometry("/odom", 1.5, T)
        order = (bags.IMAGE, bags.CAMERA_INFO, bags.LASER_SCAN, bags.POINT_CLOUD, bags.JOINT_STATE, bags.ODOMETRY)
        for name, msg in samples.items():
            msgtype = bags.IMAGE if name.startswith("regression_image") else name
            write(
                "messages",
                name.rsplit("/", 1)[-1],
                bytes([order.index(msgtype)]) + bytes(store.serialize_cdr(msg, msgtype)),
            )
        with bags.open_bag(path) as reader:
            raw = {connection.msgtype: bytes(data) for connection, _, data in reader._any.messages()}
        for msgtype in (bags.CAMERA_INFO, bags.ODOMETRY):
            write("messages", msgtype.rsplit("/", 1)[-1], bytes([order.index(msgtype)]) + raw[msgtype])


def main() -> None:  # (re)writes the seeds; the regression inputs copied from fuzz crashes stay
    conversions()
    meshes()
    urdfs()
    setups()
    bag_files()
    message_bytes()


if __name__ == "__main__":
    main()

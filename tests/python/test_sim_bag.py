"""Simulated bags, read back with rosbags alone: topics, types, rates, sizes, stamps; labels
against the ground-truth geometry; noise statistics; dark clothing; the command line."""

import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from closerange.sim import simulate

DATA = Path(__file__).resolve().parents[2] / "python" / "closerange" / "data"


# ---- reading with rosbags only ----


def read_bag(path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out = {}
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, log_ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append((log_ns, reader.deserialize(raw, conn.msgtype)))
    return types, out


def stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def quat_matrix(q):
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def tf_static(msgs):
    out = {}
    for _, msg in msgs["/tf_static"]:
        for tr in msg.transforms:
            T = np.eye(4)
            T[:3, :3] = quat_matrix(tr.transform.rotation)
            v = tr.transform.translation
            T[:3, 3] = [v.x, v.y, v.z]
            out[tr.child_frame_id] = (tr.header.frame_id, T)
    return out


def depth_array(msg):
    dtype = {"32FC1": "<f4", "16UC1": "<u2", "mono8": "u1"}[msg.encoding]
    a = np.frombuffer(bytes(msg.data), dtype=dtype).reshape(msg.height, msg.width)
    return a.astype(np.float64) / 1000.0 if msg.encoding == "16UC1" else a


def ground_truth(msgs, topic):
    """stamp (rounded to ns) -> the JSON ground truth at that stamp."""
    out = {}
    for _, m in msgs[topic]:
        value = json.loads(m.data)
        out[round(value["stamp"], 9)] = value
    return out


# ---- exact distances (test-owned) ----


def dist_box(p, T, size):
    Ti = np.linalg.inv(np.asarray(T))
    q = np.abs(p @ Ti[:3, :3].T + Ti[:3, 3]) - np.asarray(size) / 2
    return np.abs(np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0))


def dist_capsule(p, a, b, r):
    a, b = np.asarray(a), np.asarray(b)
    t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
    return np.abs(np.linalg.norm(p - (a + t[:, None] * (b - a)), axis=1) - r)


def dist_part(p, part):
    if part["shape"] == "box":
        return dist_box(p, part["pose"], part["size"])
    if part["shape"] == "sphere":
        return np.abs(np.linalg.norm(p - np.asarray(part["center"]), axis=1) - part["radius"])
    return dist_capsule(p, part["a"], part["b"], part["radius"])


def count_for(rate, duration):
    return sum(1 for k in range(100000) if k / rate < duration - 1e-9)


# ---- scenes ----

LABEL_SCENE = """\
duration: 0.5
noise: {enabled: false}
static:
  - {type: box, name: crate, size: [0.6, 0.6, 0.9], pose: {xyz: [1.9, -0.9, 0.45], rpy: [0, 0, 0.4]}}
people:
  - name: visitor
    waypoints: [[0.0, 1.6, 1.3, 3.14], [0.5, 1.4, 1.1, 3.0]]
    reach: {t_start: 0.1, t_end: 2.0, target: [0.9, 0.6, 1.2]}
robot:
  joints:
    sinusoids: {lwr_joint_1: {amplitude: 0.3, period: 2.0}}
  platform: [[0.0, 0, 0, 0], [0.5, 0.15, 0.05, 0.1]]
"""


def wall_setup(tmp_path, width=160, height=120):
    """One forward-looking camera at (0.9, 0, 1.0), a laser and a lidar beside it."""
    text = f"""\
    robot:
      urdf: {DATA / "robots" / "omni_lwr.urdf"}
      base_frame: base_link
      platform: {{max_velocity: {{x: 1.0, y: 1.0, yaw: 1.5}}}}
    close_range:
      bounds: {{min: [-2.5, -2.5, 0.0], max: [2.5, 2.5, 2.2]}}
    sensors:
      - name: cam
        type: depth_camera
        frame: base_link
        pose: {{xyz: [0.9, 0.0, 1.0], rpy: [-1.5707963267948966, 0.0, -1.5707963267948966]}}
        width: {width}
        height: {height}
        fov: {{horizontal: 57.0, vertical: 43.0}}
        range: {{min: 0.6, max: 7.0}}
        topic: /cam/depth/image_raw
        invalid: unknown
      - name: scan
        type: laser_scanner
        frame: base_link
        pose: {{xyz: [0.9, 0.0, 0.3], rpy: [0, 0, 0]}}
        angle: {{min: -30.0, max: 30.0, increment: 1.0}}
        range: {{min: 0.05, max: 8.0}}
        topic: /scan
        invalid: free
      - name: velo
        type: lidar
        frame: base_link
        pose: {{xyz: [0.9, 0.0, 0.8], rpy: [0, 0, 0]}}
        angle: {{min: -20.0, max: 20.0, increment: 2.0}}
        elevation: {{min: -4.0, max: 4.0, increment: 2.0}}
        range: {{min: 0.2, max: 10.0}}
        topic: /velo/points
        invalid: free
        rate: 20.0
    """
    path = tmp_path / "wall_setup.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def wall_scene(tmp_path, noise, extra=""):
    setup = wall_setup(tmp_path)
    text = f"""\
    setup: {setup.name}
    duration: 0.2
    noise: {{enabled: {str(noise).lower()}}}
    static:
      - {{type: box, name: wall, size: [0.2, 8.0, 3.0], pose: {{xyz: [3.0, 0.0, 1.5]}}}}
    {extra}
    """
    path = tmp_path / f"wall_{noise}.yaml"
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture(scope="module")
def label_bag(tmp_path_factory):
    d = tmp_path_factory.mktemp("label")
    scene = d / "scene.yaml"
    scene.write_text(LABEL_SCENE)
    summary = simulate(scene, d / "bag", progress=False)
    return summary, read_bag(d / "bag")


def test_bag_topics_types_rates_sizes_stamps(label_bag):
    summary, (types, msgs) = label_bag
    cams = ["/kinect_left/depth/image_raw", "/kinect_right/depth/image_raw"]
    lasers = ["/laser_front_left/scan", "/laser_rear_right/scan"]
    expected = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/ground_truth/people": "std_msgs/msg/String",
        "/ground_truth/static": "std_msgs/msg/String",
        "/odom": "nav_msgs/msg/Odometry",
    }
    for c in cams:
        expected[c] = expected[c + "/labels"] = "sensor_msgs/msg/Image"
        expected[c.rsplit("/", 1)[0] + "/camera_info"] = "sensor_msgs/msg/CameraInfo"
    for s in lasers:
        expected[s] = "sensor_msgs/msg/LaserScan"
        expected[s + "/labels"] = "sensor_msgs/msg/Image"
    assert types == expected
    rates = {**dict.fromkeys(cams, 15.0), **dict.fromkeys(lasers, 12.5), "/joint_states": 100.0, "/odom": 100.0}
    for topic, rate in rates.items():
        n = count_for(rate, 0.5)
        assert len(msgs[topic]) == n, topic
        stamps = np.array([stamp(m) for _, m in msgs[topic]])
        assert np.allclose(stamps, np.arange(n) / rate, atol=1e-9), topic
        assert np.all(np.diff([t for t, _ in msgs[topic]]) > 0)
    for c in cams:
        for (_, img), (_, lab) in zip(msgs[c], msgs[c + "/labels"]):
            assert (img.width, img.height, img.encoding) == (640, 480, "32FC1")
            assert (lab.width, lab.height, lab.encoding) == (640, 480, "mono8")
            assert stamp(img) == stamp(lab)
    for _, scan in msgs[lasers[0]]:
        assert len(scan.ranges) == 541
        assert scan.angle_increment == pytest.approx(math.radians(0.5))
    js = msgs["/joint_states"][10][1]
    assert list(js.name)[:7] == [f"lwr_joint_{i}" for i in range(1, 8)]
    t = stamp(js)
    assert js.position[0] == pytest.approx(0.3 * math.sin(math.pi * t))
    assert js.velocity[0] == pytest.approx(0.3 * math.pi * math.cos(math.pi * t))
    assert summary.messages["/joint_states"] == 50


def test_labels_lie_on_ground_truth_geometry(label_bag):
    _, (_, msgs) = label_bag
    mounts = tf_static(msgs)
    gt_people = ground_truth(msgs, "/ground_truth/people")
    gt_static = ground_truth(msgs, "/ground_truth/static")
    checked = {2: 0, 3: 0, 4: 0}
    for cam in ("kinect_left", "kinect_right"):
        infos = msgs[f"/{cam}/depth/camera_info"]
        parent, T_base_cam = mounts[cam]
        assert parent == "base_link"
        for (_, img), (_, lab), (_, info) in zip(
            msgs[f"/{cam}/depth/image_raw"], msgs[f"/{cam}/depth/image_raw/labels"], infos
        ):
            z = depth_array(img)
            labels = depth_array(lab)
            fx, fy, cx, cy = info.k[0], info.k[4], info.k[2], info.k[5]
            v, u = np.mgrid[0 : img.height, 0 : img.width]
            p_cam = np.stack([(u - cx) / fx * z, (v - cy) / fy * z, z], axis=-1)
            p_base = p_cam @ T_base_cam[:3, :3].T + T_base_cam[:3, 3]
            t = round(stamp(img), 9)
            valid = np.isfinite(z)
            # every valid pixel has a label; no pixel without a return is labelled robot etc. wrongly
            assert np.all(labels[valid] > 0)
            person = p_base[valid & (labels == 2)]
            if len(person):
                parts = [part for pp in gt_people[t]["people"] for part in pp["parts"]]
                d = np.min([dist_part(person, part) for part in parts], axis=0)
                assert d.max() < 0.005, (cam, t, d.max())
                checked[2] += len(person)
            static = p_base[valid & (labels == 3)]
            if len(static):
                (crate,) = gt_static[t]["objects"]
                assert dist_box(static, crate["pose"], crate["size"]).max() < 1e-3
                checked[3] += len(static)
            floor = p_base[valid & (labels == 4)]
            checked[4] += len(floor)
            assert np.abs(floor[:, 2]).max() < 1e-3
    assert checked[2] > 1000 and checked[3] > 1000 and checked[4] > 1000, checked


def test_laser_labels_and_ranges_agree_with_people(label_bag):
    _, (_, msgs) = label_bag
    mounts = tf_static(msgs)
    gt = ground_truth(msgs, "/ground_truth/people")
    hits = 0
    for name in ("laser_front_left", "laser_rear_right"):
        _, T = mounts[name]
        for (_, scan), (_, lab) in zip(msgs[f"/{name}/scan"], msgs[f"/{name}/scan/labels"]):
            r = np.asarray(scan.ranges, np.float64)
            labels = depth_array(lab).reshape(-1)
            assert lab.height == 1 and lab.width == len(r)
            a = scan.angle_min + scan.angle_increment * np.arange(len(r))
            sel = np.isfinite(r) & (labels == 2)
            p = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(r)], axis=1)[sel]
            p = p @ T[:3, :3].T + T[:3, 3]
            if len(p):
                parts = [part for pp in gt[round(stamp(scan), 9)]["people"] for part in pp["parts"]]
                assert np.min([dist_part(p, part) for part in parts], axis=0).max() < 0.005
                hits += len(p)
            assert np.all(np.isinf(r[labels == 0]))
    assert hits > 0


def test_wall_noise_matches_kinect_model(tmp_path):
    simulate(wall_scene(tmp_path, True), tmp_path / "bag", progress=False)
    _, msgs = read_bag(tmp_path / "bag")
    errors = []
    for (_, img), (_, lab) in zip(msgs["/cam/depth/image_raw"], msgs["/cam/depth/image_raw/labels"]):
        z, labels = depth_array(img), depth_array(lab)
        wall = (labels == 3) & np.isfinite(z)
        assert wall.sum() > 0.3 * z.size
        errors.append(z[wall] - 2.0)  # the wall's face is at x = 2.9, the camera at x = 0.9
    err = np.concatenate(errors)
    fb = 580.0 * 0.075
    sigma = 2.0**2 / fb * math.sqrt(0.06**2 + 0.125**2 / 12)
    assert err.std() == pytest.approx(sigma, rel=0.3)
    assert abs(np.median(err)) < 2 * sigma
    # laser noise: σ 2 cm by default
    r = np.concatenate([np.asarray(s.ranges) for _, s in msgs["/scan"]])
    a = np.concatenate([s.angle_min + s.angle_increment * np.arange(len(s.ranges)) for _, s in msgs["/scan"]])
    assert (r * np.cos(a) - 2.0).std() == pytest.approx(0.02, rel=0.3)


def test_wall_noise_free_laser_and_lidar_exact(tmp_path):
    simulate(wall_scene(tmp_path, False), tmp_path / "bag", progress=False)
    types, msgs = read_bag(tmp_path / "bag")
    assert types["/velo/points"] == "sensor_msgs/msg/PointCloud2"
    assert len(msgs["/velo/points"]) == count_for(20.0, 0.2)
    for _, pc in msgs["/velo/points"]:
        assert [f.name for f in pc.fields] == ["x", "y", "z"]
        pts = np.frombuffer(bytes(pc.data), "<f4").reshape(-1, 3)
        assert len(pts) == 21 * 5
        assert np.allclose(pts[:, 0], 2.0, atol=1e-5)
    for _, scan in msgs["/scan"]:
        r = np.asarray(scan.ranges, np.float64)
        a = scan.angle_min + scan.angle_increment * np.arange(len(r))
        assert np.allclose(r * np.cos(a), 2.0, atol=1e-5)
    for (_, img), (_, lab) in zip(msgs["/cam/depth/image_raw"], msgs["/cam/depth/image_raw/labels"]):
        z, labels = depth_array(img), depth_array(lab)
        assert np.allclose(z[labels == 3], 2.0, atol=1e-5)


def test_dark_clothing_gives_invalid_pixels_on_the_person(tmp_path):
    extra = "people:\n      - {waypoints: [[0, 2.4, 0.0, 3.14159]], dark_clothing: true, height: 1.4}"
    simulate(wall_scene(tmp_path, False, extra), tmp_path / "bag", progress=False)
    _, msgs = read_bag(tmp_path / "bag")
    (_, img), (_, lab) = msgs["/cam/depth/image_raw"][0], msgs["/cam/depth/image_raw/labels"][0]
    z, labels = depth_array(img), depth_array(lab)
    person = labels == 2
    assert person.sum() > 500
    invalid = ~np.isfinite(z[person])
    assert 0.6 < invalid.mean() < 1.0  # the clothes return nothing, the head does
    assert np.all(np.isfinite(z[labels == 3]))
    # the laser still sees the legs
    _, scan = msgs["/scan"][0]
    labs = depth_array(msgs["/scan/labels"][0][1]).reshape(-1)
    assert np.isfinite(np.asarray(scan.ranges)[labs == 2]).all() and (labs == 2).sum() > 0


def test_16uc1_encoding(tmp_path):
    path = wall_scene(tmp_path, False)
    path.write_text(path.read_text() + "depth_encoding: 16UC1\n")
    simulate(path, tmp_path / "bag", progress=False)
    _, msgs = read_bag(tmp_path / "bag")
    img = msgs["/cam/depth/image_raw"][0][1]
    assert img.encoding == "16UC1"
    raw = np.frombuffer(bytes(img.data), "<u2").reshape(img.height, img.width)
    labels = depth_array(msgs["/cam/depth/image_raw/labels"][0][1])
    assert np.all(raw[labels == 3] == 2000)


def test_simulate_help(run_cli):
    result = run_cli("simulate", "--help")
    assert result.returncode == 0
    assert "SCENE.yaml" in result.stdout and "--out" in result.stdout


def test_cli_bad_scene_is_one_line(run_cli, tmp_path):
    (tmp_path / "s.yaml").write_text("duration: 1\npeople: [{waypoints: [[0, 1]]}]\n")
    result = run_cli("simulate", tmp_path / "s.yaml", "--out", tmp_path / "bag")
    assert result.returncode == 1
    assert result.stderr.strip().count("\n") == 0
    assert "people[0].waypoints[0]: expected [t, x, y, yaw]" in result.stderr


def test_trajectory_over_the_velocity_limit_is_an_error(tmp_path):
    from closerange.errors import CloserangeError

    (tmp_path / "s.yaml").write_text("duration: 1\nrobot:\n  platform: [[0, 0, 0, 0], [1, 2.0, 0, 0]]\n")
    with pytest.raises(CloserangeError, match=r"robot.platform\[1\]: platform speed 3.14 along x exceeds"):
        simulate(tmp_path / "s.yaml", tmp_path / "bag", progress=False)
    (tmp_path / "j.yaml").write_text(
        "duration: 1\nrobot:\n  joints:\n    sinusoids: {lwr_joint_1: {amplitude: 1.0, period: 0.5}}\n"
    )
    with pytest.raises(CloserangeError, match=r"robot.joints.sinusoids.lwr_joint_1: joint lwr_joint_1 moves at up to"):
        simulate(tmp_path / "j.yaml", tmp_path / "bag", progress=False)
    (tmp_path / "u.yaml").write_text("duration: 1\nrobot:\n  joints:\n    keyframes: [[0, {elbow: 1.0}]]\n")
    with pytest.raises(CloserangeError, match=r"robot.joints.keyframes: unknown joint elbow"):
        simulate(tmp_path / "u.yaml", tmp_path / "bag", progress=False)


def test_default_scene_runs_shortened(tmp_path):
    summary = simulate(None, tmp_path / "bag", progress=False, duration=0.2)
    assert summary.messages["/kinect_left/depth/image_raw"] == count_for(15.0, 0.2)
    types, msgs = read_bag(tmp_path / "bag")
    people = json.loads(msgs["/ground_truth/people"][0][1].data)["people"]
    assert people[0]["name"] == "worker"

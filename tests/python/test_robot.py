"""RobotModel: forward kinematics against Pinocchio, meshes against the STL files, sample points
against the collision surfaces, and the binding contract."""

from __future__ import annotations

import math
import struct
import sysconfig
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import closerange

BUILT_IN = Path(closerange.__file__).parent / "data" / "robots" / "omni_lwr.urdf"
ERD = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data"
PACKAGES = {"example-robot-data": str(ERD)}
ROBOTS = {
    # name: (urdf, base_frame)
    "omni_lwr": (BUILT_IN, "base_link"),
    "panda": (ERD / "robots" / "panda_description" / "urdf" / "panda.urdf", "panda_link0"),
    "ur5": (ERD / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf", "base_link"),
}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    urdf, base_frame = ROBOTS[request.param]
    return urdf, closerange.RobotModel(str(urdf), package_paths=PACKAGES, base_frame=base_frame), base_frame


def random_configuration(model, rng) -> dict[str, float]:
    q = {}
    for joint in model.joints:
        if joint.name not in model.joint_names:
            continue
        lo, hi = (joint.lower, joint.upper) if math.isfinite(joint.lower) else (-2 * math.pi, 2 * math.pi)
        q[joint.name] = rng.uniform(lo, hi)
    return q


def test_forward_kinematics_matches_pinocchio(robot):
    pin = pytest.importorskip("pinocchio")
    urdf, model, base = robot
    pmodel = pin.buildModelFromUrdf(str(urdf))
    pdata = pmodel.createData()
    joints = {j.name: j for j in model.joints}
    frame = {name: pmodel.getFrameId(name, pin.FrameType.BODY) for name in model.link_names}
    assert all(pmodel.frames[f].name == name for name, f in frame.items())
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(1000):
        q = random_configuration(model, rng)
        state = model.state(q)
        pq = pin.neutral(pmodel)
        for j in range(1, pmodel.njoints):
            name, jm = pmodel.names[j], pmodel.joints[j]
            info = joints[name]
            value = q[name] if info.mimic_of is None else info.mimic_multiplier * q[info.mimic_of] + info.mimic_offset
            if jm.nq == 2:  # continuous: (cos, sin)
                pq[jm.idx_q : jm.idx_q + 2] = [math.cos(value), math.sin(value)]
            else:
                pq[jm.idx_q] = value
        pin.forwardKinematics(pmodel, pdata, pq)
        pin.updateFramePlacements(pmodel, pdata)
        T_root_base = pdata.oMf[frame[base]].homogeneous
        for i, name in enumerate(model.link_names):
            expected = np.linalg.solve(T_root_base, pdata.oMf[frame[name]].homogeneous)
            worst = max(worst, np.abs(state.T_base_link[i] - expected).max())
            np.testing.assert_allclose(state.link_pose(name), state.T_base_link[i], rtol=0, atol=0)
    assert 0.0 <= worst < 1e-9, worst
    print(f"{urdf.name}: {pmodel.nq} pinocchio q, worst |T - T_pinocchio| {worst:.2e}")


def read_stl(path: Path) -> np.ndarray:
    """Triangles (T, 3, 3) float64 of a binary or ASCII STL, read without any mesh library."""
    data = path.read_bytes()
    if len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        if len(data) == 84 + 50 * n:
            rows = np.frombuffer(data, dtype=np.dtype([("n", "<3f4"), ("v", "<9f4"), ("a", "<u2")]), count=n, offset=84)
            return rows["v"].reshape(n, 3, 3).astype(np.float64)
    vertices = [
        list(map(float, line.split()[1:4])) for line in data.decode().splitlines() if line.strip().startswith("vertex")
    ]
    return np.array(vertices, dtype=np.float64).reshape(-1, 3, 3)


def pose_matrix(origin: ET.Element | None) -> np.ndarray:
    T = np.eye(4)
    if origin is None:
        return T
    x, y, z = map(float, origin.get("xyz", "0 0 0").split())
    r, p, yaw = map(float, origin.get("rpy", "0 0 0").split())
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    T[:3, :3] = rz @ ry @ rx
    T[:3, 3] = (x, y, z)
    return T


def resolve(uri: str, urdf: Path) -> Path:
    if uri.startswith("package://"):
        package, rest = uri[len("package://") :].split("/", 1)
        return Path(PACKAGES[package]) / rest
    return urdf.parent / uri


def test_meshes_match_their_stl_files(robot):
    urdf, model, _ = robot
    checked = 0
    for link in ET.parse(urdf).getroot().iter("link"):
        collisions = link.findall("collision")
        meshes = [c for c in collisions if c.find("geometry/mesh") is not None]
        if len(collisions) != 1 or len(meshes) != 1:
            continue
        mesh = meshes[0].find("geometry/mesh")
        scale = np.array(list(map(float, mesh.get("scale", "1 1 1").split())))
        triangles = read_stl(resolve(mesh.get("filename"), urdf))
        T = pose_matrix(meshes[0].find("origin"))
        expected = (triangles.reshape(-1, 3) * scale) @ T[:3, :3].T + T[:3, 3]
        vertices, faces = model.collision_mesh(link.get("name"))
        assert vertices.dtype == np.float64 and faces.dtype == np.int32
        assert faces.shape == (len(triangles), 3)
        assert len(vertices) == len(np.unique(triangles.reshape(-1, 3).astype(np.float32), axis=0))
        np.testing.assert_allclose(vertices.min(axis=0), expected.min(axis=0), atol=1e-6)
        np.testing.assert_allclose(vertices.max(axis=0), expected.max(axis=0), atol=1e-6)
        # Every triangle, vertex for vertex.
        np.testing.assert_allclose(vertices[faces].reshape(-1, 3), expected, atol=1e-6)
        checked += 1
    assert checked >= 6


def on_mesh(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Per point: does it lie on some triangle (in its plane within tol, barycentrics in [0, 1])?"""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    e0, e1 = b - a, c - a
    normal = np.cross(e0, e1)
    area2 = np.linalg.norm(normal, axis=1)
    good = area2 > 1e-15
    a, e0, e1, normal, area2 = a[good], e0[good], e1[good], normal[good], area2[good]
    unit = normal / area2[:, None]
    d = points[:, None, :] - a[None]
    off_plane = np.abs(np.einsum("ptk,tk->pt", d, unit))
    u = np.einsum("ptk,tk->pt", np.cross(d, e1[None]), unit) / area2
    v = np.einsum("ptk,tk->pt", np.cross(e0[None], d), unit) / area2
    inside = (off_plane <= tol) & (u >= -tol) & (v >= -tol) & (u + v <= 1 + tol)
    return inside.any(axis=1)


def test_sample_points_lie_on_the_collision_surfaces(robot):
    _, model, _ = robot
    rng = np.random.default_rng(3)
    state = model.state(random_configuration(model, rng))
    points, link_of_point = model.sample_points_base(state, 0.05)
    assert points.dtype == np.float64 and points.shape == (len(link_of_point), 3)
    assert link_of_point.dtype == np.int32
    meshes = model.collision_meshes_base(state)
    for link, (vertices, faces) in enumerate(meshes):
        mine = points[link_of_point == link]
        if len(faces) == 0:
            assert len(mine) == 0
            continue
        assert len(mine) > 0, model.link_names[link]
        assert on_mesh(mine, vertices, faces, tol=1e-9).all(), model.link_names[link]
        # About spacing apart: no two closer than the spacing.
        gaps = np.linalg.norm(mine[:, None] - mine[None], axis=2) + np.eye(len(mine))
        assert gaps.min() >= 0.05 - 1e-9
        np.testing.assert_array_equal(mine, model.sample_points_base(state, 0.05)[0][link_of_point == link])


def test_built_in_robot_matches_the_lwr_class_data():
    model = closerange.RobotModel(str(BUILT_IN), platform={"x": 1.0, "y": 1.0, "yaw": 1.5})
    assert model.joint_names == [f"lwr_joint_{i}" for i in range(1, 8)]
    assert {f"lwr_link_{i}" for i in range(8)} <= set(model.link_names)
    joints = {j.name: j for j in model.joints}
    for i, (limit, velocity) in enumerate(
        zip([170, 120, 170, 120, 170, 120, 170], [110, 110, 128, 128, 204, 184, 184]), 1
    ):
        j = joints[f"lwr_joint_{i}"]
        assert j.type == closerange._core.JointType.revolute
        assert j.upper == pytest.approx(math.radians(limit)) and j.lower == pytest.approx(-math.radians(limit))
        assert j.max_velocity == pytest.approx(math.radians(velocity))
    state = model.state(np.zeros(7))
    z = {n: state.link_pose(n)[2, 3] for n in ("lwr_link_0", "lwr_link_2", "lwr_link_4", "lwr_link_6", "lwr_link_7")}
    assert z["lwr_link_2"] - z["lwr_link_0"] == pytest.approx(0.31)
    assert z["lwr_link_4"] - z["lwr_link_2"] == pytest.approx(0.40)
    assert z["lwr_link_6"] - z["lwr_link_4"] == pytest.approx(0.39)
    assert z["lwr_link_7"] - z["lwr_link_6"] == pytest.approx(0.078)
    assert state.link_pose("lwr_link_0")[0, 3] > 0.1  # towards the front
    vertices, _ = model.collision_mesh("base_link")
    size = vertices.max(axis=0) - vertices.min(axis=0)
    np.testing.assert_allclose(size[:2], [1.2, 0.7], atol=1e-6)
    assert (
        -1e-3 < vertices[:, 2].min() <= 0.0
    )  # wheels tessellated outside their cylinders and vertices[:, 2].max() == pytest.approx(0.6, abs=1e-6)
    assert [m.name for m in state.motions][-3:] == ["platform_yaw", "platform_y", "platform_x"]
    assert len(state.motions) == 10
    points, _ = model.sample_points_base(state, 0.05)
    assert 300 <= len(points) <= 2000


def test_binding_contract(tmp_path):
    model = closerange.RobotModel(BUILT_IN)  # a Path works too
    q = np.linspace(-1, 1, 7)
    by_array = model.state(q)
    by_name = model.state(dict(zip(model.joint_names, q)))
    for a, b in zip(by_array.T_base_link, by_name.T_base_link):
        np.testing.assert_array_equal(a, b)
    assert by_array.T_base_link[0].shape == (4, 4)
    with pytest.raises(ValueError, match="lwr_joint_3"):
        model.state(np.where(np.arange(7) == 2, np.nan, q))
    with pytest.raises(ValueError, match="lwr_joint_7"):
        model.state(dict(zip(model.joint_names[:6], q)))
    with pytest.raises(ValueError, match="7 actuated joints"):
        model.state(np.zeros(6))
    with pytest.raises(TypeError):
        model.state(np.zeros((7, 1)))
    with pytest.raises(ValueError, match="nowhere"):
        by_array.link_pose("nowhere")
    with pytest.raises(ValueError, match="nowhere"):
        model.collision_mesh("nowhere")
    missing = tmp_path / "missing.urdf"
    with pytest.raises(RuntimeError, match="missing.urdf"):
        closerange.RobotModel(str(missing))
    with pytest.raises(RuntimeError, match="unknown joint 'elbow'"):
        closerange.RobotModel(str(BUILT_IN), joint_velocity={"elbow": 1.0})
    with pytest.raises(RuntimeError, match="base_frame 'nowhere'"):
        closerange.RobotModel(str(BUILT_IN), base_frame="nowhere")
    with pytest.raises(ValueError, match="'z'"):
        closerange.RobotModel(str(BUILT_IN), platform={"z": 1.0})
    slow = closerange.RobotModel(str(BUILT_IN), joint_velocity={"lwr_joint_1": 0.5})
    assert slow.state(q).motions[-1].name == "lwr_joint_1"
    assert slow.state(q).motions[-1].max_velocity == 0.5
    assert slow.state(q).motions[-1].lower_delta == pytest.approx(-math.radians(170) + 1.0)

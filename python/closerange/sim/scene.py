"""Scene files (YAML) for the simulator: the setup to use, static objects, walking and
reaching people, the robot's joint and platform trajectories, the noise model.

The world frame is the robot base frame B at t = 0 (z up, the floor at z = 0). Lengths in
metres, times in seconds, angles in radians (poses use URDF's {xyz, rpy}). See
python/closerange/data/default_scene.yaml for a documented example.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
import yaml

from closerange.errors import CloserangeError
from closerange.sim import geometry as geo
from closerange.sim.geometry import F64
from closerange.sim.motion import (
    JointTrajectory,
    Keyframes,
    PeriodicMotion,
    Person,
    PlatformMotion,
    PlatformTrajectory,
    Reach,
    Sinusoid,
)
from closerange.sim.schema import Node

DEPTH_ENCODINGS = ("32FC1", "16UC1")


@dataclass
class StaticObject:
    name: str
    shape: str  # box | cylinder | sphere | mesh
    T_world_object: F64  # (4, 4)
    dark: bool
    size: tuple[float, ...] | None = None  # box (3,) [m]
    radius: float = 0.0  # cylinder, sphere
    length: float = 0.0  # cylinder (along the object's z)
    file: str | None = None  # mesh
    scale: tuple[float, ...] = (1.0, 1.0, 1.0)  # (3,)
    mesh_object: geo.Mesh | None = None  # in the object's frame

    def mesh_world(self) -> geo.Mesh:
        assert self.mesh_object is not None  # load_scene sets it
        return geo.transform_mesh(self.T_world_object, self.mesh_object)

    def ground_truth(self, T_base_world: F64) -> dict[str, object]:
        out: dict[str, object] = {
            "name": self.name,
            "shape": self.shape,
            "pose": (T_base_world @ self.T_world_object).tolist(),
        }
        if self.shape == "box":
            assert self.size is not None
            out["size"] = list(self.size)
        elif self.shape == "cylinder":
            out["radius"], out["length"] = self.radius, self.length
        elif self.shape == "sphere":
            out["radius"] = self.radius
        else:
            out["file"], out["scale"] = self.file, list(self.scale)
        return out


@dataclass
class DepthNoise:
    """Kinect-class structured-light depth: Gaussian disparity noise, disparity quantised in
    steps, z = focal·baseline/disparity; σ_z ≈ z²/(focal·baseline)·√(σ_d² + step²/12)."""

    baseline: float = 0.075  #!< m, projector–camera baseline (Kinect v1)
    focal: float = 580.0  #!< px, IR camera focal length (Kinect v1, 640×480)
    disparity_sigma: float = 0.06  #!< px, Gaussian disparity noise (with the step: σ_z ≈ 1.6e-3·z²)
    disparity_step: float = 0.125  #!< px, disparity quantisation (1/8 px)
    grazing_angle: float = 75.0  #!< degrees; steeper incidence gives no return

    def sigma(self, z: npt.ArrayLike) -> F64:
        """Standard deviation of the depth error at z-depth z [m]."""
        fb = self.focal * self.baseline
        sigma: F64 = np.asarray(z, float) ** 2 / fb * math.sqrt(self.disparity_sigma**2 + self.disparity_step**2 / 12)
        return sigma


@dataclass
class Noise:
    enabled: bool = True
    depth_camera: DepthNoise = field(default_factory=DepthNoise)
    laser_sigma: float = 0.02  #!< m, Gaussian range noise of laser scanners
    lidar_sigma: float = 0.02  #!< m, Gaussian range noise of lidars


@dataclass
class Scene:
    path: str  # as given, for messages
    setup_path: Path | None  # None: the built-in default setup
    duration: float
    seed: int
    depth_encoding: str
    floor: bool
    joint_rate: float
    static: list[StaticObject]
    people: list[Person]
    joints: JointTrajectory
    joint_keys: dict[str, str]  # joint -> key path of its trajectory, for messages
    platform: PlatformMotion
    platform_key: str
    noise: Noise


def load_scene(path: str | Path) -> Scene:
    """Reads and checks a scene file; raises CloserangeError naming the file and key."""
    name = str(path)
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as err:
        raise CloserangeError(f"{name}: cannot read scene file: {err.strerror or err}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise CloserangeError(f"{name}: not valid YAML{where}") from None
    return parse_scene(data if data is not None else {}, name, p.parent)


def default_scene_path() -> Path:
    return Path(__file__).resolve().parent.parent / "data" / "default_scene.yaml"


def parse_scene(data: object, name: str, base_dir: Path) -> Scene:
    root = Node(name, data).mapping(
        {"setup", "duration", "seed", "depth_encoding", "floor", "joint_rate", "static", "people", "robot", "noise"},
        {"duration"},
    )
    setup_path = None
    if (n := root.get("setup")) is not None:
        setup_path = (base_dir / n.string()).resolve()
        if not setup_path.is_file():
            raise n.error(f"setup file not found: {setup_path}")
    duration = root.child("duration").number(0.0, strict_min=True)
    seed = n.integer(0) if (n := root.get("seed")) is not None else 0
    encoding = n.string(DEPTH_ENCODINGS) if (n := root.get("depth_encoding")) is not None else "32FC1"
    floor = n.boolean() if (n := root.get("floor")) is not None else True
    joint_rate = n.number(0.0, strict_min=True) if (n := root.get("joint_rate")) is not None else 100.0

    static = []
    if (n := root.get("static")) is not None:
        for i, item in enumerate(n.sequence(expected="a list of objects")):
            static.append(_static(item, i, base_dir))
    people = []
    if (n := root.get("people")) is not None:
        for i, item in enumerate(n.sequence(expected="a list of people")):
            people.append(_person(item, i))

    joints = JointTrajectory()
    joint_keys: dict[str, str] = {}
    platform: PlatformMotion = PlatformTrajectory()
    platform_key = "robot.platform"
    if (robot := root.get("robot")) is not None:
        robot.mapping({"joints", "platform"})
        if (j := robot.get("joints")) is not None:
            joints, joint_keys = _joints(j)
        if (pl := robot.get("platform")) is not None:
            platform = PlatformTrajectory(_keyframes(pl, 3, "[t, x, y, yaw]"))
            platform_key = pl.path
    noise = _noise(root.get("noise"))
    return Scene(
        name,
        setup_path,
        duration,
        seed,
        encoding,
        floor,
        joint_rate,
        static,
        people,
        joints,
        joint_keys,
        platform,
        platform_key,
        noise,
    )


def _pose(node: Node | None) -> F64:
    if node is None:
        return np.eye(4)
    node.mapping({"xyz", "rpy"})
    xyz = node.child("xyz").vector(3, "[x, y, z]") if node.has("xyz") else [0.0, 0.0, 0.0]
    rpy = node.child("rpy").vector(3, "[roll, pitch, yaw]") if node.has("rpy") else [0.0, 0.0, 0.0]
    return geo.pose_matrix(xyz, rpy)


def _static(node: Node, index: int, base_dir: Path) -> StaticObject:
    node.mapping({"type", "name", "pose", "dark", "size", "radius", "length", "file", "scale"}, {"type"})
    shape = node.child("type").string(("box", "cylinder", "sphere", "mesh"))
    needed = {"box": {"size"}, "cylinder": {"radius", "length"}, "sphere": {"radius"}, "mesh": {"file"}}[shape]
    allowed = {"type", "name", "pose", "dark"} | needed | ({"scale"} if shape == "mesh" else set())
    node.mapping(allowed, needed)
    obj = StaticObject(
        name=node.child("name").string() if node.has("name") else f"{shape}_{index}",
        shape=shape,
        T_world_object=_pose(node.get("pose")),
        dark=node.child("dark").boolean() if node.has("dark") else False,
    )
    if shape == "box":
        obj.size = tuple(node.child("size").vector(3, "[sx, sy, sz] > 0", 0.0, strict_min=True))
        obj.mesh_object = geo.box_mesh(obj.size)
    elif shape == "cylinder":
        obj.radius = node.child("radius").number(0.0, strict_min=True)
        obj.length = node.child("length").number(0.0, strict_min=True)
        obj.mesh_object = geo.cylinder_mesh(obj.radius, obj.length)
    elif shape == "sphere":
        obj.radius = node.child("radius").number(0.0, strict_min=True)
        obj.mesh_object = geo.sphere_mesh(obj.radius)
    else:
        f = node.child("file")
        file = (base_dir / f.string()).resolve()
        if node.has("scale"):
            s = node.child("scale")
            obj.scale = (
                (s.number(0.0, strict_min=True),) * 3
                if not isinstance(s.value, list)
                else tuple(s.vector(3, "a number or [sx, sy, sz] > 0", 0.0, strict_min=True))
            )
        try:
            v, faces = geo.load_mesh_file(file)
        except OSError as err:
            raise f.error(f"cannot read mesh {file}: {err.strerror or err}") from None
        except ValueError as err:
            raise f.error(f"{file}: {err}") from None
        obj.file = str(file)
        obj.mesh_object = (v * np.asarray(obj.scale), faces)
    return obj


def _person(node: Node, index: int) -> Person:
    node.mapping({"name", "waypoints", "reach", "dark_clothing", "height"}, {"waypoints"})
    name = node.child("name").string() if node.has("name") else f"person_{index}"
    wp_node = node.child("waypoints")
    items = wp_node.sequence(expected="a list of [t, x, y, yaw]")
    if not items:
        raise wp_node.error("expected at least one waypoint [t, x, y, yaw]")
    waypoints = [item.vector(4, "[t, x, y, yaw]") for item in items]
    for i in range(1, len(waypoints)):
        if waypoints[i][0] <= waypoints[i - 1][0]:
            raise items[i].error(f"time {waypoints[i][0]:g} not after the previous waypoint's {waypoints[i - 1][0]:g}")
    reaches = []
    if (r := node.get("reach")) is not None:
        for item in r.sequence() if isinstance(r.value, list) else [r]:
            item.mapping({"t_start", "t_end", "target", "arm"}, {"t_start", "t_end", "target"})
            t0 = item.child("t_start").number()
            t1 = item.child("t_end").number()
            if t1 <= t0:
                raise item.child("t_end").error(f"must be after t_start ({t0:g}), got {t1:g}")
            target = np.array(item.child("target").vector(3, "[x, y, z]"))
            arm = item.child("arm").string(("left", "right")) if item.has("arm") else None
            reaches.append(Reach(t0, t1, target, arm))
    dark = node.child("dark_clothing").boolean() if node.has("dark_clothing") else False
    height = node.child("height").number(0.5, 2.5) if node.has("height") else 1.75
    return Person(name, np.array(waypoints), reaches, dark, height)


def _keyframes(node: Node, width: int, expected: str) -> Keyframes:
    items = node.sequence(expected=f"a list of {expected}")
    if not items:
        raise node.error(f"expected at least one keyframe {expected}")
    rows = [item.vector(width + 1, expected) for item in items]
    for i in range(1, len(rows)):
        if rows[i][0] <= rows[i - 1][0]:
            raise items[i].error(f"time {rows[i][0]:g} not after the previous keyframe's {rows[i - 1][0]:g}")
    table = np.array(rows)
    return Keyframes(table[:, 0], table[:, 1:])


def _joints(node: Node) -> tuple[JointTrajectory, dict[str, str]]:
    node.mapping({"keyframes", "sinusoids"})
    motions: dict[str, Keyframes | PeriodicMotion] = {}
    keys: dict[str, str] = {}
    if (kf := node.get("keyframes")) is not None:
        per_joint: dict[str, list[tuple[float, float]]] = {}
        last_t = -math.inf
        for item in kf.sequence(expected="a list of [t, {joint: value}]"):
            pair = item.sequence(2, "[t, {joint: value}]")
            t = pair[0].number(expected="a time [s]")
            if t <= last_t:
                raise pair[0].error(f"time {t:g} not after the previous keyframe's {last_t:g}")
            last_t = t
            values = pair[1]
            if not isinstance(values.value, dict) or not values.value:
                raise values.error("expected a mapping {joint: value}")
            for joint, v in values.items():
                if not isinstance(joint, str):
                    raise v.error("joint names must be strings")
                per_joint.setdefault(joint, []).append((t, v.number(expected="a joint position")))
        for joint, rows in per_joint.items():
            motions[joint] = Keyframes([r[0] for r in rows], [[r[1]] for r in rows])
            keys[joint] = kf.path
    if (sn := node.get("sinusoids")) is not None:
        if not isinstance(sn.value, dict):
            raise sn.error("expected a mapping {joint: {amplitude, period, phase, offset}}")
        for joint, s in sn.items():
            if joint in motions:
                raise s.error("joint already has keyframes")
            s.mapping({"amplitude", "period", "phase", "offset"}, {"amplitude", "period"})
            motions[joint] = Sinusoid(
                amplitude=s.child("amplitude").number(),
                period=s.child("period").number(0.0, strict_min=True),
                phase=s.child("phase").number() if s.has("phase") else 0.0,
                offset=s.child("offset").number() if s.has("offset") else 0.0,
            )
            keys[joint] = s.path
    return JointTrajectory(motions), keys


def _noise(node: Node | None) -> Noise:
    noise = Noise()
    if node is None:
        return noise
    node.mapping({"enabled", "depth_camera", "laser", "lidar"})
    if node.has("enabled"):
        noise.enabled = node.child("enabled").boolean()
    if (d := node.get("depth_camera")) is not None:
        fields = {"baseline", "focal", "disparity_sigma", "disparity_step", "grazing_angle"}
        d.mapping(fields)
        for key in fields & set(d.value):
            lo, strict = (0.0, key in ("baseline", "focal", "grazing_angle"))
            value = d.child(key).number(lo, 90.0 if key == "grazing_angle" else None, strict_min=strict)
            setattr(noise.depth_camera, key, value)
    for key in ("laser", "lidar"):
        if (s := node.get(key)) is not None:
            s.mapping({"sigma"})
            if s.has("sigma"):
                setattr(noise, f"{key}_sigma", s.child("sigma").number(0.0))
    return noise

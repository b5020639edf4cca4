"""The scene simulator: renders a scene's robot, people, static objects and floor for every
sensor of a setup at the sensor's own rate and writes a ROS 2 bag with exact ground truth.

Frames: the world W is the robot base frame B at t = 0 (z up, floor z = 0). The platform moves
in W by T_world_base(t); a sensor's pose is T_world_base(t)·T_base_link(q(t))·T_link_sensor,
and every mesh is brought into the sensor frame for rendering (hot loops in the C++ renderer).

Bag contents (all stamps in seconds from 0, log time = header stamp):
- sensor data on each sensor's topic: depth cameras sensor_msgs/Image (32FC1 [m] or 16UC1 [mm],
  invalid = NaN or 0) plus sensor_msgs/CameraInfo on ``<namespace>/camera_info``; laser
  scanners sensor_msgs/LaserScan (no return = +inf); lidars sensor_msgs/PointCloud2, unorganised,
  float32 x, y, z in the sensor frame, returns only;
- ``<topic>/labels``: sensor_msgs/Image mono8, one label per ray (depth cameras H × W, laser
  scanners 1 × beams, lidars elevations × azimuths): 0 none, 1 robot, 2 person, 3 static, 4 floor;
  the label is what the ray hits even where the sensor returns nothing (dark surfaces, noise);
- the setup's joint-state topic: sensor_msgs/JointState (the robot model's joint names,
  positions, velocities) at ``joint_rate`` (default 100 Hz);
- with a platform in the setup: nav_msgs/Odometry on ``topics.odometry`` (``/odom`` when the
  setup names none) at the joint-state stamps: the exact pose T_world_base(t) of ``base_frame``
  in the frame ``odom`` (= W) and the platform's velocity in B (SPEC §1.10);
- ``/tf_static``: each sensor's mount, parent = its link, child = the sensor name (= frame_id);
- ``/ground_truth/people`` and ``/ground_truth/static``: std_msgs/String JSON at every sensor
  stamp, ``{"stamp", "T_world_base", "people": [{"name", "dark_clothing", "parts": [...]}]}``
  and ``{"stamp", "T_world_base", "objects": [...]}``, geometry in frame B at that stamp:
  box {size, pose (4×4, centre)}, capsule {a, b, radius}, sphere {center, radius},
  cylinder {radius, length, pose (axis z, centred)}, mesh {file, scale, pose}.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, TypeAlias

import numpy as np
import numpy.typing as npt

from closerange.errors import CloserangeError
from closerange.setup import AnySensorSetup, DepthCameraSetup, LaserScannerSetup, Setup
from closerange.sim import geometry as geo
from closerange.sim.geometry import F64
from closerange.sim.noise import depth_camera_noise, range_noise
from closerange.sim.scene import Scene, default_scene_path, load_scene

if TYPE_CHECKING:
    from closerange import _core
    from closerange.bags import BagWriter
    from closerange.monitor import SensorModel

#: The scene's meshes at one time in W, with their labels and darkness flags (`world_meshes`).
World: TypeAlias = "tuple[list[geo.Mesh], list[int], list[bool]]"

LABEL_NONE, LABEL_ROBOT, LABEL_PERSON, LABEL_STATIC, LABEL_FLOOR = 0, 1, 2, 3, 4
DEFAULT_RATES = {"depth_camera": 15.0, "laser_scanner": 12.5, "lidar": 10.0}  # Hz (paper §5)
GT_PEOPLE_TOPIC = "/ground_truth/people"
GT_STATIC_TOPIC = "/ground_truth/static"
DEFAULT_ODOMETRY_TOPIC = "/odom"


@dataclass
class SimulatedSensor:
    setup: AnySensorSetup
    model: SensorModel  # closerange DepthCamera / LaserScanner / Lidar
    kind: str
    link: int  # index into the robot model's links
    rate: float
    rays: F64  # (H, W, 3)
    rng: np.random.Generator

    @property
    def name(self) -> str:
        return self.setup.name


@dataclass
class SimulationSummary:
    out: Path
    duration: float
    messages: dict[str, int] = field(default_factory=dict)  # topic -> count
    seconds: float = 0.0  # wall-clock time of the simulation


def sample_times(rate: float, duration: float) -> F64:
    """Stamps k/rate for k = 0, 1, … while k/rate < duration [s]."""
    count = int(math.ceil(duration * rate - 1e-9))
    return np.arange(count) / rate


def camera_info_topic(image_topic: str) -> str:
    """The CameraInfo topic beside an image topic: /ns/depth/image_raw -> /ns/depth/camera_info."""
    head, _, _ = image_topic.rpartition("/")
    return f"{head}/camera_info"


class Simulator:
    """One scene with one setup, ready to render any time; `run` writes the bag."""

    def __init__(self, scene: Scene, setup: Setup | None = None) -> None:
        import closerange
        from closerange import setup as setup_io

        self.scene = scene
        if setup is None:
            setup = setup_io.load_setup(scene.setup_path) if scene.setup_path else setup_io.load_default_setup()
        self.setup = setup
        r = setup.robot
        platform = None
        if r.platform is not None:
            platform = {
                "x": r.platform.max_velocity_x,
                "y": r.platform.max_velocity_y,
                "yaw": r.platform.max_velocity_yaw,
            }
        try:
            self.robot = closerange.RobotModel(
                str(r.urdf),
                package_paths={k: str(v) for k, v in r.package_paths.items()},
                base_frame=r.base_frame,
                platform=platform,
                joint_velocity=dict(r.joint_velocity),
            )
        except (RuntimeError, ValueError) as err:
            raise CloserangeError(f"robot {r.urdf}: {err}") from None
        self.joint_names = list(self.robot.joint_names)
        self.link_names = list(self.robot.link_names)
        self._check_trajectories()

        rng_root = np.random.SeedSequence(scene.seed)
        self.sensors = [self._sensor(s, child) for s, child in zip(setup.sensors, rng_root.spawn(len(setup.sensors)))]
        # static geometry in the world, built once; labels and darkness per mesh
        self.static_world = [obj.mesh_world() for obj in scene.static]
        if scene.floor:
            reach = max([s.setup.range_max for s in self.sensors] + [1.0]) + 1.0
            extent = reach + self._platform_extent()
            self.floor_world: geo.Mesh | None = geo.plane_mesh(
                extent, tile=2.0, z=setup.floor.z if setup.floor else 0.0
            )
        else:
            self.floor_world = None

    # ---- set-up checks ----
    def _sensor(self, s: AnySensorSetup, seed: np.random.SeedSequence) -> SimulatedSensor:
        import closerange

        if s.frame not in self.link_names:
            raise CloserangeError(f"setup: sensor {s.name}: frame {s.frame} is not a link of the robot")
        model: SensorModel
        if isinstance(s, DepthCameraSetup):
            model = closerange.DepthCamera(s.width, s.height, s.fx, s.fy, s.cx, s.cy, s.range_min, s.range_max)
        elif isinstance(s, LaserScannerSetup):
            model = closerange.LaserScanner(s.angle_min_rad, s.angle_increment_rad, s.count, s.range_min, s.range_max)
        else:
            model = closerange.Lidar(
                s.azimuth_min_rad,
                s.azimuth_increment_rad,
                s.azimuth_count,
                s.elevation_min_rad,
                s.elevation_increment_rad,
                s.elevation_count,
                s.range_min,
                s.range_max,
            )
        rate = s.rate if s.rate else DEFAULT_RATES[s.kind]
        return SimulatedSensor(
            s,
            model,
            s.kind,
            self.link_names.index(s.frame),
            rate,
            np.asarray(model.rays(), np.float64),
            np.random.default_rng(seed),
        )

    def _platform_extent(self) -> float:
        kf = self.scene.platform.keyframes
        return 0.0 if kf is None else float(np.abs(kf.values[:, :2]).max())

    def _check_trajectories(self) -> None:
        scene = self.scene
        limits = {j.name: j for j in getattr(self.robot, "joints", [])}
        overrides = dict(self.setup.robot.joint_velocity)
        for name, motion in scene.joints.motions.items():
            key = scene.joint_keys[name]
            if name not in self.joint_names:
                raise CloserangeError(
                    f"{scene.path}: {key}: unknown joint {name} (the robot's joints: {', '.join(self.joint_names)})"
                )
            joint = limits.get(name)
            if joint is None:
                continue
            vmax = overrides.get(name, joint.max_velocity)
            peak = (
                float(np.max(motion.peak_speeds(), initial=0.0))
                if hasattr(motion, "peak_speeds")
                else motion.peak_speed
            )
            if math.isfinite(vmax) and peak > vmax * (1 + 1e-9):
                raise CloserangeError(
                    f"{scene.path}: {key}: joint {name} moves at up to {peak:.3g}, above its velocity limit {vmax:.3g}"
                )
            if hasattr(motion, "values"):
                lo, hi = float(motion.values.min()), float(motion.values.max())
            else:
                lo, hi = motion.offset - abs(motion.amplitude), motion.offset + abs(motion.amplitude)
            if lo < joint.lower - 1e-9 or hi > joint.upper + 1e-9:
                raise CloserangeError(
                    f"{scene.path}: {key}: joint {name} goes to [{lo:.3g}, {hi:.3g}], "
                    f"outside its limits [{joint.lower:.3g}, {joint.upper:.3g}]"
                )
        kf = scene.platform.keyframes
        if kf is None or len(kf.times) < 2:
            return
        platform = self.setup.robot.platform
        if platform is None:
            raise CloserangeError(f"{scene.path}: {scene.platform_key}: the setup has no platform to move")
        vmax = np.array([platform.max_velocity_x, platform.max_velocity_y, platform.max_velocity_yaw])
        for k in range(len(kf.times) - 1):
            ts = np.linspace(kf.times[k], kf.times[k + 1], 201)
            v = np.abs(np.array([scene.platform.velocity_base(t) for t in ts])).max(axis=0)
            bad = np.nonzero(v > vmax * (1 + 1e-9))[0]
            if len(bad):
                axis = ("x", "y", "yaw")[bad[0]]
                raise CloserangeError(
                    f"{scene.path}: {scene.platform_key}[{k + 1}]: platform speed {v[bad[0]]:.3g} along {axis} "
                    f"exceeds the setup's max_velocity.{axis} {vmax[bad[0]]:.3g}"
                )

    # ---- one time ----
    def robot_state(self, t: float) -> _core.RobotState:
        q = self.scene.joints.positions(self.joint_names, t)
        return self.robot.state(q)

    def T_base_sensor(self, sensor: SimulatedSensor, state: _core.RobotStateData) -> F64:
        T: F64 = np.asarray(state.T_base_link[sensor.link]) @ np.asarray(sensor.setup.T_frame_sensor)
        return T

    def world_meshes(self, t: float) -> World:
        """People (label person) and static objects (static) and floor at t, in W, with labels
        and darkness flags (dark = no depth on cameras)."""
        meshes: list[geo.Mesh] = []
        labels: list[int] = []
        dark: list[bool] = []
        for person in self.scene.people:
            for part in person.parts(t):
                meshes.append(part.mesh(person.templates))
                labels.append(LABEL_PERSON)
                dark.append(part.dark)
        for obj, mesh in zip(self.scene.static, self.static_world):
            meshes.append(mesh)
            labels.append(LABEL_STATIC)
            dark.append(obj.dark)
        if self.floor_world is not None:
            meshes.append(self.floor_world)
            labels.append(LABEL_FLOOR)
            dark.append(False)
        return meshes, labels, dark

    def render_sensor(
        self,
        sensor: SimulatedSensor,
        t: float,
        state: _core.RobotStateData | None = None,
        world: World | None = None,
        noise: bool | None = None,
    ) -> tuple[F64, npt.NDArray[np.uint8], F64]:
        """Renders one sensor at time t. Returns (value (H, W) float64 [m] with NaN = no return,
        after noise, darkness and range limits; labels (H, W) uint8; T_base_sensor (4, 4))."""
        import closerange

        state = self.robot_state(t) if state is None else state
        world = self.world_meshes(t) if world is None else world
        T_base_sensor = self.T_base_sensor(sensor, state)
        T_sensor_base = geo.invert(T_base_sensor)
        T_sensor_world = T_sensor_base @ geo.invert(self.scene.platform.T_world_base(t))
        robot_meshes = [
            (np.asarray(v, np.float64), np.asarray(f, np.int32)) for v, f in self.robot.collision_meshes_base(state)
        ]
        meshes = [geo.transform_mesh(T_sensor_base, m) for m in robot_meshes]
        meshes += [geo.transform_mesh(T_sensor_world, m) for m in world[0]]
        label_of_mesh = np.array([LABEL_ROBOT] * len(robot_meshes) + list(world[1]) + [LABEL_NONE], np.uint8)
        dark_of_mesh = np.array([False] * len(robot_meshes) + list(world[2]) + [False])
        rendered, mesh_id = closerange.render(sensor.model, meshes)
        value = np.asarray(rendered, np.float64)
        labels = label_of_mesh[mesh_id]  # −1 (nothing) picks the last entry, LABEL_NONE
        noise = self.scene.noise.enabled if noise is None else noise
        s = sensor.setup
        if sensor.kind == "depth_camera":
            value[dark_of_mesh[mesh_id]] = np.nan
            if noise:
                value = depth_camera_noise(value, sensor.rays, self.scene.noise.depth_camera, sensor.rng)
            with np.errstate(invalid="ignore"):
                value[(value < s.range_min) | (value > s.range_max)] = np.nan
        else:
            if noise:
                sigma = self.scene.noise.laser_sigma if sensor.kind == "laser_scanner" else self.scene.noise.lidar_sigma
                value = range_noise(value, sigma, sensor.rng)
            with np.errstate(invalid="ignore"):
                value[value > s.range_max] = np.nan
        return value, labels, T_base_sensor

    # ---- the bag ----
    def run(self, out: str | Path, progress: bool = True) -> SimulationSummary:
        from closerange.bags import BagWriter

        scene = self.scene
        started = time.perf_counter()
        # events: (time, order, kind, index); joint states first at equal stamps, then sensors
        events = [(float(t), 0, "joints", -1) for t in sample_times(scene.joint_rate, scene.duration)]
        for i, sensor in enumerate(self.sensors):
            events += [(float(t), 1 + i, "sensor", i) for t in sample_times(sensor.rate, scene.duration)]
        events.sort()
        joint_topic = self.setup.topics.joint_states
        odometry_topic = None
        if self.setup.robot.platform is not None:
            odometry_topic = self.setup.topics.odometry or DEFAULT_ODOMETRY_TOPIC
        summary = SimulationSummary(Path(out), scene.duration)
        counts = summary.messages

        def count(topic: str) -> None:
            counts[topic] = counts.get(topic, 0) + 1

        bar = _progress(len(events), progress)
        with BagWriter(out) as bag:
            bag.write_tf_static([(s.setup.frame, s.name, np.asarray(s.setup.T_frame_sensor)) for s in self.sensors])
            count("/tf_static")
            cache_t: float | None = None
            gt_t: float | None = None
            state: _core.RobotState | None = None
            world: World | None = None
            for t, _, kind, index in events:
                if kind == "joints":
                    q = scene.joints.positions(self.joint_names, t)
                    v = scene.joints.velocities(self.joint_names, t)
                    bag.write_joint_state(joint_topic, t, self.joint_names, q, v)
                    count(joint_topic)
                    if odometry_topic is not None:
                        bag.write_odometry(
                            odometry_topic,
                            t,
                            scene.platform.T_world_base(t),
                            "odom",
                            self.setup.robot.base_frame,
                            scene.platform.velocity_base(t),
                        )
                        count(odometry_topic)
                    bar.update(1)
                    continue
                if cache_t != t:
                    cache_t, state, world = t, self.robot_state(t), self.world_meshes(t)
                sensor = self.sensors[index]
                value, labels, _ = self.render_sensor(sensor, t, state, world)
                self._write_sensor(bag, sensor, t, value, labels, count)
                if gt_t != t:
                    gt_t = t
                    self._write_ground_truth(bag, t, count)
                bar.update(1)
        bar.close()
        summary.seconds = time.perf_counter() - started
        return summary

    def _write_sensor(
        self,
        bag: BagWriter,
        sensor: SimulatedSensor,
        t: float,
        value: F64,
        labels: npt.NDArray[np.uint8],
        count: Callable[[str], None],
    ) -> None:
        s = sensor.setup
        topic = s.topic
        if isinstance(s, DepthCameraSetup):  # sensor.kind == "depth_camera"
            depth: npt.NDArray[np.uint16] | npt.NDArray[np.float32]
            if self.scene.depth_encoding == "16UC1":
                mm = np.where(np.isfinite(value), np.round(value * 1000.0), 0.0)
                depth = np.clip(mm, 0, 65535).astype(np.uint16)
            else:
                depth = value.astype(np.float32)
            bag.write_depth_image(topic, t, depth, s.name, self.scene.depth_encoding)
            bag.write_camera_info(camera_info_topic(topic), t, s.width, s.height, s.fx, s.fy, s.cx, s.cy, s.name)
            count(camera_info_topic(topic))
        elif isinstance(s, LaserScannerSetup):
            ranges = np.where(np.isfinite(value), value, np.inf).reshape(-1)
            bag.write_laser_scan(
                topic, t, s.angle_min_rad, s.angle_increment_rad, ranges, s.range_min, s.range_max, s.name
            )
        else:
            points = (value[..., None] * sensor.rays).reshape(-1, 3)
            points = points[np.isfinite(value).reshape(-1)]
            bag.write_point_cloud(topic, t, points, s.name)
        count(topic)
        bag.write_labels(f"{topic}/labels", t, np.ascontiguousarray(labels.reshape(value.shape), np.uint8), s.name)
        count(f"{topic}/labels")

    def _write_ground_truth(self, bag: BagWriter, t: float, count: Callable[[str], None]) -> None:
        T_world_base = self.scene.platform.T_world_base(t)
        T_base_world = geo.invert(T_world_base)
        people = [
            {
                "name": p.name,
                "dark_clothing": p.dark_clothing,
                "parts": [part.ground_truth(T_base_world) for part in p.parts(t)],
            }
            for p in self.scene.people
        ]
        bag.write_json(GT_PEOPLE_TOPIC, t, {"stamp": t, "T_world_base": T_world_base.tolist(), "people": people})
        objects = [obj.ground_truth(T_base_world) for obj in self.scene.static]
        bag.write_json(GT_STATIC_TOPIC, t, {"stamp": t, "T_world_base": T_world_base.tolist(), "objects": objects})
        count(GT_PEOPLE_TOPIC)
        count(GT_STATIC_TOPIC)


class _Bar(Protocol):
    """What `run` uses of a tqdm progress bar."""

    def update(self, n: int) -> object: ...

    def close(self) -> None: ...


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, enabled: bool) -> _Bar:
    if not enabled or not sys.stderr.isatty():
        return _NoBar()
    from tqdm import tqdm

    bar: _Bar = tqdm(total=total, unit="msg", desc="simulate", file=sys.stderr)  # tqdm is untyped
    return bar


def simulate(
    scene_path: str | Path | None = None,
    out: str | Path = "sim.bag",
    progress: bool = True,
    duration: float | None = None,
    noise: bool | None = None,
    setup: Setup | None = None,
) -> SimulationSummary:
    """Simulates a scene file (None: the built-in default scene) and writes a ROS 2 bag (MCAP)
    to `out` (a folder that must not exist). `duration` [s] and `noise` override the scene's;
    `setup` (a closerange.setup.Setup) overrides the scene's setup file."""
    scene = load_scene(scene_path if scene_path is not None else default_scene_path())
    if duration is not None:
        if not duration > 0:
            raise CloserangeError(f"simulate: duration must be > 0, got {duration}")
        scene.duration = float(duration)
    if noise is not None:
        scene.noise.enabled = bool(noise)
    return Simulator(scene, setup).run(out, progress=progress)

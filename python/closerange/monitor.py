"""The pipeline as a Python object: setup in, sensor data and joint states in, one fused frame
out per `update(stamp)` (SPEC §1, §1.9). `closerange run` and `closerange demo` use it.

    monitor = Monitor(load_setup("setup.yaml"))
    monitor.add_joint_state(stamp, names, positions)
    monitor.add_sensor_data("kinect_left", stamp, depth_image)
    result = monitor.update(stamp)      # FrameResult: record(), write_octree(), masks, timings

Sensor data are converted when they arrive (a bad single message raises MessageRejected at
once) and handed to the C++ pipeline at the next `update`, with the joint state interpolated
at their capture time.

With `topics.odometry`, `add_odometry(stamp, bags.OdometryMsg)` feeds an `OdometryHistory`;
each `update` places every sensor's newest frame in the current B by T_B(t)←B(t_i) and adds the
platform's possible motion in the odometry gaps to that sensor's margin (SPEC §1.10). Every
`update` also passes the joint state's age (t − the newest joint state's stamp): above
`robot.joint_state_timeout` the frame reports it and its speed factor is 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias, cast

import numpy as np
import numpy.typing as npt

from closerange import _core
from closerange.errors import CloserangeError, MessageRejected
from closerange.joint_history import JointHistory
from closerange.odometry import OdometryHistory
from closerange.setup import AnySensorSetup, DepthCameraSetup, LaserScannerSetup, LidarSetup, Setup

if TYPE_CHECKING:
    from closerange import bags

#: Over how long a stretch of joint states the joint velocities are estimated [s].
VELOCITY_WINDOW = 0.05
#: CameraInfo intrinsics that differ from the setup by more than this are warned about [px].
INTRINSICS_TOLERANCE = 1e-3
#: LaserScan geometry that differs from the setup by more than this is rejected [rad].
ANGLE_TOLERANCE = 1e-5
#: Largest image row (step) the C++ conversion takes [bytes]: its int.
MAX_STEP = 2**31 - 1


SensorModel: TypeAlias = "_core.DepthCamera | _core.LaserScanner | _core.Lidar"


def sensor_model(sensor: AnySensorSetup) -> SensorModel:
    """The C++ projection model of a sensor of the setup."""
    if isinstance(sensor, DepthCameraSetup):
        return _core.DepthCamera(
            sensor.width, sensor.height, sensor.fx, sensor.fy, sensor.cx, sensor.cy, sensor.range_min, sensor.range_max
        )
    if isinstance(sensor, LaserScannerSetup):
        return _core.LaserScanner(
            sensor.angle_min_rad, sensor.angle_increment_rad, sensor.count, sensor.range_min, sensor.range_max
        )
    if isinstance(sensor, LidarSetup):
        return _core.Lidar(
            sensor.azimuth_min_rad,
            sensor.azimuth_increment_rad,
            sensor.azimuth_count,
            sensor.elevation_min_rad,
            sensor.elevation_increment_rad,
            sensor.elevation_count,
            sensor.range_min,
            sensor.range_max,
        )
    raise TypeError(f"unknown sensor setup {type(sensor).__name__}")  # pragma: no cover


def pipeline_config(
    setup: Setup,
    *,
    threads: int = 1,
    method: str = "projection",
    reach_slack: float | None = None,
    background_sweep: bool = True,
) -> _core.PipelineConfig:
    """The C++ pipeline configuration of a setup.

    reach_slack [s]: C(t) is swept with the horizon T + reach_slack and reused for the joint states
    the robot can move to within that time (conservative; 0 = a fresh sweep at every frame; None =
    the pipeline's default, PipelineConfig.reach_slack).
    background_sweep: the next sweep of C(t) runs on a thread of its own, beside the frames (the
    frames are the same either way; False: the frame that needs it sweeps)."""
    config = _core.PipelineConfig()
    robot = setup.robot
    config.robot.urdf = str(robot.urdf)
    config.robot.package_paths = {name: str(folder) for name, folder in robot.package_paths.items()}
    config.robot.base_frame = robot.base_frame
    if robot.platform is not None:
        p = robot.platform
        config.robot.platform = _core.PlatformConfig(p.max_velocity_x, p.max_velocity_y, p.max_velocity_yaw)
    config.robot.joint_velocity = dict(robot.joint_velocity)
    config.padding = robot.padding
    config.sample_spacing = robot.sample_spacing
    config.horizon = setup.close_range.horizon
    config.resolution = setup.close_range.resolution
    config.bounds = _core.Box(
        np.asarray(setup.close_range.bounds_min, float), np.asarray(setup.close_range.bounds_max, float)
    )
    if setup.floor is not None:
        config.floor = _core.Floor(setup.floor.z, setup.floor.margin)
    config.free_space = _core.FreeSpace[setup.fusion.free_space]
    config.method = _core.Method[method]
    config.threads = threads
    if reach_slack is not None:
        config.reach_slack = reach_slack
    config.background_sweep = background_sweep
    config.joint_state_timeout = robot.joint_state_timeout
    separation = config.separation
    separation.human_speed = setup.separation.human_speed
    separation.reaction_time = setup.separation.reaction_time
    separation.stopping_time = setup.separation.stopping_time
    config.separation = separation
    config.unseen = _core.Unseen[setup.separation.unseen]
    config.sensors = [
        _core.Sensor(
            sensor.name,
            sensor_model(sensor),
            sensor.frame,
            np.asarray(sensor.T_frame_sensor, float),
            _core.InvalidPolicy[sensor.invalid],
            _core.NoiseModel(n.s0, n.s1, n.s2, n.k),
            sensor.timeout,
        )
        for sensor in setup.sensors
        for n in (sensor.noise,)
    ]
    return config


class FrameResult:
    """One fused frame: what results.jsonl records, the octrees, and the sets as arrays."""

    def __init__(
        self,
        pipeline: _core.Pipeline,
        raw: _core.FrameResult,
        T_odom_base: np.ndarray | None = None,
        monitor: Monitor | None = None,
    ):
        self._pipeline = pipeline
        self.raw = raw
        #: (4, 4) the platform's pose in the odometry frame at the stamp (nearest message outside
        #: them), or None without odometry
        self.T_odom_base = T_odom_base
        self._monitor = monitor
        # which frame each sensor contributed, for sensor_sets' cache (see Monitor(keep_sensor_sets=))
        self._generations = tuple(monitor._generation) if monitor is not None else ()
        self._models = tuple(monitor._models) if monitor is not None else ()
        #: sensors whose frame was self-filtered anew at this update (a new frame or new intrinsics),
        #: and sensors whose sets were classified anew (that, or C(t) swept anew, or the frame moved in B)
        self.sensors_filtered, self.sensors_classified = monitor._work if monitor is not None else (0, 0)

    def sensor_sets(self, sensor: int) -> dict[str, np.ndarray] | None:
        """Sensor `sensor`'s sets of the frame it contributed — {"P", "O", "R", "U", "F", "V"}, each a
        (nz, ny, nx) bool array over the whole box, classified from the same self-filtered rays, pose,
        model and options as the pipeline's (each cell is classified on its own: inside C(t) they are
        the pipeline's sets) — or None when the sensor has no frame yet. Stale or not: the caller
        decides (`raw.stale_sensors`; fusion leaves stale sensors out). Needs
        Monitor(keep_sensor_sets=True); computed once per sensor frame, read-only arrays."""
        if self._monitor is None or not self._monitor.keep_sensor_sets:
            raise CloserangeError("sensor_sets: the monitor was built without keep_sensor_sets=True")
        return self._monitor._sensor_sets(self, sensor)

    @property
    def stamp(self) -> float:
        return self.raw.stamp

    @property
    def link_names(self) -> list[str]:
        return list(self._pipeline.link_names)

    @property
    def timings_ms(self) -> dict[str, float]:
        return self.raw.timings_ms

    def record(self) -> dict[str, Any]:
        """The results.jsonl object of SPEC §3.2 (without `frame`), plain JSON types."""
        r = self.raw
        names = self._pipeline.link_names
        per_link = {names[i]: (None if d is None else round(d, 6)) for i, d, _ in r.link_distances if d is not None}
        separation = r.separation
        data_age = {name: round(age, 6) for name, age in r.data_age.items()}
        return {
            "stamp": r.stamp,
            "min_distance": _num(r.min_distance),
            "min_distance_bound": _num(r.min_distance_bound),
            "robot_point": _vec(r.robot_point),
            "obstacle_point": _vec(r.obstacle_point),
            "link": r.link,
            "link_distances": per_link,
            "obstacle_voxels": r.obstacle_voxels,
            "measured_voxels": r.measured_voxels,
            "free_voxels": r.free_voxels,
            "reachable_voxels": r.reachable_voxels,
            "unknown_voxels": r.unknown_voxels,
            "stale_sensors": list(r.stale_sensors),
            "data_age": data_age,
            "joint_state_age": round(r.joint_state_age, 6),
            "joint_state_stale": bool(r.joint_state_stale),
            "min_distance_now": _num(r.min_distance_now),
            "age_margin": round(r.age_margin, 6) if math.isfinite(r.age_margin) else None,
            "min_distance_unseen_bound": _num(r.min_distance_unseen_bound),
            "robot_speed": round(r.robot_speed, 6),
            "protective_distance": round(separation["protective_distance"], 6),
            "speed_factor": round(separation["speed_factor"], 6),
            "timings_ms": dict(r.timings_ms),
            # which stages did work with new data (for per-stage statistics over those frames)
            "reach_swept": bool(r.reach_swept),
            "reach_background": bool(r.reach_background),
            "sensors_filtered": self.sensors_filtered,
            "sensors_classified": self.sensors_classified,
        }

    def write_octree(self, path: str | Path) -> None:
        """The obstacle octree (occupied = O(t), free = F(t)) as `path`, and its measured part
        M(t) = C(t) ∩ ∪ P_i as `<stem>.measured.bt` beside it."""
        path = Path(path)
        self.raw.write_octree(str(path))
        self._pipeline.write_measured(self.raw, str(path.with_name(path.stem + ".measured.bt")))

    def write_reach(self, path: str | Path) -> None:
        """C(t) as occupied cells of a .bt."""
        self._pipeline.write_reach(self.raw, str(path))

    def obstacle_mask(self) -> np.ndarray:
        """O(t), (nz, ny, nx) bool on the lattice."""
        return self._pipeline.mask(self.raw, "obstacle")

    def measured_mask(self) -> np.ndarray:
        return self._pipeline.mask(self.raw, "measured")

    def free_mask(self) -> np.ndarray:
        return self._pipeline.mask(self.raw, "free")

    def reachable_mask(self) -> np.ndarray:
        return self._pipeline.mask(self.raw, "reachable")

    def min_time(self) -> np.ndarray:
        return self._pipeline.min_time(self.raw)

    def obstacle_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """((M, 3) measured, (K, 3) occluded) obstacle voxel centres in B [m]."""
        return self._pipeline.obstacle_centres(self.raw)

    def free_centres(self) -> np.ndarray:
        return self._pipeline.free_centres(self.raw)

    def reachable_centres(self) -> np.ndarray:
        return self._pipeline.reachable_centres(self.raw)

    def robot_meshes(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return self._pipeline.robot_meshes(self.raw)

    def sensor_rays(self, sensor: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """((H, W) float32 range [m], (H, W) uint8 labels, (4, 4) T_base_sensor) of the self-filtered
        frame sensor `sensor` contributed (what its sets were computed from), or None."""
        rays = self._pipeline.sensor_rays(self.raw, sensor)
        return None if rays is None else cast(tuple[np.ndarray, np.ndarray, np.ndarray], rays)

    def sensors_in_reach(self) -> tuple[list[bool], np.ndarray, np.ndarray]:
        """The pipeline's own per-sensor sets of this frame on the cells of C(t) (`np.flatnonzero` of
        `reachable_mask()`, n of them): ([S] whether each sensor contributed sets — a frame, not stale;
        (k, n) bool, P_i ∪ O_i ∪ F_i of each of the k contributing sensors in setup order; (n,) bool, in
        R_i of some contributing sensor). Needs Monitor(coverage_sets=True)."""
        if self._monitor is None or not self._monitor.coverage_sets:
            raise CloserangeError("sensors_in_reach: the monitor was built without coverage_sets=True")
        present, observed, robot = self._pipeline.sensors_in_reach(self.raw)
        return list(present), np.asarray(observed), np.asarray(robot)

    def sensor_points(self, sensor: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """((N, 3) points in B, (N,) uint8 labels 0 none 1 obstacle 2 robot 3 floor, (4, 4) T_base_sensor)."""
        return self._pipeline.sensor_points(self.raw, sensor)


@dataclass
class _Pending:
    stamp: float
    kind: str
    payload: tuple[Any, ...]


class Monitor:
    """The pipeline of SPEC §1 over a stream of joint states and sensor messages."""

    def __init__(
        self,
        setup: Setup,
        *,
        threads: int = 1,
        method: str = "projection",
        reach_slack: float | None = None,
        keep_sensor_sets: bool = False,
        coverage_sets: bool = False,
        sets_only: bool = False,
        background_sweep: bool = True,
    ):
        """keep_sensor_sets: FrameResult.sensor_sets(i) gives each sensor's P, O, R, U, F, V (the
        pipeline itself keeps only P, O, F, within C(t)); off, a run costs nothing extra.
        coverage_sets: the pipeline classifies every per-sensor set (R too) and FrameResult.sensors_in_reach
        hands them out within C(t) (`closerange coverage`); the fused results are the same.
        sets_only: no obstacle octree, minimum distance or separation (PipelineConfig.octree_and_distance off:
        write_octree raises, the distances are None, the speed factor 0), the same sets and C(t), for a caller
        that reads only those (`closerange coverage`).
        background_sweep: see `pipeline_config` (the same frames either way)."""
        self.setup = setup
        self.method = method
        self.keep_sensor_sets = keep_sensor_sets
        self.coverage_sets = coverage_sets
        try:
            config = pipeline_config(
                setup, threads=threads, method=method, reach_slack=reach_slack, background_sweep=background_sweep
            )
            config.all_sensor_sets = coverage_sets
            config.octree_and_distance = not sets_only
            self.pipeline = _core.Pipeline(config)
        except (ValueError, RuntimeError) as err:
            raise CloserangeError(f"{setup.path or 'setup'}: {err}") from None
        self.lattice = self.pipeline.lattice
        self.joint_names = list(self.pipeline.joint_names)
        self._history = JointHistory(self.joint_names)
        self._sensor = {s.name: (i, s) for i, s in enumerate(setup.sensors)}
        self._pending: dict[int, _Pending] = {}
        self._frame_stamp: dict[int, float] = {}  # sensor index -> capture stamp of its newest frame
        self.odometry: OdometryHistory | None = None
        if setup.topics.odometry is not None:
            self.odometry = OdometryHistory(
                setup.robot.platform, box_radius_xy(setup), max_gap=setup.robot.joint_state_timeout
            )
        self._odometry_missing = False
        self._camera_info: dict[int, tuple[float, float, float, float]] = {}
        self.warnings: list[str] = []
        if self.odometry is not None and setup.robot.platform is None:
            self.warnings.append(
                f"topics.odometry {setup.topics.odometry} without robot.platform: sensor frames are placed by "
                "odometry, but C(t) holds no motion of the base, and nothing bounds it where no two odometry "
                "messages bracket a stamp (min_distance_now is 0 there)"
            )
        # per sensor: how many frames (or calibrations) it was given, and its current model
        self._generation = [0] * len(setup.sensors)
        self._models = [sensor_model(s) for s in setup.sensors]
        self._sets_cache: dict[int, tuple[tuple[int, bytes | None], dict[str, npt.NDArray[np.bool_]] | None]] = {}
        # per sensor at the last update: its generation and T_base_sensor (see _count_work)
        self._last_generation = [0] * len(setup.sensors)
        self._last_pose: list[np.ndarray | None] = [None] * len(setup.sensors)
        self._work = (0, 0)

    def classify_rays(
        self,
        result: FrameResult,
        index: int,
        rays: tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8], npt.NDArray[np.float64]],
        restrict_to: npt.NDArray[np.bool_] | None = None,
    ) -> _core.SensorSets:
        """Sensor `index`'s sets of `result`'s frame from its self-filtered `rays` (`sensor_rays`),
        with the pipeline's model, noise, policies and method, within `restrict_to` (None: the box)."""
        range_image, labels, T_base_sensor = rays
        s = self.setup.sensors[index]
        n = s.noise
        return _core.classify(
            self.lattice,
            result._models[index],
            T_base_sensor,
            range_image,
            labels,
            _core.InvalidPolicy[s.invalid],
            (n.s0, n.s1, n.s2, n.k),
            _core.FreeSpace[self.setup.fusion.free_space],
            _core.Method[self.method],
            restrict_to=restrict_to,
        )

    def _sensor_sets(self, result: FrameResult, index: int) -> dict[str, npt.NDArray[np.bool_]] | None:
        rays = result.sensor_rays(index)
        # the frame, and where odometry placed it in this frame's B (it moves with the platform)
        key = (result._generations[index], None if rays is None else rays[2].tobytes())
        cached = self._sets_cache.get(index)
        if cached is not None and cached[0] == key:
            return cached[1]
        sets: dict[str, npt.NDArray[np.bool_]] | None = None
        if rays is not None:
            computed = self.classify_rays(result, index, rays)
            sets = {}
            for name in ("P", "O", "R", "U", "F", "V"):
                mask = np.asarray(getattr(computed, name), dtype=np.bool_)
                mask.flags.writeable = False
                sets[name] = mask
        self._sets_cache[index] = (key, sets)
        return sets

    def take_warnings(self) -> list[str]:
        out, self.warnings = self.warnings, []
        return out

    def add_joint_state(self, stamp: float, names: list[str], positions: npt.ArrayLike) -> None:
        try:
            self._history.add(stamp, list(names), np.asarray(positions, float))
        except ValueError as err:
            raise MessageRejected(f"joint state: {err}") from None

    def add_odometry(self, stamp: float, odometry: bags.OdometryMsg) -> None:
        """Takes one nav_msgs/Odometry (`bags.OdometryMsg`); raises MessageRejected for a bad one."""
        if self.odometry is None:
            raise CloserangeError("odometry: the setup has no topics.odometry")
        base = self.setup.robot.base_frame
        if odometry.child_frame_id and odometry.child_frame_id != base:
            raise MessageRejected(f"odometry: pose of {odometry.child_frame_id!r}, the setup's base_frame is {base!r}")
        try:
            warning = self.odometry.add(stamp, odometry.T_odom_base)
        except ValueError as err:
            raise MessageRejected(f"odometry: {err}") from None
        if warning:
            self.warnings.append(warning)
        self._odometry_missing = False

    def add_sensor_data(self, sensor: str, stamp: float, data: object) -> None:
        """Takes one message of a configured sensor; raises MessageRejected for a bad one."""
        from closerange import bags

        if sensor not in self._sensor:
            raise CloserangeError(f"unknown sensor {sensor!r}")
        index, setup = self._sensor[sensor]
        if isinstance(data, bags.CameraInfoMsg):
            self._camera_info_message(index, setup, data)
            return
        if isinstance(data, bags.DepthImage):
            if not isinstance(setup, DepthCameraSetup):
                raise MessageRejected(f"{sensor}: an Image on a {setup.kind}")
            if data.width != setup.width or data.height != setup.height:
                raise MessageRejected(
                    f"{sensor}: image is {data.width}x{data.height}, the setup says {setup.width}x{setup.height}"
                )
            if not 0 <= int(data.step) <= MAX_STEP:  # ROS's uint32 can say more than a row can hold here
                raise MessageRejected(f"{sensor}: image step {int(data.step)} bytes is out of range (0 to {MAX_STEP})")
            payload = (
                data.width,
                data.height,
                data.encoding,
                bool(data.is_bigendian),
                int(data.step),
                bytes(data.data),
            )
            self._check_conversion(index, "depth", payload)
            self._pending[index] = _Pending(stamp, "depth", payload)
        elif isinstance(data, bags.LaserScanMsg):
            if not isinstance(setup, LaserScannerSetup):
                raise MessageRejected(f"{sensor}: a LaserScan on a {setup.kind}")
            ranges = np.ascontiguousarray(data.ranges, dtype=np.float32)
            if len(ranges) != setup.count:
                raise MessageRejected(f"{sensor}: scan has {len(ranges)} beams, the setup says {setup.count}")
            if (
                abs(data.angle_min - setup.angle_min_rad) > ANGLE_TOLERANCE
                or abs(data.angle_increment - setup.angle_increment_rad) > ANGLE_TOLERANCE
            ):
                raise MessageRejected(
                    f"{sensor}: scan angles (min {data.angle_min:.6f}, increment "
                    f"{data.angle_increment:.6f} rad) differ from the setup "
                    f"({setup.angle_min_rad:.6f}, {setup.angle_increment_rad:.6f})"
                )
            self._pending[index] = _Pending(stamp, "scan", (ranges,))
        elif isinstance(data, bags.PointCloudMsg):
            if not isinstance(setup, LidarSetup):
                raise MessageRejected(f"{sensor}: a PointCloud2 on a {setup.kind}")
            points = np.ascontiguousarray(data.points, dtype=np.float64).reshape(-1, 3)
            self._pending[index] = _Pending(stamp, "cloud", (points,))
        else:
            raise MessageRejected(f"{sensor}: unsupported message {type(data).__name__}")

    def _check_conversion(self, index: int, kind: str, payload: tuple[Any, ...]) -> None:
        """Converts once now so that a bad message is rejected when it arrives, not at update."""
        model = sensor_model(self.setup.sensors[index])
        assert isinstance(model, _core.DepthCamera)
        try:
            _core.depth_image_to_range(model, *payload)
        except ValueError as err:
            raise MessageRejected(f"{self.setup.sensors[index].name}: {err}") from None

    def _camera_info_message(self, index: int, setup: AnySensorSetup, info: Any) -> None:
        if not isinstance(setup, DepthCameraSetup):
            raise MessageRejected(f"{setup.name}: a CameraInfo on a {setup.kind}")
        K = np.asarray(info.K, float).reshape(3, 3)
        fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
        if not all(math.isfinite(v) for v in (fx, fy, cx, cy)) or fx <= 0 or fy <= 0:
            raise MessageRejected(f"{setup.name}: camera info has no usable intrinsics (K = {K.ravel().tolist()})")
        if (info.width, info.height) != (setup.width, setup.height):
            raise MessageRejected(
                f"{setup.name}: camera info is {info.width}x{info.height}, the setup says {setup.width}x{setup.height}"
            )
        values = (float(fx), float(fy), float(cx), float(cy))
        if self._camera_info.get(index) == values:
            return
        self._camera_info[index] = values
        ours = (setup.fx, setup.fy, setup.cx, setup.cy)
        if max(abs(a - b) for a, b in zip(values, ours)) > INTRINSICS_TOLERANCE:
            self.warnings.append(
                f"{setup.name}: camera info (fx, fy, cx, cy) = ({fx:.3f}, {fy:.3f}, {cx:.3f}, {cy:.3f}) differs from the "
                f"setup ({ours[0]:.3f}, {ours[1]:.3f}, {ours[2]:.3f}, {ours[3]:.3f}); using the camera info"
            )
        camera = _core.DepthCamera(setup.width, setup.height, fx, fy, cx, cy, setup.range_min, setup.range_max)
        self.pipeline.set_camera_model(index, camera)
        self._models[index] = camera
        self._generation[index] += 1

    def _joint_velocity(self, stamp: float) -> np.ndarray:
        q1 = self._history.at(stamp)
        q0 = self._history.at(stamp - VELOCITY_WINDOW)
        q_dot = (q1 - q0) / VELOCITY_WINDOW
        return np.where(np.isfinite(q_dot), q_dot, 0.0)

    def update(self, stamp: float) -> FrameResult:
        """Fuses one frame at `stamp`; raises CloserangeError before any joint state."""
        if not len(self._history):
            raise CloserangeError("no joint state received yet")
        for index, pending in sorted(self._pending.items()):
            q_capture = self._history.at(pending.stamp)
            try:
                if pending.kind == "depth":
                    width, height, encoding, is_bigendian, step, data = pending.payload
                    self.pipeline.set_depth_image(
                        index, pending.stamp, width, height, encoding, is_bigendian, step, data, q_capture
                    )
                elif pending.kind == "scan":
                    self.pipeline.set_laser_scan(index, pending.stamp, pending.payload[0], q_capture)
                else:
                    self.pipeline.set_point_cloud(index, pending.stamp, pending.payload[0], q_capture)
            except ValueError as err:
                self.warnings.append(f"{self.setup.sensors[index].name}: frame at {pending.stamp:.6f} skipped: {err}")
                continue
            self._frame_stamp[index] = pending.stamp
            self._generation[index] += 1
        self._pending.clear()
        q = self._history.at(stamp)
        # the oldest joint's newest value counts: a joint left out of the messages ages (SPEC §3.1 timeout)
        known = self._history.known_stamp()
        assert known is not None  # at() refuses a stamp before the first joint state
        joint_state_age = max(0.0, stamp - known)
        transforms: list[np.ndarray] = []
        margins: list[float] = []
        if self.odometry is not None:
            self._check_odometry_gap(stamp)
            for index in range(len(self.setup.sensors)):
                captured = self._frame_stamp.get(index)
                T, margin = (np.eye(4), 0.0) if captured is None else self.odometry.motion(stamp, captured)
                transforms.append(T)
                margins.append(margin)
        try:
            raw = self.pipeline.update_moved(
                stamp, q, self._joint_velocity(stamp), joint_state_age, transforms, margins
            )
        except ValueError as err:
            raise CloserangeError(f"frame at {stamp:.6f}: {err}") from None
        self._work = self._count_work(raw)
        T_odom_base = None
        if self.odometry is not None and len(self.odometry):
            T_odom_base = self.odometry.pose(stamp)[0]
        return FrameResult(self.pipeline, raw, T_odom_base, self)

    def _count_work(self, raw: _core.FrameResult) -> tuple[int, int]:
        """(sensors self-filtered anew, sensors classified anew) at this update. The pipeline filters
        a frame once (new frame or new intrinsics: its generation changed) and classifies a sensor
        that is not stale when its frame is new, when C(t) was swept anew, or when its frame was
        moved in B (its T_base_sensor changed: the pipeline replaces it exactly then)."""
        stale = set(raw.stale_sensors)
        poses = raw.sensor_poses
        filtered = classified = 0
        for i, sensor in enumerate(self.setup.sensors):
            if i not in self._frame_stamp:
                continue
            new = self._generation[i] != self._last_generation[i]
            pose = np.asarray(poses[i], float)
            last = self._last_pose[i]
            moved = last is None or not np.array_equal(pose, last)
            filtered += new
            classified += sensor.name not in stale and (new or moved or bool(raw.reach_swept))
            self._last_generation[i], self._last_pose[i] = self._generation[i], pose
        return filtered, classified

    def _check_odometry_gap(self, stamp: float) -> None:
        if self.odometry is None:
            return
        latest = self.odometry.latest_stamp()
        gap = math.inf if latest is None else stamp - latest
        if gap > self.setup.robot.joint_state_timeout and not self._odometry_missing:
            self._odometry_missing = True
            since = "no odometry message yet" if latest is None else f"the newest odometry message is {gap:.3f} s old"
            self.warnings.append(
                f"frame at {stamp:.6f}: {since} (more than robot.joint_state_timeout "
                f"{self.setup.robot.joint_state_timeout:g} s); the platform's possible motion is "
                f"added to the margin"
            )


def box_radius_xy(setup: Setup) -> float:
    """ρ [m]: the farthest point of the (widened) map box from B's z axis (SPEC §1.10)."""
    c = setup.close_range
    lo = np.asarray(c.min_cell, float) * c.resolution
    hi = lo + np.asarray(c.dims, float) * c.resolution
    return float(max(math.hypot(x, y) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])))


def _num(value: float | None) -> float | None:
    return None if value is None else round(float(value), 6)


def _vec(value: npt.ArrayLike | None) -> list[float] | None:
    return None if value is None else [round(float(v), 6) for v in np.asarray(value, float)]

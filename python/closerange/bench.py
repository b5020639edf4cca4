"""`closerange bench`: the performance table of SPEC §4 on this machine.

Frames: a slice of the built-in default scene (SPEC §2: a person near the robot while the arm
works), rendered in memory by the simulator, every one of the four sensors (2 depth cameras
640 × 480 + 2 laser scanners) new at every frame stamp. Joint states at 100 Hz before each stamp.

Per resolution (0.10, 0.05, 0.02 m): a `Monitor` on the default setup with that resolution,
one thread, the process pinned to one core; `update` at each frame stamp; the median per stage
over the frames, the first frame discarded (warm-up). Stage times are the pipeline's own
(C++ steady_clock, FrameResult.timings_ms); message conversion in Python is not counted.

Beside it, on the same frames and in the same run, a `Monitor(method="traversal")` (per-ray
traversal with OctoMap's computeRayKeys); the two monitors take turns frame by frame, each going
first every other frame. Reported: the ratio of the sensor_sets medians (SPEC §4: ≥ 20×) and
whether the traversal's obstacle voxels are contained in ours. The per-sensor check (O_i of
each sensor) needs the per-sensor classify binding; until it is there the check runs on the
fused O(t) of both monitors (same C(t) in both, so O_i ⊆ O_i' implies it; not the converse),
and the table says which check ran.

Beside both, on the same frames: OctoMap's own `insertPointCloud` (C++, through a thin binding)
of each sensor's self-filtered obstacle and floor points inside the box, into a fresh tree per
sensor — what a user would pick instead (MoveIt's occupancy monitor) — and the ratios of its
median frame to our per-sensor sets and whole frame (median and worst).

Each resolution runs in a fresh subprocess pinned to one core (the frames handed over in a
temporary .npz, read one frame at a time), so its peak RSS after the projection monitor's first
frame is the peak memory of that pipeline (SPEC §4: under 300 MB at 0.02 m). Frames are fused
while a wall-time budget per resolution lasts (at least one), so a slow stage shortens the run
instead of stretching it; the table says how many frames each median is over.

Then, in the same process, two streams, each through a fresh projection monitor, every distinct
stamp a fused frame as `closerange run` fuses them (odometry, joint state, sensor data, update),
odometry (/odom, the simulator's exact pose) included:
- the stream: 2.5 s of the default scene as it is (the platform stands, the arm works) — SPEC §4's
  median frame;
- the moving stream: the same scene with every arm joint and the platform at their velocity
  limits (`moving_simulator`), so that the robot moves at every joint-state stamp and every frame
  has new sensor data or a moved robot — SPEC §4's right-hand column (the worst frame), with its
  own budget (MOVING_BUDGET, at most --budget); the table says how many frames were measured.
For both: p50, p95 and max per stage, reachability split into frames that swept C(t) anew and
frames that advanced it, and every frame's row in the JSON.
"""

from __future__ import annotations

import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from closerange.errors import CloserangeError

if TYPE_CHECKING:
    from closerange import bags
    from closerange.monitor import FrameResult, Monitor
    from closerange.setup import Setup
    from closerange.sim import Simulator
    from closerange.sim.simulator import SimulatedSensor

#: The bench's reports and rows: plain JSON objects (`format_report` documents their keys).
Report = dict[str, Any]


class _Bar(Protocol):
    """What the bench uses of a tqdm progress bar (or `_NoBar`)."""

    n: int

    def update(self, n: int = 1) -> object: ...

    def set_description(self, text: str) -> None: ...

    def close(self) -> None: ...


STAGES = ("reachability", "self_filter", "sensor_sets", "fusion", "octree", "distance", "total")
RESOLUTIONS = (0.10, 0.05, 0.02)
#: SPEC §4: median whole fused frame on one core [ms].
TARGET_MS = {0.10: 5.0, 0.05: 10.0, 0.02: 33.0}
#: SPEC §4: per-sensor sets at least this many times faster than per-ray traversal.
TARGET_RATIO = 20.0
#: Issue 10: OctoMap's insertPointCloud on the same frames against our per-sensor sets / whole frame.
TARGET_OCTOMAP_SETS, TARGET_OCTOMAP_FRAME = 50.0, 10.0
#: SPEC §4: peak memory at 0.02 m [MB].
TARGET_MEMORY_MB = 300.0
MEMORY_RESOLUTION = 0.02
#: SPEC §2, the paper's timings at 10 cm on a 2.8 GHz Core i7 quad-core [ms], per stage of ours:
#: self filter = URDF filter 40 per Kinect; sensor sets = occupied/occluded 80 per Kinect + 1 per
#: laser + robot occlusion 8 per Kinect; the paper has no separate octree stage.
PAPER_MS = {
    "reachability": 10.0,
    "self_filter": 2 * 40.0,
    "sensor_sets": 2 * 80.0 + 2 * 1.0 + 2 * 8.0,
    "fusion": 2.0,
    "octree": None,
    "distance": 13.0,
}
PAPER_MS["total"] = sum(v for v in PAPER_MS.values() if v is not None)
PAPER_NOTES = {
    "self_filter": "URDF filter 40 per Kinect",
    "sensor_sets": "occupied/occluded 80 per Kinect + 1 per laser, robot occlusion 8 per Kinect",
    "distance": "462 sample points",
    "total": "sum of the above; the paper: about 280 ms of stage time on four cores",
}
#: Frames are taken from this stretch of the default scene (the person is beside the robot
#: from 4 s and reaches for the arm from 5 s to 9 s) [s].
FRAME_START, FRAME_STEP = 4.5, 0.25
JOINT_RATE = 100.0  # Hz
JOINT_LEAD = 0.1  # s of joint states before each frame
DEFAULT_FRAMES, QUICK_FRAMES = 10, 2
#: The stream: the default scene's messages at their own rates from this time, for this long [s]
#: (joint states from JOINT_LEAD earlier), every distinct stamp a fused frame (SPEC §3.2).
STREAM_START = 4.0
DEFAULT_STREAM_SECONDS, QUICK_STREAM_SECONDS = 2.5, 0.2
#: Wall time per resolution after which no further frame is started [s] (at least one frame runs).
DEFAULT_BUDGET = 40.0
#: The moving stream (SPEC §4, right-hand column): the default scene from STREAM_START with every arm
#: joint and the platform at their velocity limits, for this long [s]; its own wall-time budget per
#: resolution [s] (at most `--budget`).
DEFAULT_MOVING_SECONDS, QUICK_MOVING_SECONDS = 2.5, 0.2
MOVING_BUDGET = 30.0
#: SPEC §4: every frame with new sensor data or a moved robot, the worst case (max) [ms].
MOVING_TARGET_MS = {0.10: 10.0, 0.05: 25.0, 0.02: 66.0}
MOVING_MOTION = (
    "each arm joint from its pose in the default scene at its maximum velocity, reversing at its "
    "position limits (directions alternating joint by joint); the platform at its maximum x, y and yaw "
    "velocities at once (a circle); people, objects and sensors as in the default scene"
)


@dataclass
class Frame:
    """One fused frame's input: all sensors captured at `stamp`."""

    stamp: float
    joint_stamps: np.ndarray  #: (K,) float64 [s], increasing, ≤ stamp
    joint_positions: np.ndarray  #: (K, J) float64 [rad or m], the simulator's joint order
    ranges: dict[str, np.ndarray] = field(
        default_factory=dict
    )  #: sensor -> (H, W) float32 depth or (K,) float32 ranges [m]


@dataclass
class StreamStep:
    """One distinct stamp of the stream: the joint state and the sensor frames stamped with it."""

    stamp: float
    q: np.ndarray | None = None  #: (J,) float64, the simulator's joint order; None: no joint state at this stamp
    ranges: dict[str, np.ndarray] = field(default_factory=dict)  #: as Frame.ranges
    odom: np.ndarray | None = None  #: (4, 4) T_odom←B of the platform (the simulator's /odom); None: no message


@dataclass
class FrameSet:
    frames: list[Frame]
    joint_names: list[str]
    sample_points: int  #: robot surface sample points at the setup's spacing (first frame)
    simulate_seconds: float
    stream: list[StreamStep] = field(default_factory=list)
    moving: list[StreamStep] = field(default_factory=list)  #: the moving stream (`simulate_moving_stream`)


# ---------------------------------------------------------------- frames


def frame_stamps(count: int) -> list[float]:
    return [round(FRAME_START + k * FRAME_STEP, 9) for k in range(count)]


def simulate_frames(count: int, progress: _Bar | None = None) -> FrameSet:
    """Renders `count` frames of the default scene with all sensors at each stamp."""
    from closerange.sim import Simulator, default_scene_path, load_scene

    started = time.perf_counter()
    sim = Simulator(load_scene(default_scene_path()))
    names = sim.joint_names
    frames = []
    previous = -1.0
    for stamp in frame_stamps(count):
        t0 = max(previous + 1.0 / JOINT_RATE, stamp - JOINT_LEAD)
        joint_stamps = np.round(np.arange(t0, stamp + 1e-9, 1.0 / JOINT_RATE), 9)
        if joint_stamps[-1] < stamp:
            joint_stamps = np.append(joint_stamps, stamp)
        positions = np.array([sim.scene.joints.positions(names, float(t)) for t in joint_stamps], float)
        frame = Frame(stamp, joint_stamps, positions)
        state, world = sim.robot_state(stamp), sim.world_meshes(stamp)
        for sensor in sim.sensors:
            frame.ranges[sensor.name] = _range_value(sensor, sim.render_sensor(sensor, stamp, state, world)[0])
        frames.append(frame)
        previous = stamp
        if progress is not None:
            progress.update(1)
    points, _ = sim.robot.sample_points_base(sim.robot_state(frames[0].stamp), sim.setup.robot.sample_spacing)
    return FrameSet(frames, list(names), int(len(points)), time.perf_counter() - started)


def _range_value(sensor: SimulatedSensor, value: np.ndarray) -> np.ndarray:
    if sensor.kind == "depth_camera":
        return value.astype(np.float32)
    if sensor.kind == "laser_scanner":
        return np.where(np.isfinite(value), value, np.inf).reshape(-1).astype(np.float32)
    raise CloserangeError(f"bench: sensor {sensor.name}: only depth cameras and laser scanners are benchmarked")


def _stamps(rate: float, start: float, end: float) -> list[float]:
    """k / rate for the whole k with start <= k / rate < end, rounded to the nanosecond."""
    first, last = math.ceil(start * rate - 1e-9), math.ceil(end * rate - 1e-9)
    return [round(k / rate, 9) for k in range(first, last)]


def simulate_stream(seconds: float, sim: Simulator | None = None) -> list[StreamStep]:
    """The default scene's messages (or `sim`'s scene's) from STREAM_START for `seconds` at the
    scene's rates (joint states and, as the simulator writes them, odometry from JOINT_LEAD
    before), merged by stamp."""
    from closerange.sim import Simulator, default_scene_path, load_scene

    sim = Simulator(load_scene(default_scene_path())) if sim is None else sim
    names = sim.joint_names
    end = STREAM_START + seconds
    steps: dict[float, StreamStep] = {}
    for t in _stamps(sim.scene.joint_rate, STREAM_START - JOINT_LEAD, end):
        step = steps.setdefault(t, StreamStep(t))
        step.q = np.asarray(sim.scene.joints.positions(names, t), float)
        if sim.setup.robot.platform is not None:  # the simulator's odometry, at the joint-state stamps
            step.odom = np.asarray(sim.scene.platform.T_world_base(t), float)
    for sensor in sim.sensors:
        for t in _stamps(sensor.rate, STREAM_START, end):
            value = sim.render_sensor(sensor, t, sim.robot_state(t), sim.world_meshes(t))[0]
            steps.setdefault(t, StreamStep(t)).ranges[sensor.name] = _range_value(sensor, value)
    return [steps[t] for t in sorted(steps)]


def save_frames(frame_set: FrameSet, path: Path) -> None:
    arrays = {
        "joint_names": np.array(frame_set.joint_names),
        "count": np.array(len(frame_set.frames)),
        "sample_points": np.array(frame_set.sample_points),
    }
    for k, frame in enumerate(frame_set.frames):
        arrays[f"{k}/stamp"] = np.array(frame.stamp)
        arrays[f"{k}/joint_stamps"] = frame.joint_stamps
        arrays[f"{k}/joint_positions"] = frame.joint_positions
        for name, value in frame.ranges.items():
            arrays[f"{k}/ranges/{name}"] = value
    for name, stream in (("stream", frame_set.stream), ("moving", frame_set.moving)):
        arrays[f"{name}/count"] = np.array(len(stream))
        for k, step in enumerate(stream):
            arrays[f"{name}/{k}/stamp"] = np.array(step.stamp)
            if step.q is not None:
                arrays[f"{name}/{k}/q"] = step.q
            if step.odom is not None:
                arrays[f"{name}/{k}/odom"] = step.odom
            for sensor, value in step.ranges.items():
                arrays[f"{name}/{k}/ranges/{sensor}"] = value
    np.savez(path, **arrays)  # type: ignore[arg-type]  # numpy's stubs: **kwds collide with allow_pickle


def load_stream(npz: np.lib.npyio.NpzFile, name: str = "stream") -> list[StreamStep]:
    """The stream `name` ("stream" or "moving") of a file written by save_frames ([] when absent)."""
    if f"{name}/count" not in npz.files:
        return []
    files = set(npz.files)
    steps = []
    for k in range(int(npz[f"{name}/count"])):
        prefix = f"{name}/{k}/ranges/"
        q = npz[f"{name}/{k}/q"] if f"{name}/{k}/q" in files else None
        odom = npz[f"{name}/{k}/odom"] if f"{name}/{k}/odom" in files else None
        steps.append(
            StreamStep(
                float(npz[f"{name}/{k}/stamp"]),
                q,
                {key[len(prefix) :]: npz[key] for key in npz.files if key.startswith(prefix)},
                odom,
            )
        )
    return steps


# ---------------------------------------------------------------- the moving stream


class LimitSweep:
    """One joint at its velocity limit: from `start` at time `t0`, moving at `speed` in `direction`
    (±1) and reversing at `lower` and `upper` (a triangle wave between the position limits).
    Accelerations are ignored, as SPEC §1.2 ignores them: an admissible motion of C(t)'s model.
    Quacks like sim.motion.Sinusoid for the simulator's trajectory checks (peak_speed, offset ±
    amplitude = the range it covers)."""

    def __init__(self, lower: float, upper: float, speed: float, start: float, t0: float, direction: int = 1) -> None:
        if not (lower < upper and speed > 0 and lower <= start <= upper):
            raise CloserangeError(
                f"bench: a joint sweep needs lower < upper, speed > 0 and start within "
                f"[{lower:g}, {upper:g}] (got {start:g})"
            )
        self.lower, self.upper, self.speed, self.t0 = float(lower), float(upper), float(speed), float(t0)
        self._s0 = (start - lower) if direction > 0 else 2 * (upper - lower) - (start - lower)

    def _phase(self, t: float) -> tuple[float, float]:
        span = self.upper - self.lower
        return (self._s0 + self.speed * (t - self.t0)) % (2 * span), span

    def value(self, t: float) -> float:
        u, span = self._phase(t)
        return self.lower + (u if u <= span else 2 * span - u)

    def velocity(self, t: float) -> float:
        u, span = self._phase(t)
        return self.speed if u < span else -self.speed

    @property
    def peak_speed(self) -> float:
        return self.speed

    @property
    def offset(self) -> float:
        return 0.5 * (self.lower + self.upper)

    @property
    def amplitude(self) -> float:
        return 0.5 * (self.upper - self.lower)


class MaxVelocityPlatform:
    """The platform at its velocity limits: the constant twist (vx, vy, ω) in B from the pose
    (x0, y0, yaw0) in W at time t0 — it drives a circle of radius |v|/ω while it turns. The
    interface of sim.motion.PlatformTrajectory; `keyframes` are its poses sampled over
    [t_begin, t_end] for the simulator's floor extent."""

    def __init__(
        self,
        vx: float,
        vy: float,
        yaw_rate: float,
        pose0: tuple[float, float, float],
        t0: float,
        t_begin: float,
        t_end: float,
    ) -> None:
        from closerange.sim.motion import Keyframes

        self.v = (float(vx), float(vy), float(yaw_rate))
        self.pose0, self.t0 = tuple(float(x) for x in pose0), float(t0)
        times = np.linspace(t_begin, t_end, max(2, int(math.ceil((t_end - t_begin) / 0.05)) + 1))
        self.keyframes = Keyframes(times, [self.pose(t) for t in times])

    def pose(self, t: float) -> tuple[float, float, float]:
        vx, vy, w = self.v
        x0, y0, yaw0 = self.pose0
        tau = t - self.t0
        if abs(w) > 1e-12:
            a, b = math.sin(w * tau) / w, (1.0 - math.cos(w * tau)) / w
        else:
            a, b = tau, 0.0
        dx, dy = a * vx - b * vy, b * vx + a * vy  # ∫ R(ω s) v ds, in the frame of B at t0
        c, s = math.cos(yaw0), math.sin(yaw0)
        return x0 + c * dx - s * dy, y0 + s * dx + c * dy, yaw0 + w * tau

    def T_world_base(self, t: float) -> np.ndarray:
        from closerange.sim import geometry as geo

        return geo.planar_pose(*self.pose(t))

    def velocity_base(self, t: float) -> np.ndarray:
        return np.array(self.v)


def moving_simulator(seconds: float) -> Simulator:
    """The default scene with the arm and the platform at their velocity limits from
    STREAM_START − JOINT_LEAD: each arm joint from its pose in the default scene at that time at
    its maximum velocity (alternating directions joint by joint), reversing at its position
    limits; the platform from its pose then at its maximum x, y and yaw velocities at once. People,
    static objects, sensors and noise are the default scene's. Raises CloserangeError if a joint
    lacks finite limits or the setup has no platform."""
    from dataclasses import replace as dc_replace

    from closerange.sim import Simulator, default_scene_path, load_scene
    from closerange.sim.motion import JointTrajectory, Keyframes, PeriodicMotion

    base = Simulator(load_scene(default_scene_path()))
    scene, setup = base.scene, base.setup
    t0 = STREAM_START - JOINT_LEAD
    joints = {j.name: j for j in base.robot.joints}
    motions: dict[str, Keyframes | PeriodicMotion] = {}
    keys: dict[str, str] = {}
    for k, name in enumerate(base.joint_names):
        joint = joints[name]
        speed = setup.robot.joint_velocity.get(name, joint.max_velocity)
        if not all(math.isfinite(v) for v in (joint.lower, joint.upper, speed)):
            raise CloserangeError(f"bench: moving stream: joint {name} has no finite limits or velocity")
        start = float(np.clip(scene.joints.positions([name], t0)[0], joint.lower, joint.upper))
        motions[name] = LimitSweep(joint.lower, joint.upper, speed, start, t0, 1 if k % 2 == 0 else -1)
        keys[name] = f"bench moving stream: {name}"
    p = setup.robot.platform
    if p is None:
        raise CloserangeError("bench: moving stream: the default setup has no platform")
    platform = MaxVelocityPlatform(
        p.max_velocity_x, p.max_velocity_y, p.max_velocity_yaw, scene.platform.pose(t0), t0, t0, STREAM_START + seconds
    )
    moving = dc_replace(
        scene,
        joints=JointTrajectory(motions),
        joint_keys=keys,
        platform=platform,
        platform_key="bench moving stream: platform",
    )
    return Simulator(moving, setup)  # checks the joints against their position and velocity limits


def simulate_moving_stream(seconds: float) -> list[StreamStep]:
    """The moving stream's messages (`moving_simulator`), as `simulate_stream`."""
    return simulate_stream(seconds, moving_simulator(seconds))


def load_frame(npz: np.lib.npyio.NpzFile, k: int) -> Frame:
    prefix = f"{k}/ranges/"
    ranges = {key[len(prefix) :]: npz[key] for key in npz.files if key.startswith(prefix)}
    return Frame(float(npz[f"{k}/stamp"]), npz[f"{k}/joint_stamps"], npz[f"{k}/joint_positions"], ranges)


def messages(setup: Setup, ranges: dict[str, np.ndarray]) -> dict[str, bags.DepthImage | bags.LaserScanMsg]:
    """Sensor data (Frame.ranges) as closerange.bags messages, by sensor name."""
    from closerange.bags import DepthImage, LaserScanMsg
    from closerange.setup import DepthCameraSetup, LaserScannerSetup

    out: dict[str, DepthImage | LaserScanMsg] = {}
    for sensor in setup.sensors:
        if sensor.name not in ranges:
            continue
        value = ranges[sensor.name]
        if isinstance(sensor, DepthCameraSetup):  # sensor.kind == "depth_camera"
            data = np.ascontiguousarray(value, dtype="<f4")
            out[sensor.name] = DepthImage(
                sensor.width, sensor.height, "32FC1", False, 4 * sensor.width, data.tobytes(), sensor.name
            )
        else:
            assert isinstance(sensor, LaserScannerSetup)  # _range_value refuses lidars
            out[sensor.name] = LaserScanMsg(
                sensor.angle_min_rad,
                sensor.angle_max_rad,
                sensor.angle_increment_rad,
                sensor.range_min,
                sensor.range_max,
                value,
                sensor.name,
            )
    return out


def feed(monitor: Monitor, joint_names: list[str], frame: Frame, data: Mapping[str, object]) -> FrameResult:
    """Hands one frame to a monitor and fuses it; returns the FrameResult."""
    for t, q in zip(frame.joint_stamps, frame.joint_positions):
        monitor.add_joint_state(float(t), joint_names, q)
    for name, message in data.items():
        monitor.add_sensor_data(name, frame.stamp, message)
    result = monitor.update(frame.stamp)
    stale = list(result.raw.stale_sensors)
    if stale:
        raise CloserangeError(f"bench: frame at {frame.stamp:.3f} s: sensors {', '.join(stale)} are stale")
    return result


# ---------------------------------------------------------------- measuring


def setup_at(resolution: float) -> Setup:
    from closerange.setup import load_default_setup

    setup = load_default_setup()
    return replace(setup, close_range=replace(setup.close_range, resolution=resolution))


def pin_to_one_core() -> tuple[set[int], int]:
    """Pins this process to its first allowed core; returns (previous affinity, the core)."""
    allowed = os.sched_getaffinity(0)
    core = min(allowed)
    os.sched_setaffinity(0, {core})
    return allowed, core


def medians(timings: list[dict[str, float]]) -> dict[str, float]:
    """Median per stage [ms], the first frame (warm-up) discarded when there are two or more."""
    used = timings[1:] if len(timings) > 1 else timings
    return {stage: statistics.median(t[stage] for t in used) for stage in STAGES}


def sensor_containment(setup: Setup, monitor: Monitor, result: FrameResult) -> dict[str, int]:
    """Per sensor: voxels of the traversal's O_i missing from the projection's O_i, both computed
    from the rays the pipeline used (same self filter output, same C(t) restriction)."""
    import closerange as cr
    from closerange.monitor import sensor_model

    reachable = result.reachable_mask()
    missing = {}
    for index, sensor in enumerate(setup.sensors):
        rays = result.sensor_rays(index)
        if rays is None:
            continue
        range_image, labels, T_base_sensor = rays
        n = sensor.noise
        sets = {
            method: cr.classify(
                monitor.lattice,
                sensor_model(sensor),
                T_base_sensor,
                range_image,
                labels,
                invalid=cr.InvalidPolicy[sensor.invalid],
                noise=(n.s0, n.s1, n.s2, n.k),
                free_space=cr.FreeSpace[setup.fusion.free_space],
                method=cr.Method[method],
                restrict_to=reachable,
            )
            for method in ("projection", "traversal")
        }
        missing[sensor.name] = int(np.count_nonzero(sets["traversal"].O & ~sets["projection"].O))
    return missing


def octomap_frame_ms(setup: Setup, monitor: Monitor, result: FrameResult) -> tuple[float, int]:
    """OctoMap's own insertPointCloud (C++, a fresh OcTree at the lattice's resolution) of every sensor's
    self-filtered obstacle and floor points in the box, as the pipeline used them: thread CPU time [ms]
    summed over the sensors, and the points inserted."""
    from closerange import _core
    from closerange.monitor import sensor_model

    total, points = 0.0, 0
    for index, sensor in enumerate(setup.sensors):
        rays = result.sensor_rays(index)
        if rays is None:
            continue
        range_image, labels, T_base_sensor = rays
        model = sensor_model(sensor)
        start = time.thread_time()
        out = _core.octomap_insert_point_cloud(monitor.lattice, model, T_base_sensor, range_image, labels)
        total += (time.thread_time() - start) * 1e3
        points += out["points"]
    return total, points


def run_resolution(
    frames_file: Path,
    resolution: float,
    traversal: bool = True,
    budget: float = math.inf,
    progress: Callable[[int], object] | None = None,
) -> Report:
    """In this process (pinned to one core by the caller): the projection monitor, and the
    traversal monitor beside it, on the frames of `frames_file`, taking turns; medians, ratio,
    containment, peak memory.

    Frame 0 goes first through the projection monitor alone (the traversal monitor does not
    exist yet), so the peak RSS after it is the projection pipeline's own. Later frames are
    fused while `budget` [s] of wall time lasts (at least one frame).
    """
    from closerange.monitor import Monitor

    npz = np.load(frames_file)
    joint_names = [str(n) for n in npz["joint_names"]]
    count = int(npz["count"])
    setup = setup_at(resolution)
    memory = {"before_pipeline_mb": _maxrss_mb()}
    methods = ["projection"] + (["traversal"] if traversal else [])
    monitors = {"projection": Monitor(setup, threads=1)}
    memory["after_build_mb"] = _maxrss_mb()
    timings: dict[str, list[dict[str, float]]] = {m: [] for m in methods}
    cpu_ms: dict[str, list[float]] = {m: [] for m in methods}
    octomap_ms: list[float] = []
    octomap_points = 0
    containment: Report = {
        "frames": 0,
        "traversal_voxels": 0,
        "projection_voxels": 0,
        "missing_voxels": 0,
        "worst_frame_missing": 0,
        "per_sensor_missing": {},
    }
    started = time.perf_counter()
    used = 0
    for k in range(count):
        elapsed = time.perf_counter() - started
        if k > 0 and elapsed + elapsed / k > budget:
            break
        frame = load_frame(npz, k)
        data = messages(setup, frame.ranges)
        order = methods if k % 2 == 0 else methods[::-1]
        results = {}
        for method in order:
            if method not in monitors:
                monitors[method] = Monitor(setup, threads=1, method=method)
            cpu = time.process_time()
            results[method] = feed(monitors[method], joint_names, frame, data)
            cpu_ms[method].append((time.process_time() - cpu) * 1e3)
            timings[method].append(dict(results[method].timings_ms))
            if k == 0 and method == "projection":
                memory["projection_peak_mb"] = _maxrss_mb()
            if progress is not None:
                progress(1)
        ms, points = octomap_frame_ms(setup, monitors["projection"], results["projection"])  # every frame
        octomap_ms.append(ms)
        octomap_points += points
        if traversal:
            per_sensor = sensor_containment(setup, monitors["projection"], results["projection"])
            for name, missing_i in per_sensor.items():
                containment["per_sensor_missing"][name] = containment["per_sensor_missing"].get(name, 0) + missing_i
            ours, theirs = results["projection"].obstacle_mask(), results["traversal"].obstacle_mask()
            missing = int(np.count_nonzero(theirs & ~ours))
            containment["frames"] += 1
            containment["traversal_voxels"] += int(np.count_nonzero(theirs))
            containment["projection_voxels"] += int(np.count_nonzero(ours))
            containment["missing_voxels"] += missing
            containment["worst_frame_missing"] = max(containment["worst_frame_missing"], missing)
        used += 1
    memory["peak_mb"] = _maxrss_mb()
    out: Report = {
        "resolution": resolution,
        "lattice_dims": list(setup.close_range.dims),
        "frames": used,
        "medians_over": max(used - 1, 1),
        "projection_ms": medians(timings["projection"]),
        "projection_cpu_ms": statistics.median(cpu_ms["projection"][1:] or cpu_ms["projection"]),
        "frames_total_ms": {m: [t["total"] for t in timings[m]] for m in methods},
        "target_ms": TARGET_MS.get(resolution),
        "memory": memory,
    }
    out["meets_target"] = None if out["target_ms"] is None else out["projection_ms"]["total"] <= out["target_ms"]
    ours_sets = [t["sensor_sets"] for t in timings["projection"][1:] or timings["projection"]]
    ours_total = [t["total"] for t in timings["projection"][1:] or timings["projection"]]
    octomap_median = statistics.median(octomap_ms)
    out["octomap"] = {
        "median_ms": octomap_median,
        "max_ms": max(octomap_ms),
        "frames": len(octomap_ms),
        "points_per_frame": octomap_points / len(octomap_ms),
        "sets_max_ms": max(ours_sets),
        "total_max_ms": max(ours_total),
        "sets_ratio": octomap_median / out["projection_ms"]["sensor_sets"]
        if out["projection_ms"]["sensor_sets"] > 0
        else None,
        "frame_ratio": octomap_median / out["projection_ms"]["total"],
        "worst_frame_ratio": octomap_median / max(ours_total),
    }
    if traversal:
        out["traversal_ms"] = medians(timings["traversal"])
        ours, theirs = out["projection_ms"]["sensor_sets"], out["traversal_ms"]["sensor_sets"]
        out["ratio"] = theirs / ours if ours > 0 else None
        containment["check"] = "per sensor and fused"
        containment["contained"] = containment["missing_voxels"] == 0 and not any(
            containment["per_sensor_missing"].values()
        )
        out["containment"] = containment
    return out


def odometry_message(T_odom_base: np.ndarray, base_frame: str) -> bags.OdometryMsg:
    """A StreamStep's odometry pose as the bag reader hands it over (bags.OdometryMsg)."""
    from closerange import bags
    from closerange.bags.messages import _matrix_to_quaternion

    T = np.asarray(T_odom_base, np.float64)
    return bags.OdometryMsg(
        T, (float(T[0, 3]), float(T[1, 3]), float(T[2, 3])), _matrix_to_quaternion(T[:3, :3]), "odom", base_frame
    )


def fuse_stream(
    steps: list[StreamStep],
    joint_names: list[str],
    setup: Setup,
    budget: float = math.inf,
    background_sweep: bool = False,
    threads: int = 1,
) -> tuple[list[Report], int]:
    """Every distinct stamp of `steps` fused in order through a fresh projection monitor (`threads`
    sensor threads, one by default), as `closerange run` fuses them: odometry, then the joint state, then the sensor data
    of the stamp, then `update`; while `budget` [s] of wall time lasts (at least one reported
    frame). Returns (one row per frame from STREAM_START on — the lead-in of joint states warms the
    monitor up —, the number of such stamps in `steps`). A row: stamp, whether a joint state / odometry
    came with it, the C++ stage times, C(t) swept anew or advanced, |C(t)|, and how many sensors
    were self-filtered and classified anew (FrameResult.sensors_filtered / sensors_classified).
    background_sweep: as Monitor's; off by default, as the bench pins the process to one core, where a
    sweep thread would only take turns with the frames (the rows' results are the same either way)."""
    from closerange.monitor import Monitor

    monitor = Monitor(setup, threads=threads, background_sweep=background_sweep)
    base_frame = setup.robot.base_frame
    rows: list[Report] = []
    started = time.perf_counter()
    for step in steps:
        if rows and time.perf_counter() - started > budget:
            break
        if step.odom is not None and monitor.odometry is not None:
            monitor.add_odometry(step.stamp, odometry_message(step.odom, base_frame))
        if step.q is not None:
            monitor.add_joint_state(step.stamp, joint_names, step.q)
        for name, message in messages(setup, step.ranges).items():
            monitor.add_sensor_data(name, step.stamp, message)
        result = monitor.update(step.stamp)
        if step.stamp < STREAM_START - 1e-9:
            continue
        rows.append(
            {
                "stamp": step.stamp,
                "joint_state": step.q is not None,
                "odometry": step.odom is not None,
                "new_sensors": len(step.ranges),
                "timings_ms": dict(result.timings_ms),
                "reach_swept": bool(result.raw.reach_swept),
                "reach_background": bool(result.raw.reach_background),
                "reach_waited": bool(result.raw.reach_waited),
                "reachable_voxels": int(result.raw.reachable_voxels),
                "sensors_filtered": result.sensors_filtered,
                "sensors_classified": result.sensors_classified,
                "stale_sensors": list(result.raw.stale_sensors),
            }
        )
    return rows, sum(1 for s in steps if s.stamp >= STREAM_START - 1e-9)


def percentile(values: Iterable[float], q: float) -> float:
    """The q-th percentile by nearest rank, rounding up (so p95 is a value some frame took)."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, math.ceil(q / 100.0 * (len(ordered) - 1)))]


def spread(values: Iterable[float]) -> Report | None:
    """{"p50" (the median), "p95" (nearest rank, rounding up), "max", "frames"} of per-frame values
    [ms]; None when there are none."""
    values = list(values)
    if not values:
        return None
    return {"p50": statistics.median(values), "p95": percentile(values, 95), "max": max(values), "frames": len(values)}


def stream_stats(rows: list[Report]) -> Report:
    """Per stage p50 / p95 / max over all frames; reachability also over the frames that swept
    C(t) anew at their joint state, those where the next sweep (started at an earlier frame, on the
    sweep thread) took over, and those that advanced it; the whole frame also over the frames with a
    new sensor frame."""
    stats = {stage: spread(r["timings_ms"][stage] for r in rows) for stage in STAGES}
    background = [r.get("reach_background", False) for r in rows]
    stats["reachability_swept"] = spread(
        r["timings_ms"]["reachability"] for r, b in zip(rows, background) if r["reach_swept"] and not b
    )
    stats["reachability_taken_over"] = spread(r["timings_ms"]["reachability"] for r, b in zip(rows, background) if b)
    stats["reachability_advanced"] = spread(r["timings_ms"]["reachability"] for r in rows if not r["reach_swept"])
    stats["total_new_sensor_data"] = spread(r["timings_ms"]["total"] for r in rows if r["new_sensors"])
    return stats


def run_stream(npz: np.lib.npyio.NpzFile, resolution: float, budget: float = math.inf) -> Report | None:
    """The stream (the default scene as it is, odometry included) through a fresh projection
    monitor (`fuse_stream`); the median frame against SPEC §4's median target. None when the file
    holds no stream."""
    steps = load_stream(npz)
    if not steps:
        return None
    rows, of = fuse_stream(steps, [str(n) for n in npz["joint_names"]], setup_at(resolution), budget)
    median = {stage: statistics.median(r["timings_ms"][stage] for r in rows) for stage in STAGES}
    stats = stream_stats(rows)
    return {
        "frames": len(rows),
        "of": of,
        "median_ms": median,
        "stats_ms": stats,
        "total_p95_ms": stats["total"]["p95"],
        "total_max_ms": stats["total"]["max"],
        "swept_frames": sum(r["reach_swept"] for r in rows),
        "target_ms": TARGET_MS.get(resolution),
        "meets_target": (None if TARGET_MS.get(resolution) is None else median["total"] <= TARGET_MS[resolution]),
        "per_frame": rows,
    }


def run_moving(
    npz: np.lib.npyio.NpzFile,
    resolution: float,
    budget: float = MOVING_BUDGET,
    background_sweep: bool = False,
    threads: int = 1,
) -> Report | None:
    """The moving stream (`simulate_moving_stream`) through a fresh projection monitor
    (`fuse_stream`), while `budget` [s] lasts; every frame has new sensor data or a moved robot,
    so its slowest frame is checked against SPEC §4's right-hand target. None when the file holds
    no moving stream. background_sweep: the next sweep of C(t) on its own thread (give the process a
    second core for it), else in the frame that needs it (the same frames either way). threads: the
    monitor's sensor threads (sensors in parallel)."""
    steps = load_stream(npz, "moving")
    if not steps:
        return None
    rows, of = fuse_stream(
        steps,
        [str(n) for n in npz["joint_names"]],
        setup_at(resolution),
        budget,
        background_sweep=background_sweep,
        threads=threads,
    )
    stats = stream_stats(rows)
    target = MOVING_TARGET_MS.get(resolution)
    return {
        "frames": len(rows),
        "of": of,
        "stats_ms": stats,
        "target_max_ms": target,
        "meets_target": None if target is None else stats["total"]["max"] <= target,
        "frames_over_target": None if target is None else sum(r["timings_ms"]["total"] > target for r in rows),
        "swept_frames": sum(r["reach_swept"] for r in rows),
        "taken_over_frames": sum(r["reach_background"] for r in rows),
        "waited_frames": sum(r["reach_waited"] for r in rows),
        "background_sweep": background_sweep,
        "threads": threads,
        "joint_state_frames": sum(r["joint_state"] for r in rows),
        "new_sensor_frames": sum(bool(r["new_sensors"]) for r in rows),
        "reachable_voxels": spread(r["reachable_voxels"] for r in rows),
        "per_frame": rows,
    }


def run_subprocess(
    frames_file: Path,
    resolution: float,
    traversal: bool,
    budget: float,
    progress: Callable[[int], object] | None = None,
) -> Report:
    """`run_resolution` in a fresh process (`python -m closerange bench --internal-run`), pinned
    to one core; its progress lines on stderr advance `progress`."""
    env = dict(os.environ)
    package_root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = package_root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    cmd = [
        sys.executable,
        "-m",
        "closerange",
        "bench",
        "--internal-run",
        str(frames_file),
        "--only",
        repr(resolution),
        "--budget",
        repr(budget),
    ] + ([] if traversal else ["--no-traversal"])
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stdout is not None and proc.stderr is not None  # both are PIPE
    # stdout (the report, larger than a pipe holds) is drained beside stderr (the progress lines):
    # reading one to its end before the other would leave the child blocked writing.
    chunks: list[str] = []
    stdout_pipe = proc.stdout
    reader = threading.Thread(target=lambda: chunks.append(stdout_pipe.read()), daemon=True)
    reader.start()
    errors = []
    for line in proc.stderr:
        if line.startswith(PROGRESS_LINE):
            if progress is not None:
                progress(1)
        else:
            errors.append(line.rstrip())
    reader.join()
    stdout = "".join(chunks)
    if proc.wait() != 0:
        last = ([e for e in errors if e] or ["no output"])[-1]
        raise CloserangeError(f"bench: the run at {resolution:g} m failed: {last}")
    report: Report = json.loads(stdout.strip().splitlines()[-1])
    return report


PROGRESS_LINE = "closerange-bench-progress"


def internal_run(frames_file: Path, resolution: float, traversal: bool, budget: float) -> Report:
    """The body of the subprocess: pin, run, report progress on stderr."""
    allowed, core = pin_to_one_core()

    def tick(n: int) -> None:
        print(PROGRESS_LINE, file=sys.stderr, flush=True)

    out = run_resolution(frames_file, resolution, traversal, budget, tick)
    out["stream"] = run_stream(np.load(frames_file), resolution, budget)
    out["moving"] = run_moving(np.load(frames_file), resolution, min(budget, MOVING_BUDGET))
    # The same frames with the next sweep on a thread of its own, the process given a second core
    # for it (the frames' own work stays on one thread); none where only one core is allowed.
    # And with two sensor threads beside it (1- and 2-thread figures; SPEC §4's targets are for one core).
    out["moving_sweep_thread"] = out["moving_two_threads"] = None
    if len(allowed) >= 2:
        os.sched_setaffinity(0, {core, min(allowed - {core})})
        try:
            for key, threads in (("moving_sweep_thread", 1), ("moving_two_threads", 2)):
                out[key] = run_moving(
                    np.load(frames_file), resolution, min(budget, MOVING_BUDGET), background_sweep=True, threads=threads
                )
        finally:
            os.sched_setaffinity(0, {core})
    out["pinned_core"] = core
    return out


def _maxrss_mb() -> float:
    """Peak resident memory of this process [MB]: VmHWM of /proc/self/status (the high-water
    mark of this process image only; ru_maxrss would carry over the parent's from before exec),
    ru_maxrss where /proc is not there."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0  # kB
    except (OSError, ValueError, IndexError):
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def machine() -> Report:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "allowed_cores": len(os.sched_getaffinity(0)),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "date": time.strftime("%Y-%m-%d %H:%M:%S %z"),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


# ---------------------------------------------------------------- the whole bench


def run_bench(
    resolutions: Sequence[float] = RESOLUTIONS,
    frames: int = DEFAULT_FRAMES,
    traversal: bool = True,
    budget: float = DEFAULT_BUDGET,
    progress: bool = True,
    stream_seconds: float = DEFAULT_STREAM_SECONDS,
    moving_seconds: float = DEFAULT_MOVING_SECONDS,
) -> Report:
    """Everything `closerange bench` reports, as plain JSON types."""
    if frames < 1:
        raise CloserangeError("bench: --frames must be at least 1")
    if not (stream_seconds > 0 and moving_seconds > 0):
        raise CloserangeError("bench: the streams must last > 0 s")
    if not budget > 0:
        raise CloserangeError("bench: --budget must be > 0 s")
    info = machine()  # the load average before the bench adds its own
    per_frame = 2 if traversal else 1
    bar = _progress(frames + frames * per_frame * len(resolutions), progress)
    runs = []
    try:
        bar.set_description("simulate")
        frame_set = simulate_frames(frames, bar)
        bar.set_description("simulate stream")
        frame_set.stream = simulate_stream(stream_seconds)
        bar.set_description("simulate moving stream")
        frame_set.moving = simulate_moving_stream(moving_seconds)
        with tempfile.TemporaryDirectory(prefix="closerange-bench-") as tmp:
            path = Path(tmp) / "frames.npz"
            save_frames(frame_set, path)
            for r in resolutions:
                bar.set_description(f"{r:g} m")
                done_before = bar.n
                runs.append(run_subprocess(path, r, traversal, budget, bar.update))
                bar.update(frames * per_frame - (bar.n - done_before))  # the frames the budget left out
    finally:
        bar.close()
    info["pinned_core"] = runs[0]["pinned_core"] if runs else None
    finest = min(runs, key=lambda r: r["resolution"])
    memory = {
        "resolution": finest["resolution"],
        **finest["memory"],
        "target_mb": TARGET_MEMORY_MB,
        "meets_target": (
            finest["memory"]["projection_peak_mb"] < TARGET_MEMORY_MB
            if abs(finest["resolution"] - MEMORY_RESOLUTION) < 1e-12
            else None
        ),
    }
    return {
        "machine": info,
        "scenario": {
            "scene": "default",
            "frames": frames,
            "stamps": [f.stamp for f in frame_set.frames],
            "sensors": sorted(frame_set.frames[0].ranges),
            "sample_points": frame_set.sample_points,
            "simulate_seconds": round(frame_set.simulate_seconds, 2),
            "stream": {"start": STREAM_START, "seconds": stream_seconds, "stamps": len(frame_set.stream)},
            "moving": {
                "start": STREAM_START,
                "seconds": moving_seconds,
                "stamps": len(frame_set.moving),
                "budget_s": min(budget, MOVING_BUDGET),
                "motion": MOVING_MOTION,
            },
        },
        "threads": 1,
        "budget_s": budget,
        "stages": list(STAGES),
        "resolutions": {f"{r['resolution']:.2f}": r for r in runs},
        "paper_ms": PAPER_MS,
        "containment_check": "per sensor and fused" if traversal else None,
        "target_ratio": TARGET_RATIO,
        "memory": memory,
    }


def format_report(report: Report) -> str:
    m, s = report["machine"], report["scenario"]
    runs = list(report["resolutions"].values())
    lines = [
        f"closerange bench — {m['date']}",
        f"machine: {m['cpu']}, {m['cores']} cores ({m['allowed_cores']} allowed), each run in a fresh process "
        f"pinned to core {m.get('pinned_core')}, one thread; load average at start "
        f"{' '.join(f'{x:.2f}' for x in m['load_average'])}",
        f"frames: default scene, {s['frames']} at t = {s['stamps'][0]:.2f} … {s['stamps'][-1]:.2f} s, all of "
        f"{', '.join(s['sensors'])} new in each; {s['sample_points']} robot sample points",
        f"medians over the frames after the first (warm-up); frames fused while a {report['budget_s']:g} s budget "
        f"per resolution lasts (at least one)",
        "",
    ]
    head = f"{'stage [ms]':<16}" + "".join(f"{r['resolution']:>9.2f} m" for r in runs) + "   paper (10 cm, 4 cores)"
    lines += [head, "-" * len(head)]
    for stage in STAGES:
        name = "whole frame" if stage == "total" else stage
        row = f"{name:<16}" + "".join(f"{r['projection_ms'][stage]:>11.2f}" for r in runs)
        paper = report["paper_ms"].get(stage)
        note = PAPER_NOTES.get(stage)
        row += f"   {'—' if paper is None else f'{paper:g}'}" + (f" ({note})" if note else "")
        lines.append(row)
    lines.append(
        f"{'  process CPU':<16}"
        + "".join(f"{r['projection_cpu_ms']:>11.2f}" for r in runs)
        + "   (CPU time of the frame incl. Python; wall ≫ CPU: other load)"
    )
    lines.append(
        f"{'target':<16}"
        + "".join(f"{'≤ ' + format(r['target_ms'], 'g'):>11}" if r["target_ms"] else f"{'—':>11}" for r in runs)
        + "   (SPEC §4)"
    )
    lines.append(
        f"{'meets target':<16}"
        + "".join(f"{'—' if r['meets_target'] is None else ('yes' if r['meets_target'] else 'no'):>11}" for r in runs)
    )
    lines.append(
        f"{'frames (median)':<16}"
        + "".join(f"{str(r['frames']) + ' (' + str(r['medians_over']) + ')':>11}" for r in runs)
    )
    lines.append(
        f"{'peak RSS [MB]':<16}"
        + "".join(f"{r['memory']['projection_peak_mb']:>11.0f}" for r in runs)
        + "   (fresh process, projection monitor alone)"
    )
    if any("ratio" in r for r in runs):
        lines += [
            "",
            f"per-sensor sets vs per-ray traversal (sensor_sets medians, same frames, the two monitors taking "
            f"turns; target ≥ {report['target_ratio']:g}×):",
        ]
        for r in runs:
            if "ratio" not in r:
                continue
            c = r["containment"]
            ratio = "—" if r["ratio"] is None else f"{r['ratio']:.1f}×"
            meets = r["ratio"] is not None and r["ratio"] >= report["target_ratio"]
            missing_i = sum(c.get("per_sensor_missing", {}).values())
            verdict = (
                "yes" if c["contained"] else f"NO, {c['missing_voxels']} fused / {missing_i} per-sensor voxels missing"
            )
            lines.append(
                f"  {r['resolution']:.2f} m: projection {r['projection_ms']['sensor_sets']:.2f} ms, traversal "
                f"{r['traversal_ms']['sensor_sets']:.2f} ms, ratio {ratio} ({'meets' if meets else 'below'} target); "
                f"traversal's O ⊆ ours: {verdict} ({c['frames']} frame{'s' if c['frames'] != 1 else ''}, "
                f"{c['traversal_voxels']} traversal / "
                f"{c['projection_voxels']} projection obstacle voxels)"
            )
        if report["containment_check"]:
            lines.append(
                "  containment checked per sensor (each traversal O_i ⊆ our O_i, from the same self-filtered "
                "rays within C(t)) and on the fused O(t) of both monitors"
            )
    if any("octomap" in r for r in runs):
        lines += [
            "",
            f"against OctoMap's own insertPointCloud (C++, same frames' self-filtered obstacle and floor points "
            f"in the box, a fresh tree per sensor, thread CPU time summed over the sensors; targets ≥ "
            f"{TARGET_OCTOMAP_SETS:g}× for the sets, ≥ {TARGET_OCTOMAP_FRAME:g}× for the whole frame incl. the "
            f"worst):",
        ]
        for r in runs:
            if "octomap" not in r:
                continue
            o = r["octomap"]
            lines.append(
                f"  {r['resolution']:.2f} m: OctoMap median {o['median_ms']:.2f} ms (max {o['max_ms']:.2f}, "
                f"{o['points_per_frame']:.0f} points per frame); ours: sets median {r['projection_ms']['sensor_sets']:.2f} "
                f"max {o['sets_max_ms']:.2f} ms, whole frame median {r['projection_ms']['total']:.2f} max "
                f"{o['total_max_ms']:.2f} ms; ratios: sets {o['sets_ratio'] or 0:.1f}×, whole frame "
                f"{o['frame_ratio']:.1f}×, worst frame {o['worst_frame_ratio']:.1f}×"
            )
    streams = [r for r in runs if r.get("stream")]
    if streams:
        st = s["stream"]
        lines += [
            "",
            f"the stream: the default scene's messages at their own rates (joint states and odometry 100 Hz, "
            f"cameras 15 Hz, lasers 12.5 Hz) for {st['seconds']:g} s from t = {st['start']:.2f} s (the platform "
            f"stands, the arm works), every distinct stamp a fused frame as `closerange run` fuses them, one "
            f"thread; C(t) swept anew only when the arm has moved beyond the reuse slack:",
        ]
        lines += _stream_table(streams, "stream")
        for r in streams:
            x = r["stream"]
            verdict = "—" if x["meets_target"] is None else ("yes" if x["meets_target"] else "no")
            if x["target_ms"] is not None:
                lines.append(
                    f"  {r['resolution']:.2f} m: median frame {x['median_ms']['total']:.2f} ms against the median "
                    f"target ≤ {x['target_ms']:g} ms (SPEC §4 left): {verdict}; p95 {x['total_p95_ms']:.2f} ms, "
                    f"max {x['total_max_ms']:.2f} ms"
                )
    moving = [r for r in runs if r.get("moving")]
    if moving:
        mv = s["moving"]
        lines += [
            "",
            f"the moving stream: the default scene for {mv['seconds']:g} s from t = {mv['start']:.2f} s with the "
            f"arm and the platform at their velocity limits ({mv['motion']}); messages, fusion and one thread as "
            f"in the stream; frames fused while a {mv['budget_s']:g} s budget per resolution lasts. Every frame "
            f"has new sensor data or a moved robot — SPEC §4's right-hand column, the worst case:",
        ]
        lines += _stream_table(moving, "moving")
        for r in moving:
            x = r["moving"]
            total = x["stats_ms"]["total"]
            if x["target_max_ms"] is None:
                continue
            verdict = "met" if x["meets_target"] else "NOT met"
            lines.append(
                f"  {r['resolution']:.2f} m: every frame ≤ {x['target_max_ms']:g} ms (SPEC §4 right): {verdict} — "
                f"max {total['max']:.2f} ms, p95 {total['p95']:.2f} ms, median {total['p50']:.2f} ms; "
                f"{x['frames_over_target']} of {x['frames']} frames over"
            )
    two_cores = (
        (
            "moving_sweep_thread",
            "the same moving stream with the next sweep of C(t) on a thread of its own (PipelineConfig."
            "background_sweep), the process given a second core for it; the same frames as above "
            "(the sweep's joint state and the frame it takes over at follow from the joint states alone):",
        ),
        (
            "moving_two_threads",
            "the same moving stream on the same two cores with the sweep thread and two sensor threads "
            "(threads: 2, sensors in parallel; SPEC §4's targets are for one core):",
        ),
    )
    for key, title in two_cores:
        these = [r for r in runs if r.get(key)]
        if not these:
            continue
        lines += ["", title]
        lines += _stream_table(these, key)
        for r in these:
            x = r[key]
            total = x["stats_ms"]["total"]
            waits = (
                f"; the next sweep took over at {x['taken_over_frames']} frames, {x['waited_frames']} of them waited for it"
                if key == "moving_sweep_thread"
                else ""
            )
            lines.append(
                f"  {r['resolution']:.2f} m: max {total['max']:.2f} ms, p95 {total['p95']:.2f} ms, median "
                f"{total['p50']:.2f} ms{waits}"
                + ("" if x["target_max_ms"] is None else f"; {x['frames_over_target']} of {x['frames']} frames over")
            )
    mem = report["memory"]
    verdict = "—" if mem["meets_target"] is None else ("yes" if mem["meets_target"] else "no")
    lines += [
        "",
        f"peak memory at {mem['resolution']:.2f} m: {mem['projection_peak_mb']:.0f} MB (peak RSS of a fresh "
        f"process after the projection monitor's first frame; {mem['before_pipeline_mb']:.0f} MB before the "
        f"pipeline was built (Python, numpy, the module), {mem['after_build_mb']:.0f} MB once built; "
        f"{mem['peak_mb']:.0f} MB by the end with the traversal monitor alongside); "
        f"target < {mem['target_mb']:g} MB at {MEMORY_RESOLUTION:g} m: {verdict}",
    ]
    return "\n".join(lines)


def _stream_table(runs: list[Report], key: str) -> list[str]:
    """Per stage p50 / p95 / max [ms] of a stream (`key` "stream" or "moving"), a column per resolution."""

    def cell(x: Report | None) -> str:
        return f"{'—':>24}" if x is None else f"{x['p50']:>8.2f}{x['p95']:>8.2f}{x['max']:>8.2f}"

    head = f"{'  [ms]':<26}" + "".join(
        f"{str(format(r['resolution'], '.2f')) + ' m  p50 / p95 / max':>26}" for r in runs
    )
    lines = [head]
    rows = [
        ("reachability", "reachability"),
        ("  C(t) swept", "reachability_swept"),
        ("  next sweep took over", "reachability_taken_over"),
        ("  C(t) advanced", "reachability_advanced"),
    ] + [(s, s) for s in STAGES[1:-1]]
    rows += [("whole frame", "total"), ("  with new sensor data", "total_new_sensor_data")]
    for label, stat in rows:
        lines.append(f"{label:<26}" + "".join(f"  {cell(r[key]['stats_ms'].get(stat))}" for r in runs))
    lines.append(
        f"{'frames measured':<26}" + "".join(f"{str(r[key]['frames']) + ' of ' + str(r[key]['of']):>26}" for r in runs)
    )
    lines.append(
        f"{'  C(t) swept / advanced':<26}"
        + "".join(
            f"{str(r[key]['swept_frames']) + ' / ' + str(r[key]['frames'] - r[key]['swept_frames']):>26}" for r in runs
        )
    )
    return lines


class _NoBar:
    def update(self, n: int = 1) -> None:
        self.n += n

    def set_description(self, text: str) -> None:
        pass

    n = 0

    def close(self) -> None:
        pass


def _progress(total: int, enabled: bool) -> _Bar:
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    bar: _Bar = tqdm(total=total, unit="step", desc="bench", file=sys.stderr, leave=False)  # tqdm is untyped
    return bar


# ---------------------------------------------------------------- soak

#: The soak's stream: this many seconds of the default scene from STREAM_START, looped [s].
SOAK_STREAM_SECONDS = 2.0
#: Frames (after the first minute) over which the soak's RSS growth is stated.
SOAK_GROWTH_FRAMES = 10_000


def _rss_mb() -> float:
    """Resident memory of this process now [MB] (VmRSS of /proc/self/status)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise CloserangeError("bench --soak: /proc/self/status has no VmRSS")


def _soak_minute(minute: int, frames_ms: list[float], rss_mb: float, frames_total: int) -> Report:
    ordered = np.sort(np.asarray(frames_ms, float))
    return {
        "minute": minute,
        "frames": len(ordered),
        "frames_total": frames_total,
        "rss_mb": round(rss_mb, 2),
        "p50_ms": round(float(np.percentile(ordered, 50)), 3),
        "p99_ms": round(float(np.percentile(ordered, 99)), 3),
        "max_ms": round(float(ordered[-1]), 3),
    }


def run_soak(
    minutes: float,
    resolution: float = RESOLUTIONS[0],
    stream_seconds: float = SOAK_STREAM_SECONDS,
    print_line: Callable[[str], object] = print,
    minute_s: float = 60.0,
) -> Report:
    """`closerange bench --soak MINUTES`: the default scene's stream (`simulate_stream`, rendered
    once) fused over and over for `minutes` of wall time at the fastest rate — each pass shifted
    in time by the stream's length so stamps keep increasing — through one `Monitor` (one
    thread). Every `minute_s` of wall time: RSS and the p50 / p99 / max of the per-frame wall
    time (messages handed over + `update`) of that minute, printed as a line. Returns the minutes
    and the RSS growth per SOAK_GROWTH_FRAMES frames after the first minute (the warm-up)."""
    from closerange.monitor import Monitor

    if not minutes > 0:
        raise CloserangeError("bench --soak: MINUTES must be > 0")
    steps = simulate_stream(stream_seconds)
    from closerange.sim import Simulator, default_scene_path, load_scene

    joint_names = list(Simulator(load_scene(default_scene_path())).joint_names)
    setup = setup_at(resolution)
    data = [(step, messages(setup, step.ranges)) for step in steps]
    period = round(steps[-1].stamp - steps[0].stamp + 1.0 / JOINT_RATE, 9)
    monitor = Monitor(setup, threads=1)
    print_line(
        f"soak: default scene, {len(steps)} stamps ({stream_seconds:g} s) looped, {resolution:g} m, "
        f"one thread, {minutes:g} min; RSS at start {_rss_mb():.1f} MB"
    )
    rows: list[Report] = []
    frame_ms: list[float] = []
    frames = stale = 0
    started = time.perf_counter()
    minute_end = started + minute_s
    end = started + minutes * minute_s
    loop = 0
    while True:
        shift = loop * period
        for step, message in data:
            t = round(step.stamp + shift, 9)
            t0 = time.perf_counter()
            if step.q is not None:
                monitor.add_joint_state(t, joint_names, step.q)
            for name, msg in message.items():
                monitor.add_sensor_data(name, t, msg)
            result = monitor.update(t)
            now = time.perf_counter()
            frame_ms.append((now - t0) * 1e3)
            frames += 1
            stale += bool(result.raw.stale_sensors)
            if now >= minute_end:
                row = _soak_minute(len(rows) + 1, frame_ms, _rss_mb(), frames)
                row["stale_frames"], stale = stale, 0
                rows.append(row)
                print_line(
                    f"minute {row['minute']:3d}: {row['frames']:6d} frames ({frames} in all), RSS "
                    f"{row['rss_mb']:.1f} MB, frame p50 {row['p50_ms']:.2f} / p99 {row['p99_ms']:.2f} / "
                    f"max {row['max_ms']:.2f} ms, {row['stale_frames']} with a stale sensor"
                )
                frame_ms = []
                minute_end += minute_s
                if now >= end - 1e-9:
                    return _soak_report(rows, resolution, len(steps), print_line)
        loop += 1


def _soak_report(rows: list[Report], resolution: float, stamps: int, print_line: Callable[[str], object]) -> Report:
    """RSS growth per SOAK_GROWTH_FRAMES frames from the end of minute 1 to the end (None with one minute)."""
    growth = None
    if len(rows) > 1 and rows[-1]["frames_total"] > rows[0]["frames_total"]:
        growth = (
            (rows[-1]["rss_mb"] - rows[0]["rss_mb"])
            * SOAK_GROWTH_FRAMES
            / (rows[-1]["frames_total"] - rows[0]["frames_total"])
        )
        print_line(
            f"soak: RSS {rows[0]['rss_mb']:.1f} MB after minute 1, {rows[-1]['rss_mb']:.1f} MB at the end: "
            f"{growth:+.3f} MB per {SOAK_GROWTH_FRAMES} frames; frame p50 {rows[1]['p50_ms']:.2f} ms in "
            f"minute 2, {rows[-1]['p50_ms']:.2f} ms in the last"
        )
    return {
        "machine": machine(),
        "resolution": resolution,
        "stream_stamps": stamps,
        "minutes": rows,
        "rss_growth_mb_per_10k_frames": None if growth is None else round(growth, 4),
    }

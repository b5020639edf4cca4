"""Simulate a scene, replay its bag through closerange.monitor.Monitor and keep, per fused
frame, what the safety properties compare: the pipeline's sets and record, and the simulator's
exact ground truth at every sensor's capture time (tests/python/ground_truth.py does the geometry)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import ground_truth as gt

SCENES = Path(__file__).resolve().parent.parent / "data" / "scenes"


@dataclass
class Capture:
    """One sensor frame as the simulator made it."""

    sensor: int
    stamp: float
    values: np.ndarray | None = None   # (H, W) [m] z-depth or range, NaN = no return
    labels: np.ndarray | None = None   # (H, W) uint8, the simulator's ray labels


@dataclass
class FusedFrame:
    stamp: float
    record: dict
    obstacle: np.ndarray
    free: np.ndarray
    reachable: np.ndarray
    captures: list[Capture]            # each sensor's newest frame (None entries dropped)
    exact: bool                        # the people are where they were at every capture time
    shapes: list[gt.Shape]             # ground truth at `stamp`
    sensor_points: list[tuple] = field(default_factory=list)  # Monitor per-sensor (points, labels, T)


@dataclass
class Replay:
    setup: object
    simulator: object
    grid: gt.Grid
    frames: list[FusedFrame]


def replay(scene_file: str | Path, out: Path, *, noise: bool = False, setup=None, keep_sensor_points: bool = False,
           every: int = 1) -> Replay:
    """Simulates `scene_file` (noise on or off) into the bag `out`, replays it through a Monitor
    (all joint states first, so that every capture time's joint state interpolates exactly) and
    fuses a frame at every `every`-th stamp that brings sensor data."""
    from closerange import bags
    from closerange.monitor import Monitor
    from closerange.sim import Simulator, load_scene

    scene = load_scene(scene_file)
    scene.noise.enabled = noise
    sim = Simulator(scene, setup)
    sim.run(out, progress=False)
    setup = sim.setup
    monitor = Monitor(setup)
    grid = gt.Grid.of(monitor.lattice)
    topic_sensor = {s.topic: i for i, s in enumerate(setup.sensors)}
    info_topic = {f"{s.topic.rpartition('/')[0]}/camera_info": i for i, s in enumerate(setup.sensors)}
    label_topic = {f"{s.topic}/labels": i for i, s in enumerate(setup.sensors)}

    with bags.open_bag(out) as reader:
        messages = list(reader.messages())
    for m in messages:
        if m.topic == setup.topics.joint_states:
            monitor.add_joint_state(m.stamp, m.data.names, m.data.positions)
    people_gt: dict[float, dict] = {}
    static_gt: dict[float, dict] = {}
    newest: dict[int, Capture] = {}
    frames: list[FusedFrame] = []
    skipped: list[str] = []
    groups = bags.group_frames((m for m in messages if m.topic != setup.topics.joint_states), skipped.append)
    n_sensor_stamps = 0
    for group in groups:
        has_sensor = False
        for m in group.messages:
            if m.topic in topic_sensor:
                i = topic_sensor[m.topic]
                monitor.add_sensor_data(setup.sensors[i].name, m.stamp, m.data)
                cap = newest.get(i)
                if cap is None or cap.stamp != m.stamp:
                    cap = newest[i] = Capture(i, m.stamp)
                cap.values = _values(setup.sensors[i], m.data)
                has_sensor = True
            elif m.topic in info_topic:
                monitor.add_sensor_data(setup.sensors[info_topic[m.topic]].name, m.stamp, m.data)
            elif m.topic in label_topic:
                i = label_topic[m.topic]
                cap = newest.get(i)
                if cap is None or cap.stamp != m.stamp:
                    cap = newest[i] = Capture(i, m.stamp)
                cap.labels = m.data.array()
            elif m.topic == "/ground_truth/people":
                people_gt[round(m.stamp, 9)] = json.loads(m.data.text)
            elif m.topic == "/ground_truth/static":
                static_gt[round(m.stamp, 9)] = json.loads(m.data.text)
        if not has_sensor:
            continue
        n_sensor_stamps += 1
        if (n_sensor_stamps - 1) % every:
            continue
        t = group.stamp
        result = monitor.update(t)
        key = round(t, 9)
        captures = [newest[i] for i in sorted(newest)]
        people_now = people_gt[key]["people"]
        exact = all(_same_people(people_gt[round(c.stamp, 9)]["people"], people_now) for c in captures)
        frame = FusedFrame(t, result.record(), result.obstacle_mask(), result.free_mask(), result.reachable_mask(),
                           captures, exact, gt.shapes_from_ground_truth(people_gt[key], static_gt[key]))
        if keep_sensor_points:
            frame.sensor_points = [result.sensor_points(i) for i in range(len(setup.sensors))]
        frames.append(frame)
    return Replay(setup, sim, grid, frames)


def _values(sensor, data) -> np.ndarray:
    """The simulator's values of a message, (H, W) [m], NaN = no return."""
    if sensor.kind == "depth_camera":
        a = data.array().astype(np.float64)
        if data.encoding == "16UC1":
            a = np.where(a > 0, a / 1000.0, np.nan)
        return np.where(np.isfinite(a) & (a > 0), a, np.nan)
    r = np.asarray(data.ranges, np.float64)[None]
    return np.where(np.isfinite(r), r, np.nan)


def _same_people(a: list, b: list) -> bool:
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def robot_geometry(sim, stamp: float) -> gt.RobotGeometry:
    """The robot's collision meshes at the simulator's exact state at `stamp`."""
    state = sim.robot_state(stamp)
    return gt.RobotGeometry([(np.asarray(v), np.asarray(f)) for v, f in sim.robot.collision_meshes_base(state)])


def T_base_sensor(sim, sensor: int, stamp: float) -> np.ndarray:
    return sim.T_base_sensor(sim.sensors[sensor], sim.robot_state(stamp))

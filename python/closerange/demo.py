"""`closerange demo`: the main job on the built-in default (SPEC §2, §3.3).

Simulates the paper's scenario (a person walks to the robot's left and reaches for it while
the arm works; static obstacles behind the robot), runs the pipeline on it exactly as
`closerange run` does, prints the per-stage times (median, p95 and max, each stage over the frames
that did its work with new data) beside the paper's, and writes
Figure 7-like pictures, a distance plot and a Rerun recording:

    DIR/scene_bag/            the simulated ROS 2 bag (reused while the scene is unchanged)
    DIR/run/                  results.jsonl, octrees/, summary.json  (SPEC §3.2)
    DIR/figures/              figure7_NNNNNN.png, figure7_grid.png, distance.png
    DIR/closerange.rrd        open with `rerun DIR/closerange.rrd`
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np

from closerange.errors import CloserangeError

if TYPE_CHECKING:
    from closerange.monitor import FrameResult
    from closerange.run import RunSummary
    from closerange.setup import Setup
    from closerange.viz import FrameView

#: The paper's stage times on a 2.8 GHz Core i7 quad-core at 10 cm (SPEC §2), per fused frame
#: with two Kinects and two laser scanners.
PAPER_MS = {
    "reachability": (10.0, "10"),
    "self_filter": (80.0, "40 per Kinect"),
    "sensor_sets": (178.0, "80 per Kinect + 8 robot occlusion per Kinect + 1 per laser"),
    "fusion": (2.0, "2"),
    "octree": (None, "(part of fusion)"),
    "distance": (13.0, "13 (462 points)"),
    "total": (283.0, "about 280 of stage time, on four cores"),
}
#: Fused frames drawn into the recording: one per this many seconds of scene time.
RECORDING_PERIOD = 1.0 / 15.0
#: Points kept per sensor and frame in the pictures and the recording (every n-th point).
POINT_STRIDE = 16


def scene_fingerprint(scene_path: Path, setup_path: Path) -> str:
    """A hash of what the simulated bag depends on, so a cached bag is reused only while valid."""
    from closerange import __version__

    digest = hashlib.sha256(__version__.encode())
    for path in (scene_path, setup_path):
        digest.update(path.read_bytes())
    robot_dir = setup_path.parent / "robots"
    for path in sorted(robot_dir.rglob("*")) if robot_dir.is_dir() else []:
        if path.is_file():
            digest.update(path.read_bytes())
    return digest.hexdigest()


def machine_description() -> str:
    from closerange.bench import machine

    info = machine()
    return f"{info['cpu']}, {info['cores']} cores, load {info['load_average'][0]:.1f}"


def frame_view(result: FrameResult, setup: Setup, link_names: list[str], frame: int) -> FrameView:
    """The viz package's FrameView of one fused frame (plain arrays in B)."""
    from closerange.setup import DepthCameraSetup, LaserScannerSetup
    from closerange.viz import FrameView, SensorView

    measured, occluded = result.obstacle_centres()
    record = result.record()
    sensors = []
    for index, sensor in enumerate(setup.sensors):
        points, labels, T_base_sensor = result.sensor_points(index)
        common = functools.partial(
            SensorView,
            name=sensor.name,
            kind=sensor.kind,
            T_base_sensor=T_base_sensor,
            points_base=points[::POINT_STRIDE],
            labels=labels[::POINT_STRIDE],
            range_max=sensor.range_max,
        )
        if isinstance(sensor, DepthCameraSetup):  # sensor.kind == "depth_camera"
            sensors.append(
                common(
                    width=sensor.width,
                    height=sensor.height,
                    fx=sensor.fx,
                    fy=sensor.fy,
                    cx=sensor.cx,
                    cy=sensor.cy,
                )
            )
        elif isinstance(sensor, LaserScannerSetup):
            sensors.append(
                common(
                    angle_min=sensor.angle_min_rad,
                    angle_increment=sensor.angle_increment_rad,
                    count=sensor.count,
                )
            )
        else:
            sensors.append(
                common(
                    angle_min=sensor.azimuth_min_rad,
                    angle_increment=sensor.azimuth_increment_rad,
                    count=sensor.azimuth_count,
                    elevation_min=sensor.elevation_min_rad,
                    elevation_max=sensor.elevation_max_rad,
                )
            )
    return FrameView(
        frame=frame,
        stamp=result.stamp,
        robot_meshes=result.robot_meshes(),
        link_names=link_names,
        resolution=setup.close_range.resolution,
        measured_centres=measured,
        occluded_centres=occluded,
        free_centres=np.zeros((0, 3)),
        reachable_centres=result.reachable_centres(),
        min_distance=record["min_distance"],
        min_distance_bound=record["min_distance_bound"],
        robot_point=record["robot_point"],
        obstacle_point=record["obstacle_point"],
        speed_factor=record["speed_factor"],
        protective_distance=record["protective_distance"],
        sensors=sensors,
        min_distance_now=record["min_distance_now"],
        min_distance_unseen_bound=record["min_distance_unseen_bound"],
        data_age=record["data_age"],
        T_world_base=result.T_odom_base,
    )


#: The stage table's rows: (label, stage timed, which frames, paper key, what the frames are).
StageRow = tuple[str, str, Callable[[dict[str, Any]], bool], str | None, str]
STAGE_ROWS: tuple[StageRow, ...] = (
    (
        "reachability",
        "reachability",
        lambda r: r.get("reach_swept", False) and not r.get("reach_background", False),
        "reachability",
        "C(t) swept anew in the frame",
    ),
    (
        "  taken over",
        "reachability",
        lambda r: r.get("reach_background", False),
        None,
        "the sweep made beside the frames took over",
    ),
    (
        "  advanced",
        "reachability",
        lambda r: not r.get("reach_swept", False),
        None,
        "C(t) advanced from the last sweep",
    ),
    (
        "self_filter",
        "self_filter",
        lambda r: r.get("sensors_filtered", 0) > 0,
        "self_filter",
        "a sensor frame self-filtered anew",
    ),
    (
        "sensor_sets",
        "sensor_sets",
        lambda r: r.get("sensors_classified", 0) > 0,
        "sensor_sets",
        "a sensor classified anew (new frame/sweep/pose)",
    ),
    ("fusion", "fusion", lambda r: True, "fusion", "all"),
    ("octree", "octree", lambda r: True, "octree", "all"),
    ("distance", "distance", lambda r: True, "distance", "all"),
    ("total", "total", lambda r: True, "total", "all frames"),
    (
        "  new data",
        "total",
        lambda r: r.get("sensors_filtered", 0) > 0 or r.get("reach_swept", False),
        None,
        "frames with new sensor data or a swept C(t)",
    ),
)


def _percentile(ordered: list[float], q: float) -> float:
    """Nearest rank, rounding up (a value some frame took)."""
    return ordered[min(len(ordered) - 1, int(np.ceil(q / 100.0 * (len(ordered) - 1))))]


def stage_table(records: list[dict[str, Any]], machine: str) -> str:
    """Per-stage times of the run beside the paper's, each stage over the frames that did its work
    with new data (results.jsonl's reach_swept, sensors_filtered, sensors_classified): median, p95
    and max per frame, and how many frames. The paper's figures are per frame with all sensors new."""
    lines = [
        f"per-stage times per fused frame [ms], each over the frames that did the stage's work — this machine: "
        f"{machine}",
        f"{'stage':<14}{'median':>9}{'p95':>9}{'max':>9}{'frames':>8}   {'frames taken':<49}"
        f"paper (2.8 GHz Core i7, 4 cores, 10 cm)",
    ]
    for label, stage, chosen, paper_key, what in STAGE_ROWS:
        values = sorted(r["timings_ms"][stage] for r in records if chosen(r))
        paper = PAPER_MS[paper_key][1] if paper_key else ""
        if values:
            figures = f"{statistics.median(values):>9.2f}{_percentile(values, 95):>9.2f}{values[-1]:>9.2f}"
        else:
            figures = f"{'-':>9}{'-':>9}{'-':>9}"
        lines.append(f"{label:<14}{figures}{len(values):>8}   {what:<49}{paper}".rstrip())
    return "\n".join(lines)


class DemoSummary(TypedDict):
    """What `demo` returns."""

    frames: int  #: fused frames
    pictures: list[str]  #: the Figure 7 snapshots
    plot: str  #: the distance plot
    recording: str  #: the Rerun recording
    table: str  #: the stage table, as printed
    run_summary: RunSummary  #: the run's summary.json


def demo(
    out_dir: str | os.PathLike[str] = "out/demo",
    *,
    progress: bool = True,
    duration: float | None = None,
    figures: int = 6,
) -> DemoSummary:
    """Runs the demo into `out_dir` and returns a summary dict (paths, table, counts).
    `duration` shortens the scene [s] (tests); None is the built-in scene's 10 s."""
    from closerange import run as run_module
    from closerange.setup import default_setup_path, load_setup
    from closerange.sim import default_scene_path, simulate
    from closerange.viz import distance_plot, figure7_sequence, write_recording

    started = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    setup_path = Path(default_setup_path())
    scene_path = Path(default_scene_path())
    setup = load_setup(setup_path)

    # 1. The scene, simulated once and cached while scene, setup and version are unchanged.
    bag = out / "scene_bag"
    stamp_file = out / "scene_bag.fingerprint"
    fingerprint = scene_fingerprint(scene_path, setup_path) + f"/{duration}"
    if not (bag.is_dir() and stamp_file.is_file() and stamp_file.read_text() == fingerprint):
        shutil.rmtree(bag, ignore_errors=True)
        stamp_file.unlink(missing_ok=True)
        print(f"closerange demo: simulating the default scene into {bag}")
        simulate(scene_path, bag, progress=progress, duration=duration)
        stamp_file.write_text(fingerprint)
    simulated = time.perf_counter()

    # 2. The pipeline, exactly as `closerange run`; views of the frames the pictures need.
    link_names: list[str] = []
    views: list[FrameView] = []
    next_view = [0.0]

    def on_frame(frame: int, result: FrameResult) -> None:
        if not link_names:
            link_names.extend(result.link_names)
        if result.stamp + 1e-9 >= next_view[0]:
            views.append(frame_view(result, setup, link_names, frame))
            next_view[0] = result.stamp + RECORDING_PERIOD

    print("closerange demo: running the pipeline")
    summary = run_module.run(
        setup_path, bag, out / "run", progress=progress, on_frame=on_frame, threads=min(4, os.cpu_count() or 1)
    )
    ran = time.perf_counter()
    records = [json.loads(line) for line in (out / "run" / "results.jsonl").read_text().splitlines()]
    if not records:
        raise CloserangeError("demo: the run produced no frame")

    # 3. Pictures and the recording.
    figure_dir = out / "figures"
    figure_dir.mkdir(exist_ok=True)
    with_obstacles = [v for v in views if v.min_distance is not None] or views
    pictures = figure7_sequence(with_obstacles, figure_dir, count=figures)
    plot = distance_plot(records, figure_dir / "distance.png")
    recording = write_recording(views, out / "closerange.rrd")
    table = stage_table(records, machine_description())
    print(table)
    distances = [r["min_distance_bound"] for r in records if r["min_distance_bound"] is not None]
    print(
        f"closerange demo: {len(records)} fused frames; minimum distance bound over the run {min(distances):.3f} m"
        if distances
        else f"closerange demo: {len(records)} fused frames; no obstacle"
    )
    print(f"closerange demo: pictures in {figure_dir}; recording: rerun {recording}")
    print(
        f"closerange demo: simulate {simulated - started:.1f} s, pipeline {ran - simulated:.1f} s, "
        f"pictures {time.perf_counter() - ran:.1f} s"
    )
    return {
        "frames": len(records),
        "pictures": [str(p) for p in pictures],
        "plot": str(plot),
        "recording": str(recording),
        "table": table,
        "run_summary": summary,
    }

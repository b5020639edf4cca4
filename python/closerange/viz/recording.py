"""The interactive recording of a run: a Rerun file (`rerun DIR/closerange.rrd` opens it).

Layout of the entity tree (all in the robot base frame B, z up):
  world/robot/<link>            Mesh3D per link, logged once; a Transform3D per frame moves it
                                (re-logged only when a link's mesh does not move rigidly)
  world/sensors/<name>          Transform3D T_base_sensor (logged when it changes)
  world/sensors/<name>/frustum  Pinhole for a depth camera; a LineStrips3D fan for a scanner
  world/points/<name>           Points3D coloured by label (AnnotationContext at world/points)
  world/voxels/measured         Boxes3D, solid red
  world/voxels/occluded         Boxes3D, translucent orange
  world/voxels/free             Boxes3D, translucent green, hidden in the default blueprint
  world/voxels/reachable        Boxes3D, translucent blue, hidden in the default blueprint
  world/min_distance            LineStrips3D, yellow (cleared while O(t) is empty)
  scalars/distance/{min_distance, min_distance_bound, protective_distance, min_distance_now,
                   min_distance_unseen_bound}, scalars/speed_factor, scalars/data_age/<sensor> [s]
With the platform's odometry pose (FrameView.T_world_base), `world` is the odometry frame: each
B entity (world/robot, world/sensors, world/points, world/voxels, world/min_distance) gets the
Transform3D T_world_base per frame, so the platform drives through the world, and
world/platform_path is the path of B's origin so far.
Every frame is on the `frame` sequence and the `stamp` timeline (a timestamp when the stamps
are wall-clock times after 1973, else a duration from 0). Log time is not recorded, so the
same frames give the same file contents. The file carries a default blueprint: the 3D view
beside the distance and speed time series.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from closerange.errors import CloserangeError
from closerange.viz import LABEL_FLOOR, LABEL_NONE, LABEL_OBSTACLE, LABEL_ROBOT, FrameView, SensorView

if TYPE_CHECKING:
    import rerun as rr
    import rerun.blueprint as rrb

F64 = npt.NDArray[np.float64]
FillMode = Literal["solid", "transparentfillmajorwireframe"]


@dataclass(frozen=True)
class RecordingConfig:
    """What goes into the recording and how big it gets."""

    max_points_per_sensor: int = 2500  #!< points kept per sensor and frame (even stride): a 640×480
    #!< camera would otherwise add 3.7 MB per frame
    point_radius: float = 0.012  #!< [m]
    fan_radius: float = 1.5  #!< scanner fans drawn up to min(range_max, this) [m]
    image_plane_distance: float = 0.4  #!< depth of a camera's drawn frustum [m]
    line_radius: float = 0.015  #!< minimum-distance line [m]
    rigid_tolerance: float = 1e-6  #!< max vertex deviation [m] for a link to count as moved rigidly
    absolute_stamp_after: float = 1e8  #!< stamps above this [s] are wall-clock times (1973 on)


#: RGBA 0..255.
ROBOT_COLOURS = ((140, 145, 155, 255), (150, 175, 215, 255), (200, 204, 214, 255))
LABEL_COLOURS = {
    LABEL_NONE: (170, 170, 170),
    LABEL_OBSTACLE: (230, 40, 30),
    LABEL_ROBOT: (80, 140, 240),
    LABEL_FLOOR: (120, 120, 100),
}
VOXEL_STYLE: dict[str, tuple[tuple[int, int, int, int], FillMode]] = {  # entity: (colour, fill mode)
    "measured": ((220, 20, 15, 255), "solid"),
    "occluded": ((255, 140, 60, 70), "transparentfillmajorwireframe"),
    "free": ((60, 200, 90, 40), "transparentfillmajorwireframe"),
    "reachable": ((70, 120, 255, 30), "transparentfillmajorwireframe"),
}
HIDDEN_BY_DEFAULT = ("world/voxels/free", "world/voxels/reachable")
DISTANCE_SERIES = (
    ("min_distance", (230, 160, 0)),
    ("min_distance_bound", (120, 75, 0)),
    ("protective_distance", (190, 50, 50)),
    ("min_distance_now", (46, 139, 62)),
    ("min_distance_unseen_bound", (138, 79, 191)),
)
BASE_ENTITIES = ("world/robot", "world/sensors", "world/points", "world/voxels", "world/min_distance")


def _entity(name: str) -> str:
    import rerun as rr

    return rr.escape_entity_path_part(name)


def _vertex_normals(vertices: F64, faces: npt.NDArray[np.int32]) -> npt.NDArray[np.float32]:
    """(V, 3) float32 area-weighted unit vertex normals of a triangle mesh."""
    normals = np.zeros_like(vertices)
    if len(faces):
        tris = vertices[faces]
        face_normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        for corner in range(3):
            np.add.at(normals, faces[:, corner], face_normals)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    unit: npt.NDArray[np.float32] = normals.astype(np.float32)
    return unit


def rigid_motion(reference: F64, current: F64, tolerance: float) -> tuple[F64, F64] | None:
    """(R (3, 3), t (3,)) with current ≈ R·reference + t within `tolerance` [m] per vertex,
    or None when the (V, 3) vertex sets are not related by a rigid motion (Kabsch)."""
    if reference.shape != current.shape:
        return None
    if len(reference) == 0:
        return np.eye(3), np.zeros(3)
    mean_ref, mean_cur = reference.mean(axis=0), current.mean(axis=0)
    H = (reference - mean_ref).T @ (current - mean_cur)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0])
    R = Vt.T @ D @ U.T
    t = mean_cur - R @ mean_ref
    error = np.abs(reference @ R.T + t - current).max()
    return (R, t) if error <= tolerance else None


def _subsample(count: int, limit: int) -> npt.NDArray[np.int64]:
    if count <= limit:
        return np.arange(count)
    picked: npt.NDArray[np.int64] = np.linspace(0, count - 1, limit).round().astype(np.int64)
    return picked


def _fan_strips(sensor: SensorView, config: RecordingConfig) -> list[F64]:
    """A scanner's field of view in its own frame: outline of the fan and a ray every 45°."""
    # SensorView requires these of a scanner or lidar
    assert sensor.range_max is not None and sensor.angle_min is not None
    assert sensor.angle_increment is not None and sensor.count is not None
    radius = min(sensor.range_max, config.fan_radius)
    angles = sensor.angle_min + sensor.angle_increment * np.arange(sensor.count)
    elevations = [0.0]
    if sensor.kind == "lidar" and sensor.elevation_min is not None and sensor.elevation_max is not None:
        elevations = [sensor.elevation_min, sensor.elevation_max]
    arc_angles = np.linspace(angles[0], angles[-1], max(2, min(len(angles), 181)))
    strips = []
    for elevation in elevations:
        c = np.cos(elevation)
        arc = radius * np.stack(
            [c * np.cos(arc_angles), c * np.sin(arc_angles), np.full_like(arc_angles, np.sin(elevation))], axis=1
        )
        strips.append(np.concatenate([[np.zeros(3)], arc, [np.zeros(3)]]))
        spokes = np.arange(np.ceil(angles[0] / (np.pi / 4)), np.floor(angles[-1] / (np.pi / 4)) + 1) * np.pi / 4
        for a in spokes:
            strips.append(np.array([[0, 0, 0], radius * np.array([c * np.cos(a), c * np.sin(a), np.sin(elevation)])]))
    return strips


def _blueprint() -> rrb.Blueprint:
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                name="close range (B, in the odometry frame when known)",
                origin="world",
                overrides={path: rrb.EntityBehavior(visible=False) for path in HIDDEN_BY_DEFAULT},
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(name="distance [m]", origin="scalars/distance"),
                rrb.TimeSeriesView(name="speed factor", origin="scalars/speed_factor"),
                rrb.TimeSeriesView(name="data age [s]", origin="scalars/data_age"),
            ),
            column_shares=[3, 1],
        ),
        collapse_panels=False,
    )


def write_recording(frames: Sequence[FrameView], path: str | Path, config: RecordingConfig = RecordingConfig()) -> Path:
    """Writes `frames` as a Rerun recording (application id "closerange") to `path` (.rrd).

    The file opens in the Rerun viewer (`rerun PATH`) with its default blueprint; the
    free and reachable voxels are there but hidden until switched on. No viewer is spawned
    and nothing goes over the network. Returns `path`.
    """
    import rerun as rr

    if not frames:
        raise CloserangeError("write_recording: no frames to record")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stamps = np.array([frame.stamp for frame in frames])
    absolute = bool(np.all(stamps > config.absolute_stamp_after))

    rec = rr.RecordingStream("closerange", send_properties=False)
    rec.set_log_time_enabled(False)
    rec.save(path, default_blueprint=_blueprint())
    try:
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log(
            "world/points",
            rr.AnnotationContext(
                [
                    rr.AnnotationInfo(id=label, label=name, color=LABEL_COLOURS[label])
                    for label, name in (
                        (LABEL_NONE, "unlabelled"),
                        (LABEL_OBSTACLE, "obstacle"),
                        (LABEL_ROBOT, "robot"),
                        (LABEL_FLOOR, "floor"),
                    )
                ]
            ),
            static=True,
        )
        for name, colour in DISTANCE_SERIES:
            rec.log(
                f"scalars/distance/{name}", rr.SeriesLines(colors=[colour], names=[name.replace("_", " ")]), static=True
            )
        rec.log("scalars/speed_factor", rr.SeriesLines(colors=[(40, 120, 180)], names=["speed factor"]), static=True)

        references: dict[str, F64] = {}
        sensor_poses: dict[str, F64] = {}
        sensor_shapes: dict[str, _SensorShape] = {}
        line_shown = False
        platform_path: list[F64] = []
        for frame in frames:
            rec.set_time("frame", sequence=frame.frame)
            if absolute:
                rec.set_time("stamp", timestamp=frame.stamp)
            else:
                rec.set_time("stamp", duration=frame.stamp)
            if frame.T_world_base is not None:
                T = frame.T_world_base
                for entity in BASE_ENTITIES:
                    rec.log(entity, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
                if not platform_path or np.linalg.norm(platform_path[-1] - T[:3, 3]) > 1e-4:
                    platform_path.append(T[:3, 3].copy())
                    if len(platform_path) > 1:
                        rec.log(
                            "world/platform_path",
                            rr.LineStrips3D([np.array(platform_path)], colors=[(90, 90, 90)], radii=[0.01]),
                        )
            _log_robot(rec, frame, references, config)
            _log_sensors(rec, frame, sensor_poses, sensor_shapes, config)
            half = frame.resolution / 2
            for kind, (box_colour, fill) in VOXEL_STYLE.items():
                centres = getattr(frame, f"{kind}_centres")
                rec.log(
                    f"world/voxels/{kind}",
                    rr.Boxes3D(
                        centers=centres.astype(np.float32),
                        half_sizes=[(half, half, half)] if len(centres) else [],
                        colors=[box_colour] if len(centres) else [],
                        fill_mode=fill,
                    ),
                )
            if frame.robot_point is not None and frame.obstacle_point is not None:  # frame.has_distance_line
                rec.log(
                    "world/min_distance",
                    rr.LineStrips3D(
                        [np.stack([frame.robot_point, frame.obstacle_point])],
                        colors=[(255, 220, 0)],
                        radii=[config.line_radius],
                        labels=[f"{frame.min_distance:.3f} m" if frame.min_distance is not None else ""],
                    ),
                )
                line_shown = True
            elif line_shown:
                rec.log("world/min_distance", rr.Clear(recursive=False))
                line_shown = False
            for name, _ in DISTANCE_SERIES:
                value = getattr(frame, name)
                if value is not None:
                    rec.log(f"scalars/distance/{name}", rr.Scalars(value))
            for name, age in frame.data_age.items():
                if age is not None:
                    rec.log(f"scalars/data_age/{_entity(name)}", rr.Scalars(age))
            if frame.speed_factor is not None:
                rec.log("scalars/speed_factor", rr.Scalars(frame.speed_factor))
        rec.flush()
    finally:
        rec.disconnect()
    return path


def _log_robot(rec: rr.RecordingStream, frame: FrameView, references: dict[str, F64], config: RecordingConfig) -> None:
    """Each link's mesh once, then only its rigid motion from that first pose."""
    import rerun as rr

    for index, (name, (vertices, faces)) in enumerate(zip(frame.link_names, frame.robot_meshes)):
        entity = f"world/robot/{_entity(name)}"
        reference = references.get(name)
        motion = None if reference is None else rigid_motion(reference, vertices, config.rigid_tolerance)
        if motion is None:
            colour = ROBOT_COLOURS[0] if index == 0 else ROBOT_COLOURS[1 + (index - 1) % 2]
            rec.log(
                entity,
                rr.Mesh3D(
                    vertex_positions=vertices.astype(np.float32),
                    triangle_indices=faces.astype(np.uint32),
                    vertex_normals=_vertex_normals(vertices, faces),
                    albedo_factor=colour,
                ),
            )
            references[name] = vertices
            motion = (np.eye(3), np.zeros(3))
        rec.log(entity, rr.Transform3D(translation=motion[1], mat3x3=motion[0]))


#: What a sensor's drawn field of view depends on (redrawn when it changes).
_SensorShape = tuple[str | int | float | None, ...]


def _log_sensors(
    rec: rr.RecordingStream,
    frame: FrameView,
    poses: dict[str, F64],
    shapes: dict[str, _SensorShape],
    config: RecordingConfig,
) -> None:
    import rerun as rr

    for sensor in frame.sensors:
        entity = f"world/sensors/{_entity(sensor.name)}"
        T = sensor.T_base_sensor
        if sensor.name not in poses or not np.array_equal(poses[sensor.name], T):
            rec.log(entity, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
            poses[sensor.name] = T
        shape: _SensorShape = (
            sensor.kind,
            sensor.width,
            sensor.height,
            sensor.fx,
            sensor.fy,
            sensor.cx,
            sensor.cy,
            sensor.range_max,
            sensor.angle_min,
            sensor.angle_increment,
            sensor.count,
            sensor.elevation_min,
            sensor.elevation_max,
        )
        if shapes.get(sensor.name) != shape:
            if sensor.kind == "depth_camera":
                # SensorView requires these of a camera
                assert sensor.fx is not None and sensor.fy is not None
                assert sensor.cx is not None and sensor.cy is not None
                rec.log(
                    f"{entity}/frustum",
                    rr.Pinhole(
                        focal_length=[sensor.fx, sensor.fy],
                        principal_point=[sensor.cx, sensor.cy],
                        width=sensor.width,
                        height=sensor.height,
                        camera_xyz=rr.ViewCoordinates.RDF,
                        image_plane_distance=config.image_plane_distance,
                    ),
                )
            else:
                rec.log(
                    f"{entity}/frustum",
                    rr.LineStrips3D(_fan_strips(sensor, config), colors=[(90, 160, 255)], radii=[0.004]),
                )
            shapes[sensor.name] = shape
        keep = _subsample(len(sensor.points_base), config.max_points_per_sensor)
        rec.log(
            f"world/points/{_entity(sensor.name)}",
            rr.Points3D(
                sensor.points_base[keep].astype(np.float32),
                class_ids=sensor.labels[keep].astype(np.uint16),
                radii=[config.point_radius],
            ),
        )

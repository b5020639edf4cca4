"""Pictures and the interactive recording of one run: what `closerange demo` shows a person.

The pipeline hands this package one `FrameView` per fused frame: plain arrays in the robot
base frame B, nothing that needs the C++ core. `closerange.viz.figures` draws Figure 7-like
snapshots (paper §5) and a distance plot with matplotlib; `closerange.viz.recording` writes a
Rerun recording. Both import their heavy libraries only when called.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

from closerange.errors import CloserangeError

#: Point labels of `SensorView.labels`.
LABEL_NONE = 0
LABEL_OBSTACLE = 1
LABEL_ROBOT = 2
LABEL_FLOOR = 3

SENSOR_KINDS = ("depth_camera", "laser_scanner", "lidar")

#: A triangle mesh: vertices (V, 3) float64 [m], faces (F, 3) int32.
F64: TypeAlias = npt.NDArray[np.float64]
Mesh: TypeAlias = tuple[F64, npt.NDArray[np.int32]]

__all__ = [
    "LABEL_FLOOR",
    "LABEL_NONE",
    "LABEL_OBSTACLE",
    "LABEL_ROBOT",
    "FrameView",
    "SensorView",
    "distance_plot",
    "figure7_sequence",
    "write_recording",
]


def _points(owner: str, name: str, value: Any) -> F64:
    """`value` as an (N, 3) float64 array; None or an empty sequence gives (0, 3)."""
    if value is None:
        return np.zeros((0, 3))
    array = np.asarray(value, dtype=np.float64)
    if array.size == 0:
        return np.zeros((0, 3))
    if array.ndim != 2 or array.shape[1] != 3:
        raise CloserangeError(f"{owner}.{name}: expected an (N, 3) array, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise CloserangeError(f"{owner}.{name}: holds NaN or infinite values")
    return array


def _point(owner: str, name: str, value: Any) -> F64 | None:
    if value is None:
        return None
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise CloserangeError(f"{owner}.{name}: expected a finite (3,) point, got {value!r}")
    return array


def _number(owner: str, name: str, value: Any) -> float | None:
    if value is None:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise CloserangeError(f"{owner}.{name}: expected a number or None, got {value!r}") from None
    if not np.isfinite(number):
        raise CloserangeError(f"{owner}.{name}: expected a finite number, got {value!r}")
    return number


@dataclass(frozen=True, eq=False)
class SensorView:
    """One sensor in one fused frame, as drawn: its pose, field of view and measured points.

    name : the setup's sensor name.
    kind : "depth_camera" | "laser_scanner" | "lidar".
    T_base_sensor : (4, 4) float64, maps points from the sensor frame (optical frame for a
        camera: z forward, x right, y down; x forward, z up for a scanner) into B.
    points_base : (N, 3) float64 [m], measured points in B.
    labels : (N,) uint8, per point LABEL_NONE / LABEL_OBSTACLE / LABEL_ROBOT / LABEL_FLOOR.
    Cameras: width, height [px], fx, fy, cx, cy [px], range_max [m] (z-depth).
    Scanners and lidars: angle_min, angle_increment [rad] (about z from x), count (beams),
    range_max [m]; a lidar may give elevation_min, elevation_max [rad] too.
    """

    name: str
    kind: str
    T_base_sensor: F64
    points_base: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    labels: npt.NDArray[np.uint8] = field(default_factory=lambda: np.zeros(0, np.uint8))
    width: int | None = None
    height: int | None = None
    fx: float | None = None
    fy: float | None = None
    cx: float | None = None
    cy: float | None = None
    range_max: float | None = None
    angle_min: float | None = None
    angle_increment: float | None = None
    count: int | None = None
    elevation_min: float | None = None
    elevation_max: float | None = None

    def __post_init__(self) -> None:
        owner = f"SensorView {self.name!r}"
        if self.kind not in SENSOR_KINDS:
            raise CloserangeError(f"{owner}.kind: expected one of {', '.join(SENSOR_KINDS)}, got {self.kind!r}")
        T = np.asarray(self.T_base_sensor, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise CloserangeError(f"{owner}.T_base_sensor: expected a finite (4, 4) matrix, got shape {T.shape}")
        object.__setattr__(self, "T_base_sensor", T)
        points = _points(owner, "points_base", self.points_base)
        object.__setattr__(self, "points_base", points)
        labels = np.asarray(self.labels)
        if labels.size == 0:
            labels = np.zeros(0, np.uint8)
        if labels.shape != (len(points),):
            raise CloserangeError(f"{owner}.labels: expected shape ({len(points)},), got {labels.shape}")
        if labels.size and (labels.min() < 0 or labels.max() > LABEL_FLOOR):
            raise CloserangeError(f"{owner}.labels: values must be 0..{LABEL_FLOOR}")
        object.__setattr__(self, "labels", labels.astype(np.uint8))
        needed: tuple[str, ...]
        if self.kind == "depth_camera":
            needed = ("width", "height", "fx", "fy", "cx", "cy", "range_max")
        else:
            needed = ("angle_min", "angle_increment", "count", "range_max")
        for key in needed:
            if getattr(self, key) is None:
                raise CloserangeError(f"{owner}.{key}: required for a {self.kind}")
        for key in (
            "fx",
            "fy",
            "cx",
            "cy",
            "range_max",
            "angle_min",
            "angle_increment",
            "elevation_min",
            "elevation_max",
        ):
            object.__setattr__(self, key, _number(owner, key, getattr(self, key)))
        for key in ("width", "height", "count"):
            value = getattr(self, key)
            if value is not None and (int(value) != value or value < 1):
                raise CloserangeError(f"{owner}.{key}: expected a positive integer, got {value!r}")
            object.__setattr__(self, key, None if value is None else int(value))
        if self.range_max is not None and self.range_max <= 0:
            raise CloserangeError(f"{owner}.range_max: must be > 0, got {self.range_max}")


@dataclass(frozen=True, eq=False)
class FrameView:
    """What is drawn of one fused frame; every array is in the robot base frame B [m].

    frame : fused frame number (from 0); stamp : its time [s].
    robot_meshes : per link (vertices (V, 3) float64 in B, faces (F, 3) int32), same order as
        link_names.
    resolution : voxel edge r [m]; the *_centres arrays hold voxel centres, (N, 3) float64.
    measured_centres : obstacle voxels holding a measured obstacle point (∪ P_i), drawn red.
    occluded_centres : the other obstacle voxels of O(t), drawn transparent.
    free_centres, reachable_centres : F(t) and C(t), optional (recording only).
    min_distance, min_distance_bound [m], robot_point, obstacle_point (3,): None when O(t) is
        empty; the minimum-distance line goes robot_point → obstacle_point.
    speed_factor [0, 1], protective_distance [m]: speed and separation monitoring, or None.
    min_distance_now, min_distance_unseen_bound [m]: the data-age-corrected bound and the bound to
        O(t) ∪ unknown (SPEC §1.8, §1.10), or None; data_age {sensor: s}.
    T_world_base : (4, 4) the platform's pose in the odometry (world) frame at the stamp, or None.
    """

    frame: int
    stamp: float
    robot_meshes: list[Mesh] = field(default_factory=list)
    link_names: list[str] = field(default_factory=list)
    resolution: float = 0.1
    measured_centres: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    occluded_centres: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    free_centres: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    reachable_centres: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    min_distance: float | None = None
    min_distance_bound: float | None = None
    robot_point: F64 | None = None
    obstacle_point: F64 | None = None
    speed_factor: float | None = None
    protective_distance: float | None = None
    sensors: list[SensorView] = field(default_factory=list)
    min_distance_now: float | None = None
    min_distance_unseen_bound: float | None = None
    data_age: dict[str, float | None] = field(default_factory=dict)
    T_world_base: F64 | None = None

    def __post_init__(self) -> None:
        owner = f"FrameView {self.frame}"
        if int(self.frame) != self.frame or self.frame < 0:
            raise CloserangeError(f"{owner}.frame: expected an integer >= 0, got {self.frame!r}")
        object.__setattr__(self, "frame", int(self.frame))
        object.__setattr__(self, "stamp", _number(owner, "stamp", self.stamp))
        if self.stamp is None:
            raise CloserangeError(f"{owner}.stamp: required")
        resolution = _number(owner, "resolution", self.resolution)
        if resolution is None or resolution <= 0:
            raise CloserangeError(f"{owner}.resolution: must be > 0, got {self.resolution!r}")
        object.__setattr__(self, "resolution", resolution)
        if len(self.robot_meshes) != len(self.link_names):
            raise CloserangeError(
                f"{owner}.link_names: {len(self.link_names)} names for {len(self.robot_meshes)} robot meshes"
            )
        meshes = []
        for name, mesh in zip(self.link_names, self.robot_meshes):
            if len(mesh) != 2:
                raise CloserangeError(f"{owner}.robot_meshes[{name!r}]: expected (vertices, faces)")
            vertices = _points(owner, f"robot_meshes[{name!r}] vertices", mesh[0])
            faces = np.asarray(mesh[1])
            if faces.size == 0:
                faces = np.zeros((0, 3), np.int32)
            if faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer):
                raise CloserangeError(
                    f"{owner}.robot_meshes[{name!r}] faces: expected an (F, 3) "
                    f"integer array, got shape {faces.shape} {faces.dtype}"
                )
            if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
                raise CloserangeError(
                    f"{owner}.robot_meshes[{name!r}] faces: index out of range 0..{len(vertices) - 1}"
                )
            meshes.append((vertices, faces.astype(np.int32)))
        object.__setattr__(self, "robot_meshes", meshes)
        object.__setattr__(self, "link_names", [str(n) for n in self.link_names])
        for key in ("measured_centres", "occluded_centres", "free_centres", "reachable_centres"):
            object.__setattr__(self, key, _points(owner, key, getattr(self, key)))
        for key in ("robot_point", "obstacle_point"):
            object.__setattr__(self, key, _point(owner, key, getattr(self, key)))
        for key in (
            "min_distance",
            "min_distance_bound",
            "speed_factor",
            "protective_distance",
            "min_distance_now",
            "min_distance_unseen_bound",
        ):
            object.__setattr__(self, key, _number(owner, key, getattr(self, key)))
        object.__setattr__(
            self, "data_age", {str(k): _number(owner, f"data_age[{k!r}]", v) for k, v in dict(self.data_age).items()}
        )
        if self.T_world_base is not None:
            T = np.asarray(self.T_world_base, np.float64)
            if T.shape != (4, 4) or not np.isfinite(T).all():
                raise CloserangeError(f"{owner}.T_world_base: expected a finite (4, 4) array or None")
            object.__setattr__(self, "T_world_base", T)
        for sensor in self.sensors:
            if not isinstance(sensor, SensorView):
                raise CloserangeError(f"{owner}.sensors: expected SensorView items, got {type(sensor).__name__}")
        object.__setattr__(self, "sensors", list(self.sensors))

    @property
    def has_distance_line(self) -> bool:
        """True when both ends of the minimum-distance line are known."""
        return self.robot_point is not None and self.obstacle_point is not None


def __getattr__(name: str) -> Any:
    """Lazy access to the drawing functions, so that importing closerange.viz stays light."""
    if name in ("figure7_sequence", "distance_plot", "render_snapshot"):
        from closerange.viz import figures

        return getattr(figures, name)
    if name == "write_recording":
        from closerange.viz import recording

        return recording.write_recording
    raise AttributeError(f"module 'closerange.viz' has no attribute {name!r}")

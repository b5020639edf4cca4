"""closerange C++ core (private: use the `closerange` package)"""

from collections.abc import Mapping, Sequence
import enum
import os
import pathlib
from typing import Annotated, Final, overload

import numpy
from numpy.typing import NDArray


class Box:
    """An axis-aligned box [min, max] in B [m]."""

    def __init__(self, min: Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')], max: Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]) -> None: ...

    @property
    def min(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
        """(3,) float64 [m]"""

    @min.setter
    def min(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')], /) -> None: ...

    @property
    def max(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
        """(3,) float64 [m]"""

    @max.setter
    def max(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')], /) -> None: ...

class Lattice:
    """Voxel lattice aligned with OctoMap keys: cell k covers [k·r, (k+1)·r)."""

    def __init__(self, resolution: float, min: Sequence[float], max: Sequence[float]) -> None:
        """Lattice over the box [min, max] (m), widened outward to whole cells."""

    KEY_OFFSET: Final[int] = ...
    """
    OctoMap's key of cell 0: cell indices lie in [-KEY_OFFSET, KEY_OFFSET - 1]
    """

    @staticmethod
    def cell_range(resolution: float, min: Sequence[float], max: Sequence[float]) -> tuple[Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')], Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]]:
        """
        first and last cell index per axis ((3,), (3,) float64, whole numbers) of the box widened outward, before the key-range check
        """

    @property
    def resolution(self) -> float: ...

    @property
    def min_cell(self) -> Annotated[NDArray[numpy.int32], dict(shape=(3), order='C')]:
        """(3,) int first cell index per axis"""

    @property
    def dims(self) -> Annotated[NDArray[numpy.int32], dict(shape=(3), order='C')]:
        """(3,) int cells per axis"""

    @property
    def size(self) -> int: ...

    def cell_of(self, point: Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]) -> Annotated[NDArray[numpy.int32], dict(shape=(3), order='C')]:
        """cell index floor(p / r) of a point (3,) [m]"""

    def centre(self, cell: Annotated[NDArray[numpy.int32], dict(shape=(3), order='C')]) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
        """centre (3,) [m] of a cell"""

class PlatformConfig:
    """An omnidirectional base: its maximum velocities."""

    def __init__(self, max_velocity_x: float = 1.0, max_velocity_y: float = 1.0, max_velocity_yaw: float = 1.5) -> None: ...

    @property
    def max_velocity_x(self) -> float:
        """[m/s] along B's x axis"""

    @max_velocity_x.setter
    def max_velocity_x(self, arg: float, /) -> None: ...

    @property
    def max_velocity_y(self) -> float:
        """[m/s] along B's y axis"""

    @max_velocity_y.setter
    def max_velocity_y(self, arg: float, /) -> None: ...

    @property
    def max_velocity_yaw(self) -> float:
        """[rad/s] about B's z axis"""

    @max_velocity_yaw.setter
    def max_velocity_yaw(self, arg: float, /) -> None: ...

class RobotModelConfig:
    """The robot of a setup (SPEC §3.1 `robot`)."""

    def __init__(self) -> None: ...

    @property
    def urdf(self) -> pathlib.Path: ...

    @urdf.setter
    def urdf(self, arg: str | os.PathLike, /) -> None: ...

    @property
    def package_paths(self) -> dict[str, pathlib.Path]:
        """package name -> folder (assigned whole)"""

    @package_paths.setter
    def package_paths(self, arg: Mapping[str, str | os.PathLike], /) -> None: ...

    @property
    def base_frame(self) -> str: ...

    @base_frame.setter
    def base_frame(self, arg: str, /) -> None: ...

    @property
    def platform(self) -> PlatformConfig | None:
        """PlatformConfig or None"""

    @platform.setter
    def platform(self, arg: PlatformConfig | None, /) -> None: ...

    @property
    def joint_velocity(self) -> dict[str, float]:
        """joint -> velocity limit override [rad/s or m/s] (assigned whole)"""

    @joint_velocity.setter
    def joint_velocity(self, arg: Mapping[str, float], /) -> None: ...

class JointType(enum.Enum):
    revolute = 0

    continuous = 1

    prismatic = 2

    fixed = 3

class Joint:
    """
    One URDF joint, as read (limits ±inf for continuous, max_velocity +inf when absent).
    """

    @property
    def name(self) -> str: ...

    @property
    def type(self) -> JointType: ...

    @property
    def parent_link(self) -> int:
        """index into RobotModel.link_names"""

    @property
    def child_link(self) -> int: ...

    @property
    def T_parent_joint(self) -> Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='C')]:
        """(4, 4) float64"""

    @property
    def axis(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
        """(3,) unit axis in the joint frame"""

    @property
    def lower(self) -> float:
        """[rad or m]"""

    @property
    def upper(self) -> float:
        """[rad or m]"""

    @property
    def max_velocity(self) -> float:
        """[rad/s or m/s]; a mimic joint's is |multiplier| · the master's"""

    @property
    def mimic_of(self) -> str | None: ...

    @property
    def mimic_multiplier(self) -> float: ...

    @property
    def mimic_offset(self) -> float: ...

    def __repr__(self) -> str: ...

class JointMotion:
    """A moving joint at the current state, in B (SPEC §1.2)."""

    @property
    def name(self) -> str: ...

    @property
    def prismatic(self) -> bool: ...

    @property
    def axis_base(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
        """(3,) unit axis in B"""

    @property
    def origin_base(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
        """(3,) a point on the axis in B [m]"""

    @property
    def lower_delta(self) -> float:
        """≤ 0 [rad or m], from the current position"""

    @property
    def upper_delta(self) -> float:
        """≥ 0 [rad or m]"""

    @property
    def max_velocity(self) -> float:
        """[rad/s or m/s]"""

    @property
    def child_link(self) -> int: ...

    @property
    def parent_joint(self) -> int:
        """
        index into motions of the next moving joint towards the root, -1 at the root
        """

    def __repr__(self) -> str: ...

class RobotStateData:
    """The robot at one joint state, in B (poses, motions)."""

    @property
    def T_base_link(self) -> list[Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='C')]]:
        """
        list of (4, 4) float64: pose of every link in B (RobotModel.link_names order)
        """

    @property
    def motions(self) -> list[JointMotion]:
        """moving joints, leaves to root; the platform's yaw, y, x last"""

    @property
    def link_motion(self) -> list[int]:
        """per link: index of the nearest moving joint above it, or -1"""

class RobotState(RobotStateData):
    """The robot at one joint state, in B."""

    @property
    def link_names(self) -> list[str]: ...

    def link_pose(self, name: str) -> Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='C')]:
        """(4, 4) float64 pose of link `name` in B"""

class RobotModel:
    """
    A robot from a URDF file (SPEC §1.1): kinematic tree, limits, collision geometry. Immutable.
    """

    def __init__(self, urdf: str | os.PathLike, package_paths: Mapping[str, str | os.PathLike] = {}, base_frame: str = 'base_link', platform: Mapping[str, float] | None = None, joint_velocity: Mapping[str, float] = {}) -> None:
        """
        Loads `urdf`; package_paths maps package names to folders for package:// URIs; platform: {x, y, yaw} maximum velocities [m/s, m/s, rad/s] of an omnidirectional base, or None; joint_velocity: per-joint overrides of the URDF velocity limits.
        """

    @property
    def joint_names(self) -> list[str]:
        """actuated joints: the order of a joint vector q"""

    @property
    def link_names(self) -> list[str]: ...

    @property
    def joints(self) -> list[Joint]:
        """every URDF joint (fixed ones too)"""

    def link_index(self, name: str) -> int:
        """-1 when absent"""

    @overload
    def state(self, q: Mapping[str, float]) -> RobotState:
        """forward kinematics from {joint name: position [rad or m]}"""

    @overload
    def state(self, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]) -> RobotState:
        """forward kinematics from q: (n,) float64 in joint_names order"""

    def collision_mesh(self, link: str) -> tuple[Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')], Annotated[NDArray[numpy.int32], dict(shape=(None, 3), order='C')]]:
        """(V, 3) float64 [m] vertices in the link frame, (F, 3) int32 faces"""

    def collision_meshes_base(self, state: RobotStateData) -> list[tuple[Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')], Annotated[NDArray[numpy.int32], dict(shape=(None, 3), order='C')]]]:
        """
        per link (RobotModel.link_names order): (V, 3) float64 vertices in B, (F, 3) int32 faces
        """

    def sample_points_link(self, link: str, spacing: float = 0.05) -> Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')]:
        """(N, 3) float64 [m] surface points in the link frame"""

    def sample_points_base(self, state: RobotStateData, spacing: float = 0.05) -> tuple[Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')], Annotated[NDArray[numpy.int32], dict(shape=(None,), order='C')]]:
        """
        surface points about `spacing` [m] apart: (N, 3) float64 in B, (N,) int32 link index
        """

class DepthCamera:
    """Pinhole depth camera, optical frame (z forward, x right, y down)."""

    @overload
    def __init__(self) -> None: ...

    @overload
    def __init__(self, width: int, height: int, fx: float, fy: float, cx: float, cy: float, range_min: float, range_max: float) -> None:
        """Intrinsics [px]; range bounds the z-depth [m]."""

    @staticmethod
    def from_fov(width: int, height: int, horizontal_rad: float, vertical_rad: float, range_min: float, range_max: float) -> DepthCamera:
        """
        Intrinsics from opening angles [rad]: fx = (w/2)/tan(h/2), cx = (w − 1)/2.
        """

    @property
    def width(self) -> int: ...

    @width.setter
    def width(self, arg: int, /) -> None: ...

    @property
    def height(self) -> int: ...

    @height.setter
    def height(self, arg: int, /) -> None: ...

    @property
    def fx(self) -> float: ...

    @fx.setter
    def fx(self, arg: float, /) -> None: ...

    @property
    def fy(self) -> float: ...

    @fy.setter
    def fy(self, arg: float, /) -> None: ...

    @property
    def cx(self) -> float: ...

    @cx.setter
    def cx(self, arg: float, /) -> None: ...

    @property
    def cy(self) -> float: ...

    @cy.setter
    def cy(self, arg: float, /) -> None: ...

    @property
    def width_rays(self) -> int:
        """columns of the ray grid"""

    @property
    def height_rays(self) -> int:
        """rows of the ray grid"""

    @property
    def range_min(self) -> float:
        """[m] (cameras: z-depth; scanners: along the beam)"""

    @range_min.setter
    def range_min(self, arg: float, /) -> None: ...

    @property
    def range_max(self) -> float:
        """[m]"""

    @range_max.setter
    def range_max(self, arg: float, /) -> None: ...

    def rays(self) -> NDArray[numpy.float64]:
        """
        (H, W, 3) float64 ray directions in the sensor frame (cameras: z = 1; scanners: unit)
        """

    def project(self, points: Annotated[NDArray[numpy.float64], dict(shape=(None, 3), writable=False)]) -> NDArray[numpy.float64]:
        """
        points (N, 3) [m] in the sensor frame -> (N, 3) float64 (u, v, value); NaN rows where not projectable
        """

class LaserScanner:
    """
    Planar laser scanner (x forward, z up); beam k at angle_min + k·increment.
    """

    def __init__(self, angle_min: float, angle_increment: float, count: int, range_min: float, range_max: float) -> None:
        """Angles [rad], ranges along the beam [m]."""

    @property
    def angle_min(self) -> float: ...

    @angle_min.setter
    def angle_min(self, arg: float, /) -> None: ...

    @property
    def angle_increment(self) -> float: ...

    @angle_increment.setter
    def angle_increment(self, arg: float, /) -> None: ...

    @property
    def count(self) -> int: ...

    @count.setter
    def count(self, arg: int, /) -> None: ...

    @property
    def width_rays(self) -> int:
        """columns of the ray grid"""

    @property
    def height_rays(self) -> int:
        """rows of the ray grid"""

    @property
    def range_min(self) -> float:
        """[m] (cameras: z-depth; scanners: along the beam)"""

    @range_min.setter
    def range_min(self, arg: float, /) -> None: ...

    @property
    def range_max(self) -> float:
        """[m]"""

    @range_max.setter
    def range_max(self, arg: float, /) -> None: ...

    def rays(self) -> NDArray[numpy.float64]:
        """
        (H, W, 3) float64 ray directions in the sensor frame (cameras: z = 1; scanners: unit)
        """

    def project(self, points: Annotated[NDArray[numpy.float64], dict(shape=(None, 3), writable=False)]) -> NDArray[numpy.float64]:
        """
        points (N, 3) [m] in the sensor frame -> (N, 3) float64 (u, v, value); NaN rows where not projectable
        """

class Lidar:
    """
    Multi-beam spherical lidar (x forward, z up): azimuth columns × elevation rows.
    """

    def __init__(self, azimuth_min: float, azimuth_increment: float, azimuth_count: int, elevation_min: float, elevation_increment: float, elevation_count: int, range_min: float, range_max: float) -> None:
        """Angles [rad], ranges along the beam [m]."""

    @property
    def azimuth_min(self) -> float: ...

    @azimuth_min.setter
    def azimuth_min(self, arg: float, /) -> None: ...

    @property
    def azimuth_increment(self) -> float: ...

    @azimuth_increment.setter
    def azimuth_increment(self, arg: float, /) -> None: ...

    @property
    def azimuth_count(self) -> int: ...

    @azimuth_count.setter
    def azimuth_count(self, arg: int, /) -> None: ...

    @property
    def elevation_min(self) -> float: ...

    @elevation_min.setter
    def elevation_min(self, arg: float, /) -> None: ...

    @property
    def elevation_increment(self) -> float: ...

    @elevation_increment.setter
    def elevation_increment(self, arg: float, /) -> None: ...

    @property
    def elevation_count(self) -> int: ...

    @elevation_count.setter
    def elevation_count(self, arg: int, /) -> None: ...

    @property
    def width_rays(self) -> int:
        """columns of the ray grid"""

    @property
    def height_rays(self) -> int:
        """rows of the ray grid"""

    @property
    def range_min(self) -> float:
        """[m] (cameras: z-depth; scanners: along the beam)"""

    @range_min.setter
    def range_min(self, arg: float, /) -> None: ...

    @property
    def range_max(self) -> float:
        """[m]"""

    @range_max.setter
    def range_max(self, arg: float, /) -> None: ...

    def rays(self) -> NDArray[numpy.float64]:
        """
        (H, W, 3) float64 ray directions in the sensor frame (cameras: z = 1; scanners: unit)
        """

    def project(self, points: Annotated[NDArray[numpy.float64], dict(shape=(None, 3), writable=False)]) -> NDArray[numpy.float64]:
        """
        points (N, 3) [m] in the sensor frame -> (N, 3) float64 (u, v, value); NaN rows where not projectable
        """

class InvalidPolicy(enum.Enum):
    """What a ray without a return proves (SPEC §3.1 `invalid`)."""

    unknown = 0

    free = 1

    obstacle = 2

class NoiseModel:
    """σ = s0 + s1·z + s2·z² [m]; free space ends k·σ short of a return."""

    def __init__(self, s0: float = 0.0, s1: float = 0.0, s2: float = 0.0, k: float = 3.0) -> None: ...

    @property
    def s0(self) -> float: ...

    @s0.setter
    def s0(self, arg: float, /) -> None: ...

    @property
    def s1(self) -> float: ...

    @s1.setter
    def s1(self, arg: float, /) -> None: ...

    @property
    def s2(self) -> float: ...

    @s2.setter
    def s2(self, arg: float, /) -> None: ...

    @property
    def k(self) -> float: ...

    @k.setter
    def k(self, arg: float, /) -> None: ...

    def sigma(self, range: float) -> float: ...

class Sensor:
    """A mounted sensor: its model, the link it is on and its pose there."""

    def __init__(self, name: str, model: DepthCamera | LaserScanner | Lidar, frame: str, T_frame_sensor: Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='F')], invalid: InvalidPolicy = InvalidPolicy.unknown, noise: NoiseModel = ..., timeout: float = 0.5) -> None:
        """
        model: DepthCamera | LaserScanner | Lidar; T_frame_sensor (4, 4): the sensor frame in `frame`; timeout [s]
        """

    @property
    def name(self) -> str: ...

    @name.setter
    def name(self, arg: str, /) -> None: ...

    @property
    def model(self) -> DepthCamera | LaserScanner | Lidar: ...

    @model.setter
    def model(self, arg: DepthCamera | LaserScanner | Lidar, /) -> None: ...

    @property
    def frame(self) -> str: ...

    @frame.setter
    def frame(self, arg: str, /) -> None: ...

    @property
    def T_frame_sensor(self) -> Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='C')]:
        """(4, 4) float64"""

    @T_frame_sensor.setter
    def T_frame_sensor(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='F')], /) -> None: ...

    @property
    def invalid(self) -> InvalidPolicy: ...

    @invalid.setter
    def invalid(self, arg: InvalidPolicy, /) -> None: ...

    @property
    def noise(self) -> NoiseModel: ...

    @noise.setter
    def noise(self, arg: NoiseModel, /) -> None: ...

    @property
    def timeout(self) -> float:
        """[s]"""

    @timeout.setter
    def timeout(self, arg: float, /) -> None: ...

def depth_image_to_range(camera: DepthCamera, width: int, height: int, encoding: str, is_bigendian: bool, step: int, data: bytes) -> NDArray[numpy.float32]:
    """
    REP 118 depth image (32FC1 m or 16UC1 mm) -> (H, W) float32 z-depth [m], NaN = no return. ValueError for a wrong size, unknown encoding or data cut short.
    """

def laser_scan_to_range(scanner: LaserScanner, ranges: Annotated[NDArray[numpy.float32], dict(shape=(None,), order='C', device='cpu', writable=False)]) -> NDArray[numpy.float32]:
    """
    LaserScan ranges (N,) float32 [m] -> (1, N) float32; NaN, inf, above range_max -> NaN.
    """

def point_cloud_to_range(lidar: Lidar, points: Annotated[NDArray[numpy.float64], dict(shape=(None, 3), writable=False)]) -> NDArray[numpy.float32]:
    """
    Points (N, 3) [m] in the lidar frame -> (H, W) float32 distance, nearest point per beam, NaN = none.
    """

def render(model: DepthCamera | LaserScanner | Lidar, meshes_sensor: Sequence[tuple[Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')], Annotated[NDArray[numpy.int32], dict(shape=(None, 3), order='C')]]]) -> tuple[NDArray[numpy.float32], NDArray[numpy.int32]]:
    """
    Renders meshes [(V, 3) float64 vertices [m], (F, 3) int32 faces] given in the sensor frame with the model's projection -> (range (H, W) float32, NaN = nothing; mesh_id (H, W) int32, -1 = none). No range limits are applied.
    """

class RayCaster:
    """BVH over the triangles of several meshes; immutable, thread-safe."""

    def __init__(self, meshes: Sequence[tuple[Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')], Annotated[NDArray[numpy.int32], dict(shape=(None, 3), order='C')]]]) -> None:
        """meshes: list of ((V, 3) float64 [m], (F, 3) int32)"""

    def cast(self, origins: Annotated[NDArray[numpy.float64], dict(shape=(None, 3), writable=False)], directions: Annotated[NDArray[numpy.float64], dict(shape=(None, 3), writable=False)], max_distance: float) -> tuple[NDArray[numpy.float64], NDArray[numpy.int32]]:
        """
        origins, directions (N, 3) [m] -> (distance (N,) float64 along the normalised direction, NaN = miss; mesh (N,) int32, -1 = miss)
        """

class ReachableSet:
    """C(t): min time to reach per lattice cell and the binary set."""

    @property
    def count(self) -> int:
        """number of reachable cells"""

    @property
    def min_time(self) -> NDArray[numpy.float32]:
        """
        (nz, ny, nx) float32 min time to reach [s], +inf = unreachable; [z, y, x] from lattice.min_cell
        """

    @property
    def reachable(self) -> NDArray[numpy.uint8]:
        """(nz, ny, nx) uint8 mask of C(t), 1 = reachable"""

    @property
    def sweep_cell(self) -> float:
        """internal sweep cell edge used [m]"""

class ReachabilityGrid:
    """Reachability grid C(t) of SPEC §1.2 (conservative joint-space sweep)."""

    def __init__(self, horizon: float = 0.5, point_radius: float = 0.05, sweep_cell: float = 0.0, step_fraction: float = 1.0, time_step: float = 0.05, leaf_collapse: float = 0.3) -> None:
        """
        horizon [s]; point_radius [m]: every geometry point lies within it of an input point; sweep_cell [m]: internal cell target (0 = the lattice resolution); step_fraction: sweep step in cells; time_step [s]: time flooring; leaf_collapse [m]: leaf subtrees moving at most this far are swept as grown balls (0 = every joint)
        """

    def compute(self, lattice: Lattice, state: RobotStateData, points_base: Annotated[NDArray[numpy.float64], dict(shape=(None, 3), writable=False)], link_of_point: Sequence[int]) -> ReachableSet:
        """
        points_base: (N, 3) float64 [m] in B; link_of_point: (N,) int link indices. Returns a ReachableSet.
        """

class RayLabel(enum.IntEnum):
    """
    Self-filter label of a ray (an IntEnum: the uint8 values of SelfFilter.apply)
    """

    none = 0

    obstacle = 1

    robot = 2

    floor = 3

class Floor:
    """
    The floor plane z = `z` in B; points less than `margin` above it are floor.
    """

    def __init__(self, z: float = 0.0, margin: float = 0.05) -> None: ...

    @property
    def z(self) -> float:
        """[m]"""

    @z.setter
    def z(self, arg: float, /) -> None: ...

    @property
    def margin(self) -> float:
        """[m]"""

    @margin.setter
    def margin(self, arg: float, /) -> None: ...

class SelfFilter:
    """
    Labels measured points within `padding` of the robot's collision geometry (exact 3D test); one BVH per link, built once, in the link's frame.
    """

    def __init__(self, link_meshes: Sequence[tuple[Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')], Annotated[NDArray[numpy.int32], dict(shape=(None, 3), order='C')]]], padding: float = 0.03) -> None:
        """
        link_meshes: list of ((V, 3) float64 [m], (F, 3) int32), one per link in its own frame; padding [m] >= 0
        """

    @property
    def padding(self) -> float: ...

    @property
    def link_count(self) -> int: ...

    def apply(self, T_base_link: Sequence[Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='F')]], model: DepthCamera | LaserScanner | Lidar, T_base_sensor: Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='F')], range: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], floor: tuple[float, float] | None = None) -> tuple[NDArray[numpy.float32], NDArray[numpy.uint8]]:
        """
        T_base_link: list of (4, 4) link poses in B, one per link mesh; model: DepthCamera | LaserScanner | Lidar; T_base_sensor (4, 4); range (H, W) float32 [m], NaN = no return; floor: (z, margin) [m] or None -> (range (H, W) float32 with too-close returns moved to range_min, NaN for none; labels (H, W) uint8 0 none, 1 obstacle, 2 robot, 3 floor)
        """

class FreeSpace(enum.Enum):
    """Which voxels a sensor proves free (SPEC §3.1 fusion.free_space)."""

    strict = 0
    """the rays cover the whole voxel"""

    paper = 1
    """some ray crosses the voxel (the paper's choice)"""

class Method(enum.Enum):
    """How the per-sensor sets are computed."""

    projection = 0
    """the fast path: min tables over each voxel's footprint"""

    traversal = 1
    """the reference: per-ray traversal (OctoMap computeRayKeys)"""

class SensorSets:
    """
    Per-sensor voxel sets of one frame (SPEC §1.5), each a (nz, ny, nx) bool array on the lattice.
    """

    @property
    def P(self) -> NDArray[numpy.bool_]:
        """voxels holding an obstacle point (exact)"""

    @property
    def O(self) -> NDArray[numpy.bool_]:
        """occupied or occluded by obstacle rays (over-approximated)"""

    @property
    def R(self) -> NDArray[numpy.bool_]:
        """occupied or occluded by robot rays (over-approximated)"""

    @property
    def U(self) -> NDArray[numpy.bool_]:
        """unknown: invalid rays per policy, or hidden by floor points"""

    @property
    def F(self) -> NDArray[numpy.bool_]:
        """certified free (under-approximated)"""

    @property
    def V(self) -> NDArray[numpy.bool_]:
        """in the field of view within [range_min, range_max]"""

def classify(lattice: Lattice, model: DepthCamera | LaserScanner | Lidar, T_base_sensor: Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='F')], range: Annotated[NDArray, dict(order='C', device='cpu')], labels: Annotated[NDArray, dict(order='C', device='cpu')], invalid: InvalidPolicy = InvalidPolicy.unknown, noise: Sequence[float] = [0.0, 0.0, 0.0, 0.0], free_space: FreeSpace = FreeSpace.strict, method: Method = Method.projection, restrict_to: Annotated[NDArray, dict(order='C', device='cpu')] | None = None) -> SensorSets:
    """
    Per-sensor sets of one frame. model: DepthCamera | LaserScanner | Lidar; T_base_sensor (4, 4) float64 maps the sensor frame (optical frame for cameras) into B; range (H, W) float32 [m] (z-depth for cameras, distance for scanners; NaN = no return); labels (H, W) uint8 RayLabel values; invalid: InvalidPolicy; noise (s0, s1, s2, k): σ = s0 + s1·z + s2·z² [m], free space ends k·σ before a return; free_space: FreeSpace; method: Method; restrict_to: optional bool/uint8 mask of lattice.size() cells. ValueError naming the argument on a wrong dtype, shape or value.
    """

def octomap_insert_point_cloud(lattice: Lattice, model: DepthCamera | LaserScanner | Lidar, T_base_sensor: Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='F')], range: Annotated[NDArray, dict(order='C', device='cpu')], labels: Annotated[NDArray, dict(order='C', device='cpu')]) -> dict:
    """
    The benchmark's baseline: OctoMap's own OcTree::insertPointCloud of the frame's obstacle and floor points in the box, into a fresh tree at the lattice's resolution (classify::octomap_insert_point_cloud). Arguments as classify's; returns {points, nodes, occupied_leaves}.
    """

class FusionInput:
    """
    One sensor's sets P, O, F on a lattice (copied), and whether it is stale.
    """

    def __init__(self, name: str, lattice: Lattice, P: Annotated[NDArray, dict(order='C', device='cpu')], O: Annotated[NDArray, dict(order='C', device='cpu')], F: Annotated[NDArray, dict(order='C', device='cpu')], stale: bool = False) -> None:
        """P, O, F: bool/uint8 arrays of lattice.size cells ((nz, ny, nx) order)."""

    @property
    def name(self) -> str: ...

    @property
    def stale(self) -> bool: ...

class FusionResult:
    """Fused sets of one frame (SPEC §1.6); masks are (nz, ny, nx) bool."""

    @property
    def reachable_voxels(self) -> int: ...

    @property
    def obstacle_voxels(self) -> int: ...

    @property
    def measured_voxels(self) -> int: ...

    @property
    def occluded_voxels(self) -> int: ...

    @property
    def free_voxels(self) -> int: ...

    @property
    def unknown_voxels(self) -> int: ...

    @property
    def stale_sensors(self) -> list[str]: ...

def fuse(lattice: Lattice, reachable: Annotated[NDArray, dict(order='C', device='cpu')], sensors: Sequence[FusionInput], stale_policy: str = 'unknown') -> tuple:
    """
    Fusion, paper eq. 3–4: O = C ∩ ∪(P_i ∪ Õ_i), Õ_i = O_i \\ ∪_{j≠i} F_j; F = C ∩ ∪F_i \\ O.
    reachable: C(t), bool/uint8 of lattice.size cells. sensors: list of FusionInput.
    stale_policy: 'unknown' (a stale sensor contributes nothing) or 'keep_obstacles' (only no free space).
    Returns (result: FusionResult, obstacle, measured, free) with the masks as (nz, ny, nx) bool arrays.
    """

class ObstacleOctree:
    """
    A pruned OctoMap OcTree at the lattice resolution (SPEC §1.7): occupied and free leaves, unknown absent.
    """

    def __init__(self, lattice: Lattice, occupied: Annotated[NDArray, dict(order='C', device='cpu')], free: Annotated[NDArray, dict(order='C', device='cpu')] | None = None) -> None:
        """
        occupied, free: bool/uint8 masks of lattice.size cells; a cell in both is occupied.
        """

    def write_bt(self, path: str | os.PathLike) -> None:
        """Writes a standard OctoMap .bt file."""

    def to_bt_bytes(self) -> bytes:
        """The .bt file's bytes."""

    @property
    def num_nodes(self) -> int: ...

    @property
    def num_leaf_nodes(self) -> int: ...

    @property
    def resolution(self) -> float: ...

def write_bt(path: str | os.PathLike, lattice: Lattice, occupied: Annotated[NDArray, dict(order='C', device='cpu')], free: Annotated[NDArray, dict(order='C', device='cpu')] | None = None) -> None:
    """
    Writes masks on a lattice as a standard OctoMap .bt file (occupied, free; unknown absent; pruned).
    """

def read_bt(path: str | os.PathLike, lattice: Lattice) -> tuple:
    """
    Reads a .bt file (OctoMap's reader) onto a lattice: (occupied, free), (nz, ny, nx) bool arrays. Leaves outside the lattice are dropped. Raises RuntimeError naming the file.
    """

def write_frame_octrees(dir: str | os.PathLike, frame: int, lattice: Lattice, obstacle: Annotated[NDArray, dict(order='C', device='cpu')], measured: Annotated[NDArray, dict(order='C', device='cpu')], free: Annotated[NDArray, dict(order='C', device='cpu')], reachable: Annotated[NDArray, dict(order='C', device='cpu')] | None = None) -> tuple:
    """
    Writes DIR/NNNNNN.bt (occupied = O, free = F), DIR/NNNNNN.measured.bt (occupied = M) and, with `reachable`, DIR/NNNNNN.reach.bt (occupied = C). Returns the three paths (the last None without reachable).
    """

class DistanceKind(enum.Enum):
    """Which distance the separation monitoring is given."""

    bound = 0
    """min_distance_bound: to the obstacle voxels' boxes"""

    centres = 1
    """min_distance: to the voxel centres"""

class ObstacleIndex:
    """Spatial index of the obstacle voxels O(t) of one frame."""

    def __init__(self, lattice: Lattice, obstacle: Annotated[NDArray, dict(order='C', device='cpu')]) -> None:
        """obstacle: bool/uint8 mask of lattice.size cells."""

    @property
    def obstacle_voxels(self) -> int: ...

    @property
    def boundary_voxels(self) -> int: ...

class LinkDistance:
    """Minimum distances of one link [m] (None: no samples / no obstacle)."""

    @property
    def min_distance(self) -> float | None: ...

    @property
    def min_distance_bound(self) -> float | None: ...

class DistanceResult:
    """
    Minimum distance robot – O(t) (SPEC §1.8). Every field None when O(t) is empty. Points are (3,) float64 in B [m].
    """

    @property
    def min_distance(self) -> float | None:
        """sample points to voxel centres (the paper's)"""

    @property
    def robot_point(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')] | None: ...

    @property
    def obstacle_point(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')] | None: ...

    @property
    def link(self) -> int | None: ...

    @property
    def link_name(self) -> str | None: ...

    @property
    def min_distance_bound(self) -> float | None:
        """robot meshes to voxel boxes: never above the true distance"""

    @property
    def bound_robot_point(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')] | None: ...

    @property
    def bound_obstacle_point(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')] | None: ...

    @property
    def bound_link(self) -> int | None: ...

    @property
    def links(self) -> list[LinkDistance]:
        """per link index"""

    @property
    def obstacle_voxels(self) -> int: ...

    @property
    def boundary_voxels(self) -> int: ...

def min_distance(obstacles: ObstacleIndex, sample_points: Annotated[NDArray[numpy.float64], dict(shape=(None, 3), writable=False)], link_of_point: Sequence[int], link_meshes: Sequence[tuple[Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')], Annotated[NDArray[numpy.int32], dict(shape=(None, 3), order='C')]]] = [], link_names: Sequence[str] = [], compute_bound: bool = True) -> DistanceResult:
    """
    sample_points: (N, 3) float64 [m] in B; link_of_point: (N,) link index; link_meshes: per link index
    (vertices (V, 3) float64 [m] in B, faces (F, 3) int32); link_names: per link index.
    """

class SeparationConfig:
    """Speed and separation monitoring (ISO/TS 15066 §5.5.4)."""

    def __init__(self) -> None: ...

    @property
    def human_speed(self) -> float:
        """v_h [m/s] (1.6, ISO 13855)"""

    @human_speed.setter
    def human_speed(self, arg: float, /) -> None: ...

    @property
    def reaction_time(self) -> float:
        """T_r [s]"""

    @reaction_time.setter
    def reaction_time(self, arg: float, /) -> None: ...

    @property
    def stopping_time(self) -> float:
        """T_s [s]"""

    @stopping_time.setter
    def stopping_time(self, arg: float, /) -> None: ...

    @property
    def stopping_distance(self) -> float | None:
        """S_s at full speed [m], optional"""

    @stopping_distance.setter
    def stopping_distance(self, arg: float | None, /) -> None: ...

    @property
    def robot_deceleration(self) -> float | None:
        """a [m/s^2], optional"""

    @robot_deceleration.setter
    def robot_deceleration(self, arg: float | None, /) -> None: ...

    @property
    def intrusion_distance(self) -> float:
        """C [m]"""

    @intrusion_distance.setter
    def intrusion_distance(self, arg: float, /) -> None: ...

    @property
    def sensor_uncertainty(self) -> float:
        """Z_d sensor part [m]"""

    @sensor_uncertainty.setter
    def sensor_uncertainty(self, arg: float, /) -> None: ...

    @property
    def robot_uncertainty(self) -> float:
        """Z_r [m]"""

    @robot_uncertainty.setter
    def robot_uncertainty(self, arg: float, /) -> None: ...

    @property
    def min_speed_factor(self) -> float:
        """factors below this become 0"""

    @min_speed_factor.setter
    def min_speed_factor(self, arg: float, /) -> None: ...

class SeparationResult:
    """Protective separation distance, its terms [m] and the speed factor."""

    @property
    def protective_distance(self) -> float: ...

    @property
    def human_term(self) -> float: ...

    @property
    def reaction_term(self) -> float: ...

    @property
    def stopping_term(self) -> float: ...

    @property
    def intrusion_distance(self) -> float: ...

    @property
    def human_uncertainty(self) -> float: ...

    @property
    def robot_uncertainty(self) -> float: ...

    @property
    def minimum_distance(self) -> float: ...

    @property
    def distance(self) -> float | None: ...

    @property
    def margin(self) -> float | None: ...

    @property
    def speed_factor(self) -> float: ...

    @property
    def allowed_speed(self) -> float: ...

def separation(config: SeparationConfig, distance: float | None, robot_speed: float, resolution: float = 0.1, kind: DistanceKind = DistanceKind.bound) -> SeparationResult:
    """
    distance [m] (None: no obstacle); robot_speed v_r [m/s]; resolution r [m]; kind: DistanceKind.bound (min_distance_bound)
    or DistanceKind.centres (min_distance: Z_d gains (√3/2)·r).
    """

class Unseen(enum.Enum):
    """What the speed factor's distance counts (SPEC §3.1 separation.unseen)."""

    ignore = 0
    """only O(t) (the paper's): min_distance_now"""

    obstacle = 1
    """O(t) and the unseen space: the unseen bound, age-corrected"""

class PipelineConfig:
    """
    Configuration of the whole pipeline (SPEC §3.1, typed). Nested configs are edited in place (config.robot.base_frame = ...); lists and dicts are assigned whole.
    """

    def __init__(self) -> None: ...

    @property
    def robot(self) -> RobotModelConfig:
        """RobotModelConfig: URDF, base frame, platform, velocity overrides"""

    @robot.setter
    def robot(self, arg: RobotModelConfig, /) -> None: ...

    @property
    def padding(self) -> float:
        """[m] self-filter inflation"""

    @padding.setter
    def padding(self, arg: float, /) -> None: ...

    @property
    def sample_spacing(self) -> float:
        """[m] robot surface sample points"""

    @sample_spacing.setter
    def sample_spacing(self, arg: float, /) -> None: ...

    @property
    def horizon(self) -> float:
        """[s] close-range time horizon T"""

    @horizon.setter
    def horizon(self, arg: float, /) -> None: ...

    @property
    def resolution(self) -> float:
        """[m] leaf size r"""

    @resolution.setter
    def resolution(self, arg: float, /) -> None: ...

    @property
    def bounds(self) -> Box:
        """Box: the map box in B [m]"""

    @bounds.setter
    def bounds(self, arg: Box, /) -> None: ...

    @property
    def sensors(self) -> list[Sensor]:
        """list of Sensor (assigned whole)"""

    @sensors.setter
    def sensors(self, arg: Sequence[Sensor], /) -> None: ...

    @property
    def floor(self) -> Floor | None:
        """Floor or None"""

    @floor.setter
    def floor(self, arg: Floor | None, /) -> None: ...

    @property
    def free_space(self) -> FreeSpace:
        """FreeSpace"""

    @free_space.setter
    def free_space(self, arg: FreeSpace, /) -> None: ...

    @property
    def method(self) -> Method:
        """Method"""

    @method.setter
    def method(self, arg: Method, /) -> None: ...

    @property
    def separation(self) -> SeparationConfig:
        """SeparationConfig"""

    @separation.setter
    def separation(self, arg: SeparationConfig, /) -> None: ...

    @property
    def threads(self) -> int:
        """sensors processed in parallel when > 1"""

    @threads.setter
    def threads(self, arg: int, /) -> None: ...

    @property
    def reach_slack(self) -> float:
        """[s] C(t) is swept for T + reach_slack and reused"""

    @reach_slack.setter
    def reach_slack(self, arg: float, /) -> None: ...

    @property
    def joint_state_timeout(self) -> float:
        """[s] an older joint state makes the frame report it, speed factor 0"""

    @joint_state_timeout.setter
    def joint_state_timeout(self, arg: float, /) -> None: ...

    @property
    def unseen(self) -> Unseen:
        """Unseen: what the speed factor's distance counts"""

    @unseen.setter
    def unseen(self, arg: Unseen, /) -> None: ...

class FrameResult:
    """Everything one fused frame produced."""

    @property
    def stamp(self) -> float: ...

    @property
    def reachable_voxels(self) -> int: ...

    @property
    def obstacle_voxels(self) -> int: ...

    @property
    def measured_voxels(self) -> int: ...

    @property
    def free_voxels(self) -> int: ...

    @property
    def unknown_voxels(self) -> int: ...

    @property
    def stale_sensors(self) -> list[str]: ...

    @property
    def min_distance(self) -> float | None: ...

    @property
    def min_distance_bound(self) -> float | None: ...

    @property
    def robot_point(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')] | None: ...

    @property
    def obstacle_point(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')] | None: ...

    @property
    def link(self) -> str | None: ...

    @property
    def link_distances(self) -> list[tuple[int, float | None, float | None]]:
        """per link index: (link, min_distance, min_distance_bound)"""

    @property
    def robot_speed(self) -> float: ...

    @property
    def reach_swept(self) -> bool: ...

    @property
    def min_distance_now(self) -> float | None: ...

    @property
    def min_distance_unseen_bound(self) -> float | None: ...

    @property
    def age_margin(self) -> float: ...

    @property
    def joint_state_age(self) -> float: ...

    @property
    def joint_state_stale(self) -> bool: ...

    @property
    def data_age(self) -> dict:
        """{sensor: a_i [s]} for the sensors that have a frame"""

    @property
    def sensor_margins(self) -> dict:
        """{sensor: m_i [m]} for the sensors that have a frame"""

    @property
    def separation(self) -> dict: ...

    @property
    def timings_ms(self) -> dict: ...

    @property
    def T_base_link(self) -> list[Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='C')]]: ...

    def write_octree(self, path: str) -> None:
        """
        writes the obstacle octree (occupied = O(t), free = F(t)) as a standard .bt
        """

    @property
    def sensor_poses(self) -> list[Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='C')]]:
        """
        per sensor (config order): T_base_sensor (4, 4) its kept sets were classified at (changes exactly when its frame is new or was moved in B by more than the pipeline's tolerance)
        """

    def sensor_names(self) -> list[str]: ...

class Pipeline:
    """The pipeline of SPEC §1, one fused frame at a time."""

    def __init__(self, config: PipelineConfig) -> None: ...

    @property
    def joint_names(self) -> list[str]: ...

    @property
    def link_names(self) -> list[str]: ...

    @property
    def lattice(self) -> Lattice: ...

    def sensor_index(self, name: str) -> int: ...

    def set_depth_image(self, sensor: int, stamp: float, width: int, height: int, encoding: str, is_bigendian: bool, step: int, data: bytes, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]) -> None:
        """
        Stores a REP 118 depth image (32FC1 m / 16UC1 mm) captured at `stamp` with joint state q.
        """

    def set_laser_scan(self, sensor: int, stamp: float, ranges: Annotated[NDArray[numpy.float32], dict(shape=(None,), order='C', writable=False)], q: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]) -> None:
        """Stores a LaserScan's ranges (N,) float32 [m]."""

    def set_point_cloud(self, sensor: int, stamp: float, points: Annotated[NDArray[numpy.float64], dict(shape=(None, 3), writable=False)], q: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]) -> None:
        """Stores a PointCloud2's points (N, 3) float64 [m] in the sensor frame."""

    def set_camera_model(self, sensor: int, camera: DepthCamera) -> None: ...

    def update(self, stamp: float, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], q_dot: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]) -> FrameResult:
        """Fuses one frame at `stamp`."""

    def update_moved(self, stamp: float, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], q_dot: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], joint_state_age: float, T_now_capture: Sequence[Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='F')]], platform_margin: Sequence[float]) -> FrameResult:
        """
        Fuses one frame at `stamp` knowing the joint state's age [s] and, with odometry, per sensor (4, 4) T_B(t)<-B(t_i) and the platform margin [m] of the odometry gaps (both empty: no odometry).
        """

    def obstacle_centres(self, result: FrameResult) -> tuple[Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')], Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')]]:
        """((M, 3) measured, (K, 3) occluded) obstacle voxel centres [m]"""

    def mask(self, result: FrameResult, which: str) -> NDArray[numpy.bool_]:
        """
        a set (obstacle | measured | free | reachable) as a (nz, ny, nx) bool array on the lattice
        """

    def min_time(self, result: FrameResult) -> NDArray[numpy.float32]:
        """
        min time to reach [s] per cell, (nz, ny, nx) float32, +inf = unreachable
        """

    def free_centres(self, result: FrameResult) -> Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')]: ...

    def reachable_centres(self, result: FrameResult) -> Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')]: ...

    def write_measured(self, result: FrameResult, path: str) -> None:
        """writes the measured part M(t) (occupied) as a .bt"""

    def write_reach(self, result: FrameResult, path: str) -> None:
        """writes C(t) (occupied) as a .bt"""

    def robot_meshes(self, result: FrameResult) -> list[tuple[Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')], Annotated[NDArray[numpy.int32], dict(shape=(None, 3), order='C')]]]:
        """the robot's collision meshes in B, one ((V, 3), (F, 3)) per link"""

    def sensor_rays(self, result: FrameResult, sensor: int) -> object:
        """
        ((H, W) float32 range, (H, W) uint8 labels, (4, 4) T_base_sensor) of the self-filtered frame a sensor contributed, or None
        """

    def sensor_points(self, result: FrameResult, sensor: int) -> tuple[Annotated[NDArray[numpy.float64], dict(shape=(None, 3), order='C')], NDArray[numpy.uint8], Annotated[NDArray[numpy.float64], dict(shape=(4, 4), order='C')]]:
        """
        ((N, 3) measured points in B, (N,) uint8 labels, (4, 4) T_base_sensor) of the frame a sensor contributed
        """

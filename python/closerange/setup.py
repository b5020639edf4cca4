"""The setup file (SPEC §3.1): YAML -> typed, frozen, validated dataclasses.

    setup = load_setup("setup.yaml")          # or load_default_setup() for SPEC §2
    setup.close_range.resolution              # 0.1 [m]
    setup.sensors[0].T_frame_sensor           # (4, 4) float64, read-only

Units: metres, seconds, hertz; every angle stored here is in radians, and every field that
holds an angle ends in `_rad`. In the file, opening angles and angle grids (`fov`, `angle`,
`elevation`) are degrees, as on a data sheet, while `pose.rpy` is radians, as in a URDF
`<origin rpy=...>` and as the SPEC's example (`rpy: [0.0, 0.0, 0.785]`) shows.

Every problem is a `CloserangeError` with one line `FILE: KEY.PATH: RULE (got ...)`, e.g.
`setup.yaml: sensors[1].range.min: must be less than range.max (got 9.0 >= 8.0)`. A YAML
syntax error is `FILE:LINE: YAML syntax error: ...`. Keys not listed here are errors.

Keys beyond the SPEC's example (all optional):
- `sensors[i].rate` [Hz]: nominal frame rate; the simulator uses it (`None` when absent).
- `sensors[i].noise.sigma` may also be one number s0 (a constant σ).
- `pose.xyz` and `pose.rpy` each default to zeros (as a URDF `<origin>`); `pose` itself is required.
- `sensors[i].frame` defaults to `robot.base_frame`.

`topics.odometry` without `robot.platform` is accepted (a base that drives but whose motion C(t)
does not model, e.g. a differential drive): frames are placed by odometry, and since nothing bounds
the base's motion, a stamp that no two odometry messages bracket makes `min_distance_now` 0 (the
Monitor warns once at start).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, ClassVar, Literal, NoReturn, cast

import numpy as np
import yaml

from closerange import _core
from closerange.errors import CloserangeError

__all__ = [
    "CloseRange",
    "DepthCameraSetup",
    "Floor",
    "Fusion",
    "LaserScannerSetup",
    "LidarSetup",
    "NoiseModel",
    "PlatformSetup",
    "RobotSetup",
    "SensorSetup",
    "Separation",
    "Setup",
    "Topics",
    "default_setup_path",
    "load_default_setup",
    "load_setup",
    "parse_setup",
    "pose_matrix",
]

KEY_OFFSET: int = _core.Lattice.KEY_OFFSET  #: OctoMap keys are 16 bit: cell indices lie in [-32768, 32767]
MAX_CELLS = (
    1 << 27
)  #: most cells of the close-range box (C++ Lattice::kMaxCells): refused above, not left to the OOM killer
MAX_RAYS = 1 << 24  #: most rays of one sensor, width × height (C++ sensor::kMaxRays)
SENSOR_TYPES = ("depth_camera", "laser_scanner", "lidar")
INVALID_POLICIES = ("unknown", "free", "obstacle")
FREE_SPACE_MODES = ("strict", "paper")

InvalidPolicy = Literal["unknown", "free", "obstacle"]
FreeSpaceMode = Literal["strict", "paper"]
UNSEEN_POLICIES = ("ignore", "obstacle")
UnseenPolicy = Literal["ignore", "obstacle"]


# ---------------------------------------------------------------------------------------
# The typed setup
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class PlatformSetup:
    """Omnidirectional base (SPEC §1.1): x, then y, then yaw above `base_frame`.
    A velocity of 0 means the platform does not move along that axis."""

    max_velocity_x: float  #: [m/s] along B's x axis
    max_velocity_y: float  #: [m/s] along B's y axis
    max_velocity_yaw: float  #: [rad/s] about B's z axis through B's origin


@dataclass(frozen=True, kw_only=True)
class RobotSetup:
    urdf: Path  #: absolute path of the URDF file (it exists)
    package_paths: Mapping[str, Path]  #: package name -> absolute folder (it exists), for package:// URIs
    base_frame: str = "base_link"  #: frame B of the map
    platform: PlatformSetup | None = None  #: omnidirectional base, if any
    joint_velocity: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    """Per-joint overrides of the URDF velocity limits [rad/s or m/s], >= 0 (0: locked)."""
    padding: float = 0.03  #: [m] self-filter inflation of the collision geometry, >= 0
    sample_spacing: float = 0.05  #: [m] spacing of robot surface sample points, > 0
    joint_state_timeout: float = 0.1  #: [s] an older joint state makes the frame report it, speed factor 0; > 0


@dataclass(frozen=True, kw_only=True)
class CloseRange:
    horizon: float = 0.5  #: [s] time horizon T of the reachability grid, > 0
    resolution: float = 0.10  #: [m] leaf size r of the lattice, > 0
    bounds_min: tuple[float, float, float]  #: [m] box in base_frame, as configured
    bounds_max: tuple[float, float, float]  #: [m], > bounds_min on every axis

    @property
    def min_cell(self) -> tuple[int, int, int]:
        """First cell index per axis of the box widened outward to whole cells (as Lattice)."""
        return _cell_range(self.resolution, self.bounds_min, self.bounds_max)[0]

    @property
    def dims(self) -> tuple[int, int, int]:
        """Cells per axis of the widened box (as Lattice::dims)."""
        lo, hi = _cell_range(self.resolution, self.bounds_min, self.bounds_max)
        return (hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1)


@dataclass(frozen=True, kw_only=True)
class NoiseModel:
    """Range noise σ = s0 + s1·z + s2·z² [m]; free space along a ray ends k·σ short of the point."""

    s0: float = 0.0  #: [m], >= 0
    s1: float = 0.0  #: [m/m], >= 0
    s2: float = 0.0  #: [1/m], >= 0
    k: float = 3.0  #: safety factor, >= 0

    def sigma(self, range_m: float) -> float:
        return self.s0 + self.s1 * range_m + self.s2 * range_m * range_m

    def margin(self, range_m: float) -> float:
        return self.k * self.sigma(range_m)


@dataclass(frozen=True, kw_only=True)
class SensorSetup:
    """What every sensor has. `T_frame_sensor` maps points of the sensor frame (a depth
    camera's optical frame: z forward, x right, y down; a scanner's: x forward, z up) into
    the link `frame`; it is built from `xyz` and `rpy_rad` (compared instead of the array)."""

    kind: ClassVar[str] = ""
    name: str
    frame: str  #: robot link the sensor is mounted on
    xyz: tuple[float, float, float]  #: [m] sensor origin in `frame`
    rpy_rad: tuple[float, float, float]  #: [rad] URDF roll, pitch, yaw
    T_frame_sensor: np.ndarray = field(compare=False, repr=False)  #: (4, 4) float64, read-only
    topic: str
    range_min: float  #: [m] z-depth (camera) or along the beam (scanners)
    range_max: float  #: [m], > range_min
    invalid: InvalidPolicy  #: what a ray without a return proves (SPEC §1.5)
    noise: NoiseModel = field(default_factory=NoiseModel)
    timeout: float = 0.5  #: [s] older frames contribute no free space
    rate: float | None = None  #: [Hz] nominal frame rate (simulator), None when not given


@dataclass(frozen=True, kw_only=True)
class DepthCameraSetup(SensorSetup):
    """Pinhole depth camera, ROS/OpenCV conventions: pixel (u, v) looks along
    ((u − cx)/fx, (v − cy)/fy, 1). From `fov`: fx = (width/2)/tan(h/2), cx = (width − 1)/2."""

    kind: ClassVar[str] = "depth_camera"
    width: int  #: [px], > 0
    height: int  #: [px], > 0
    fx: float  #: [px], > 0
    fy: float  #: [px], > 0
    cx: float  #: [px]
    cy: float  #: [px]

    @property
    def fov_horizontal_rad(self) -> float:
        """Opening angle between the outer pixel edges' rays about the principal point [rad]."""
        return math.atan((self.cx + 0.5) / self.fx) + math.atan((self.width - 0.5 - self.cx) / self.fx)

    @property
    def fov_vertical_rad(self) -> float:
        return math.atan((self.cy + 0.5) / self.fy) + math.atan((self.height - 0.5 - self.cy) / self.fy)


@dataclass(frozen=True, kw_only=True)
class LaserScannerSetup(SensorSetup):
    """Planar scanner: beam k points at angle_min_rad + k·angle_increment_rad about z from x,
    k < count = round((max − min)/increment) + 1."""

    kind: ClassVar[str] = "laser_scanner"
    angle_min_rad: float
    angle_max_rad: float  #: as configured; the last beam is at angle_min_rad + (count − 1)·increment
    angle_increment_rad: float  #: > 0
    count: int  #: beams


@dataclass(frozen=True, kw_only=True)
class LidarSetup(SensorSetup):
    """Spherical multi-beam scanner: azimuth grid about z from x × elevation grid above the
    x-y plane, each with the laser's beam-count rule."""

    kind: ClassVar[str] = "lidar"
    azimuth_min_rad: float
    azimuth_max_rad: float  #: as configured
    azimuth_increment_rad: float  #: > 0
    azimuth_count: int
    elevation_min_rad: float  #: >= −π/2
    elevation_max_rad: float  #: <= π/2, as configured
    elevation_increment_rad: float  #: > 0
    elevation_count: int


AnySensorSetup = DepthCameraSetup | LaserScannerSetup | LidarSetup


@dataclass(frozen=True, kw_only=True)
class Floor:
    """The floor plane z = `z` in base_frame; points less than `margin` above it are floor."""

    z: float = 0.0  #: [m]
    margin: float = 0.05  #: [m], >= 0


@dataclass(frozen=True, kw_only=True)
class Fusion:
    free_space: FreeSpaceMode = "strict"  #: `strict`: whole voxel covered; `paper`: any ray crossing


@dataclass(frozen=True, kw_only=True)
class Separation:
    """ISO/TS 15066 speed and separation monitoring (SPEC §1.8) and the data-age margin (§1.10)."""

    human_speed: float = 1.6  #: [m/s] ISO 13855's K; also how far anything moves per second of data age, >= 0
    reaction_time: float = 0.1  #: [s] T_r, >= 0
    stopping_time: float = 0.3  #: [s] T_s, >= 0
    unseen: UnseenPolicy = "ignore"  #: `ignore`: the speed factor's distance is to O(t); `obstacle`: O(t) ∪ unknown


@dataclass(frozen=True, kw_only=True)
class Topics:
    joint_states: str = "/joint_states"  #: sensor_msgs/JointState
    odometry: str | None = None  #: nav_msgs/Odometry of base_frame (SPEC §1.10)


@dataclass(frozen=True, kw_only=True)
class Setup:
    robot: RobotSetup
    close_range: CloseRange
    sensors: tuple[AnySensorSetup, ...]  #: in file order; names and topics unique
    floor: Floor | None = None
    fusion: Fusion = field(default_factory=Fusion)
    separation: Separation = field(default_factory=Separation)
    topics: Topics = field(default_factory=Topics)
    path: Path | None = None  #: the setup file, when loaded from one

    def sensor(self, name: str) -> AnySensorSetup:
        """The sensor called `name`; KeyError listing the names otherwise."""
        for sensor in self.sensors:
            if sensor.name == name:
                return sensor
        raise KeyError(f"no sensor {name!r} (sensors: {', '.join(s.name for s in self.sensors)})")


# ---------------------------------------------------------------------------------------
# Entry points
# ---------------------------------------------------------------------------------------


def load_setup(path: str | os.PathLike[str]) -> Setup:
    """Reads and validates a setup file (SPEC §3.1). Paths in it are relative to its folder.
    Raises CloserangeError (one line, starting with `path`) on any problem."""
    source = os.fspath(path)
    file_path = Path(source).expanduser()
    try:
        text = file_path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CloserangeError(f"{source}: setup file not found") from None
    except IsADirectoryError:
        raise CloserangeError(f"{source}: is a folder, not a setup file") from None
    except UnicodeDecodeError as err:
        raise CloserangeError(f"{source}: not UTF-8 text ({err.reason} at byte {err.start})") from None
    except OSError as err:
        raise CloserangeError(f"{source}: cannot read setup file ({err.strerror})") from None
    mapping = _load_yaml(text, source)
    return parse_setup(mapping, file_path.parent, source=source, path=_absolute(file_path))


def parse_setup(
    mapping: Any, base_dir: str | os.PathLike[str], *, source: str = "<setup>", path: Path | None = None
) -> Setup:
    """Validates an already parsed setup (`mapping`, e.g. from yaml.safe_load) whose relative
    paths are relative to `base_dir`. `source` starts every error message."""
    return _Parser(source, Path(base_dir).expanduser()).setup(mapping, path)


def default_setup_path() -> Path:
    """The built-in setup of SPEC §2 (the paper's mobile manipulator)."""
    return Path(__file__).resolve().parent / "data" / "default_setup.yaml"


def load_default_setup() -> Setup:
    return load_setup(default_setup_path())


def pose_matrix(xyz: tuple[float, float, float], rpy_rad: tuple[float, float, float]) -> np.ndarray:
    """(4, 4) float64 transform with translation `xyz` [m] and R = Rz(yaw)·Ry(pitch)·Rx(roll) (URDF)."""
    roll, pitch, yaw = rpy_rad
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz
    return T


# ---------------------------------------------------------------------------------------
# YAML
# ---------------------------------------------------------------------------------------

_YAML12_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys and reads `1e-3` as a number (YAML 1.2)."""


_StrictLoader.yaml_implicit_resolvers = {
    key: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:float"]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _YAML12_FLOAT, list("-+0123456789."))


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    loader.flatten_mapping(node)
    result: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in result
        except TypeError:  # an unhashable key such as a list: reported by the parser as unknown
            raise yaml.constructor.ConstructorError(
                None, None, f"a key must be a plain value (got {_describe(key)})", key_node.start_mark
            ) from None
        if duplicate:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        result[key] = loader.construct_object(value_node, deep=deep)
    return result


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _load_yaml(text: str, source: str) -> Any:
    try:
        return yaml.load(text, Loader=_StrictLoader)  # a SafeLoader subclass: safe
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = f":{mark.line + 1}" if mark is not None else ""
        problem = " ".join(str(err.problem or err.context or "").split())
        raise CloserangeError(f"{source}{line}: YAML syntax error: {problem}") from None
    except yaml.YAMLError as err:
        raise CloserangeError(f"{source}: YAML syntax error: {' '.join(str(err).split())}") from None


# ---------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------


def _describe(value: Any) -> str:
    """How a wrong value is named in a message: its YAML kind and, if short, itself."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"bool {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"number {value!r}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"string {shown!r}"
    if isinstance(value, (list, tuple)):
        return f"list of {len(value)}"
    if isinstance(value, dict):
        return "mapping"
    return type(value).__name__


def _fmt(x: float) -> str:
    return repr(float(x))


def _join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def _absolute(path: Path) -> Path:
    return Path(os.path.normpath(os.path.abspath(path)))


def _cell_range(
    resolution: float, lo: tuple[float, ...], hi: tuple[float, ...]
) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
    """First and last cell per axis of [lo, hi] widened outward (Lattice.cell_range, the core's arithmetic)."""
    first, last = _core.Lattice.cell_range(resolution, lo, hi)
    return (int(first[0]), int(first[1]), int(first[2])), (int(last[0]), int(last[1]), int(last[2]))


_SENSOR_COMMON = ("name", "type", "frame", "pose", "range", "topic", "invalid", "noise", "timeout", "rate")
_SENSOR_KEYS = {
    "depth_camera": _SENSOR_COMMON + ("width", "height", "fov", "intrinsics"),
    "laser_scanner": _SENSOR_COMMON + ("angle",),
    "lidar": _SENSOR_COMMON + ("angle", "elevation"),
}
_DEFAULT_INVALID = {"depth_camera": "unknown", "laser_scanner": "free", "lidar": "free"}


class _Parser:
    def __init__(self, source: str, base_dir: Path) -> None:
        self.source = source
        self.base_dir = base_dir

    # -- primitives -----------------------------------------------------------------------

    def fail(self, path: str, rule: str) -> NoReturn:
        raise CloserangeError(f"{self.source}: {path}: {rule}" if path else f"{self.source}: {rule}")

    def mapping(
        self, value: Any, path: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()
    ) -> dict[str, Any]:
        """`value` as a dict with only `allowed` keys and every `required` one (None -> {})."""
        if value is None and not required:
            return {}
        if not isinstance(value, dict):
            self.fail(path or "top level", f"must be a mapping (got {_describe(value)})")
        for key in value:
            if not isinstance(key, str) or key not in allowed:
                self.fail(_join(path, key), f"unknown key (allowed: {', '.join(allowed)})")
        for key in required:
            if key not in value:
                self.fail(_join(path, key), "required key is missing")
            if value[key] is None:
                self.fail(_join(path, key), "required key has no value")
        return cast(dict[str, Any], value)

    def number(self, value: Any, path: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, f"must be a number (got {_describe(value)})")
        if not math.isfinite(value):
            self.fail(path, f"must be a finite number (got {_fmt(value)})")
        return float(value)

    def positive(self, value: Any, path: str) -> float:
        x = self.number(value, path)
        if not x > 0.0:
            self.fail(path, f"must be positive (got {_fmt(x)})")
        return x

    def non_negative(self, value: Any, path: str) -> float:
        x = self.number(value, path)
        if x < 0.0:
            self.fail(path, f"must not be negative (got {_fmt(x)})")
        return x

    def integer(self, value: Any, path: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(path, f"must be an integer (got {_describe(value)})")
        return int(value)

    def string(self, value: Any, path: str) -> str:
        if not isinstance(value, str):
            self.fail(path, f"must be a string (got {_describe(value)})")
        if not value.strip():
            self.fail(path, "must not be empty")
        return value

    def choice(self, value: Any, path: str, choices: tuple[str, ...]) -> str:
        if not isinstance(value, str) or value not in choices:
            self.fail(path, f"must be one of {' | '.join(choices)} (got {_describe(value)})")
        return value

    def vec3(self, value: Any, path: str) -> tuple[float, float, float]:
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            self.fail(path, f"must be a list of 3 numbers (got {_describe(value)})")
        return tuple(self.number(v, f"{path}[{i}]") for i, v in enumerate(value))  # type: ignore[return-value]

    def file_path(self, value: Any, path: str) -> Path:
        return _absolute(self.base_dir / Path(self.string(value, path)).expanduser())

    @staticmethod
    def get(m: dict[str, Any], key: str, default: Any) -> Any:
        """m[key], with an absent key or a null value meaning `default`."""
        value = m.get(key)
        return default if value is None else value

    # -- sections ---------------------------------------------------------------------------

    def setup(self, value: Any, path: Path | None) -> Setup:
        if value is None:
            self.fail("", "empty setup: expected a mapping with robot, close_range and sensors")
        top = self.mapping(
            value,
            "",
            ("robot", "close_range", "sensors", "floor", "fusion", "separation", "topics"),
            ("robot", "close_range", "sensors"),
        )
        robot = self.robot(top["robot"])
        close_range = self.close_range(top["close_range"])
        sensors = self.sensors(top["sensors"], robot.base_frame)
        floor = None if top.get("floor") is None else self.floor(top["floor"])
        f = self.mapping(top.get("fusion"), "fusion", ("free_space",))
        free_space = self.choice(self.get(f, "free_space", "strict"), "fusion.free_space", FREE_SPACE_MODES)
        fusion = Fusion(free_space=free_space)  # type: ignore[arg-type]
        separation = self.separation(top.get("separation"))
        t = self.mapping(top.get("topics"), "topics", ("joint_states", "odometry"))
        topics = Topics(
            joint_states=self.string(self.get(t, "joint_states", "/joint_states"), "topics.joint_states"),
            odometry=None if t.get("odometry") is None else self.string(t["odometry"], "topics.odometry"),
        )
        if topics.odometry is not None and topics.odometry == topics.joint_states:
            self.fail("topics.odometry", f"{topics.odometry!r} is also topics.joint_states")
        for i, sensor in enumerate(sensors):
            if sensor.topic == topics.joint_states:
                self.fail(f"sensors[{i}].topic", f"{sensor.topic!r} is also topics.joint_states")
            if sensor.topic == topics.odometry:
                self.fail(f"sensors[{i}].topic", f"{sensor.topic!r} is also topics.odometry")
        return Setup(
            robot=robot,
            close_range=close_range,
            sensors=sensors,
            floor=floor,
            fusion=fusion,
            separation=separation,
            topics=topics,
            path=path,
        )

    def separation(self, value: Any) -> Separation:
        s = self.mapping(value, "separation", ("human_speed", "reaction_time", "stopping_time", "unseen"))
        return Separation(
            human_speed=self.non_negative(self.get(s, "human_speed", 1.6), "separation.human_speed"),
            reaction_time=self.non_negative(self.get(s, "reaction_time", 0.1), "separation.reaction_time"),
            stopping_time=self.non_negative(self.get(s, "stopping_time", 0.3), "separation.stopping_time"),
            unseen=self.choice(self.get(s, "unseen", "ignore"), "separation.unseen", UNSEEN_POLICIES),  # type: ignore[arg-type]
        )

    def robot(self, value: Any) -> RobotSetup:
        r = self.mapping(
            value,
            "robot",
            (
                "urdf",
                "package_paths",
                "base_frame",
                "platform",
                "joint_velocity",
                "padding",
                "sample_spacing",
                "joint_state_timeout",
            ),
            ("urdf",),
        )
        urdf = self.file_path(r["urdf"], "robot.urdf")
        if not urdf.is_file():
            self.fail("robot.urdf", f"file not found: {urdf}")
        packages = {}
        pp = self.get(r, "package_paths", {})
        if not isinstance(pp, dict):
            self.fail("robot.package_paths", f"must be a mapping of package name to folder (got {_describe(pp)})")
        for name, folder in pp.items():
            key = _join("robot.package_paths", name)
            if not isinstance(name, str) or not name.strip():
                self.fail(key, "package name must be a non-empty string")
            packages[name] = self.file_path(folder, key)
            if not packages[name].is_dir():
                self.fail(key, f"folder not found: {packages[name]}")
        platform = None
        if r.get("platform") is not None:
            p = self.mapping(r["platform"], "robot.platform", ("max_velocity",), ("max_velocity",))
            v = self.mapping(p["max_velocity"], "robot.platform.max_velocity", ("x", "y", "yaw"), ("x", "y", "yaw"))
            platform = PlatformSetup(
                **{
                    f"max_velocity_{k}": self.non_negative(v[k], f"robot.platform.max_velocity.{k}")
                    for k in ("x", "y", "yaw")
                }
            )
        jv = self.get(r, "joint_velocity", {})
        if not isinstance(jv, dict):
            self.fail("robot.joint_velocity", f"must be a mapping of joint name to velocity (got {_describe(jv)})")
        joint_velocity = {}
        for name, v in jv.items():
            key = _join("robot.joint_velocity", name)
            if not isinstance(name, str) or not name.strip():
                self.fail(key, "joint name must be a non-empty string")
            joint_velocity[name] = self.non_negative(v, key)
        return RobotSetup(
            urdf=urdf,
            package_paths=MappingProxyType(packages),
            base_frame=self.string(self.get(r, "base_frame", "base_link"), "robot.base_frame"),
            platform=platform,
            joint_velocity=MappingProxyType(joint_velocity),
            padding=self.non_negative(self.get(r, "padding", 0.03), "robot.padding"),
            sample_spacing=self.positive(self.get(r, "sample_spacing", 0.05), "robot.sample_spacing"),
            joint_state_timeout=self.positive(self.get(r, "joint_state_timeout", 0.1), "robot.joint_state_timeout"),
        )

    def close_range(self, value: Any) -> CloseRange:
        c = self.mapping(value, "close_range", ("horizon", "resolution", "bounds"), ("bounds",))
        horizon = self.positive(self.get(c, "horizon", 0.5), "close_range.horizon")
        resolution = self.positive(self.get(c, "resolution", 0.10), "close_range.resolution")
        b = self.mapping(c["bounds"], "close_range.bounds", ("min", "max"), ("min", "max"))
        lo = self.vec3(b["min"], "close_range.bounds.min")
        hi = self.vec3(b["max"], "close_range.bounds.max")
        for a, axis in enumerate("xyz"):
            if not lo[a] < hi[a]:
                self.fail(
                    f"close_range.bounds.min[{a}]",
                    f"must be less than bounds.max[{a}] on axis {axis} (got {_fmt(lo[a])} >= {_fmt(hi[a])})",
                )
        first, last = _cell_range(resolution, lo, hi)
        limit = KEY_OFFSET * resolution
        for a, axis in enumerate("xyz"):
            if first[a] < -KEY_OFFSET:
                self.fail(
                    f"close_range.bounds.min[{a}]",
                    f"outside OctoMap's key range of +-{KEY_OFFSET} cells of {_fmt(resolution)} m on axis {axis} "
                    f"(got {_fmt(lo[a])} < {_fmt(-limit)})",
                )
            if last[a] > KEY_OFFSET - 1:
                self.fail(
                    f"close_range.bounds.max[{a}]",
                    f"outside OctoMap's key range of +-{KEY_OFFSET} cells of {_fmt(resolution)} m on axis {axis} "
                    f"(got {_fmt(hi[a])} > {_fmt(limit)})",
                )
        dims = [last[a] - first[a] + 1 for a in range(3)]
        if math.prod(dims) > MAX_CELLS:
            self.fail(
                "close_range.bounds",
                f"{dims[0]} x {dims[1]} x {dims[2]} = {math.prod(dims)} cells of "
                f"{_fmt(resolution)} m: more than the {MAX_CELLS} a box may have "
                f"(a coarser close_range.resolution or a smaller box)",
            )
        return CloseRange(horizon=horizon, resolution=resolution, bounds_min=lo, bounds_max=hi)

    def floor(self, value: Any) -> Floor:
        f = self.mapping(value, "floor", ("z", "margin"))
        return Floor(
            z=self.number(self.get(f, "z", 0.0), "floor.z"),
            margin=self.non_negative(self.get(f, "margin", 0.05), "floor.margin"),
        )

    def sensors(self, value: Any, base_frame: str) -> tuple[AnySensorSetup, ...]:
        if not isinstance(value, list):
            self.fail("sensors", f"must be a list of sensors (got {_describe(value)})")
        if not value:
            self.fail("sensors", "must list at least one sensor")
        sensors: list[AnySensorSetup] = []
        names: dict[str, int] = {}
        topics: dict[str, int] = {}
        for i, item in enumerate(value):
            sensor = self.sensor(item, f"sensors[{i}]", base_frame)
            if sensor.name in names:
                self.fail(
                    f"sensors[{i}].name", f"duplicate sensor name {sensor.name!r} (also sensors[{names[sensor.name]}])"
                )
            if sensor.topic in topics:
                j = topics[sensor.topic]
                self.fail(
                    f"sensors[{i}].topic", f"duplicate topic {sensor.topic!r} (also sensors[{j}], {sensors[j].name})"
                )
            names[sensor.name] = i
            topics[sensor.topic] = i
            sensors.append(sensor)
        return tuple(sensors)

    def sensor(self, value: Any, path: str, base_frame: str) -> AnySensorSetup:
        if not isinstance(value, dict):
            self.fail(path, f"must be a mapping (got {_describe(value)})")
        if "type" not in value:
            self.fail(f"{path}.type", f"required key is missing (one of {' | '.join(SENSOR_TYPES)})")
        kind = self.choice(value["type"], f"{path}.type", SENSOR_TYPES)
        required = ("name", "type", "pose", "range", "topic") + (() if kind == "depth_camera" else ("angle",))
        if kind == "depth_camera":
            required += ("width", "height")
        elif kind == "lidar":
            required += ("elevation",)
        s = self.mapping(value, path, _SENSOR_KEYS[kind], required)

        p = self.mapping(s["pose"], f"{path}.pose", ("xyz", "rpy"), ())
        xyz = self.vec3(self.get(p, "xyz", [0.0, 0.0, 0.0]), f"{path}.pose.xyz")
        rpy = self.vec3(self.get(p, "rpy", [0.0, 0.0, 0.0]), f"{path}.pose.rpy")
        T = pose_matrix(xyz, rpy)
        T.flags.writeable = False

        rg = self.mapping(s["range"], f"{path}.range", ("min", "max"), ("min", "max"))
        range_min = self.number(rg["min"], f"{path}.range.min")
        range_max = self.number(rg["max"], f"{path}.range.max")
        if kind == "depth_camera" and not range_min > 0.0:
            self.fail(f"{path}.range.min", f"must be positive: a depth camera's z-depth (got {_fmt(range_min)})")
        if range_min < 0.0:
            self.fail(f"{path}.range.min", f"must not be negative (got {_fmt(range_min)})")
        if not range_min < range_max:
            self.fail(f"{path}.range.min", f"must be less than range.max (got {_fmt(range_min)} >= {_fmt(range_max)})")

        common: dict[str, Any] = dict(
            name=self.string(s["name"], f"{path}.name"),
            frame=self.string(self.get(s, "frame", base_frame), f"{path}.frame"),
            xyz=xyz,
            rpy_rad=rpy,
            T_frame_sensor=T,
            topic=self.string(s["topic"], f"{path}.topic"),
            range_min=range_min,
            range_max=range_max,
            invalid=self.choice(self.get(s, "invalid", _DEFAULT_INVALID[kind]), f"{path}.invalid", INVALID_POLICIES),
            noise=self.noise(s.get("noise"), f"{path}.noise"),
            timeout=self.positive(self.get(s, "timeout", 0.5), f"{path}.timeout"),
            rate=None if s.get("rate") is None else self.positive(s["rate"], f"{path}.rate"),
        )
        if kind == "depth_camera":
            return self.depth_camera(s, path, common)
        azimuth = self.angle_grid(s["angle"], f"{path}.angle")
        if kind == "laser_scanner":
            return LaserScannerSetup(
                **common,
                angle_min_rad=azimuth[0],
                angle_max_rad=azimuth[1],
                angle_increment_rad=azimuth[2],
                count=azimuth[3],
            )
        elevation = self.angle_grid(s["elevation"], f"{path}.elevation", elevation=True)
        if azimuth[3] * elevation[3] > MAX_RAYS:
            self.fail(
                f"{path}.angle",
                f"{azimuth[3]} x {elevation[3]} = {azimuth[3] * elevation[3]} beams: more than "
                f"the {MAX_RAYS} a sensor may have",
            )
        return LidarSetup(
            **common,
            azimuth_min_rad=azimuth[0],
            azimuth_max_rad=azimuth[1],
            azimuth_increment_rad=azimuth[2],
            azimuth_count=azimuth[3],
            elevation_min_rad=elevation[0],
            elevation_max_rad=elevation[1],
            elevation_increment_rad=elevation[2],
            elevation_count=elevation[3],
        )

    def noise(self, value: Any, path: str) -> NoiseModel:
        n = self.mapping(value, path, ("sigma", "k"))
        sigma = self.get(n, "sigma", [0.0, 0.0, 0.0])
        coefficients: tuple[float, ...]
        if isinstance(sigma, (int, float)) and not isinstance(sigma, bool):
            coefficients = (self.non_negative(sigma, f"{path}.sigma"), 0.0, 0.0)
        else:
            if not isinstance(sigma, list) or len(sigma) != 3:
                self.fail(f"{path}.sigma", f"must be a list [s0, s1, s2] or one number (got {_describe(sigma)})")
            coefficients = tuple(self.non_negative(v, f"{path}.sigma[{i}]") for i, v in enumerate(sigma))
        return NoiseModel(
            s0=coefficients[0],
            s1=coefficients[1],
            s2=coefficients[2],
            k=self.non_negative(self.get(n, "k", 3.0), f"{path}.k"),
        )

    def depth_camera(self, s: dict[str, Any], path: str, common: dict[str, Any]) -> DepthCameraSetup:
        width = self.integer(s["width"], f"{path}.width")
        height = self.integer(s["height"], f"{path}.height")
        for key, v in (("width", width), ("height", height)):
            if v <= 0:
                self.fail(f"{path}.{key}", f"must be positive (got {v})")
        if width * height > MAX_RAYS:
            self.fail(
                f"{path}.width",
                f"{width} x {height} = {width * height} pixels: more than the {MAX_RAYS} a sensor may have",
            )
        has_fov, has_intrinsics = s.get("fov") is not None, s.get("intrinsics") is not None
        if has_fov == has_intrinsics:
            self.fail(f"{path}.fov", "give exactly one of fov and intrinsics" + (" (got both)" if has_fov else ""))
        if has_fov:
            f = self.mapping(s["fov"], f"{path}.fov", ("horizontal", "vertical"), ("horizontal", "vertical"))
            angles = []
            for key in ("horizontal", "vertical"):
                deg = self.number(f[key], f"{path}.fov.{key}")
                if not 0.0 < deg < 180.0:
                    self.fail(f"{path}.fov.{key}", f"must lie in (0, 180) degrees (got {_fmt(deg)})")
                angles.append(math.radians(deg))
            fx = (width / 2.0) / math.tan(angles[0] / 2.0)
            fy = (height / 2.0) / math.tan(angles[1] / 2.0)
            cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
        else:
            k = self.mapping(s["intrinsics"], f"{path}.intrinsics", ("fx", "fy", "cx", "cy"), ("fx", "fy", "cx", "cy"))
            fx = self.positive(k["fx"], f"{path}.intrinsics.fx")
            fy = self.positive(k["fy"], f"{path}.intrinsics.fy")
            cx = self.number(k["cx"], f"{path}.intrinsics.cx")
            cy = self.number(k["cy"], f"{path}.intrinsics.cy")
        return DepthCameraSetup(**common, width=width, height=height, fx=fx, fy=fy, cx=cx, cy=cy)

    def angle_grid(self, value: Any, path: str, *, elevation: bool = False) -> tuple[float, float, float, int]:
        """(min, max, increment) in degrees -> (min_rad, max_rad, increment_rad, count)."""
        g = self.mapping(value, path, ("min", "max", "increment"), ("min", "max", "increment"))
        lo = self.number(g["min"], f"{path}.min")
        hi = self.number(g["max"], f"{path}.max")
        step = self.positive(g["increment"], f"{path}.increment")
        if lo > hi:
            self.fail(f"{path}.min", f"must not exceed {path.rsplit('.', 1)[-1]}.max (got {_fmt(lo)} > {_fmt(hi)})")
        if elevation:
            if lo < -90.0:
                self.fail(f"{path}.min", f"must be at least -90 degrees (got {_fmt(lo)})")
            if hi > 90.0:
                self.fail(f"{path}.max", f"must be at most 90 degrees (got {_fmt(hi)})")
        count = math.floor((hi - lo) / step + 0.5) + 1
        if not elevation and (count - 1) * step >= 360.0 - 1e-9:
            self.fail(
                path,
                f"beams must not wrap onto each other: {count} beams of {_fmt(step)} degrees span "
                f"{_fmt((count - 1) * step)} >= 360 (at most 360 - increment)",
            )
        if count > 1_000_000:
            self.fail(f"{path}.increment", f"gives {count} beams (at most 1000000)")
        return math.radians(lo), math.radians(hi), math.radians(step), count

"""Ground-truth oracles for the safety tests (SPEC §4 "Safety"): from the simulator's exact
scene geometry and per-ray labels, on the pipeline's voxel lattice:

- which voxels hold part of an obstacle (people's body parts and static objects): exact
  shape-vs-voxel-box tests for spheres, capsules and boxes (separating axes), dense sampling
  (spacing ≤ r/10, volume and surface) for cylinders, surface sampling for meshes;
- which voxels hold an obstacle surface that a sensor sees (each ray labelled person/static
  with a return, back-projected with its depth);
- distances from points, voxel boxes and shapes to the robot's collision meshes (coal, an
  independent library, on one BVH of all links).

Masks are bool arrays in the pipeline's (nz, ny, nx) order on a `Grid` (min cell, dims,
resolution); cell k covers [k·r, (k+1)·r) per axis as in closerange.Lattice.
Everything is vectorised numpy except the coal distance calls.

`replay` simulates a scene, replays its bag through closerange.monitor.Monitor and keeps, per
fused frame, the pipeline's sets and record beside the simulator's ground truth.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

LABEL_NONE, LABEL_ROBOT, LABEL_PERSON, LABEL_STATIC, LABEL_FLOOR = 0, 1, 2, 3, 4
OBSTACLE_LABELS = (LABEL_PERSON, LABEL_STATIC)


# ---------------------------------------------------------------------------------------------
# The lattice


@dataclass(frozen=True)
class Grid:
    """The voxel lattice: cells min_cell + [0, dims) per axis (x, y, z), edge `resolution` [m]."""

    min_cell: np.ndarray  # (3,) int, x y z
    dims: np.ndarray  # (3,) int, nx ny nz
    resolution: float

    @staticmethod
    def of(lattice) -> Grid:
        return Grid(np.asarray(lattice.min_cell, int), np.asarray(lattice.dims, int), float(lattice.resolution))

    @property
    def shape(self) -> tuple[int, int, int]:
        """(nz, ny, nx), the masks' shape."""
        return int(self.dims[2]), int(self.dims[1]), int(self.dims[0])

    def empty(self) -> np.ndarray:
        return np.zeros(self.shape, bool)

    def cells_of(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices relative to min_cell, (N, 3) int x y z, and (N,) bool inside the grid."""
        idx = np.floor(np.asarray(points, float) / self.resolution).astype(np.int64) - self.min_cell
        inside = np.all((idx >= 0) & (idx < self.dims), axis=1)
        return idx, inside

    def mask_of_points(self, points: np.ndarray) -> np.ndarray:
        """Voxels holding at least one of the points (N, 3) [m] in B; points outside are dropped."""
        mask = self.empty()
        idx, inside = self.cells_of(points)
        idx = idx[inside]
        mask[idx[:, 2], idx[:, 1], idx[:, 0]] = True
        return mask

    def boxes(self, lo_cell: np.ndarray, hi_cell: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """All cells of the index range [lo_cell, hi_cell] (relative, inclusive, clipped) as
        ((V, 3) int relative indices x y z, (V, 3) float box centres [m])."""
        lo = np.maximum(lo_cell, 0)
        hi = np.minimum(hi_cell, self.dims - 1)
        if np.any(hi < lo):
            return np.zeros((0, 3), np.int64), np.zeros((0, 3))
        axes = [np.arange(lo[a], hi[a] + 1) for a in range(3)]
        idx = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        return idx, self.centres(idx)

    def centres(self, idx: np.ndarray) -> np.ndarray:
        """Box centres [m] of relative cell indices (V, 3) x y z."""
        return (np.asarray(idx) + self.min_cell + 0.5) * self.resolution

    def indices(self, mask: np.ndarray) -> np.ndarray:
        """Relative cell indices (V, 3) x y z of the set voxels of a (nz, ny, nx) mask."""
        z, y, x = np.nonzero(mask)
        return np.stack([x, y, z], axis=1)

    def range_of(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Relative cell index range [lo_cell, hi_cell] covering the box [lo, hi] [m]."""
        r = self.resolution
        return (
            np.floor(np.asarray(lo) / r).astype(np.int64) - self.min_cell,
            np.floor(np.asarray(hi) / r).astype(np.int64) - self.min_cell,
        )


# ---------------------------------------------------------------------------------------------
# Shapes of the ground truth (frame B)


@dataclass
class Shape:
    """One solid of the ground truth in frame B. kind: box (size, pose = centre), sphere
    (center, radius), capsule (a, b, radius), cylinder (radius, length, pose: axis z, centred),
    mesh (vertices (V, 3) in B, faces (F, 3)). `owner` names the person or object."""

    kind: str
    owner: str
    label: int
    dark: bool = False
    size: np.ndarray | None = None
    pose: np.ndarray | None = None
    center: np.ndarray | None = None
    radius: float = 0.0
    a: np.ndarray | None = None
    b: np.ndarray | None = None
    length: float = 0.0
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo, hi) [m]."""
        if self.kind == "sphere":
            return self.center - self.radius, self.center + self.radius
        if self.kind == "capsule":
            return np.minimum(self.a, self.b) - self.radius, np.maximum(self.a, self.b) + self.radius
        if self.kind == "box":
            half = np.abs(self.pose[:3, :3]) @ (np.asarray(self.size) / 2.0)
            return self.pose[:3, 3] - half, self.pose[:3, 3] + half
        if self.kind == "cylinder":
            half = np.abs(self.pose[:3, :3]) @ np.array([self.radius, self.radius, self.length / 2.0])
            return self.pose[:3, 3] - half, self.pose[:3, 3] + half
        return self.vertices.min(axis=0), self.vertices.max(axis=0)


def shapes_from_ground_truth(people: dict | str | None, static: dict | str | None) -> list[Shape]:
    """Shapes of one stamp from the simulator's /ground_truth/people and /ground_truth/static
    JSON (frame B at that stamp). Dark body parts: every part of a dark-clothed person but the head."""
    from closerange.sim import geometry as geo

    shapes: list[Shape] = []
    people = json.loads(people) if isinstance(people, str) else people
    static = json.loads(static) if isinstance(static, str) else static
    for person in (people or {}).get("people", []):
        dark = bool(person.get("dark_clothing", False))
        for part in person["parts"]:
            shapes.append(_shape(part, person["name"], LABEL_PERSON, dark and part["name"] != "head"))
    for obj in (static or {}).get("objects", []):
        s = _shape(obj, obj["name"], LABEL_STATIC, False)
        if s.kind == "mesh":
            from pathlib import Path

            v, f = geo.load_mesh_file(Path(obj["file"]))
            v = v * np.asarray(obj.get("scale", [1.0, 1.0, 1.0]))
            s.vertices, s.faces = geo.transform_points(s.pose, v), f
        shapes.append(s)
    return shapes


def _shape(d: dict, owner: str, label: int, dark: bool) -> Shape:
    kind = d["shape"]
    s = Shape(kind, owner, label, dark)
    if "pose" in d:
        s.pose = np.asarray(d["pose"], float)
    if kind == "box":
        s.size = np.asarray(d["size"], float)
    elif kind == "sphere":
        s.radius = float(d["radius"])
        s.center = np.asarray(d["center"], float) if "center" in d else s.pose[:3, 3].copy()
    elif kind == "capsule":
        s.a, s.b, s.radius = np.asarray(d["a"], float), np.asarray(d["b"], float), float(d["radius"])
    elif kind == "cylinder":
        s.radius, s.length = float(d["radius"]), float(d["length"])
    elif kind != "mesh":
        raise ValueError(f"unknown ground-truth shape {kind!r}")
    return s


# ---------------------------------------------------------------------------------------------
# Shape vs voxel boxes


def _point_box_distance(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance [m] of points (N, 3) to axis-aligned boxes [lo, hi] (N, 3) (0 inside)."""
    return np.linalg.norm(np.maximum(np.maximum(lo - points, points - hi), 0.0), axis=-1)


def _segment_box_distance(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance [m] of the segment a–b to each box [lo, hi] (N, 3): the distance along the
    segment is convex, so a ternary search finds its minimum."""
    n = len(lo)
    t0, t1 = np.zeros(n), np.ones(n)

    def f(t):
        return _point_box_distance(a + t[:, None] * (b - a), lo, hi)

    for _ in range(60):  # ternary search: the bracket shrinks to (2/3)^60 ≈ 3e-11
        m1, m2 = t0 + (t1 - t0) / 3.0, t1 - (t1 - t0) / 3.0
        left = f(m1) <= f(m2)
        t1 = np.where(left, m2, t1)
        t0 = np.where(left, t0, m1)
    return np.minimum.reduce([f(np.zeros(n)), f(np.ones(n)), f(t0), f(t1)])


def _obb_overlaps_voxels(
    centre: np.ndarray, R: np.ndarray, half: np.ndarray, voxel_centres: np.ndarray, voxel_half: float
) -> np.ndarray:
    """Separating-axis test of an oriented box (centre, rotation R (3, 3), half extents (3,))
    against axis-aligned cubes (centres (N, 3), half edge): True where they overlap (touching counts)."""
    axes = [np.eye(3)[i] for i in range(3)] + [R[:, j] for j in range(3)]
    for i in range(3):
        for j in range(3):
            c = np.cross(np.eye(3)[i], R[:, j])
            if np.linalg.norm(c) > 1e-9:
                axes.append(c / np.linalg.norm(c))
    overlap = np.ones(len(voxel_centres), bool)
    d = centre - voxel_centres
    for axis in axes:
        r_voxel = voxel_half * np.abs(axis).sum()
        r_box = float(np.sum(half * np.abs(R.T @ axis)))
        overlap &= np.abs(d @ axis) <= r_voxel + r_box + 1e-12
    return overlap


def sample_shape(shape: Shape, spacing: float, erosion: float = 0.0) -> np.ndarray:
    """Points (N, 3) [m] in B inside (or on) the shape shrunk by `erosion`: a volume grid of
    `spacing` plus the surface at `spacing` (meshes: the surface only)."""
    if shape.kind == "mesh":
        return _sample_triangles(shape.vertices, shape.faces, spacing)
    lo, hi = shape.aabb()
    axes = [np.arange(lo[k], hi[k] + spacing, spacing) for k in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    surface = _surface_samples(shape, spacing, erosion)
    inside = signed_distance(shape, grid) <= -erosion
    return np.concatenate([grid[inside], surface])


def _surface_samples(shape: Shape, spacing: float, erosion: float) -> np.ndarray:
    if shape.kind == "cylinder":
        r, h = shape.radius - erosion, shape.length / 2.0 - erosion
        n_ang = max(8, int(math.ceil(2 * math.pi * r / spacing)))
        ang = 2 * math.pi * np.arange(n_ang) / n_ang
        zs = np.linspace(-h, h, max(2, int(math.ceil(2 * h / spacing)) + 1))
        side = np.stack(
            [
                np.repeat(r * np.cos(ang)[None], len(zs), 0),
                np.repeat(r * np.sin(ang)[None], len(zs), 0),
                np.repeat(zs[:, None], n_ang, 1),
            ],
            -1,
        ).reshape(-1, 3)
        g = np.arange(-r, r + spacing, spacing)
        gx, gy = np.meshgrid(g, g, indexing="ij")
        disc = np.stack([gx.ravel(), gy.ravel()], 1)
        disc = disc[np.linalg.norm(disc, axis=1) <= r]
        caps = np.concatenate([np.c_[disc, np.full(len(disc), -h)], np.c_[disc, np.full(len(disc), h)]])
        local = np.concatenate([side, caps])
        return local @ shape.pose[:3, :3].T + shape.pose[:3, 3]
    if shape.kind == "sphere" or shape.kind == "capsule":
        r = shape.radius - erosion
        n = max(16, int(math.ceil(4 * math.pi * r * r / spacing**2)))
        k = np.arange(n) + 0.5
        phi = np.arccos(1 - 2 * k / n)
        theta = math.pi * (1 + math.sqrt(5)) * k
        dirs = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)
        if shape.kind == "sphere":
            return shape.center + r * dirs
        steps = max(2, int(math.ceil(np.linalg.norm(shape.b - shape.a) / spacing)) + 1)
        ts = np.linspace(0.0, 1.0, steps)
        centres = shape.a + ts[:, None] * (shape.b - shape.a)
        return (centres[:, None, :] + r * dirs[None]).reshape(-1, 3)
    # box
    h = np.asarray(shape.size) / 2.0 - erosion
    pts = []
    for axis in range(3):
        others = [k for k in range(3) if k != axis]
        u = np.linspace(-h[others[0]], h[others[0]], max(2, int(math.ceil(2 * h[others[0]] / spacing)) + 1))
        v = np.linspace(-h[others[1]], h[others[1]], max(2, int(math.ceil(2 * h[others[1]] / spacing)) + 1))
        gu, gv = np.meshgrid(u, v, indexing="ij")
        for sign in (-1.0, 1.0):
            p = np.zeros((gu.size, 3))
            p[:, others[0]], p[:, others[1]], p[:, axis] = gu.ravel(), gv.ravel(), sign * h[axis]
            pts.append(p)
    local = np.concatenate(pts)
    return local @ shape.pose[:3, :3].T + shape.pose[:3, 3]


def _sample_triangles(vertices: np.ndarray, faces: np.ndarray, spacing: float) -> np.ndarray:
    tri = vertices[faces]
    out = [tri.reshape(-1, 3)]
    longest = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max()
    n = max(1, int(math.ceil(longest / spacing)))
    for i in range(n + 1):
        for j in range(n + 1 - i):
            w = np.array([i, j, n - i - j], float) / n
            out.append(np.einsum("k,fkd->fd", w, tri))
    return np.concatenate(out)


def signed_distance(shape: Shape, points: np.ndarray) -> np.ndarray:
    """Signed distance [m] of points (N, 3) to the solid (negative inside); meshes: unsigned."""
    points = np.asarray(points, float)
    if shape.kind == "sphere":
        return np.linalg.norm(points - shape.center, axis=1) - shape.radius
    if shape.kind == "capsule":
        ab = shape.b - shape.a
        denom = float(ab @ ab)
        t = np.zeros(len(points)) if denom == 0 else np.clip((points - shape.a) @ ab / denom, 0.0, 1.0)
        return np.linalg.norm(points - (shape.a + t[:, None] * ab), axis=1) - shape.radius
    if shape.kind in ("box", "cylinder"):
        p = (points - shape.pose[:3, 3]) @ shape.pose[:3, :3]
        if shape.kind == "box":
            q = np.abs(p) - np.asarray(shape.size) / 2.0
        else:
            q = np.stack([np.linalg.norm(p[:, :2], axis=1) - shape.radius, np.abs(p[:, 2]) - shape.length / 2.0], 1)
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
    raise ValueError("signed_distance: meshes have no inside here")


def shape_voxels(shape: Shape, grid: Grid, erosion: float = 0.0) -> np.ndarray:
    """Voxels whose box intersects the shape shrunk by `erosion` [m] (exact for spheres,
    capsules and boxes; cylinders and meshes by sampling at ≤ r/10, which can only miss a sliver
    thinner than the spacing — never adds a voxel the shape does not reach)."""
    r = grid.resolution
    lo, hi = shape.aabb()
    lo_cell, hi_cell = grid.range_of(lo - 1e-9, hi + 1e-9)
    idx, centres = grid.boxes(lo_cell, hi_cell)
    mask = grid.empty()
    if len(idx) == 0:
        return mask
    half = r / 2.0
    if shape.kind == "sphere":
        hit = (
            _point_box_distance(np.broadcast_to(shape.center, centres.shape), centres - half, centres + half)
            <= shape.radius - erosion
        )
    elif shape.kind == "capsule":
        hit = _segment_box_distance(shape.a, shape.b, centres - half, centres + half) <= shape.radius - erosion
    elif shape.kind == "box":
        hit = _obb_overlaps_voxels(
            shape.pose[:3, 3], shape.pose[:3, :3], np.asarray(shape.size) / 2.0 - erosion, centres, half
        )
    else:
        return grid.mask_of_points(sample_shape(shape, r / 10.0, erosion))
    idx = idx[hit]
    mask[idx[:, 2], idx[:, 1], idx[:, 0]] = True
    return mask


def obstacle_voxels(shapes: list[Shape], grid: Grid, erosion: float = 0.0, dark_only: bool = False) -> np.ndarray:
    """Union of shape_voxels over the shapes (dark_only: only dark body parts)."""
    mask = grid.empty()
    for s in shapes:
        if not dark_only or s.dark:
            mask |= shape_voxels(s, grid, erosion)
    return mask


# ---------------------------------------------------------------------------------------------
# What the sensors see


def sensor_rays(sensor) -> np.ndarray:
    """Ray directions (H, W, 3) in the sensor frame, from the setup alone (SPEC §1.3): depth
    cameras ((u − cx)/fx, (v − cy)/fy, 1) (multiply by z-depth); laser scanners unit vectors at
    angle_min + k·increment about z (1 × beams; multiply by the range)."""
    if sensor.kind == "depth_camera":
        u, v = np.meshgrid(np.arange(sensor.width), np.arange(sensor.height))
        return np.stack([(u - sensor.cx) / sensor.fx, (v - sensor.cy) / sensor.fy, np.ones(u.shape)], -1)
    if sensor.kind == "laser_scanner":
        a = sensor.angle_min_rad + sensor.angle_increment_rad * np.arange(sensor.count)
        return np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], -1)[None]
    raise ValueError(f"sensor_rays: {sensor.kind} not supported")


def visible_obstacle_points(
    sensor, values: np.ndarray, labels: np.ndarray, T_base_sensor: np.ndarray, rays: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The obstacle surface points a sensor sees: every ray labelled person or static with a
    return (finite value), back-projected with its (true, noise-free) depth, in B.
    values (H, W) [m] (z-depth or range), labels (H, W) uint8. Returns ((N, 3) points, (N,) labels)."""
    rays = sensor_rays(sensor) if rays is None else rays
    values = np.asarray(values, float).reshape(rays.shape[:2])
    labels = np.asarray(labels).reshape(rays.shape[:2])
    keep = np.isfinite(values) & np.isin(labels, OBSTACLE_LABELS)
    p_sensor = values[keep][:, None] * rays[keep]
    return p_sensor @ T_base_sensor[:3, :3].T + T_base_sensor[:3, 3], labels[keep]


# ---------------------------------------------------------------------------------------------
# Distances to the robot (coal)


class RobotGeometry:
    """The robot's collision meshes at one state, in B, as one coal BVH: exact distances
    (GJK/EPA on the BVH, ~1e-6 m) to points, voxel boxes and ground-truth shapes."""

    def __init__(self, meshes: list[tuple[np.ndarray, np.ndarray]]) -> None:
        import coal

        self._coal = coal
        vertices, faces, offset = [], [], 0
        for v, f in meshes:
            v = np.asarray(v, float)
            vertices.append(v)
            faces.append(np.asarray(f, np.int64) + offset)
            offset += len(v)
        model = coal.BVHModelOBBRSS()
        model.beginModel(0, 0)
        model.addVertices(np.concatenate(vertices))
        model.addTriangles(np.concatenate(faces).astype(np.int32))
        model.endModel()
        self._model = model
        self._identity = coal.Transform3s()
        self._request = coal.DistanceRequest()

    def _distance(self, geometry, T: np.ndarray) -> float:
        coal = self._coal
        pose = coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))
        d = coal.distance(self._model, self._identity, geometry, pose, self._request, coal.DistanceResult())
        return max(float(d), 0.0)

    def point_distances(self, points: np.ndarray) -> np.ndarray:
        """Distance [m] of each point (N, 3) to the robot surface (0 inside a link's hull is not
        detected: coal measures to the triangles)."""
        coal = self._coal
        probe = coal.Sphere(1e-7)
        T = np.eye(4)
        out = np.empty(len(points))
        for i, p in enumerate(np.asarray(points, float)):
            T[:3, 3] = p
            out[i] = self._distance(probe, T) + 1e-7
        return out

    def box_distances(self, centres: np.ndarray, edge: float) -> np.ndarray:
        """Distance [m] of each axis-aligned cube (centres (N, 3), edge) to the robot."""
        box = self._coal.Box(edge, edge, edge)
        T = np.eye(4)
        out = np.empty(len(centres))
        for i, c in enumerate(np.asarray(centres, float)):
            T[:3, 3] = c
            out[i] = self._distance(box, T)
        return out

    def shape_distance(self, shape: Shape) -> float:
        """Distance [m] of a ground-truth solid to the robot."""
        coal = self._coal
        if shape.kind == "sphere":
            T = np.eye(4)
            T[:3, 3] = shape.center
            return self._distance(coal.Sphere(shape.radius), T)
        if shape.kind == "capsule":
            from closerange.sim import geometry as geo

            length = float(np.linalg.norm(shape.b - shape.a))
            T = geo.frame_from_z(shape.a, shape.b)
            T[:3, 3] = (shape.a + shape.b) / 2.0
            return self._distance(coal.Capsule(shape.radius, length), T)
        if shape.kind == "box":
            return self._distance(coal.Box(*np.asarray(shape.size, float)), shape.pose)
        if shape.kind == "cylinder":
            return self._distance(coal.Cylinder(shape.radius, shape.length), shape.pose)
        return float(self.point_distances(shape.vertices).min())


def lower_bound_distance_in(
    shapes: list[Shape],
    grid: Grid,
    region: np.ndarray,
    robot: RobotGeometry,
    erosion: float = 0.0,
    exclude_within: float = -1.0,
) -> tuple[float, np.ndarray | None]:
    """A lower bound [m] on the distance from the robot to the part of the obstacles that lies
    in the voxels of `region`: min over region voxels v holding shape s of
    max(distance(robot, s), distance(robot, box of v)) — each term bounds the distance to s ∩ v
    from below. Voxels whose box is within `exclude_within` of the robot are left out (the
    self filter counts what lies within the padding as robot). Returns (bound or inf, voxel centre)."""
    best, where = math.inf, None
    r = grid.resolution
    for s in shapes:
        cells = shape_voxels(s, grid, erosion) & region
        if not cells.any():
            continue
        d_shape = robot.shape_distance(s)
        if d_shape >= best:
            continue
        centres = grid.centres(grid.indices(cells))
        d_box = robot.box_distances(centres, r)
        keep = d_box > exclude_within
        if not keep.any():
            continue
        values = np.maximum(d_box[keep], d_shape)
        k = int(np.argmin(values))
        if values[k] < best:
            best, where = float(values[k]), centres[keep][k]
    return best, where


# ---------------------------------------------------------------------------------------------
# Simulate and replay

SCENES = Path(__file__).resolve().parent.parent / "data" / "scenes"


@dataclass
class Capture:
    """One sensor frame as the simulator made it."""

    sensor: int
    stamp: float
    values: np.ndarray | None = None  # (H, W) [m] z-depth or range, NaN = no return
    labels: np.ndarray | None = None  # (H, W) uint8, the simulator's ray labels


@dataclass
class FusedFrame:
    stamp: float
    record: dict
    obstacle: np.ndarray
    free: np.ndarray
    reachable: np.ndarray
    captures: list[Capture]  # each sensor's newest frame (None entries dropped)
    exact: bool  # the people are where they were at every capture time
    shapes: list[Shape]  # ground truth at `stamp`
    sensor_points: list[tuple] = field(default_factory=list)  # Monitor per-sensor (points, labels, T)


@dataclass
class Replay:
    setup: object
    simulator: object
    grid: Grid
    frames: list[FusedFrame]


def replay(
    scene_file: str | Path,
    out: Path,
    *,
    noise: bool = False,
    setup=None,
    keep_sensor_points: bool = False,
    every: int = 1,
) -> Replay:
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
    grid = Grid.of(monitor.lattice)
    topic_sensor = {s.topic: i for i, s in enumerate(setup.sensors)}
    info_topic = {f"{s.topic.rpartition('/')[0]}/camera_info": i for i, s in enumerate(setup.sensors)}
    label_topic = {f"{s.topic}/labels": i for i, s in enumerate(setup.sensors)}

    with bags.open_bag(out) as reader:
        messages = list(reader.messages())
    for m in messages:
        if m.topic == setup.topics.joint_states:
            monitor.add_joint_state(m.stamp, m.data.names, m.data.positions)
        elif setup.topics.odometry is not None and m.topic == setup.topics.odometry:
            monitor.add_odometry(m.stamp, m.data)
    people_gt: dict[float, dict] = {}
    static_gt: dict[float, dict] = {}
    newest: dict[int, Capture] = {}
    frames: list[FusedFrame] = []
    skipped: list[str] = []
    groups = bags.group_frames(
        (m for m in messages if m.topic not in (setup.topics.joint_states, setup.topics.odometry)), skipped.append
    )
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
        frame = FusedFrame(
            t,
            result.record(),
            result.obstacle_mask(),
            result.free_mask(),
            result.reachable_mask(),
            captures,
            exact,
            shapes_from_ground_truth(people_gt[key], static_gt[key]),
        )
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


def robot_geometry(sim, stamp: float) -> RobotGeometry:
    """The robot's collision meshes at the simulator's exact state at `stamp`."""
    state = sim.robot_state(stamp)
    return RobotGeometry([(np.asarray(v), np.asarray(f)) for v, f in sim.robot.collision_meshes_base(state)])


def T_base_sensor(sim, sensor: int, stamp: float) -> np.ndarray:
    return sim.T_base_sensor(sim.sensors[sensor], sim.robot_state(stamp))

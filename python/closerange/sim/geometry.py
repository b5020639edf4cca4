"""Triangle meshes of simple shapes and rigid transforms, in plain numpy.

Meshes are pairs ``(vertices (V, 3) float64 [m], faces (F, 3) int32)`` with outward
counter-clockwise faces. Tessellated curved shapes put their vertices *on* the true
surface, so every mesh point lies inside (or on) the exact shape: a rendered point is
within the chord error (r·(1 − cos(π/segments))) of the exact surface.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from pathlib import Path
from typing import TypeAlias

import numpy as np
import numpy.typing as npt

F64: TypeAlias = npt.NDArray[np.float64]
#: (vertices (V, 3) float64 [m], faces (F, 3) int32)
Mesh: TypeAlias = tuple[F64, npt.NDArray[np.int32]]


def rpy_matrix(roll: float, pitch: float, yaw: float) -> F64:
    """URDF's rpy: R = Rz(yaw)·Ry(pitch)·Rx(roll), (3, 3)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def pose_matrix(xyz: npt.ArrayLike, rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> F64:
    """(4, 4) homogeneous transform from a translation [m] and URDF rpy [rad]."""
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(*rpy)
    T[:3, 3] = xyz
    return T


def planar_pose(x: float, y: float, yaw: float, z: float = 0.0) -> F64:
    """Trans(x, y, z)·Rz(yaw), (4, 4)."""
    return pose_matrix((x, y, z), (0.0, 0.0, yaw))


def invert(T: F64) -> F64:
    """Inverse of a rigid (4, 4) transform."""
    Ti = np.eye(4)
    R = T[:3, :3]
    Ti[:3, :3] = R.T
    Ti[:3, 3] = -R.T @ T[:3, 3]
    return Ti


def transform_points(T: F64, points: F64) -> F64:
    """points (N, 3) [m] mapped by the (4, 4) transform T."""
    mapped: F64 = points @ T[:3, :3].T + T[:3, 3]
    return mapped


def transform_mesh(T: F64, mesh: Mesh) -> Mesh:
    return np.ascontiguousarray(transform_points(T, mesh[0])), mesh[1]


def frame_from_z(a: npt.ArrayLike, b: npt.ArrayLike) -> F64:
    """(4, 4) transform with origin a and z axis along b − a (x, y chosen stably)."""
    z = np.asarray(b, float) - np.asarray(a, float)
    n = np.linalg.norm(z)
    z = z / n if n > 1e-12 else np.array([0.0, 0.0, 1.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, a
    return T


def box_mesh(size: npt.ArrayLike) -> Mesh:
    """Axis-aligned box centred at the origin, size (3,) [m]: 8 vertices, 12 faces."""
    h = np.asarray(size, float) / 2.0
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    vertices = signs * h
    # vertex index = 4·(x>0) + 2·(y>0) + (z>0)
    quads = [
        (0, 1, 3, 2),
        (4, 6, 7, 5),  # −x, +x
        (0, 4, 5, 1),
        (2, 3, 7, 6),  # −y, +y
        (0, 2, 6, 4),
        (1, 5, 7, 3),
    ]  # −z, +z
    faces = []
    for a, b, c, d in quads:
        faces += [(a, b, c), (a, c, d)]
    return vertices, np.array(faces, np.int32)


def _revolve(profile: list[tuple[float, float]], segments: int) -> Mesh:
    """Surface of revolution about z of a profile [(radius, z), …] from bottom to top.
    Profile points with radius 0 become single pole vertices."""
    angles = 2.0 * np.pi * np.arange(segments) / segments
    ring_dirs = np.stack([np.cos(angles), np.sin(angles), np.zeros(segments)], axis=1)
    vertices: list[F64] = []
    rings: list[list[int]] = []
    for radius, z in profile:
        start = sum(len(v) for v in vertices)
        if radius <= 0.0:
            vertices.append(np.array([[0.0, 0.0, z]]))
            rings.append([start] * segments)
        else:
            ring = ring_dirs * radius
            ring[:, 2] = z
            vertices.append(ring)
            rings.append(list(range(start, start + segments)))
    faces = []
    for lower, upper in zip(rings[:-1], rings[1:]):
        for k in range(segments):
            k1 = (k + 1) % segments
            a, b, c, d = lower[k], lower[k1], upper[k1], upper[k]
            if a != b:
                faces.append((a, b, c))
            if c != d:
                faces.append((a, c, d))
    return np.concatenate(vertices), np.array(faces, np.int32)


def cylinder_mesh(radius: float, length: float, segments: int = 32) -> Mesh:
    """Cylinder about z centred at the origin, with caps."""
    h = length / 2.0
    return _revolve([(0.0, -h), (radius, -h), (radius, h), (0.0, h)], segments)


def capsule_mesh(radius: float, length: float, segments: int = 16, rings: int = 4) -> Mesh:
    """Capsule about z: segment from z = 0 to z = length, radius r (total length + 2r)."""
    profile = [(0.0, -radius)]
    for i in range(1, rings):
        phi = -np.pi / 2 + i * (np.pi / 2) / rings
        profile.append((radius * math.cos(phi), radius * math.sin(phi)))
    profile.append((radius, 0.0))
    profile.append((radius, length))
    for i in range(1, rings):
        phi = i * (np.pi / 2) / rings
        profile.append((radius * math.cos(phi), length + radius * math.sin(phi)))
    profile.append((0.0, length + radius))
    return _revolve(profile, segments)


def sphere_mesh(radius: float, segments: int = 24) -> Mesh:
    """Sphere centred at the origin."""
    rings = max(4, segments // 2)
    profile = [
        (radius * math.sin(math.pi * i / rings), -radius * math.cos(math.pi * i / rings)) for i in range(rings + 1)
    ]
    profile[0], profile[-1] = (0.0, -radius), (0.0, radius)
    return _revolve(profile, segments)


def plane_mesh(half_extent: float, tile: float, z: float = 0.0) -> Mesh:
    """Square in the plane z, [−half_extent, half_extent]², in tiles of size `tile`, normal +z."""
    n = max(1, int(math.ceil(2 * half_extent / tile)))
    xs = np.linspace(-half_extent, half_extent, n + 1)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    vertices = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return vertices, faces.astype(np.int32)


def load_mesh_file(path: Path) -> Mesh:
    """Reads an STL (binary or ASCII) or OBJ file; raises ValueError with a one-line reason."""
    suffix = path.suffix.lower()
    data = path.read_bytes()
    if suffix == ".stl":
        return _read_stl(data)
    if suffix == ".obj":
        return _read_obj(data.decode("utf-8", errors="replace"))
    raise ValueError(f"unsupported mesh format {path.suffix!r} (STL or OBJ)")


def _read_stl(data: bytes) -> Mesh:
    if len(data) >= 84:
        count = struct.unpack_from("<I", data, 80)[0]
        if len(data) == 84 + 50 * count:
            records = np.frombuffer(
                data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=count, offset=84
            )
            vertices = records["v"].reshape(-1, 3).astype(np.float64)
            return vertices, np.arange(len(vertices), dtype=np.int32).reshape(-1, 3)
    text = data.decode("ascii", errors="replace")
    coords = [line.split()[1:4] for line in text.splitlines() if line.strip().startswith("vertex")]
    if not coords or len(coords) % 3:
        raise ValueError("not a valid STL file")
    vertices = np.array(coords, dtype=np.float64)
    return vertices, np.arange(len(vertices), dtype=np.int32).reshape(-1, 3)


def _read_obj(text: str) -> Mesh:
    vertices, faces = [], []
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            vertices.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            idx = [int(p.split("/")[0]) for p in parts[1:]]
            idx = [i - 1 if i > 0 else len(vertices) + i for i in idx]
            faces += [(idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1)]
    if not vertices or not faces:
        raise ValueError("OBJ file without vertices or faces")
    v = np.array(vertices, np.float64)
    f = np.array(faces, np.int32)
    if f.min() < 0 or f.max() >= len(v):
        raise ValueError("OBJ face index out of range")
    return v, f


# ---- exact distances to shapes (ground truth checks) ----


def distance_to_box(points: F64, T_world_box: F64, size: npt.ArrayLike) -> F64:
    """Unsigned distance [m] of points (N, 3) to the surface of a box of `size` posed by T."""
    p = transform_points(invert(T_world_box), points)
    h = np.asarray(size, float) / 2.0
    q = np.abs(p) - h
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(q.max(axis=1), 0.0)
    distance: F64 = np.abs(outside + inside)
    return distance


def distance_to_capsule(points: F64, a: npt.ArrayLike, b: npt.ArrayLike, radius: float) -> F64:
    """Unsigned distance [m] of points (N, 3) to the surface of the capsule a–b of `radius`."""
    a = np.asarray(a, float)
    ab = np.asarray(b, float) - a
    denom = float(ab @ ab)
    t = np.zeros(len(points)) if denom == 0 else np.clip((points - a) @ ab / denom, 0.0, 1.0)
    closest = a + t[:, None] * ab
    distance: F64 = np.abs(np.linalg.norm(points - closest, axis=1) - radius)
    return distance

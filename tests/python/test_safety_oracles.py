"""The ground-truth oracles of the safety tests, checked on their own: exact shape-vs-voxel
tests against dense sampling in both directions, back-projection against an analytic plane,
coal distances against brute force."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import ground_truth as gt

R = 0.1
GRID = gt.Grid(np.array([-10, -10, 0]), np.array([20, 20, 15]), R)


def _rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _random_shapes(seed: int) -> list[gt.Shape]:
    rng = np.random.default_rng(seed)
    shapes = []
    for kind in ("sphere", "capsule", "box", "cylinder"):
        for _ in range(2):
            c = rng.uniform([-0.5, -0.5, 0.4], [0.5, 0.5, 1.0])
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = _rotation(rng), c
            s = gt.Shape(kind, kind, gt.LABEL_PERSON, pose=pose)
            if kind == "sphere":
                s.center, s.radius = c, rng.uniform(0.03, 0.3)
            elif kind == "capsule":
                d = rng.normal(size=3)
                s.a, s.b, s.radius = c, c + rng.uniform(0.05, 0.6) * d / np.linalg.norm(d), rng.uniform(0.02, 0.12)
            elif kind == "box":
                s.size = rng.uniform(0.02, 0.5, 3)
            else:
                s.radius, s.length = rng.uniform(0.03, 0.2), rng.uniform(0.05, 0.6)
            shapes.append(s)
    return shapes


def _voxel_min_signed_distance(shape: gt.Shape, centres: np.ndarray, step: float) -> np.ndarray:
    """Min over a dense grid of points of each voxel box of the signed distance to the shape."""
    offs = np.arange(-R / 2, R / 2 + 1e-12, step)
    local = np.stack(np.meshgrid(offs, offs, offs, indexing="ij"), -1).reshape(-1, 3)
    points = (np.asarray(centres)[:, None, :] + local[None]).reshape(-1, 3)
    return gt.signed_distance(shape, points).reshape(len(centres), -1).min(axis=1)


@pytest.mark.parametrize("seed", [0])
def test_shape_voxels_hold_every_point_of_the_shape(seed):
    # Nothing missing: every sampled point of the solid (volume and surface, 6 mm) lies in a voxel
    # of the mask. For cylinders the mask is itself sampled at r/10 = 1 cm, so the check there
    # is at that spacing's own points, shifted: only voxels entered by less than ~1 cm may differ.
    for s in _random_shapes(seed):
        mask = gt.shape_voxels(s, GRID)
        points = gt.sample_shape(s, 0.006)
        inside = GRID.mask_of_points(points)
        missing = inside & ~mask
        if s.kind == "cylinder":
            # a missed voxel holds only a sliver: its points are within a sampling step of the mask's
            idx = GRID.indices(missing)
            if len(idx):
                d = _voxel_min_signed_distance(s, GRID.centres(idx), 0.01)
                assert d.min() > -0.0101, f"cylinder voxel missed with {-d.min():.4f} m of depth"
        else:
            assert not missing.any(), f"{s.kind}: {int(missing.sum())} voxels with shape points not in the mask"


@pytest.mark.parametrize("seed", [0])
def test_shape_voxels_hold_nothing_spurious(seed):
    # Nothing spurious: every voxel of the mask reaches the solid (a dense grid in the voxel comes
    # within half a grid step of it).
    step = 0.02
    for s in _random_shapes(seed):
        mask = gt.shape_voxels(s, GRID)
        assert mask.any()
        d = _voxel_min_signed_distance(s, GRID.centres(GRID.indices(mask)), step)
        assert d.max() <= step * math.sqrt(3) / 2 + 1e-9, f"{s.kind}: voxel {d.max():.4f} m from the shape"


def test_erosion_shrinks_the_mask_to_the_deep_part():
    s = gt.Shape("sphere", "ball", gt.LABEL_STATIC, center=np.array([0.05, 0.05, 0.55]), radius=0.149)
    full, eroded = gt.shape_voxels(s, GRID), gt.shape_voxels(s, GRID, erosion=0.01)
    assert (eroded & ~full).sum() == 0
    # centre in cell (0, 0, 5): the sphere reaches one cell and a 4.9 cm rim beyond it along each axis
    assert full.sum() == 3 * 3 * 3 and eroded.sum() == 3 * 3 * 3
    s.radius = 0.055  # reaches 5 mm into each face neighbour: gone once eroded by 1 cm
    assert gt.shape_voxels(s, GRID).sum() == 7 and gt.shape_voxels(s, GRID, erosion=0.01).sum() == 1


def test_visible_points_of_a_wall_before_a_camera():
    # a camera at the origin looking along +x (optical z = x) at a wall x = 2: every pixel labelled
    # static back-projects onto x = 2; a label-robot pixel and an invalid pixel give no point.
    cam = SimpleNamespace(kind="depth_camera", width=8, height=6, fx=4.0, fy=4.0, cx=3.5, cy=2.5)
    T = np.eye(4)
    T[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]  # optical z → x, x → −y, y → −z
    T[:3, 3] = [0.0, 0.0, 1.0]
    z = np.full((6, 8), 2.0)
    labels = np.full((6, 8), gt.LABEL_STATIC, np.uint8)
    labels[0, 0] = gt.LABEL_ROBOT
    z[5, 7] = np.nan
    points, lab = gt.visible_obstacle_points(cam, z, labels, T)
    assert len(points) == 48 - 2 and np.all(lab == gt.LABEL_STATIC)
    np.testing.assert_allclose(points[:, 0], 2.0)
    # pixel (u, v) = (7, 0): right and up of the centre → −y and +z in B
    u7v0 = points[6]
    np.testing.assert_allclose(u7v0, [2.0, -2.0 * 3.5 / 4.0, 1.0 + 2.0 * 2.5 / 4.0])


def test_laser_rays_follow_the_beam_rule():
    laser = SimpleNamespace(kind="laser_scanner", angle_min_rad=-math.pi / 2, angle_increment_rad=math.pi / 2, count=3)
    rays = gt.sensor_rays(laser)
    np.testing.assert_allclose(rays[0], [[0, -1, 0], [1, 0, 0], [0, 1, 0]], atol=1e-12)


def _brute_point_triangle_distance(p: np.ndarray, tri: np.ndarray) -> float:
    """Distance of one point to triangles by dense barycentric sampling (upper bound, fine)."""
    n = 60
    w = np.array([(i, j, n - i - j) for i in range(n + 1) for j in range(n + 1 - i)], float) / n
    pts = np.einsum("sk,fkd->fsd", w, tri).reshape(-1, 3)
    return float(np.linalg.norm(pts - p, axis=1).min())


def test_robot_geometry_distances_against_brute_force():
    from closerange.sim import geometry as geo

    box = geo.transform_mesh(geo.pose_matrix([0.2, -0.1, 0.8], [0.3, 0.2, 0.1]), geo.box_mesh([0.3, 0.2, 0.4]))
    robot = gt.RobotGeometry([box])
    rng = np.random.default_rng(3)
    points = rng.uniform([-0.5, -0.8, 0.2], [0.9, 0.6, 1.4], (20, 3))
    tri = box[0][box[1]]
    d = robot.point_distances(points)
    brute = np.array([_brute_point_triangle_distance(p, tri) for p in points])
    assert np.all(d <= brute + 1e-6) and np.all(brute - d < 0.01)
    # a cube voxel and a sphere: exact analytic values
    far = np.array([[1.5, -0.1, 0.8]])
    d_box = robot.box_distances(far, 0.1)[0]
    d_point = robot.point_distances(far)[0]
    assert d_point - 0.05 * math.sqrt(3) - 1e-6 <= d_box <= d_point - 0.05 + 1e-6
    s = gt.Shape("sphere", "ball", gt.LABEL_STATIC, center=far[0], radius=0.1)
    assert robot.shape_distance(s) == pytest.approx(d_point - 0.1, abs=1e-5)
    c = gt.Shape("capsule", "arm", gt.LABEL_PERSON, a=far[0], b=far[0] + [0.5, 0.0, 0.0], radius=0.1)
    assert robot.shape_distance(c) == pytest.approx(d_point - 0.1, abs=1e-5)


def test_lower_bound_distance_in_region():
    from closerange.sim import geometry as geo

    robot = gt.RobotGeometry([geo.box_mesh([0.2, 0.2, 0.2])])  # centred at the origin: faces at ±0.1
    ball = gt.Shape("sphere", "ball", gt.LABEL_STATIC, center=np.array([0.75, 0.05, 0.05]), radius=0.2)
    everything = np.ones(GRID.shape, bool)
    bound, _ = gt.lower_bound_distance_in([ball], GRID, everything, robot)
    # true distance 0.75 − 0.1 − 0.2 = 0.45; the voxel boxes of the region are at 0.4 from the robot
    assert bound == pytest.approx(0.45, abs=1e-5)
    # only the ball's far half: the voxels from x = 0.8 on; the part in them is ≥ 0.7 away
    far = GRID.empty()
    far[:, :, 18:] = True
    bound, where = gt.lower_bound_distance_in([ball], GRID, far, robot)
    assert 0.45 < bound <= 0.7 + 1e-9 and where[0] > 0.8
    assert gt.lower_bound_distance_in([ball], GRID, GRID.empty(), robot)[0] == math.inf

"""Binding contract of the renderer, the ray caster and the self filter."""

import math

import numpy as np
import pytest

import closerange as cr


def box(lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    v = np.array([[hi[0] if i & 1 else lo[0], hi[1] if i & 2 else lo[1], hi[2] if i & 4 else lo[2]] for i in range(8)])
    f = np.array(
        [
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ],
        dtype=np.int32,
    )
    return v, f


def camera():
    return cr.DepthCamera.from_fov(64, 48, math.radians(57), math.radians(43), 0.6, 7.0)


def test_render_plane_gives_exact_depth_and_mesh_ids():
    plane = (
        np.array([[-9, -9, 2.5], [9, -9, 2.5], [9, 9, 2.5], [-9, 9, 2.5]], float),
        np.array([[0, 1, 2], [0, 2, 3]], np.int32),
    )
    rng, mesh_id = cr.render(camera(), [box([-0.2, -0.2, 1.0], [0.2, 0.2, 1.5]), plane])
    assert rng.shape == (48, 64) and rng.dtype == np.float32
    assert mesh_id.shape == (48, 64) and mesh_id.dtype == np.int32
    assert np.all(rng[mesh_id == 1] == np.float32(2.5))
    assert np.all(np.abs(rng[mesh_id == 0] - 1.0) < 1e-6)
    assert (mesh_id == 0).sum() > 50


def test_render_nothing_is_nan():
    rng, mesh_id = cr.render(camera(), [])
    assert np.isnan(rng).all() and (mesh_id == -1).all()


def test_render_equals_ray_caster_on_camera_rays():
    meshes = [box([-0.3, -0.2, 1.0], [0.1, 0.3, 1.6]), box([0.0, -0.4, 2.0], [0.6, 0.1, 2.4])]
    cam = camera()
    rng, _ = cr.render(cam, meshes)
    rays = cam.rays().reshape(-1, 3)
    distance, mesh = cr.RayCaster(meshes).cast(np.zeros_like(rays), rays, 100.0)
    z = (distance / np.linalg.norm(rays, axis=1)).reshape(48, 64)
    np.testing.assert_array_equal(np.isnan(z), np.isnan(rng))
    np.testing.assert_allclose(rng[~np.isnan(rng)], z[~np.isnan(z)], atol=1e-5)


def test_ray_caster_batched_equals_per_item_and_misses_are_nan():
    caster = cr.RayCaster([box([-1, -1, -1], [1, 1, 1])])
    origins = np.array([[0, 0, -5], [0, 0, -5], [3, 3, 3]], float)
    directions = np.array([[0, 0, 2], [0, 0, -1], [1, 0, 0]], float)  # not unit: normalised
    distance, mesh = caster.cast(origins, directions, 10.0)
    assert distance[0] == pytest.approx(4.0) and mesh[0] == 0
    assert math.isnan(distance[1]) and mesh[1] == -1
    for i in range(3):
        d, m = caster.cast(origins[i : i + 1], directions[i : i + 1], 10.0)
        assert (math.isnan(d[0]) and math.isnan(distance[i])) or d[0] == distance[i]
        assert m[0] == mesh[i]


def test_mesh_arrays_contract():
    v, f = box([0, 0, 1], [1, 1, 2])
    with pytest.raises(TypeError):
        cr.render(camera(), [(v[:, :2], f)])  # (V, 2) vertices
    with pytest.raises(ValueError, match="mesh 0"):
        cr.render(camera(), [(v, f + 10)])  # face index out of range
    with pytest.raises(TypeError):
        cr.RayCaster([(v, f)]).cast(np.zeros((2, 2)), np.ones((2, 2)), 1.0)
    with pytest.raises(ValueError, match="rows"):
        cr.RayCaster([(v, f)]).cast(np.zeros((2, 3)), np.ones((3, 3)), 1.0)
    # float32 vertices and int64 faces are converted.
    rng, _ = cr.render(camera(), [(v.astype(np.float32), f.astype(np.int64))])
    assert np.isfinite(rng).any()


def test_self_filter_labels_and_contract():
    robot = [box([-0.2, -0.2, 1.8], [0.2, 0.2, 2.2])]
    cam = cr.DepthCamera.from_fov(65, 49, math.radians(60), math.radians(45), 0.5, 7.0)
    frame = np.full((49, 65), 4.0, np.float32)
    frame[24, 32] = 1.78  # 2 cm in front of the robot
    frame[24, 33] = 1.76  # 4 cm in front
    frame[0, 0] = np.nan
    frame[0, 1] = 0.3  # too close: moved to range_min
    sf = cr.SelfFilter(robot, 0.03)
    assert sf.link_count == 1
    poses = [np.eye(4)]
    rng, labels = sf.apply(poses, cam, np.eye(4), frame)
    assert labels.dtype == np.uint8 and labels.shape == (49, 65)
    assert labels[24, 32] == int(cr.RayLabel.robot)
    assert labels[24, 33] == int(cr.RayLabel.obstacle)
    assert labels[0, 0] == int(cr.RayLabel.none) and math.isnan(rng[0, 0])
    assert labels[0, 1] == int(cr.RayLabel.obstacle) and rng[0, 1] == np.float32(0.5)
    assert labels[10, 10] == int(cr.RayLabel.obstacle)
    # Floor: the camera looking along B's z; a floor plane at z = 3.98 in B makes the wall floor.
    _, labels_floor = sf.apply(poses, cam, np.eye(4), frame, floor=(3.98, 0.05))
    assert labels_floor[10, 10] == int(cr.RayLabel.floor)
    assert labels_floor[24, 32] == int(cr.RayLabel.robot)
    with pytest.raises(ValueError, match="differs"):
        sf.apply(poses, cam, np.eye(4), frame[:, :10])
    with pytest.raises(ValueError, match="T_base_sensor"):
        sf.apply(poses, cam, np.zeros((4, 4)), frame)
    with pytest.raises(ValueError, match=r"T_base_link\[0\]"):
        sf.apply([np.zeros((4, 4))], cam, np.eye(4), frame)
    with pytest.raises(ValueError, match="T_base_link has 2"):
        sf.apply(poses * 2, cam, np.eye(4), frame)
    with pytest.raises(TypeError):
        sf.apply(poses, cam, np.eye(3), frame)
    with pytest.raises(ValueError, match="padding"):
        cr.SelfFilter(robot, -1.0)
    # The link mesh held in its own frame: moving the link moves what is robot.
    T = np.eye(4)
    T[0, 3] = 1.0
    moved = [(v - T[:3, 3], f) for v, f in robot]
    _, labels_moved = cr.SelfFilter(moved, 0.03).apply([T], cam, np.eye(4), frame)
    assert (labels_moved == labels).all()


def test_self_filter_laser_and_lidar_models():
    robot = [box([0.5, -0.1, -0.1], [0.7, 0.1, 0.1])]
    scanner = cr.LaserScanner(-math.pi / 2, math.radians(1.0), 181, 0.05, 8.0)
    scan = np.full((1, 181), 3.0, np.float32)
    scan[0, 90] = 0.52
    _, labels = cr.SelfFilter(robot, 0.03).apply([np.eye(4)], scanner, np.eye(4), scan)
    assert labels[0, 90] == int(cr.RayLabel.robot) and labels[0, 0] == int(cr.RayLabel.obstacle)
    lidar = cr.Lidar(-math.pi, math.radians(2), 180, math.radians(-15), math.radians(2), 16, 0.2, 10.0)
    frame, _ = cr.render(lidar, robot)
    frame = np.where(np.isnan(frame), np.float32(5.0), frame)
    _, labels = cr.SelfFilter(robot, 0.03).apply([np.eye(4)], lidar, np.eye(4), frame)
    assert (labels == int(cr.RayLabel.robot)).sum() > 5
    assert (labels == int(cr.RayLabel.obstacle)).sum() > 2000

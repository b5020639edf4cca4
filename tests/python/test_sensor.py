"""Binding contract of the sensor models and the ROS data conversions."""

import math

import numpy as np
import pytest

import closerange as cr


def test_models_constructible_and_rays_project_back():
    cam = cr.DepthCamera(64, 48, 50.0, 50.0, 31.5, 23.5, 0.6, 7.0)
    assert (cam.width, cam.height, cam.fx, cam.cx) == (64, 48, 50.0, 31.5)
    fov = cr.DepthCamera.from_fov(640, 480, math.radians(57), math.radians(43), 0.6, 7.0)
    assert fov.fx == pytest.approx(320 / math.tan(math.radians(28.5)))
    scanner = cr.LaserScanner(-math.radians(135), math.radians(0.5), 541, 0.05, 8.0)
    lidar = cr.Lidar(-math.pi, math.radians(1), 360, math.radians(-15), math.radians(2), 16, 0.2, 10.0)
    for model, shape in [(cam, (48, 64)), (scanner, (1, 541)), (lidar, (16, 360))]:
        rays = model.rays()
        assert rays.shape == shape + (3,) and rays.dtype == np.float64
        p = model.project(2.0 * rays.reshape(-1, 3))
        v, u = np.divmod(np.arange(rays.shape[0] * rays.shape[1]), rays.shape[1])
        np.testing.assert_allclose(p[:, 0], u, atol=1e-9)
        if model is not scanner:
            np.testing.assert_allclose(p[:, 1], v, atol=1e-9)
    # Batched equals per item; not projectable -> NaN row.
    points = np.array([[0.1, 0.2, 1.0], [0.0, 0.0, -1.0], [1.0, -0.5, 3.0]])
    batched = cam.project(points)
    assert np.isnan(batched[1]).all()
    for i in range(3):
        np.testing.assert_array_equal(cam.project(points[i : i + 1])[0], batched[i])
    with pytest.raises(TypeError):
        cam.project(np.zeros((3, 2)))


def depth_bytes(depth, encoding, big):
    dtype = {"32FC1": np.float32, "16UC1": np.uint16}[encoding]
    values = depth if encoding == "32FC1" else np.nan_to_num(depth * 1000.0).round()
    return values.astype(np.dtype(dtype).newbyteorder(">" if big else "<")).tobytes()


@pytest.mark.parametrize("encoding", ["32FC1", "16UC1"])
@pytest.mark.parametrize("big", [False, True])
def test_depth_image_plane_in_both_encodings(encoding, big):
    cam = cr.DepthCamera.from_fov(32, 24, math.radians(57), math.radians(43), 0.6, 7.0)
    plane = (
        np.array([[-9, -9, 1.234], [9, -9, 1.234], [9, 9, 1.234], [-9, 9, 1.234]], float),
        np.array([[0, 1, 2], [0, 2, 3]], np.int32),
    )
    rendered, _ = cr.render(cam, [plane])
    step = 32 * (4 if encoding == "32FC1" else 2)
    image = cr.depth_image_to_range(cam, 32, 24, encoding, big, step, depth_bytes(rendered, encoding, big))
    assert image.shape == (24, 32) and image.dtype == np.float32
    np.testing.assert_allclose(image, 1.234, atol=1e-6)


def test_depth_image_errors():
    cam = cr.DepthCamera.from_fov(4, 3, 1.0, 1.0, 0.6, 7.0)
    with pytest.raises(ValueError, match="size 5 x 3"):
        cr.depth_image_to_range(cam, 5, 3, "32FC1", False, 20, bytes(60))
    with pytest.raises(ValueError, match="encoding 'bgr8'"):
        cr.depth_image_to_range(cam, 4, 3, "bgr8", False, 12, bytes(36))
    with pytest.raises(ValueError, match="cut short"):
        cr.depth_image_to_range(cam, 4, 3, "32FC1", False, 16, bytes(40))
    assert np.isnan(cr.depth_image_to_range(cam, 4, 3, "16UC1", False, 8, bytes(24))).all()


def test_laser_scan_and_point_cloud():
    scanner = cr.LaserScanner(-1.0, 0.5, 5, 0.05, 8.0)
    r = cr.laser_scan_to_range(scanner, np.array([np.nan, np.inf, 9.0, 0.01, 2.5], np.float32))
    assert r.shape == (1, 5)
    assert np.isnan(r[0, :3]).all() and r[0, 3] == np.float32(0.01) and r[0, 4] == np.float32(2.5)
    with pytest.raises(ValueError, match="beams"):
        cr.laser_scan_to_range(scanner, np.ones(4, np.float32))
    with pytest.raises(TypeError):
        cr.laser_scan_to_range(scanner, np.ones((5, 1), np.float32))
    lidar = cr.Lidar(-math.pi, math.radians(1), 360, math.radians(-15), math.radians(2), 16, 0.2, 10.0)
    a = math.radians(179.7)
    points = np.array([[4 * math.cos(a), 4 * math.sin(a), 0.0], [np.nan, 0, 0], [0.0, 0.0, 5.0]])
    image = cr.point_cloud_to_range(lidar, points)
    assert image.shape == (16, 360)
    assert np.isfinite(image).sum() == 1
    assert np.nanmax(image[7:9, 0]) == pytest.approx(4.0, abs=1e-5)

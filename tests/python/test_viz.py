"""closerange.viz: Figure 7-like snapshots, the distance plot and the Rerun recording, on a
synthetic scene made here (a box robot, a person of voxels to its left, a static obstacle
behind it, the occluded space behind both, a minimum-distance line).

No warning filters are needed: matplotlib runs headless through matplotlib.figure.Figure
(Agg), and the Rerun recording goes to a file sink only (no viewer, no network).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from closerange.errors import CloserangeError
from closerange.viz import LABEL_FLOOR, LABEL_OBSTACLE, LABEL_ROBOT, FrameView, SensorView

RESOLUTION = 0.1


def box_mesh(low, high):
    """An axis-aligned box as 8 vertices (float64) and 12 triangles (int32)."""
    (x0, y0, z0), (x1, y1, z1) = low, high
    vertices = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                         [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], dtype=np.float64)
    faces = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                      [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]], dtype=np.int32)
    return vertices, faces


def rotated_z(vertices, angle, pivot):
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return (vertices - pivot) @ R.T + pivot


def cells_centres(low_cell, high_cell):
    """Centres of the lattice cells k with low_cell <= k < high_cell on each axis."""
    axes = [np.arange(lo, hi) for lo, hi in zip(low_cell, high_cell)]
    k = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return (k + 0.5) * RESOLUTION


def make_sensors(rng, points_per_sensor=300):
    T_cam = np.eye(4)
    T_cam[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)  # optical: z fwd = B x
    T_cam[:3, 3] = [0.3, 0.3, 1.3]
    T_laser = np.eye(4)
    T_laser[:3, 3] = [0.6, 0.35, 0.15]
    points = rng.uniform([-1, -1, 0], [1, 1.5, 1.8], size=(points_per_sensor, 3))
    labels = rng.choice([LABEL_OBSTACLE, LABEL_ROBOT, LABEL_FLOOR], size=points_per_sensor).astype(np.uint8)
    camera = SensorView(name="kinect_left", kind="depth_camera", T_base_sensor=T_cam,
                        points_base=points, labels=labels, width=640, height=480, fx=589.4,
                        fy=609.3, cx=319.5, cy=239.5, range_max=7.0)
    laser = SensorView(name="laser_front", kind="laser_scanner", T_base_sensor=T_laser,
                       points_base=points[:50], labels=labels[:50], angle_min=-math.radians(135),
                       angle_increment=math.radians(0.5), count=541, range_max=8.0)
    return [camera, laser]


def make_frame(index: int, count: int = 6, with_measured=True, with_line=True, sensors=True) -> FrameView:
    """Frame `index` of a scene where a person walks in from the robot's left (+y)."""
    rng = np.random.default_rng(index)
    t = index / max(count - 1, 1)
    platform = box_mesh((-0.6, -0.35, 0.0), (0.6, 0.35, 0.5))
    column = box_mesh((-0.1, -0.1, 0.5), (0.1, 0.1, 1.1))
    upper = box_mesh((-0.06, -0.06, 1.1), (0.55, 0.06, 1.2))
    upper = (rotated_z(upper[0], 0.8 * t, np.zeros(3)), upper[1])
    meshes = [platform, column, upper]
    # Person: 4 x 3 x 17 cells, walking from y = 1.6 m to y = 0.8 m.
    y_cell = int(round(16 - 8 * t))
    person = cells_centres((2, y_cell, 0), (6, y_cell + 3, 17))
    shelf = cells_centres((-14, -5, 0), (-12, 5, 10))
    measured = np.concatenate([person, shelf]) if with_measured else np.zeros((0, 3))
    occluded = np.concatenate([cells_centres((2, y_cell + 3, 0), (6, y_cell + 7, 17)),
                               cells_centres((-16, -5, 0), (-14, 5, 10))])
    robot_point = rotated_z(np.array([[0.55, 0.06, 1.15]]), 0.8 * t, np.zeros(3))[0]
    obstacle_point = person[np.argmin(np.linalg.norm(person - robot_point, axis=1))]
    distance = float(np.linalg.norm(obstacle_point - robot_point))
    line = with_line and with_measured
    return FrameView(
        frame=index, stamp=100.0 + 0.1 * index, robot_meshes=meshes,
        link_names=["platform", "column", "upper_arm"], resolution=RESOLUTION,
        measured_centres=measured, occluded_centres=occluded,
        free_centres=cells_centres((-3, -8, 0), (3, -5, 5)),
        reachable_centres=cells_centres((-10, -10, 0), (10, 10, 16)),
        min_distance=distance if line else None,
        min_distance_bound=distance - 0.087 if line else None,
        robot_point=robot_point if line else None, obstacle_point=obstacle_point if line else None,
        speed_factor=min(1.0, max(0.0, (distance - 0.3) / 1.0)) if line else None,
        protective_distance=0.45 if line else None,
        sensors=make_sensors(rng) if sensors else [],
    )


def test_frame_view_rejects_bad_arrays():
    with pytest.raises(CloserangeError, match="measured_centres"):
        FrameView(frame=0, stamp=0.0, measured_centres=np.zeros((4, 2)))
    with pytest.raises(CloserangeError, match="link_names"):
        FrameView(frame=0, stamp=0.0, robot_meshes=[box_mesh((0, 0, 0), (1, 1, 1))], link_names=[])
    with pytest.raises(CloserangeError, match="faces"):
        vertices, faces = box_mesh((0, 0, 0), (1, 1, 1))
        FrameView(frame=0, stamp=0.0, robot_meshes=[(vertices, faces + 8)], link_names=["a"])
    with pytest.raises(CloserangeError, match="robot_point"):
        FrameView(frame=0, stamp=0.0, robot_point=np.array([0.0, np.nan, 0.0]))
    with pytest.raises(CloserangeError, match="fx"):
        SensorView(name="cam", kind="depth_camera", T_base_sensor=np.eye(4), width=4, height=3)
    with pytest.raises(CloserangeError, match="kind"):
        SensorView(name="x", kind="radar", T_base_sensor=np.eye(4))
    with pytest.raises(CloserangeError, match="labels"):
        SensorView(name="l", kind="lidar", T_base_sensor=np.eye(4), points_base=np.zeros((3, 3)),
                   labels=np.zeros(2, np.uint8), angle_min=-3.0, angle_increment=0.1, count=60,
                   range_max=10.0)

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
    vertices = np.array(
        [
            [x0, y0, z0],
            [x1, y0, z0],
            [x1, y1, z0],
            [x0, y1, z0],
            [x0, y0, z1],
            [x1, y0, z1],
            [x1, y1, z1],
            [x0, y1, z1],
        ],
        dtype=np.float64,
    )
    faces = np.array(
        [
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ],
        dtype=np.int32,
    )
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
    camera = SensorView(
        name="kinect_left",
        kind="depth_camera",
        T_base_sensor=T_cam,
        points_base=points,
        labels=labels,
        width=640,
        height=480,
        fx=589.4,
        fy=609.3,
        cx=319.5,
        cy=239.5,
        range_max=7.0,
    )
    laser = SensorView(
        name="laser_front",
        kind="laser_scanner",
        T_base_sensor=T_laser,
        points_base=points[:50],
        labels=labels[:50],
        angle_min=-math.radians(135),
        angle_increment=math.radians(0.5),
        count=541,
        range_max=8.0,
    )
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
    occluded = np.concatenate(
        [cells_centres((2, y_cell + 3, 0), (6, y_cell + 7, 17)), cells_centres((-16, -5, 0), (-14, 5, 10))]
    )
    robot_point = rotated_z(np.array([[0.55, 0.06, 1.15]]), 0.8 * t, np.zeros(3))[0]
    obstacle_point = person[np.argmin(np.linalg.norm(person - robot_point, axis=1))]
    distance = float(np.linalg.norm(obstacle_point - robot_point))
    line = with_line and with_measured
    return FrameView(
        frame=index,
        stamp=100.0 + 0.1 * index,
        robot_meshes=meshes,
        link_names=["platform", "column", "upper_arm"],
        resolution=RESOLUTION,
        measured_centres=measured,
        occluded_centres=occluded,
        free_centres=cells_centres((-3, -8, 0), (3, -5, 5)),
        reachable_centres=cells_centres((-10, -10, 0), (10, 10, 16)),
        min_distance=distance if line else None,
        min_distance_bound=distance - 0.087 if line else None,
        robot_point=robot_point if line else None,
        obstacle_point=obstacle_point if line else None,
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
        SensorView(
            name="l",
            kind="lidar",
            T_base_sensor=np.eye(4),
            points_base=np.zeros((3, 3)),
            labels=np.zeros(2, np.uint8),
            angle_min=-3.0,
            angle_increment=0.1,
            count=60,
            range_max=10.0,
        )


# --- snapshots ------------------------------------------------------------------------------


def read_png(path):
    from matplotlib.image import imread

    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    return imread(path)[:, :, :3]


def red_mask(image):
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (r > 0.55) & (g < 0.25) & (b < 0.25)


def yellow_mask(image):
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (r > 0.85) & (g > 0.7) & (b < 0.3)


def test_voxel_faces_keep_only_the_outer_faces():
    from closerange.viz.figures import voxel_faces

    one = np.array([[0.05, 0.05, 0.05]])
    quads, directions = voxel_faces(one, RESOLUTION)
    assert sorted(directions.tolist()) == [0, 1, 2, 3, 4, 5]
    assert np.allclose(quads.min(axis=(0, 1)), 0.0) and np.allclose(quads.max(axis=(0, 1)), 0.1)
    two = np.array([[0.05, 0.05, 0.05], [0.15, 0.05, 0.05]])
    quads, directions = voxel_faces(two, RESOLUTION)
    assert len(quads) == 10  # the shared face is hidden on both sides
    # Only faces turned to the camera when `facing` is given.
    facing = np.array([1.0, 0.5, 0.2])
    quads, directions = voxel_faces(two, RESOLUTION, facing=facing)
    assert sorted(set(directions.tolist())) == [0, 2, 4] and len(quads) == 1 + 2 + 2
    # A solid 3x3x3 block shows 6 * 9 faces whatever the order of its centres.
    block = cells_centres((0, 0, 0), (3, 3, 3))[::-1]
    assert len(voxel_faces(block, RESOLUTION)[0]) == 54


def test_figure7_sequence_writes_pngs_of_the_expected_size(tmp_path):
    from closerange.viz.figures import FigureConfig, figure7_sequence

    frames = [make_frame(i, 10) for i in range(10)]
    paths = figure7_sequence(frames, tmp_path / "fig", count=6)
    assert len(paths) == 7 and paths[-1].name == "figure7_grid.png"
    assert [p.name for p in paths[:6]] == [f"figure7_{i:06d}.png" for i in (0, 2, 4, 5, 7, 9)]
    config = FigureConfig()
    for path in paths[:6]:
        image = read_png(path)
        assert image.shape[:2] == (config.height_px, config.width_px)
        assert image.reshape(-1, 3).std(axis=0).max() > 0.05  # not a single colour
        assert red_mask(image).sum() > 2000  # the person and the shelf, 10 cm cubes
        assert yellow_mask(image).sum() > 150  # the minimum-distance line
    grid = read_png(paths[-1])
    assert grid.shape[:2] == (config.height_px, 3 * config.width_px // 2)
    assert red_mask(grid).sum() > 6 * 400


def test_red_pixels_come_from_measured_voxels_and_yellow_from_the_line(tmp_path):
    from closerange.viz.figures import render_snapshot, view_box

    full = make_frame(3, 6)
    box = view_box([full])
    no_line = make_frame(3, 6, with_line=False)
    no_measured = make_frame(3, 6, with_measured=False)
    images = {
        name: read_png(render_snapshot(frame, tmp_path / f"{name}.png", box))
        for name, frame in (("full", full), ("no_line", no_line), ("no_measured", no_measured))
    }
    # The legend keeps a small red patch and yellow line in every picture.
    assert red_mask(images["full"]).sum() > 10 * red_mask(images["no_measured"]).sum()
    assert yellow_mask(images["full"]).sum() > 3 * yellow_mask(images["no_line"]).sum()
    # The red pixels lie where the voxels are drawn: same picture apart from them elsewhere.
    changed = np.abs(images["full"] - images["no_measured"]).max(axis=2) > 0.1
    red = red_mask(images["full"])
    assert (red & changed).sum() > 0.95 * (red & ~red_mask(images["no_measured"])).sum()


def test_figure7_sequence_of_few_frames_and_of_an_empty_map(tmp_path):
    from closerange.viz.figures import figure7_sequence

    empty = FrameView(
        frame=0, stamp=0.0, robot_meshes=[box_mesh((-0.5, -0.3, 0), (0.5, 0.3, 0.4))], link_names=["platform"]
    )
    paths = figure7_sequence([empty, make_frame(1, 2)], tmp_path, count=6)
    assert len(paths) == 3 and all(p.exists() for p in paths)
    assert red_mask(read_png(paths[0])).sum() < 300  # the legend only
    with pytest.raises(CloserangeError, match="no frames"):
        figure7_sequence([], tmp_path)


def test_distance_plot(tmp_path):
    from closerange.viz.figures import distance_plot

    records = [
        {
            "stamp": 10.0 + 0.1 * i,
            "min_distance": 1.5 - 0.05 * i,
            "min_distance_bound": 1.4 - 0.05 * i,
            "speed_factor": min(1.0, 0.1 * (20 - i)),
        }
        for i in range(20)
    ]
    records[7].update(min_distance=None, min_distance_bound=None, speed_factor=None)
    path = distance_plot(records, tmp_path / "plots" / "distance.png")
    image = read_png(path)
    assert image.shape[:2] == (480, 960)
    assert image.reshape(-1, 3).std(axis=0).max() > 0.05
    orange = (image[..., 0] > 0.75) & (image[..., 1] > 0.45) & (image[..., 1] < 0.65) & (image[..., 2] < 0.2)
    blue = (image[..., 2] > 0.6) & (image[..., 0] < 0.3)
    assert orange.sum() > 300 and blue.sum() > 300
    with pytest.raises(CloserangeError, match="record 1 has no key 'speed_factor'"):
        distance_plot(
            [records[0], {"stamp": 1.0, "min_distance": 1.0, "min_distance_bound": 1.0}], tmp_path / "bad.png"
        )
    with pytest.raises(CloserangeError, match="no records"):
        distance_plot([], tmp_path / "empty.png")


# --- recording ------------------------------------------------------------------------------


def test_rigid_motion_recovers_a_rotation_and_rejects_a_deformation():
    from closerange.viz.recording import rigid_motion

    rng = np.random.default_rng(7)
    reference = rng.normal(size=(50, 3))
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    t = np.array([0.3, -1.2, 0.7])
    found = rigid_motion(reference, reference @ R.T + t, 1e-9)
    assert found is not None and np.allclose(found[0], R) and np.allclose(found[1], t)
    assert rigid_motion(reference, reference * 1.01, 1e-6) is None
    mirrored = reference * np.array([1, 1, -1])
    assert rigid_motion(reference, mirrored, 1e-6) is None
    assert rigid_motion(reference, reference[:10], 1e-6) is None


def chunks_by_entity(path):
    from rerun.chunk import RrdReader

    result = {}
    for chunk in RrdReader(path).store().stream():
        result.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return result


def frames_with(batches, column):
    """Frame numbers at which `column` holds a value, over an entity's chunks."""
    frames = []
    for batch in batches:
        if column in batch.schema.names and "frame" in batch.schema.names:
            values = batch.column(column).to_pylist()
            frames += [f for f, v in zip(batch.column("frame").to_pylist(), values) if v is not None]
    return sorted(frames)


def test_recording_loads_back_with_every_frame(tmp_path):
    from rerun.chunk import RrdReader

    from closerange.viz.recording import write_recording

    count = 12
    frames = [make_frame(i, count, with_line=(i != 5)) for i in range(count)]
    path = write_recording(frames, tmp_path / "rec" / "closerange.rrd")
    assert path.exists() and path.stat().st_size > 10_000
    reader = RrdReader(path)
    assert [r.application_id for r in reader.recordings()] == ["closerange"]
    assert len(reader.blueprints()) == 1
    entities = chunks_by_entity(path)
    expected = {
        "/world",
        "/world/points",
        "/world/robot/platform",
        "/world/robot/column",
        "/world/robot/upper_arm",
        "/world/sensors/kinect_left",
        "/world/sensors/kinect_left/frustum",
        "/world/sensors/laser_front",
        "/world/sensors/laser_front/frustum",
        "/world/points/kinect_left",
        "/world/points/laser_front",
        "/world/voxels/measured",
        "/world/voxels/occluded",
        "/world/voxels/free",
        "/world/voxels/reachable",
        "/world/min_distance",
        "/scalars/distance/min_distance",
        "/scalars/distance/min_distance_bound",
        "/scalars/speed_factor",
    }
    assert expected <= set(entities)
    every = list(range(count))
    assert frames_with(entities["/world/voxels/measured"], "Boxes3D:centers") == every
    assert frames_with(entities["/world/points/kinect_left"], "Points3D:positions") == every
    assert frames_with(entities["/world/robot/upper_arm"], "Transform3D:mat3x3") == every
    # Rigid links: the mesh is logged once, the moving arm by its transform only.
    for link in ("platform", "column", "upper_arm"):
        assert frames_with(entities[f"/world/robot/{link}"], "Mesh3D:vertex_positions") == [0]
    # Static sensors: pose and frustum once.
    assert frames_with(entities["/world/sensors/kinect_left"], "Transform3D:translation") == [0]
    assert frames_with(entities["/world/sensors/kinect_left/frustum"], "Pinhole:image_from_camera") == [0]
    # The distance line: drawn in every frame with one, cleared in frame 5 which has none.
    line_frames = frames_with(entities["/world/min_distance"], "LineStrips3D:strips")
    assert line_frames == [i for i in every if i != 5]
    assert frames_with(entities["/world/min_distance"], "Clear:is_recursive") == [5]
    assert frames_with(entities["/scalars/distance/min_distance"], "Scalars:scalars") == line_frames
    # Voxel positions round-trip (float32).
    batch = [b for b in entities["/world/voxels/measured"] if "frame" in b.schema.names][0]
    first = np.array(batch.column("Boxes3D:centers").to_pylist()[0])
    assert np.allclose(first, frames[batch.column("frame").to_pylist()[0]].measured_centres, atol=1e-6)


def test_recording_relogs_a_mesh_that_deforms_and_caps_points(tmp_path):
    import dataclasses

    from closerange.viz.recording import RecordingConfig, write_recording

    frames = [make_frame(i, 3) for i in range(3)]
    v, f = frames[2].robot_meshes[0]
    frames[2] = dataclasses.replace(frames[2], robot_meshes=[(v * 1.1, f)] + frames[2].robot_meshes[1:])
    path = write_recording(frames, tmp_path / "r.rrd", RecordingConfig(max_points_per_sensor=100))
    entities = chunks_by_entity(path)
    assert frames_with(entities["/world/robot/platform"], "Mesh3D:vertex_positions") == [0, 2]
    sizes = [
        len(p)
        for b in entities["/world/points/kinect_left"]
        if "Points3D:positions" in b.schema.names
        for p in b.column("Points3D:positions").to_pylist()
    ]
    assert sizes == [100, 100, 100]
    with pytest.raises(CloserangeError, match="no frames"):
        write_recording([], tmp_path / "none.rrd")


def test_recording_stamp_timeline_is_a_timestamp_for_wall_clock_stamps(tmp_path):
    import dataclasses

    import pyarrow as pa

    from closerange.viz.recording import write_recording

    frames = [dataclasses.replace(make_frame(i, 2, sensors=False), stamp=1.7e9 + 0.1 * i) for i in range(2)]
    entities = chunks_by_entity(write_recording(frames, tmp_path / "wall.rrd"))
    batch = [b for b in entities["/world/voxels/measured"] if "stamp" in b.schema.names][0]
    assert pa.types.is_timestamp(batch.schema.field("stamp").type)
    seconds = [v.timestamp() for v in batch.column("stamp").to_pylist()]
    assert np.allclose(seconds, [1.7e9, 1.7e9 + 0.1], atol=1e-3)
    relative = chunks_by_entity(write_recording([make_frame(0, 2, sensors=False)], tmp_path / "rel.rrd"))
    batch = [b for b in relative["/world/voxels/measured"] if "stamp" in b.schema.names][0]
    assert pa.types.is_duration(batch.schema.field("stamp").type)


def test_recording_drives_the_platform_through_the_world(tmp_path):
    """With the platform's odometry pose every B entity moves with T_world_base, the platform's path
    grows, and min_distance_now, the unseen bound and the data ages are plotted."""
    from dataclasses import replace

    from closerange.viz.recording import BASE_ENTITIES, write_recording

    count = 5
    frames = []
    for i in range(count):
        T = np.eye(4)
        T[0, 3] = 0.2 * i
        frames.append(
            replace(
                make_frame(i, count),
                T_world_base=T,
                min_distance_now=0.3,
                min_distance_unseen_bound=0.0,
                data_age={"kinect_left": 0.01 * i},
            )
        )
    path = write_recording(frames, tmp_path / "drive.rrd")
    entities = chunks_by_entity(path)
    for entity in BASE_ENTITIES:
        assert frames_with(entities[f"/{entity}"], "Transform3D:translation") == list(range(count)), entity
    assert frames_with(entities["/world/platform_path"], "LineStrips3D:strips") == list(range(1, count))
    assert frames_with(entities["/scalars/distance/min_distance_now"], "Scalars:scalars") == list(range(count))
    assert frames_with(entities["/scalars/distance/min_distance_unseen_bound"], "Scalars:scalars") == list(range(count))
    assert frames_with(entities["/scalars/data_age/kinect_left"], "Scalars:scalars") == list(range(count))
    with pytest.raises(CloserangeError, match="T_world_base"):
        replace(make_frame(0, count), T_world_base=np.full((4, 4), np.nan))

"""The typed configuration of the bindings: configs as attributes, options as enums, the lattice's
cell arithmetic from the core."""

import numpy as np
import pytest

import closerange as cr
from closerange import _core
from closerange.monitor import pipeline_config


def test_config_is_edited_through_attributes():
    config = _core.PipelineConfig()
    config.robot.base_frame = "odom_link"  # nested configs are edited in place
    config.robot.platform = cr._core.PlatformConfig(0.5, 0.4, 1.0)
    config.bounds = cr.Box(np.array([-1.0, -2.0, 0.0]), np.array([1.0, 2.0, 1.5]))
    config.floor = cr._core.Floor(0.01, 0.04)
    config.free_space = cr.FreeSpace.paper
    config.method = cr.Method.traversal
    camera = cr.DepthCamera(64, 48, 50.0, 50.0, 31.5, 23.5, 0.3, 7.0)
    config.sensors = [
        cr.Sensor(
            "cam", camera, "base_link", np.eye(4), cr.InvalidPolicy.free, cr.NoiseModel(0.0, 0.0, 0.003, 3.0), 0.2
        )
    ]
    assert config.robot.base_frame == "odom_link"
    assert config.robot.platform.max_velocity_y == 0.4
    assert config.bounds.min.tolist() == [-1.0, -2.0, 0.0] and config.bounds.max.tolist() == [1.0, 2.0, 1.5]
    assert (config.floor.z, config.floor.margin) == (0.01, 0.04)
    assert config.free_space == cr.FreeSpace.paper and config.method == cr.Method.traversal
    (sensor,) = config.sensors
    assert (sensor.name, sensor.frame, sensor.invalid, sensor.timeout) == (
        "cam",
        "base_link",
        cr.InvalidPolicy.free,
        0.2,
    )
    assert sensor.noise.s2 == 0.003 and isinstance(sensor.model, cr.DepthCamera)
    config.floor = None
    assert config.floor is None


def test_sensor_pose_must_be_a_rigid_transform():
    camera = cr.DepthCamera(64, 48, 50.0, 50.0, 31.5, 23.5, 0.3, 7.0)
    with pytest.raises(ValueError, match="T_frame_sensor"):
        cr.Sensor("cam", camera, "base_link", np.full((4, 4), np.nan))


def test_the_default_setup_becomes_the_config_it_says():
    setup = cr.load_default_setup()
    config = pipeline_config(setup, threads=2, method="traversal")
    assert config.robot.base_frame == setup.robot.base_frame
    assert config.threads == 2 and config.method == cr.Method.traversal
    assert config.free_space == cr.FreeSpace[setup.fusion.free_space]
    assert [s.name for s in config.sensors] == [s.name for s in setup.sensors]
    for ours, theirs in zip(config.sensors, setup.sensors):
        assert ours.invalid == cr.InvalidPolicy[theirs.invalid]
        assert np.allclose(ours.T_frame_sensor, theirs.T_frame_sensor)


@pytest.mark.parametrize("resolution", [0.1, 0.05, 0.02, 0.3])
def test_setup_cells_are_the_lattices(resolution):
    """setup.CloseRange.min_cell / dims come from the core's Lattice.cell_range: equal to Lattice's."""
    from closerange.setup import CloseRange

    rng = np.random.default_rng(7)
    for _ in range(50):
        lo = rng.uniform(-3, 1, 3)
        hi = lo + rng.uniform(0.01, 3, 3)
        if rng.random() < 0.3:  # a box edge exactly on a cell border
            hi = np.round(hi / resolution) * resolution
            hi = np.maximum(hi, lo + resolution)
        box = CloseRange(resolution=resolution, bounds_min=tuple(lo), bounds_max=tuple(hi))
        lattice = cr.Lattice(resolution, lo, hi)
        assert box.min_cell == tuple(lattice.min_cell) and box.dims == tuple(lattice.dims)
    assert cr.Lattice.KEY_OFFSET == 32768

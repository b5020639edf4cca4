"""Binding contract of ReachabilityGrid: shapes, dtypes, a revolute arc, bad input."""

import math

import numpy as np
import pytest

import closerange
from closerange import _core


def single_joint_state(axis=(0.0, 0.0, 1.0), velocity=1.0):
    motion = _core.JointMotion()
    motion.name = "j"
    motion.axis_base = np.array(axis)
    motion.origin_base = np.zeros(3)
    motion.lower_delta = -math.inf
    motion.upper_delta = math.inf
    motion.max_velocity = velocity
    motion.child_link = 1
    motion.parent_joint = -1
    state = _core.RobotState()
    state.motions = [motion]
    state.link_motion = [-1, 0]
    return state


def test_arc_is_reachable_with_times_in_lattice_shape():
    lattice = closerange.Lattice(0.1, [-2.0, -2.0, 0.0], [2.0, 2.0, 1.0])
    grid = closerange.ReachabilityGrid(horizon=0.5, point_radius=0.0)
    points = np.array([[1.0, 0.0, 0.55]])
    result = grid.compute(lattice, single_joint_state(), points, np.array([1]))
    nx, ny, nz = lattice.dims
    assert result.min_time.shape == (nz, ny, nx)
    assert result.min_time.dtype == np.float32
    assert result.reachable.shape == (nz, ny, nx)
    assert result.count == int(result.reachable.sum())
    for delta in np.linspace(-0.5, 0.5, 201):
        p = np.array([math.cos(delta), math.sin(delta), 0.55])
        x, y, z = np.array(lattice.cell_of(p)) - np.array(lattice.min_cell)
        assert result.reachable[z, y, x] == 1
        assert result.min_time[z, y, x] <= abs(delta) + 1e-6
    assert np.isinf(result.min_time[result.reachable == 0]).all()


def test_bad_input_raises():
    lattice = closerange.Lattice(0.1, [-1.0, -1.0, 0.0], [1.0, 1.0, 1.0])
    grid = closerange.ReachabilityGrid()
    with pytest.raises(ValueError, match="link_of_point"):
        grid.compute(lattice, single_joint_state(), np.zeros((2, 3)), np.array([1]))
    with pytest.raises(ValueError, match="axis_base"):
        grid.compute(lattice, single_joint_state(axis=(0.0, 0.0, 0.0)), np.zeros((1, 3)), np.array([1]))
    with pytest.raises(ValueError, match="horizon"):
        closerange.ReachabilityGrid(horizon=0.0)

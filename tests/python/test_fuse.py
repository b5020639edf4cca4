import numpy as np
import pytest

import closerange as cr


def row_lattice(n):
    return cr.Lattice(0.1, [0.0, 0.0, 0.0], [0.1 * n, 0.1, 0.1])


def row(s):
    return np.array([c == "1" for c in s], dtype=bool)


def text(mask):
    return "".join("1" if v else "0" for v in np.asarray(mask).ravel())


def test_paper_fig5_robot_shadow_is_not_obstacle():
    lat = row_lattice(10)
    s1 = cr.FusionInput("s1", lat, row("0001000000"), row("0001111111"), row("1110000000"))
    s2 = cr.FusionInput("s2", lat, row("0000000000"), row("0000000000"), row("0000000111"))
    result, obstacle, measured, free = cr.fuse(lat, row("1111111111"), [s1, s2])
    assert obstacle.shape == (1, 1, 10) and obstacle.dtype == np.bool_
    assert text(obstacle) == "0001111000"
    assert text(measured) == "0001000000"
    assert text(free) == "1110000111"
    assert (result.obstacle_voxels, result.measured_voxels, result.free_voxels, result.unknown_voxels) == (4, 1, 6, 0)


def test_stale_sensor_is_reported_and_contributes_no_free_space():
    lat = row_lattice(10)
    s1 = cr.FusionInput("s1", lat, row("0001000000"), row("0001111111"), row("1110000000"))
    s2 = cr.FusionInput("s2", lat, row("0000000000"), row("0000000000"), row("0000000111"), stale=True)
    result, obstacle, _, free = cr.fuse(lat, np.ones(10, np.uint8), [s1, s2])
    assert result.stale_sensors == ["s2"]
    assert text(obstacle) == "0001111111"
    assert text(free) == "1110000000"


def test_random_masks_match_numpy_formula():
    rng = np.random.default_rng(4)
    lat = cr.Lattice(0.1, [-1.0, -1.0, 0.0], [1.0, 1.0, 1.0])
    shape = tuple(int(d) for d in lat.dims[::-1])
    C = rng.random(shape) < 0.7
    P = [rng.random(shape) < 0.05 for _ in range(3)]
    O = [(rng.random(shape) < 0.3) | p for p in P]
    F = [(rng.random(shape) < 0.5) & ~o for o in O]
    sensors = [cr.FusionInput(f"s{i}", lat, P[i], O[i], F[i]) for i in range(3)]
    _, obstacle, measured, free = cr.fuse(lat, C, sensors)
    expected = np.zeros(shape, bool)
    for i in range(3):
        others = np.zeros(shape, bool)
        for j in range(3):
            if j != i:
                others |= F[j]
        expected |= P[i] | (O[i] & ~others)
    expected &= C
    np.testing.assert_array_equal(obstacle, expected)
    np.testing.assert_array_equal(measured, C & (P[0] | P[1] | P[2]))
    np.testing.assert_array_equal(free, C & (F[0] | F[1] | F[2]) & ~expected)


def test_bad_masks_raise_clear_errors():
    lat = row_lattice(4)
    with pytest.raises(ValueError, match="P: dtype must be bool or uint8"):
        cr.FusionInput("s", lat, np.zeros(4, np.float64), row("0000"), row("0000"))
    with pytest.raises(ValueError, match="reachable: has 3 elements"):
        cr.fuse(lat, row("111"), [])
    with pytest.raises(ValueError, match="stale_policy"):
        cr.fuse(lat, row("1111"), [], stale_policy="maybe")

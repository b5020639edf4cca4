"""The per-sensor sets binding: argument contract and containment of the traversal's sets on one frame."""

import math

import numpy as np
import pytest

import closerange as cr
from closerange._core import classify


def camera_frame():
    """A 64x48 camera at (0, 0, 1) looking along +x at a wall 1.5 m away, with a box in front of part of it."""
    cam = cr.DepthCamera(64, 48, 50.0, 50.0, 31.5, 23.5, 0.3, 7.0)
    T = np.eye(4)
    T[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)  # optical z = base x
    T[:3, 3] = [0.0, 0.0, 1.0]
    rays = cam.rays()  # (H, W, 3), z = 1
    depth = np.full((48, 64), 1.5, dtype=np.float32)
    labels = np.full((48, 64), int(cr.RayLabel.obstacle), dtype=np.uint8)
    near = (np.abs(rays[..., 0]) < 0.2) & (np.abs(rays[..., 1]) < 0.2)
    depth[near] = 0.8
    labels[near & (np.arange(64)[None, :] < 32)] = int(cr.RayLabel.robot)  # the robot's arm on the left half
    depth[:3, :] = np.nan  # no returns at the top
    labels[:3, :] = int(cr.RayLabel.none)
    return cam, T, depth, labels


@pytest.fixture
def lattice():
    return cr.Lattice(0.05, [-0.5, -1.5, 0.0], [2.5, 1.5, 2.0])


def test_sets_shapes_and_containment(lattice):
    cam, T, depth, labels = camera_frame()
    proj = classify(lattice, cam, T, depth, labels, noise=(0.0, 0.0, 0.003, 3.0))
    trav = classify(lattice, cam, T, depth, labels, noise=(0.0, 0.0, 0.003, 3.0), method=cr.Method.traversal)
    shape = tuple(int(d) for d in lattice.dims)[::-1]
    for name in "PORUFV":
        a = getattr(proj, name)
        assert a.dtype == np.bool_ and a.shape == shape
    assert proj.O.any() and proj.R.any() and proj.F.any() and proj.U.any()
    np.testing.assert_array_equal(proj.P, trav.P)
    for name in "ORUV":  # the projection over-approximates these ...
        assert not (getattr(trav, name) & ~getattr(proj, name)).any(), name
    assert not (proj.F & ~trav.F).any()  # ... and under-approximates free space
    assert not (proj.F & (proj.O | proj.R | proj.U)).any()


def test_restrict_to(lattice):
    cam, T, depth, labels = camera_frame()
    full = classify(lattice, cam, T, depth, labels)
    mask = np.zeros(full.O.shape, dtype=bool)
    mask[:, :, : mask.shape[2] // 2] = True
    part = classify(lattice, cam, T, depth, labels, restrict_to=mask)
    for name in "PORUFV":
        np.testing.assert_array_equal(getattr(part, name), getattr(full, name) & mask)


def test_laser_scanner(lattice):
    scanner = cr.LaserScanner(-math.radians(90), math.radians(1.0), 181, 0.05, 8.0)
    T = np.eye(4)
    T[2, 3] = 0.5
    depth = np.full((1, 181), 1.2, dtype=np.float32)
    labels = np.full((1, 181), int(cr.RayLabel.obstacle), dtype=np.uint8)
    s = classify(lattice, scanner, T, depth, labels, free_space=cr.FreeSpace.paper)
    t = classify(lattice, scanner, T, depth, labels, free_space=cr.FreeSpace.paper, method=cr.Method.traversal)
    assert not (t.O & ~s.O).any() and not (s.F & ~t.F).any() and s.O.any()
    assert not classify(lattice, scanner, T, depth, labels).F.any()  # strict: a plane of rays frees nothing


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(range=np.zeros((48, 64), dtype=np.float64)), "range: dtype must be float32"),
        (dict(range=np.zeros((48, 63), dtype=np.float32)), "range: shape must be"),
        (dict(labels=np.zeros((48, 64), dtype=np.int32)), "labels: dtype must be uint8"),
        (dict(labels=np.full((48, 64), 9, dtype=np.uint8)), "labels: value 9"),
        (dict(restrict_to=np.zeros(5, dtype=bool)), "restrict_to"),
        (dict(T_base_sensor=np.full((4, 4), np.nan)), "T_base_sensor"),
    ],
)
def test_bad_arguments(lattice, change, message):
    cam, T, depth, labels = camera_frame()
    args = dict(lattice=lattice, model=cam, T_base_sensor=T, range=depth, labels=labels)
    args.update(change)
    with pytest.raises(ValueError, match=message):
        classify(**args)


def test_octomap_insert_point_cloud_baseline(lattice):
    """The benchmark's OctoMap baseline inserts the obstacle points in the box (robot and no-return rays dropped)
    and reports OctoMap's own tree; bad arrays are refused by name."""
    from closerange._core import octomap_insert_point_cloud

    cam, T, depth, labels = camera_frame()
    out = octomap_insert_point_cloud(lattice, cam, T, depth, labels)
    inserted = int(np.count_nonzero(labels == int(cr.RayLabel.obstacle)))
    assert out["points"] == inserted  # every obstacle point lies in the box here
    assert out["nodes"] > 0 and 0 < out["occupied_leaves"] <= out["nodes"]
    with pytest.raises(ValueError, match="range"):
        octomap_insert_point_cloud(lattice, cam, T, depth.astype(np.float64), labels)
    with pytest.raises(ValueError, match="labels"):
        octomap_insert_point_cloud(lattice, cam, T, depth, labels[:, :10].copy())


@pytest.mark.parametrize("change", [dict(invalid="unknown"), dict(free_space="strict"), dict(method="projection")])
def test_options_are_enums_not_strings(lattice, change):
    """invalid, free_space and method are the bound enums (InvalidPolicy, FreeSpace, Method): a string is refused."""
    cam, T, depth, labels = camera_frame()
    with pytest.raises(TypeError):
        classify(lattice, cam, T, depth, labels, **change)
    name, value = next(iter(change.items()))
    enum = {"invalid": cr.InvalidPolicy, "free_space": cr.FreeSpace, "method": cr.Method}[name]
    classify(lattice, cam, T, depth, labels, **{name: enum[value]})

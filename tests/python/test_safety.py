"""The safety properties of SPEC §4 on simulated scenes with exact ground truth
(tests/data/scenes/*.yaml, the default setup, 1 s each):

(i)   no voxel of C(t) that holds part of an obstacle is ever in F(t) (noise-free, strict);
(ii)  every voxel of C(t) holding an obstacle surface that some sensor sees, farther than the
      padding from the robot, is in O(t);
(iii) with `invalid: unknown`, no voxel holding the dark-clothed person is ever free;
(iv)  min_distance_bound never exceeds the true distance from the robot's collision meshes to
      the obstacle geometry that lies in C(t) (outside the padding);
and with noise on and the noise margin, (i) as a rate over all obstacle voxels of C(t).

Ground truth is compared only on frames where every sensor's newest capture saw the people
where they are at the frame's stamp (`exact`): the simulated people hold still or the sensors
captured together. Obstacle solids are tested eroded by EROSION: the simulator renders
tessellated shapes whose vertices lie on the exact surface, up to 1.4 mm inside it."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ground_truth as gt
from ground_truth import SCENES, T_base_sensor, replay, robot_geometry

#: Rendered meshes lie inside the exact solids by at most the chord error of their tessellation
#: (capsule r = 7.5 cm, 16 segments: 1.4 mm; sphere 11 cm, 12 rings: 3.7 mm): the solids are
#: tested shrunk by this much, so that the oracle holds only what the sensors can see.
EROSION = 0.004
#: Joint states at 100 Hz interpolated linearly at capture times: the robot's pose in the
#: Monitor differs from the simulator's exact one by well under this [m].
ROBOT_POSE_TOLERANCE = 0.002

#: Fuse a frame at every FUSE_EVERY-th sensor stamp (the others' data still arrive, newest wins):
#: the reachability stage dominates the replay time on this machine.
FUSE_EVERY = 5

SCENE_FILES = ["arm_occlusion.yaml", "static_occlusion.yaml", "dark_clothing.yaml", "default_slice.yaml"]


@pytest.fixture(scope="module")
def replays(tmp_path_factory):
    cache = {}

    def get(name: str, noise: bool = False):
        if (name, noise) not in cache:
            out = tmp_path_factory.mktemp("bags") / f"{name.split('.')[0]}_{'noisy' if noise else 'exact'}"
            cache[(name, noise)] = replay(
                SCENES / name, out, noise=noise, keep_sensor_points=not noise, every=FUSE_EVERY
            )
        return cache[(name, noise)]

    return get


def _exact_frames(run):
    frames = [f for f in run.frames if f.exact]
    assert len(frames) >= 3, f"only {len(frames)} frames with exact ground truth"
    return frames


@pytest.mark.parametrize("scene", SCENE_FILES)
def test_no_obstacle_voxel_is_free(replays, scene):
    """(i) C(t) ∩ obstacle ∩ F(t) = ∅ on every exact frame."""
    run = replays(scene)
    checked = 0
    for f in _exact_frames(run):
        obstacle = gt.obstacle_voxels(f.shapes, run.grid, EROSION) & f.reachable
        bad = obstacle & f.free
        assert not bad.any(), (
            f"{scene} t={f.stamp:.3f}: {int(bad.sum())} of {int(obstacle.sum())} obstacle voxels "
            f"free, e.g. centre {run.grid.centres(run.grid.indices(bad))[0].round(3).tolist()}"
        )
        checked += int(obstacle.sum())
        assert f.free.any(), "no free space at all: the check would be empty"
    print(f"(i) {scene}: {checked} obstacle voxels of C(t) over the exact frames, none free")
    assert checked > 0, f"{scene}: no obstacle in C(t) in any frame"


@pytest.mark.parametrize("scene", SCENE_FILES)
def test_seen_obstacle_surfaces_are_obstacles(replays, scene):
    """(ii) every voxel of C(t) holding a point a sensor sees on a person or static object,
    above the floor margin and farther than the padding from the robot, is in O(t)."""
    run = replays(scene)
    padding = run.setup.robot.padding
    floor = run.setup.floor
    seen_total = excused = 0
    for f in _exact_frames(run):
        for cap in f.captures:
            sensor = run.setup.sensors[cap.sensor]
            points, _ = gt.visible_obstacle_points(
                sensor, cap.values, cap.labels, T_base_sensor(run.simulator, cap.sensor, cap.stamp)
            )
            if floor is not None:
                points = points[points[:, 2] >= floor.z + floor.margin]
            idx, inside = run.grid.cells_of(points)
            points, idx = points[inside], idx[inside]
            in_c = f.reachable[idx[:, 2], idx[:, 1], idx[:, 0]]
            missing = in_c & ~f.obstacle[idx[:, 2], idx[:, 1], idx[:, 0]]
            seen_total += int(in_c.sum())
            if not missing.any():
                continue
            # the self filter may call points within the padding robot: measure them exactly
            limit = padding + ROBOT_POSE_TOLERANCE
            d = np.full(int(missing.sum()), np.inf)
            near = _near_robot(run.simulator, cap.stamp, points[missing], limit)
            if near.any():
                d[near] = robot_geometry(run.simulator, cap.stamp).point_distances(points[missing][near])
            far = d > limit
            excused += int((~far).sum())
            assert not far.any(), (
                f"{scene} t={f.stamp:.3f} {sensor.name}: {int(far.sum())} seen obstacle points "
                f"in C(t) but not in O(t), e.g. {points[missing][far][0].round(3).tolist()}, farther "
                f"than {limit:.3f} m from the robot"
            )
    print(f"(ii) {scene}: {seen_total} seen obstacle points in C(t), {excused} outside O(t) all within the padding")
    assert seen_total > 0, f"{scene}: no sensor saw an obstacle inside C(t)"


def test_dark_clothing_is_never_free(replays):
    """(iii) the dark-clothed person (no depth on the cameras, `invalid: unknown`)."""
    run = replays("dark_clothing.yaml")
    assert all(s.invalid == "unknown" for s in run.setup.sensors if s.kind == "depth_camera")
    dark_total = 0
    for f in _exact_frames(run):
        dark = gt.obstacle_voxels(f.shapes, run.grid, EROSION, dark_only=True) & f.reachable
        assert dark.any()
        bad = dark & f.free
        assert not bad.any(), f"t={f.stamp:.3f}: {int(bad.sum())} of {int(dark.sum())} dark-clothing voxels free"
        dark_total += int(dark.sum())
    # the cameras really return nothing from the clothing: no camera point within the torso
    f = run.frames[0]
    torso = next(s for s in f.shapes if s.dark and s.kind == "box")
    for cap in f.captures:
        sensor = run.setup.sensors[cap.sensor]
        if sensor.kind != "depth_camera":
            continue
        labels_person = cap.labels == gt.LABEL_PERSON
        T = T_base_sensor(run.simulator, cap.sensor, cap.stamp)
        points, _ = gt.visible_obstacle_points(sensor, cap.values, cap.labels, T)
        assert labels_person.any()
        assert not (gt.signed_distance(torso, points) < 0.01).any()
    assert dark_total > 0


@pytest.mark.parametrize("scene", SCENE_FILES)
def test_distance_bound_never_exceeds_the_true_distance(replays, scene):
    """(iv) min_distance_bound ≤ the true distance from the robot meshes to the obstacle geometry
    in C(t) (geometry within the padding of the robot left out: the self filter counts it as
    robot), and ≤ that to the geometry inside O(t); for the dark-clothed person, whose clothing
    the cameras cannot see, only the latter."""
    run = replays(scene)
    padding = run.setup.robot.padding
    compared, slack = 0, math.inf
    for f in _exact_frames(run):
        bound = f.record["min_distance_bound"]
        bound = math.inf if bound is None else bound
        robot = robot_geometry(run.simulator, f.stamp)
        obstacle = gt.obstacle_voxels(f.shapes, run.grid, EROSION)
        regions = [("O(t)", f.obstacle & obstacle)]
        if scene != "dark_clothing.yaml":
            regions.append(("C(t)", f.reachable & obstacle))
        for name, region in regions:
            true_lb, where = gt.lower_bound_distance_in(
                f.shapes, run.grid, region, robot, EROSION, exclude_within=padding
            )
            assert bound <= true_lb + 1e-6, (
                f"{scene} t={f.stamp:.3f}: bound {bound:.4f} m > true distance "
                f"≥ {true_lb:.4f} m to obstacles in {name} (voxel {where})"
            )
            compared += math.isfinite(true_lb)
            if math.isfinite(true_lb):
                slack = min(slack, true_lb - bound)
        if f.record["min_distance"] is not None:
            assert f.record["min_distance_bound"] <= f.record["min_distance"] + 1e-9
    print(f"(iv) {scene}: {compared} comparisons, smallest margin true − bound {slack:.4f} m")
    assert compared > 0, f"{scene}: no obstacle within reach to compare with"


def test_noisy_obstacle_voxels_are_not_free(replays, record_property):
    """With the Kinect-class noise on and the k·σ margin, (i) over all obstacle voxels of C(t)
    in the default slice's exact frames: the measured rate must be ≥ 99.9 %."""
    run = replays("default_slice.yaml", noise=True)
    total = bad = 0
    for f in _exact_frames(run):
        obstacle = gt.obstacle_voxels(f.shapes, run.grid, EROSION) & f.reachable
        total += int(obstacle.sum())
        bad += int((obstacle & f.free).sum())
    assert total > 0
    rate = 1.0 - bad / total
    record_property("obstacle_not_free_rate", rate)
    print(f"noisy default slice: {total - bad} of {total} obstacle voxels of C(t) not free ({100 * rate:.3f} %)")
    assert rate >= 0.999


@pytest.mark.parametrize("scene", ["arm_occlusion.yaml", "default_slice.yaml"])
def test_self_filter_labels_match_the_simulator(replays, scene, record_property):
    """≥ 99.5 % of the rays that return from the robot are labelled robot by the Monitor's self
    filter, and ≥ 99.5 % of those returning from people and static objects farther than
    padding + 2 cm from the robot are labelled obstacle (noise-free data)."""
    run = replays(scene)
    padding = run.setup.robot.padding
    robot_hits = robot_ok = other_hits = other_ok = 0
    for f in run.frames:
        for cap, (points, labels, T_monitor) in zip(f.captures, f.sensor_points):
            sensor = run.setup.sensors[cap.sensor]
            rays = gt.sensor_rays(sensor)
            valid = np.isfinite(cap.values).reshape(-1)
            ours = cap.values.reshape(-1)[valid][:, None] * rays.reshape(-1, 3)[valid]
            T = T_base_sensor(run.simulator, cap.sensor, cap.stamp)
            ours = ours @ T[:3, :3].T + T[:3, 3]
            assert len(points) == len(ours), f"{sensor.name}: {len(points)} Monitor points, {len(ours)} returns"
            np.testing.assert_allclose(np.asarray(points), ours, atol=ROBOT_POSE_TOLERANCE + 1e-4)
            sim_labels = cap.labels.reshape(-1)[valid]
            labels = np.asarray(labels)
            robot_rays = sim_labels == gt.LABEL_ROBOT
            robot_hits += int(robot_rays.sum())
            robot_ok += int((labels[robot_rays] == 2).sum())
            other = np.isin(sim_labels, gt.OBSTACLE_LABELS)
            if run.setup.floor is not None:
                other &= ours[:, 2] >= run.setup.floor.z + run.setup.floor.margin
            if not other.any():
                continue
            # distance to the robot: exactly (coal) for the points near a link's bounds, the rest are farther
            near = _near_robot(run.simulator, cap.stamp, ours[other], padding + 0.02)
            candidates = np.nonzero(other)[0]
            d = np.full(len(candidates), np.inf)
            if near.any():
                d[near] = robot_geometry(run.simulator, cap.stamp).point_distances(ours[candidates[near]])
            far = candidates[d > padding + 0.02]
            other_hits += len(far)
            other_ok += int((labels[far] == 1).sum())
    assert robot_hits > 1000 and other_hits > 1000
    robot_rate, other_rate = robot_ok / robot_hits, other_ok / other_hits
    record_property("robot_rate", robot_rate)
    record_property("obstacle_rate", other_rate)
    print(
        f"{scene}: robot rays labelled robot {robot_ok}/{robot_hits} ({100 * robot_rate:.3f} %), "
        f"obstacle rays labelled obstacle {other_ok}/{other_hits} ({100 * other_rate:.3f} %)"
    )
    assert robot_rate >= 0.995 and other_rate >= 0.995


def _near_robot(sim, stamp: float, points: np.ndarray, within: float) -> np.ndarray:
    """Points (N, 3) that may lie within `within` [m] of the robot: those inside some link mesh's
    axis-aligned bounds grown by `within` (a superset; the rest are surely farther)."""
    out = np.zeros(len(points), bool)
    for v, _ in sim.robot.collision_meshes_base(sim.robot_state(stamp)):
        v = np.asarray(v)
        lo, hi = v.min(axis=0) - within, v.max(axis=0) + within
        out |= np.all((points >= lo) & (points <= hi), axis=1)
    return out

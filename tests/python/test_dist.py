import pathlib
import sysconfig

import numpy as np
import pytest

import closerange as cr

PANDA = (
    pathlib.Path(sysconfig.get_paths()["purelib"])
    / "cmeel.prefix"
    / "share"
    / "example-robot-data"
    / "robots"
    / "panda_description"
    / "meshes"
    / "collision"
)


def read_binary_stl(path):
    data = path.read_bytes()
    n = int(np.frombuffer(data, np.uint32, 1, 80)[0])
    records = np.frombuffer(data, np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), n, 84)
    vertices = records["v"].reshape(-1, 3).astype(np.float64)
    faces = np.arange(3 * n, dtype=np.int32).reshape(-1, 3)
    return vertices, faces


def random_rotation(rng):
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


def panda_frame(seed):
    """Panda collision meshes at random poses in B, random obstacle blobs, samples = every 3rd vertex."""
    rng = np.random.default_rng(seed)
    lat = cr.Lattice(0.1, [-1.0, -1.0, 0.0], [1.0, 1.0, 1.5])
    shape = tuple(int(d) for d in lat.dims[::-1])
    z, y, x = np.indices(shape)
    centres = (np.stack([x, y, z], -1) + np.array(lat.min_cell) + 0.5) * 0.1
    obstacle = np.zeros(shape, bool)
    for _ in range(2):
        c = rng.uniform([-1, -1, 0], [1, 1, 1.5])
        obstacle |= np.linalg.norm(centres - c, axis=-1) < rng.uniform(0.1, 0.25)
    obstacle |= rng.random(shape) < 0.003
    meshes, samples, links = [], [], []
    for link, name in enumerate(["link1", "link3", "link5", "hand"]):
        v, f = read_binary_stl(PANDA / f"{name}.stl")
        v = v @ random_rotation(rng).T + rng.uniform([-0.9, -0.9, 0.1], [0.9, 0.9, 1.4])
        meshes.append((v, f))
        samples.append(v[::3])
        links += [link] * len(v[::3])
    return lat, obstacle, centres, meshes, np.concatenate(samples), links


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_centre_distance_equals_brute_force(seed):
    lat, obstacle, centres, meshes, samples, links = panda_frame(seed)
    res = cr.min_distance(cr.ObstacleIndex(lat, obstacle), samples, links, meshes, ["a", "b", "c", "d"])
    occ = centres[obstacle]
    d = np.linalg.norm(samples[:, None, :] - occ[None, :, :], axis=-1)
    assert res.min_distance == pytest.approx(d.min(), abs=1e-12)
    links = np.array(links)
    for link in range(4):
        assert res.links[link].min_distance == pytest.approx(d[links == link].min(), abs=1e-12)
    assert res.link_name == "abcd"[res.link]
    assert np.linalg.norm(res.robot_point - res.obstacle_point) == pytest.approx(res.min_distance)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_bound_matches_coal_mesh_to_boxes(seed):
    coal = pytest.importorskip("coal")
    lat, obstacle, centres, meshes, samples, links = panda_frame(seed)
    res = cr.min_distance(cr.ObstacleIndex(lat, obstacle), samples, links, meshes)
    box = coal.Box(0.1, 0.1, 0.1)
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    for link, (v, f) in enumerate(meshes):
        model = coal.BVHModelOBBRSS()
        model.beginModel(len(f), len(v))
        model.addVertices(v)
        model.addTriangles(f.astype(np.int64))
        model.endModel()
        # Only boxes that can matter: within the centre distance of this link (+ a cell diagonal).
        near = centres[obstacle]
        lo, hi = v.min(0), v.max(0)
        gap = np.linalg.norm(np.maximum(0, np.maximum(lo - near, near - hi)), axis=1)
        candidates = near[gap <= res.links[link].min_distance + 0.2]
        best = np.inf
        for c in candidates:
            result.clear()
            d = coal.distance(
                coal.CollisionObject(model, coal.Transform3s()),
                coal.CollisionObject(box, coal.Transform3s(np.eye(3), c)),
                request,
                result,
            )
            best = min(best, max(d, 0.0))
        bound = res.links[link].min_distance_bound
        assert bound <= best + 1e-9, (link, bound, best)
        assert bound >= best - 1e-6, (link, bound, best)  # both exact: equal up to coal's tolerance
    assert res.min_distance_bound <= res.min_distance


def test_empty_obstacles_give_none_and_bad_input_raises():
    lat = cr.Lattice(0.1, [0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    index = cr.ObstacleIndex(lat, np.zeros(lat.size, bool))
    res = cr.min_distance(index, np.zeros((2, 3)), [0, 0])
    assert res.min_distance is None and res.min_distance_bound is None and res.robot_point is None
    assert res.link is None and res.links[0].min_distance is None
    with pytest.raises(ValueError, match="link_of_point"):
        cr.min_distance(index, np.zeros((2, 3)), [0])
    with pytest.raises(ValueError, match="obstacle: dtype"):
        cr.ObstacleIndex(lat, np.zeros(lat.size, np.int64))


def test_separation_hand_computed_and_monotone():
    cfg = cr.SeparationConfig()
    cfg.reaction_time, cfg.stopping_time, cfg.intrusion_distance = 0.1, 0.3, 0.2
    cfg.sensor_uncertainty, cfg.robot_uncertainty = 0.05, 0.01
    r = cr.separation(cfg, 1.1, robot_speed=1.0)
    assert r.protective_distance == pytest.approx(0.64 + 0.1 + 0.3 + 0.2 + 0.05 + 0.01)
    assert r.speed_factor == pytest.approx(0.5)
    assert cr.separation(cfg, None, robot_speed=1.0).speed_factor == 1.0
    centres = cr.separation(cfg, 1.1, robot_speed=1.0, resolution=0.1, kind=cr.DistanceKind.centres)
    assert centres.human_uncertainty == pytest.approx(0.05 + np.sqrt(3) / 2 * 0.1)
    factors = [cr.separation(cfg, d, robot_speed=1.0).speed_factor for d in np.linspace(0, 2, 81)]
    assert factors[0] == 0.0 and factors[-1] == 1.0 and all(np.diff(factors) >= 0)
    with pytest.raises(TypeError):  # kind is a DistanceKind, not a string
        cr.separation(cfg, 1.0, robot_speed=1.0, kind="nearest")

"""Scene files, trajectories, people and noise of the simulator (no rendering)."""

import math
import textwrap

import numpy as np
import pytest

from closerange.errors import CloserangeError
from closerange.sim import geometry as geo
from closerange.sim.motion import Keyframes, Person, Reach, Sinusoid
from closerange.sim.noise import depth_camera_noise, incidence_cosine
from closerange.sim.scene import DepthNoise, default_scene_path, load_scene


def write(tmp_path, text, name="scene.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_default_scene_parses():
    scene = load_scene(default_scene_path())
    assert scene.duration == 10.0
    assert len(scene.people) == 2 and scene.people[0].reaches  # the coworker reaches; a passer-by crosses
    assert {o.shape for o in scene.static} >= {"box", "cylinder"}
    assert all(o.T_world_object[0, 3] < 0 for o in scene.static)  # behind the robot
    # the driving phase: 1 m toward the coworker in the first 2.5 s, then standing
    assert scene.platform.T_world_base(0.0)[0, 3] == 0.0
    assert scene.platform.T_world_base(2.5)[0, 3] == pytest.approx(1.0)
    assert scene.platform.T_world_base(10.0)[0, 3] == pytest.approx(1.0)
    assert set(scene.joints.motions) == {f"lwr_joint_{i}" for i in range(1, 8)}


@pytest.mark.parametrize(
    "body, message",
    [
        ("duration: 1\nbogus: 3\n", "scene.yaml: bogus: unknown key"),
        ("static: []\n", "scene.yaml: duration: missing required key"),
        ("duration: -1\n", "scene.yaml: duration: must be > 0"),
        (
            "duration: 1\npeople:\n  - waypoints: [[0, 0, 0, 0], [1, 1, 1, 0], [2, 1, 1]]\n",
            "scene.yaml: people[0].waypoints[2]: expected [t, x, y, yaw]",
        ),
        (
            "duration: 1\npeople:\n  - waypoints: [[0, 0, 0, 0], [0, 1, 1, 0]]\n",
            "scene.yaml: people[0].waypoints[1]: time 0 not after",
        ),
        (
            "duration: 1\nstatic:\n  - {type: box, size: [1, 1]}\n",
            "scene.yaml: static[0].size: expected [sx, sy, sz] > 0",
        ),
        ("duration: 1\nstatic:\n  - {type: cone, radius: 1}\n", "scene.yaml: static[0].type: expected one of box"),
        (
            "duration: 1\nstatic:\n  - {type: sphere, radius: 1, size: [1, 1, 1]}\n",
            "scene.yaml: static[0].size: unknown key",
        ),
        (
            "duration: 1\nstatic:\n  - {type: box, size: [1, 1, 1], pose: {xyz: [0, 0, 0], rpy: [0, 0]}}\n",
            "scene.yaml: static[0].pose.rpy: expected [roll, pitch, yaw]",
        ),
        ("duration: 1\nstatic:\n  - {type: mesh, file: missing.stl}\n", "scene.yaml: static[0].file: cannot read mesh"),
        (
            "duration: 1\nrobot:\n  joints:\n    keyframes: [[0, {a: 1}], [1, 2]]\n",
            "scene.yaml: robot.joints.keyframes[1][1]: expected a mapping {joint: value}",
        ),
        (
            "duration: 1\nrobot:\n  joints:\n    sinusoids: {a: {amplitude: 1}}\n",
            "scene.yaml: robot.joints.sinusoids.a.period: missing required key",
        ),
        (
            "duration: 1\nrobot:\n  platform: [[0, 0, 0, 'x']]\n",
            "scene.yaml: robot.platform[0]: expected [t, x, y, yaw]",
        ),
        ("duration: 1\nnoise: {enabled: 1}\n", "scene.yaml: noise.enabled: expected true or false"),
        (
            "duration: 1\npeople:\n  - waypoints: [[0, 0, 0, 0]]\n    reach: {t_start: 2, t_end: 1, target: [0, 0, 1]}\n",
            "scene.yaml: people[0].reach.t_end: must be after t_start",
        ),
        ("duration: 1\nsetup: nowhere.yaml\n", "scene.yaml: setup: setup file not found"),
        ("duration: 1\ndepth_encoding: 8UC1\n", "scene.yaml: depth_encoding: expected one of 32FC1, 16UC1"),
        ("duration: [1\n", "scene.yaml: not valid YAML at line"),
    ],
)
def test_bad_scene_gives_one_line_error_naming_the_key(tmp_path, monkeypatch, body, message):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, body)
    with pytest.raises(CloserangeError) as err:
        load_scene("scene.yaml")
    text = str(err.value)
    assert "\n" not in text
    assert text.startswith(message), text


def test_mesh_object_loads_obj_with_scale(tmp_path):
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    write(tmp_path, "duration: 1\nstatic:\n  - {type: mesh, file: tri.obj, scale: 2.0, pose: {xyz: [1, 0, 0]}}\n")
    scene = load_scene(tmp_path / "scene.yaml")
    v, f = scene.static[0].mesh_world()
    assert f.shape == (4, 3)
    assert np.allclose(v.max(axis=0), [3, 2, 2]) and np.allclose(v.min(axis=0), [1, 0, 0])


def test_keyframes_are_smooth_and_bounded():
    kf = Keyframes([0.0, 2.0, 3.0], [[0.0], [1.0], [-1.0]])
    assert kf.value(-1)[0] == 0.0 and kf.value(5)[0] == -1.0
    assert kf.value(1.0)[0] == pytest.approx(0.5)
    assert kf.velocity(0.0)[0] == pytest.approx(0.0) and kf.velocity(2.0)[0] == pytest.approx(0.0, abs=1e-12)
    ts = np.linspace(0, 3, 3001)
    v_num = np.gradient([kf.value(t)[0] for t in ts], ts)
    v = np.array([kf.velocity(t)[0] for t in ts])
    assert np.allclose(v, v_num, atol=2e-2)
    assert np.abs(v).max() <= kf.peak_speeds().max() + 1e-12
    assert kf.peak_speeds().max() == pytest.approx(math.pi / 2 * 2.0)


def test_sinusoid_velocity():
    s = Sinusoid(amplitude=0.5, period=2.0, phase=0.3, offset=0.1)
    h = 1e-6
    assert s.velocity(0.7) == pytest.approx((s.value(0.7 + h) - s.value(0.7 - h)) / (2 * h), rel=1e-5)
    assert s.peak_speed == pytest.approx(0.5 * math.pi)


def _person_surface_distance(parts, points):
    d = np.full(len(points), np.inf)
    for p in parts:
        if p.shape == "box":
            d = np.minimum(d, geo.distance_to_box(points, p.T_world_part, p.size))
        elif p.shape == "sphere":
            d = np.minimum(d, np.abs(np.linalg.norm(points - p.center, axis=1) - p.radius))
        else:
            d = np.minimum(d, geo.distance_to_capsule(points, p.a, p.b, p.radius))
    return d


def test_person_stands_on_floor_walks_and_reaches():
    target = np.array([2.4, -0.3, 1.3])
    person = Person("p", np.array([[0, 0, 0, 0], [2, 2, 0, 0]]), [Reach(3.0, 5.0, target)], dark_clothing=True)
    for t in (0.0, 0.7, 1.3, 4.0):
        verts = np.concatenate([part.mesh(person.templates)[0] for part in person.parts(t)])
        assert verts[:, 2].min() == pytest.approx(0.0, abs=0.02)  # feet on the floor (swing lifts a little)
        assert verts[:, 2].max() == pytest.approx(1.75, abs=0.02)
    # walking: at 1 m/s the legs swing, standing still they do not
    legs = [p for p in person.parts(0.35) if p.name.endswith("leg")]
    assert abs(legs[0].b[0] - legs[1].b[0]) > 0.1
    legs = [p for p in person.parts(2.5) if p.name.endswith("leg")]
    assert abs(legs[0].b[0] - legs[1].b[0]) < 1e-9
    assert person.planar(1.0)[:2] == pytest.approx((1.0, 0.0))
    # mid-reach the right hand (target at y < 0 in the person frame) is on the target
    parts = {p.name: p for p in person.parts(4.0)}
    assert np.linalg.norm(parts["right_lower_arm"].b - target) < 1e-6
    assert np.linalg.norm(parts["left_lower_arm"].b - target) > 0.3
    assert np.linalg.norm(parts["right_upper_arm"].b - parts["right_upper_arm"].a) == pytest.approx(0.28)
    # dark clothing: everything but the head is dark
    assert {p.name for p in person.parts(0) if not p.dark} == {"head"}
    # meshes lie on (within the chord error of) the exact part surfaces
    all_parts = person.parts(4.0)
    verts = np.concatenate([part.mesh(person.templates)[0] for part in all_parts])
    assert _person_surface_distance(all_parts, verts).max() < 1e-9


def test_depth_noise_matches_kinect_sigma():
    model = DepthNoise()
    rng = np.random.default_rng(1)
    h, w = 120, 160
    # fronto-parallel wall, z = 2 m: rays with z component 1
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    rays = np.stack([(u - w / 2) / 580.0, (v - h / 2) / 580.0, np.ones_like(u, float)], axis=-1)
    # a slightly tilted wall so that true disparities spread over the quantisation step
    z = 2.0 + 0.05 * (u / w)
    noisy = depth_camera_noise(z, rays, model, rng)
    err = (noisy - z)[np.isfinite(noisy)]
    assert np.isfinite(noisy).mean() > 0.99
    assert err.std() == pytest.approx(float(model.sigma(2.0)), rel=0.3)
    assert abs(err.mean()) < 0.3 * float(model.sigma(2.0))


def test_grazing_surfaces_drop_out():
    h, w = 60, 80
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    rays = np.stack([(u - w / 2) / 100.0, (v - h / 2) / 100.0, np.ones_like(u, float)], axis=-1)
    # plane z = 2 + x·tan(80°) seen from the origin: incidence ≥ 80°
    slope = math.tan(math.radians(80))
    z = 2.0 / (1.0 - slope * rays[..., 0])
    z[z <= 0] = np.nan
    cos = incidence_cosine(z, rays)
    normal = np.array([-slope, 0.0, 1.0]) / math.hypot(slope, 1.0)
    exact = np.abs(rays @ normal) / np.linalg.norm(rays, axis=-1)
    inner = (slice(5, -5), slice(5, 40))  # left half: x < 0, where the plane is in front
    assert np.allclose(cos[inner], exact[inner], atol=1e-6)
    steep = exact < math.cos(math.radians(75))
    out = depth_camera_noise(z, rays, DepthNoise(), np.random.default_rng(0))
    assert np.isnan(out[inner][steep[inner]]).all()
    assert np.isfinite(out[inner][~steep[inner]]).all()
    flat = depth_camera_noise(np.full((h, w), 2.0), rays, DepthNoise(), np.random.default_rng(0))
    assert np.isfinite(flat).all()

"""ReachabilityGrid through Python: the binding contract (shapes, dtypes, a revolute arc, bad input)
and the safety of C(t) for a public URDF (example-robot-data's UR5): sampled admissible motions,
applied with RobotModel.state(q + δ), keep every cell touched by dense surface samples in C(t)
at no greater time."""

import math
import sysconfig
from pathlib import Path

import numpy as np
import pytest

import closerange

ERD = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data"
UR5 = ERD / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf"

ONE_JOINT_URDF = """<robot name="one">
  <link name="base_link"/>
  <link name="arm"><collision><origin xyz="1 0 0.55"/><geometry><box size="0.01 0.01 0.01"/></geometry></collision></link>
  <joint name="j" type="continuous"><parent link="base_link"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit effort="1" velocity="1"/></joint>
</robot>"""


@pytest.fixture(scope="module")
def one_joint(tmp_path_factory):
    path = tmp_path_factory.mktemp("reach") / "one.urdf"
    path.write_text(ONE_JOINT_URDF)
    model = closerange.RobotModel(str(path))
    return model, model.state(np.zeros(1))


def test_arc_is_reachable_with_times_in_lattice_shape(one_joint):
    model, state = one_joint
    lattice = closerange.Lattice(0.1, [-2.0, -2.0, 0.0], [2.0, 2.0, 1.0])
    grid = closerange.ReachabilityGrid(horizon=0.5, point_radius=0.0)
    points = np.array([[1.0, 0.0, 0.55]])
    result = grid.compute(lattice, state, points, np.array([model.link_index("arm")]))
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


def test_bad_input_raises(one_joint):
    model, state = one_joint
    lattice = closerange.Lattice(0.1, [-1.0, -1.0, 0.0], [1.0, 1.0, 1.0])
    grid = closerange.ReachabilityGrid()
    with pytest.raises(ValueError, match="link_of_point"):
        grid.compute(lattice, state, np.zeros((2, 3)), np.array([1]))
    with pytest.raises(ValueError, match="link_of_point"):
        grid.compute(lattice, state, np.zeros((1, 3)), np.array([7]))
    with pytest.raises(ValueError, match="horizon"):
        closerange.ReachabilityGrid(horizon=0.0)


def dense_surface(vertices, faces, spacing, rng):
    """Area-weighted random surface samples, about one per spacing², and the vertices: (N, 3)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    n = rng.poisson(area / spacing**2)
    tri = np.repeat(np.arange(len(faces)), n)
    u, v = rng.random(len(tri)), rng.random(len(tri))
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    samples = a[tri] + u[:, None] * (b - a)[tri] + v[:, None] * (c - a)[tri]
    return np.vstack([vertices, samples])


@pytest.mark.skipif(not UR5.exists(), reason="example-robot-data is not installed")
def test_ur5_sampled_motions_stay_in_the_reachable_set():
    model = closerange.RobotModel(str(UR5), package_paths={"example-robot-data": str(ERD)}, base_frame="base_link")
    horizon, resolution, spacing = 0.5, 0.05, 0.025
    lattice = closerange.Lattice(resolution, [-1.5, -1.5, -1.0], [1.5, 1.5, 1.5])
    joints = {j.name: j for j in model.joints}
    names = model.joint_names
    lower = np.array([joints[n].lower for n in names])
    upper = np.array([joints[n].upper for n in names])
    velocity = np.array([joints[n].max_velocity for n in names])
    q0 = np.array([0.3, -1.2, 1.5, -0.8, 1.2, 0.4])[: len(names)]
    state = model.state(q0)
    points, links = model.sample_points_base(state, spacing)
    grid = closerange.ReachabilityGrid(horizon=horizon, point_radius=1.25 * spacing, sweep_cell=resolution)
    result = grid.compute(lattice, state, points, links)
    rng = np.random.default_rng(3)
    link_names = model.link_names
    dense = []
    for name in link_names:
        vertices, faces = model.collision_mesh(name)
        dense.append(dense_surface(np.asarray(vertices), np.asarray(faces), 0.03, rng) if len(faces) else None)
    lo = np.minimum(0.0, np.maximum(lower - q0, -velocity * horizon))
    hi = np.maximum(0.0, np.minimum(upper - q0, velocity * horizon))
    min_cell = np.array(lattice.min_cell)
    nx, ny, nz = lattice.dims
    touched = np.zeros((nz, ny, nx), dtype=bool)
    for k in range(10000):
        u = rng.random(len(names))
        if k % 3 == 0:  # a corner: every joint at an end of its interval (its velocity or position limit)
            u = np.where(u < 0.5, 0.0, 0.07)
        delta = np.where(u < 0.05, lo, np.where(u < 0.1, hi, lo + rng.random(len(names)) * (hi - lo)))
        time = float(np.max(np.abs(delta) / velocity))
        poses = model.state(q0 + delta).T_base_link
        moved = np.vstack([d @ T[:3, :3].T + T[:3, 3] for d, T in zip(dense, poses) if d is not None])
        cells = np.floor(moved / resolution).astype(np.int64) - min_cell
        inside = np.all((cells >= 0) & (cells < [nx, ny, nz]), axis=1)
        x, y, z = cells[inside].T
        assert result.reachable[z, y, x].all(), f"motion {k}: a surface point left C(t)"
        assert (result.min_time[z, y, x] <= time).all(), f"motion {k}: min_time above the motion's {time} s"
        touched[z, y, x] = True
    ratio = result.count / touched.sum()
    print(f"[reach] UR5 r={resolution}: |C| = {result.count}, sampled-motion set = {touched.sum()}, ratio {ratio:.2f}")
    assert ratio < 10.0


def test_monitor_reuses_the_sweep_within_the_slack_and_not_beyond():
    """C(t) is swept anew only when the arm has moved farther than `reach_slack` of motion. Both
    sets over-approximate the true one (tests/cpp/pipeline checks the reused one against sampled
    motions); they differ by the sweep's discretisation, a few per cent of the cells either way."""
    from closerange.errors import CloserangeError
    from closerange.monitor import Monitor
    from closerange.setup import load_default_setup

    setup = load_default_setup()
    reused, fresh = Monitor(setup), Monitor(setup, reach_slack=0.0)
    q0 = np.array([0.0, 0.4, 0.0, -1.2, 0.0, 0.8, 0.0])
    q1 = q0 + 0.003  # far below 0.05 s at the LWR's joint speeds
    q2 = q0 + 0.5  # far beyond
    swept = []
    for stamp, q in ((0.0, q0), (0.01, q1), (0.02, q2)):
        for monitor in (reused, fresh):
            monitor.add_joint_state(stamp, monitor.joint_names, q)
        r, f = reused.update(stamp), fresh.update(stamp)
        swept.append(r.raw.reach_swept)
        assert f.raw.reach_swept
        ours, theirs = r.reachable_mask(), f.reachable_mask()
        assert ours.shape == theirs.shape == r.min_time().shape
        assert np.array_equal(np.isfinite(r.min_time()), ours)
        assert 0.9 < np.count_nonzero(ours) / np.count_nonzero(theirs) < 1.2
    assert swept == [True, False, True]
    with pytest.raises(CloserangeError, match="reach_slack"):
        Monitor(setup, reach_slack=-1.0)


TIAGO = ERD / "robots" / "tiago_description" / "robots" / "tiago.urdf"


@pytest.mark.skipif(not TIAGO.exists(), reason="example-robot-data is not installed")
@pytest.mark.parametrize("leaf_collapse", [0.3, 0.0])
def test_tiago_with_hand_and_platform_sampled_motions_stay_in_the_reachable_set(leaf_collapse):
    """TIAGo (arm, torso, head, a hand of 25 finger joints) on an omnidirectional platform: every cell
    that dense surface samples touch under sampled admissible motions, a third of them corners with
    every joint and the platform at an end of its interval (its velocity or position limit), is in
    C(t) at no greater time; with the hand collapsed into grown balls (the default) and swept joint
    by joint."""
    platform = {"x": 1.0, "y": 1.0, "yaw": 1.5}
    model = closerange.RobotModel(
        str(TIAGO), package_paths={"example-robot-data": str(ERD)}, base_frame="base_link", platform=platform
    )
    # A box wider than all the robot can reach (≈ 2.3 m about B), so C(t) is not clipped by it.
    horizon, resolution, spacing = 0.5, 0.05, 0.025
    lattice = closerange.Lattice(resolution, [-3.5, -3.5, -0.2], [3.5, 3.5, 2.4])
    joints = {j.name: j for j in model.joints}
    names = model.joint_names
    lower = np.array([joints[n].lower for n in names])
    upper = np.array([joints[n].upper for n in names])
    velocity = np.array([joints[n].max_velocity for n in names])
    q0 = np.zeros(len(names))
    for name, value in {
        "torso_lift_joint": 0.15,
        "arm_1_joint": 0.2,
        "arm_2_joint": -0.3,
        "arm_4_joint": 1.5,
        "arm_6_joint": 0.3,
        "hand_index_flex_1_joint": 0.4,
        "head_1_joint": 0.5,
    }.items():
        q0[names.index(name)] = value
    state = model.state(q0)
    points, links = model.sample_points_base(state, spacing)
    grid = closerange.ReachabilityGrid(
        horizon=horizon, point_radius=1.25 * spacing, time_step=horizon / 5, leaf_collapse=leaf_collapse
    )
    result = grid.compute(lattice, state, points, links)
    rng = np.random.default_rng(9)
    dense = []
    for name in model.link_names:
        vertices, faces = model.collision_mesh(name)
        dense.append(dense_surface(np.asarray(vertices), np.asarray(faces), 0.03, rng) if len(faces) else None)
    lo = np.minimum(0.0, np.maximum(lower - q0, -velocity * horizon))
    hi = np.maximum(0.0, np.minimum(upper - q0, velocity * horizon))
    v_platform = np.array([platform["x"], platform["y"], platform["yaw"]])
    min_cell = np.array(lattice.min_cell)
    nx, ny, nz = lattice.dims
    touched = np.zeros((nz, ny, nx), dtype=bool)
    for k in range(1500):
        u = rng.random(len(names) + 3)
        if k % 3 == 0:  # a corner: every joint and the platform at an end of its interval
            u = np.where(u < 0.5, 0.0, 0.07)
        ends_lo = np.concatenate([lo, -v_platform * horizon])
        ends_hi = np.concatenate([hi, v_platform * horizon])
        delta = np.where(
            u < 0.05, ends_lo, np.where(u < 0.1, ends_hi, ends_lo + rng.random(len(u)) * (ends_hi - ends_lo))
        )
        time = float(np.max(np.abs(delta) / np.concatenate([velocity, v_platform])))
        dx, dy, psi = delta[-3:]
        rz = np.array([[math.cos(psi), -math.sin(psi), 0.0], [math.sin(psi), math.cos(psi), 0.0], [0.0, 0.0, 1.0]])
        poses = model.state(q0 + delta[:-3]).T_base_link
        moved = np.vstack([d @ T[:3, :3].T + T[:3, 3] for d, T in zip(dense, poses) if d is not None])
        moved = moved @ rz.T + [dx, dy, 0.0]
        cells = np.floor(moved / resolution).astype(np.int64) - min_cell
        inside = np.all((cells >= 0) & (cells < [nx, ny, nz]), axis=1)
        x, y, z = cells[inside].T
        assert result.reachable[z, y, x].all(), f"motion {k}: a surface point left C(t)"
        assert (result.min_time[z, y, x] <= time + 1e-6).all(), f"motion {k}: min_time above the motion's {time} s"
        touched[z, y, x] = True
    ratio = result.count / touched.sum()
    print(
        f"[reach] TIAGo r={resolution} leaf_collapse={leaf_collapse}: |C| = {result.count}, "
        f"sampled-motion set = {touched.sum()}, ratio {ratio:.2f}"
    )
    # Measured 5.3 collapsed, 10.1 joint by joint (the hand's chains grow a cell per joint): a guard.
    assert ratio < (8.0 if leaf_collapse > 0 else 12.0)

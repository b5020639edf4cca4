import os
import pathlib
import subprocess
import sysconfig

import numpy as np
import pytest

import closerange as cr

TOOLS = pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"


def parse_bt(data: bytes):
    """An independent reader of OctoMap's .bt format: header lines, then per inner node two
    bytes of 2-bit child codes, bit 2i and 2i+1 of child i (bit 2i alone: free leaf, bit 2i+1
    alone: occupied leaf, both: inner node, none: absent), inner children depth first.
    Returns the resolution and lists of (key_lo (3,), span) for occupied and free leaves."""
    header, _, body = data.partition(b"data\n")
    lines = header.decode().splitlines()
    assert lines[0].startswith("# Octomap OcTree binary file")
    fields = dict(line.split(" ", 1) for line in lines if not line.startswith("#") and " " in line)
    assert fields["id"] == "OcTree"
    res, size = float(fields["res"]), int(fields["size"])
    occupied, free = [], []
    if size == 0:
        return res, occupied, free
    pos = 0
    nodes = 1

    def read(key_lo, depth):
        nonlocal pos, nodes
        bits = body[pos] | (body[pos + 1] << 8)
        pos += 2
        span = 1 << (16 - depth - 1)
        inner = []
        for i in range(8):
            code = (bits >> (2 * i)) & 3
            child = key_lo + span * np.array([i & 1, (i >> 1) & 1, (i >> 2) & 1])
            if code:
                nodes += 1
            if code == 2:
                occupied.append((child, span))
            elif code == 1:
                free.append((child, span))
            elif code == 3:
                inner.append(child)
        for child in inner:
            read(child, depth + 1)

    read(np.zeros(3, int), 0)
    assert pos == len(body)
    assert nodes == size
    return res, occupied, free


def leaves_to_mask(leaves, lat):
    shape = tuple(int(d) for d in lat.dims[::-1])
    mask = np.zeros(shape, bool)
    lo = np.array(lat.min_cell)
    for key_lo, span in leaves:
        a = key_lo - 32768 - lo
        b = a + span
        a = np.maximum(a, 0)
        mask[a[2] : b[2], a[1] : b[1], a[0] : b[0]] = True
    return mask


@pytest.fixture
def sets():
    rng = np.random.default_rng(2)
    lat = cr.Lattice(0.1, [-0.75, -0.4, 0.0], [0.8, 0.9, 1.1])
    shape = tuple(int(d) for d in lat.dims[::-1])
    occ = rng.random(shape) < 0.05
    occ[2:6, 4:8, 0:4] = True  # a solid block: pruned
    free = (rng.random(shape) < 0.3) & ~occ
    free[6:10, 0:8, 8:14] = True
    free &= ~occ
    return lat, occ, free


def test_bt_round_trip_and_independent_parser(tmp_path, sets):
    lat, occ, free = sets
    path = tmp_path / "000000.bt"
    cr.write_bt(path, lat, occ, free)
    back_occ, back_free = cr.read_bt(path, lat)
    np.testing.assert_array_equal(back_occ, occ)
    np.testing.assert_array_equal(back_free, free)
    res, occ_leaves, free_leaves = parse_bt(path.read_bytes())
    assert res == pytest.approx(0.1)
    np.testing.assert_array_equal(leaves_to_mask(occ_leaves, lat), occ)
    np.testing.assert_array_equal(leaves_to_mask(free_leaves, lat), free)
    assert any(span > 1 for _, span in occ_leaves + free_leaves)  # pruned
    tree = cr.ObstacleOctree(lat, occ, free)
    assert tree.to_bt_bytes() == path.read_bytes()
    assert tree.num_leaf_nodes == len(occ_leaves) + len(free_leaves)


def test_frame_files(tmp_path, sets):
    lat, occ, free = sets
    measured = occ & (np.arange(occ.size).reshape(occ.shape) % 2 == 0)
    paths = cr.write_frame_octrees(tmp_path, 7, lat, occ, measured, free, np.ones_like(occ))
    assert [p.name for p in paths] == ["000007.bt", "000007.measured.bt", "000007.reach.bt"]
    m_occ, m_free = cr.read_bt(paths[1], lat)
    np.testing.assert_array_equal(m_occ, measured)
    assert not m_free.any()
    assert cr.read_bt(paths[2], lat)[0].all()
    assert cr.write_frame_octrees(tmp_path, 8, lat, occ, measured, free)[2] is None


@pytest.mark.skipif(not (TOOLS / "bin" / "convert_octree").exists(), reason="OctoMap tools not installed")
def test_octomap_tools_read_our_files(tmp_path, sets):
    """OctoMap's own programs (a separate OctoMap build, 1.10) read the .bt; the .ot they write is
    read back through AbstractOcTree::read by compare_octrees."""
    lat, occ, free = sets
    bt = tmp_path / "a.bt"
    cr.write_bt(bt, lat, occ, free)
    env = dict(os.environ, LD_LIBRARY_PATH=str(TOOLS / "lib"))
    ot = tmp_path / "a.ot"
    run = subprocess.run(
        [TOOLS / "bin" / "convert_octree", bt, ot], env=env, capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 0, run.stderr
    assert ot.read_bytes().startswith(b"# Octomap OcTree file")
    cmp = subprocess.run(
        [TOOLS / "bin" / "compare_octrees", ot, ot], env=env, capture_output=True, text=True, timeout=60
    )
    assert cmp.returncode == 0, cmp.stderr


def test_read_errors_name_the_file(tmp_path):
    lat = cr.Lattice(0.1, [0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    with pytest.raises(RuntimeError, match="missing.bt: cannot open"):
        cr.read_bt(tmp_path / "missing.bt", lat)
    (tmp_path / "junk.bt").write_text("junk\n")
    with pytest.raises(RuntimeError, match="junk.bt: not an OctoMap"):
        cr.read_bt(tmp_path / "junk.bt", lat)
    with pytest.raises(ValueError, match="occupied: has"):
        cr.write_bt(tmp_path / "x.bt", lat, np.zeros(3, bool))

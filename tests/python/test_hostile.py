"""Input built to hurt: claims of sizes far beyond the bytes that back them, boxes and sensors too
large to allocate, mesh URIs that leave their folder, and the memory cap `--max-memory`. Each is
refused with one clear line before anything of the claimed size is allocated — shown by running
under a memory cap (RLIMIT_AS) far below the claimed size."""

from __future__ import annotations

import json
import os
import resource
from pathlib import Path

import numpy as np
import pytest

from bagtools import bag_path, raw_point_cloud
from closerange import _core, bags
from closerange.errors import CloserangeError
from closerange.memory import estimate, parse_size
from closerange.setup import default_setup_path, load_setup
from test_faults import CAMERA, LIDAR, normal_camera, normal_lidar, write_bag, write_setup
from test_run import assert_one_line_error, closerange_run, read_results, warnings_of

CAP = "1500M"  # far below any claim below (40 GB of pixels, petabytes of cloud)
# Under AddressSanitizer (make test-asan sets CLOSERANGE_ASAN) an address-space cap cannot be set:
# ASan maps terabytes of shadow memory. There the claims are refused without the cap, and the
# tests of the cap itself are skipped.
ASAN = bool(os.environ.get("CLOSERANGE_ASAN"))
CAP_ARGS: tuple[str, ...] = () if ASAN else ("--max-memory", CAP)
no_cap_under_asan = pytest.mark.skipif(ASAN, reason="RLIMIT_AS caps cannot coexist with ASan's shadow memory")


@pytest.fixture(scope="module")
def setup_file(tmp_path_factory) -> Path:
    return write_setup(tmp_path_factory.mktemp("setup") / "setup.yaml")


# ---------------------------------------------------------------------------------------------
# Boxes and sensors too large


def test_a_box_of_a_trillion_cells_is_an_error_not_an_oom_kill(tmp_path, setup_file):
    huge = write_setup(
        tmp_path / "huge.yaml",
        resolution=("resolution: 0.1", "resolution: 0.001"),
        bounds=(
            "bounds: {min: [-2.5, -2.5, 0.0], max: [2.5, 2.5, 2.2]}",
            "bounds: {min: [-5.0, -5.0, -5.0], max: [5.0, 5.0, 5.0]}",
        ),
    )
    with pytest.raises(CloserangeError, match=r"close_range.bounds.*1000000000000 cells"):
        load_setup(huge)
    with pytest.raises(ValueError, match="1000000000000 cells"):  # the C++ lattice refuses it as well
        _core.Lattice(0.001, [-5.0, -5.0, -5.0], [5.0, 5.0, 5.0])
    bag = write_bag(bag_path(tmp_path, "mcap"), 1)
    assert_one_line_error(closerange_run(huge, bag, tmp_path / "out", *CAP_ARGS), str(huge), "cells")


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("width: 64\n    height: 48", "width: 100000\n    height: 100000", "sensors[0].width"),
        (
            "angle: {min: -180.0, max: 170.0, increment: 10.0}\n    elevation: {min: -10.0, max: 10.0, increment: 10.0}",
            "angle: {min: -180.0, max: 179.0, increment: 0.001}\n    elevation: {min: -80.0, max: 80.0, increment: 0.001}",
            "sensors[2].angle",
        ),
    ],
    ids=["camera", "lidar"],
)
def test_a_sensor_of_billions_of_rays_is_an_error(tmp_path, old, new, key):
    bad = write_setup(tmp_path / "bad.yaml", sensor=(old, new))
    with pytest.raises(CloserangeError, match=rf"{key.replace('[', '.').replace(']', '.')}.*a sensor may have"):
        load_setup(bad)


# ---------------------------------------------------------------------------------------------
# Messages that claim more than they hold


def test_an_image_claiming_100000_by_100000_pixels_is_refused_before_allocation(tmp_path, setup_file):
    claim = bags.DepthImage(100_000, 100_000, "32FC1", False, 400_000, bytes(64), "cam")
    with pytest.raises(ValueError, match="expected at least 100000 rows"):
        claim.array()

    def camera(bag, k, t):
        if k == 1:
            msg = bag.types[bags.IMAGE](
                header=bag.header(t, "cam"),
                height=100_000,
                width=100_000,
                encoding="32FC1",
                is_bigendian=0,
                step=400_000,
                data=np.zeros(64, np.uint8),
            )
            bag.write(CAMERA, bags.IMAGE, t, msg)
        else:
            normal_camera(bag, k, t)

    bag = write_bag(bag_path(tmp_path, "mcap"), 3, camera=camera)
    result = closerange_run(setup_file, bag, tmp_path / "out", *CAP_ARGS, "--threads", "1")
    assert result.returncode == 0, result.stderr
    warnings = warnings_of(result)
    assert len(warnings) == 1 and CAMERA in warnings[0] and "100000x100000" in warnings[0], result.stderr
    assert len(read_results(tmp_path / "out")) == 3


def test_an_image_whose_step_exceeds_what_a_row_can_be_is_refused(tmp_path, setup_file):
    """Regression (the messages fuzzer, 2026-12-18): a right-sized Image with a uint32 step beyond
    C++'s int reached the conversion as a TypeError and ended the run with a traceback."""

    def camera(bag, k, t):
        if k == 1:
            msg = bag.types[bags.IMAGE](
                header=bag.header(t, "cam"),
                height=48,
                width=64,
                encoding="32FC1",
                is_bigendian=0,
                step=3_000_000_000,
                data=np.zeros(64 * 48 * 4, np.uint8),
            )
            bag.write(CAMERA, bags.IMAGE, t, msg)
        else:
            normal_camera(bag, k, t)

    bag = write_bag(bag_path(tmp_path, "mcap"), 3, camera=camera)
    result = closerange_run(setup_file, bag, tmp_path / "out", "--threads", "1")
    assert result.returncode == 0 and "Traceback" not in result.stderr, result.stderr
    warnings = warnings_of(result)
    assert len(warnings) == 1 and "step 3000000000" in warnings[0], result.stderr
    assert len(read_results(tmp_path / "out")) == 3


@pytest.mark.parametrize(
    "claim",
    [
        dict(width=1, height=1 << 20, point_step=12, row_step=(1 << 32) - 1),  # rows of 4 GB: 4.5 PB
        dict(width=1 << 28, height=1 << 12, point_step=12, row_step=12 << 28),  # 10^12 points
        dict(width=(1 << 32) - 1, height=1, point_step=0, row_step=0),  # points of no bytes
    ],
    ids=["row_step", "width_height", "point_step_0"],
)
def test_a_cloud_claiming_more_than_its_bytes_is_refused_before_allocation(tmp_path, setup_file, claim):
    fields = [("x", 0, 7), ("y", 4, 7), ("z", 8, 7)]

    def lidar(bag, k, t):
        if k == 1:
            bag.write(LIDAR, bags.POINT_CLOUD, t, raw_point_cloud(bag, t, fields=fields, data=bytes(48), **claim))
        else:
            normal_lidar(bag, k, t)

    bag = write_bag(bag_path(tmp_path, "mcap"), 3, lidar=lidar)
    result = closerange_run(setup_file, bag, tmp_path / "out", *CAP_ARGS, "--threads", "1")
    assert result.returncode == 0, result.stderr
    warnings = warnings_of(result)
    assert len(warnings) == 1 and LIDAR in warnings[0] and "point cloud" in warnings[0], result.stderr
    assert len(read_results(tmp_path / "out")) == 3


# ---------------------------------------------------------------------------------------------
# Robot files: a billion faces, URIs that leave their folder


def robot_setup(tmp_path: Path, mesh_uri: str) -> Path:
    """test_run's setup on a copy of the built-in URDF whose platform mesh is `mesh_uri`, with
    package `robot` = the URDF's folder."""
    robots = default_setup_path().parent / "robots"
    folder = tmp_path / "robot"
    folder.mkdir()
    text = (robots / "omni_lwr.urdf").read_text()
    old = next(part.split('"')[0] for part in text.split('filename="')[1:] if "platform_body" in part.split('"')[0])
    (folder / "omni_lwr.urdf").write_text(text.replace(old, mesh_uri))
    for mesh in (robots / "omni_lwr_meshes").iterdir():
        (folder / "omni_lwr_meshes").mkdir(exist_ok=True)
        (folder / "omni_lwr_meshes" / mesh.name).write_bytes(mesh.read_bytes())
    setup = write_setup(tmp_path / "setup.yaml", urdf=(str(robots / "omni_lwr.urdf"), str(folder / "omni_lwr.urdf")))
    setup.write_text(
        setup.read_text().replace(
            "  base_frame: base_link", f"  package_paths: {{robot: {folder}}}\n  base_frame: base_link"
        )
    )
    return setup


def test_a_mesh_claiming_a_billion_faces_is_refused(tmp_path):
    setup = robot_setup(tmp_path, "omni_lwr_meshes/billion.stl")
    (tmp_path / "robot" / "omni_lwr_meshes" / "billion.stl").write_bytes(
        b" " * 80 + np.uint32(1_000_000_000).tobytes() + bytes(50)
    )
    bag = write_bag(bag_path(tmp_path, "mcap"), 1)
    assert_one_line_error(
        closerange_run(setup, bag, tmp_path / "out", *CAP_ARGS), "billion.stl", "claims 1000000000 triangles"
    )


@pytest.mark.parametrize(
    "uri",
    [
        "package://robot/../secret.stl",
        "package://robot/omni_lwr_meshes/../../secret.stl",
        "package://robot//tmp/secret.stl",
        "../secret.stl",
        "omni_lwr_meshes/../../secret.stl",
    ],
)
def test_mesh_uris_stay_inside_their_folder(tmp_path, uri):
    setup = robot_setup(tmp_path, uri)
    (tmp_path / "secret.stl").write_bytes((tmp_path / "robot" / "omni_lwr_meshes" / "platform_body.stl").read_bytes())
    bag = write_bag(bag_path(tmp_path, "mcap"), 1)
    assert_one_line_error(closerange_run(setup, bag, tmp_path / "out"), uri, "lies outside")


def test_mesh_uris_inside_their_folder_load(tmp_path):
    setup = robot_setup(tmp_path, "package://robot/omni_lwr_meshes/../omni_lwr_meshes/platform_body.stl")
    bag = write_bag(bag_path(tmp_path, "mcap"), 1)
    result = closerange_run(setup, bag, tmp_path / "out")
    assert result.returncode == 0, result.stderr


# ---------------------------------------------------------------------------------------------
# The memory cap


def test_parse_size():
    assert parse_size("512M") == 512 << 20 and parse_size("2G") == 2 << 30 and parse_size("1.5g") == 3 << 29
    assert parse_size("300MB") == 300 << 20 and parse_size(str(1 << 20)) == 1 << 20
    for bad in ("", "lots", "-1G", "12Q", "100"):
        with pytest.raises(CloserangeError, match="--max-memory"):
            parse_size(bad)


@no_cap_under_asan
def test_a_cap_below_the_estimate_is_refused_before_the_pipeline_is_built(tmp_path):
    fine = write_setup(tmp_path / "fine.yaml", resolution=("resolution: 0.1", "resolution: 0.02"))
    need, parts = estimate(load_setup(fine))
    assert need > 6_000_000 * 64 and "cells of 0.02 m" in parts
    bag = write_bag(bag_path(tmp_path, "mcap"), 1)
    result = closerange_run(fine, bag, tmp_path / "out", "--max-memory", "400M")
    assert_one_line_error(result, "--max-memory 400 MB", "needs about", "refused before building")
    assert not (tmp_path / "out" / "results.jsonl").exists()


@no_cap_under_asan
def test_a_cap_above_the_need_changes_nothing(tmp_path, setup_file):
    bag = write_bag(bag_path(tmp_path, "mcap"), 3)
    result = closerange_run(setup_file, bag, tmp_path / "capped", "--max-memory", CAP, "--threads", "1")
    assert result.returncode == 0, result.stderr
    plain = closerange_run(setup_file, bag, tmp_path / "plain", "--threads", "1")
    strip = [{k: v for k, v in r.items() if k != "timings_ms"} for r in read_results(tmp_path / "capped")]
    assert strip == [{k: v for k, v in r.items() if k != "timings_ms"} for r in read_results(tmp_path / "plain")]
    assert plain.returncode == 0


@no_cap_under_asan
def test_reaching_the_cap_mid_run_stops_with_one_line_and_keeps_the_frames_before(tmp_path, setup_file):
    """Under the cap an allocation beyond it really fails (here one in the run's per-frame hook at
    frame 2): the run ends with CloserangeError "memory cap ... reached", frames 0 and 1 written
    whole, summary.json recording it; afterwards the limit is lifted again."""
    from closerange.memory import address_space_in_use
    from closerange.run import run

    cap = (address_space_in_use() >> 20 << 20) + (1 << 30)  # this process (pytest's, grown by other tests) + 1 GB
    before = resource.getrlimit(resource.RLIMIT_AS)

    def on_frame(number, result):
        if number == 1:
            bytearray(cap)  # more than the whole cap: must fail under it

    bag = write_bag(bag_path(tmp_path, "mcap"), 4)
    with pytest.raises(
        CloserangeError, match=rf"memory cap --max-memory {cap >> 20} MB reached.*after 2 frames"
    ) as err:
        run(
            setup_file,
            bag,
            tmp_path / "out",
            progress=False,
            warn=lambda m: None,
            threads=1,
            on_frame=on_frame,
            max_memory=cap,
        )
    assert "\n" not in str(err.value)
    assert resource.getrlimit(resource.RLIMIT_AS) == before
    bytearray(cap)  # the cap is gone
    records = read_results(tmp_path / "out")
    assert len(records) == 2  # frame 1's line is written before its hook runs
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert not summary["complete"] and "memory cap" in summary["error"]

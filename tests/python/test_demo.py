"""`closerange demo` end to end on a short version of the built-in scene."""

import json

import numpy as np
import pytest


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    from closerange.demo import demo

    out = tmp_path_factory.mktemp("demo")
    summary = demo(out, progress=False, duration=0.25, figures=3)
    return out, summary


def read_rgb(path):
    from matplotlib.image import imread

    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    return imread(path)[:, :, :3]


def test_demo_writes_results_pictures_and_recording(demo_dir):
    out, summary = demo_dir
    lines = (out / "run" / "results.jsonl").read_text().splitlines()
    assert len(lines) == summary["frames"] > 5
    records = [json.loads(line) for line in lines]
    for key in ("reachability", "self_filter", "sensor_sets", "fusion", "octree", "distance", "total"):
        assert key in summary["table"]
        assert all(r["timings_ms"][key] >= 0 for r in records)
    assert any(r["reachable_voxels"] > 0 for r in records)
    for frame in range(len(records)):
        assert (out / "run" / "octrees" / f"{frame:06d}.bt").is_file()
    assert "paper" in summary["table"]


def test_demo_pictures_are_not_blank(demo_dir):
    out, summary = demo_dir
    assert (out / "figures" / "figure7_grid.png").is_file()
    for path in summary["pictures"] + [summary["plot"]]:
        image = read_rgb(path)
        assert image.shape[0] > 200 and image.shape[1] > 200
        # Not one colour: many distinct pixel values, and a real spread.
        assert len(np.unique((image * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50
        assert image.std() > 0.05
    # The robot is drawn: grey/blue pixels well away from the dark background.
    snapshot = read_rgb(summary["pictures"][0])
    assert (snapshot.mean(axis=2) > 0.4).sum() > 5000


def test_demo_recording_loads_with_the_rerun_sdk(demo_dir):
    from rerun.chunk import RrdReader

    out, summary = demo_dir
    reader = RrdReader(summary["recording"])
    assert [r.application_id for r in reader.recordings()] == ["closerange"]
    entities = {chunk.entity_path for chunk in reader.store().stream()}
    assert "/world/voxels/measured" in entities
    assert any(e.startswith("/world/robot/") for e in entities)
    assert any(e.startswith("/world/points/kinect") for e in entities)


def test_demo_reuses_the_simulated_bag(demo_dir, capsys):
    from closerange.demo import demo

    out, _ = demo_dir
    bag_files = sorted((out / "scene_bag").iterdir())
    mtimes = [p.stat().st_mtime_ns for p in bag_files]
    demo(out, progress=False, duration=0.25, figures=2)
    assert "simulating" not in capsys.readouterr().out
    assert [p.stat().st_mtime_ns for p in sorted((out / "scene_bag").iterdir())] == mtimes

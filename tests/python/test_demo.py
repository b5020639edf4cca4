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


def test_stage_table_takes_each_stage_over_the_frames_that_did_its_work():
    """Made-up records: a stage's median, p95 and max come from the frames flagged as doing its
    work (reach_swept, sensors_filtered, sensors_classified), the total also over all frames."""
    from closerange.demo import stage_table

    def record(k):
        swept, filtered, classified = k % 10 == 0, int(k % 4 == 0), int(k % 4 == 0 or k % 10 == 0)
        return {
            "timings_ms": {
                "reachability": 40.0 + k if swept else 0.01,
                "self_filter": 3.0 + k if filtered else 0.0,
                "sensor_sets": 20.0 + k if classified else 0.001,
                "fusion": 0.1,
                "octree": 0.3,
                "distance": 1.0,
                "total": float(k),
            },
            "reach_swept": swept,
            "sensors_filtered": filtered,
            "sensors_classified": classified,
        }

    records = [record(k) for k in range(1, 101)]
    rows = {
        line.split()[0] if not line.startswith("  ") else line.split()[0] + "+": line.split()
        for line in stage_table(records, "test machine").splitlines()[2:]
    }
    assert rows["reachability"][1:5] == ["95.00", "140.00", "140.00", "10"]  # swept: 40 + 10 … 40 + 100
    assert rows["advanced+"][1:5] == ["0.01", "0.01", "0.01", "90"]
    assert rows["self_filter"][1:5] == ["55.00", "99.00", "103.00", "25"]  # k = 4 … 100
    assert rows["sensor_sets"][4] == "30" and rows["sensor_sets"][3] == "120.00"
    assert rows["total"][1:5] == ["50.50", "96.00", "100.00", "100"]
    assert rows["new+"][5] == "30" and rows["new+"][4] == "100.00"  # frames with new data or a sweep

"""Time per candidate set of `closerange coverage` against the pipeline alone on the same frames
(README, "Sensor placement"): each set's job three ways in this process, alternating, on one shared
render of the scene — the pipeline alone (Monitor + replay of the simulated messages, nothing per frame),
coverage as it runs (the pipeline's own per-sensor sets), and coverage's reference path (each sensor
frame classified again) — CPU time of this thread, after one untimed warm-up run.

    PYTHONPATH=python python tools/coverage_speed.py python/closerange/data/default_setup.yaml \\
        [--scene SCENE.yaml] [--duration S] [--candidates FILE] [--repeats N] [--json OUT]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import tempfile
import time

from closerange import coverage as cv
from closerange import run as run_io
from closerange.monitor import Monitor
from closerange.setup import load_setup


def _pipeline_alone(job: dict) -> int:
    setup = cv._subset(cv._resolve(job["render_setup"]), job["sensors"])
    monitor = Monitor(setup)
    messages = cv._simulated_messages(job, setup, monitor.joint_names)
    return run_io.replay_messages(setup, messages, monitor, lambda frame, result: None, warn=lambda w: None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("setup")
    parser.add_argument("--scene", default=None)
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--candidates", default=None)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()

    setup = load_setup(args.setup)
    sets = [(cv.SETUP_SET, tuple(s.name for s in setup.sensors))]
    render_setup = setup
    if args.candidates:
        cand = cv.load_candidates(args.candidates, setup)
        render_setup = dataclasses.replace(setup, sensors=setup.sensors + cand.sensors)
        sets += list(cand.sets)
    order = [s.name for s in render_setup.sensors]
    out: dict = {"setup": args.setup, "scene": args.scene, "duration": args.duration, "sets": []}
    with tempfile.TemporaryDirectory(prefix="coverage-speed-") as cache:
        base = {"scene": 0, "scene_path": args.scene, "duration": args.duration, "render_setup": render_setup}
        needed = sorted({n for _, names in sets for n in names}, key=order.index)
        cv._render_streams({**base, "sensors": needed, "cache": cache})
        for name, names in sets:
            job = {**base, "sensors": tuple(n for n in order if n in names), "cache": cache, "label": "scene"}
            job["detail"] = True
            runs = {
                "pipeline": lambda job=job: _pipeline_alone(job),
                "coverage": lambda job=job: cv._evaluate_job(job),
                "reference": lambda job=job: cv._evaluate_job({**job, "reference": True}),
            }
            cpu: dict[str, list[float]] = {k: [] for k in runs}
            frames = 0
            _pipeline_alone(job)  # untimed warm-up: the renders read from disk once, lazy imports
            for r in range(args.repeats):
                keys = list(runs)[r % 3 :] + list(runs)[: r % 3]  # alternate which runs first
                for key in keys:
                    t0 = time.thread_time()
                    result = runs[key]()
                    cpu[key].append(time.thread_time() - t0)
                    if key == "coverage":
                        frames = result["frames"]
            row = {
                "name": name,
                "sensors": list(names),
                "frames": frames,
                "cpu_s": cpu,
                "ratio_coverage": [c / p for c, p in zip(cpu["coverage"], cpu["pipeline"])],
                "ratio_reference": [c / p for c, p in zip(cpu["reference"], cpu["pipeline"])],
            }
            out["sets"].append(row)
            med = {k: statistics.median(v) for k, v in cpu.items()}
            print(
                f"{name} ({len(names)} sensors, {frames} frames): CPU s median (max) pipeline "
                f"{med['pipeline']:.2f} ({max(cpu['pipeline']):.2f}), coverage {med['coverage']:.2f} "
                f"({max(cpu['coverage']):.2f}), reference {med['reference']:.2f} ({max(cpu['reference']):.2f}); "
                f"per set / pipeline: coverage {statistics.median(row['ratio_coverage']):.2f}x "
                f"(max {max(row['ratio_coverage']):.2f}x), reference {statistics.median(row['ratio_reference']):.2f}x "
                f"(max {max(row['ratio_reference']):.2f}x)",
                flush=True,
            )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()

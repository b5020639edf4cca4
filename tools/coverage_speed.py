"""Time per candidate set of `closerange coverage` against the pipeline alone on the same frames
(README, "Sensor placement"): each set's job several ways in this process, alternating, on one shared
render of the scene — the pipeline alone (Monitor + replay of the simulated messages, nothing per frame),
coverage as the first set of a worker process runs it (no robot distances shared: `alone`), coverage as a later
set of the same scene runs it (the distances another set found, `_SHARED_DISTANCES`, untimed run of that other set
first: `shared`), and with --reference coverage's reference path (each sensor
frame classified again) — CPU time of this thread, after one untimed warm-up run.

    PYTHONPATH=python python tools/coverage_speed.py python/closerange/data/default_setup.yaml \\
        [--scene SCENE.yaml] [--duration S] [--candidates FILE] [--repeats N] [--reference] [--json OUT]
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


def _forget() -> None:
    """What a worker process's earlier jobs leave for the later ones: the robot distances."""
    cv._SHARED_DISTANCES.clear()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("setup")
    parser.add_argument("--scene", default=None)
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--candidates", default=None)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--reference", action="store_true", help="time the reclassification path too")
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
        jobs = [
            {**base, "sensors": tuple(n for n in order if n in names), "cache": cache, "label": "scene", "detail": True}
            for _, names in sets
        ]
        for index, (name, names) in enumerate(sets):
            job = jobs[index]
            other = jobs[(index + 1) % len(jobs)] if len(jobs) > 1 else None

            def timed(fn, *arg):
                t0 = time.thread_time()
                result = fn(*arg)
                return time.thread_time() - t0, result

            def alone(job=job):
                _forget()
                return timed(cv._evaluate_job, job)

            def shared(job=job, other=other):
                _forget()
                cv._evaluate_job(other)  # untimed: another set of this scene ran first on this worker
                return timed(cv._evaluate_job, job)

            runs = {"pipeline": lambda job=job: timed(_pipeline_alone, job), "alone": alone}
            if other is not None:
                runs["shared"] = shared
            if args.reference:
                runs["reference"] = lambda job=job: timed(cv._evaluate_job, {**job, "reference": True})
            cpu: dict[str, list[float]] = {k: [] for k in runs}
            frames, searches = 0, {}
            _pipeline_alone(job)  # untimed warm-up: the renders read from disk once, lazy imports
            for r in range(args.repeats):
                keys = list(runs)[r % len(runs) :] + list(runs)[: r % len(runs)]  # alternate which runs first
                for key in keys:
                    seconds, result = runs[key]()
                    cpu[key].append(seconds)
                    if key != "pipeline":
                        frames = result["frames"]
                        searches[key] = result["distance_searches"]
            _forget()
            ratios = {k: [c / p for c, p in zip(cpu[k], cpu["pipeline"])] for k in runs if k != "pipeline"}
            row = {"name": name, "sensors": list(names), "frames": frames, "cpu_s": cpu, "ratio": ratios}
            row["distance_searches"] = searches
            out["sets"].append(row)
            parts = [f"{k} {statistics.median(v):.2f} (max {max(v):.2f})" for k, v in cpu.items()]
            shares = [f"{k} {statistics.median(v):.2f}x (max {max(v):.2f}x)" for k, v in ratios.items()]
            print(
                f"{name} ({len(names)} sensors, {frames} frames): CPU s median: {', '.join(parts)}; "
                f"per set / pipeline: {', '.join(shares)}; distance searches {searches}",
                flush=True,
            )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()

"""The moving stream with and without the sweep thread, side by side in one process.

`PYTHONPATH=python python tools/ab_sweep_thread.py RESOLUTION SECONDS`: the bench's moving stream
(`closerange.bench.simulate_moving_stream`) through two monitors, `background_sweep` off (the frame
that needs the next sweep of C(t) makes it) and on, in alternating blocks of 20 stamps (which one
goes first alternates too). The frames' thread is pinned to core 0; the sweep thread, created while
only core 1 is allowed, runs on core 1. Asserts that both give the same frames; prints per monitor
p50 / p95 / max of the whole frame and of the reachability stage [ms] and how many frames waited."""

from __future__ import annotations

import json
import os
import statistics
import sys

from closerange import bench
from closerange.monitor import Monitor

BLOCK = 20


def main(resolution: float, seconds: float) -> dict:
    steps = bench.simulate_moving_stream(seconds)
    names = list(bench.moving_simulator(seconds).joint_names)
    setup = bench.setup_at(resolution)
    base_frame = setup.robot.base_frame
    os.sched_setaffinity(0, {0})
    monitors = {name: Monitor(setup, threads=1, background_sweep=name == "on") for name in ("off", "on")}
    rows: dict[str, list[tuple]] = {name: [] for name in monitors}
    updated = set()

    def step(name: str, s: bench.StreamStep) -> None:
        m = monitors[name]
        if s.odom is not None and m.odometry is not None:
            m.add_odometry(s.stamp, bench.odometry_message(s.odom, base_frame))
        if s.q is not None:
            m.add_joint_state(s.stamp, names, s.q)
        for sensor, message in bench.messages(setup, s.ranges).items():
            m.add_sensor_data(sensor, s.stamp, message)
        if name not in updated:  # the first update makes the sweep thread: on core 1
            os.sched_setaffinity(0, {1} if name == "on" else {0})
            r = m.update(s.stamp)
            os.sched_setaffinity(0, {0})
            updated.add(name)
        else:
            r = m.update(s.stamp)
        if s.stamp >= bench.STREAM_START - 1e-9:
            t = r.timings_ms
            rows[name].append(
                (
                    t["total"],
                    t["reachability"],
                    t["reach_wait"],
                    bool(r.raw.reach_swept),
                    bool(r.raw.reach_background),
                    int(r.raw.reachable_voxels),
                )
            )

    for start in range(0, len(steps), BLOCK):
        for name in ("off", "on") if (start // BLOCK) % 2 == 0 else ("on", "off"):
            for s in steps[start : start + BLOCK]:
                step(name, s)
    if [r[3:] for r in rows["off"]] != [r[3:] for r in rows["on"]]:
        raise SystemExit("the frames differ")
    out: dict = {"resolution": resolution, "load_average": os.getloadavg()}
    for name, rr in rows.items():
        total, reach = [r[0] for r in rr], [r[1] for r in rr]
        out[name] = {
            "frames": len(rr),
            "total_p50_p95_max": [statistics.median(total), bench.percentile(total, 95), max(total)],
            "reachability_p50_p95_max": [statistics.median(reach), bench.percentile(reach, 95), max(reach)],
            "waited_frames": sum(r[2] > 0 for r in rr),
            "wait_max_ms": max(r[2] for r in rr),
            "new_sweeps": sum(r[3] for r in rr),
            "taken_over": sum(r[4] for r in rr),
        }
    return out


if __name__ == "__main__":
    print(json.dumps(main(float(sys.argv[1]), float(sys.argv[2]))))

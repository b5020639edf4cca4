"""Writes the fused frames of `closerange bench`'s moving stream for the distance stage's bench
(bench_dist.cpp, replay_dist_frames, which describes the format): per frame O(t), F(t) and C(t) as bit
sets on the lattice and the robot's sample points and collision meshes in B, as the pipeline had them.

    PYTHONPATH=python python bench/dist_frames.py OUT.bin [RESOLUTION=0.02] [FRAMES=60] [SECONDS=2.5 | FRAMES.npz]
    cd build && CLOSERANGE_DIST_FRAMES=OUT.bin ./closerange_bench dist
"""

import struct
import sys

import numpy as np

from closerange import _core, bench
from closerange.monitor import Monitor

resolution = float(sys.argv[2]) if len(sys.argv) > 2 else 0.02
limit = int(sys.argv[3]) if len(sys.argv) > 3 else 60
source = sys.argv[4] if len(sys.argv) > 4 else "2.5"  # seconds to simulate, or a file of bench.save_frames
setup = bench.setup_at(resolution)
if source.endswith(".npz"):
    npz = np.load(source)
    steps = bench.load_stream(npz, "moving")
    names = [str(n) for n in npz["joint_names"]]
else:
    steps = bench.simulate_moving_stream(float(source))
    names = list(bench.moving_simulator(float(source)).joint_names)
monitor = Monitor(setup)
r = setup.robot
model = _core.RobotModel(r.urdf, r.package_paths, r.base_frame)
link_names = list(model.link_names)
local = [np.asarray(model.sample_points_link(name, r.sample_spacing)) for name in link_names]
box = setup.close_range
frames = 0
with open(sys.argv[1], "wb") as f:
    # the frame count (0 here) is written at the end
    f.write(struct.pack("<i7d", 0, resolution, *box.bounds_min, *box.bounds_max))
    for step in steps:
        if frames >= limit:
            break
        if step.odom is not None and monitor.odometry is not None:
            monitor.add_odometry(step.stamp, bench.odometry_message(step.odom, r.base_frame))
        if step.q is not None:
            monitor.add_joint_state(step.stamp, names, step.q)
        for name, message in bench.messages(setup, step.ranges).items():
            monitor.add_sensor_data(name, step.stamp, message)
        result = monitor.update(step.stamp)
        if step.stamp < bench.STREAM_START - 1e-9:
            continue
        f.write(struct.pack("<d", step.stamp))
        for which in ("obstacle", "free", "reachable"):
            bits = np.packbits(monitor.pipeline.mask(result.raw, which).ravel(), bitorder="little")
            f.write(struct.pack("<q", bits.size))
            f.write(bits.tobytes())
        poses = result.raw.T_base_link
        points = [p @ np.asarray(T)[:3, :3].T + np.asarray(T)[:3, 3] for p, T in zip(local, poses)]
        f.write(struct.pack("<i", sum(len(p) for p in points)))
        f.write(np.ascontiguousarray(np.concatenate(points), "<f8").tobytes())
        f.write(np.concatenate([np.full(len(p), k, "<i4") for k, p in enumerate(points)]).tobytes())
        meshes = monitor.pipeline.robot_meshes(result.raw)
        f.write(struct.pack("<i", len(meshes)))
        for vertices, faces in meshes:
            f.write(struct.pack("<ii", len(vertices), len(faces)))
            f.write(np.ascontiguousarray(vertices, "<f8").tobytes())
            f.write(np.ascontiguousarray(faces, "<i4").tobytes())
        frames += 1
    f.seek(0)
    f.write(struct.pack("<i", frames))
print(frames, "frames at", resolution, "m")

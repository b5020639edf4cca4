"""Writes the camera frames of `closerange bench`'s moving stream (or, with `default`, the default
stream) for the self filter's stage bench (bench_render.cpp, replay_filter_frames, which describes
the format):

    PYTHONPATH=python python bench/self_filter_frames.py OUT.bin [SECONDS=2.5] [moving|default]
    cd build && CLOSERANGE_SELF_FILTER_FRAMES=OUT.bin ./closerange_bench selffilter
"""

import struct
import sys

import numpy as np

from closerange import bench
from closerange.sim.simulator import Simulator

seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 2.5
sim = bench.moving_simulator(seconds) if (len(sys.argv) < 4 or sys.argv[3] == "moving") else None
if sim is None:
    from closerange.sim import default_scene_path, load_scene

    sim = Simulator(load_scene(default_scene_path()))
end = bench.STREAM_START + seconds
out = []
for sensor in sim.sensors:
    if sensor.kind != "depth_camera":
        continue
    for t in bench._stamps(sensor.rate, bench.STREAM_START, end):
        state = sim.robot_state(t)
        value, labels, T_base_sensor = sim.render_sensor(sensor, t, state, sim.world_meshes(t))
        out.append((sensor, state, T_base_sensor, value.astype(np.float32), labels))
with open(sys.argv[1], "wb") as f:
    n_links = len(out[0][1].T_base_link)
    f.write(struct.pack("<ii", len(out), n_links))
    for sensor, state, T, value, labels in out:
        s = sensor.setup
        h, w = value.shape
        f.write(struct.pack("<ii", w, h))
        f.write(struct.pack("<6d", s.fx, s.fy, s.cx, s.cy, s.range_min, s.range_max))
        f.write(np.asarray(T, "<f8").tobytes())
        for Tl in state.T_base_link:
            f.write(np.asarray(Tl, "<f8").tobytes())
        f.write(np.ascontiguousarray(value, "<f4").tobytes())
        f.write(np.ascontiguousarray(labels, "u1").tobytes())
print(len(out), "frames", n_links, "links", "padding", sim.setup.robot.padding, "floor", sim.setup.floor)

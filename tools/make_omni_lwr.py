#!/usr/bin/env python3
"""Writes the built-in robot: python/closerange/data/robots/omni_lwr.urdf and its STL meshes.

An omnidirectional platform (1.2 x 0.7 m, top 0.6 m above the floor) carrying a 7-DoF arm of
the KUKA LWR 4 class, after the published class data (link lengths 0.31 / 0.4 / 0.39 / 0.078 m,
limits and maximum joint velocities of the LWR 4 data sheet). Geometry is this project's own:
capsules and a chamfered box, a few hundred triangles per mesh. Run from the repository root:

    python tools/make_omni_lwr.py
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "python" / "closerange" / "data" / "robots"
MESHES = "omni_lwr_meshes"

PLATFORM = dict(length=1.2, width=0.7, bottom=0.12, top=0.6, chamfer=0.08)
ARM_MOUNT_X = 0.3  # m, towards the front (+x) of the platform

# (joint, axis, origin z in the parent link [m], limit [deg], max velocity [deg/s])
JOINTS = [
    ("lwr_joint_1", (0, 0, 1), 0.11, 170, 110),
    ("lwr_joint_2", (0, -1, 0), 0.20, 120, 110),
    ("lwr_joint_3", (0, 0, 1), 0.20, 170, 128),
    ("lwr_joint_4", (0, 1, 0), 0.20, 120, 128),
    ("lwr_joint_5", (0, 0, 1), 0.19, 170, 204),
    ("lwr_joint_6", (0, -1, 0), 0.20, 120, 184),
    ("lwr_joint_7", (0, 0, 1), 0.078, 170, 184),
]
# Capsules in the link frame: (link, z0, z1, radius) [m]; the segment joins the link's joint to the next.
CAPSULES = [
    ("lwr_link_1", 0.0, 0.20, 0.070),
    ("lwr_link_2", 0.0, 0.20, 0.070),
    ("lwr_link_3", 0.0, 0.20, 0.068),
    ("lwr_link_4", 0.0, 0.19, 0.065),
    ("lwr_link_5", 0.0, 0.20, 0.062),
    ("lwr_link_6", 0.0, 0.078, 0.060),
]


def capsule(z0: float, z1: float, radius: float, segments: int = 16, rings: int = 4):
    """Vertices (V,3) and faces (F,3) of a capsule along z from z0 to z1: hemispheres of `rings` rings."""
    rows = []  # (z, r) profile from the bottom pole to the top pole
    for i in range(rings, 0, -1):
        a = math.pi / 2 * i / rings
        rows.append((z0 - radius * math.sin(a), radius * math.cos(a)))
    for i in range(0, rings + 1):
        a = math.pi / 2 * i / rings
        rows.append((z1 + radius * math.sin(a), radius * math.cos(a)))
    # The rings are polygons: push them out so that the faces stay outside the true surface.
    grow = 1.0 / math.cos(math.pi / segments)
    vertices = [(0.0, 0.0, z0 - radius)]
    for z, r in rows:
        if r < 1e-12:
            continue
        for k in range(segments):
            a = 2 * math.pi * k / segments
            vertices.append((r * grow * math.cos(a), r * grow * math.sin(a), z))
    vertices.append((0.0, 0.0, z1 + radius))
    n_rings = (len(vertices) - 2) // segments
    faces = []
    for k in range(segments):
        faces.append((0, 1 + (k + 1) % segments, 1 + k))
    for ring in range(n_rings - 1):
        base0, base1 = 1 + ring * segments, 1 + (ring + 1) * segments
        for k in range(segments):
            k1 = (k + 1) % segments
            faces.append((base0 + k, base0 + k1, base1 + k1))
            faces.append((base0 + k, base1 + k1, base1 + k))
    top, last = len(vertices) - 1, 1 + (n_rings - 1) * segments
    for k in range(segments):
        faces.append((top, last + k, last + (k + 1) % segments))
    return np.array(vertices), np.array(faces)


def chamfered_box(length: float, width: float, z0: float, z1: float, chamfer: float):
    """An octagonal prism: a box with its vertical edges chamfered."""
    hx, hy, c = length / 2, width / 2, chamfer
    outline = [
        (hx, -hy + c),
        (hx, hy - c),
        (hx - c, hy),
        (-hx + c, hy),
        (-hx, hy - c),
        (-hx, -hy + c),
        (-hx + c, -hy),
        (hx - c, -hy),
    ]
    n = len(outline)
    vertices = [(x, y, z0) for x, y in outline] + [(x, y, z1) for x, y in outline]
    vertices += [(0.0, 0.0, z0), (0.0, 0.0, z1)]
    faces = []
    for k in range(n):
        k1 = (k + 1) % n
        faces += [(k, k1, n + k1), (k, n + k1, n + k), (2 * n, k1, k), (2 * n + 1, n + k, n + k1)]
    return np.array(vertices), np.array(faces)


def write_stl(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    with open(path, "wb") as f:
        f.write(b"closerange omni_lwr".ljust(80, b" "))
        f.write(struct.pack("<I", len(faces)))
        for tri in faces:
            a, b, c = vertices[tri]
            n = np.cross(b - a, c - a)
            n = n / np.linalg.norm(n)
            f.write(struct.pack("<12fH", *n, *a, *b, *c, 0))


def origin(xyz=(0, 0, 0), rpy=(0, 0, 0)) -> str:
    return f'<origin xyz="{" ".join(f"{v:.12g}" for v in xyz)}" rpy="{" ".join(f"{v:.12g}" for v in rpy)}"/>'


def main() -> None:
    (OUT / MESHES).mkdir(parents=True, exist_ok=True)
    p = PLATFORM
    write_stl(
        OUT / MESHES / "platform_body.stl", *chamfered_box(p["length"], p["width"], p["bottom"], p["top"], p["chamfer"])
    )
    for link, z0, z1, r in CAPSULES:
        write_stl(OUT / MESHES / f"{link}.stl", *capsule(z0, z1, r))

    wheels = "".join(
        f"""
    <collision name="wheel_{i}">
      {origin((x, y, 0.1), (math.pi / 2, 0, 0))}
      <geometry><cylinder radius="0.1" length="0.08"/></geometry>
    </collision>"""
        for i, (x, y) in enumerate([(0.42, 0.29), (0.42, -0.29), (-0.42, 0.29), (-0.42, -0.29)])
    )
    links = [
        f"""
  <link name="base_link">
    <collision name="body">
      {origin()}
      <geometry><mesh filename="{MESHES}/platform_body.stl"/></geometry>
    </collision>{wheels}
  </link>
  <joint name="lwr_mount" type="fixed">
    <parent link="base_link"/>
    <child link="lwr_link_0"/>
    {origin((ARM_MOUNT_X, 0, p["top"]))}
  </joint>
  <link name="lwr_link_0">
    <collision>
      {origin((0, 0, 0.055))}
      <geometry><cylinder radius="0.07" length="0.11"/></geometry>
    </collision>
  </link>"""
    ]
    capsule_links = {c[0] for c in CAPSULES}
    for i, (joint, axis, z, limit, velocity) in enumerate(JOINTS):
        child = f"lwr_link_{i + 1}"
        if child in capsule_links:
            geometry = f'<mesh filename="{MESHES}/{child}.stl"/>'
            collision_origin = origin()
        else:  # the flange: a disc
            geometry = '<cylinder radius="0.04" length="0.02"/>'
            collision_origin = origin((0, 0, 0.01))
        links.append(f"""
  <joint name="{joint}" type="revolute">
    <parent link="lwr_link_{i}"/>
    <child link="{child}"/>
    {origin((0, 0, z))}
    <axis xyz="{" ".join(str(a) for a in axis)}"/>
    <limit lower="{-math.radians(limit):.10f}" upper="{math.radians(limit):.10f}" effort="200" velocity="{math.radians(velocity):.10f}"/>
  </joint>
  <link name="{child}">
    <collision>
      {collision_origin}
      <geometry>{geometry}</geometry>
    </collision>
  </link>""")
    urdf = f"""<?xml version="1.0"?>
<!-- omni_lwr: closerange's built-in robot (SPEC.md §2), written by this project with
     tools/make_omni_lwr.py after the published class data of the KUKA LWR 4 (link lengths
     0.31 m base to shoulder, 0.4 m upper arm, 0.39 m forearm, 0.078 m flange; limits
     ±170/120/170/120/170/120/170 deg; maximum velocities 110/110/128/128/204/184/184 deg/s).
     It is not KUKA's model: the geometry is simplified (capsules, a chamfered box, wheels).
     Platform: omnidirectional, 1.2 x 0.7 m, top 0.6 m above the floor; base_link origin on
     the floor at the platform centre, x forward, z up. The platform's yaw/x/y motion is not
     a URDF joint: configure it under robot.platform in the setup. Do not edit by hand. -->
<robot name="omni_lwr">{"".join(links)}
</robot>
"""
    (OUT / "omni_lwr.urdf").write_text(urdf)
    print(f"wrote {OUT / 'omni_lwr.urdf'}")


if __name__ == "__main__":
    main()

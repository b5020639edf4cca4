"""The pictures and the recording of `closerange coverage` (docs/coverage.md):

- DIR/coverage_time.png — per set (up to MAX_SETS), the fractions of C(t) per fused frame:
  observed, observed by two or more, hidden only by the robot, unknown (scenes one after another);
- DIR/per_sensor.png — per set, each sensor's observed and unique fractions (bars);
- DIR/choice.png — with a greedy choice: the weighted observed fraction after each pick, with the
  marginal gains;
- DIR/blind_spots/<set>_<n>.png and <set>_near_<n>.png — the set's largest blind spots and near
  blind spots (up to SPOTS_DRAWN each): the robot at that frame, the set's sensors' frusta, the
  blind-spot voxels;
- DIR/coverage.rrd — the same blind spots in a Rerun recording (`rerun DIR/coverage.rrd`), one step
  of the `blind_spot` sequence each, under sets/<set>/.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D

    from closerange.setup import AnySensorSetup, Setup

#: coverage.json (`closerange.coverage.evaluate`'s report) and its entries: JSON objects.
Report: TypeAlias = Mapping[str, Any]
Entry: TypeAlias = dict[str, Any]
#: One blind spot of a set (`closerange.coverage._BlindSpots`): voxels, centroid, centres, frame,
#: stamp, robot_meshes, link_names, sensor_poses, nearest_distance, ...
Spot: TypeAlias = dict[str, Any]
F64: TypeAlias = npt.NDArray[np.float64]

MAX_SETS = 8  #: sets drawn in the multi-set figures (the ranking's first when there are more)
SPOTS_DRAWN = 3  #: blind-spot pictures per set
FRUSTUM_LENGTH = 1.0  #: [m] frusta and fans drawn this far (or to range max)

_CLASS_STYLE = (
    ("observed", "observed", "#3fa34d"),
    ("observed_2plus", "observed by 2+", "#2b6cb0"),
    ("robot_hidden", "hidden by the robot only", "#b7791f"),
    ("unknown", "unknown", "#c53030"),
)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _shown(report: Report) -> list[Entry]:
    sets: list[Entry] = report["sets"]
    if len(sets) <= MAX_SETS:
        return sets
    order = {name: i for i, name in enumerate(report.get("ranking", [s["name"] for s in sets]))}
    return sorted(sets, key=lambda s: order.get(s["name"], len(order)))[:MAX_SETS]


def write_all(report: Report, spots: Mapping[str, Mapping[str, list[Spot]]], setup: Setup, out: Path) -> list[Path]:
    """Writes every picture and the recording; returns their paths."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    written = [time_plot(report, out / "coverage_time.png"), sensor_bars(report, out / "per_sensor.png")]
    if report.get("choice"):
        written.append(choice_plot(report, out / "choice.png"))
    sensors = {s.name: s for s in setup.sensors}
    resolution = report["resolution"]
    drawn: list[tuple[str, str, Spot]] = []
    for entry in _shown(report):
        kinds: Mapping[str, list[Spot]] = spots.get(entry["name"], {})
        for kind, label in (("", ""), ("near", "near_")):
            for n, spot in enumerate(kinds.get(kind, [])[:SPOTS_DRAWN]):
                if "centres" not in spot:
                    continue
                title = f"{label.replace('_', ' ')}blind spot {n + 1}"
                path = out / "blind_spots" / f"{_safe(entry['name'])}_{label}{n + 1}.png"
                written.append(
                    blind_spot_picture(
                        entry["name"], title, spot, [sensors[s] for s in entry["sensors"]], resolution, path
                    )
                )
                drawn.append((entry["name"], title, spot))
    if drawn:
        written.append(blind_spot_recording(drawn, sensors, resolution, out / "coverage.rrd"))
    return written


def _figure(rows: int, width: float = 9.0, height: float = 2.4) -> tuple[Figure, npt.NDArray[np.object_]]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 0.6 + height * rows), dpi=110)
    axes = fig.subplots(rows, 1, squeeze=False)[:, 0]
    return fig, axes


def time_plot(report: Report, path: Path) -> Path:
    """Fractions of C(t) over time, one panel per set."""
    sets = _shown(report)
    fig, axes = _figure(len(sets))
    for ax, entry in zip(axes, sets):
        offset = 0.0
        for part in entry["per_frame"]:
            stamps = np.asarray(part["stamp"], float)
            reach = np.asarray(part["reachable_voxels"], float)
            if not len(stamps):
                continue
            with np.errstate(invalid="ignore", divide="ignore"):
                values = {k: np.asarray(part[k], float) / reach for k in ("observed", "observed_2plus", "robot_hidden")}
            values["unknown"] = 1.0 - values["observed"]
            t = stamps - stamps[0] + offset
            for key, label, colour in _CLASS_STYLE:
                ax.plot(t, values[key], color=colour, linewidth=1.2, label=label if offset == 0.0 else None)
            offset = t[-1] + 0.05 * max(1e-3, t[-1] - offset)
            ax.axvline(offset, color="#999999", linewidth=0.5)
        ax.set_ylim(0, 1)
        ax.set_ylabel("fraction of C(t)")
        ax.set_title(
            f"{entry['name']}: observed {_pct(entry['observed'])}, weighted {_pct(entry['weighted']['observed'])}",
            fontsize=9,
        )
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s] (scenes one after another)")
    axes[0].legend(loc="upper right", fontsize=7, ncols=4)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def _pct(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:.1f} %"


def sensor_bars(report: Report, path: Path) -> Path:
    """Per set: each sensor's observed and unique fraction of C(t)."""
    sets = _shown(report)
    fig, axes = _figure(len(sets), height=2.2)
    for ax, entry in zip(axes, sets):
        names = list(entry["per_sensor"])
        x = np.arange(len(names))
        observed = [entry["per_sensor"][n]["observed"] or 0.0 for n in names]
        unique = [entry["per_sensor"][n]["unique"] or 0.0 for n in names]
        ax.bar(x - 0.2, observed, 0.4, color="#3fa34d", label="observed")
        ax.bar(x + 0.2, unique, 0.4, color="#2b6cb0", label="unique (no other sensor)")
        ax.set_xticks(x, names, fontsize=7)
        ax.set_ylabel("fraction of C(t)")
        ax.set_title(entry["name"], fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def choice_plot(report: Report, path: Path) -> Path:
    """The greedy choice: weighted observed fraction after each pick, gains written on the bars."""
    picks = report["choice"]
    fig, axes = _figure(1, width=7.0, height=3.0)
    ax = axes[0]
    values = [p["weighted_observed"] for p in picks]
    ax.bar(range(len(picks)), values, color="#2b6cb0")
    for i, p in enumerate(picks):
        ax.text(i, values[i], f"+{100 * p['marginal_gain']:.1f} %", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(range(len(picks)), [f"{i + 1}. {p['sensor']}" for i, p in enumerate(picks)], fontsize=7)
    ax.set_ylabel("weighted observed fraction")
    base = report.get("choice_options", {}).get("base") or []
    ax.set_title("greedy choice" + (f" (added to {', '.join(base)})" if base else ""), fontsize=9)
    ax.set_ylim(0, min(1.0, max(values + [0.01]) * 1.2))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def frustum_lines(sensor: AnySensorSetup, T_base_sensor: npt.ArrayLike) -> list[F64]:
    """Line strips (each (N, 3) in B [m]) outlining a sensor's field of view up to FRUSTUM_LENGTH."""
    T = np.asarray(T_base_sensor, float)
    length = min(FRUSTUM_LENGTH, sensor.range_max)
    origin = T[:3, 3]

    def to_base(p: F64) -> F64:
        mapped: F64 = p @ T[:3, :3].T + origin
        return mapped

    from closerange.setup import DepthCameraSetup, LaserScannerSetup

    if isinstance(sensor, DepthCameraSetup):  # sensor.kind == "depth_camera"
        rays: list[F64] = []
        for u, v in ((0, 0), (sensor.width - 1, 0), (sensor.width - 1, sensor.height - 1), (0, sensor.height - 1)):
            ray = np.array([(u - sensor.cx) / sensor.fx, (v - sensor.cy) / sensor.fy, 1.0])
            rays.append(ray / np.linalg.norm(ray) * length)
        corners = to_base(np.array(rays))
        strips = [np.stack([origin, c]) for c in corners]
        strips.append(np.vstack([corners, corners[:1]]))
        return strips
    elevations: tuple[float, ...]
    if isinstance(sensor, LaserScannerSetup):
        a0, a1, elevations = sensor.angle_min_rad, sensor.angle_max_rad, (0.0,)
    else:
        a0, a1 = sensor.azimuth_min_rad, sensor.azimuth_max_rad
        elevations = (sensor.elevation_min_rad, sensor.elevation_max_rad)
    strips = []
    for e in elevations:
        angles = np.linspace(a0, a1, max(2, int(math.degrees(a1 - a0) / 5) + 1))
        arc = (
            np.stack([np.cos(angles) * np.cos(e), np.sin(angles) * np.cos(e), np.full_like(angles, np.sin(e))], 1)
            * length
        )
        arc = to_base(arc)
        strips.append(np.vstack([origin, arc, origin]))
    return strips


def blind_spot_picture(
    set_name: str, title: str, spot: Spot, sensors: Sequence[AnySensorSetup], resolution: float, path: Path
) -> Path:
    """The robot at the spot's frame, the set's frusta (grey lines) and the spot's voxels (red)."""
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    from closerange.viz import FrameView
    from closerange.viz.figures import _robot_polygons, voxel_faces

    frame = FrameView(
        frame=spot["frame"],
        stamp=spot["stamp"],
        robot_meshes=spot["robot_meshes"],
        link_names=spot["link_names"],
        resolution=resolution,
    )
    fig = Figure(figsize=(8, 6), dpi=110)
    ax: Axes3D = fig.add_axes((0, 0, 1, 0.9), projection="3d", computed_zorder=False)  # mplot3d is untyped
    ax.set_proj_type("ortho")
    ax.view_init(elev=26, azim=40)
    tris, colours = _robot_polygons(frame)
    quads, _ = voxel_faces(spot["centres"], resolution)
    polygons = list(tris) + list(quads)
    faces = np.concatenate([colours, np.tile((0.86, 0.1, 0.1, 0.3), (len(quads), 1))])
    ax.add_collection3d(Poly3DCollection(polygons, facecolors=faces, edgecolors=faces, linewidths=0.2), autolim=False)
    lines = []
    for sensor in sensors:
        T = spot["sensor_poses"].get(sensor.name)
        if T is not None:
            for strip in frustum_lines(sensor, T):
                lines += [strip[i : i + 2] for i in range(len(strip) - 1)]
    if lines:
        ax.add_collection3d(Line3DCollection(lines, colors=[(0.3, 0.3, 0.3, 0.8)], linewidths=0.7), autolim=False)
    pts = [spot["centres"]] + [v for v, _ in spot["robot_meshes"] if len(v)]
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0) - 0.2, allp.max(axis=0) + 0.2
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    c = spot["centroid"]
    fig.suptitle(
        f"{set_name}: {title} — {spot['voxels']} voxels at ({c[0]:.2f}, {c[1]:.2f}, {c[2]:.2f}) m, "
        f"{spot['nearest_distance']:.2f} m from the robot\nframe {spot['frame']}, t = {spot['stamp']:.2f} s",
        fontsize=9,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    with np.errstate(over="ignore", invalid="ignore"):
        fig.savefig(path)
    return path


def blind_spot_recording(
    drawn: Sequence[tuple[str, str, Spot]], sensors: Mapping[str, AnySensorSetup], resolution: float, path: Path
) -> Path:
    """The drawn blind spots in a Rerun recording: per spot a step of the `blind_spot` sequence with
    sets/<set>/robot/<link> meshes, sets/<set>/frusta/<sensor> lines, sets/<set>/blind_spot voxels."""
    import hashlib
    import uuid

    import rerun as rr

    # The recording's id from what it shows (sets, spots, frames), not a random one: the same run writes the same
    # store id. What still differs between runs is what Rerun stamps itself (its chunk and row ids hold the time).
    shown = "\n".join(f"{s}|{t}|{spot['voxels']}|{spot['frame']}|{spot['scene']}" for s, t, spot in drawn)
    recording_id = uuid.UUID(bytes=hashlib.blake2b(shown.encode(), digest_size=16).digest())
    rec = rr.RecordingStream("closerange_coverage", recording_id=recording_id, send_properties=False)
    rec.set_log_time_enabled(False)
    rec.save(path)
    try:
        rec.log("sets", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        half = resolution / 2
        for step, (set_name, title, spot) in enumerate(drawn):
            rec.set_time("blind_spot", sequence=step)
            root = f"sets/{_safe(set_name)}"
            for name, (vertices, faces) in zip(spot["link_names"], spot["robot_meshes"]):
                if len(faces):
                    rec.log(
                        f"{root}/robot/{_safe(name)}",
                        rr.Mesh3D(
                            vertex_positions=np.asarray(vertices, np.float32),
                            triangle_indices=np.asarray(faces, np.uint32),
                            albedo_factor=(150, 170, 210),
                        ),
                    )
            for name, T in spot["sensor_poses"].items():
                if name in sensors:
                    rec.log(
                        f"{root}/frusta/{_safe(name)}",
                        rr.LineStrips3D(
                            [s.astype(np.float32) for s in frustum_lines(sensors[name], T)], colors=[(90, 90, 90)]
                        ),
                    )
            rec.log(
                f"{root}/blind_spot",
                rr.Boxes3D(
                    centers=np.asarray(spot["centres"], np.float32),
                    half_sizes=[(half, half, half)],
                    colors=[(220, 30, 30, 140)],
                    fill_mode="solid",
                ),
            )
            rec.log(
                f"{root}/label",
                rr.TextLog(
                    f"{set_name}: {title}, {spot['voxels']} voxels, frame {spot['frame']} (t = {spot['stamp']:.2f} s)"
                ),
            )
        rec.flush()
    finally:
        rec.disconnect()
    return path

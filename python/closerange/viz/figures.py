"""Figure 7-like snapshots (paper §5) and the distance plot, drawn with matplotlib (Agg, no display).

A snapshot shows the robot (grey/blue, lightly shaded), the obstacle voxels of O(t) as cubes of
the resolution — red where they hold a measured obstacle point, transparent where they are
only occluded — and the minimum-distance line in yellow, from a fixed camera at the robot's
left front with equal axis scaling, over a floor grid. All polygons of a snapshot go into one
Poly3DCollection so that matplotlib's depth sort orders robot and voxels correctly; only voxel
faces between a cell and an empty neighbour of its class are drawn, and for the opaque
measured cubes only the faces turned to the camera.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from closerange.errors import CloserangeError
from closerange.viz import FrameView

if TYPE_CHECKING:
    from mpl_toolkits.mplot3d import Axes3D

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]


@dataclass(frozen=True)
class FigureConfig:
    """How snapshots look. Sizes in pixels at `dpi`; angles in degrees."""

    width_px: int = 960  #!< snapshot width; 960 × 720 reads well on a slide
    height_px: int = 720  #!< snapshot height
    dpi: int = 120  #!< fonts scale with it
    elevation_deg: float = 26.0  #!< camera above the floor plane
    azimuth_deg: float = 40.0  #!< camera about z from B's x axis: 0 < az < 90 is the left front
    floor_z: float = 0.0  #!< floor plane height in B [m]
    grid_step: float = 0.5  #!< floor grid spacing [m]
    margin: float = 0.15  #!< space kept around the drawn content [m]
    background: str = "#2a2c30"  #!< dark, as in rviz: red and yellow stand out on it


#: Colours (RGBA, 0..1).
ROBOT_COLOURS = ((0.56, 0.58, 0.62), (0.58, 0.68, 0.84), (0.78, 0.80, 0.84))
MEASURED_FACE = (0.86, 0.07, 0.06, 1.0)
MEASURED_EDGE = (0.40, 0.02, 0.02, 1.0)
OCCLUDED_FACE = (0.98, 0.50, 0.42, 0.10)
OCCLUDED_EDGE = (1.00, 0.62, 0.55, 0.38)
LINE_COLOUR = (1.0, 0.86, 0.0)
FLOOR_COLOUR = (0.75, 0.77, 0.80, 0.35)

#: Light direction in B (from above, front left), for the faces' shading.
_LIGHT = np.array([0.45, 0.55, 1.0]) / np.linalg.norm([0.45, 0.55, 1.0])

# Voxel faces: outward normal and the four corners (unit cube offsets), counter-clockwise
# seen from outside.
_FACE_NORMALS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
_FACE_CORNERS = np.array(
    [
        [[1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 0, 1]],
        [[0, 0, 0], [0, 0, 1], [0, 1, 1], [0, 1, 0]],
        [[0, 1, 0], [0, 1, 1], [1, 1, 1], [1, 1, 0]],
        [[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]],
        [[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
        [[0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]],
    ],
    dtype=np.float64,
)


def _eye_direction(config: FigureConfig) -> F64:
    """Unit vector from the scene towards the (orthographic) camera."""
    el, az = math.radians(config.elevation_deg), math.radians(config.azimuth_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def _cell_keys(cells: I64) -> I64:
    """(N, 3) int64 cell indices → (N,) int64 keys, unique for |k| < 2^20."""
    shifted = cells + (1 << 20)
    keys: I64 = (shifted[:, 0] << 42) | (shifted[:, 1] << 21) | shifted[:, 2]
    return keys


def voxel_faces(centres: F64, resolution: float, facing: F64 | None = None) -> tuple[F64, I64]:
    """The outer faces of a set of voxels.

    centres : (N, 3) float64 [m], voxel centres on the lattice of edge `resolution` [m].
    facing : (3,) direction towards the camera; when given, faces turned away are dropped.
    Returns quads (Q, 4, 3) float64 [m] and the face's direction index (Q,) into
    _FACE_NORMALS. A face is kept when the neighbouring cell across it is not in the set.
    """
    if len(centres) == 0:
        return np.zeros((0, 4, 3)), np.zeros(0, np.int64)
    cells = np.floor(centres / resolution).astype(np.int64)
    cells = np.unique(cells, axis=0)
    keys = _cell_keys(cells)
    quads: list[F64] = []
    directions: list[I64] = []
    for d, normal in enumerate(_FACE_NORMALS):
        if facing is not None and normal @ facing <= 0:
            continue
        exposed = ~np.isin(_cell_keys(cells + normal), keys)
        base = cells[exposed].astype(np.float64)
        quads.append((base[:, None, :] + _FACE_CORNERS[d][None]) * resolution)
        directions.append(np.full(len(base), d))
    return np.concatenate(quads), np.concatenate(directions)


def _shade(rgb: Sequence[float], normals: F64, alpha: float = 1.0) -> F64:
    """Per-face RGBA (N, 4): `rgb` dimmed by a light Lambert term of the (N, 3) unit normals."""
    intensity = 0.55 + 0.45 * np.abs(normals @ _LIGHT)
    colours = np.empty((len(normals), 4))
    colours[:, :3] = np.clip(np.asarray(rgb[:3])[None] * intensity[:, None], 0, 1)
    colours[:, 3] = alpha
    return colours


def _robot_polygons(frame: FrameView) -> tuple[F64, F64]:
    """Robot triangles (T, 3, 3) and their colours (T, 4), one tone per link."""
    triangles: list[F64] = []
    colours: list[F64] = []
    for index, (vertices, faces) in enumerate(frame.robot_meshes):
        if len(faces) == 0:
            continue
        tris = vertices[faces]
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
        tone = ROBOT_COLOURS[0] if index == 0 else ROBOT_COLOURS[1 + (index - 1) % 2]
        triangles.append(tris)
        colours.append(_shade(tone, normals))
    if not triangles:
        return np.zeros((0, 3, 3)), np.zeros((0, 4))
    return np.concatenate(triangles), np.concatenate(colours)


def view_box(frames: Iterable[FrameView], config: FigureConfig = FigureConfig()) -> F64:
    """(2, 3) [min, max] in B [m] holding every drawn thing of `frames` and the floor."""
    lows, highs = [], []
    for frame in frames:
        half = frame.resolution / 2
        for vertices, _ in frame.robot_meshes:
            if len(vertices):
                lows.append(vertices.min(axis=0))
                highs.append(vertices.max(axis=0))
        for centres in (frame.measured_centres, frame.occluded_centres):
            if len(centres):
                lows.append(centres.min(axis=0) - half)
                highs.append(centres.max(axis=0) + half)
        for point in (frame.robot_point, frame.obstacle_point):
            if point is not None:
                lows.append(point)
                highs.append(point)
    if not lows:
        return np.array([[-1.0, -1.0, config.floor_z], [1.0, 1.0, config.floor_z + 1.0]])
    low = np.min(lows, axis=0) - config.margin
    high = np.max(highs, axis=0) + config.margin
    low[2] = min(low[2], config.floor_z)
    high[2] = max(high[2], low[2] + 0.5)
    return np.stack([low, high])


def _title(frame: FrameView) -> str:
    head = f"frame {frame.frame}    t = {frame.stamp:.2f} s"
    if frame.min_distance is None:
        tail = "no obstacle in the close range"
    else:
        tail = f"min distance {frame.min_distance:.2f} m"
        if frame.min_distance_bound is not None:
            tail += f" (bound {frame.min_distance_bound:.2f} m)"
    if frame.speed_factor is not None:
        tail += f"    speed {frame.speed_factor:.0%}"
    return f"{head}\n{tail}"


def render_snapshot(
    frame: FrameView, path: str | Path, box: npt.ArrayLike | None = None, config: FigureConfig = FigureConfig()
) -> Path:
    """Draws one Figure 7-like snapshot of `frame` into the PNG `path`.

    box : (2, 3) [min, max] in B [m] shown (the same for a whole sequence); default: the
    frame's own content (view_box).
    """
    import matplotlib.patheffects as path_effects
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    path = Path(path)
    box = view_box([frame], config) if box is None else np.asarray(box, dtype=np.float64)
    eye = _eye_direction(config)
    fig = Figure(figsize=(config.width_px / config.dpi, config.height_px / config.dpi), dpi=config.dpi)
    fig.patch.set_facecolor(config.background)
    ax: Axes3D = fig.add_axes((0.0, 0.0, 1.0, 0.9), projection="3d", computed_zorder=False)  # mplot3d is untyped
    ax.set_facecolor(config.background)
    ax.set_proj_type("ortho")
    ax.view_init(elev=config.elevation_deg, azim=config.azimuth_deg)
    extent = box[1] - box[0]
    ax.set_xlim(box[0, 0], box[1, 0])
    ax.set_ylim(box[0, 1], box[1, 1])
    ax.set_zlim(box[0, 2], box[1, 2])
    ax.set_box_aspect(tuple(extent), zoom=1.25)
    ax.set_axis_off()

    # Floor grid: lines every grid_step inside the box, at the floor height.
    step = config.grid_step
    xs = np.arange(math.ceil(box[0, 0] / step), math.floor(box[1, 0] / step) + 1) * step
    ys = np.arange(math.ceil(box[0, 1] / step), math.floor(box[1, 1] / step) + 1) * step
    z = config.floor_z
    segments = [[(x, box[0, 1], z), (x, box[1, 1], z)] for x in xs]
    segments += [[(box[0, 0], y, z), (box[1, 0], y, z)] for y in ys]
    ax.add_collection3d(Line3DCollection(segments, colors=[FLOOR_COLOUR], linewidths=0.6, zorder=1))

    # Robot, measured and occluded voxels in one collection (one depth sort).
    robot_tris, robot_colours = _robot_polygons(frame)
    measured_quads, measured_dirs = voxel_faces(frame.measured_centres, frame.resolution, facing=eye)
    occluded_quads, occluded_dirs = voxel_faces(frame.occluded_centres, frame.resolution)
    polygons = list(robot_tris) + list(measured_quads) + list(occluded_quads)
    if polygons:
        faces = np.concatenate(
            [
                robot_colours,
                _shade(MEASURED_FACE, _FACE_NORMALS[measured_dirs].astype(float)),
                np.tile(OCCLUDED_FACE, (len(occluded_quads), 1)),
            ]
        )
        edges = np.concatenate(
            [
                robot_colours,
                np.tile(MEASURED_EDGE, (len(measured_quads), 1)),
                np.tile(OCCLUDED_EDGE, (len(occluded_quads), 1)),
            ]
        )
        widths = np.concatenate(
            [
                np.full(len(robot_tris), 0.2),
                np.full(len(measured_quads), 0.5),
                np.full(len(occluded_quads), 0.4),
            ]
        )
        ax.add_collection3d(Poly3DCollection(polygons, facecolors=faces, edgecolors=edges, linewidths=widths, zorder=2))

    if frame.robot_point is not None and frame.obstacle_point is not None:  # frame.has_distance_line
        ends = np.stack([frame.robot_point, frame.obstacle_point])
        outline = [path_effects.Stroke(linewidth=6.5, foreground=(0, 0, 0, 0.7)), path_effects.Normal()]
        ax.plot(
            ends[:, 0],
            ends[:, 1],
            ends[:, 2],
            color=LINE_COLOUR,
            linewidth=4.0,
            solid_capstyle="round",
            zorder=3,
            path_effects=outline,
        )
        ax.scatter(
            ends[:, 0],
            ends[:, 1],
            ends[:, 2],
            color=LINE_COLOUR,
            s=28,
            edgecolors="black",
            linewidths=0.6,
            depthshade=False,
            zorder=4,
        )

    fig.suptitle(_title(frame), color="white", fontsize=11, y=0.975, linespacing=1.4)
    handles = [
        Patch(facecolor=ROBOT_COLOURS[1], label="robot"),
        Patch(facecolor=MEASURED_FACE, edgecolor=MEASURED_EDGE, label="measured obstacle voxels"),
        Patch(facecolor=OCCLUDED_FACE[:3] + (0.3,), edgecolor=OCCLUDED_EDGE, label="occluded voxels"),
        Line2D([], [], color=LINE_COLOUR, linewidth=3, label="minimum distance"),
    ]
    legend = fig.legend(
        handles=handles, loc="lower left", fontsize=8, frameon=False, labelcolor="white", bbox_to_anchor=(0.01, 0.01)
    )
    legend.set_zorder(10)
    fig.text(
        0.99,
        0.015,
        f"voxels {frame.resolution * 100:.0f} cm, grid {step:g} m",
        color=(0.8, 0.8, 0.8),
        fontsize=8,
        ha="right",
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    # mplot3d's projection of far-off clipped geometry can overflow float64 in a dot product
    # (a harmless RuntimeWarning inside matplotlib; the pixels are checked by the tests).
    with np.errstate(over="ignore", invalid="ignore"):
        fig.savefig(path, facecolor=fig.get_facecolor())
    return path


def _pick(count: int, total: int) -> list[int]:
    """`count` indices spread evenly over range(total), first and last included."""
    if total <= count:
        return list(range(total))
    return sorted(set(np.linspace(0, total - 1, count).round().astype(int).tolist()))


def figure7_sequence(
    frames: Sequence[FrameView], out_dir: str | Path, count: int = 6, config: FigureConfig = FigureConfig()
) -> list[Path]:
    """A Figure 7-like snapshot sequence (paper §5) as PNGs in `out_dir`.

    Picks `count` frames spread evenly over `frames` (all of them when fewer), draws each
    as out_dir/figure7_NNNNNN.png (NNNNNN = frame number) in one common view box, and puts
    the sequence side by side in out_dir/figure7_grid.png (3 columns: 2 × 3 for six).
    Returns the snapshot paths in order, then the grid's path last.
    """
    if count < 1:
        raise CloserangeError(f"figure7_sequence: count must be >= 1, got {count}")
    if not frames:
        raise CloserangeError("figure7_sequence: no frames to draw")
    out_dir = Path(out_dir)
    chosen = [frames[i] for i in _pick(count, len(frames))]
    box = view_box(chosen, config)
    paths = [render_snapshot(frame, out_dir / f"figure7_{frame.frame:06d}.png", box, config) for frame in chosen]
    paths.append(_grid(paths, out_dir / "figure7_grid.png", config))
    return paths


def _grid(images: Sequence[Path], path: Path, config: FigureConfig) -> Path:
    """The snapshot PNGs `images` side by side, 3 columns, each at half size."""
    from matplotlib.figure import Figure
    from matplotlib.image import imread

    columns = min(3, len(images))
    rows = math.ceil(len(images) / columns)
    width = columns * config.width_px / 2
    height = rows * config.height_px / 2
    fig = Figure(figsize=(width / config.dpi, height / config.dpi), dpi=config.dpi)
    fig.patch.set_facecolor(config.background)
    for index, image_path in enumerate(images):
        row, column = divmod(index, columns)
        ax = fig.add_axes((column / columns, 1 - (row + 1) / rows, 1 / columns, 1 / rows))
        ax.imshow(imread(image_path), interpolation="antialiased")
        ax.set_axis_off()
    # mplot3d's projection of far-off clipped geometry can overflow float64 in a dot product
    # (a harmless RuntimeWarning inside matplotlib; the pixels are checked by the tests).
    with np.errstate(over="ignore", invalid="ignore"):
        fig.savefig(path, facecolor=fig.get_facecolor())
    return path


def _series(records: Sequence[Mapping[str, Any]], key: str, required: bool = True) -> F64:
    values = []
    for index, record in enumerate(records):
        if key not in record:
            if required:
                raise CloserangeError(f"distance_plot: record {index} has no key {key!r}")
            values.append(np.nan)
            continue
        value = record[key]
        try:
            values.append(np.nan if value is None else float(value))
        except (TypeError, ValueError):
            raise CloserangeError(
                f"distance_plot: record {index} key {key!r}: expected a number or null, got {value!r}"
            ) from None
    return np.array(values, dtype=np.float64)


def distance_plot(
    records: Sequence[Mapping[str, Any]], out_path: str | Path, config: FigureConfig = FigureConfig()
) -> Path:
    """Minimum distance, its lower bound and the speed factor over time, as a PNG.

    records : dicts with keys stamp [s], min_distance [m], min_distance_bound [m],
        speed_factor [0..1] (results.jsonl lines serve); None values become gaps; optional
        protective_distance, min_distance_now and min_distance_unseen_bound [m] are drawn too, and
        with data_age ({sensor: s}) a panel below shows each sensor's data age. Time is shown from
        the first record's stamp.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    if not records:
        raise CloserangeError("distance_plot: no records to plot")
    stamps = _series(records, "stamp")
    if np.isnan(stamps).any():
        raise CloserangeError("distance_plot: every record needs a stamp")
    time = stamps - stamps[0]
    distance = _series(records, "min_distance")
    bound = _series(records, "min_distance_bound")
    speed = _series(records, "speed_factor")
    protective = _series(records, "protective_distance", required=False)
    now = _series(records, "min_distance_now", required=False)
    unseen = _series(records, "min_distance_unseen_bound", required=False)
    ages: dict[str, F64] = {}
    for index, record in enumerate(records):
        for name, age in (record.get("data_age") or {}).items():
            ages.setdefault(name, np.full(len(records), np.nan))[index] = np.nan if age is None else float(age)

    fig = Figure(figsize=(config.width_px / config.dpi, config.width_px / 2 / config.dpi), dpi=config.dpi)
    ax = fig.add_axes((0.09, 0.40, 0.80, 0.52) if ages else (0.09, 0.14, 0.80, 0.76))
    ax.plot(
        time,
        distance,
        color="#d98c00",
        linewidth=2.0,
        marker="o" if len(time) < 40 else None,
        markersize=3,
        label="minimum distance",
    )
    ax.plot(time, bound, color="#7a4b00", linewidth=1.4, linestyle="--", label="lower bound")
    handles = [
        Line2D([], [], color="#d98c00", linewidth=2.0, label="minimum distance"),
        Line2D([], [], color="#7a4b00", linewidth=1.4, linestyle="--", label="lower bound (guaranteed)"),
    ]
    if not np.isnan(protective).all():
        ax.plot(time, protective, color="#b03030", linewidth=1.2, linestyle=":")
        handles.append(
            Line2D([], [], color="#b03030", linewidth=1.2, linestyle=":", label="protective separation distance")
        )
    if not np.isnan(now).all():
        ax.plot(time, now, color="#2e8b3e", linewidth=1.4)
        handles.append(Line2D([], [], color="#2e8b3e", linewidth=1.4, label="now: bound − data-age margin"))
    if not np.isnan(unseen).all():
        ax.plot(time, unseen, color="#8a4fbf", linewidth=1.2, linestyle="-.")
        handles.append(
            Line2D([], [], color="#8a4fbf", linewidth=1.2, linestyle="-.", label="to unseen space (O ∪ unknown)")
        )
    if not ages:
        ax.set_xlabel("time since first frame [s]")
    ax.set_ylabel("distance [m]")
    finite = np.concatenate(
        [distance[np.isfinite(distance)], bound[np.isfinite(bound)], protective[np.isfinite(protective)]]
    )
    ax.set_ylim(0.0, max(0.5, float(finite.max()) * 1.1) if finite.size else 1.0)
    ax.grid(True, alpha=0.3)
    speed_ax = ax.twinx()
    speed_ax.plot(time, speed, color="#2a7ab0", linewidth=1.6, drawstyle="steps-post")
    speed_ax.set_ylim(0.0, 1.05)
    speed_ax.set_ylabel("speed factor", color="#2a7ab0")
    speed_ax.tick_params(axis="y", colors="#2a7ab0")
    handles.append(Line2D([], [], color="#2a7ab0", linewidth=1.6, label="speed factor (right axis)"))
    ax.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.85)
    if len(time) > 1:
        ax.set_xlim(time[0], time[-1])
    ax.set_title("Minimum distance between robot and obstacle octree", fontsize=11)
    if ages:
        age_ax = fig.add_axes((0.09, 0.10, 0.80, 0.22), sharex=ax)
        for k, (name, values) in enumerate(sorted(ages.items())):
            age_ax.plot(time, 1000.0 * values, linewidth=1.0, color=f"C{k}", label=name)
        age_ax.set_ylabel("data age [ms]", fontsize=8)
        age_ax.set_xlabel("time since first frame [s]")
        age_ax.tick_params(labelsize=7)
        age_ax.grid(True, alpha=0.3)
        age_ax.legend(loc="upper right", fontsize=6, ncol=min(4, len(ages)), framealpha=0.85)
        ax.tick_params(labelbottom=False)
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path)
    return out_path

"""Sensor placement evaluation (SPEC §3.3 `closerange coverage`, paper §3): how much of the close
range C(t) a set of sensors observes over a run, per set and per sensor, where its largest blind
spots are, and — from a file of candidate mounts — a ranking of sets and a greedy choice of k sensors.

    report = coverage("setup.yaml", scenes=["cell.yaml"], candidates="mounts.yaml", k=2, out="out/cov")

Definitions (the contract of coverage.json; docs/coverage.md documents every field)
----------------------------------------------------------------------------------
Per fused frame t (the frames `closerange run` fuses: one per distinct stamp), with C(t) the
reachable voxels, and for each sensor i that has a frame and is not stale its sets P_i, O_i, R_i, F_i
(SPEC §1.5, the pipeline's own, from the same self-filtered rays):
- observed by i: C(t) ∩ (P_i ∪ O_i ∪ F_i); observed: by at least one sensor; observed_2plus: by two
  or more; robot_hidden: in some R_i ∩ C(t) and observed by none; unknown: C(t) not observed.
  (observed = O(t) ∪ F(t) of the fusion, so |observed| = obstacle_voxels + free_voxels of results.jsonl.)
- Fractions over the run: Σ_t |class ∩ C(t)| / Σ_t |C(t)|; `weighted` the same with each voxel
  weighted by w = 1 / (1 + d / 0.5 m), d the distance from its centre to the robot's collision
  surface at that frame (`_RobotDistance`: exact distances to the collision meshes, a moving link's reused while
  it moves little: w within a factor 1 ± DISTANCE_TOLERANCE of the exact value).
- per sensor: `observed` (by it) and `unique` (by it and no other), over Σ|C(t)|.
- blind spots: 6-connected components of the unknown voxels of a frame, the largest first, one per
  place (a component whose centroid lies within `BLIND_SPOT_MERGE` of a larger one's is the same spot);
  near_blind_spots the same for the unknown voxels within BLIND_SPOT_NEAR of the robot's surface.

Work: jobs are (sensor set × scene) — or the one bag — run in parallel processes
(concurrent.futures, `workers`), or on Dask `distributed` (`scheduler`: an address, or "local" for a
LocalCluster). A scene is simulated once per sensor (the geometry once per stamp, each sensor of the
union of all sets rendered once; renders are shared through files in DIR, and a worker that cannot
see them renders its own, identically). Results are combined in job order: they do not depend on the
number of workers or on the order in which jobs finish.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np

from closerange.errors import CloserangeError

if TYPE_CHECKING:
    from closerange import _core, bags
    from closerange.monitor import FrameResult, Monitor
    from closerange.setup import AnySensorSetup, Setup
    from closerange.sim.scene import Scene
    from closerange.sim.simulator import SimulatedSensor, Simulator

#: A job, its summary and coverage.json's objects: plain (picklable, JSON-ready) dicts.
JSONDict: TypeAlias = dict[str, Any]

__all__ = [
    "BLIND_SPOTS",
    "WEIGHT_LENGTH",
    "Candidates",
    "coverage",
    "evaluate_bag",
    "evaluate_scene",
    "load_candidates",
]

WEIGHT_LENGTH = 0.5  #: [m] w = 1 / (1 + d / WEIGHT_LENGTH) (SPEC §3.3)
DISTANCE_TOLERANCE = 0.01  #: d within this · (WEIGHT_LENGTH + d) of the exact distance: weights within 1 ± this
BLIND_SPOTS = 10  #: blind spots reported per set
BLIND_SPOTS_PER_FRAME = 3  #: components of a frame considered
BLIND_SPOT_MERGE = 0.5  #: [m] centroids this close are one place
BLIND_SPOT_NEAR = 0.5  #: [m] near_blind_spots: unknown voxels at most this far from the robot
SETUP_SET = "setup"  #: name of the set of the setup's own sensors
CLASSES = ("observed", "observed_2plus", "robot_hidden")


# ---------------------------------------------------------------------------------------------
# Candidate file


@dataclasses.dataclass(frozen=True)
class Candidates:
    """A parsed candidate file (docs/coverage.md): candidate sensors (full sensor setups), whole sets
    of sensor names, and the greedy choice's options."""

    path: Path
    sensors: tuple[AnySensorSetup, ...]  #: candidate mounts, closerange.setup sensor setups
    sets: tuple[tuple[str, tuple[str, ...]], ...]  #: ((name, (sensor names…)), …) in file order
    k: int | None  #: sensors to choose greedily (None: no choice unless -k)
    base: tuple[str, ...]  #: sensor names always present in the choice
    pool: tuple[str, ...]  #: sensor names the choice picks from (default: every candidate sensor)


def load_candidates(path: str | os.PathLike[str], setup: Setup, link_names: Sequence[str] | None = None) -> Candidates:
    """Reads and checks a candidate file against `setup`; CloserangeError (one line naming the file
    and key) on any problem. `link_names`: the robot's links, to check each mount's `frame`."""
    import yaml

    from closerange import setup as setup_io

    source = os.fspath(path)
    file_path = Path(source)
    try:
        text = file_path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CloserangeError(f"{source}: candidate file not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise CloserangeError(
            f"{source}: cannot read candidate file ({getattr(err, 'strerror', None) or err})"
        ) from None
    try:
        data = yaml.load(text, Loader=setup_io._StrictLoader)  # duplicate keys are errors, as in setups
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise CloserangeError(f"{source}: not valid YAML{where}: {getattr(err, 'problem', None) or err}") from None
    except CloserangeError as err:
        raise CloserangeError(f"{source}: {err}") from None

    def fail(key: str, rule: str) -> None:
        raise CloserangeError(f"{source}: {key}: {rule}" if key else f"{source}: {rule}")

    if not isinstance(data, dict):
        fail("", "expected a mapping with sensors, sets and/or choose")
    for key in data:
        if key not in ("sensors", "sets", "choose"):
            fail(str(key), "unknown key (allowed: sensors, sets, choose)")
    parser = setup_io._Parser(source, file_path.parent)
    known = {s.name: s for s in setup.sensors}
    topics = {s.topic: s.name for s in setup.sensors}
    sensors = []
    raw_sensors = data.get("sensors") or []
    if not isinstance(raw_sensors, list):
        fail("sensors", "must be a list of sensors")
    for i, item in enumerate(raw_sensors):
        key = f"sensors[{i}]"
        if not isinstance(item, dict):
            fail(key, "must be a mapping (a sensor as in the setup's sensors, or {like: NAME, ...})")
        item = dict(item)
        if "like" in item:
            like = item.pop("like")
            template = known.get(like) if isinstance(like, str) else None
            if template is None:
                fail(
                    f"{key}.like",
                    f"no sensor {like!r} in the setup or earlier in the file (sensors: {', '.join(known)})",
                )
            inherited = {k: v for k, v in _sensor_mapping(template).items() if k not in ("name", "topic")}
            item = {**inherited, **item}
        if "name" in item and isinstance(item["name"], str) and "topic" not in item:
            item["topic"] = f"/coverage/{item['name']}"
        sensor = parser.sensor(item, key, setup.robot.base_frame)
        if sensor.name in known:
            fail(f"{key}.name", f"sensor {sensor.name!r} exists already (in the setup or earlier in the file)")
        if sensor.topic in topics or sensor.topic == setup.topics.joint_states:
            fail(f"{key}.topic", f"topic {sensor.topic!r} is used already")
        if link_names is not None and sensor.frame not in link_names:
            fail(f"{key}.frame", f"{sensor.frame!r} is not a link of the robot (links: {', '.join(link_names)})")
        known[sensor.name] = sensor
        topics[sensor.topic] = sensor.name
        sensors.append(sensor)

    def names(value: Any, key: str, *, allow_empty: bool = False) -> tuple[str, ...]:
        if not isinstance(value, list) or (not value and not allow_empty):
            fail(key, "must be a list of sensor names" + ("" if allow_empty else " (at least one)"))
        out = []
        for j, name in enumerate(value):
            if not isinstance(name, str) or name not in known:
                fail(f"{key}[{j}]", f"no sensor {name!r} (sensors: {', '.join(known)})")
            if name in out:
                fail(f"{key}[{j}]", f"sensor {name!r} listed twice")
            out.append(name)
        return tuple(out)

    sets = []
    raw_sets = data.get("sets") or []
    if not isinstance(raw_sets, list):
        fail("sets", "must be a list of {name, sensors}")
    seen = {SETUP_SET}
    for i, item in enumerate(raw_sets):
        key = f"sets[{i}]"
        if not isinstance(item, dict):
            fail(key, "must be a mapping {name, sensors}")
        for k in item:
            if k not in ("name", "sensors"):
                fail(f"{key}.{k}", "unknown key (allowed: name, sensors)")
        for k in ("name", "sensors"):
            if k not in item:
                fail(f"{key}.{k}", "required key is missing")
        name = item["name"]
        if not isinstance(name, str) or not name:
            fail(f"{key}.name", "must be a non-empty string")
        if name in seen:
            fail(
                f"{key}.name",
                f"set name {name!r} is used already" + (" (the setup's own set)" if name == SETUP_SET else ""),
            )
        seen.add(name)
        sets.append((name, names(item["sensors"], f"{key}.sensors")))

    base: tuple[str, ...]
    k, base, pool = None, (), tuple(s.name for s in sensors)
    choose = data.get("choose")
    if choose is not None:
        if not isinstance(choose, dict):
            fail("choose", "must be a mapping {k, base, from}")
        for key in choose:
            if key not in ("k", "base", "from"):
                fail(f"choose.{key}", "unknown key (allowed: k, base, from)")
        if "k" in choose:
            k = choose["k"]
            if isinstance(k, bool) or not isinstance(k, int) or k < 1:
                fail("choose.k", f"must be an integer ≥ 1 (got {k!r})")
        if "base" in choose:
            base = names(choose["base"], "choose.base", allow_empty=True)
        if "from" in choose:
            pool = names(choose["from"], "choose.from")
        overlap = [n for n in pool if n in base]
        if overlap:
            fail("choose.from", f"{overlap[0]!r} is also in choose.base")
    return Candidates(file_path.resolve(), tuple(sensors), tuple(sets), k, base, pool)


def _sensor_mapping(sensor: Any) -> JSONDict:
    """A sensor setup back as the mapping of a setup file (for `like:`)."""
    out: dict[str, Any] = {
        "name": sensor.name,
        "type": sensor.kind,
        "frame": sensor.frame,
        "pose": {"xyz": list(sensor.xyz), "rpy": list(sensor.rpy_rad)},
        "range": {"min": sensor.range_min, "max": sensor.range_max},
        "topic": sensor.topic,
        "invalid": sensor.invalid,
        "timeout": sensor.timeout,
        "noise": {"sigma": [sensor.noise.s0, sensor.noise.s1, sensor.noise.s2], "k": sensor.noise.k},
    }
    if sensor.rate is not None:
        out["rate"] = sensor.rate
    if sensor.kind == "depth_camera":
        out.update(
            width=sensor.width,
            height=sensor.height,
            intrinsics={"fx": sensor.fx, "fy": sensor.fy, "cx": sensor.cx, "cy": sensor.cy},
        )
    else:
        deg = math.degrees
        if sensor.kind == "laser_scanner":
            out["angle"] = {
                "min": deg(sensor.angle_min_rad),
                "max": deg(sensor.angle_max_rad),
                "increment": deg(sensor.angle_increment_rad),
            }
        else:
            out["angle"] = {
                "min": deg(sensor.azimuth_min_rad),
                "max": deg(sensor.azimuth_max_rad),
                "increment": deg(sensor.azimuth_increment_rad),
            }
            out["elevation"] = {
                "min": deg(sensor.elevation_min_rad),
                "max": deg(sensor.elevation_max_rad),
                "increment": deg(sensor.elevation_increment_rad),
            }
    return out


# ---------------------------------------------------------------------------------------------
# Robot surface distance


def _cell_centres(lattice: _core.Lattice, flat: np.ndarray) -> np.ndarray:
    """(N, 3) centres [m] in B of flat (nz, ny, nx) lattice indices."""
    nx, ny = (int(v) for v in lattice.dims[:2])
    flat = np.asarray(flat, np.int64)
    cells = np.stack([flat % nx, (flat // nx) % ny, flat // (nx * ny)], axis=1) + np.asarray(lattice.min_cell, np.int64)
    return (cells + 0.5) * float(lattice.resolution)


class _RobotDistance:
    """d(voxel centre, robot collision surface) per frame (coverage::RobotDistance in C++): exact distances to the
    links' collision meshes through a bounding-box hierarchy of each link's triangles in its own frame, built once —
    for the links that never moved in B (the platform's) once per cell, for the moving ones (the arm) searched
    again once they moved more than DISTANCE_TOLERANCE · (WEIGHT_LENGTH + d) since a cell's last search (by the
    largest displacement of a vertex, which bounds every surface point's). d is thus within that of the exact
    distance, and a weight w = 1 / (1 + d / WEIGHT_LENGTH) within a factor 1 ± DISTANCE_TOLERANCE of the exact one.

    What the engine gives at a frame depends on the frames before it (which cells it searched when) and on nothing
    else: with `shared`, each frame's distances are kept in _SHARED_DISTANCES under a digest of the whole sequence of
    link poses and C(t) so far, and a job of this process that reaches the same sequence — another sensor set of a
    scene, fused at the same stamps — reads them instead of searching. Its engine starts only at its first frame
    not found there, fed first the frames read (so that it reaches the very state an engine of its own would have):
    the same numbers, bit for bit, however the jobs are spread over processes."""

    def __init__(self, monitor: Monitor, tolerance: float | None = None, shared: bool = True) -> None:
        self.tolerance = DISTANCE_TOLERANCE if tolerance is None else tolerance
        self.shared = shared
        self._monitor = monitor
        self._engine: Any = None
        self._digest: bytes | None = None  # of the sequence so far (None until the first frame)
        self._read: list[tuple[np.ndarray, np.ndarray]] = []  # (poses, C(t)'s bits) of the frames read, not searched
        self.searches = 0  # cells whose distance the engine searched (static and moving links)

    def distances(self, result: FrameResult, flat: np.ndarray) -> np.ndarray:
        """(N,) d [m] of the cells `flat` (C(t)'s, `_core.coverage_reach_cells`) at the frame of `result`; frame after
        frame."""
        import hashlib

        from closerange import _core

        flat = np.ascontiguousarray(flat, np.int64)
        poses = np.ascontiguousarray(np.stack([np.asarray(T, np.float64) for T in result.raw.T_base_link]))
        if self.shared:
            h = hashlib.blake2b(digest_size=20)
            if self._digest is None:  # what decides the numbers besides the frames: the lattice, the robot, tolerances
                lattice = self._monitor.lattice
                h.update(np.asarray([self.tolerance, WEIGHT_LENGTH, lattice.resolution], np.float64).tobytes())
                h.update(np.asarray([*lattice.min_cell, *lattice.dims], np.int64).tobytes())
                for vertices, faces in result.robot_meshes():
                    h.update(np.ascontiguousarray(vertices, np.float64).tobytes())
                    h.update(np.ascontiguousarray(faces, np.int64).tobytes() + b"|")
            else:
                h.update(self._digest)
            words = _core.coverage_reach_words(result.raw)  # C(t) as bits: flat's cells, 64 times fewer bytes
            h.update(poses.tobytes() + words.tobytes())
            self._digest = h.digest()
            if self._engine is None:
                known = _SHARED_DISTANCES.get(self._digest)
                if known is not None:
                    self._read.append((poses, words))
                    return known
        if self._engine is None:
            self._engine = _core.CoverageRobotDistance(self._monitor.pipeline, self.tolerance, WEIGHT_LENGTH)
            size = int(self._monitor.lattice.size)
            for read_poses, words in self._read:  # the state an engine of this job's own would be in
                bits = np.unpackbits(words.astype("<u8", copy=False).view(np.uint8), count=size, bitorder="little")
                self._engine.distances_at(read_poses, np.flatnonzero(bits))
            self._read.clear()
        before = self._engine.static_searches + self._engine.moving_searches
        d = np.asarray(self._engine.distances_at(poses, flat))
        self.searches += int(self._engine.static_searches + self._engine.moving_searches - before)
        if self._digest is not None:  # shared
            d.flags.writeable = False
            _SHARED_DISTANCES.add(self._digest, d)
        return d


class _SharedDistances:
    """Robot distances by digest of the sequence of frames (_RobotDistance), for every job of this process: the sets
    of a scene fused at the same stamps see the same poses and C(t) (the weights never depend on the sensors), so a
    later set searches nothing. At most `limit` bytes, the oldest dropped first."""

    def __init__(self, limit: int = 512 << 20) -> None:
        self.limit = limit
        self.bytes = 0
        self._frames: dict[bytes, np.ndarray] = {}

    def get(self, digest: bytes) -> np.ndarray | None:
        return self._frames.get(digest)

    def add(self, digest: bytes, d: np.ndarray) -> None:
        if digest in self._frames:
            return
        self._frames[digest] = d
        self.bytes += d.nbytes
        while self.bytes > self.limit and self._frames:
            self.bytes -= self._frames.pop(next(iter(self._frames))).nbytes

    def clear(self) -> None:
        self._frames.clear()
        self.bytes = 0


_SHARED_DISTANCES = _SharedDistances()


# ---------------------------------------------------------------------------------------------
# Per-frame accounting


class _BlindSpots:
    """The `limit` largest blind spots, one per place (centroids within BLIND_SPOT_MERGE)."""

    def __init__(self, limit: int = BLIND_SPOTS) -> None:
        self.limit = limit
        self.spots: list[JSONDict] = []

    def would_keep(self, voxels: int, centroid: np.ndarray) -> bool:
        """Whether a spot would be listed; when not but its place is, that place counts one more frame."""
        for spot in self.spots:
            if np.linalg.norm(spot["centroid"] - centroid) < BLIND_SPOT_MERGE:
                if voxels > spot["voxels"]:
                    return True
                spot["frames_seen"] += 1
                return False
        return len(self.spots) < self.limit or voxels > self.spots[-1]["voxels"]

    def offer(self, spot: JSONDict) -> None:
        """Adds a spot (a dict with voxels, centroid, …), replacing a smaller one at its place."""
        frames_seen = spot.get("frames_seen", 1)
        for i, kept in enumerate(self.spots):
            if np.linalg.norm(kept["centroid"] - spot["centroid"]) < BLIND_SPOT_MERGE:
                if spot["voxels"] > kept["voxels"]:
                    spot = dict(spot, frames_seen=kept["frames_seen"] + frames_seen)
                    self.spots[i] = spot
                else:
                    kept["frames_seen"] += frames_seen
                self._sort()
                return
        self.spots.append(dict(spot, frames_seen=frames_seen))
        self._sort()
        del self.spots[self.limit :]

    def _sort(self) -> None:
        self.spots.sort(key=lambda s: (-s["voxels"], s["scene"], s["frame"]))


class _Accumulator:
    """Counts one set's classes frame by frame (the `on_frame` of run.replay)."""

    RESTRICT_MARGIN = 2  #: [cells] a sensor frame is classified within C(t) dilated by this many cells

    def __init__(self, monitor: Monitor, scene: int, detail: bool, reference: bool = False) -> None:
        self.monitor = monitor
        # reference: classify each sensor frame again (_sensor_masks) instead of reading the pipeline's own
        # sets (FrameResult.sensors_in_reach, Monitor(coverage_sets=True)); the same counts, the test oracle
        self.reference = reference
        self.names = [s.name for s in monitor.setup.sensors]
        self.scene = scene
        self.detail = detail  # blind spots with pictures' data
        self.distance = _RobotDistance(monitor)
        self.size = int(monitor.lattice.size)
        self.sums = dict.fromkeys(("reachable",) + CLASSES, 0)
        self.wsums = dict.fromkeys(("reachable",) + CLASSES, 0.0)
        self.per_sensor = {n: [0, 0, 0.0, 0.0] for n in self.names}  # observed, unique, weighted both
        self.per_frame: dict[str, list[float | None]] = {
            k: []
            for k in ("stamp", "reachable_voxels", "observed", "observed_2plus", "robot_hidden", "weighted_observed")
        }
        self.blind_spots = _BlindSpots()
        self.near_spots = _BlindSpots()
        self.frames = 0
        self._full: dict[int, tuple[tuple[int, bytes], np.ndarray, tuple[np.ndarray, np.ndarray]]] = {}
        self.timings: list[float] = []
        self._frame = (np.zeros(0, np.int64), np.zeros(0))  # this frame's C(t) cells (increasing) and their d

    def _sensor_masks(self, result: FrameResult, i: int, reachable: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Sensor i's P ∪ O ∪ F and R as flat masks, valid on the cells of `reachable` (C(t)).

        The sets of the sensor's frame as FrameResult.sensor_sets computes them (the same _core.classify
        call), restricted to C(t) — dilated by RESTRICT_MARGIN cells when the sensor stood still in B since its last
        classification: a restricted classification is bit for bit the whole box's on its cells
        (classify::Config::restrict_to), and the next fused frames' C(t) mostly lie within the margin, so one
        classification serves them; a frame, a placement or a C(t) beyond the region classifies again."""

        rays = result.sensor_rays(i)
        if rays is None:
            return None
        key = (result._generations[i], rays[2].tobytes())
        cached = self._full.get(i)
        if cached is not None and cached[0] == key and not (reachable & ~cached[1]).any():
            return cached[2]
        from scipy import ndimage

        nx, ny, nz = (int(v) for v in self.monitor.lattice.dims)
        if cached is not None and cached[0][1] == key[1]:  # the sensor stands still in B: the margin pays
            region = ndimage.binary_dilation(reachable.reshape(nz, ny, nx), iterations=self.RESTRICT_MARGIN).ravel()
        else:  # it moves with the platform: its next fused frame needs a classification anyway
            region = reachable
        sets = self.monitor.classify_rays(result, i, rays, restrict_to=region)
        seen = np.asarray(sets.P, bool) | np.asarray(sets.O, bool) | np.asarray(sets.F, bool)
        masks = (seen.ravel(), np.asarray(sets.R, bool).ravel())
        self._full[i] = (key, region, masks)
        return masks

    def __call__(self, frame: int, result: FrameResult) -> None:
        from closerange import _core

        self.timings.append(float(result.timings_ms["total"]))
        flat = _core.coverage_reach_cells(result.raw)  # np.flatnonzero of reachable_mask(), without the box's mask
        n = len(flat)
        d = self.distance.distances(result, flat) if n else np.zeros(0)
        self._frame = (flat, d)  # the blind spots' nearest distances: these cells' d, not searched again
        if self.reference:
            counts, wtotal, wcounts, per_sensor, unknown, near, unknown_d, near_d = self._count(result, flat, d)
        else:  # the pipeline's own sets on the cells of C(t), as the fusion read them, counted in one C++ pass
            ints, sums, present, by_sensor, by_sensor_w, unknown, near, unknown_d, near_d = _core.coverage_account(
                result.raw, d, WEIGHT_LENGTH, BLIND_SPOT_NEAR
            )
            counts = dict(zip(CLASSES, ints[1:].tolist()))
            wtotal, wcounts = float(sums[0]), dict(zip(CLASSES, sums[1:].tolist()))
            per_sensor = [
                (name, *map(int, by_sensor[i]), *map(float, by_sensor_w[i]))
                for i, name in enumerate(self.names)
                if present[i]
            ]
        self.sums["reachable"] += n
        self.wsums["reachable"] += wtotal
        for key in CLASSES:
            self.sums[key] += counts[key]
            self.wsums[key] += wcounts[key]
        for name, seen, alone, wseen, walone in per_sensor:
            acc = self.per_sensor[name]
            acc[0] += seen
            acc[1] += alone
            acc[2] += wseen
            acc[3] += walone
        pf = self.per_frame
        pf["stamp"].append(float(result.stamp))
        pf["reachable_voxels"].append(n)
        for key in CLASSES:
            pf[key].append(counts[key])
        pf["weighted_observed"].append(_ratio(wcounts["observed"], wtotal))
        if len(unknown):
            self._blind_spots(frame, result, unknown, unknown_d, self.blind_spots, self.detail)
            if len(near):
                self._blind_spots(frame, result, near, near_d, self.near_spots, self.detail)
        self.frames += 1

    def _count(self, result: FrameResult, flat: np.ndarray, d: np.ndarray) -> tuple[Any, ...]:
        """The reference path's counting, in numpy, of each sensor frame classified again (_sensor_masks): what
        _core.coverage_account counts in one pass over the pipeline's own sets, bit for bit (its weighted sums
        are numpy's pairwise sums). → (counts, Σw, weighted counts, [(sensor, observed, unique, weighted
        both)], unknown cells, those within BLIND_SPOT_NEAR, the d of both)."""
        n = len(flat)
        stale = set(result.raw.stale_sensors)
        count = np.zeros(n, np.uint8)
        robot = np.zeros(n, bool)
        observed_by: list[tuple[str, np.ndarray]] = []
        reachable = result.reachable_mask().ravel()
        for i, name in enumerate(self.names):
            masks = None if name in stale else self._sensor_masks(result, i, reachable)
            if masks is None:
                continue
            sensor_seen = masks[0][flat]
            count += sensor_seen
            robot |= masks[1][flat]
            observed_by.append((name, sensor_seen))
        w = 1.0 / (1.0 + d / WEIGHT_LENGTH)
        observed = count >= 1
        classes = {"observed": observed, "observed_2plus": count >= 2, "robot_hidden": robot & ~observed}
        counts = {key: int(np.count_nonzero(mask)) for key, mask in classes.items()}
        wcounts = {key: float(w[mask].sum()) for key, mask in classes.items()}
        single = count == 1
        per_sensor = []
        for name, seen in observed_by:
            alone = seen & single
            per_sensor.append(
                (
                    name,
                    int(np.count_nonzero(seen)),
                    int(np.count_nonzero(alone)),
                    float(w[seen].sum()),
                    float(w[alone].sum()),
                )
            )
        unknown, unknown_d = flat[~observed], d[~observed]
        near = unknown_d <= BLIND_SPOT_NEAR
        return counts, float(w.sum()), wcounts, per_sensor, unknown, unknown[near], unknown_d, unknown_d[near]

    def _blind_spots(
        self,
        frame: int,
        result: FrameResult,
        unknown_flat: np.ndarray,
        unknown_d: np.ndarray,
        tracker: _BlindSpots,
        detail: bool,
    ) -> None:
        from closerange import _core

        # 6-connected components of the cells alone (union-find in C++), numbered by their first cell as
        # scipy.ndimage.label numbers them, the largest first (ties: the first), with their centroids (the
        # mean of the cells' centres, summed in index order as numpy sums them); a test compares them
        members, labels, sizes, centroids = _core.coverage_blind_spots(
            unknown_flat, self.monitor.lattice, BLIND_SPOTS_PER_FRAME
        )
        for label, voxels, centroid in zip(labels.tolist(), sizes.tolist(), centroids):
            if not tracker.would_keep(voxels, centroid):
                continue
            inside = members == label
            flat = unknown_flat[inside]
            spot = {
                "scene": self.scene,
                "frame": frame,
                "stamp": float(result.stamp),
                "voxels": voxels,
                "centroid": centroid,
                "nearest_distance": float(unknown_d[inside].min()),
            }
            if detail:
                spot["cells"] = flat  # their centres once the run is over, for the spots still listed
                spot["robot_meshes"] = [(np.asarray(v), np.asarray(f)) for v, f in result.robot_meshes()]
                spot["link_names"] = list(result.link_names)
                poses = _core.coverage_sensor_poses(result.raw)  # sensor_rays' poses, without the images
                spot["sensor_poses"] = {n: np.asarray(T) for n, T in zip(self.names, poses) if T is not None}
            tracker.offer(spot)

    def _frame_d(self, cells: np.ndarray) -> np.ndarray:
        """d of some of this frame's C(t) cells (flat indices), as found for the frame."""
        flat, d = self._frame
        return d[np.searchsorted(flat, cells)]

    def summary(self) -> JSONDict:
        for spot in self.blind_spots.spots + self.near_spots.spots:
            if "cells" in spot:
                spot["centres"] = _cell_centres(self.monitor.lattice, spot.pop("cells"))
        return {
            "frames": self.frames,
            "sums": self.sums,
            "wsums": self.wsums,
            "per_sensor": self.per_sensor,
            "per_frame": self.per_frame,
            "blind_spots": self.blind_spots.spots,
            "near_blind_spots": self.near_spots.spots,
            "frame_ms": self.timings,
        }


def _ratio(a: float, b: float) -> float | None:
    return a / b if b > 0 else None


# ---------------------------------------------------------------------------------------------
# Simulated scenes: renders shared through files, messages as `closerange simulate` writes them


def _load_scene(scene_path: str | None, duration: float | None) -> Scene:
    from closerange.sim.scene import default_scene_path, load_scene

    scene = load_scene(scene_path if scene_path is not None else default_scene_path())
    if duration is not None:
        scene.duration = float(duration)
    return scene


def _stream_files(cache: str, scene: int, name: str) -> dict[str, str]:
    stem = Path(cache) / f"scene{scene:03d}_{name}"
    return {"value": f"{stem}.value.npy", "offsets": f"{stem}.offsets.npy"}


def _render_streams(job: JSONDict) -> list[str]:
    """Renders sensors `job["sensors"]` of the render setup over a scene (the geometry once per
    stamp) into files in `job["cache"]`; returns the sensors written."""
    from closerange.sim.simulator import Simulator, sample_times

    scene = _load_scene(job["scene_path"], job["duration"])
    sim = Simulator(scene, _resolve(job["render_setup"]))
    wanted = [s for s in sim.sensors if s.name in job["sensors"]]
    times = {s.name: sample_times(s.rate, scene.duration) for s in wanted}
    frames: dict[str, list[np.ndarray]] = {s.name: [] for s in wanted}
    stamps = sorted({float(t) for ts in times.values() for t in ts})
    index = {name: {float(t) for t in ts} for name, ts in times.items()}
    for t in stamps:
        state, world = sim.robot_state(t), sim.world_meshes(t)
        for sensor in wanted:
            if t in index[sensor.name]:
                value, _, _ = sim.render_sensor(sensor, t, state, world)
                frames[sensor.name].append(_encode(sim, sensor, value))
    for sensor in wanted:
        files = _stream_files(job["cache"], job["scene"], sensor.name)
        _write_stream(files, sensor.kind, frames[sensor.name])
    return [s.name for s in wanted]


def _encode(sim: Simulator, sensor: SimulatedSensor, value: np.ndarray) -> np.ndarray:
    """The data of one message exactly as the simulator writes it (Simulator._write_sensor)."""
    if sensor.kind == "depth_camera":
        if sim.scene.depth_encoding == "16UC1":
            mm = np.where(np.isfinite(value), np.round(value * 1000.0), 0.0)
            return np.clip(mm, 0, 65535).astype(np.uint16)
        return value.astype(np.float32)
    if sensor.kind == "laser_scanner":
        return np.where(np.isfinite(value), value, np.inf).reshape(-1).astype(np.float32)
    points = (value[..., None] * sensor.rays).reshape(-1, 3)
    return points[np.isfinite(value).reshape(-1)].astype(np.float32)  # type: ignore[no-any-return]  # numpy's stubs: boolean indexing is Any


def _write_stream(files: dict[str, str], kind: str, frames: list[np.ndarray]) -> None:
    if kind == "lidar":
        offsets = np.cumsum([0] + [len(f) for f in frames])
        value = np.concatenate(frames) if frames else np.zeros((0, 3), np.float32)
        np.save(files["offsets"] + ".tmp.npy", offsets)
        os.replace(files["offsets"] + ".tmp.npy", files["offsets"])
    else:
        value = np.stack(frames) if frames else np.zeros((0,), np.float32)
    np.save(files["value"] + ".tmp.npy", value)
    os.replace(files["value"] + ".tmp.npy", files["value"])


def _read_stream(files: dict[str, str], kind: str) -> list[np.ndarray] | None:
    try:
        value = np.load(files["value"], mmap_mode="r")
        if kind != "lidar":
            return [value[i] for i in range(len(value))]
        offsets = np.load(files["offsets"])
    except (OSError, ValueError):
        return None
    return [value[offsets[i] : offsets[i + 1]] for i in range(len(offsets) - 1)]


def _simulated_messages(job: JSONDict, setup: Any, joint_names: list[str]) -> Iterator[bags.BagMessage]:
    """The messages `closerange simulate` writes for `setup`'s sensors and the joint states, decoded
    as `closerange run` reads them, in the bag's order (ground truth and labels left out)."""
    from closerange import bags
    from closerange.bags.messages import _matrix_to_quaternion
    from closerange.sim.simulator import Simulator, sample_times

    scene = _load_scene(job["scene_path"], job["duration"])
    sim = None
    streams: dict[str, list[np.ndarray]] = {}
    render_setup = _resolve(job["render_setup"])
    render_names = [s.name for s in render_setup.sensors]
    sensors = sorted(setup.sensors, key=lambda s: render_names.index(s.name))
    rates = {}
    for sensor in sensors:
        rate = sensor.rate if sensor.rate else _default_rate(sensor.kind)
        rates[sensor.name] = rate
        frames = None
        if job.get("cache"):
            frames = _read_stream(_stream_files(job["cache"], job["scene"], sensor.name), sensor.kind)
        if frames is None or len(frames) != len(sample_times(rate, scene.duration)):
            if sim is None:  # no shared render here (another machine): the same rendering, locally
                sim = Simulator(scene, render_setup)
            simulated = next(s for s in sim.sensors if s.name == sensor.name)
            frames = [
                _encode(sim, simulated, sim.render_sensor(simulated, float(t))[0])
                for t in sample_times(rate, scene.duration)
            ]
        streams[sensor.name] = frames
    events = [(float(t), 0, -1, k) for k, t in enumerate(sample_times(scene.joint_rate, scene.duration))]
    for i, sensor in enumerate(sensors):
        events += [
            (float(t), 1 + render_names.index(sensor.name), i, k)
            for k, t in enumerate(sample_times(rates[sensor.name], scene.duration))
        ]
    events.sort()
    joint_topic = setup.topics.joint_states
    # odometry beside every joint state, as `closerange simulate` writes it, when the setup reads it
    odometry_topic = setup.topics.odometry if setup.robot.platform is not None else None
    index = -1
    for t, _, i, k in events:
        index += 1
        ns = bags._stamp_to_ns(t)
        if i < 0:
            data: object = bags.JointStateMsg(
                joint_names,
                np.asarray(scene.joints.positions(joint_names, t), np.float64),
                np.asarray(scene.joints.velocities(joint_names, t), np.float64),
            )
            yield bags.BagMessage(index, joint_topic, bags.JOINT_STATE, ns * 1e-9, ns, ns, data)
            if odometry_topic is not None:
                index += 1
                T = np.asarray(scene.platform.T_world_base(t), np.float64)
                x, y, z, w = _matrix_to_quaternion(T[:3, :3])
                odometry = bags.OdometryMsg(
                    T, (float(T[0, 3]), float(T[1, 3]), float(T[2, 3])), (x, y, z, w), "odom", setup.robot.base_frame
                )
                yield bags.BagMessage(index, odometry_topic, bags.ODOMETRY, ns * 1e-9, ns, ns, odometry)
            continue
        sensor = sensors[i]
        value = np.asarray(streams[sensor.name][k])
        if sensor.kind == "depth_camera":
            encoding = "16UC1" if value.dtype == np.uint16 else "32FC1"
            data = bags.DepthImage(
                sensor.width,
                sensor.height,
                encoding,
                False,
                sensor.width * value.itemsize,
                value.tobytes(),
                sensor.name,
            )
            msgtype = bags.IMAGE
        elif sensor.kind == "laser_scanner":
            a0, inc = sensor.angle_min_rad, sensor.angle_increment_rad
            data = bags.LaserScanMsg(
                float(a0),
                float(a0 + (len(value) - 1) * inc),
                float(inc),
                float(sensor.range_min),
                float(sensor.range_max),
                np.array(value, np.float32),
                sensor.name,
            )
            msgtype = bags.LASER_SCAN
        else:
            data = bags.PointCloudMsg(np.asarray(value, np.float64).reshape(-1, 3), sensor.name, len(value), 1)
            msgtype = bags.POINT_CLOUD
        yield bags.BagMessage(index, sensor.topic, msgtype, ns * 1e-9, ns, ns, data)


def _default_rate(kind: str) -> float:
    from closerange.sim.simulator import DEFAULT_RATES

    return DEFAULT_RATES[kind]


# ---------------------------------------------------------------------------------------------
# Jobs


_SETUPS: dict[tuple[str, str, str | None], Setup] = {}


def _resolve(render_setup: Setup | tuple[str, str, str | None]) -> Setup:
    """A job's render setup: a Setup (in this process) or, for other processes (a Setup does not
    pickle), ("files", setup path, candidate path or None), loaded once per process."""
    if not isinstance(render_setup, tuple):
        return render_setup
    if render_setup not in _SETUPS:
        from closerange.setup import load_setup

        _, setup_path, candidates_path = render_setup
        setup = load_setup(setup_path)
        if candidates_path is not None:
            cand = load_candidates(candidates_path, setup)
            setup = dataclasses.replace(setup, sensors=setup.sensors + cand.sensors)
        _SETUPS[render_setup] = setup
    return _SETUPS[render_setup]


def _subset(setup: Setup, names: Sequence[str]) -> Setup:
    """The setup with only sensors `names` (setup order first, then candidates, as in the render setup)."""
    by_name = {s.name: s for s in setup.sensors}
    return dataclasses.replace(setup, sensors=tuple(by_name[n] for n in names))


def _evaluate_job(job: JSONDict) -> JSONDict:
    """One (set × scene) or the bag: runs the pipeline and counts; returns the accumulator's summary."""
    from closerange import run as run_io
    from closerange.monitor import Monitor

    started = time.perf_counter()
    setup = _subset(_resolve(job["render_setup"]), job["sensors"])
    warnings: list[str] = []
    reference = bool(job.get("reference", False))  # the reclassification path (tests, tools/coverage_speed.py)
    # coverage reads the sets and C(t) alone: the pipeline skips the octree and the minimum distance
    # (job["sets_only"] False: the whole pipeline, for the test that both give the same numbers)
    monitor = Monitor(setup, coverage_sets=not reference, sets_only=bool(job.get("sets_only", True)))
    acc = _Accumulator(monitor, job["scene"], job.get("detail", True), reference=reference)
    # robot distances shared with the earlier jobs of this process (_SHARED_DISTANCES): the same numbers
    acc.distance.shared = bool(job.get("share_distances", True))
    if job.get("bag") is not None:
        run_io.replay(setup, job["bag"], monitor, acc, progress=False, warn=warnings.append)
    else:
        messages = _simulated_messages(job, setup, monitor.joint_names)
        run_io.replay_messages(setup, messages, monitor, acc, source=job["label"], warn=warnings.append)
    out = acc.summary()
    out["warnings"] = warnings
    out["seconds"] = time.perf_counter() - started
    out["distance_searches"] = acc.distance.searches  # cells whose robot distance was searched
    return out


def evaluate_scene(
    setup: Setup, sensors: Sequence[str] | None = None, scene_path: str | None = None, duration: float | None = None
) -> JSONDict:
    """One set on one simulated scene, in this process, no shared renders: the combined entry of
    coverage.json's `sets` (without pictures' data). `setup` is a Setup; sensors default to all."""
    names = tuple(sensors) if sensors is not None else tuple(s.name for s in setup.sensors)
    job: JSONDict = {
        "render_setup": setup,
        "sensors": names,
        "scene": 0,
        "scene_path": scene_path,
        "duration": duration,
        "cache": None,
        "label": str(scene_path or "default scene"),
        "detail": False,
    }
    return _combine("set", names, [_evaluate_job(job)], [job["label"]])


def evaluate_bag(setup: Setup, bag: str | os.PathLike[str]) -> JSONDict:
    """The setup's sensors on a recorded bag, read as `closerange run` reads it."""
    names = tuple(s.name for s in setup.sensors)
    job: JSONDict = {
        "render_setup": setup,
        "sensors": names,
        "scene": 0,
        "bag": os.fspath(bag),
        "label": os.fspath(bag),
        "detail": False,
    }
    return _combine(SETUP_SET, names, [_evaluate_job(job)], [job["label"]])


def _combine(name: str, sensors: Sequence[str], parts: Sequence[JSONDict], labels: Sequence[str]) -> JSONDict:
    """A set's entry of coverage.json from its jobs (one per scene, in scene order)."""
    sums = dict.fromkeys(("reachable",) + CLASSES, 0)
    wsums = dict.fromkeys(("reachable",) + CLASSES, 0.0)
    per_sensor = {n: [0, 0, 0.0, 0.0] for n in sensors}
    spots, near = _BlindSpots(), _BlindSpots()
    frames = 0
    seconds = 0.0
    frame_ms: list[float] = []
    for part in parts:
        frames += part["frames"]
        seconds += part["seconds"]
        frame_ms += part["frame_ms"]
        for key in sums:
            sums[key] += part["sums"][key]
            wsums[key] += part["wsums"][key]
        for n, acc in part["per_sensor"].items():
            per_sensor[n] = [a + b for a, b in zip(per_sensor[n], acc)]
        for spot in part["blind_spots"]:
            spots.offer(dict(spot))
        for spot in part["near_blind_spots"]:
            near.offer(dict(spot))
    total, wtotal = sums["reachable"], wsums["reachable"]
    fractions = {key: _ratio(sums[key], total) for key in CLASSES}
    fractions["unknown"] = None if fractions["observed"] is None else 1.0 - fractions["observed"]
    weighted = {key: _ratio(wsums[key], wtotal) for key in CLASSES}
    weighted["unknown"] = None if weighted["observed"] is None else 1.0 - weighted["observed"]
    entry: JSONDict = {
        "name": name,
        "sensors": list(sensors),
        "frames": frames,
        "reachable_voxels": total,
        **fractions,
        "weighted": weighted,
        "per_sensor": {
            n: {
                "observed": _ratio(a[0], total),
                "unique": _ratio(a[1], total),
                "weighted_observed": _ratio(a[2], wtotal),
                "weighted_unique": _ratio(a[3], wtotal),
            }
            for n, a in per_sensor.items()
        },
        "blind_spots": [_spot_record(s, labels) for s in spots.spots],
        "near_blind_spots": [_spot_record(s, labels) for s in near.spots],
        "per_frame": [dict(scene=label, **part["per_frame"]) for label, part in zip(labels, parts)],
        "seconds": seconds,
        "frame_ms": _stats(frame_ms),
        "warnings": [w for part in parts for w in part["warnings"]][:20],
    }
    entry["_spots"] = {"": spots.spots, "near": near.spots}  # pictures' data, removed before writing
    return entry


def _spot_record(spot: JSONDict, labels: Sequence[str]) -> JSONDict:
    return {
        "scene": labels[spot["scene"]],
        "frame": spot["frame"],
        "stamp": spot["stamp"],
        "voxels": spot["voxels"],
        "centroid": [round(float(v), 6) for v in spot["centroid"]],
        "nearest_distance": round(spot["nearest_distance"], 6),
        "frames_seen": spot["frames_seen"],
    }


def _stats(values: Sequence[float]) -> dict[str, float] | None:
    if not values:
        return None
    a = np.asarray(values, np.float64)
    return {"median": float(np.median(a)), "p95": float(np.percentile(a, 95)), "max": float(a.max())}


# ---------------------------------------------------------------------------------------------
# Engines: local processes or Dask distributed


class _Engine:
    """Runs job functions: in this process (workers = 1), in a process pool, or on Dask."""

    def __init__(self, scheduler: str | None, workers: int | None) -> None:
        self.scheduler = scheduler
        self.workers = workers if workers is not None else (os.cpu_count() or 1)
        if self.workers < 1:
            raise CloserangeError(f"--workers: must be ≥ 1 (got {self.workers})")
        self._pool = None
        self._client = None
        self._cluster = None
        self.shared_files = True
        if scheduler is not None:
            try:
                from distributed import Client, LocalCluster
            except ImportError:
                raise CloserangeError(
                    "--scheduler: Dask distributed is not installed (pip install distributed)"
                ) from None
            try:
                if scheduler == "local":
                    self._cluster = LocalCluster(
                        n_workers=self.workers, threads_per_worker=1, processes=True, dashboard_address=None
                    )
                    self._client = Client(self._cluster)
                else:
                    self._client = Client(scheduler, timeout=30)
                    self.shared_files = False  # workers elsewhere may not see DIR: they render what they miss
            except (OSError, TimeoutError, ValueError) as err:
                raise CloserangeError(f"--scheduler {scheduler}: cannot connect ({err})") from None
        elif self.workers > 1:
            import concurrent.futures
            import multiprocessing

            self._pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=self.workers, mp_context=multiprocessing.get_context("spawn")
            )

    def describe(self) -> str:
        if self._client is not None:
            return f"dask {'LocalCluster' if self._cluster is not None else self.scheduler}"
        return "processes" if self._pool is not None else "this process"

    def map(self, fn: Callable[[JSONDict], Any], jobs: Sequence[JSONDict], bar: Any = None) -> list[Any]:
        """fn over jobs; results in job order. A job's CloserangeError is raised here."""
        results: list[Any] = [None] * len(jobs)
        if self._client is not None:
            from distributed import as_completed

            futures = [self._client.submit(fn, job, pure=False) for job in jobs]
            index = {f.key: i for i, f in enumerate(futures)}
            for future in as_completed(futures):
                results[index[future.key]] = future.result()
                _step(bar)
        elif self._pool is not None:
            import concurrent.futures

            pending = {self._pool.submit(fn, job): i for i, job in enumerate(jobs)}
            for done in concurrent.futures.as_completed(pending):
                results[pending[done]] = done.result()
                _step(bar)
        else:
            for i, job in enumerate(jobs):
                results[i] = fn(job)
                _step(bar)
        return results

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def _step(bar: Any) -> None:
    if bar is not None:
        bar.update(1)


# ---------------------------------------------------------------------------------------------
# The command


def coverage(
    setup_path: str | os.PathLike[str],
    scenes: Sequence[str | None] = (None,),
    *,
    bag: str | os.PathLike[str] | None = None,
    candidates: str | os.PathLike[str] | None = None,
    k: int | None = None,
    out: str | os.PathLike[str] = "coverage",
    scheduler: str | None = None,
    workers: int | None = None,
    duration: float | None = None,
    progress: bool = True,
    pictures: bool = True,
) -> JSONDict:
    """Evaluates sensor sets (docs/coverage.md) and writes DIR/coverage.json, plots, blind-spot
    pictures and DIR/coverage.rrd; returns the coverage.json object. `scenes`: scene files (None =
    the built-in scene), each a variation the sets run on; `bag`: a recorded bag instead (the setup's
    sensors only). `duration` [s] shortens every scene. Raises CloserangeError (one line)."""
    from closerange import _core
    from closerange.setup import load_setup

    started = time.perf_counter()
    setup = load_setup(setup_path)
    if bag is not None and candidates is not None:
        raise CloserangeError("--candidates: needs a scene to simulate (a bag holds only the setup's sensors)")
    if k is not None and k < 1:
        raise CloserangeError(f"-k: must be ≥ 1 (got {k})")
    if duration is not None and not duration > 0:
        raise CloserangeError(f"--duration: must be > 0 s (got {duration})")
    scenes = list(scenes) or [None]
    cand = None
    if candidates is not None:
        r = setup.robot
        platform = (
            None
            if r.platform is None
            else {"x": r.platform.max_velocity_x, "y": r.platform.max_velocity_y, "yaw": r.platform.max_velocity_yaw}
        )
        try:
            robot = _core.RobotModel(
                str(r.urdf),
                package_paths={n: str(v) for n, v in r.package_paths.items()},
                base_frame=r.base_frame,
                platform=platform,
                joint_velocity=dict(r.joint_velocity),
            )
        except (RuntimeError, ValueError) as err:
            raise CloserangeError(f"robot {r.urdf}: {err}") from None
        cand = load_candidates(candidates, setup, list(robot.link_names))
    k = k if k is not None else (cand.k if cand is not None else None)
    if k is not None and cand is None:
        raise CloserangeError("-k: needs --candidates (the mounts to choose from)")
    render_setup = setup if cand is None else dataclasses.replace(setup, sensors=setup.sensors + cand.sensors)
    spec = ("files", str(Path(setup_path).resolve()), str(cand.path) if cand is not None else None)
    if bag is None:
        for scene in scenes:  # scene errors now, one line each, before any work starts
            _load_scene(scene, duration)
    out_dir = Path(out)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise CloserangeError(f"--out {out_dir}: cannot create ({err.strerror})") from None
    labels = (
        [os.fspath(bag)] if bag is not None else [os.fspath(s) if s is not None else "default scene" for s in scenes]
    )

    sets: list[tuple[str, tuple[str, ...]]] = [(SETUP_SET, tuple(s.name for s in setup.sensors))]
    if cand is not None:
        sets += list(cand.sets)
    order = [s.name for s in render_setup.sensors]

    def canonical(names: Iterable[str]) -> tuple[str, ...]:
        names = set(names)
        return tuple(n for n in order if n in names)

    engine = _Engine(scheduler, workers)
    cache = None
    results: dict[tuple[str, ...], JSONDict] = {}
    bar = _Bar(progress)
    try:
        if bag is None:
            cache = tempfile.mkdtemp(prefix=".renders-", dir=out_dir)
            needed = sorted(
                {n for _, names in sets for n in names} | (set(cand.pool) | set(cand.base) if k and cand else set()),
                key=order.index,
            )
            groups = [needed[i :: engine.workers] for i in range(min(engine.workers, len(needed)))]
            render_jobs = [
                {
                    "scene": j,
                    "scene_path": scene,
                    "duration": duration,
                    "render_setup": spec,
                    "sensors": group,
                    "cache": cache,
                }
                for j, scene in enumerate(scenes)
                for group in groups
            ]
            bar.start("render", len(render_jobs))
            engine.map(_render_streams, render_jobs, bar)

        def evaluate(many: Sequence[tuple[str, ...]], what: str) -> None:
            todo = [names for names in dict.fromkeys(many) if names not in results]
            jobs = []
            for names in todo:
                for j, scene in enumerate(scenes):
                    job = {"render_setup": spec, "sensors": names, "scene": j, "label": labels[j], "detail": True}
                    if bag is not None:
                        job["bag"] = os.fspath(bag)
                    else:
                        job.update(scene_path=scene, duration=duration, cache=cache if engine.shared_files else None)
                    jobs.append(job)
            if not jobs:
                return
            bar.start(what, len(jobs))
            parts = engine.map(_evaluate_job, jobs, bar)
            per = len(scenes)
            for i, names in enumerate(todo):
                results[names] = _combine("", names, parts[i * per : (i + 1) * per], labels)

        evaluate([canonical(names) for _, names in sets], "sets")
        choice = None
        if k is not None and cand is not None:  # -k without candidates is refused above
            choice = _greedy(cand, k, canonical, evaluate, results)
    finally:
        bar.close()
        engine.close()
        if cache is not None:
            shutil.rmtree(cache, ignore_errors=True)

    entries = []
    for name, names in sets:
        entry = dict(results[canonical(names)])
        entry["name"] = name
        entries.append(entry)
    if choice is not None and choice["picks"]:
        entry = dict(results[canonical(choice["set"])])
        entry["name"] = "choice"
        entries.append(entry)
    report: dict[str, Any] = {
        "version": 1,
        "setup": str(Path(setup_path).resolve()),
        "source": {"bag": labels[0]} if bag is not None else {"scenes": labels, "duration": duration},
        "candidates": str(cand.path) if cand is not None else None,
        "resolution": setup.close_range.resolution,
        "weight_length": WEIGHT_LENGTH,
        "engine": engine.describe(),
        "workers": engine.workers,
        "sets": entries,
    }
    if cand is not None:
        ranked = sorted(
            entries, key=lambda e: (-(e["weighted"]["observed"] or 0.0), -(e["observed"] or 0.0), e["name"])
        )
        report["ranking"] = [e["name"] for e in ranked]
    if choice is not None and cand is not None:  # a choice is made of candidates
        report["choice"] = choice["picks"]
        report["choice_options"] = {"k": k, "base": list(cand.base), "pool": list(cand.pool)}
    report["wall_time_s"] = time.perf_counter() - started
    spots = {e["name"]: e.pop("_spots") for e in entries}
    _write_json(out_dir / "coverage.json", report)
    if pictures:
        from closerange import coverage_plots

        coverage_plots.write_all(report, spots, render_setup, out_dir)
    return report


def _greedy(
    cand: Candidates,
    k: int,
    canonical: Callable[[Iterable[str]], tuple[str, ...]],
    evaluate: Callable[[list[tuple[str, ...]], str], None],
    results: dict[tuple[str, ...], JSONDict],
) -> JSONDict:
    """Greedy choice of k sensors from cand.pool added to cand.base, each round the one that raises the
    weighted observed fraction most (ties: the earlier in the pool)."""
    chosen: list[str] = []
    picks = []

    def value(names: tuple[str, ...]) -> float:
        return (results[names]["weighted"]["observed"] or 0.0) if names else 0.0

    current = canonical(cand.base)
    if current:
        evaluate([current], "choice base")
    for _ in range(k):
        remaining = [n for n in cand.pool if n not in chosen]
        if not remaining:
            break
        trials = [canonical(cand.base + tuple(chosen) + (n,)) for n in remaining]
        evaluate(trials, f"choice {len(chosen) + 1}/{k}")
        scores = [value(t) for t in trials]
        best = int(np.argmax(scores))  # the first of equals
        gain = scores[best] - value(current)
        chosen.append(remaining[best])
        current = trials[best]
        entry = results[current]
        picks.append(
            {
                "sensor": remaining[best],
                "marginal_gain": gain,
                "weighted_observed": scores[best],
                "observed": entry["observed"],
                "candidates": dict(zip(remaining, scores)),
            }
        )
    return {"picks": picks, "set": current}


def _write_json(path: Path, report: JSONDict) -> None:
    from closerange.run import _plain

    partial = path.with_name(path.name + ".partial")
    try:
        partial.write_text(json.dumps(_plain(report), indent=1, allow_nan=False) + "\n")
        os.replace(partial, path)
    except OSError as err:
        raise CloserangeError(f"cannot write {path}: {err.strerror}") from None


class _Bar:
    """A tqdm bar per phase on stderr (a terminal only, unless progress is False)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self._bar = None

    def start(self, what: str, total: int) -> None:
        self.close()
        if self.enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=f"coverage {what}", unit="job", file=sys.stderr, dynamic_ncols=True)

    def update(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

"""The run command (SPEC §3.2) as a library function: a ROS bag in, per-frame results out.

    summary = run("setup.yaml", "recording", "out/run1", save=("reach",))

Input
-----
- The setup file (`closerange.setup.load_setup`) and a bag (`closerange.bags.open_bag`): a ROS 2
  folder (MCAP or sqlite3) or a ROS 1 ``.bag``. Every sensor's topic and the joint-state topic
  (``topics.joint_states``) must be in the bag, with the message type of its kind (depth camera:
  sensor_msgs/Image, laser scanner: LaserScan, lidar: PointCloud2, joint states: JointState);
  otherwise the run is impossible and a `CloserangeError` lists the bag's topics.
- Calibration: a depth camera on topic ``/ns/depth/image_raw`` takes its CameraInfo from the
  sibling topic ``/ns/depth/camera_info`` when the bag holds one of type sensor_msgs/CameraInfo
  (the image_transport convention that ROS camera drivers follow). It is not matched by
  frame_id: that would need reading ahead, and two cameras of one rig often share a frame_id.
  The monitor compares it with the setup and warns where they differ (SPEC §1.3).
- Messages are read in the bag's order and grouped by header stamp (`bags.group_frames`: a
  message stamped earlier than the open frame is skipped with a warning). A frame's messages
  are applied in passes — odometry (``topics.odometry``, nav_msgs/Odometry, when configured),
  joint states, then camera infos, then sensor data, each in bag order — so a sensor message can
  use the joint state and odometry that share its stamp; then the frame is fused
  (`Monitor.update(frame stamp)`).
- Odometry (SPEC §1.10): a pose with NaN, a stamp going backwards or a pose of another frame than
  ``robot.base_frame`` is a bad message (warned, skipped); a jump restarts the odometry history
  with a warning; odometry older than ``robot.joint_state_timeout`` at a fused frame is warned
  about once per outage (the platform's possible motion in the gap is added to the margin).
- A frame before the first joint state is skipped with a warning and its messages are not
  applied (the robot's pose at their capture time is unknown, so the self filter cannot run).
- A single bad message (cannot be decoded; `MessageRejected` by the monitor: wrong image
  size, unknown encoding, data cut short, beam count mismatch; stamp out of order) is a
  one-line warning naming topic, message index (in the bag, from 0) and reason; it is skipped.

Output (DIR is created; outputs of an earlier run in it are replaced)
----------------------------------------------------------------------
- ``DIR/results.jsonl``: one JSON object per fused frame, ``frame`` (from 0, fused frames
  only) first, then the monitor's record (SPEC §3.2 keys). Each line is one ``write`` of a
  whole line, after the frame's octree files are in place, with Ctrl-C held back meanwhile:
  the file only ever holds whole lines, each with its octrees on disk. Non-finite numbers
  are written as null (JSON has no NaN).
- ``DIR/octrees/NNNNNN.bt`` (six digits, the line's ``frame``), the monitor's companion files
  next to it (``NNNNNN.measured.bt``), and with ``save=("reach",)`` ``NNNNNN.reach.bt``
  (occupied = C(t)). A frame's files are written into ``octrees/.partial/`` and moved in whole.
- ``DIR/summary.json`` (also when the run ends in an error or is interrupted): ``frames``,
  ``complete``, ``error``, ``timings_ms`` ({stage: {median, mean, p95, max}} over the fused
  frames, the keys of `FrameResult.timings_ms`), ``inputs`` (setup and bag paths, the bag's
  storage, the topics used with their role, type, messages read and skipped), ``warnings``
  (count), ``skipped_messages`` (count) and ``skipped`` (the first 1000: topic, index, reason),
  ``skipped_frames`` (frames before the first joint state), ``stale_frames`` ({sensor: frames
  in which it was stale}), ``first_stamp``/``last_stamp`` of the fused frames, ``wall_time_s``.

Errors: everything that makes the run impossible (bad setup, unreadable bag, missing topic, an
output folder that cannot be written) raises `CloserangeError` with one line. A bag damaged
part-way: the frames before the damage are written, then the bags module's CloserangeError
(naming the file and message index) is raised. Not thread-safe (one run per process: it
installs a SIGINT handler around each frame's output, in the main thread only).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np

from closerange import bags
from closerange.errors import CloserangeError, MessageRejected

if TYPE_CHECKING:
    from closerange.monitor import FrameResult, Monitor
    from closerange.setup import Setup

__all__ = ["SAVE_CHOICES", "TIMING_STATISTICS", "camera_info_topic", "replay", "replay_messages", "run"]

SAVE_CHOICES = ("reach",)  #: extra outputs `run(save=...)` can write
TIMING_STATISTICS = ("median", "mean", "p95", "max")  #: per stage in summary.json
SKIPPED_LISTED = 1000  #: skipped messages listed one by one in summary.json (all are counted)


class TopicSummary(TypedDict):
    """One topic the run read, in summary.json's ``inputs.topics``."""

    use: str  #: its role: "joint_states", "odometry", "sensor NAME", "camera_info NAME"
    type: str  #: the message type expected of it
    messages: int  #: read
    skipped: int


class SummaryInputs(TypedDict):
    setup: str  #: absolute path of the setup file
    bag: str  #: absolute path of the bag (or the source of replayed messages)
    storage: str  #: "mcap", "sqlite3", "ros1", ...
    topics: dict[str, TopicSummary]


class SkippedMessage(TypedDict):
    topic: str
    index: int  #: the message's index in the bag
    reason: str


class RunSummary(TypedDict):
    """summary.json (see the module docstring)."""

    frames: int
    complete: bool
    error: str | None
    timings_ms: dict[str, dict[str, float]]  #: per stage, TIMING_STATISTICS [ms]
    inputs: SummaryInputs
    save: list[str]
    first_stamp: float | None
    last_stamp: float | None
    warnings: int
    skipped_messages: int
    skipped: list[SkippedMessage]  #: the first SKIPPED_LISTED
    skipped_frames: int
    stale_frames: dict[str, int]  #: per sensor
    wall_time_s: float


_TOPIC_TYPES = {"depth_camera": bags.IMAGE, "laser_scanner": bags.LASER_SCAN, "lidar": bags.POINT_CLOUD}
_OCTREE_NAME = re.compile(r"^\d{6}(\.[A-Za-z0-9_]+)*\.bt$")


def _print_warning(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


def camera_info_topic(image_topic: str) -> str:
    """The CameraInfo topic of a camera's image topic: its sibling ``…/camera_info``
    (``/kinect/depth/image_raw`` → ``/kinect/depth/camera_info``)."""
    namespace = image_topic.rsplit("/", 1)[0] if "/" in image_topic else ""
    return f"{namespace}/camera_info"


def run(
    setup_path: str | os.PathLike[str],
    input_path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    save: Sequence[str] = (),
    progress: bool = True,
    warn: Callable[[str], None] = _print_warning,
    threads: int = 1,
    on_frame: Callable[[int, FrameResult], None] | None = None,
    max_memory: int | None = None,
) -> RunSummary:
    """Runs the pipeline on a bag and writes DIR (see the module docstring); returns the
    summary (as written to summary.json). ``warn`` gets each warning as one line; ``progress``
    shows a bar over the messages on stderr when it is a terminal; ``on_frame(frame, result)``, when
    given, sees every fused frame's `FrameResult` after its line is written. ``max_memory`` [bytes]:
    the memory cap of `closerange.memory` (refused up front when the setup's estimate exceeds it;
    reached mid-run: the frames before are written, summary.json records it, CloserangeError).
    Raises CloserangeError."""
    from closerange.setup import load_setup

    for item in save:
        if item not in SAVE_CHOICES:
            raise CloserangeError(f"save {item!r}: expected one of {', '.join(SAVE_CHOICES)}")
    started = time.perf_counter()
    setup = load_setup(setup_path)
    with bags.open_bag(input_path) as bag:
        roles = _topic_roles(setup, bag)
        out = _prepare_out_dir(Path(out_dir))
        from closerange.memory import cap_reached, memory_cap
        from closerange.monitor import Monitor

        with memory_cap(max_memory, setup, threads):
            monitor = Monitor(setup, threads=threads)
            state = _RunState(setup_path, input_path, bag, roles, save, warn)
            state.on_frame = on_frame
            try:
                with _ProgressBar(progress) as bar:
                    state.wrap_warn(bar)
                    state.process(monitor, out, bar)
            except CloserangeError as err:
                state.error = str(err)
                _write_summary(out, state.summary(started))
                raise
            except MemoryError:
                state.error = cap_reached(max_memory, state.frames)
                _write_summary(out, state.summary(started))
                raise CloserangeError(state.error) from None
            except KeyboardInterrupt:
                state.error = "interrupted"
                _write_summary(out, state.summary(started))
                raise
    summary = state.summary(started)
    _write_summary(out, summary)
    return summary


def replay(
    setup: Setup,
    input_path: str | os.PathLike[str],
    monitor: Monitor,
    on_frame: Callable[[int, FrameResult], None],
    *,
    progress: bool = True,
    warn: Callable[[str], None] = _print_warning,
) -> RunSummary:
    """Reads a bag exactly as `run` does — the same topic checks, grouping by stamp, three-pass
    application and skips — and fuses every frame on `monitor` (a `Monitor` of `setup`), handing each
    fused frame's `FrameResult` to ``on_frame(frame, result)``; writes nothing. Returns the summary
    `run` would write (without its outputs). `closerange coverage --bag` uses it."""
    started = time.perf_counter()
    with bags.open_bag(input_path) as bag:
        roles = _topic_roles(setup, bag)
        state = _RunState(setup.path or "<setup>", input_path, bag, roles, (), warn)
        state.on_frame = on_frame
        with _ProgressBar(progress) as bar:
            state.wrap_warn(bar)
            state.process(monitor, None, bar)
    return state.summary(started)


def replay_messages(
    setup: Setup,
    messages: Iterable[bags.BagMessage],
    monitor: Monitor,
    on_frame: Callable[[int, FrameResult], None],
    *,
    source: str = "<messages>",
    warn: Callable[[str], None] = _print_warning,
) -> int:
    """The same as `replay` for decoded messages in a bag's order (e.g. a simulation's, never
    written to disk): grouped, applied and fused by the very code `run` uses. Returns the number of
    fused frames."""
    roles = _roles_of(setup)
    state = _RunState(setup.path or "<setup>", source, None, roles, (), warn)
    state.on_frame = on_frame
    with _ProgressBar(False) as bar:
        state.feed(monitor, messages, bar, None)
    return state.frames


# ---------------------------------------------------------------------------------------------
# Inputs


class _Role:
    """What a topic of the bag is used for: kind "joint_states", "sensor" or "camera_info"."""

    def __init__(self, kind: str, sensor: str | None, msgtype: str) -> None:
        self.kind, self.sensor, self.msgtype = kind, sensor, msgtype

    def describe(self) -> str:
        return self.kind if self.sensor is None else f"{self.kind} {self.sensor}"


def _topic_roles(setup: Setup, bag: bags.BagReader) -> dict[str, _Role]:
    """{topic: role} of every topic the run reads; CloserangeError when a configured topic is
    absent (listing the bag's topics) or holds the wrong message type."""
    joint_topic = setup.topics.joint_states
    required = {"joint states": joint_topic}
    if setup.topics.odometry is not None:
        required["odometry"] = setup.topics.odometry
    required.update({f"sensor {s.name}": s.topic for s in setup.sensors})
    bags.check_topics(bag, required)
    roles = _roles_of(setup)
    for topic, role in roles.items():
        have = bag.topics[topic]
        if have != role.msgtype:
            raise CloserangeError(
                f"bag {bag.path}: topic {topic} ({role.describe()}) holds {have}, expected {role.msgtype}"
            )
    for sensor in setup.sensors:
        info = camera_info_topic(sensor.topic)
        if sensor.kind == "depth_camera" and info not in roles and bag.topics.get(info) == bags.CAMERA_INFO:
            roles[info] = _Role("camera_info", sensor.name, bags.CAMERA_INFO)
    return roles


def _roles_of(setup: Setup) -> dict[str, _Role]:
    """{topic: role} of the joint-state, odometry and sensors' topics (no CameraInfo)."""
    roles = {setup.topics.joint_states: _Role("joint_states", None, bags.JOINT_STATE)}
    if setup.topics.odometry is not None:
        roles[setup.topics.odometry] = _Role("odometry", None, bags.ODOMETRY)
    for sensor in setup.sensors:
        roles[sensor.topic] = _Role("sensor", sensor.name, _TOPIC_TYPES[sensor.kind])
    return roles


def _storage(path: Path) -> str:
    if path.is_file():
        return "ros1"
    if any(path.glob("*.mcap")):
        return "mcap"
    if any(path.glob("*.db3")):
        return "sqlite3"
    return "unknown"


# ---------------------------------------------------------------------------------------------
# Outputs


def _prepare_out_dir(out: Path) -> Path:
    """Creates DIR and DIR/octrees; removes what an earlier run wrote there."""
    try:
        (out / "octrees").mkdir(parents=True, exist_ok=True)
        for name in ("results.jsonl", "summary.json"):
            with contextlib.suppress(FileNotFoundError):
                (out / name).unlink()
        for entry in (out / "octrees").iterdir():
            if entry.is_file() and _OCTREE_NAME.match(entry.name):
                entry.unlink()
        shutil.rmtree(out / "octrees" / ".partial", ignore_errors=True)
    except OSError as err:
        raise CloserangeError(f"cannot write output folder {out}: {err.strerror or err}") from None
    return out


@contextlib.contextmanager
def _interrupt_held() -> Iterator[None]:
    """Holds SIGINT back while the block runs; a Ctrl-C meanwhile raises KeyboardInterrupt
    (through the previous handler) when it ends. In threads other than the main one (where
    Python cannot install handlers) it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if pending:
            if callable(previous):
                previous(signal.SIGINT, None)
            elif previous == signal.SIG_DFL:
                raise KeyboardInterrupt


class _ResultsFile:
    """results.jsonl, written one whole line per os.write; a failed write is cut back off."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        except OSError as err:
            raise CloserangeError(f"cannot write {path}: {err.strerror}") from None
        self._size = 0

    def write_line(self, record: Mapping[str, object]) -> None:
        data = (json.dumps(_plain(record), allow_nan=False, separators=(", ", ": ")) + "\n").encode()
        try:
            written = 0
            while written < len(data):  # one write for a regular file; the loop is for the rare short write
                written += os.write(self._fd, data[written:])
        except OSError as err:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, self._size)
            raise CloserangeError(f"cannot write {self.path}: {err.strerror}") from None
        self._size += len(data)

    def close(self) -> None:
        os.close(self._fd)


def _plain(value: object) -> Any:
    """JSON-ready: numpy scalars and arrays as Python numbers and lists, non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def _write_summary(out: Path, summary: RunSummary) -> None:
    path, partial = out / "summary.json", out / "summary.json.partial"
    try:
        partial.write_text(json.dumps(_plain(summary), indent=2, allow_nan=False) + "\n")
        os.replace(partial, path)
    except OSError as err:
        raise CloserangeError(f"cannot write {path}: {err.strerror}") from None


def _statistics(values: list[float]) -> dict[str, float]:
    array = np.asarray(values, np.float64)
    return {
        "median": float(np.median(array)),
        "mean": float(array.mean()),
        "p95": float(np.percentile(array, 95)),
        "max": float(array.max()),
    }


class _ProgressBar:
    """A tqdm bar over messages on stderr, or nothing when disabled or stderr is not a terminal."""

    def __init__(self, enabled: bool) -> None:
        self._bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(unit="msg", file=sys.stderr, dynamic_ncols=True, leave=False)

    def __enter__(self) -> _ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def step(self) -> None:
        if self._bar is not None:
            self._bar.update(1)

    def frames(self, count: int) -> None:
        if self._bar is not None:
            self._bar.set_postfix_str(f"{count} frames", refresh=False)

    def writing(self) -> contextlib.AbstractContextManager[object]:
        """A context in which printing to stderr does not garble the bar."""
        if self._bar is None:
            return contextlib.nullcontext()
        mode: contextlib.AbstractContextManager[object] = self._bar.external_write_mode(
            file=sys.stderr
        )  # tqdm is untyped
        return mode


# ---------------------------------------------------------------------------------------------
# The run


class _RunState:
    def __init__(
        self,
        setup_path: str | os.PathLike[str],
        input_path: str | os.PathLike[str],
        bag: bags.BagReader | None,
        roles: dict[str, _Role],
        save: Sequence[str],
        warn: Callable[[str], None],
    ) -> None:
        self.setup_path = Path(setup_path).resolve()
        self.bag_path = Path(input_path).resolve()
        self.bag = bag
        self.source = str(bag.path) if bag is not None else str(input_path)
        self.roles = roles
        self.save = tuple(save)
        self._warn = warn
        self.on_frame: Callable[[int, FrameResult], None] | None = None
        self.warnings = 0
        self.frames = 0
        self.skipped_frames = 0
        self.skipped: list[SkippedMessage] = []
        self.skipped_count = 0
        self.read = dict.fromkeys(roles, 0)
        self.skipped_by_topic = dict.fromkeys(roles, 0)
        self.timings: dict[str, list[float]] = {}
        self.stale: dict[str, int] = {}
        self.first_stamp: float | None = None
        self.last_stamp: float | None = None
        self.error: str | None = None
        self.have_joint_state = False
        self._last_message: bags.BagMessage | None = None

    # -- warnings and skips ----------------------------------------------------------------------
    def wrap_warn(self, bar: _ProgressBar) -> None:
        user_warn = self._warn

        def warn(message: str) -> None:
            with bar.writing():
                user_warn(message)

        self._warn = warn

    def warn(self, message: str) -> None:
        self.warnings += 1
        self._warn(message)

    def skip(self, topic: str, index: int, reason: str) -> None:
        self.skipped_count += 1
        self.skipped_by_topic[topic] = self.skipped_by_topic.get(topic, 0) + 1
        if len(self.skipped) < SKIPPED_LISTED:
            self.skipped.append({"topic": topic, "index": index, "reason": reason})

    def on_decode_error(self, error: bags.MessageError) -> None:
        self.read[error.topic] = self.read.get(error.topic, 0) + 1
        self.skip(error.topic, error.index, str(error))
        self.warn(f"{error}; message skipped")

    def on_out_of_order(self, message: str) -> None:
        # group_frames warns about the message it has just pulled: the last one counted.
        last = self._last_message
        if last is not None:
            self.skip(last.topic, last.index, message)
        self.warn(message)

    def rejected(self, msg: bags.BagMessage, reason: str) -> None:
        text = f"topic {msg.topic} message {msg.index}: {reason}; message skipped"
        self.skip(msg.topic, msg.index, text)
        self.warn(text)

    # -- reading ---------------------------------------------------------------------------------
    def counted(self, messages: Iterable[bags.BagMessage], bar: _ProgressBar) -> Iterator[bags.BagMessage]:
        for msg in messages:
            self.read[msg.topic] = self.read.get(msg.topic, 0) + 1
            self._last_message = msg
            bar.step()
            yield msg

    def process(self, monitor: Monitor, out: Path | None, bar: _ProgressBar) -> None:
        """Reads the bag and fuses its frames; out None: nothing is written."""
        assert self.bag is not None  # run and replay read a bag; replay_messages feeds messages
        messages = self.bag.messages(list(self.roles), on_error=self.on_decode_error)
        if out is None:
            self.feed(monitor, messages, bar, None)
            return
        results = _ResultsFile(out / "results.jsonl")
        try:
            self.feed(monitor, messages, bar, (out, results))
        finally:
            results.close()
            shutil.rmtree(out / "octrees" / ".partial", ignore_errors=True)

    def feed(
        self,
        monitor: Monitor,
        messages: Iterable[bags.BagMessage],
        bar: _ProgressBar,
        outputs: tuple[Path, _ResultsFile] | None,
    ) -> None:
        for frame in bags.group_frames(self.counted(messages, bar), on_warning=self.on_out_of_order):
            if self.apply(monitor, frame):
                self.fuse(monitor, frame, outputs)
                bar.frames(self.frames)
            self.drain(monitor)

    def apply(self, monitor: Monitor, frame: bags.Frame) -> bool:
        """Applies a frame's messages to the monitor; False when the frame is to be skipped."""
        by_kind: dict[str, list[bags.BagMessage]] = {
            "joint_states": [],
            "odometry": [],
            "camera_info": [],
            "sensor": [],
        }
        for msg in frame.messages:
            by_kind[self.roles[msg.topic].kind].append(msg)
        for msg in by_kind["odometry"]:  # kept also before the first joint state: a later frame may use it
            try:
                monitor.add_odometry(msg.stamp, msg.data)
            except MessageRejected as err:
                self.rejected(msg, str(err))
        for msg in by_kind["joint_states"]:
            try:
                monitor.add_joint_state(msg.stamp, msg.data.names, msg.data.positions)
            except MessageRejected as err:
                self.rejected(msg, str(err))
                continue
            self.have_joint_state = True
        if not self.have_joint_state:
            self.skipped_frames += 1
            for msg in by_kind["camera_info"] + by_kind["sensor"]:
                self.skip(msg.topic, msg.index, "before the first joint state")
            self.warn(
                f"frame at {frame.stamp:.9f} s: no joint state yet on {self.joint_topic()}; "
                f"frame skipped ({len(frame.messages)} messages)"
            )
            return False
        for msg in by_kind["camera_info"] + by_kind["sensor"]:
            sensor = self.roles[msg.topic].sensor
            assert sensor is not None  # the roles of sensor and CameraInfo topics name their sensor
            try:
                monitor.add_sensor_data(sensor, msg.stamp, msg.data)
            except MessageRejected as err:
                self.rejected(msg, str(err))
        return True

    def joint_topic(self) -> str:
        return next(t for t, r in self.roles.items() if r.kind == "joint_states")

    def fuse(self, monitor: Monitor, frame: bags.Frame, outputs: tuple[Path, _ResultsFile] | None) -> None:
        try:
            result = monitor.update(frame.stamp)
        except CloserangeError as err:  # the frame cannot be fused (e.g. a joint never given)
            raise CloserangeError(f"bag {self.source}: {err}") from None
        if outputs is None:
            self.count_frame(frame.stamp, {"stale_sensors": result.raw.stale_sensors}, result.timings_ms)
            if self.on_frame is not None:
                self.on_frame(self.frames - 1, result)
            return
        out, results = outputs
        record: dict[str, Any] = {"frame": self.frames}
        record.update((key, value) for key, value in result.record().items() if key != "frame")
        number = f"{self.frames:06d}"
        octrees = out / "octrees"
        partial = octrees / ".partial"
        with _interrupt_held():
            try:
                partial.mkdir(exist_ok=True)
                result.write_octree(partial / f"{number}.bt")
                if "reach" in self.save:
                    result.write_reach(partial / f"{number}.reach.bt")
                for entry in sorted(partial.iterdir()):
                    os.replace(entry, octrees / entry.name)
            except (OSError, RuntimeError) as err:
                raise CloserangeError(
                    f"cannot write the octrees of frame {number} in {octrees}: {getattr(err, 'strerror', None) or err}"
                ) from None
            results.write_line(record)
            # counted before a held-back Ctrl-C is raised; the statistics are of the timings as written
            self.count_frame(frame.stamp, record, record.get("timings_ms") or result.timings_ms)
        if self.on_frame is not None:
            self.on_frame(record["frame"], result)

    def count_frame(self, stamp: float, record: Mapping[str, Any], timings_ms: Mapping[str, float]) -> None:
        self.frames += 1
        for key, value in timings_ms.items():
            self.timings.setdefault(key, []).append(float(value))
        for name in record.get("stale_sensors") or ():
            self.stale[name] = self.stale.get(name, 0) + 1
        if self.first_stamp is None:
            self.first_stamp = stamp
        self.last_stamp = stamp

    def drain(self, monitor: Monitor) -> None:
        for message in monitor.take_warnings():
            self.warn(message)

    # -- summary ---------------------------------------------------------------------------------
    def summary(self, started: float) -> RunSummary:
        topics: dict[str, TopicSummary] = {
            topic: {
                "use": role.describe(),
                "type": role.msgtype,
                "messages": self.read.get(topic, 0),
                "skipped": self.skipped_by_topic.get(topic, 0),
            }
            for topic, role in self.roles.items()
        }
        return {
            "frames": self.frames,
            "complete": self.error is None,
            "error": self.error,
            "timings_ms": {key: _statistics(values) for key, values in self.timings.items()},
            "inputs": {
                "setup": str(self.setup_path),
                "bag": str(self.bag_path),
                "storage": _storage(self.bag_path),
                "topics": topics,
            },
            "save": list(self.save),
            "first_stamp": self.first_stamp,
            "last_stamp": self.last_stamp,
            "warnings": self.warnings,
            "skipped_messages": self.skipped_count,
            "skipped": self.skipped,
            "skipped_frames": self.skipped_frames,
            "stale_frames": self.stale,
            "wall_time_s": time.perf_counter() - started,
        }

"""Reading bags: `open_bag`, `BagReader`, `check_topics` and `group_frames` (the frame rule of
SPEC §3.2)."""

from __future__ import annotations

import os
import struct
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, TypeAlias

import numpy as np
import numpy.typing as npt

from closerange.errors import CloserangeError

from .messages import (
    STAMP_TOLERANCE_NS,
    BagMessage,
    Frame,
    MessageError,
    _decode,
    _default_typestore,
    _stamp_ns,
    _typestore_from_definitions,
)
from .salvage import MCAP_MAGIC, ROS1_MAGIC, _Damage, _mcap_scan, _RawConnection, _ros1_scan

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader

#: (index, topic, msgtype, log time [ns], raw bytes, deserialize(raw, msgtype)) of one stored message.
_RawMessage: TypeAlias = "tuple[int, str, str, int, bytes | memoryview, Callable[[bytes | memoryview, str], object]]"


class BagReader:
    """An open bag. ``topics``: {topic: msgtype} (None where rosbags finds a topic's connections
    disagree on the type); ``messages(topics)``: decoded messages in the
    bag's order; ``damage``: None, or why the file had to be scanned sequentially (it is cut
    short or its index is damaged: the iteration ends with a CloserangeError). Not thread-safe."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.damage: str | None = None
        self._any: AnyReader | None = None
        self._scan_files: list[Path] = []
        self._scan_ros2 = True
        self._scan_connections: dict[tuple[int, int], _RawConnection] = {}
        self.topics: dict[str, str | None] = {}

    # -- opening ------------------------------------------------------------------------------
    def open(self) -> BagReader:
        from rosbags.highlevel import AnyReader

        path = self.path
        if not path.exists():
            raise CloserangeError(f"cannot open bag {path}: no such file or folder")
        is_ros2 = path.is_dir()
        if not is_ros2 and path.suffix != ".bag":
            raise CloserangeError(f"cannot open bag {path}: expected a ROS 2 bag folder or a ROS 1 .bag file")
        if is_ros2:
            for db in sorted(path.glob("*.db3")):
                _check_sqlite_size(db)
        try:
            reader = AnyReader([path], default_typestore=_default_typestore(is_ros2))
            reader.open()
        except Exception as err:  # rosbags raises several types; every one means "cannot open"
            reason = _one_line(err)
            files = self._salvageable_files(path, is_ros2)
            if not files:
                raise CloserangeError(f"cannot open bag {path}: {reason}") from None
            self._open_scan(files, is_ros2, reason)
            return self
        self._any = reader
        self.topics = {name: info.msgtype for name, info in reader.topics.items()}
        return self

    @staticmethod
    def _salvageable_files(path: Path, is_ros2: bool) -> list[Path]:
        """The storage files of a bag rosbags cannot open that a sequential scan may read:
        ROS 1 files and MCAP files that begin as they should."""
        if not is_ros2:
            files, magic = [path], ROS1_MAGIC
        else:
            files, magic = [], MCAP_MAGIC
            try:
                import yaml

                meta = yaml.safe_load((path / "metadata.yaml").read_text())
                info = meta["rosbag2_bagfile_information"]
                if info.get("storage_identifier") != "mcap" or info.get("compression_format"):
                    return []
                files = [path / Path(name).name for name in info["relative_file_paths"]]
            except Exception:
                return []
        try:
            for f in files:
                with f.open("rb") as stream:
                    if stream.read(len(magic)) != magic:
                        return []
        except OSError:
            return []
        return files

    def _open_scan(self, files: list[Path], is_ros2: bool, reason: str) -> None:
        self._scan_files, self._scan_ros2 = files, is_ros2
        self.damage = reason
        count = 0
        for file_index, f in enumerate(files):
            conns: dict[int, _RawConnection] = {}
            scan = _mcap_scan if is_ros2 else _ros1_scan
            try:
                for _ in scan(f, conns):
                    count += 1
            except Exception as err:  # wherever the scan stops, the data before are good
                self.damage = f"{reason}; {f.name}: {_one_line(err)} after {count} messages"
            for cid, conn in conns.items():
                self._scan_connections[(file_index, cid)] = conn
        self.topics = {c.topic: c.msgtype for c in self._scan_connections.values()}

    def close(self) -> None:
        if self._any is not None:
            try:
                self._any.close()
            except Exception:
                pass
            self._any = None

    def __enter__(self) -> BagReader:
        return self.open() if self._any is None and not self._scan_files else self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- reading ------------------------------------------------------------------------------
    def messages(
        self, topics: Iterable[str] | None = None, on_error: Callable[[MessageError], None] | None = None
    ) -> Iterator[BagMessage]:
        """Decoded messages of ``topics`` (all when None) in the bag's order.

        A message that cannot be decoded: ``on_error(MessageError)`` and the message is skipped,
        or, without ``on_error``, the MessageError is raised (ending the iteration).
        Raises CloserangeError naming the file and message index where the bag is damaged."""
        wanted = None if topics is None else set(topics)
        if self._any is not None:
            raw = self._raw_any(self._any)
        elif self._scan_files:
            raw = self._raw_scan()
        else:
            raise CloserangeError(f"bag {self.path} is not open")
        for index, topic, msgtype, log_time, data, deserialize in raw:
            if wanted is not None and topic not in wanted:
                continue
            try:
                msg = deserialize(data, msgtype)
                decoded = _decode(msgtype, msg)
                stamp_ns = _stamp_ns(msgtype, msg, log_time)
            except Exception as err:
                error = MessageError(topic, index, f"cannot decode {msgtype}: {_one_line(err)}")
                if on_error is None:
                    raise error from None
                on_error(error)
                continue
            yield BagMessage(index, topic, msgtype, stamp_ns * 1e-9, stamp_ns, log_time, decoded)

    def _raw_any(self, reader: AnyReader) -> Iterator[_RawMessage]:
        store = reader.typestore
        deserialize = store.deserialize_cdr if reader.is2 else store.deserialize_ros1
        index = 0
        try:
            for connection, log_time, data in reader.messages():
                yield index, connection.topic, connection.msgtype, log_time, data, deserialize
                index += 1
        except CloserangeError:
            raise
        except Exception as err:
            raise CloserangeError(f"bag {self.path} is damaged at message {index}: {_one_line(err)}") from None

    def _raw_scan(self) -> Iterator[_RawMessage]:
        index = 0
        for file_index, f in enumerate(self._scan_files):
            conns = {cid: c for (fi, cid), c in self._scan_connections.items() if fi == file_index}
            defs = [(c.msgtype, c.fmt, c.definition) for c in conns.values() if c.fmt]
            try:
                store = _typestore_from_definitions(defs, self._scan_ros2)
            except Exception:
                store = _default_typestore(self._scan_ros2)
            deserialize = store.deserialize_cdr if self._scan_ros2 else store.deserialize_ros1
            scan = _mcap_scan if self._scan_ros2 else _ros1_scan
            found: dict[int, _RawConnection] = {}
            try:
                for cid, log_time, data in scan(f, found):
                    conn = conns.get(cid) or found.get(cid)
                    if conn is None:
                        raise _Damage(f"message on unknown channel {cid}")
                    yield index, conn.topic, conn.msgtype, log_time, data, deserialize
                    index += 1
            except Exception as err:
                raise CloserangeError(
                    f"bag {self.path} is damaged at message {index} ({f.name}: {_one_line(err)})"
                ) from None
        raise CloserangeError(f"bag {self.path} is damaged at message {index}: {self.damage}")

    def tf_static(self, topic: str = "/tf_static") -> list[tuple[str, str, npt.NDArray[np.float64]]]:
        """Every transform on ``topic`` (later ones replace earlier ones of the same child):
        (parent, child, T_parent_child (4, 4) float64)."""
        if topic not in self.topics:
            return []
        result: dict[str, tuple[str, str, npt.NDArray[np.float64]]] = {}
        try:
            for msg in self.messages([topic], on_error=lambda e: None):
                for parent, child, T in msg.data.transforms:
                    result[child] = (parent, child, T)
        except CloserangeError:
            pass  # a damaged bag: the transforms before the damage; `messages` reports the damage
        return list(result.values())


def _check_sqlite_size(db: Path) -> None:
    """A cut sqlite3 file reads its missing last page as zeros, silently: refuse it at open
    (the pages of a database are not in message order, so no "messages before the damage")."""
    try:
        with db.open("rb") as f:
            head = f.read(100)
        size = db.stat().st_size
    except OSError as err:
        raise CloserangeError(f"cannot open bag file {db}: {err.strerror}") from None
    if len(head) < 100 or not head.startswith(b"SQLite format 3\0") or Path(f"{db}-wal").exists():
        return  # sqlite itself reports what is wrong
    (page_size,) = struct.unpack(">H", head[16:18])
    page_size = 65536 if page_size == 1 else page_size
    change_counter, pages = struct.unpack(">II", head[24:32])
    (valid_for,) = struct.unpack(">I", head[92:96])
    if valid_for == change_counter and size < pages * page_size:
        raise CloserangeError(f"cannot open bag file {db}: cut short ({size} of {pages * page_size} bytes)")


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text.rstrip(".")


def open_bag(path: str | os.PathLike[str]) -> BagReader:
    """Opens a ROS 2 bag folder or a ROS 1 .bag file (use it as a context manager).
    Raises CloserangeError naming the file when it cannot be opened."""
    return BagReader(path).open()


def check_topics(reader: BagReader, required: dict[str, str]) -> None:
    """Raises CloserangeError when a configured topic is absent: ``required`` maps what the
    topic is for (a sensor name, "joint_states") to its topic; the error lists the bag's topics."""
    missing = [f"{topic} ({name})" for name, topic in required.items() if topic not in reader.topics]
    if missing:
        have = ", ".join(f"{t} [{m}]" for t, m in sorted(reader.topics.items())) or "none"
        damaged = f" (damaged: {reader.damage})" if reader.damage else ""
        raise CloserangeError(f"bag {reader.path}{damaged} has no topic {', '.join(missing)}; its topics: {have}")


def group_frames(messages: Iterable[BagMessage], on_warning: Callable[[str], None]) -> Iterator[Frame]:
    """Groups messages (in the bag's order) into frames, the rule of SPEC §3.2:

    - The open frame has the stamp of its first message. A message whose stamp is within
      1 ns of the open frame's stamp joins it (so consecutive messages sharing one stamp are
      applied together, a skipped message in between notwithstanding).
    - A message with a later stamp closes the open frame — which is yielded then — and opens a
      new one. The last open frame is yielded when the messages end (and before an exception
      from the message iterator propagates, so a damaged bag still gives its frames).
    - A message stamped earlier than the open frame (so earlier than a frame fused or about to
      be: time never goes back) is skipped: ``on_warning`` gets a line naming topic, index,
      its stamp and the frame's stamp.

    Frame stamps therefore strictly increase; frames are numbered from 0."""
    current: Frame | None = None
    count = 0
    iterator = iter(messages)
    while True:
        try:
            msg = next(iterator)
        except StopIteration:
            break
        except BaseException:
            if current is not None:
                yield current
            raise
        if current is not None and abs(msg.stamp_ns - current.stamp_ns) <= STAMP_TOLERANCE_NS:
            current.messages.append(msg)
            continue
        if current is not None and msg.stamp_ns < current.stamp_ns:
            on_warning(
                f"topic {msg.topic} message {msg.index}: stamp {msg.stamp:.9f} s is earlier than "
                f"frame {current.index} at {current.stamp:.9f} s; message skipped"
            )
            continue
        if current is not None:
            yield current
            count += 1
        current = Frame(count, msg.stamp, msg.stamp_ns, [msg])
    if current is not None:
        yield current

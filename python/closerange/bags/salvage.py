"""Sequential scanners for damaged MCAP and ROS 1 files: when rosbags cannot open a bag (its
index and summary at the end are gone), the messages before the damage still come out."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO


@dataclass
class _RawConnection:
    topic: str
    msgtype: str
    fmt: str  # "msg" | "idl" | ""
    definition: str


class _Damage(Exception):
    """Where a sequential scan stopped."""


def _read(f: IO[bytes], size: int, what: str) -> bytes:
    data = f.read(size)
    if len(data) != size:
        raise _Damage(f"{what} cut short ({len(data)} of {size} bytes)")
    return data


MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS1_MAGIC = b"#ROSBAG V2.0\n"


def _mcap_scan(path: Path, connections: dict[int, _RawConnection]) -> Iterator[tuple[int, int, bytes]]:
    """Yields (channel id, log time ns, raw message) in file order, filling ``connections``.
    Ends normally at the footer; raises _Damage where the file stops making sense."""
    import io

    from rosbags.rosbag2.storage_mcap import DECOMPRESSORS

    schemas: dict[int, tuple[str, str, str]] = {}

    def string(buf: memoryview, pos: int) -> tuple[str, int]:
        (n,) = struct.unpack_from("<I", buf, pos)
        if pos + 4 + n > len(buf):
            raise _Damage("string field outside its record")
        return bytes(buf[pos + 4 : pos + 4 + n]).decode(), pos + 4 + n

    def records(f: IO[bytes], end: int | None, where: str) -> Iterator[tuple[int, int, bytes]]:
        while end is None or f.tell() < end:
            op = f.read(1)
            if not op:
                if end is None:
                    raise _Damage("file ends without the MCAP footer")
                raise _Damage(f"{where} cut short")
            (length,) = struct.unpack("<Q", _read(f, 8, f"record header{where}"))
            body = f.read(length)
            if len(body) != length:
                if op[0] == 0x06 and len(body) >= 36:
                    yield from partial_chunk(body)
                raise _Damage(f"record (opcode 0x{op[0]:02x}){where} cut short ({len(body)} of {length} bytes)")
            yield from record(op[0], memoryview(body))
            if op[0] == 0x02:  # footer: the file is whole
                return

    def partial_chunk(body: bytes) -> Iterator[tuple[int, int, bytes]]:
        buf = memoryview(body)
        compression, pos = string(buf, 28)
        if compression != "":
            return
        inner = io.BytesIO(bytes(buf[pos + 8 :]))
        try:
            yield from records(inner, len(inner.getbuffer()), " in a chunk")
        except (_Damage, struct.error, UnicodeDecodeError):
            pass

    def record(op: int, buf: memoryview) -> Iterator[tuple[int, int, bytes]]:
        if op == 0x03:  # schema
            (sid,) = struct.unpack_from("<H", buf, 0)
            name, pos = string(buf, 2)
            encoding, pos = string(buf, pos)
            (n,) = struct.unpack_from("<I", buf, pos)
            schemas[sid] = (name, encoding, bytes(buf[pos + 4 : pos + 4 + n]).decode())
        elif op == 0x04:  # channel
            cid, sid = struct.unpack_from("<HH", buf, 0)
            topic, _ = string(buf, 4)
            name, encoding, text = schemas.get(sid, ("", "", ""))
            fmt = {"ros2msg": "msg", "ros2idl": "idl"}.get(encoding, "")
            connections.setdefault(cid, _RawConnection(topic, name, fmt, text))
        elif op == 0x05:  # message
            cid, _, log_time, _ = struct.unpack_from("<HIQQ", buf, 0)
            yield cid, log_time, bytes(buf[22:])
        elif op == 0x06:  # chunk
            _, _, size, crc = struct.unpack_from("<QQQI", buf, 0)
            compression, pos = string(buf, 28)
            (csize,) = struct.unpack_from("<Q", buf, pos)
            if compression not in DECOMPRESSORS:
                raise _Damage(f"chunk compression {compression!r} unsupported")
            raw = DECOMPRESSORS[compression](bytes(buf[pos + 8 : pos + 8 + csize]), size)
            if len(raw) != size or (crc and zlib.crc32(raw) != crc):
                raise _Damage("chunk checksum mismatch")
            yield from records(io.BytesIO(raw), size, " in a chunk")

    with path.open("rb") as f:
        if f.read(8) != MCAP_MAGIC:
            raise _Damage("not an MCAP file")
        yield from records(f, None, "")


def _ros1_header(buf: bytes) -> dict[str, bytes]:
    fields, pos = {}, 0
    while pos < len(buf):
        (n,) = struct.unpack_from("<I", buf, pos)
        item = buf[pos + 4 : pos + 4 + n]
        if len(item) != n or b"=" not in item:
            raise _Damage("record header damaged")
        name, value = item.split(b"=", 1)
        fields[name.decode()] = value
        pos += 4 + n
    return fields


def _ros1_scan(path: Path, connections: dict[int, _RawConnection]) -> Iterator[tuple[int, int, bytes]]:
    """Yields (connection id, log time ns, raw message) in file order, filling ``connections``.
    Ends normally at the index after the last chunk; raises _Damage where the data stop (the
    readable beginning of a cut, uncompressed chunk is still yielded)."""
    import bz2
    import io

    from rosbags.typesys.msg import normalize_msgtype

    def records(f: IO[bytes], end: int | None, where: str) -> Iterator[tuple[dict[str, bytes], bytes, bool]]:
        while end is None or f.tell() < end:
            size = f.read(4)
            if not size and end is None:
                raise _Damage("file ends without the bag index")
            if len(size) != 4:
                raise _Damage(f"record{where} cut short")
            (hlen,) = struct.unpack("<I", size)
            header = _ros1_header(_read(f, hlen, f"record header{where}"))
            (dlen,) = struct.unpack("<I", _read(f, 4, f"record{where}"))
            data = f.read(dlen)
            complete = len(data) == dlen
            yield header, data, complete
            if not complete:
                raise _Damage(f"record{where} cut short ({len(data)} of {dlen} bytes)")

    def connection(h: dict[str, bytes], d: bytes) -> None:
        (cid,) = struct.unpack("<I", h["conn"])
        info = _ros1_header(d)
        msgtype = normalize_msgtype(info["type"].decode())
        connections.setdefault(
            cid, _RawConnection(h["topic"].decode(), msgtype, "msg", info.get("message_definition", b"").decode())
        )

    def chunk_messages(header: dict[str, bytes], data: bytes, complete: bool) -> Iterator[tuple[int, int, bytes]]:
        compression = header.get("compression", b"none").decode()
        if compression == "none":
            raw = data
        elif not complete:
            return
        elif compression == "bz2":
            raw = bz2.decompress(data)
        elif compression == "lz4":
            import lz4.frame

            raw = lz4.frame.decompress(data)
        else:
            raise _Damage(f"chunk compression {compression!r} unsupported")
        try:
            for h, d, whole in records(io.BytesIO(raw), len(raw), " in a chunk"):
                op = h.get("op", b"\0")[0]
                if op == 7 and whole:
                    connection(h, d)
                elif op == 2 and whole:
                    sec, nsec = struct.unpack("<II", h["time"])
                    yield struct.unpack("<I", h["conn"])[0], sec * 1_000_000_000 + nsec, d
        except (_Damage, struct.error, KeyError):
            if complete:
                raise

    with path.open("rb") as f:
        if f.readline() != ROS1_MAGIC:
            raise _Damage("not a ROS 1 bag")
        for h, d, complete in records(f, None, ""):
            op = h.get("op", b"\0")[0]
            if op == 5:  # chunk
                yield from chunk_messages(h, d, complete)
            elif op == 7 and complete:
                connection(h, d)
            elif op == 6:  # chunk info: the index after the chunks; the data are whole
                return

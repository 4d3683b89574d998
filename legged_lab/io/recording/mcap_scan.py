"""One linear pass over an MCAP file that keeps the schemas, channels, metadata and messages.

The mcap library's reader parses every record field by field in Python and costs ~15 µs per
message, more than all the reader's own checks together, so the reader scans the file itself:
one linear pass over the data section (records are opcode u8, length u64, content), inflating
each chunk once and slicing messages out of it with struct. Index and summary records are not
needed for a full read and are skipped. Writing uses the mcap library.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable
from dataclasses import dataclass

from legged_lab.io.recording.errors import RecordingError

_MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_METADATA, _OP_DATA_END = 0x0C, 0x0F
_U32 = struct.Struct("<I")
_OPLEN = struct.Struct("<BQ")
_MSG_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log_time, publish_time
_U16 = struct.Struct("<H")
_U16U16 = struct.Struct("<HH")
_U64 = struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQI")  # start time, end time, uncompressed size, crc


class _Corrupt(Exception):
    """The file breaks the MCAP record structure at some byte offset."""


@dataclass
class _Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class _Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str


@dataclass
class _Metadata:
    name: str
    metadata: dict[str, str]


def _mcap_str(buf: bytes, off: int, end: int) -> tuple[str, int]:
    if off + 4 > end:
        raise _Corrupt("string length past the end of its record")
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    if off + n > end:
        raise _Corrupt("string past the end of its record")
    return buf[off : off + n].decode("utf-8"), off + n


def _mcap_map(buf: bytes, off: int, end: int) -> tuple[dict[str, str], int]:
    if off + 4 > end:
        raise _Corrupt("map length past the end of its record")
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    stop = off + n
    if stop > end:
        raise _Corrupt("map past the end of its record")
    out = {}
    while off < stop:
        k, off = _mcap_str(buf, off, stop)
        v, off = _mcap_str(buf, off, stop)
        out[k] = v
    return out, stop


class _McapScan:
    """One linear pass over an MCAP file, keeping the messages of the topics we want.

    After :meth:`run`: ``metadata`` (all metadata records), ``channels`` and ``schemas`` by
    id, ``topics`` (every topic seen) and ``messages[topic]`` = [(log_time ns, data, channel
    id)] in file order.
    """

    def __init__(self, path: str, wanted: Iterable[str]):
        self.path = path
        self.wanted = set(wanted)
        self.metadata: list[_Metadata] = []
        self.schemas: dict[int, _Schema] = {}
        self.channels: dict[int, _Channel] = {}
        self.topics: set[str] = set()
        self.messages: dict[str, list[tuple[int, bytes, int]]] = {t: [] for t in self.wanted}
        self._keep: dict[int, list] = {}  # channel id -> message list of a wanted topic

    def run(self) -> None:
        with open(self.path, "rb") as f:
            if f.read(8) != _MAGIC:
                raise RecordingError("not an MCAP file (bad magic bytes)", path=self.path)
            pos = 8
            while True:
                head = f.read(9)
                if len(head) < 9:
                    raise RecordingError(
                        f"MCAP file is truncated: it ends at byte {pos + len(head)} without "
                        "a DataEnd or Footer record (was the writer closed?)",
                        path=self.path,
                    )
                op, n = _OPLEN.unpack(head)
                if op in (_OP_DATA_END, _OP_FOOTER):
                    return  # the summary section holds nothing a full read needs
                if op in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_METADATA):
                    body = f.read(n)
                    if len(body) < n:
                        raise RecordingError(
                            f"MCAP file is truncated inside the record at byte {pos}",
                            path=self.path,
                        )
                    try:
                        if op == _OP_CHUNK:
                            self._chunk(body)
                        elif op == _OP_METADATA:
                            name, off = _mcap_str(body, 0, n)
                            md, _ = _mcap_map(body, off, n)
                            self.metadata.append(_Metadata(name, md))
                        else:
                            self._records(body, 0, n, op_first=(op, 0, n))
                    except (_Corrupt, struct.error, UnicodeDecodeError) as e:
                        raise RecordingError(
                            f"corrupt MCAP record at byte {pos}: {e}", path=self.path
                        ) from None
                else:
                    f.seek(n, os.SEEK_CUR)  # header, indexes, attachments, unknown records
                pos += 9 + n

    def _chunk(self, body: bytes) -> None:
        n = len(body)
        if n < _CHUNK_HEAD.size:
            raise _Corrupt("chunk too short")
        _t0, _t1, size, _crc = _CHUNK_HEAD.unpack_from(body, 0)
        compression, off = _mcap_str(body, _CHUNK_HEAD.size, n)
        if off + 8 > n:
            raise _Corrupt("chunk records length past the end of the chunk")
        (m,) = _U64.unpack_from(body, off)
        off += 8
        if off + m > n:
            raise _Corrupt("chunk records past the end of the chunk")
        raw = body[off : off + m]
        if compression == "zstd":
            import zstandard

            try:
                data = zstandard.ZstdDecompressor().decompress(raw, max_output_size=size)
            except zstandard.ZstdError as e:
                raise _Corrupt(f"zstd chunk cannot be decompressed ({e})") from None
        elif compression == "lz4":
            import lz4.frame

            try:
                data = lz4.frame.decompress(raw)
            except RuntimeError as e:
                raise _Corrupt(f"lz4 chunk cannot be decompressed ({e})") from None
        elif compression == "":
            data = raw
        else:
            raise _Corrupt(f"unsupported chunk compression {compression!r}")
        if len(data) != size:
            raise _Corrupt(f"chunk inflates to {len(data)} bytes, its header says {size}")
        self._records(data, 0, len(data))

    def _records(self, buf: bytes, off: int, end: int, op_first: tuple | None = None) -> None:
        """Parse schema, channel and message records in buf[off:end] (a chunk, or one record)."""
        keep = self._keep
        unpack_oplen = _OPLEN.unpack_from
        unpack_msg = _MSG_HEAD.unpack_from
        while off < end:
            if op_first is not None:  # a top-level record whose body is buf[off:end]
                op, start, rend = op_first
                op_first = None
            else:
                if off + 9 > end:
                    raise _Corrupt("record header past the end of the chunk")
                op, n = unpack_oplen(buf, off)
                start = off + 9
                rend = start + n
                if rend > end:
                    raise _Corrupt("record past the end of the chunk")
            off = rend
            if op == _OP_MESSAGE:
                if rend - start < 22:
                    raise _Corrupt("message record too short")
                cid, _seq, log_time, _pub = unpack_msg(buf, start)
                lst = keep.get(cid)
                if lst is None:
                    if cid not in self.channels:
                        raise _Corrupt(f"message on channel {cid}, which was never defined")
                    continue
                lst.append((log_time, buf[start + 22 : rend], cid))
            elif op == _OP_CHANNEL:
                cid, sid = _U16U16.unpack_from(buf, start)
                topic, p = _mcap_str(buf, start + 4, rend)
                enc, p = _mcap_str(buf, p, rend)
                if sid != 0 and sid not in self.schemas:
                    raise _Corrupt(f"channel {cid} uses schema {sid}, which was never defined")
                self.channels[cid] = _Channel(cid, sid, topic, enc)
                self.topics.add(topic)
                if topic in self.wanted:
                    keep[cid] = self.messages[topic]
            elif op == _OP_SCHEMA:
                (sid,) = _U16.unpack_from(buf, start)
                name, p = _mcap_str(buf, start + 2, rend)
                enc, p = _mcap_str(buf, p, rend)
                if p + 4 > rend:
                    raise _Corrupt("schema data length past the end of its record")
                (n,) = _U32.unpack_from(buf, p)
                if p + 4 + n > rend:
                    raise _Corrupt("schema data past the end of its record")
                self.schemas[sid] = _Schema(sid, name, enc, bytes(buf[p + 4 : p + 4 + n]))

"""One linear pass over an MCAP file that keeps the schemas, channels, metadata and messages.

The mcap library's reader parses every record field by field in Python and costs ~15 µs per
message, more than all the reader's own checks together, so the reader scans the file itself:
one linear pass over the data section (records are opcode u8, length u64, content), inflating
each chunk once and slicing messages out of it with struct. Index and summary records are not
needed for a full read and are skipped.

The file is read whole, so every length is checked against the bytes that are there before
anything is allocated, and every CRC the file carries is verified (one ``zlib.crc32`` per chunk,
one over the data section, one over the summary). A file that does not end with the footer and
magic was cut off; the scan keeps what precedes the cut and notes it in ``cut_off`` for the
reader to refuse or recover. Writing uses the mcap library.
"""

from __future__ import annotations

import struct
import zlib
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
_U64U64 = struct.Struct("<QQ")
_FOOTER = struct.Struct("<QQI")  # summary start, summary offset start, summary crc
_FOOTER_RECORD = 9 + _FOOTER.size
#: Bound on a chunk's uncompressed size, so that a corrupt size field cannot ask for terabytes.
_MAX_CHUNK_BYTES = 1 << 30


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


def _inflate(compression: str, raw: memoryview, size: int) -> bytes:
    """A chunk's records, decompressed (at most ``size`` bytes)."""
    if compression == "zstd":
        import zstandard

        try:
            declared = zstandard.frame_content_size(raw)
            if declared not in (-1, size):
                raise _Corrupt(f"zstd frame says {declared} bytes, the chunk header {size}")
            return zstandard.ZstdDecompressor().decompress(raw, max_output_size=size)
        except zstandard.ZstdError as e:
            raise _Corrupt(f"zstd chunk cannot be decompressed ({e})") from None
    if compression == "lz4":
        import lz4.frame

        try:
            return lz4.frame.decompress(raw)
        except (RuntimeError, MemoryError) as e:
            raise _Corrupt(f"lz4 chunk cannot be decompressed ({e})") from None
    if compression == "":
        return bytes(raw)
    raise _Corrupt(f"unsupported chunk compression {compression!r}")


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


@dataclass
class _CutOff:
    """Where a file that lacks its MCAP footer ends, and what of it was read.

    ``at``: byte offset of the first incomplete record (None: the data section is complete, only
    the summary after it is cut). ``partial``: (start, end) log times in ns of a chunk cut in the
    middle, when its header survived, else None.
    """

    size: int
    at: int | None
    partial: tuple[int, int] | None


class _McapScan:
    """One linear pass over an MCAP file, keeping the messages of the topics we want.

    After :meth:`run`: ``metadata`` (all metadata records), ``channels`` and ``schemas`` by
    id, ``topics`` (every topic seen) and ``messages[topic]`` = [(log_time ns, data, channel
    id)] in file order; ``cut_off`` is a :class:`_CutOff` for a file without its footer, else
    None. Every length is checked against the bytes that are there, and every CRC the file
    carries (chunk, data section, summary) is verified.
    """

    def __init__(self, path: str, wanted: Iterable[str]):
        self.path = path
        self.wanted = set(wanted)
        self.metadata: list[_Metadata] = []
        self.schemas: dict[int, _Schema] = {}
        self.channels: dict[int, _Channel] = {}
        self.topics: set[str] = set()
        self.messages: dict[str, list[tuple[int, bytes, int]]] = {t: [] for t in self.wanted}
        self.cut_off: _CutOff | None = None
        self._keep: dict[int, list] = {}  # channel id -> message list of a wanted topic

    def _error(self, pos: int, problem: str, expected: str | None = None) -> RecordingError:
        return RecordingError(f"corrupt MCAP record at byte {pos}: {problem}", path=self.path,
                              expected=expected)

    def run(self) -> None:
        with open(self.path, "rb") as f:
            buf = f.read()
        if not buf.startswith(_MAGIC):
            raise RecordingError("not an MCAP file (bad magic bytes)", path=self.path)
        size = len(buf)
        footer = size - 8 - _FOOTER_RECORD
        complete = size >= 16 + _FOOTER_RECORD and buf.endswith(_MAGIC) and buf[footer] == _OP_FOOTER
        pos = 8
        while True:
            if pos + 9 > size:
                return self._cut(buf, pos, complete, None)
            op, n = _OPLEN.unpack_from(buf, pos)
            start, end = pos + 9, pos + 9 + n
            if end > size:
                if complete:
                    raise self._error(pos, f"opcode {op} claims {n} bytes, but the file has {size - start} "
                                      "after its header", f"at most {size - start} bytes")
                return self._cut(buf, pos, complete, op)
            if op == _OP_DATA_END:
                self._check_data_crc(buf, pos, start, end)
                if not complete:
                    return self._cut(buf, None, complete, None)
                return self._check_summary(buf, end, footer)
            if op == _OP_FOOTER:
                raise self._error(pos, "footer before any DataEnd record",
                                  "a DataEnd record ending the data section")
            if op in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_METADATA):
                try:
                    if op == _OP_CHUNK:
                        self._chunk(buf, start, end)
                    elif op == _OP_METADATA:
                        name, off = _mcap_str(buf, start, end)
                        md, _ = _mcap_map(buf, off, end)
                        self.metadata.append(_Metadata(name, md))
                    else:
                        self._records(buf, start, end, op_first=(op, start, end))
                except (_Corrupt, struct.error, UnicodeDecodeError) as e:
                    raise self._error(pos, str(e)) from None
            pos = end  # header, indexes, attachments and unknown records are not needed

    def _cut(self, buf: bytes, at: int | None, complete: bool, op: int | None) -> None:
        """The file ends without its footer: note what is missing (the reader decides)."""
        if complete:
            raise self._error(len(buf) - 8 - _FOOTER_RECORD, "the data section runs into the footer",
                              "a DataEnd record ending the data section")
        partial = None
        if op == _OP_CHUNK and at is not None and at + 9 + 16 <= len(buf):
            partial = _U64U64.unpack_from(buf, at + 9)
        self.cut_off = _CutOff(len(buf), at, partial)

    def _check_data_crc(self, buf: bytes, pos: int, start: int, end: int) -> None:
        if end - start < 4:
            raise self._error(pos, "DataEnd record too short")
        (crc,) = _U32.unpack_from(buf, start)
        if crc and zlib.crc32(memoryview(buf)[:pos]) != crc:
            raise self._error(pos, "the data section's CRC does not match its bytes (the file is corrupt)",
                              f"CRC-32 {crc:#010x} as the DataEnd record says")

    def _check_summary(self, buf: bytes, data_end: int, footer: int) -> None:
        """The footer's summary offset and CRC (the summary itself is not needed to read)."""
        op, n = _OPLEN.unpack_from(buf, footer)
        summary_start, _offsets, crc = _FOOTER.unpack_from(buf, footer + 9)
        if n != _FOOTER.size or (summary_start and summary_start != data_end) or data_end > footer:
            raise self._error(footer, f"footer (length {n}, summary start {summary_start}) does not fit "
                              f"the data section, which ends at byte {data_end}",
                              f"length {_FOOTER.size} and summary start 0 or {data_end}")
        if crc and zlib.crc32(memoryview(buf)[summary_start or footer : footer + 9 + 16]) != crc:
            raise self._error(footer, "the summary's CRC does not match its bytes (the file is corrupt)",
                              f"CRC-32 {crc:#010x} as the footer says")

    def _chunk(self, buf: bytes, start: int, end: int) -> None:
        if end - start < _CHUNK_HEAD.size:
            raise _Corrupt("chunk too short")
        _t0, _t1, size, crc = _CHUNK_HEAD.unpack_from(buf, start)
        compression, off = _mcap_str(buf, start + _CHUNK_HEAD.size, end)
        if off + 8 > end:
            raise _Corrupt("chunk records length past the end of the chunk")
        (m,) = _U64.unpack_from(buf, off)
        off += 8
        if m > end - off:
            raise _Corrupt(f"chunk records ({m} bytes) past the end of the chunk ({end - off} bytes left)")
        if size > _MAX_CHUNK_BYTES:
            raise _Corrupt(f"chunk claims {size} bytes uncompressed; expected at most {_MAX_CHUNK_BYTES}")
        raw = memoryview(buf)[off : off + m]
        data = _inflate(compression, raw, size)
        if len(data) != size:
            raise _Corrupt(f"chunk inflates to {len(data)} bytes, its header says {size}")
        if crc and zlib.crc32(data) != crc:
            raise _Corrupt("chunk CRC does not match its data (the file is corrupt); "
                           f"expected CRC-32 {crc:#010x}")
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

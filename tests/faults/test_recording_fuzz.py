"""Seeded random corruptions of a valid recording, in both encodings, read back by read_recording.

Each corruption must end as a RecordingError that names the file, or be accepted only where the
read returns exactly the original's values (the corruption hit bytes the reader does not use).
Anything else (other values accepted, another exception) is counted against the group.

Kinds: a flipped byte, a cut-off file, inserted or deleted bytes, a changed field of an MCAP
record (a record length, a chunk's times, size, CRC or record length, a string length), and a
changed value inside a message (a digit of a JSON number, a byte of a CDR float or length
prefix), with the chunk recompressed and its CRC left as it was.
"""

from __future__ import annotations

import struct
from collections import Counter

import numpy as np
import pytest
import zstandard
from recordings import make_recording, same_values

from legged_lab.io.recording import RecordingError, read_recording, write_recording

GROUPS = 10
PER_GROUP = 30
KINDS = ("flip", "truncate", "insert", "delete", "record_field", "message_value")
_OPLEN = struct.Struct("<BQ")
_CHUNK_HEAD = struct.Struct("<QQQI")


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    """{encoding: (file bytes, the Recording read from them)} of one valid recording."""
    out = {}
    for encoding in ("json", "ros2"):
        path = tmp_path_factory.mktemp("fuzz") / f"orig_{encoding}.mcap"
        write_recording(path, make_recording(T=24), encoding=encoding)
        out[encoding] = (path.read_bytes(), read_recording(path))
    return out


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, length) of each top-level record after the leading magic."""
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        op, n = _OPLEN.unpack_from(data, pos)
        out.append((pos, op, n))
        pos += 9 + n
    return out


def _record_field(data: bytearray, rng: np.random.Generator) -> str:
    """Overwrite one field of a top-level record with a random or nearby value (two times in
    three a record of the data section, which the reader uses; else one of the summary)."""
    records = _records(bytes(data))
    data_end = next(i for i, (_, op, _) in enumerate(records) if op == 15)
    pick = rng.integers(data_end) if rng.random() < 2 / 3 else rng.integers(data_end, len(records))
    pos, op, n = records[pick]
    fields = [("length", pos + 1, "<Q")]
    if op == 6:  # chunk: start time, end time, uncompressed size, crc, compression length, records length
        head = pos + 9
        fields += [("start_time", head, "<Q"), ("end_time", head + 8, "<Q"),
                   ("uncompressed_size", head + 16, "<Q"), ("crc", head + 24, "<I"),
                   ("compression_len", head + 28, "<I")]
        (clen,) = struct.unpack_from("<I", data, head + 28)
        fields.append(("records_len", head + 32 + clen, "<Q"))
    elif op in (3, 4, 12) and n >= 8:
        fields.append(("first_string_len", pos + 9 + (2 if op == 3 else 4 if op == 4 else 0), "<I"))
    name, off, fmt = fields[rng.integers(len(fields))]
    (old,) = struct.unpack_from(fmt, data, off)
    bits = 8 * struct.calcsize(fmt)
    choice = rng.integers(4)
    new = [(1 << bits) - 1, old + 1, max(old - 1, 0), int(rng.integers(0, 1 << min(bits, 62)))][choice]
    new %= 1 << bits
    struct.pack_into(fmt, data, off, new)
    return f"record_field op={op} {name} {old}->{new}"


def _message_value(data: bytearray, rng: np.random.Generator, encoding: str) -> tuple[bytearray, str]:
    """Change one value inside one message of a zstd chunk; recompress, keep the old CRC."""
    chunks = [(p, n) for p, op, n in _records(bytes(data)) if op == 6]
    pos, n = chunks[rng.integers(len(chunks))]
    head = pos + 9
    t0, t1, size, crc = _CHUNK_HEAD.unpack_from(data, head)
    (clen,) = struct.unpack_from("<I", data, head + 28)
    rec_off = head + 32 + clen
    (m,) = struct.unpack_from("<Q", data, rec_off)
    raw = bytearray(zstandard.ZstdDecompressor().decompress(bytes(data[rec_off + 8 : rec_off + 8 + m])))
    msgs, p = [], 0
    while p + 9 <= len(raw):
        op, k = _OPLEN.unpack_from(raw, p)
        if op == 5:
            msgs.append((p + 9 + 22, p + 9 + k))
        p += 9 + k
    a, b = msgs[rng.integers(len(msgs))]
    if encoding == "json":
        digits = [i for i in range(a, b) if chr(raw[i]).isdigit()]
        i = digits[rng.integers(len(digits))]
        raw[i] = ord(str((int(chr(raw[i])) + 1 + rng.integers(9)) % 10))
        what = "json digit"
    else:
        i = int(rng.integers(a + 4, b))
        raw[i] ^= int(rng.integers(1, 256))
        what = "cdr byte"
    comp = zstandard.compress(bytes(raw))
    chunk = bytearray(_CHUNK_HEAD.pack(t0, t1, len(raw), crc)) + data[head + 28 : rec_off]
    chunk += struct.pack("<Q", len(comp)) + comp
    new = data[:pos] + _OPLEN.pack(6, len(chunk)) + chunk + data[pos + 9 + n :]
    return new, f"message_value {what} at {i - a} of a {b - a}-byte message"


def corrupt(data: bytes, encoding: str, seed: int) -> tuple[bytes, str, str]:
    """(corrupted bytes, kind, what was done) for one seed."""
    rng = np.random.default_rng(seed)
    kind = KINDS[seed % len(KINDS)]
    buf = bytearray(data)
    if kind == "flip":
        i = int(rng.integers(len(buf)))
        buf[i] ^= int(rng.integers(1, 256))
        return bytes(buf), kind, f"flip byte {i}"
    if kind == "truncate":
        i = int(rng.integers(len(buf)))
        return bytes(buf[:i]), kind, f"truncate to {i}"
    if kind == "insert":
        i, k = int(rng.integers(len(buf))), int(rng.integers(1, 9))
        return bytes(buf[:i] + rng.bytes(k) + buf[i:]), kind, f"insert {k} at {i}"
    if kind == "delete":
        i, k = int(rng.integers(len(buf))), int(rng.integers(1, 9))
        return bytes(buf[:i] + buf[i + k :]), kind, f"delete {k} at {i}"
    if kind == "record_field":
        what = _record_field(buf, rng)
        return bytes(buf), kind, what
    new, what = _message_value(buf, rng, encoding)
    return bytes(new), kind, what


def classify(path, data: bytes, original) -> str:
    """'clear_error', 'same_values', 'silent_wrong' or 'traceback' for one corrupted file."""
    path.write_bytes(data)
    try:
        rec = read_recording(path)
    except RecordingError as e:
        return "clear_error" if str(path) in str(e) else "silent_wrong"
    except Exception:  # noqa: BLE001 - anything else escaping is what this test looks for
        return "traceback"
    return "same_values" if same_values(rec, original) else "silent_wrong"


@pytest.mark.parametrize("group", range(GROUPS))
def test_random_corruptions_are_refused_or_harmless(fault, originals, tmp_path, group):
    counts: Counter = Counter()
    bad = []
    for k in range(PER_GROUP):
        seed = group * PER_GROUP + k
        encoding = ("json", "ros2")[(seed // len(KINDS)) % 2]
        data, original = originals[encoding]
        corrupted, kind, what = corrupt(data, encoding, seed)
        outcome = classify(tmp_path / f"c{seed}.mcap", corrupted, original)
        counts[outcome] += 1
        if outcome in ("silent_wrong", "traceback"):
            bad.append(f"seed {seed} {encoding} {what}: {outcome}")
    detail = f"{dict(sorted(counts.items()))}; " + "; ".join(bad)
    worst = "traceback" if counts["traceback"] else "silent_wrong"
    fault.tally(counts)
    fault.check(not bad, worst, detail, good_category="clear_error")

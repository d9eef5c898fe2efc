"""Seeded damage for the fuzz harness (``benchmarks/fuzz.py``) and its sample in the tests.

Each mutation takes the bytes of an intact log (or the text of a side input) and a
``random.Random`` and returns the damaged bytes and a short description. The same seed gives
the same damage, so a failing case is replayed with its seed alone.

Log mutations (:data:`LOG_MUTATIONS`): ``truncate`` (cut at a random byte), ``bitflip``
(1-16 flipped bits after the magic), ``zero4k`` (one to three 4 KiB regions zeroed),
``len31`` / ``len63`` (a length field of the format's record framing, where it can be found,
set to 2^31 or 2^63), ``duplicate`` (a region copied over another one or inserted),
``junk_after_magic`` (random bytes after a valid magic), ``junk_block`` (a random block in
the middle). metadata.yaml of a rosbag2 folder (:data:`YAML_MUTATIONS`): wrong types where a
path belongs, missing keys, alias bombs, a file listed twice, a split file that is a folder.
"""

from __future__ import annotations

import random
import struct
from collections.abc import Callable

#: Magic length of each log form, so that bit flips and junk land behind it.
MAGIC_LEN = {"mcap": 8, "bag": 13, "db3": 16, "ulg": 16, "bin": 3}


def _length_fields(form: str, data: bytes) -> list[tuple[int, int]]:
    """(offset, width) of the length fields of the format's record framing (may be [])."""
    out: list[tuple[int, int]] = []
    n = len(data)
    if form == "mcap":  # opcode (1) + record length (8, LE) + body
        pos = 8
        while pos + 9 <= n and len(out) < 4000:
            (size,) = struct.unpack_from("<Q", data, pos + 1)
            out.append((pos + 1, 8))
            if size > n:
                break
            pos += 9 + size
    elif form == "bag":  # header_len (4) + header (fields: len (4) + name=value) + data_len (4)
        pos = 13
        while pos + 4 <= n and len(out) < 4000:
            (hl,) = struct.unpack_from("<I", data, pos)
            out.append((pos, 4))
            f = pos + 4
            while f + 4 <= min(pos + 4 + hl, n):
                (fl,) = struct.unpack_from("<I", data, f)
                out.append((f, 4))
                f += 4 + fl
            d = pos + 4 + hl
            if d + 4 > n:
                break
            (dl,) = struct.unpack_from("<I", data, d)
            out.append((d, 4))
            pos = d + 4 + dl
    elif form == "ulg":  # msg_size (2, LE) + msg_type (1) + body
        pos = 16
        while pos + 3 <= n and len(out) < 20000:
            (size,) = struct.unpack_from("<H", data, pos)
            out.append((pos, 2))
            pos += 3 + size
    elif form == "bin":  # FMT (0x80) records: A3 95 80 type length name ...
        pos = data.find(b"\xa3\x95\x80")
        while pos >= 0 and len(out) < 200:
            out.append((pos + 4, 1))
            pos = data.find(b"\xa3\x95\x80", pos + 3)
    return out


def _at(r: random.Random, data: bytes, lo: int) -> int:
    return r.randrange(lo, max(lo + 1, len(data)))


def truncate(data: bytes, r: random.Random, form: str) -> tuple[bytes, str]:
    k = r.randrange(0, len(data))
    return data[:k], f"cut at byte {k} of {len(data)}"


def bitflip(data: bytes, r: random.Random, form: str) -> tuple[bytes, str]:
    b = bytearray(data)
    lo = min(MAGIC_LEN.get(form, 0), len(b) - 1)
    flips = []
    for _ in range(r.randint(1, 16)):
        i = _at(r, data, lo)
        if i < len(b):
            bit = r.randrange(8)
            b[i] ^= 1 << bit
            flips.append(i)
    return bytes(b), f"bits flipped at {sorted(flips)}"


def zero4k(data: bytes, r: random.Random, form: str) -> tuple[bytes, str]:
    b = bytearray(data)
    where = []
    for _ in range(r.randint(1, 3)):
        a = r.randrange(0, max(1, len(b) // 4096 + 1)) * 4096
        b[a : a + 4096] = bytes(len(b[a : a + 4096]))
        where.append(a)
    return bytes(b), f"4 KiB zeroed at {sorted(where)}"


def _length(value: int) -> Callable[[bytes, random.Random, str], tuple[bytes, str]]:
    def mutate(data: bytes, r: random.Random, form: str) -> tuple[bytes, str]:
        fields = _length_fields(form, data)
        b = bytearray(data)
        if fields and r.random() < 0.85:
            off, width = r.choice(fields)
        else:
            off, width = _at(r, data, MAGIC_LEN.get(form, 0)), r.choice((4, 8))
        v = min(value, (1 << (8 * width)) - 1)
        b[off : off + width] = v.to_bytes(width, "little")[: len(b[off : off + width])]
        return bytes(b), f"length field ({width} B) at {off} set to {v}"

    return mutate


def duplicate(data: bytes, r: random.Random, form: str) -> tuple[bytes, str]:
    size = r.choice((64, 512, 4096, 65536))
    a = r.randrange(0, max(1, len(data) - size))
    c = r.randrange(MAGIC_LEN.get(form, 0), max(MAGIC_LEN.get(form, 0) + 1, len(data)))
    region = data[a : a + size]
    if r.random() < 0.5:
        return data[:c] + region + data[c:], f"{len(region)} B from {a} inserted at {c}"
    return (data[:c] + region + data[c + len(region):],
            f"{len(region)} B from {a} copied over {c}")


def junk_after_magic(data: bytes, r: random.Random, form: str) -> tuple[bytes, str]:
    m = MAGIC_LEN.get(form, 0)
    n = r.choice((64, 4096, len(data)))
    return data[:m] + r.randbytes(n), f"{n} random bytes after the magic"


def junk_block(data: bytes, r: random.Random, form: str) -> tuple[bytes, str]:
    n = r.choice((16, 256, 2000, 20000))
    a = _at(r, data, MAGIC_LEN.get(form, 0))
    return data[:a] + r.randbytes(n) + data[a + n:], f"{n} random bytes at {a}"


LOG_MUTATIONS: dict[str, Callable[[bytes, random.Random, str], tuple[bytes, str]]] = {
    "truncate": truncate, "bitflip": bitflip, "zero4k": zero4k,
    "len31": _length(1 << 31), "len63": _length(1 << 63), "duplicate": duplicate,
    "junk_after_magic": junk_after_magic, "junk_block": junk_block,
}


def mutate_log(data: bytes, form: str, seed: int) -> tuple[bytes, str, str]:
    """Damage ``data`` (a log of ``form``) by the mutation the seed picks.

    Returns (damaged bytes, mutation name, description).
    """
    r = random.Random(seed)
    name = r.choice(sorted(LOG_MUTATIONS))
    out, what = LOG_MUTATIONS[name](data, r, form)
    return out, name, what


# ---------------------------------------------------------------- rosbag2 metadata.yaml
ALIAS_BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]\n"
    for i in range(8))


def _yaml_variants(text: str, db3: str) -> list[tuple[str, str]]:
    """(name, new metadata.yaml text) variants of a sqlite3 bag's metadata."""
    bad_paths = ["5", "[1, 2]", "null", "{a: 1}", "''", "/", "../../etc/passwd", "true"]
    out = []
    for v in bad_paths:
        out.append((f"path={v}", text.replace(f"path: {db3}", f"path: {v}", 1)))
        out.append((f"relative={v}", text.replace(f"- {db3}", f"- {v}", 1)))
    out += [
        ("no path key", text.replace(f"path: {db3}", f"name: {db3}", 1)),
        ("no info key", text.replace("rosbag2_bagfile_information", "other_information", 1)),
        ("storage=5", text.replace("storage_identifier: sqlite3", "storage_identifier: 5", 1)),
        ("storage=list", text.replace("storage_identifier: sqlite3",
                                      "storage_identifier: [sqlite3]", 1)),
        ("self alias", "rosbag2_bagfile_information: &a\n  files: [*a]\n  "
                       "storage_identifier: sqlite3\n  relative_file_paths: *a\n"),
        ("alias bomb", ALIAS_BOMB + text),
        ("listed twice", text.replace(f"- {db3}", f"- {db3}\n  - {db3}", 1)),
        ("a number", "42\n"), ("a list", "- 1\n- 2\n"), ("null", "~\n"),
        ("binary", "\x00\xff\xfe garbage \x89"),
        ("deep", "rosbag2_bagfile_information: " + "[" * 2000 + "]" * 2000 + "\n"),
        ("counts wrong", text.replace("message_count:", "message_count: -", 1)),
        ("duration=str", text.replace("nanoseconds:", "nanoseconds: x", 1)),
    ]
    return out


def mutate_yaml(text: str, db3: str, seed: int) -> tuple[str | bytes, str]:
    """A damaged metadata.yaml of a sqlite3 bag folder whose database is ``db3``.

    Returns (text or bytes, description); bytes for byte-level damage (bit flips).
    """
    r = random.Random(seed)
    variants = _yaml_variants(text, db3)
    if r.random() < 0.25:
        data, what = bitflip(text.encode(), r, "")
        return data, "yaml " + what
    name, new = r.choice(variants)
    return new, f"metadata.yaml: {name}"

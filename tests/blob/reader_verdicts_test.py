#!/usr/bin/env python3
"""The three blob readers agree: the C runtime (carm_load), the C++ reader (decode_blob) and
the Python decoder (tools/carm_blob_dump.py) give the same accept / reject verdict on the
same files, and the writer (encode_blob) refuses exactly the META strings they refuse.

    reader_verdicts_test.py TOOL GOLDEN_DIR VERDICTS_EXE

The files are CRC-fixed corruptions of every golden blob (file_size and CRC recomputed, so
that each corruption reaches the field checks of docs/blob-format.md section 4):
- every single-bit flip after the magic;
- every byte replaced by each of a few values that sit on rule boundaries (0x00, 0x1F,
  0x20, 0x7E, 0x7F, 0x80, 0xC0, 0xED, 0xF4, 0xFF);
- every value 0 .. 255 of every tag byte (section 2.2: 0x20 .. 0x7E only) and of every META
  string byte (section 3.7: UTF-8, no NUL);
- two-byte sequences at the start of the device string: overlong forms, surrogates, code
  points above U+10FFFF, truncated sequences, and valid ones.
Exit 0 pass, 1 fail, 77 skip.
"""
import glob
import os
import struct
import subprocess
import sys

from blob_test_support import load_tool, with_crc

SUBSTITUTES = (0x00, 0x1F, 0x20, 0x7E, 0x7F, 0x80, 0xC0, 0xED, 0xF4, 0xFF)
# Starts of a device string: (bytes, valid UTF-8?) -- the readers' verdict must match.
PAIRS = [(b"\xc0\x80", False), (b"\xc1\xbf", False), (b"\xe0\x80", False),
         (b"\xed\xa0", False), (b"\xf4\x90", False), (b"\xf5\x80", False),
         (b"\xc2\x80", True), (b"\xc3\xa9", True), (b"\x00A", False), (b"A\x00", False)]


def substituted(buf, at, value):
    b = bytearray(buf)
    b[at:at + len(value)] = value
    return with_crc(b)


def run(exe, args, items):
    feed = b"".join(struct.pack("<I", len(c)) + c for c in items)
    p = subprocess.run([exe, *args], input=feed, capture_output=True)
    out = p.stdout.decode().splitlines()
    if p.returncode != 0 or len(out) != len(items):
        sys.exit(f"FAIL: {exe} {args} exit {p.returncode}, {len(out)} lines for {len(items)} "
                 f"items: {p.stderr.decode()}")
    return [line.split()[0] for line in out], out


def cases_of(dump, buf):
    """(description, corrupted blob, META string bytes or None)"""
    m = dump.decode(buf)
    tags = [s["offset"] for s in m["sections"]]
    meta = next(s for s in m["sections"] if s["tag"] == "META")
    strings, at = [], meta["offset"] + 16 + 80
    for _ in range(3):
        n = struct.unpack_from("<H", buf, at)[0]
        strings.append((at + 2, n))
        at += 2 + n
    for bit in range(8 * 8, 8 * (len(buf) - 4)):
        b = bytearray(buf)
        b[bit // 8] ^= 1 << (bit % 8)
        yield f"bit {bit} flipped", with_crc(b), None
    for at in range(8, len(buf) - 4):
        for v in SUBSTITUTES:
            if buf[at] != v:
                yield f"byte {at} = {v:#04x}", substituted(buf, at, bytes([v])), None
    for t in tags:
        for at in range(t, t + 4):
            for v in range(256):
                yield f"tag byte {at} = {v:#04x}", substituted(buf, at, bytes([v])), None
    dev_at, dev_len = strings[0]
    for at, n in strings:
        for k in range(n):
            for v in range(256):
                s = substituted(buf, at + k, bytes([v]))
                yield f"string byte {at + k} = {v:#04x}", s, s[at:at + n] if at == dev_at else None
    if dev_len >= 2:
        for pair, _ in PAIRS:
            s = substituted(buf, dev_at, pair)
            yield f"device starts {pair!r}", s, s[dev_at:dev_at + dev_len]


def main(tool, golden_dir, verdicts_exe):
    blobs = sorted(glob.glob(os.path.join(golden_dir, "*.carm")))
    if not blobs:
        print("SKIP: no golden blobs in", golden_dir)
        return 77
    dump = load_tool(tool)
    failures, total, accepted, kinds = 0, 0, 0, set()
    for path in blobs:
        name = os.path.basename(path)
        with open(path, "rb") as fh:
            buf = fh.read()
        cases = list(cases_of(dump, buf))
        files = [c[1] for c in cases]
        c_v, c_full = run(verdicts_exe, ["--runtime"], files)
        cpp_v, _ = run(verdicts_exe, [], files)
        devices = [(i, c[2]) for i, c in enumerate(cases) if c[2] is not None]
        w_v, _ = run(verdicts_exe, ["--writer", path], [d for _, d in devices])
        writer = dict(zip((i for i, _ in devices), w_v))
        for i, (what, data, _) in enumerate(cases):
            try:
                dump.decode(data)
                py = "ok"
            except dump.Invalid:
                py = "bad"
            verdicts = {"C runtime": c_v[i], "C++ reader": cpp_v[i], "Python decoder": py}
            if i in writer:
                verdicts["writer (device string)"] = writer[i]
            if len(set(verdicts.values())) != 1:
                failures += 1
                if failures <= 30:
                    print(f"FAIL {name} {what}: {verdicts} (C: {c_full[i]})")
            accepted += py == "ok"
            if c_v[i] == "bad":
                kinds.add(c_full[i].split()[1])
        total += len(cases)
        print(f"# {name}: {len(cases)} corruptions, {len(devices)} device strings also written")
    # The sweep must reach the field checks, not stop at the framing.
    for want in ("bad_value", "framing", "not_rotation", "reserved", "section_size"):
        if want not in kinds:
            failures += 1
            print(f"FAIL: no corruption was refused with {want}")
    print(f"{len(blobs)} golden blobs, {total} CRC-fixed corruptions, {accepted} accepted by all "
          f"readers, {failures} disagreements")
    return 1 if failures else 0


if __name__ == "__main__":
    if len(sys.argv) != 4:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(*sys.argv[1:]))

#!/usr/bin/env python3
"""Tests of tools/carm_blob_dump.py, the independent decoder.

    blob_dump_test.py TOOL GOLDEN_DIR GOLDEN_C VERDICTS_EXE [GOLDEN_DIR GOLDEN_C]...

Against truth its code did not produce: the golden blobs and JSON twins of the C++ writer,
and the golden vectors of the Eigen reference_eval (parsed from golden_v1.c, hex floats).
The first folder is v1.0 (its m3_deg4 and m1_12views get the field-level checks); further
pairs (v1.1 and golden_v1_1.c: the FLEX kind; v1.2 and golden_v1_2.c: mirrored read-outs)
get every check that names no model.
Exit 0 pass, 1 fail, 77 skip.
"""
import glob
import json
import math
import os
import re
import struct
import subprocess
import sys
import tempfile

from blob_test_support import load_tool, with_crc

REL_TOL = 1e-9  # reference_eval vs pure Python: same formulas, different rounding order
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def c_number(tok):
    tok = tok.strip().rstrip("u")
    return {"NAN": math.nan, "INFINITY": math.inf, "-INFINITY": -math.inf}.get(tok) or (
        float.fromhex(tok) if "0x" in tok and "p" in tok else float(int(tok, 0)))


def parse_golden_c(text):
    """{name: (kind, blob bytes, [query tuples])} from the generated C file."""
    models = {}
    for name, kind in re.findall(r'\{"(\w+)", (\d+), blob_', text):
        body = re.search(r"blob_%s\[\d+\] = \{(.*?)\};" % name, text, re.S).group(1)
        blob = bytes(int(x, 16) for x in body.replace("\n", " ").split(",") if x.strip())
        qbody = re.search(r"queries_%s\[\] = \{(.*?)\n\};" % name, text, re.S).group(1)
        toks = [t for t in qbody.replace("{", " ").replace("}", " ").split(",") if t.strip()]
        nums = [c_number(t) for t in toks]
        queries = [nums[i:i + 44] for i in range(0, len(nums), 44)]
        models[name] = (int(kind), blob, queries)
    return models


def close(a, b):
    scale = max(1.0, max(abs(x) for x in b))
    return all(abs(x - y) <= REL_TOL * max(abs(y), scale) for x, y in zip(a, b)) and len(a) == len(b)


def run(tool, *args):
    return subprocess.run([sys.executable, tool, *args], capture_output=True, text=True)


def corrupt_cases(buf):
    """A sample of truncations and single-bit flips (the C++ test sweeps all of them)."""
    n = len(buf)
    for cut in list(range(0, 40)) + list(range(40, n, 37)) + [n - 1]:
        yield f"truncated to {cut}", buf[:cut]
    for bit in range(0, 8 * n, 61):
        b = bytearray(buf)
        b[bit // 8] ^= 1 << (bit % 8)
        yield f"bit {bit} flipped", bytes(b)


def differential(dump, verdicts_exe, name, buf, stride):
    """Bit flips and truncations with file_size and CRC repaired, so that they reach the
    field checks: the Python decoder and the C++ reader must give the same verdict and the
    same offset. Returns the number of cases compared."""
    cases = []
    for bit in range(8 * 24, 8 * (len(buf) - 4), stride):  # the header is covered above
        b = bytearray(buf)
        b[bit // 8] ^= 1 << (bit % 8)
        cases.append((f"bit {bit}", with_crc(b)))
    for cut in range(32, len(buf) - 4):
        cases.append((f"cut at {cut}", with_crc(buf[:cut] + b"\0\0\0\0")))
    feed = b"".join(struct.pack("<I", len(c)) + c for _, c in cases)
    p = subprocess.run([verdicts_exe], input=feed, capture_output=True)
    cpp = p.stdout.decode().splitlines()
    check(p.returncode == 0 and len(cpp) == len(cases), f"{name}: blob_verdicts ran ({p.stderr})")
    accepted = 0
    for (what, data), theirs in zip(cases, cpp):
        try:
            dump.decode(data)
            mine = "ok"
            accepted += 1
        except dump.Invalid as e:
            mine = "bad %d %s" % (e.offset, e.field)
        check(mine == theirs, f"{name} {what}: Python says {mine!r}, C++ says {theirs!r}")
    print(f"# {name}: {len(cases)} re-CRC'd corruptions, {accepted} accepted by both decoders")
    return len(cases)


def main(tool, golden_dir, golden_c, verdicts_exe, *more):
    pairs = [(golden_dir, golden_c)] + list(zip(more[0::2], more[1::2]))
    blobs, golden = [], {}
    for folder, c_file in pairs:
        these = sorted(glob.glob(os.path.join(folder, "*.carm")))
        if not these or not os.path.exists(c_file):
            print("SKIP: no golden files in", folder)
            return 77
        with open(c_file) as fh:
            parsed = parse_golden_c(fh.read())
        check(set(parsed) == {os.path.basename(b)[:-5] for b in these},
              f"{os.path.basename(c_file)} and the .carm files of {folder} name the same models")
        blobs += these
        golden.update(parsed)
    dump = load_tool(tool)
    check("m3_deg4" in golden, "the benchmark's model m3_deg4 is golden")
    want_kinds = {1, 2, 3, 4, 5} | ({6} if more else set())
    check({k for k, _, _ in golden.values()} == want_kinds, "every model kind has a golden blob")

    n_queries = 0
    for path in blobs:
        name = os.path.basename(path)[:-5]
        with open(path, "rb") as fh:
            buf = fh.read()
        m = dump.decode(buf)
        # The decoder agrees with the C++ writer's JSON twin, field for field, bit for bit.
        with open(path[:-5] + ".json") as fh:
            twin = json.load(fh)
        mine = {k: v for k, v in m.items() if k != "sections"}
        check(mine == twin, f"{name}: decoded fields equal the JSON twin")
        kind, cblob, queries = golden[name]
        check(cblob == buf, f"{name}: blob in the golden C file equals the .carm file")
        expected = ("1.2" if m["MODL"]["flags"] & 6 else
                    "1.1" if m["MODL"]["model_kind"] == 6 else "1.0")
        check(m["blob_version"] == expected,
              f"{name}: version 1.2 for a mirrored read-out, else 1.1 for FLEX, else 1.0")
        check(m["MODL"]["model_kind"] == kind, f"{name}: model kind")
        statuses = set()
        for q in queries:
            a, b, s, status, flags = q[:5]
            r = dump.evaluate(m, a, b, s)
            statuses.add(status)
            check(r["status"] == status, f"{name} {q[:3]}: status {r['status']} != {status}")
            if status == 0 and r["status"] == 0:
                check(r["flags"] == flags, f"{name} {q[:3]}: flags {r['flags']} != {flags}")
                fields = (("K", 5, 9), ("R", 14, 9), ("t", 23, 3), ("P", 26, 12), ("source_w", 38, 3),
                          ("detector_centre_w", 41, 3))
                for key, at, size in fields:
                    want = q[at:at + size]
                    check(close(r[key], want), f"{name} {q[:3]}: {key} {r[key]} != {want}")
            n_queries += 1
        check({0, 1, 2} <= statuses or name in ("m3_deg4", "dumay", "flex_poly"),
              f"{name}: queries cover statuses 0, 1, 2")

        # The command line: exit 0, the JSON dump, --eval through argv (negative and inf too).
        q0 = queries[0]  # a domain corner, status 0
        p = run(tool, path, "--json", "--eval", "-inf", "0", "1000", "--eval", *map(repr, q0[:3]))
        check(p.returncode == 0, f"{name}: exit 0 for a valid blob ({p.stderr})")
        out = json.loads(p.stdout)
        check(out["evaluations"][0]["status"] == 1, f"{name}: -inf is a bad input")
        e = out["evaluations"][1]
        check(e["status"] == q0[3] == 0 and close(e["P"], q0[26:38]) and close(e["K"], q0[5:14]),
              f"{name}: --eval on the command line gives the golden P and K")

        # Corruption: every sampled truncation and bit flip is rejected with exit status 1.
        with tempfile.TemporaryDirectory() as tmp:
            bad = os.path.join(tmp, "bad.carm")
            for what, data in corrupt_cases(buf):
                with open(bad, "wb") as fh:
                    fh.write(data)
                try:
                    dump.decode(data)
                    check(False, f"{name}: {what} accepted")
                except dump.Invalid:
                    pass
            with open(bad, "wb") as fh:
                fh.write(buf[:-1])
            p = run(tool, bad)
            check(p.returncode == 1 and "byte 12 (file_size)" in p.stderr,
                  f"{name}: truncated file exits 1 naming byte 12 ({p.stderr})")

    # A field made bad with the CRC repaired: the message gives the spec's offset and name.
    with open(os.path.join(golden_dir, "m3_deg4.carm"), "rb") as fh:
        buf = fh.read()
    kine_payload = 24 + 16 + 24 + 16  # MODL is first (24 bytes), KINE follows it
    check(buf[64:68] == b"KINE", "KINE follows MODL in m3_deg4")
    bad = bytearray(buf)
    struct.pack_into("<d", bad, kine_payload + 96, -5.0)
    try:
        dump.decode(with_crc(bad))
        check(False, "negative r accepted")
    except dump.Invalid as e:
        check(str(e).startswith(f"byte {kine_payload + 96} (KINE.r)"), f"negative r reported as: {e}")
    bad = bytearray(buf)
    struct.pack_into("<d", bad, kine_payload + 104 + 8, 1.5)
    try:
        dump.decode(with_crc(bad))
        check(False, "non-unit axis accepted")
    except dump.Invalid as e:
        check(str(e).startswith(f"byte {kine_payload + 104} (KINE.a)"), f"non-unit axis reported as: {e}")
    newer = bytearray(buf)
    struct.pack_into("<H", newer, 8, 2)
    try:
        dump.decode(with_crc(newer))
        check(False, "major version 2 accepted")
    except dump.Invalid as e:
        check(str(e).startswith("byte 8 (version_major)"), f"major 2 reported as: {e}")
    # A newer minor with an unknown non-critical section is read, the section skipped.
    ext = bytearray(buf[:-4]) + b"AUDT" + struct.pack("<III", 0, 3, 0) + b"xyz" + b"\0\0\0\0"
    struct.pack_into("<H", ext, 10, 4)
    struct.pack_into("<I", ext, 16, struct.unpack_from("<I", ext, 16)[0] + 1)
    m = dump.decode(with_crc(ext))
    check(m["blob_version"] == "1.4" and m["sections"][-1]["skipped"],
          "unknown non-critical section skipped")

    # An angle of 2.7e155 in DOMN: refused by field (section 3.5 bounds angles to +-360), so
    # --eval never sees it; a finite query far out of range ends in status 3, not in a
    # traceback (** on floats raises OverflowError in Python).
    with open(os.path.join(golden_dir, "m1_12views.carm"), "rb") as fh:
        m1 = fh.read()
    domn = dump.decode(m1)["sections"]
    domn = next(x["offset"] for x in domn if x["tag"] == "DOMN") + 16
    huge = bytearray(m1)
    struct.pack_into("<d", huge, domn + 72, 2.7e155)  # views[0].alpha_deg
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "huge.carm")
        with open(path, "wb") as fh:
            fh.write(with_crc(huge))
        p = run(tool, path, "--eval", "0", "0", "1000")
        check(p.returncode == 1 and f"byte {domn + 72} (DOMN.views[0].alpha_deg)" in p.stderr
              and "Traceback" not in p.stderr, f"angle 2.7e155 refused by field ({p.stderr})")
    absurd = [os.path.join(golden_dir, n + ".carm") for n in ("m1_12views", "m3_deg4", "per_view")]
    absurd += [b for b in blobs if os.path.basename(b).startswith("flex")]
    for path in absurd:
        name = os.path.basename(path)
        p = run(tool, path, "--json", "--eval", "2.7e155",
                "0", "1000", "--eval", "0", "0", "1e308")
        ok = p.returncode == 0 and "Traceback" not in p.stderr
        check(ok, f"{name}: --eval of absurd queries exits 0 ({p.stderr[-300:]})")
        if ok:
            for e in json.loads(p.stdout)["evaluations"]:
                check(e["status"] in (0, 2, 3, 4) and (e["status"] != 0 or all(
                    math.isfinite(x) for x in e["P"])), f"{name}: {e['query']}: status {e['status']}")

    # FLEX (1.1): a bad field is named as the spec names it, at its offset.
    flex_path = next((os.path.join(f, "flex_poly.carm") for f, _ in pairs
                      if os.path.exists(os.path.join(f, "flex_poly.carm"))), "")
    if flex_path:
        with open(flex_path, "rb") as fh:
            fbuf = fh.read()
        fo = next(x["offset"] for x in dump.decode(fbuf)["sections"] if x["tag"] == "FLEX") + 16
        for off, pack, value, field in ((4, "<I", 7, "FLEX.order"),
                                        (88 + 4 * 6, "<I", 7, "FLEX.n_coef[focal]"),
                                        (16, "<d", 0.0, "FLEX.alpha_s"),
                                        (64, "<d", 1.5, "FLEX.gravity_axis"),
                                        (128 + 8, "<d", math.inf, "FLEX.coef[rot.x][1]")):
            bad = bytearray(fbuf)
            struct.pack_into(pack, bad, fo + off, value)
            try:
                dump.decode(with_crc(bad))
                check(False, f"bad {field} accepted")
            except dump.Invalid as e:
                check(str(e).startswith(f"byte {fo + off} ({field})"), f"bad {field} reported as: {e}")
        # the focal term far outside the domain: fx <= 0 is status 4 (CARM_ERR_BAD_POSE)
        bad = bytearray(fbuf)
        struct.pack_into("<d", bad, fo + 128 + 8 * (6 + 6 + 3 + 6 + 6 + 3), -2.0)  # focal[0]
        r = dump.evaluate(dump.decode(with_crc(bad)), 0.0, 0.0, 1000.0)
        check(r["status"] == 4, f"fx <= 0: status 4, got {r['status']}")

    # Usage errors exit 2.
    check(run(tool).returncode == 2, "no arguments: exit 2")
    check(run(tool, blobs[0], "--eval", "1", "2").returncode == 2, "--eval with two numbers: exit 2")
    check(run(tool, blobs[0], "--frobnicate").returncode == 2, "unknown option: exit 2")
    check(run(tool, os.path.join(golden_dir, "missing.carm")).returncode == 2, "missing file: exit 2")

    n_diff = 0
    for path in blobs:
        with open(path, "rb") as fh:
            name = os.path.basename(path)
            # Every bit of the benchmark's model, a sample of the others (time).
            stride = 1 if name in ("m3_deg4.carm", "flex_poly.carm") else 5
            n_diff += differential(dump, verdicts_exe, name, fh.read(), stride)

    print(f"{len(blobs)} golden blobs, {n_queries} queries, {n_diff} differential cases, "
          f"{len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    if len(sys.argv) < 5 or len(sys.argv) % 2 == 0:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(*sys.argv[1:]))

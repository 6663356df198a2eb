#!/usr/bin/env python3
"""The generated bad-input suite: every tool, fed inputs that are wrong in one way each.

Usage: bad_inputs.py --bin DIR --work DIR [--group G ...] [--list] [--jobs N] [--case SUBSTR]

Base inputs are made by the real tools (carm-sim, carm-fit, carm-board, carm-xray-sim,
carm-detect; a slice of the CONRAD projTable when ../shared/data is present), once per work
folder and again whenever a tool changed. Each case copies what it needs into a folder of
its own, maybe mutates one field, runs one command and checks the contract of
docs/robustness.md:
  - the exit code is one the contract gives for that input;
  - one output line "TOOL: ..." names the file and, where there is one, the field (JSON
    path, DICOM tag, option, line); a refusal by a writing tool says "Nothing was written"
    (an option-syntax error may print the usage instead);
  - a refused case leaves every file of its folder byte-identical (symlinks by target) and
    adds none; an accepted case changes only its declared outputs;
  - no temporary file (*.tmp*) is left, and no traceback or OpenCV assertion is printed.
Each group is one CTest test; it prints a table and ends with "N passed, N failed".
Standard library only.
"""
import argparse
import concurrent.futures
import copy
import fcntl
import hashlib
import json
import os
import resource
import shutil
import stat
import struct
import subprocess
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
BLOB_DUMP = os.path.join(ROOT, "tools", "carm_blob_dump.py")
PROJTABLE = os.path.join(ROOT, "..", "shared", "data", "conrad-artis-projtable", "projTable.txt")
WRITERS = {"carm-fit", "carm-detect", "carm-sim", "carm-xray-sim", "carm-board",
           "carm-import-projtable", "carm-check", "carm-diff", "carm-export"}
FORBID = ("Traceback", "error: (-", "cv::", "what():", "terminate called")
RAW = "@@RAW@@"  # placeholder string replaced by a raw JSON literal after dumping


# ---------------------------------------------------------------- the case record
class Case:
    """One bad (or tricky but valid) input and what the contract says about it.

    cmd: argv; the first word is a tool name, run in the case folder.
    exit: the allowed exit codes. msg: substrings that must all appear on one output line
    (the file, the field). also: substrings anywhere in the output. msg_not: substrings
    that must not be on that line. outputs: files an exit 0 may create or change.
    prep(work, base): builds the case folder. check(proc, work): extra check, returns an
    error text or None."""

    def __init__(self, group, name, area, cmd, exit, msg=(), also=(), msg_not=(), outputs=(),
                 prep=None, stdin=None, check=None, nothing=None, memory_mb=None, timeout=60,
                 usage=False):
        self.group, self.name, self.area = group, name, area
        self.cmd, self.exit = list(cmd), tuple(exit) if isinstance(exit, (tuple, list)) else (exit,)
        self.msg, self.also, self.msg_not = tuple(msg), tuple(also), tuple(msg_not)
        self.outputs, self.prep, self.stdin, self.check = tuple(outputs), prep, stdin, check
        # A refusal by a writing tool must say what was written (brief: "Nothing was written.").
        self.nothing = (cmd[0] in WRITERS) if nothing is None else nothing
        self.memory_mb, self.timeout = memory_mb, timeout
        # An option-syntax error (exit 2 before any file is looked at) prints the usage; the
        # "what was written" line is required of refusals that concern files.
        self.usage = usage


CASES = []


def case(*a, **k):
    CASES.append(Case(*a, **k))


# ---------------------------------------------------------------- case-folder helpers
def put(work, name, data):
    path = os.path.join(work, name)
    os.makedirs(os.path.dirname(path) or work, exist_ok=True)
    with open(path, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def cp(base, work, src, dst=None):
    s, d = os.path.join(base, src), os.path.join(work, dst or os.path.basename(src))
    os.makedirs(os.path.dirname(d), exist_ok=True)
    if os.path.isdir(s):
        shutil.copytree(s, d)
    else:
        shutil.copyfile(s, d)


def read(base, name):
    with open(os.path.join(base, name), "rb") as f:
        return f.read()


def immutable(path, on):
    # Root ignores permission bits, so an unwritable folder is made with chattr +i.
    subprocess.run(["chattr", "+i" if on else "-i", path], capture_output=True)


def preps(*steps):
    def run(work, base):
        for s in steps:
            s(work, base)
    return run


def files(*names, **renamed):
    def run(work, base):
        for n in names:
            cp(base, work, n)
        for dst, src in renamed.items():
            cp(base, work, src, dst.replace("__", "/").replace("_DOT_", "."))
    return run


def mkdirs(*names):
    def run(work, base):
        for n in names:
            os.makedirs(os.path.join(work, n), exist_ok=True)
    return run


def symlink(link, target):
    def run(work, base):
        os.symlink(target, os.path.join(work, link))
    return run


def hardlink(link, target):
    def run(work, base):
        os.link(os.path.join(work, target), os.path.join(work, link))
    return run


def lock_dir(name):
    def run(work, base):
        os.makedirs(os.path.join(work, name), exist_ok=True)
        immutable(os.path.join(work, name), True)
    return run


def text(name, make):
    """Writes make(base) (bytes or str) as work/name."""
    def run(work, base):
        put(work, name, make(base))
    return run


# ---------------------------------------------------------------- JSON mutation helpers
def load_json(base, name):
    return json.loads(read(base, name))


def dump(obj):
    return json.dumps(obj, separators=(", ", ": "))


def get_parent(obj, path):
    """path: list of keys/indexes; returns (container, last key)."""
    for k in path[:-1]:
        obj = obj[k]
    return obj, path[-1]


def path_text(path):
    out = ""
    for k in path:
        out += "[%d]" % k if isinstance(k, int) else ("." + k if out else k)
    return out


def json_mut(name, path, how, value=None):
    """A mutated copy of base JSON `name`: how = set | raw | delete | apply."""
    def make(base):
        obj = load_json(base, name)
        if how == "apply":
            value(obj)
            return dump(obj)
        parent, key = get_parent(obj, path)
        if how == "delete":
            del parent[key]
            return dump(obj)
        parent[key] = RAW if how == "raw" else copy.deepcopy(value)
        s = dump(obj)
        return s.replace('"%s"' % RAW, value) if how == "raw" else s
    return make


def syntax_mutations(first_key):
    """(name, make(text) -> bytes, field) for strict-JSON violations of a whole file."""
    def sub_first(old, new):
        return lambda t: t.replace(old, new, 1).encode()
    return [
        ("trailing_garbage", lambda t: (t + " xyz").encode(), ""),
        ("trailing_brace", lambda t: (t + "}").encode(), ""),
        ("two_objects", lambda t: (t + "\n" + t).encode(), ""),
        ("bom", lambda t: b"\xef\xbb\xbf" + t.encode(), ""),
        ("empty", lambda t: b"", ""),
        ("whitespace_only", lambda t: b"  \n\t ", ""),
        ("truncated_half", lambda t: t[:len(t) // 2].encode(), ""),
        ("truncated_last_brace", lambda t: t.rstrip()[:-1].encode(), ""),
        ("not_an_object", lambda t: b"[1, 2, 3]", ""),
        ("single_quotes", sub_first('"%s"' % first_key, "'%s'" % first_key), ""),
        ("comment", lambda t: ("// made by hand\n" + t).encode(), ""),
        ("trailing_comma", lambda t: (t.rstrip()[:-1] + ", }").encode(), ""),
        ("duplicate_top_key", lambda t: ('{"%s": 0, ' % first_key + t.lstrip()[1:]).encode(),
         first_key),
        ("invalid_utf8_key", lambda t: ('{"k\udcff": 1, ' + t.lstrip()[1:]).encode(
            "utf-8", "surrogateescape"), ""),
        ("nul_byte", lambda t: (t[:1] + "\x00" + t[1:]).encode(), ""),
        ("deep_nesting", lambda t: ('{"deep": ' + "[" * 100000 + "]" * 100000 + ", " +
                                    t.lstrip()[1:]).encode(), "deep"),
    ]


# ---------------------------------------------------------------- blob helpers
def crc_fix(b):
    b = bytearray(b)
    b[-4:] = struct.pack("<I", zlib.crc32(bytes(b[:-4])) & 0xFFFFFFFF)
    return bytes(b)


def sections(b):
    """{tag: (header offset, payload offset, payload size)} of a blob."""
    out, o = {}, 24
    for _ in range(struct.unpack_from("<I", b, 16)[0]):
        tag = b[o:o + 4].decode("latin-1")
        size = struct.unpack_from("<I", b, o + 8)[0]
        out[tag] = (o, o + 16, size)
        o += 16 + size
    return out


def blob_edit(edit, fix=True):
    """make(base) -> the base blob m.carm edited by edit(bytearray, sections)."""
    def make(base):
        b = bytearray(read(base, "m.carm"))
        edit(b, sections(bytes(b)))
        return crc_fix(b) if fix else bytes(b)
    return make


def at_section(tag, off, fmt, value):
    def edit(b, secs):
        struct.pack_into(fmt, b, secs[tag][1] + off, value)
    return edit


def at_header(off, fmt, value):
    def edit(b, secs):
        struct.pack_into(fmt, b, off, value)
    return edit


def meta_string_byte(b, secs):
    # first byte of the first META string (device) -> 0xFF, invalid UTF-8
    o = secs["META"][1] + 80
    n = struct.unpack_from("<H", b, o)[0]
    if n == 0:
        raise RuntimeError("base blob has an empty device string")
    b[o + 2] = 0xFF


def flip(off_from_end=None, off=None, bit=0):
    def make(base):
        b = bytearray(read(base, "m.carm"))
        o = off if off is not None else len(b) - off_from_end
        b[o] ^= 1 << bit
        return bytes(b)
    return make


# ---------------------------------------------------------------- PNG / DICOM helpers
def png_chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(
        ">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png(width, height, rows=None, depth=8):
    raw = rows if rows is not None else b"".join(b"\x00" + b"\x80" * width for _ in range(height))
    return (b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height,
                                                                 depth, 0, 0, 0, 0)) +
            png_chunk(b"IDAT", zlib.compress(raw, 1)) + png_chunk(b"IEND", b""))


def huge_png(width, height):
    # Every row is a filter byte and zeros: compresses to a few hundred kB.
    c = zlib.compressobj(1)
    row = b"\x00" * (width + 1)
    body = b"".join(c.compress(row) for _ in range(height)) + c.flush()
    return (b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height,
                                                                 8, 0, 0, 0, 0)) +
            png_chunk(b"IDAT", body) + png_chunk(b"IEND", b""))


def forged_ihdr(base, width, height, depth=16):
    """The base PNG with its IHDR rewritten (CRC fixed), pixel data unchanged."""
    b = bytearray(read(base, "png/view_000.png"))
    ihdr = bytearray(b[16:29])
    struct.pack_into(">II", ihdr, 0, width, height)
    ihdr[8] = depth
    b[16:29] = ihdr
    b[29:33] = struct.pack(">I", zlib.crc32(b"IHDR" + bytes(ihdr)) & 0xFFFFFFFF)
    return bytes(b)


LONG_VR = {b"OB", b"OW", b"OF", b"SQ", b"UT", b"UN", b"OD", b"OL", b"UC", b"UR"}


def dicom_elements(b):
    """[(group, element, vr, value)] of an explicit-VR little-endian file (after DICM)."""
    out, o = [], 132
    while o < len(b):
        g, e = struct.unpack_from("<HH", b, o)
        vr = bytes(b[o + 4:o + 6])
        if vr in LONG_VR:
            n, h = struct.unpack_from("<I", b, o + 8)[0], 12
        else:
            n, h = struct.unpack_from("<H", b, o + 6)[0], 8
        out.append((g, e, vr, bytes(b[o + h:o + h + n])))
        o += h + n
    return out


def dicom_bytes(head, elems):
    body = b""
    for g, e, vr, v in elems:
        if len(v) % 2:
            v += b"\x00" if vr == b"UI" else b" "
        if vr in LONG_VR:
            body += struct.pack("<HH", g, e) + vr + b"\x00\x00" + struct.pack("<I", len(v)) + v
        else:
            body += struct.pack("<HH", g, e) + vr + struct.pack("<H", len(v)) + v
    return head + body


def dicom_mut(src, changes):
    """changes: {(g, e): None (drop) | bytes (new value)}; returns make(base)."""
    def make(base):
        b = read(base, src)
        elems = []
        for g, e, vr, v in dicom_elements(b):
            if (g, e) in changes:
                if changes[(g, e)] is None:
                    continue
                v = changes[(g, e)]
            elems.append((g, e, vr, v))
        return dicom_bytes(b[:132], elems)
    return make


# ---------------------------------------------------------------- base inputs
def run_tool(bindir, args, cwd):
    p = subprocess.run(tool_argv(bindir, args), cwd=cwd, capture_output=True, text=True,
                       timeout=300)
    if p.returncode != 0:
        raise RuntimeError("making the base inputs: %s exited %d\n%s" %
                           (" ".join(args), p.returncode, p.stderr[-3000:]))
    return p


def tool_argv(bindir, args):
    if args[0] == "blob-dump":
        return [sys.executable, BLOB_DUMP] + args[1:]
    return [os.path.join(bindir, args[0])] + args[1:]


def make_base(bindir, base):
    """Small valid inputs from the real tools; built once, under a lock, per work folder."""
    os.makedirs(base, exist_ok=True)
    # Rebuilt whenever a tool changed, so the base never comes from an older build.
    stamp = "\n".join("%s %d %d" % (t, os.stat(os.path.join(bindir, t)).st_mtime_ns,
                                     os.stat(os.path.join(bindir, t)).st_size)
                       for t in sorted(WRITERS))
    with open(os.path.join(base, ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        ready = os.path.join(base, "READY")
        if os.path.exists(ready) and open(ready).read() == stamp:
            return
        for n in os.listdir(base):
            if n != ".lock":
                clear(os.path.join(base, n))
        run_tool(bindir, ["carm-sim", "-o", "sim", "--sid", "1000"], base)
        # Every third row and column of crossings: 81 points a view, same 56 views.
        d = json.loads(read(base, "sim/dataset.json"))
        keep = {p[0] for p in d["phantom"]["points"] if (p[0] % 27) % 3 == 1 and
                (p[0] // 27) % 3 == 1}
        d["phantom"]["points"] = [p for p in d["phantom"]["points"] if p[0] in keep]
        for v in d["views"]:
            v["points"] = [p for p in v["points"] if p[0] in keep]
        d["device"] = "carm robustness suite"
        put(base, "ds.json", dump(d))
        shutil.copyfile(os.path.join(base, "sim/truth.json"), os.path.join(base, "truth.json"))
        run_tool(bindir, ["carm-fit", "ds.json", "-o", "m.carm", "--no-baselines"], base)
        run_tool(bindir, ["carm-sim", "-o", "other", "--random", "--seed", "7"], base)
        run_tool(bindir, ["carm-board", "--json", "board.json", "--svg", "board.svg"], base)
        views = "0:0,30:0,-30:10,0:25"
        run_tool(bindir, ["carm-xray-sim", "-o", "png", "--views", views, "--photons", "0",
                          "--supersample", "1"], base)
        run_tool(bindir, ["carm-xray-sim", "-o", "dcm", "--views", views, "--photons", "0",
                          "--supersample", "1", "--dicom"], base)
        run_tool(bindir, ["carm-detect", "png/view_000.png", "--alpha", "0", "--beta", "0",
                          "--sid", "1000", "-o", "det.json"], base)
        # carm-check's input: 3 views of the calibration data set; carm-diff's model of the
        # same C-arm at another SID (no common domain with m.carm)
        d["views"] = [v for v in d["views"] if (v["alpha_deg"], v["beta_deg"]) in
                      {(-30, 0), (0, 20), (30, -20)}]
        put(base, "three.json", dump(d))
        run_tool(bindir, ["carm-sim", "-o", "sim1150", "--sid", "1150"], base)
        run_tool(bindir, ["carm-fit", "sim1150/dataset.json", "-o", "m1150.carm", "--model", "m1",
                          "--no-baselines", "--quiet"], base)
        if os.path.exists(PROJTABLE):  # the first 40 views of the real table
            lines = open(PROJTABLE).read().split("\n")
            out, n = [], 0
            for i, line in enumerate(lines):
                if line.startswith("@"):
                    n += 1
                    if n > 40:
                        break
                out.append(line)
            out[4] = "40"
            put(base, "projtable.txt", "\n".join(out) + "\n")
        put(base, "READY", stamp)


# ---------------------------------------------------------------- the cases
FIT = ["carm-fit", "ds.json", "-o", "m.carm", "--no-baselines"]
FIT_SET = ("m.carm", "m.json", "m.report.json", "m.report.svg")
with_old_set = files("ds.json", *FIT_SET)


def fit_outputs():
    g, a = "fit_outputs", "A"
    std = files("ds.json", "truth.json", *FIT_SET)
    c = lambda name, cmd, msg, prep=std, **k: case(g, name, a, ["carm-fit"] + cmd, 2, msg=msg,
                                                   prep=prep, **k)
    c("twin_replaces_dataset", ["ds.json", "-o", "ds.carm"], ["ds.json"])
    c("report_is_dataset", ["ds.json", "-o", "m.carm", "--report", "ds.json"], ["ds.json"])
    c("report_is_truth", ["ds.json", "-o", "m.carm", "--truth", "truth.json", "--report",
                          "truth.json"], ["truth.json"])
    c("twin_replaces_truth", ["ds.json", "-o", "truth.carm", "--truth", "truth.json"],
      ["truth.json"])
    c("svg_replaces_truth", ["ds.json", "-o", "m.carm", "--report", "r.json", "--truth",
                             "r.svg"], ["r.svg"],
      prep=preps(std, files(r_DOT_svg="truth.json")))
    c("report_is_twin", ["ds.json", "-o", "m.carm", "--report", "m.json"], ["m.json"])
    c("report_is_blob", ["ds.json", "-o", "m.carm", "--report", "m.carm"], ["m.carm"])
    c("symlink_input_twin", ["link.json", "-o", "link.carm"], ["link.json"],
      prep=preps(std, symlink("link.json", "ds.json")))
    c("symlink_input_real_twin", ["link.json", "-o", "ds.carm"], ["ds.json"],
      prep=preps(std, symlink("link.json", "ds.json")))
    c("twin_is_symlink_to_input", ["ds.json", "-o", "out.carm"], ["out.json"],
      prep=preps(std, symlink("out.json", "ds.json")))
    c("report_is_symlink_to_input", ["ds.json", "-o", "m.carm", "--report", "r.json"],
      ["r.json"], prep=preps(std, symlink("r.json", "ds.json")))
    c("twin_symlink_to_truth", ["ds.json", "-o", "t.carm", "--truth", "truth.json"],
      ["t.json"], prep=preps(std, symlink("t.json", "truth.json")))
    c("hardlink_input_twin", ["hl.json", "-o", "ds.carm"], ["ds.json"],
      prep=preps(std, hardlink("hl.json", "ds.json")))
    c("twin_hardlinked_to_input", ["ds.json", "-o", "hl.carm"], ["hl.json"],
      prep=preps(std, hardlink("hl.json", "ds.json")))
    c("report_hardlinked_to_truth", ["ds.json", "-o", "m.carm", "--truth", "truth.json",
                                     "--report", "hl.json"], ["hl.json"],
      prep=preps(std, hardlink("hl.json", "truth.json")))
    c("dotdot_input", ["sub/../ds.json", "-o", "./ds.carm"], ["ds.json"],
      prep=preps(std, mkdirs("sub")))
    c("dotdot_output", ["ds.json", "-o", "sub/../ds.carm"], ["ds.json"],
      prep=preps(std, mkdirs("sub")))
    c("absolute_vs_relative", ["{work}/ds.json", "-o", "ds.carm"], ["ds.json"])
    c("dot_slash_report", ["ds.json", "-o", "m.carm", "--report", "././ds.json"], ["ds.json"])
    c("double_slash_report", ["ds.json", "-o", "m.carm", "--report", "sub//..//ds.json"],
      ["ds.json"], prep=preps(std, mkdirs("sub")))
    c("extension_only_blob", ["ds.json", "-o", ".carm"], [".carm"])
    c("extension_only_in_folder", ["ds.json", "-o", "sub/.carm"], [".carm"],
      prep=preps(std, mkdirs("sub")))
    c("extension_only_report", ["ds.json", "-o", "m.carm", "--report", ".json"], [".json"])
    c("blob_not_carm", ["ds.json", "-o", "m.txt"], ["m.txt"])
    c("blob_is_folder", ["ds.json", "-o", "out.carm"], ["out.carm"],
      prep=preps(std, mkdirs("out.carm")))
    c("twin_is_folder", ["ds.json", "-o", "new.carm"], ["new.json"],
      prep=preps(std, mkdirs("new.json")))
    c("report_default_is_folder", ["ds.json", "-o", "new.carm"], ["new.report.json"],
      prep=preps(std, mkdirs("new.report.json")))
    c("svg_default_is_folder", ["ds.json", "-o", "new.carm"], ["new.report.svg"],
      prep=preps(std, mkdirs("new.report.svg")))
    c("report_is_folder", ["ds.json", "-o", "m.carm", "--report", "rdir"], ["rdir"],
      prep=preps(std, mkdirs("rdir")))
    c("missing_folder", ["ds.json", "-o", "nodir/m.carm"], ["nodir"])
    c("report_missing_folder", ["ds.json", "-o", "m.carm", "--report", "nodir/r.json"],
      ["nodir"])
    c("parent_is_a_file", ["ds.json", "-o", "truth.json/m.carm"], ["truth.json"])
    c("unwritable_folder", ["ds.json", "-o", "ro/m.carm"], ["ro"], prep=preps(std, lock_dir("ro")))
    c("report_unwritable_folder", ["ds.json", "-o", "m.carm", "--report", "ro/r.json"], ["ro"],
      prep=preps(std, lock_dir("ro")))
    c("output_is_input_folder", ["img.carm", "-o", "img.carm"], ["img.carm"],
      prep=preps(std, files(img_DOT_carm="dcm")))
    c("twin_replaces_phantom", ["dcm", "--phantom", "board.json", "-o", "board.carm",
                                "--model", "m1", "--no-baselines"], ["board.json"],
      prep=preps(files("dcm", "board.json", *FIT_SET)))
    c("report_replaces_image", ["dcm", "-o", "m.carm", "--model", "m1", "--no-baselines",
                                "--report", "dcm/view_001.dcm"], ["view_001.dcm"],
      prep=files("dcm", *FIT_SET))
    # Accepted: a new set replaces the old one, and only the declared files change.
    case(g, "replace_old_set", a, FIT, 0, outputs=FIT_SET, prep=std)
    case(g, "report_elsewhere", a, FIT + ["--report", "sub/r.json"], 0,
         outputs=("m.carm", "m.json", "sub/r.json", "sub/r.svg"), prep=preps(std, mkdirs("sub")))


def fit_json():
    g, a = "fit_json", "B1"
    for name, mut, field in syntax_mutations("format"):
        case(g, "dataset_" + name, a, FIT, 1, msg=["ds.json", field] if field else ["ds.json"],
             prep=preps(with_old_set, text("ds.json", lambda b, m=mut: m(read(b, "ds.json").decode()))))
    lit = [("NaN", "NaN"), ("nan", "nan"), ("Infinity", "Infinity"), ("minus_Infinity", "-Infinity"),
           ("inf", "inf"), ("overflow", "1e999"), ("leading_zero", "-080"), ("plus", "+1"),
           ("hex", "0x10"), ("dot_first", ".5"), ("dot_last", "1."), ("bare_e", "1e")]
    for path in (["views", 3, "alpha_deg"], ["views", 3, "beta_deg"], ["views", 3, "sid_mm"],
                 ["image", "pixel_spacing_mm"], ["image", "width"]):
        for lname, literal in lit:
            case(g, "%s_%s" % (path_text(path), lname), a, FIT, 1, msg=["ds.json", path_text(path)],
                 prep=preps(with_old_set, text("ds.json", json_mut("ds.json", path, "raw", literal))))
    for path in (["phantom", "points", 5, 1], ["views", 3, "points", 2, 1]):
        for lname, literal in lit[:7]:
            case(g, "%s_%s" % (path_text(path), lname), a, FIT, 1,
                 msg=["ds.json", path_text(path[:-1])],
                 prep=preps(with_old_set, text("ds.json", json_mut("ds.json", path, "raw", literal))))

    # The other numeric fields, with the two literals a careless writer emits.
    for path in (["image", "height"], ["version"], ["phantom", "points", 5, 0],
                 ["phantom", "points", 5, 2], ["phantom", "points", 5, 3],
                 ["views", 3, "points", 2, 0], ["views", 3, "points", 2, 2]):
        field = path_text(path[:-1]) if isinstance(path[-1], int) else path_text(path)
        for lname, literal in (("NaN", "NaN"), ("Infinity", "Infinity")):
            case(g, "%s_%s" % (path_text(path), lname), a, FIT, 1, msg=["ds.json", field],
                 prep=preps(with_old_set, text("ds.json", json_mut("ds.json", path, "raw", literal))))

    def dup_key(obj_path, key):
        def make(base):
            t = json_mut("ds.json", obj_path + [key], "raw", '%s, "%s": 1' % ("1", key))(base)
            return t
        return make
    for obj_path, key in ((["views", 3], "alpha_deg"), (["image"], "width"), ([], "version")):
        case(g, "duplicate_key_%s" % path_text(obj_path + [key]), a, FIT, 1,
             msg=["ds.json", path_text(obj_path + [key])],
             prep=preps(with_old_set, text("ds.json", dup_key(obj_path, key))))

    def bad_utf8(base):
        return json_mut("ds.json", ["device"], "set", "@@U@@")(base).encode().replace(
            b"@@U@@", b"caf\xc3\x28 \xff")
    case(g, "device_invalid_utf8", a, FIT, 1, msg=["ds.json", "device"],
         prep=preps(with_old_set, text("ds.json", bad_utf8)))
    case(g, "device_lone_surrogate", a, FIT, 1, msg=["ds.json", "device"],
         prep=preps(with_old_set, text("ds.json", json_mut("ds.json", ["device"], "raw", '"\\ud800x"'))))
    case(g, "device_nul_escape", a, FIT, 1, msg=["ds.json", "device"],
         prep=preps(with_old_set, text("ds.json", json_mut("ds.json", ["device"], "raw", '"a\\u0000b"'))))
    case(g, "device_raw_control", a, FIT, 1, msg=["ds.json", "device"],
         prep=preps(with_old_set, text("ds.json", json_mut("ds.json", ["device"], "raw", '"a\tb"'))))
    case(g, "device_bad_escape", a, FIT, 1, msg=["ds.json", "device"],
         prep=preps(with_old_set, text("ds.json", json_mut("ds.json", ["device"], "raw", '"a\\qb"'))))
    # An ignored key of 40 MB (40000 strings of 1000 bytes, each within the string limit):
    # read in bounded memory (issue: a 200 MB ignored key took 8 GB) and accepted.
    case(g, "big_ignored_key_bounded_memory", a, FIT, 0, msg=["ds.json", "comment"],
         outputs=FIT_SET, memory_mb=1200, timeout=120,
         prep=preps(with_old_set, text("ds.json", json_mut("ds.json", ["comment"], "set",
                                                           ["x" * 1000] * 40000))))
    # Above the dataset's file-size limit: refused before it is read.
    case(g, "file_above_size_limit", a, FIT, 1, msg=["ds.json"], memory_mb=1200,
         prep=preps(with_old_set, text("ds.json", lambda b: read(b, "ds.json") +
                                       b" " * (65 << 20))))


def field_mutations():
    """(path, label, how, value, expected field text) for every dataset field."""
    out = []
    req_num = [["image", "width"], ["image", "height"], ["views", 3, "alpha_deg"],
               ["views", 3, "beta_deg"], ["views", 3, "sid_mm"]]
    types = [("string", "set", "12"), ("null", "raw", "null"), ("bool", "raw", "true"),
             ("array", "raw", "[1]"), ("object", "raw", "{}")]
    for p in req_num + [["image", "pixel_spacing_mm"], ["version"]]:
        for label, how, v in types:
            out.append((p, "type_" + label, how, v))
    for p in req_num + [["version"], ["format"], ["phantom", "points"], ["views"],
                        ["views", 3, "points"], ["image"], ["phantom"]]:
        out.append((p, "missing", "delete", None))
    for p in (["format"], ["device"], ["phantom", "name"], ["views", 3, "setup"],
              ["views", 3, "image"]):
        for label, how, v in [("number", "raw", "1"), ("null", "raw", "null"),
                              ("array", "raw", '["a"]')]:
            out.append((p, "type_" + label, how, v))
    for p in (["phantom", "points"], ["views"], ["views", 3, "points"]):
        for label, how, v in [("object", "raw", "{}"), ("string", "set", "x"), ("null", "raw", "null")]:
            out.append((p, "type_" + label, how, v))
    for p in (["phantom", "points", 5], ["views", 3, "points", 2]):
        for label, how, v in [("short", "set", [1, 2]), ("long", "set", [1, 2, 3, 4, 5]),
                              ("string", "set", "1,2,3"), ("null", "raw", "null"),
                              ("strings", "set", ["1", "2", "3", "4"])]:
            out.append((p, "elem_" + label, how, v))
    R = "range_"
    rng = {("format",): ["carm-dataset2", "", "CARM-DATASET"],
           ("version",): [0, 2, -1, 1.5, 4294967297],
           ("image", "width"): [0, -1, 1024.5, 70000, 4294967296],
           ("image", "height"): [0, -1, 1e6],
           ("image", "pixel_spacing_mm"): [0, -0.4, 0.01, 5.0, 1e308],
           ("views", 3, "alpha_deg"): [1e6, 1e308, -1e308, 186.0, -186.0, 720.0, -400.0],
           ("views", 3, "beta_deg"): [200.0, 96.0, -96.0, 1e6, -1e308],
           ("views", 3, "sid_mm"): [0, -1, 100.0, 299.0, 2001.0, 1e6, 1e308],
           ("views", 3, "setup"): ["bogus", "", "Motion"],
           ("phantom", "points", 5, 1): [1e300, -1e300, 1e308],
           ("phantom", "points", 5, 3): [1e300],
           ("phantom", "points", 5, 0): [1.5, 4294967296],
           ("views", 3, "points", 2, 0): [1.5, 99999, -7],
           ("views", 3, "points", 2, 1): [-1.0, 1024.0, 1e300, -1e300],
           ("views", 3, "points", 2, 2): [-0.51, 1023.51, 1e300],
           ("device",): ["d" * 256, "d" * 300, "\u00e9" * 128],
           ("phantom", "name"): ["n" * 256, "n" * 1000],
           ("views", 3, "image"): ["i" * 5000]}
    for p, values in rng.items():
        for v in values:
            if isinstance(v, str):
                label = R + (("%s%d" % ("str" if v.isascii() else "utf8_", len(v.encode())))
                             if len(v) > 12 else (v or "empty"))
            else:
                label = R + json.dumps(v).replace(".", "_")
            out.append((list(p), label, "set", v))
    return out


def fit_fields():
    g = "fit_fields"
    for path, label, how, v in field_mutations():
        field = path_text(path)
        # elements and their members are named by the element's path (views[3].points[2])
        if len(path) >= 4 and isinstance(path[-2], int) and path[-3] == "points":
            field = path_text(path[:-1])
        case(g, "%s_%s" % (path_text(path), label), "B1", FIT, 1, msg=["ds.json", field],
             prep=preps(with_old_set, text("ds.json", json_mut("ds.json", path, how, v))))

    def apply(f):
        return lambda base: json_mut("ds.json", None, "apply", f)(base)
    # Structure: duplicates and counts (docs/dataset-format.md "What a reader must reject").
    def dup_phantom_id(d):
        d["phantom"]["points"][5][0] = d["phantom"]["points"][0][0]
    def dup_view_point(d):
        d["views"][3]["points"][2][0] = d["views"][3]["points"][0][0]
    def few_points(n):
        def f(d):
            d["views"][3]["points"] = d["views"][3]["points"][:n]
        return f
    def no_phantom_points(d):
        d["phantom"]["points"] = []
    def no_views(d):
        d["views"] = []
    for name, f, field in [("phantom_duplicate_id", dup_phantom_id, "phantom.points[5]"),
                           ("view_duplicate_point_id", dup_view_point, "views[3].points[2]"),
                           ("view_5_points", few_points(5), "views[3].points"),
                           ("view_0_points", few_points(0), "views[3].points"),
                           ("phantom_no_points", no_phantom_points, "phantom.points"),
                           ("no_views", no_views, "views")]:
        case(g, name, "B1", FIT, 1, msg=["ds.json", field],
             prep=preps(with_old_set, text("ds.json", apply(f))))
    # Accepted with a warning: an unknown key, a weak view (fewer than 20 points).
    case(g, "unknown_key_warned", "B1", FIT, 0, msg=["ds.json", ("views[3].colour", 'views[3]: unknown key "colour"')],
         outputs=FIT_SET, prep=preps(with_old_set, text("ds.json", json_mut(
             "ds.json", ["views", 3, "colour"], "set", "red"))))
    case(g, "weak_view_warned", "B1", FIT, 0, msg=["ds.json", "views[3]"], outputs=FIT_SET,
         prep=preps(with_old_set, text("ds.json", apply(few_points(12)))))
    case(g, "device_255_bytes_accepted", "B1", FIT, 0, outputs=FIT_SET,
         prep=preps(with_old_set, text("ds.json", json_mut("ds.json", ["device"], "set",
                                                           "d" * 255))))
    case(g, "edge_points_accepted", "B1", FIT, 0, outputs=FIT_SET,
         prep=preps(with_old_set, text("ds.json", json_mut("ds.json", ["comment"], "set", "x"))))


def fit_physics():
    g, a = "fit_physics", "B2"
    import math

    def each_view(f):
        def make(base):
            d = load_json(base, "ds.json")
            for i, v in enumerate(d["views"]):
                f(i, v)
            return dump(d)
        return make

    def rad(i, v):
        v["alpha_deg"], v["beta_deg"] = math.radians(v["alpha_deg"]), math.radians(v["beta_deg"])
    def swap(i, v):
        v["alpha_deg"], v["beta_deg"] = v["beta_deg"], v["alpha_deg"]
    def zero(i, v):
        v["alpha_deg"], v["beta_deg"] = 0, 0
    def wrap(i, v):
        if v["alpha_deg"] < 0:
            v["alpha_deg"] += 360
    def wrap_beta(i, v):
        if v["beta_deg"] < 0:
            v["beta_deg"] += 360
    def sid_cm_one(i, v):
        if i == 7:
            v["sid_mm"] = v["sid_mm"] / 10
    def sid_cm_all(i, v):
        v["sid_mm"] = v["sid_mm"] / 10
    def sid_wrong_one(i, v):  # in range but inconsistent with the focal length: 1000 -> 1400
        if i == 7:
            v["sid_mm"] = 1400
    def one_pixel(i, v):
        if i == 4:
            for p in v["points"]:
                p[1], p[2] = 500.0, 500.0
    def collinear(i, v):
        if i == 4:
            for p in v["points"]:
                p[2] = p[1]
    case(g, "radians", a, FIT, (1, 4), msg=["ds.json", "radians"], prep=preps(
        with_old_set, text("ds.json", each_view(rad))))
    case(g, "swapped_axes", a, FIT, (1, 4), msg=["ds.json", "swap"], prep=preps(
        with_old_set, text("ds.json", each_view(swap))))
    case(g, "every_view_at_0_0", a, FIT, (1, 4), msg=["ds.json", "views"], prep=preps(
        with_old_set, text("ds.json", each_view(zero))))
    case(g, "alpha_wrapped_0_360_accepted", a, FIT, 0, msg=["ds.json", "alpha_deg", "wrap"],
         outputs=FIT_SET, prep=preps(with_old_set, text("ds.json", each_view(wrap))),
         check=domain_check("alpha", -31, 31))
    case(g, "beta_wrapped_0_360_accepted", a, FIT, 0, msg=["ds.json", "beta_deg", "wrap"],
         outputs=FIT_SET, prep=preps(with_old_set, text("ds.json", each_view(wrap_beta))),
         check=domain_check("beta", -46, 46))
    case(g, "sid_in_cm_one_view", a, FIT, 1, msg=["ds.json", "views[7].sid_mm"], prep=preps(
        with_old_set, text("ds.json", each_view(sid_cm_one))))
    case(g, "sid_in_cm_all_views", a, FIT, 1, msg=["ds.json", "sid_mm"], prep=preps(
        with_old_set, text("ds.json", each_view(sid_cm_all))))
    case(g, "sid_inconsistent_one_view", a, FIT, (1, 4), msg=["ds.json", "views[7]"],
         prep=preps(with_old_set, text("ds.json", each_view(sid_wrong_one))))

    def phantom_scale(s):
        def make(base):
            d = load_json(base, "ds.json")
            for p in d["phantom"]["points"]:
                p[1], p[2], p[3] = p[1] * s, p[2] * s, p[3] * s
            return dump(d)
        return make
    case(g, "phantom_in_metres", a, FIT, (1, 4), msg=["ds.json", "phantom"], prep=preps(
        with_old_set, text("ds.json", phantom_scale(0.001))))
    case(g, "phantom_in_cm", a, FIT, (1, 4), msg=["ds.json", "phantom"], prep=preps(
        with_old_set, text("ds.json", phantom_scale(0.1))))
    case(g, "pixel_pitch_10x", a, FIT, (1, 4), msg=["ds.json", "pixel_spacing_mm"], prep=preps(
        with_old_set, text("ds.json", json_mut("ds.json", ["image", "pixel_spacing_mm"], "set",
                                                1.6))))

    def degenerate_phantom(base):
        d = load_json(base, "ds.json")
        for p in d["phantom"]["points"]:
            p[2] = p[1]  # every point on the line X = Y
        return dump(d)
    case(g, "phantom_collinear", a, FIT, 1, msg=["ds.json", "phantom"], prep=preps(
        with_old_set, text("ds.json", degenerate_phantom)))
    case(g, "view_all_points_one_pixel_skipped", a, FIT, (0, 1), msg=["ds.json", "views[4]"],
         outputs=FIT_SET, prep=preps(with_old_set, text("ds.json", each_view(one_pixel))))
    case(g, "view_collinear_skipped", a, FIT, (0, 1), msg=["ds.json", "views[4]"],
         outputs=FIT_SET, prep=preps(with_old_set, text("ds.json", each_view(collinear))))

    def dup_view(base):
        d = load_json(base, "ds.json")
        d["views"].append(copy.deepcopy(d["views"][3]))
        return dump(d)
    case(g, "duplicate_view_warned", a, FIT, 0, msg=["ds.json", "views[56]", "views[3]"],
         outputs=FIT_SET, prep=preps(with_old_set, text("ds.json", dup_view)))
    # The quality gate: each view's angles off by up to 2 deg (a console read-out error): the
    # per-view cameras still fit to 0.1 px, the model cannot, and points are not outliers.
    def noisy(base):
        d = load_json(base, "ds.json")
        for i, v in enumerate(d["views"]):
            v["alpha_deg"] += 2.0 * (((i * 37) % 11) / 5.0 - 1.0)
            v["beta_deg"] += 2.0 * (((i * 53) % 7) / 3.0 - 1.0)
        return dump(d)
    case(g, "quality_gate_refuses", a, FIT, 4, msg=["ds.json"],
         also=["radians", "swapped", "phantom", "distortion"], prep=preps(
        with_old_set, text("ds.json", noisy)))
    case(g, "quality_gate_accept_poor_fit", a, FIT + ["--accept-poor-fit"], 0, outputs=FIT_SET,
         prep=preps(with_old_set, text("ds.json", noisy)))
    case(g, "deg_above_blob_limit", a, FIT + ["--deg", "7,7"], 2, msg=["--deg"],
         prep=with_old_set, usage=True)
    case(g, "model_per_view_56_views_loads", "D", FIT + ["--model", "per-view"], (0, 1),
         outputs=FIT_SET, prep=with_old_set, check=query_loads("m.carm"))


def domain_check(axis, lo, hi):
    """After an accepted wrapped-angle fit: the model's domain is back in (-180, 180]."""
    def check(p, work):
        if p.returncode != 0:
            return None
        twin = json.load(open(os.path.join(work, "m.json")))
        dom = json.dumps(twin)
        d = twin.get("DOMN", {})
        mn, mx = d.get("%s_min_deg" % axis), d.get("%s_max_deg" % axis)
        if mn is None or mx is None:
            return "m.json has no DOMN.%s_min_deg/_max_deg: %s" % (axis, dom[:200])
        if mn < lo or mx > hi:
            return "domain %s %g..%g, expected within %g..%g (not unwrapped)" % (axis, mn, mx, lo, hi)
        return None
    return check


def query_loads(blob):
    def check(p, work):
        if p.returncode != 0:
            return None
        q = subprocess.run([os.path.join(BIN, "carm-query"), os.path.join(work, blob),
                            "--alpha", "0", "--beta", "0", "--sid", "1000"],
                           capture_output=True, text=True)
        if q.returncode != 0:
            return "carm-fit wrote %s (exit 0) but carm-query exits %d: %s" % (
                blob, q.returncode, q.stderr.strip()[:300])
        return None
    return check


def fit_truth():
    g, a = "fit_truth", "B2"
    cmd = FIT + ["--truth", "truth.json"]
    base_files = files("ds.json", *FIT_SET)
    for name, mut, field in syntax_mutations("format"):
        if name in ("deep_nesting", "invalid_utf8_key", "nul_byte", "single_quotes", "comment"):
            continue
        case(g, "truth_" + name, "B1", cmd, 1, msg=["truth.json"], prep=preps(
            base_files, text("truth.json", lambda b, m=mut: m(read(b, "truth.json").decode()))))
    muts = [("format_wrong", ["format"], "set", "carm-dataset", "format"),
            ("version_2", ["version"], "set", 2, "version"),
            ("P_nan", ["views", 3, "P", 0, 0], "raw", "NaN", ("views[3].P", 'views[3]: "P"')),
            ("P_short", ["views", 3, "P"], "set", [[1, 2, 3, 4]],
             ("views[3].P", 'views[3]: "P"')),
            # a mismatch between two files has no single field: the truth file is named
            ("view_alpha_differs", ["views", 3, "alpha_deg"], "set", 40.0, "truth.json"),
            ("view_sid_differs", ["views", 3, "sid_mm"], "set", 1200.0, "truth.json"),
            ("views_missing", ["views"], "delete", None, "views")]
    for name, path, how, v, field in muts:
        case(g, "truth_" + name, a, cmd, 1, msg=["truth.json", field], prep=preps(
            base_files, text("truth.json", json_mut("truth.json", path, how, v))))

    def fewer(base):
        t = load_json(base, "truth.json")
        t["views"] = t["views"][:-1]
        return dump(t)
    case(g, "truth_one_view_short", a, cmd, 1, msg=["truth.json"],
         prep=preps(base_files, text("truth.json", fewer)))
    case(g, "truth_of_another_carm", a, cmd, 1, msg=["truth.json"],
         prep=preps(base_files, files(truth_DOT_json="other/truth.json")))
    case(g, "truth_of_image_dataset", a, cmd, 1, msg=["truth.json"],
         prep=preps(base_files, files(truth_DOT_json="png/truth.json")))
    case(g, "truth_missing_file", a, cmd, 1, msg=["truth.json"], prep=base_files)
    case(g, "truth_is_folder", a, cmd, (1, 2), msg=["truth.json"],
         prep=preps(base_files, mkdirs("truth.json")))
    case(g, "truth_is_dataset", a, FIT + ["--truth", "ds.json"], 1, msg=["ds.json"],
         prep=base_files)


def fit_cli():
    g, a = "fit_cli", "A"
    pre = files("ds.json", *FIT_SET)
    for name, cmd, msg in [
            ("no_arguments", [], []),
            ("no_output", ["ds.json"], ["-o"]),
            ("output_without_value", ["ds.json", "-o"], ["-o"]),
            ("unknown_option", FIT[1:] + ["--bogus"], ["--bogus"]),
            ("model_bogus", FIT[1:] + ["--model", "m9"], ["--model"]),
            ("deg_text", FIT[1:] + ["--deg", "x,y"], ["--deg"]),
            ("deg_negative", FIT[1:] + ["--deg", "-1,2"], ["--deg"]),
            ("flex_basis_bogus", FIT[1:] + ["--flex-basis", "spline"], ["--flex-basis"]),
            ("flex_basis_with_rigid_model", FIT[1:] + ["--model", "m2", "--flex-basis", "poly"],
             ["--flex-basis"]),
            ("no_flex_with_model_flex", FIT[1:] + ["--model", "flex", "--no-flex"], ["--no-flex"]),
            ("seed_text", FIT[1:] + ["--seed", "abc"], ["--seed"]),
            ("seed_negative", FIT[1:] + ["--seed", "-1"], ["--seed"]),
            ("seed_huge", FIT[1:] + ["--seed", "99999999999999999999999"], ["--seed"]),
            ("two_datasets", ["ds.json", "ds.json", "-o", "m.carm"], []),
            ("empty_output", ["ds.json", "-o", ""], ["-o"])]:
        case(g, name, a, ["carm-fit"] + cmd, 2, msg=msg, prep=pre, usage=True)
    case(g, "dataset_missing", a, ["carm-fit", "nope.json", "-o", "m.carm"], 1,
         msg=["nope.json"], prep=pre)
    case(g, "dataset_is_empty_folder", a, ["carm-fit", "empty", "-o", "m.carm"], 1,
         msg=["empty"], prep=preps(pre, mkdirs("empty")))


IMG = ["--alpha", "0", "--beta", "0", "--sid", "1000"]
TAGS = {"primary": (0x0018, 0x1510, "(0018,1510)"), "secondary": (0x0018, 0x1511, "(0018,1511)"),
        "sid": (0x0018, 0x1110, "(0018,1110)"), "pitch": (0x0018, 0x1164, "(0018,1164)")}


def images():
    g, a = "images", "C"
    det = lambda f, extra=IMG: ["carm-detect", f] + extra + ["-o", "det.json"]
    old = files("det.json")
    bad = [("empty_png", "v.png", lambda b: b""),
           ("text_as_png", "v.png", lambda b: b"hello, not an image\n"),
           ("truncated_png", "v.png", lambda b: read(b, "png/view_000.png")[:5000]),
           ("png_signature_only", "v.png", lambda b: b"\x89PNG\r\n\x1a\n"),
           ("png_corrupt_idat", "v.png", lambda b: read(b, "png/view_000.png")[:60] +
            b"\x00" * 4000 + read(b, "png/view_000.png")[4060:]),
           ("forged_ihdr_20000", "v.png", lambda b: forged_ihdr(b, 20000, 20000)),
           ("forged_ihdr_0x0", "v.png", lambda b: forged_ihdr(b, 0, 0)),
           ("forged_ihdr_2e9_wide", "v.png", lambda b: forged_ihdr(b, 2000000000, 1)),
           ("forged_ihdr_bitdepth_3", "v.png", lambda b: forged_ihdr(b, 1024, 1024, 3)),
           ("png_1x1", "v.png", lambda b: png(1, 1)),
           ("png_flat_64", "v.png", lambda b: png(64, 64)),
           ("jpeg_garbage", "v.jpg", lambda b: b"\xff\xd8\xff\xe0" + b"\x00" * 100),
           ("tiff_header_only", "v.tif", lambda b: b"II*\x00\x08\x00\x00\x00"),
           ("tiff_forged_huge", "v.tif", lambda b: b"II*\x00\x08\x00\x00\x00\x02\x00"
            b"\x00\x01\x04\x00\x01\x00\x00\x00\x20\x4e\x00\x00"
            b"\x01\x01\x04\x00\x01\x00\x00\x00\x20\x4e\x00\x00\x00\x00\x00\x00"),
           ("unknown_extension_text", "v.xyz", lambda b: b"plain text"),
           ("dicom_marker_then_garbage", "v.dcm", lambda b: b"\x00" * 128 + b"DICM" + b"\x01" * 64),
           ("dicom_truncated_pixels", "v.dcm", lambda b: read(b, "dcm/view_000.dcm")[:600000])]
    for name, fname, make in bad:
        case(g, name, a, det(fname), 1, msg=[fname], prep=preps(old, text(fname, make)))
    case(g, "huge_png_20000", a, det("v.png"), 1, msg=["v.png"], memory_mb=2000, timeout=120,
         prep=preps(old, text("v.png", lambda b: huge_png(20000, 20000))))
    case(g, "image_missing", a, det("nope.png"), 1, msg=["nope.png"], prep=old)
    case(g, "image_is_folder_of_nothing", a, det("emptydir"), 1, msg=["emptydir"],
         prep=preps(old, mkdirs("emptydir")))
    # DICOM tags: every tag x (missing, empty, not a number, out of range).
    tagvals = {"primary": [("abc", b"abc "), ("minus_1000", b"-1000 "), ("200", b"200 "),
                           ("nan", b"nan "), ("inf", b"inf ")],
               "secondary": [("abc", b"abc "), ("minus_1000", b"-1000 "), ("100", b"100 ")],
               "sid": [("abc", b"abc "), ("0", b"0 "), ("minus_1000", b"-1000 "),
                       ("100", b"100 "), ("5000", b"5000"), ("nan", b"nan ")],
               "pitch": [("abc", b"abc "), ("0", b"0\\0 "), ("negative", b"-0.4\\-0.4 "),
                         ("5mm", b"5\\5 "), ("0_01mm", b"0.01\\0.01 ")]}
    src = "dcm/view_000.dcm"
    for tag, (gr, el, label) in TAGS.items():
        key = (gr, el)
        # The pitch is optional in a dataset: without it the view may be read, but an empty
        # tag must still be named as empty (a warning when accepted).
        optional = tag == "pitch"
        case(g, "dicom_%s_missing" % tag, a, det("v.dcm", []), (0, 1) if optional else 1,
             msg=[] if optional else ["v.dcm", label, "missing"], outputs=("det.json",),
             prep=preps(old, text("v.dcm", dicom_mut(src, {key: None}))))
        case(g, "dicom_%s_empty" % tag, a, det("v.dcm", []), (0, 1) if optional else 1,
             msg=["v.dcm", label, "empty"], outputs=("det.json",),
             prep=preps(old, text("v.dcm", dicom_mut(src, {key: b""}))))
        for vname, val in tagvals[tag]:
            case(g, "dicom_%s_%s" % (tag, vname), a, det("v.dcm", []), 1, msg=["v.dcm", label],
                 msg_not=["missing"], prep=preps(old, text("v.dcm", dicom_mut(src, {key: val}))))
    case(g, "dicom_three_tags_missing_all_named", a, det("v.dcm", []), 1,
         msg=["v.dcm", "(0018,1510)"], also=["(0018,1511)", "(0018,1110)"],
         prep=preps(old, text("v.dcm", dicom_mut(src, {(0x18, 0x1510): None, (0x18, 0x1511): None,
                                                      (0x18, 0x1110): None}))))
    case(g, "dicom_rows_zero", a, det("v.dcm", []), 1, msg=["v.dcm", "(0028,0010)"],
         prep=preps(old, text("v.dcm", dicom_mut(src, {(0x28, 0x10): b"\x00\x00"}))))
    case(g, "dicom_columns_huge", a, det("v.dcm", []), 1, msg=["v.dcm", "(0028,0011)"],
         prep=preps(old, text("v.dcm", dicom_mut(src, {(0x28, 0x11): b"\xff\xff"}))))
    case(g, "dicom_bits_stored_20", a, det("v.dcm", []), 1, msg=["v.dcm", "(0028,0101)"],
         prep=preps(old, text("v.dcm", dicom_mut(src, {(0x28, 0x101): b"\x14\x00"}))))
    case(g, "dicom_no_pixel_data", a, det("v.dcm", []), 1, msg=["v.dcm", "(7FE0,0010)"],
         prep=preps(old, text("v.dcm", dicom_mut(src, {(0x7FE0, 0x10): None}))))
    # DICOM by content: whatever the extension, in a folder fitted as it is.
    fitdir = ["carm-fit", "x", "-o", "m.carm", "--model", "m1", "--no-baselines"]

    def renamed(names):
        def run(work, base):
            os.makedirs(os.path.join(work, "x"))
            for i, n in enumerate(names):
                shutil.copyfile(os.path.join(base, "dcm/view_%03d.dcm" % i), os.path.join(work, "x", n))
        return run
    case(g, "dicom_no_extension_fits", a, fitdir, 0, outputs=FIT_SET,
         prep=preps(files(*FIT_SET), renamed(["IM0001", "IM0002", "IM0003", "IM0004"])))
    case(g, "dicom_ima_extension_fits", a, fitdir, 0, outputs=FIT_SET,
         prep=preps(files(*FIT_SET), renamed(["a.IMA", "b.IMA", "c.IMA", "d.IMA"])))
    case(g, "dicom_folder_other_files_listed", a, fitdir, 0, msg=["README.txt"], outputs=FIT_SET,
         prep=preps(files(*FIT_SET), renamed(["a.dcm", "b.dcm", "c.dcm", "d.dcm"]),
                    text("x/README.txt", lambda b: "exported by the console\n"),
                    text("x/DICOMDIR.bak", lambda b: b"\x00" * 200)))
    case(g, "dicom_folder_one_tag_missing", a, fitdir, 1, msg=["b.dcm", "(0018,1511)"],
         prep=preps(files(*FIT_SET), renamed(["a.dcm", "b.dcm", "c.dcm", "d.dcm"]),
                    text("x/b.dcm", dicom_mut("dcm/view_001.dcm", {(0x18, 0x1511): None}))))
    case(g, "dicom_folder_forged_png_inside", a, fitdir, 1, msg=["z.png"],
         prep=preps(files(*FIT_SET), renamed(["a.dcm", "b.dcm", "c.dcm", "d.dcm"]),
                    text("x/z.png", lambda b: forged_ihdr(b, 20000, 20000))))


def detect():
    g, a = "detect", "A"
    base_files = files("det.json", v_DOT_png="png/view_000.png")
    d = lambda *args: ["carm-detect"] + list(args)
    c = lambda name, cmd, msg, prep=base_files, exit=2, usage=False: case(
        g, name, a, cmd, exit, msg=msg, prep=prep, usage=usage)
    c("output_is_image", d("v.png", *IMG, "-o", "v.png"), ["v.png"])
    c("output_is_angles_from", d("png/view_000.png", "--angles-from", "png/dataset.json", "-o",
                                 "png/dataset.json"), ["dataset.json"], prep=files("png"))
    c("output_is_phantom", d("v.png", *IMG, "--phantom", "board.json", "-o", "board.json"),
      ["board.json"], prep=preps(base_files, files("board.json")))
    c("output_symlink_to_image", d("v.png", *IMG, "-o", "out.json"), ["out.json"],
      prep=preps(base_files, symlink("out.json", "v.png")))
    c("output_hardlink_to_image", d("v.png", *IMG, "-o", "hl.json"), ["hl.json"],
      prep=preps(base_files, hardlink("hl.json", "v.png")))
    c("output_dotdot_image", d("v.png", *IMG, "-o", "sub/../v.png"), ["v.png"],
      prep=preps(base_files, mkdirs("sub")))
    c("output_inside_input_folder_named_as_image", d("png", "--angles-from", "png/dataset.json",
                                                     "-o", "png/view_001.png"),
      ["view_001.png"], prep=files("png"))
    c("extension_only", d("v.png", *IMG, "-o", ".json"), [".json"])
    c("output_is_folder", d("v.png", *IMG, "-o", "outdir"), ["outdir"],
      prep=preps(base_files, mkdirs("outdir")))
    c("output_missing_folder", d("v.png", *IMG, "-o", "nodir/out.json"), ["nodir"])
    c("output_unwritable_folder", d("v.png", *IMG, "-o", "ro/out.json"), ["ro"],
      prep=preps(base_files, lock_dir("ro")))
    c("draw_replaces_input", d("v.png", "dr/v_detect.png", *IMG, "--draw", "dr", "-o", "det.json"),
      ["v_detect.png"], prep=preps(base_files, files(dr__v_detect_DOT_png="png/view_001.png")))
    c("draw_overlay_is_output", d("v.png", *IMG, "--draw", ".", "-o", "v_detect.png"),
      ["v_detect.png"])
    c("draw_is_a_file", d("v.png", *IMG, "--draw", "det.json", "-o", "new.json"), ["det.json"])
    c("draw_unwritable", d("v.png", *IMG, "--draw", "ro", "-o", "new.json"), ["ro"],
      prep=preps(base_files, lock_dir("ro")))
    c("no_output", d("v.png", *IMG), ["-o"], usage=True)
    c("no_input", d("-o", "new.json"), [], usage=True)
    c("unknown_option", d("v.png", *IMG, "--bogus", "-o", "det.json"), ["--bogus"], usage=True)
    for opt, v in [("--alpha", "abc"), ("--beta", "x"), ("--sid", ""), ("--wire-width", "w")]:
        c("option_%s_%s" % (opt[2:], v or "empty"), d("v.png", opt, v, "-o", "det.json"), [opt],
          usage=True)
    for opt, v in [("--alpha", "1e6"), ("--alpha", "nan"), ("--beta", "200"), ("--beta", "inf"),
                   ("--sid", "0"), ("--sid", "-5"), ("--sid", "100"), ("--sid", "1e308"),
                   ("--wire-width", "-1"), ("--wire-width", "0")]:
        geo = {"--alpha": "0", "--beta": "0", "--sid": "1000"}
        geo[opt] = v
        args = [x for k, val in geo.items() for x in (k, val)]
        if opt == "--wire-width":
            args += [opt, v]
        c("option_%s_%s" % (opt[2:], v), d("v.png", *args, "-o", "det.json"), [opt], exit=(1, 2),
          usage=True)
    # --angles-from and --phantom: strict JSON and matching.
    for name, mut, field in syntax_mutations("format")[:8]:
        case(g, "angles_from_" + name, "B1", d("png/view_000.png", "--angles-from", "a.json",
                                               "-o", "det.json"), 1, msg=["a.json"],
             prep=preps(base_files, files("png"), text("a.json", lambda b, m=mut: m(
                 read(b, "png/dataset.json").decode()))))
    case(g, "angles_from_no_matching_image", "B1", d("v.png", "--angles-from", "png/dataset.json",
                                                     "-o", "det.json"), 1, msg=["v.png"],
         prep=preps(base_files, files("png")))
    case(g, "angles_from_alpha_nan", "B1", d("png/view_000.png", "--angles-from", "a.json", "-o",
                                             "det.json"), 1, msg=["a.json", "views[0].alpha_deg"],
         prep=preps(base_files, files("png"), text("a.json", json_mut(
             "png/dataset.json", ["views", 0, "alpha_deg"], "raw", "NaN"))))
    case(g, "angles_from_sid_out_of_range", "B1", d("png/view_000.png", "--angles-from", "a.json",
                                                    "-o", "det.json"), 1,
         msg=["a.json", "views[0].sid_mm"],
         prep=preps(base_files, files("png"), text("a.json", json_mut(
             "png/dataset.json", ["views", 0, "sid_mm"], "set", 0))))
    for name, mut, field in syntax_mutations("format")[:6]:
        case(g, "phantom_" + name, "C", d("v.png", *IMG, "--phantom", "b.json", "-o", "det.json"),
             1, msg=["b.json"], prep=preps(base_files, text("b.json", lambda b, m=mut: m(
                 read(b, "board.json").decode()))))
    case(g, "replace_old_dataset", a, d("v.png", *IMG, "-o", "det.json"), 0, outputs=("det.json",),
         prep=base_files)


def sim():
    g, a = "sim", "A"
    old = files(o__dataset_DOT_json="ds.json", o__truth_DOT_json="truth.json")
    s = lambda *args: ["carm-sim", "-o", "o"] + list(args)
    c = lambda name, cmd, msg, prep=old, exit=2, usage=False: case(g, name, a, cmd, exit, msg=msg,
                                                                   prep=prep, usage=usage)
    c("out_is_a_file", ["carm-sim", "-o", "f.json"], ["f.json"], prep=files(f_DOT_json="ds.json"))
    c("dataset_is_folder", s(), ["dataset.json"],
      prep=preps(files(o__truth_DOT_json="truth.json"), mkdirs("o/dataset.json")))
    c("truth_is_folder", s(), ["truth.json"],
      prep=preps(files(o__dataset_DOT_json="ds.json"), mkdirs("o/truth.json")))
    c("holdout_is_folder", s("--holdout"), ["holdout.json"],
      prep=preps(old, mkdirs("o/holdout.json")))
    c("out_unwritable", s(), ["o"], prep=preps(old, lock_dir("o")))
    # -o DIR is "created if absent"; making its parents too is the tool's choice
    case(g, "out_parent_missing", a, ["carm-sim", "-o", "no/such/dir"], (0, 2), msg=[],
         outputs=("no",), prep=old)
    c("out_empty", ["carm-sim", "-o", ""], ["-o"], usage=True)
    c("no_out", ["carm-sim"], ["-o"], usage=True)
    c("unknown_option", s("--bogus"), ["--bogus"], usage=True)
    for opt, v in [("--noise", "-1"), ("--noise", "nan"), ("--noise", "abc"), ("--drop", "1.5"),
                   ("--drop", "-0.1"), ("--outliers", "2"), ("--sid", "0"), ("--sid", "-5"),
                   ("--sid", "100"), ("--sid", "5000"), ("--sid", "abc"), ("--sid", ""),
                   ("--sid", "1000,,900"), ("--sid", "nan"), ("--seed", "abc"), ("--seed", "-1"),
                   ("--holdout-sid", "0"), ("--holdout-sid", "x")]:
        c("option_%s_%s" % (opt[2:], v or "empty"), s(opt, v), [opt], usage=True)
    case(g, "replace_old_set", a, s(), 0, outputs=("o/dataset.json", "o/truth.json"), prep=old)
    # carm-xray-sim
    x = lambda *args: ["carm-xray-sim", "-o", "o", "--views", "0:0", "--photons", "0",
                       "--supersample", "1"] + list(args)
    xold = files(o__dataset_DOT_json="png/dataset.json", o__truth_DOT_json="png/truth.json",
                 o__view_000_DOT_png="png/view_000.png")
    cx = lambda name, cmd, msg, prep=xold, exit=2, usage=False: case(
        "xray_sim", name, a, cmd, exit, msg=msg, prep=prep, usage=usage)
    cx("out_is_a_file", ["carm-xray-sim", "-o", "f.png"], ["f.png"],
       prep=files(f_DOT_png="png/view_000.png"))
    cx("board_is_output", x("--board", "o/dataset.json"), ["dataset.json"])
    cx("board_is_output_image", x("--board", "o/view_000.png"), ["view_000.png"])
    cx("image_is_folder", x(), ["view_000.png"],
       prep=preps(files(o__dataset_DOT_json="png/dataset.json"), mkdirs("o/view_000.png")))
    cx("truth_is_folder", x(), ["truth.json"],
       prep=preps(files(o__dataset_DOT_json="png/dataset.json"), mkdirs("o/truth.json")))
    cx("dicom_is_folder", x("--dicom"), ["view_000.dcm"], prep=preps(xold, mkdirs("o/view_000.dcm")))
    case("xray_sim", "out_parent_missing", a, ["carm-xray-sim", "-o", "no/such/dir", "--views",
                                               "0:0", "--photons", "0", "--supersample", "1"],
         (0, 2), outputs=("no",), prep=xold)
    cx("unknown_option", x("--bogus"), ["--bogus"], usage=True)
    for opt, v in [("--views", ""), ("--views", "a:b"), ("--views", "0"), ("--views", "0:0:0"),
                   ("--views", "200:0"), ("--views", "0:100"), ("--views", "nan:0"),
                   ("--sid", "0"), ("--sid", "100"), ("--sid", "abc"), ("--bits", "20"),
                   ("--bits", "4"), ("--photons", "-1"), ("--supersample", "0"),
                   ("--blur", "-1"), ("--collimate", "0"), ("--collimate", "2"),
                   ("--clutter", "-1"), ("--seed", "x")]:
        cx("option_%s_%s" % (opt[2:], v.replace(":", "_") or "empty"), x(opt, v), [opt],
           exit=2 if opt != "--views" or not v[:1].isdigit() else (1, 2), usage=True)
    for name, mut, field in syntax_mutations("format")[:6]:
        case("xray_sim", "board_" + name, "C", x("--board", "b.json"), 1, msg=["b.json"],
             prep=preps(xold, text("b.json", lambda b, m=mut: m(read(b, "board.json").decode()))))
    case("xray_sim", "replace_old_set", a, x(), 0,
         outputs=("o/dataset.json", "o/truth.json", "o/view_000.png"), prep=xold)


# A board field may also be named by the object whose shape it breaks, or a point by its id
# (points[5] has id 5 in the default board).
BOARD_FIELD_NAMES = {"code.rows": ("code.rows", "in.json: code:"),
                     "points[5].x": ("points[5]", "points: id 5 ")}


def board():
    g = "board"
    old = files("board.json", "board.svg")
    b = lambda *args: ["carm-board"] + list(args)
    c = lambda name, cmd, msg, prep=old, usage=False: case(g, name, "A", cmd, 2, msg=msg,
                                                           prep=prep, usage=usage)
    c("json_and_svg_same_file", b("--json", "x", "--svg", "x"), ["x"])
    c("json_and_svg_same_via_dotdot", b("--json", "x.out", "--svg", "sub/../x.out"), ["x.out"],
      prep=preps(old, mkdirs("sub")))
    c("json_replaces_in", b("--in", "board.json", "--json", "board.json"), ["board.json"])
    c("svg_replaces_in", b("--in", "board.json", "--svg", "board.json"), ["board.json"])
    c("json_symlink_to_in", b("--in", "board.json", "--json", "l.json"), ["l.json"],
      prep=preps(old, symlink("l.json", "board.json")))
    c("svg_hardlink_to_in", b("--in", "board.json", "--svg", "h.svg"), ["h.svg"],
      prep=preps(old, hardlink("h.svg", "board.json")))
    c("json_extension_only", b("--json", ".json"), [".json"])
    c("svg_extension_only", b("--svg", ".svg"), [".svg"])
    c("json_is_folder", b("--json", "d"), ["d"], prep=preps(old, mkdirs("d")))
    c("svg_is_folder", b("--svg", "d"), ["d"], prep=preps(old, mkdirs("d")))
    c("json_missing_folder", b("--json", "nodir/b.json"), ["nodir"])
    c("svg_unwritable_folder", b("--svg", "ro/b.svg"), ["ro"], prep=preps(old, lock_dir("ro")))
    c("svg_fails_json_untouched", b("--json", "board.json", "--svg", "ro/b.svg"), ["ro"],
      prep=preps(old, lock_dir("ro")))
    c("unknown_option", b("--bogus"), ["--bogus"], usage=True)
    c("in_without_value", b("--in"), ["--in"], usage=True)
    case(g, "in_missing", "C", b("--in", "nope.json", "--json", "o.json"), 1, msg=["nope.json"],
         prep=old)
    bj = lambda: b("--in", "in.json", "--json", "board.json", "--svg", "board.svg")
    for name, mut, field in syntax_mutations("format"):
        case(g, "in_" + name, "B1", bj(), 1, msg=["in.json", field] if field else ["in.json"],
             prep=preps(old, text("in.json", lambda bb, m=mut: m(read(bb, "board.json").decode()))))
    fields = {("format",): [("wrong", "set", "carm-dataset")],
              ("version",): [("2", "set", 2), ("string", "set", "1")],
              ("grid", "rows"): [("0", "set", 0), ("1", "set", 1), ("1e6", "set", 1000000),
                                 ("2_5", "set", 2.5), ("string", "set", "27"), ("nan", "raw", "NaN"),
                                 ("missing", "delete", None)],
              ("grid", "cols"): [("0", "set", 0), ("negative", "set", -27), ("missing", "delete", None)],
              ("grid", "pitch_mm"): [("0", "set", 0), ("negative", "set", -10), ("nan", "raw", "NaN"),
                                     ("1e308", "set", 1e308), ("missing", "delete", None)],
              ("grid", "origin_mm"): [("short", "set", [1]), ("string", "set", "x")],
              ("grid", "first_id"): [("fraction", "set", 0.5), ("huge", "set", 4294967296)],
              ("width_mm",): [("0", "set", 0), ("negative", "set", -1)],
              ("material", "wire_mu_per_mm"): [("negative", "set", -1), ("nan", "raw", "NaN")],
              ("material", "dot_thickness_mm"): [("negative", "set", -1)],
              ("code", "rows"): [("mismatch", "set", 25)],
              ("code", "cells"): [("short", "apply", lambda d: d["code"]["cells"].pop()),
                                  ("bad_char", "apply", lambda d: d["code"]["cells"].__setitem__(
                                      0, "2" + d["code"]["cells"][0][1:])),
                                  ("row_length", "apply", lambda d: d["code"]["cells"].__setitem__(
                                      0, d["code"]["cells"][0][1:]))],
              ("dots", 0, "diameter_mm"): [("0", "set", 0), ("nan", "raw", "NaN")],
              ("wires", 0, "width_mm"): [("0", "set", 0), ("negative", "set", -1)],
              ("points", 5, "x"): [("moved", "set", -999), ("1e300", "set", 1e300)],
              ("points",): [("missing", "delete", None), ("empty", "set", [])]}
    for path, muts in fields.items():
        p = list(path)
        for label, how, v in muts:
            make = json_mut("board.json", None, "apply", v) if how == "apply" else \
                json_mut("board.json", p, how, v)
            case(g, "in_%s_%s" % (path_text(p), label), "C", bj(), 1,
                 msg=["in.json", BOARD_FIELD_NAMES.get(path_text(p), path_text(p))],
                 prep=preps(old, text("in.json", make)))
    case(g, "replace_old_pair", "A", b("--json", "board.json", "--svg", "board.svg"), 0,
         outputs=("board.json", "board.svg"), prep=old)


def projtable():
    g = "projtable"
    if not os.path.exists(PROJTABLE):
        return  # no real table: the group reports itself as skipped
    old = files(o__dataset_DOT_json="ds.json", o__truth_DOT_json="truth.json")
    inp = files("projtable.txt")
    pt = lambda *args: ["carm-import-projtable", "p.txt", "--out", "o"] + list(args)

    def line_edit(f):
        """make(base) with f(lines) applied to the table's lines; f returns the 1-based line."""
        def make(base):
            lines = read(base, "projtable.txt").decode().split("\n")
            f(lines)
            return "\n".join(lines)
        return make

    def view_line(n, row):  # 1-based line of row `row` (0 = angles) of view n (1-based)
        return 8 + (n - 1) * 6 + row  # 7 header lines; "@ n" then 4 lines and a blank each

    def set_line(n, row, s):
        def f(lines):
            lines[view_line(n, row) - 1] = s
        return f

    def set_entry(n, row, k, s):
        def f(lines):
            i = view_line(n, row) - 1
            parts = lines[i].split()
            parts[k] = s
            lines[i] = " ".join(parts) + " "
        return f
    cases = [("empty_file", lambda b: b"", ["p.txt"]),
             ("not_a_table", lambda b: b"hello\n", ["p.txt"]),
             ("header_version_2", line_edit(lambda l: l.__setitem__(0, "projtable version 2")),
              ["p.txt", "1"]),
             ("count_too_big", line_edit(lambda l: l.__setitem__(4, "41")), ["p.txt"]),
             ("count_zero", line_edit(lambda l: l.__setitem__(4, "0")), ["p.txt"]),
             ("count_negative", line_edit(lambda l: l.__setitem__(4, "-1")), ["p.txt", "5"]),
             ("count_huge", line_edit(lambda l: l.__setitem__(4, "4000000000")), ["p.txt", "5"]),
             ("count_text", line_edit(lambda l: l.__setitem__(4, "many")), ["p.txt", "5"]),
             ("truncated_mid_matrix", lambda b: read(b, "projtable.txt")[:3000], ["p.txt"]),
             ("bom", lambda b: b"\xef\xbb\xbf" + read(b, "projtable.txt"), ["p.txt"])]
    # view 3 is held out (truth only), view 9 is calibrated (stride 8): both are read
    for n, row, k, s in [(3, 1, 0, "NaN"), (3, 1, 0, "abc"), (3, 2, 3, "inf"), (3, 3, 3, "1e999"),
                         (3, 0, 0, "nan"), (3, 0, 1, "Infinity"), (9, 0, 0, "1e6"),
                         (9, 0, 1, "200"), (3, 0, 0, "1e6"), (7, 2, 2, "1,5"), (9, 1, 1, "NaN")]:
        cases.append(("view%d_row%d_entry%d_%s" % (n, row, k, s), line_edit(set_entry(n, row, k, s)),
                      ["p.txt", str(view_line(n, row))]))
    cases.append(("row_missing_entry", line_edit(set_line(3, 2, "1 2 3")),
                  ["p.txt", str(view_line(3, 2))]))
    cases.append(("row_extra_entry", line_edit(set_line(3, 2, "1 2 3 4 5")),
                  ["p.txt", str(view_line(3, 2))]))
    cases.append(("singular_matrix", line_edit(lambda l: [l.__setitem__(view_line(3, r) - 1,
                                                                       "0 0 0 0") for r in (1, 2, 3)]),
                  ["p.txt", "@3"]))
    for name, make, msg in cases:
        case(g, name, "B1", pt(), 1, msg=msg, prep=preps(old, text("p.txt", make)))
    for opt, v in [("--stride", "0"), ("--stride", "-1"), ("--stride", "x"), ("--offset", "8"),
                   ("--offset", "-1"), ("--lattice-n", "0"), ("--lattice-n", "100000"),
                   ("--lattice-pitch", "0"), ("--noise", "-1"), ("--noise", "nan"),
                   ("--sid", "0"), ("--sid", "100"), ("--sid", "abc"), ("--pixel-spacing", "0"),
                   ("--pixel-spacing", "5"), ("--width", "0"), ("--width", "100000"),
                   ("--height", "-1"), ("--phantom", "bogus"), ("--secondary", "bogus"),
                   ("--seed", "x")]:
        case(g, "option_%s_%s" % (opt[2:], v), "A", pt(opt, v), (1, 2) if opt in (
            "--sid", "--pixel-spacing") and v[:1].isdigit() else 2, msg=[opt],
             prep=preps(old, files(p_DOT_txt="projtable.txt")), usage=True)
    c = lambda name, cmd, msg, prep: case(g, name, "A", cmd, 2, msg=msg, prep=prep)
    c("out_is_the_table", ["carm-import-projtable", "p.txt", "--out", "p.txt"], ["p.txt"],
      files(p_DOT_txt="projtable.txt"))
    c("table_is_output_dataset", ["carm-import-projtable", "o/dataset.json", "--out", "o"],
      ["dataset.json"], files(o__dataset_DOT_json="projtable.txt"))
    c("table_is_output_truth_symlink", ["carm-import-projtable", "t.txt", "--out", "o"],
      ["truth.json"], preps(old, lambda w, b: (os.remove(os.path.join(w, "o/truth.json")),
                                               cp(b, w, "projtable.txt", "o/truth.json"),
                                               os.symlink("o/truth.json", os.path.join(w, "t.txt")))))
    c("truth_is_folder", pt(), ["truth.json"], preps(files(o__dataset_DOT_json="ds.json",
                                                           p_DOT_txt="projtable.txt"),
                                                     mkdirs("o/truth.json")))
    c("out_unwritable", pt(), ["o"], preps(old, files(p_DOT_txt="projtable.txt"),
                                           lambda w, b: immutable(os.path.join(w, "o"), True)))
    case(g, "no_out", "A", ["carm-import-projtable", "p.txt"], 2, msg=["--out"],
         prep=files(p_DOT_txt="projtable.txt"), usage=True)
    case(g, "table_missing", "B1", pt(), 1, msg=["p.txt"], prep=old)
    case(g, "replace_old_set", "A", pt(), 0, outputs=("o/dataset.json", "o/truth.json"),
         prep=preps(old, files(p_DOT_txt="projtable.txt")))


def strict_json_stdout(p, work):
    """carm-query's answer, when it exits 0, is strict JSON with finite numbers only."""
    if p.returncode != 0:
        return None
    for line in p.stdout.splitlines():
        try:
            obj = json.loads(line, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
        except ValueError as e:
            return "stdout is not strict JSON: %s (%s)" % (line[:120], e)
        if obj.get("status") == "ok" and "null" in json.dumps(obj.get("P")):
            return "status ok with a non-finite P: %s" % line[:200]
    return None


def query():
    g, a = "query", "D"
    m = files("m.carm")
    q = lambda *args: ["carm-query"] + list(args)
    ok = ["--alpha", "0", "--beta", "0", "--sid", "1000"]
    for name, cmd, exit, msg in [
            ("no_arguments", q(), 2, []),
            ("unknown_option", q("m.carm", "--bogus"), 2, ["--bogus"]),
            ("alpha_text", q("m.carm", "--alpha", "abc", "--beta", "0", "--sid", "1000"), 2, ["--alpha"]),
            ("alpha_empty", q("m.carm", "--alpha", "", "--beta", "0", "--sid", "1000"), 2, ["--alpha"]),
            ("alpha_only", q("m.carm", "--alpha", "0"), 2, ["--beta"]),
            ("sid_missing_value", q("m.carm", "--alpha", "0", "--beta", "0", "--sid"), 2, ["--sid"]),
            ("alpha_overflow", q("m.carm", "--alpha", "1e400", "--beta", "0", "--sid", "1000"), 2,
             ["--alpha"]),
            ("alpha_nan", q("m.carm", "--alpha", "nan", "--beta", "0", "--sid", "1000"), (1, 2), ["alpha"]),
            ("beta_nan", q("m.carm", "--alpha", "0", "--beta", "nan", "--sid", "1000"), (1, 2), ["beta"]),
            ("sid_nan", q("m.carm", "--alpha", "0", "--beta", "0", "--sid", "nan"), (1, 2), ["sid"]),
            ("alpha_inf", q("m.carm", "--alpha", "inf", "--beta", "0", "--sid", "1000"), (1, 2), ["alpha"]),
            ("sid_zero", q("m.carm", "--alpha", "0", "--beta", "0", "--sid", "0"), (1, 2), ["sid"]),
            ("sid_negative", q("m.carm", "--alpha", "0", "--beta", "0", "--sid", "-1000"), (1, 2), ["sid"]),
            ("alpha_1e308", q("m.carm", "--alpha", "1e308", "--beta", "0", "--sid", "1000"), (1, 2),
             ["alpha"]),
            ("two_models", q("m.carm", "m.carm", *ok), 2, [])]:
        case(g, name, a, cmd, exit, msg=msg, prep=m, check=strict_json_stdout)
    for name, lines, exit, msg in [
            ("stdin_nan", "nan 0 1000\n", 1, ["line 1"]),
            ("stdin_inf_sid", "0 0 inf\n", 1, ["line 1"]),
            ("stdin_two_numbers", "0 0\n", (1, 2), ["line 1"]),
            ("stdin_four_numbers", "0 0 1000 5\n", (1, 2), ["line 1"]),
            ("stdin_text", "abc def ghi\n", (1, 2), ["line 1"]),
            ("stdin_overflow", "1e400 0 1000\n", (1, 2), ["line 1"]),
            ("stdin_third_line_bad", "0 0 1000\n# c\n0 0 x\n", (1, 2), ["line 3"]),
            ("stdin_nul_byte", "0 0 1000\x00\n", (1, 2), ["line 1"])]:
        # a short line must not be called long (the NUL byte is what is wrong)
        case(g, name, a, q("m.carm"), exit, msg=msg, prep=m, stdin=lines, check=strict_json_stdout,
             msg_not=["longer than"] if "nul" in name else ())
    # Blobs the runtime must refuse (exit 3) naming the file; carm_blob_dump.py must agree.
    for name, make, dump_exit in blob_corruptions():
        case(g, "model_" + name, a, q("b.carm", *ok), 3 if dump_exit else 0,
             msg=["b.carm"] if dump_exit else [],
             prep=text("b.carm", make), check=strict_json_stdout)
        case("blob_dump", name, a, ["blob-dump", "b.carm"], dump_exit, msg=["b.carm"] if dump_exit else [],
             prep=text("b.carm", make))
    case(g, "model_missing", a, q("nope.carm", *ok), 3, msg=["nope.carm"])
    case(g, "model_is_folder", a, q("d.carm", *ok), 3, msg=["d.carm"], prep=mkdirs("d.carm"))
    case(g, "model_65MB", a, q("big.carm", *ok), 3, msg=["big.carm"],
         prep=lambda w, b: os.truncate(open(os.path.join(w, "big.carm"), "wb").name, 65 << 20))
    case(g, "model_is_dataset", a, q("ds.json", *ok), 3, msg=["ds.json"], prep=files("ds.json"))
    huge_angle = blob_edit(at_section("PPOL", 8, "<d", 2.7e155))
    case(g, "model_angle_2_7e155_eval", a, q("b.carm", *ok), (0, 1), prep=text("b.carm", huge_angle),
         check=strict_json_stdout)
    case("blob_dump", "eval_angle_2_7e155", a, ["blob-dump", "b.carm", "--eval", "0", "0", "1000"],
         (0, 1), prep=text("b.carm", huge_angle))
    case("blob_dump", "eval_nan_query", a, ["blob-dump", "m.carm", "--eval", "nan", "0", "1000"],
         (0, 1), prep=m)
    case("blob_dump", "eval_1e308_query", a, ["blob-dump", "m.carm", "--eval", "1e308", "0", "1000"],
         (0, 1), prep=m)
    case("blob_dump", "eval_text", a, ["blob-dump", "m.carm", "--eval", "a", "0", "1000"], 2, prep=m)
    case("blob_dump", "eval_too_few", a, ["blob-dump", "m.carm", "--eval", "0", "0"], 2, prep=m)
    case("blob_dump", "no_arguments", a, ["blob-dump"], 2)
    case("blob_dump", "missing_file", a, ["blob-dump", "nope.carm"], 2, msg=["nope.carm"])
    case("blob_dump", "folder", a, ["blob-dump", "d.carm"], 2, msg=["d.carm"], prep=mkdirs("d.carm"))


def model_cases(g, make_cmd, prep=None):
    """The model argument (MODEL.carm, or A/B of carm-diff) that cannot be loaded: exit 3,
    the file named; prep adds the other inputs the command needs."""
    extra = [prep] if prep else []
    for name, make in [("truncated_100", lambda b: read(b, "m.carm")[:100]),
                       ("bitflip_40", flip(off=40)),
                       ("empty", lambda b: b""),
                       ("crcfixed_kine_inf", blob_edit(at_section("KINE", 72, "<d", float("inf")))),
                       ("crcfixed_major_2", blob_edit(at_header(8, "<H", 2)))]:
        case(g, "model_" + name, "D", make_cmd("b.carm"), 3, msg=["b.carm"],
             prep=preps(text("b.carm", make), *extra))
    case(g, "model_missing", "D", make_cmd("nope.carm"), 3, msg=["nope.carm"], prep=prep)
    case(g, "model_is_folder", "D", make_cmd("d.carm"), 3, msg=["d.carm"],
         prep=preps(mkdirs("d.carm"), *extra))
    case(g, "model_is_dataset", "D", make_cmd("ds.json"), 3, msg=["ds.json"],
         prep=preps(files("ds.json"), *extra))


def check_tool():
    g, a = "check", "D"
    std = files("m.carm", "three.json")
    c = lambda *args: ["carm-check"] + list(args)
    ok = ("r.json", "r.svg")
    case(g, "valid_three_views", a, c("m.carm", "three.json", "--report", "r.json"), 0,
         outputs=ok, prep=std)
    case(g, "valid_png_image_dataset", a, c("m.carm", "png/dataset_images.json", "--report",
                                            "r.json"), 0, outputs=ok,
         prep=preps(std, files(png="png"), text("png/dataset_images.json", images_only)))
    case(g, "valid_dicom_folder", a, c("m.carm", "dcm", "--report", "r.json"), 0, outputs=ok,
         prep=preps(std, files(dcm="dcm")))
    for name, cmd, msg in [
            ("no_arguments", c(), []), ("one_argument", c("m.carm"), ["INPUT"]),
            ("three_arguments", c("m.carm", "three.json", "three.json"), ["INPUT"]),
            ("unknown_option", c("m.carm", "three.json", "--bogus"), ["--bogus"]),
            ("warn_px_text", c("m.carm", "three.json", "--warn-px", "abc"), ["--warn-px"]),
            ("warn_px_nan", c("m.carm", "three.json", "--warn-px", "nan"), ["--warn-px"]),
            ("fail_px_negative", c("m.carm", "three.json", "--fail-px", "-1"), ["--fail-px"]),
            ("warn_above_fail", c("m.carm", "three.json", "--warn-px", "3", "--fail-px", "2"),
             ["--warn-px"]),
            ("fail_mm_inf", c("m.carm", "three.json", "--fail-mm", "inf"), ["--fail-mm"]),
            ("min_points_2", c("m.carm", "three.json", "--min-points", "2"), ["--min-points"]),
            ("report_missing_value", c("m.carm", "three.json", "--report"), ["--report"]),
            ("phantom_with_points", c("m.carm", "three.json", "--phantom", "board.json"),
             ["--phantom"])]:
        case(g, name, a, cmd, 2, msg=msg, prep=preps(std, files("board.json")), usage=True)
    # Refused output paths: exit 2 before any work, both files named.
    for name, cmd, msg, prep in [
            ("report_is_input", c("m.carm", "three.json", "--report", "three.json"),
             ["three.json"], std),
            ("report_is_model", c("m.carm", "three.json", "--report", "m.carm"), ["m.carm"], std),
            ("report_svg_is_input", c("m.carm", "three.svg", "--report", "three.json"),
             ["three.svg"], preps(std, files(three_DOT_svg="three.json"))),
            ("report_symlink_to_input", c("m.carm", "three.json", "--report", "r.json"),
             ["r.json"], preps(std, symlink("r.json", "three.json"))),
            ("report_hardlink_of_model", c("m.carm", "three.json", "--report", "r.json"),
             ["r.json"], preps(std, hardlink("r.json", "m.carm"))),
            ("report_folder_missing", c("m.carm", "three.json", "--report", "no/r.json"),
             ["no/r.json"], std),
            ("report_is_folder", c("m.carm", "three.json", "--report", "r.json"), ["r.json"],
             preps(std, mkdirs("r.json"))),
            ("report_only_extension", c("m.carm", "three.json", "--report", ".json"),
             [".json"], std)]:
        case(g, name, a, cmd, 2, msg=msg, prep=prep)
    model_cases(g, lambda m: c(m, "three.json", "--report", "r.json"), files("three.json"))
    # Bad INPUT: exit 1, the file and field named, nothing written.
    bad = lambda name, make, msg: case(g, name, a, c("m.carm", "x.json", "--report", "r.json"),
                                       1, msg=msg, prep=preps(std, text("x.json", make)))
    bad("input_empty", lambda b: b"", ["x.json"])
    bad("input_not_json", lambda b: b"views: 3\n", ["x.json"])
    bad("input_trailing_garbage", lambda b: read(b, "three.json") + b" xyz", ["x.json"])
    bad("input_alpha_text", json_mut("three.json", ["views", 1, "alpha_deg"], "set", "ten"),
        ["x.json", "views[1].alpha_deg"])
    bad("input_alpha_nan", json_mut("three.json", ["views", 0, "alpha_deg"], "raw", "NaN"),
        ["x.json"])
    bad("input_alpha_out_of_range", json_mut("three.json", ["views", 2, "alpha_deg"], "set", 400),
        ["x.json", "views[2].alpha_deg"])
    bad("input_sid_in_cm", json_mut("three.json", ["views", 0, "sid_mm"], "set", 100),
        ["x.json", "views[0].sid_mm"])
    bad("input_no_views", json_mut("three.json", ["views"], "set", []), ["x.json"])
    bad("input_point_id_unknown", json_mut("three.json", ["views", 1, "points", 0, 0], "set",
                                           99999), ["x.json", "views[1]"])
    bad("input_sid_not_calibrated", json_mut("three.json", ["views", 1, "sid_mm"], "set", 1150),
        ["view 1", "sid_not_calibrated"])
    case(g, "input_missing", a, c("m.carm", "nope.json", "--report", "r.json"), 1,
         msg=["nope.json"], prep=std)
    case(g, "input_empty_folder", a, c("m.carm", "e", "--report", "r.json"), 1, msg=["e"],
         prep=preps(std, mkdirs("e")))
    case(g, "image_dataset_names_missing_image", a,
         c("m.carm", "png/dataset_images.json", "--report", "r.json"), 1, msg=["view_001.png"],
         prep=preps(std, files(png="png"), text("png/dataset_images.json", images_only),
                    lambda w, b: os.remove(os.path.join(w, "png", "view_001.png"))))
    case(g, "dicom_without_alpha_tag", a, c("m.carm", "dcm", "--report", "r.json"), 1,
         msg=["view_001.dcm", "(0018,1510)"],
         prep=preps(std, files(dcm="dcm"),
                    text("dcm/view_001.dcm", dicom_mut("dcm/view_001.dcm", {(0x18, 0x1510): None}))))
    case(g, "png_folder_without_angles", a, c("m.carm", "png", "--report", "r.json"), 1,
         msg=["view_000.png", "no acquisition geometry"], prep=preps(std, files(png="png")))


def images_only(base):
    """png/dataset.json without its points: the views name their images only."""
    d = load_json(base, "png/dataset.json")
    for v in d["views"]:
        del v["points"]
    return dump(d)


def diff_tool():
    g, a = "diff", "D"
    std = files("m.carm", "m1150.carm")
    c = lambda *args: ["carm-diff"] + list(args)
    case(g, "valid_self", a, c("m.carm", "m.carm", "--grid", "3", "--report", "r.json"), 0,
         outputs=("r.json", "r.svg"), prep=std)
    for name, cmd, msg in [
            ("no_arguments", c(), []), ("one_model", c("m.carm"), []),
            ("three_models", c("m.carm", "m.carm", "m.carm"), []),
            ("unknown_option", c("m.carm", "m.carm", "--bogus"), ["--bogus"]),
            ("grid_0", c("m.carm", "m.carm", "--grid", "0"), ["--grid"]),
            ("grid_text", c("m.carm", "m.carm", "--grid", "x"), ["--grid"]),
            ("grid_huge", c("m.carm", "m.carm", "--grid", "100000"), ["--grid"]),
            ("sid_text", c("m.carm", "m.carm", "--sid", "abc"), ["--sid"]),
            ("sid_nan", c("m.carm", "m.carm", "--sid", "nan"), ["--sid"]),
            ("report_missing_value", c("m.carm", "m.carm", "--report"), ["--report"])]:
        case(g, name, a, cmd, 2, msg=msg, prep=std, usage=True)
    for name, cmd, msg, prep in [
            ("report_is_model_a", c("m.carm", "m1150.carm", "--report", "m.carm"), ["m.carm"], std),
            ("report_is_model_b", c("m.carm", "m1150.carm", "--report", "m1150.carm"),
             ["m1150.carm"], std),
            ("report_symlink_to_model", c("m.carm", "m.carm", "--report", "r.json"), ["r.json"],
             preps(std, symlink("r.json", "m.carm"))),
            ("report_folder_missing", c("m.carm", "m.carm", "--report", "no/r.json"),
             ["no/r.json"], std)]:
        case(g, name, a, cmd, 2, msg=msg, prep=prep)
    model_cases(g, lambda m: c("m.carm", m, "--report", "r.json"), files("m.carm"))
    case(g, "model_a_missing", a, c("nope.carm", "m.carm", "--report", "r.json"), 3,
         msg=["nope.carm"], prep=std)
    # Refusals of the comparison: exit 1, both models named.
    case(g, "no_common_sid", a, c("m.carm", "m1150.carm", "--report", "r.json"), 1,
         msg=["m.carm", "m1150.carm"], prep=std)
    case(g, "other_image_size", a, c("m.carm", "w.carm", "--report", "r.json"), 1,
         msg=["m.carm", "w.carm"],
         prep=preps(std, text("w.carm", blob_edit(at_section("MODL", 8, "<I", 2048)))))
    case(g, "sid_outside_common_range", a, c("m.carm", "m.carm", "--sid", "1500", "--report",
                                             "r.json"), (1, 2), msg=["1500"], prep=std)


def export_tool():
    g, a = "export", "D"
    std = files("m.carm")
    c = lambda *args: ["carm-export"] + list(args)
    grid = ["--grid", "alpha=-10:10:5,beta=0,sid=1000"]
    case(g, "valid_csv", a, c("m.carm", "--format", "csv", *grid, "-o", "o.csv"), 0,
         outputs=("o.csv",), prep=std)
    case(g, "valid_rtk_trajectory", a, c("m.carm", "--format", "rtk", "--trajectory", "t.txt",
                                         "-o", "o.xml"), 0, outputs=("o.xml",),
         prep=preps(std, text("t.txt", lambda b: "# a\n0 0 1000\n10, -5, 1000 # b\n\n")))
    for name, cmd, msg in [
            ("no_arguments", c(), []),
            ("no_format", c("m.carm", *grid, "-o", "o.csv"), ["--format"]),
            ("format_unknown", c("m.carm", "--format", "vtk", *grid, "-o", "o.csv"), ["vtk"]),
            ("no_output", c("m.carm", "--format", "csv", *grid), ["-o"]),
            ("no_readouts", c("m.carm", "--format", "csv", "-o", "o.csv"), ["--grid"]),
            ("grid_and_trajectory", c("m.carm", "--format", "csv", *grid, "--trajectory", "t.txt",
                                      "-o", "o.csv"), ["--trajectory"]),
            ("grid_step_0", c("m.carm", "--format", "csv", "--grid", "alpha=0:10:0,beta=0,sid=1000",
                              "-o", "o.csv"), ["alpha"]),
            ("grid_stop_below_start", c("m.carm", "--format", "csv", "--grid",
                                        "alpha=10:0:1,beta=0,sid=1000", "-o", "o.csv"), ["alpha"]),
            ("grid_no_sid", c("m.carm", "--format", "csv", "--grid", "alpha=0,beta=0", "-o",
                              "o.csv"), ["sid"]),
            ("grid_alpha_twice", c("m.carm", "--format", "csv", "--grid",
                                   "alpha=0,alpha=1,beta=0,sid=1000", "-o", "o.csv"), ["alpha"]),
            ("grid_text", c("m.carm", "--format", "csv", "--grid", "alpha=x,beta=0,sid=1000", "-o",
                            "o.csv"), ["alpha"]),
            ("grid_nan", c("m.carm", "--format", "csv", "--grid", "alpha=nan,beta=0,sid=1000",
                           "-o", "o.csv"), ["alpha"]),
            ("grid_too_many", c("m.carm", "--format", "csv", "--grid",
                                "alpha=-30:30:0.001,beta=-30:30:0.01,sid=1000", "-o", "o.csv"),
             ["1000000"]),
            ("unknown_option", c("m.carm", "--bogus"), ["--bogus"])]:
        case(g, name, a, cmd, (1, 2) if name == "grid_too_many" else 2, msg=msg,
             prep=preps(std, text("t.txt", lambda b: "0 0 1000\n")), usage=True)
    for name, cmd, msg, prep in [
            ("output_is_model", c("m.carm", "--format", "csv", *grid, "-o", "m.carm"), ["m.carm"],
             std),
            ("output_is_trajectory", c("m.carm", "--format", "csv", "--trajectory", "t.txt", "-o",
                                       "t.txt"), ["t.txt"],
             preps(std, text("t.txt", lambda b: "0 0 1000\n"))),
            ("output_hardlink_of_model", c("m.carm", "--format", "csv", *grid, "-o", "o.csv"),
             ["o.csv"], preps(std, hardlink("o.csv", "m.carm"))),
            ("output_folder_missing", c("m.carm", "--format", "csv", *grid, "-o", "no/o.csv"),
             ["no/o.csv"], std),
            ("output_is_folder", c("m.carm", "--format", "csv", *grid, "-o", "o.csv"), ["o.csv"],
             preps(std, mkdirs("o.csv")))]:
        case(g, name, a, cmd, 2, msg=msg, prep=prep)
    model_cases(g, lambda m: c(m, "--format", "csv", *grid, "-o", "o.csv"))
    for name, body, msg in [
            ("traj_two_fields", "0 0\n", ["t.txt:1"]),
            ("traj_four_fields", "0 0 1000\n0 0 1000 1\n", ["t.txt:2"]),
            ("traj_word", "zero 0 1000\n", ["t.txt:1"]),
            ("traj_nan", "nan 0 1000\n", ["t.txt:1"]),
            ("traj_overflow", "0 1e999 1000\n", ["t.txt:1"]),
            ("traj_nul_byte", "0 0 1000\x00\n", ["t.txt:1"]),
            ("traj_empty", "", ["t.txt"]),
            ("traj_comments_only", "# nothing\n\n", ["t.txt"]),
            ("traj_alpha_physical", "200 0 1000\n", ["t.txt:1", "alpha"]),
            ("traj_sid_in_cm", "0 0 100\n", ["t.txt:1", "sid"]),
            ("traj_outside_domain", "60 0 1000\n", ["t.txt:1", "alpha"]),
            ("traj_sid_not_calibrated", "0 0 1150\n", ["t.txt:1", "sid"])]:
        case(g, name, a, c("m.carm", "--format", "csv", "--trajectory", "t.txt", "-o", "o.csv"), 1,
             msg=msg, prep=preps(std, text("t.txt", lambda b, body=body: body)))
    case(g, "traj_missing", a, c("m.carm", "--format", "csv", "--trajectory", "nope.txt", "-o",
                                 "o.csv"), 1, msg=["nope.txt"], prep=std)
    case(g, "traj_is_folder", a, c("m.carm", "--format", "csv", "--trajectory", "t.txt", "-o",
                                   "o.csv"), 1, msg=["t.txt"], prep=preps(std, mkdirs("t.txt")))
    # A failed export leaves an older output as it was.
    case(g, "bad_trajectory_keeps_old_output", a,
         c("m.carm", "--format", "csv", "--trajectory", "t.txt", "-o", "o.csv"), 1, msg=["t.txt:2"],
         prep=preps(std, text("t.txt", lambda b: "0 0 1000\n0 0 x\n"), text("o.csv", lambda b: "old\n")))


def blob_corruptions():
    """(name, make(base), exit of carm_blob_dump.py: 1 refused, 0 accepted)."""
    out = []
    for n in (0, 7, 8, 23, 24, 31, 39, 100, -1, -4):
        out.append(("truncated_%s" % (n if n >= 0 else "end%d" % n),
                    lambda b, n=n: read(b, "m.carm")[:n] if n >= 0 else read(b, "m.carm")[:n], 1))
    for off in (0, 3, 8, 12, 16, 20, 24, 28, 32, 40, 100, 300):
        out.append(("bitflip_%d" % off, flip(off=off), 1))
    out.append(("bitflip_crc", flip(off_from_end=1), 1))
    out.append(("appended_byte", lambda b: read(b, "m.carm") + b"\x00", 1))
    out.append(("empty", lambda b: b"", 1))
    out.append(("text", lambda b: b"not a model\n", 1))
    crc = [("magic", at_header(1, "<B", ord("X")), 1),
           ("major_2", at_header(8, "<H", 2), 1),
           ("minor_1_accepted", at_header(10, "<H", 1), 0),
           ("file_size_plus_1", lambda b, s: struct.pack_into("<I", b, 12, len(b) + 1), 1),
           ("section_count_0", at_header(16, "<I", 0), 1),
           ("section_count_65", at_header(16, "<I", 65), 1),
           ("header_reserved", at_header(20, "<I", 1), 1),
           ("modl_not_critical", lambda b, s: struct.pack_into("<I", b, s["MODL"][0] + 4, 0), 1),
           ("section_reserved", lambda b, s: struct.pack_into("<I", b, s["MODL"][0] + 12, 1), 1),
           ("modl_tag_unknown", lambda b, s: b.__setitem__(slice(s["MODL"][0], s["MODL"][0] + 4),
                                                             b"MODX"), 1),
           ("tag_nonprintable", lambda b, s: b.__setitem__(s["META"][0] + 1, 0x01), 1),
           ("meta_invalid_utf8", meta_string_byte, 1),
           ("meta_size_wrong", lambda b, s: struct.pack_into("<I", b, s["META"][0] + 8,
                                                             s["META"][2] + 1), 1),
           ("model_kind_9", at_section("MODL", 0, "<I", 9), 1),
           ("modl_flags_reserved", at_section("MODL", 4, "<I", 8), 1),
           ("modl_flags_half_turn", at_section("MODL", 4, "<I", 6), 1),  # mirrored in u and v
           ("image_width_0", at_section("MODL", 8, "<I", 0), 1),
           ("image_width_70000", at_section("MODL", 8, "<I", 70000), 1),
           ("pixel_pitch_nan", at_section("MODL", 16, "<d", float("nan")), 1),
           ("pixel_pitch_negative", at_section("MODL", 16, "<d", -0.4), 1),
           ("kine_r_negative", at_section("KINE", 96, "<d", -1.0), 1),
           ("kine_axis_not_unit", at_section("KINE", 104, "<d", 2.0), 1),
           ("kine_rotation_not_orthonormal", at_section("KINE", 0, "<d", 1.5), 1),
           ("kine_inf", at_section("KINE", 72, "<d", float("inf")), 1),
           ("intr_kind_3", at_section("INTR", 0, "<I", 3), 1),
           ("intr_f_zero", at_section("INTR", 8, "<d", 0.0), 1),
           ("ppol_degree_7", at_section("PPOL", 0, "<I", 7), 1),
           ("ppol_scale_zero", at_section("PPOL", 16, "<d", 0.0), 1),
           ("domn_alpha_min_above_max", at_section("DOMN", 0, "<d", 1e9), 1),
           ("domn_sid_min_zero", at_section("DOMN", 32, "<d", 0.0), 1),
           ("domn_n_views_0", at_section("DOMN", 64, "<I", 0), 1),
           ("domn_n_views_2000", at_section("DOMN", 64, "<I", 2000), 1),
           ("domn_tol_negative", at_section("DOMN", 48, "<d", -1.0), 1)]
    for name, edit, ex in crc:
        out.append(("crcfixed_" + name, blob_edit(edit), ex))
    return out


# Each generator adds its cases; a case names its own group (sim() also makes xray_sim,
# query() also blob_dump).
GENERATORS = [fit_outputs, fit_json, fit_fields, fit_physics, fit_truth, fit_cli, images, detect,
              sim, board, projtable, query, check_tool, diff_tool, export_tool]


def build_cases():
    for f in GENERATORS:
        f()
    seen = set()
    for c in CASES:
        key = (c.group, c.name)
        if key in seen:
            raise RuntimeError("two cases named %s/%s" % key)
        seen.add(key)
    return CASES


# ---------------------------------------------------------------- the runner
def snapshot(work):
    """{relative path: digest} of everything under work; symlinks by their target."""
    out = {}
    for root, dirs, names in os.walk(work):
        for n in dirs + names:
            p = os.path.join(root, n)
            rel = os.path.relpath(p, work)
            st = os.lstat(p)
            if stat.S_ISLNK(st.st_mode):
                out[rel] = "link:" + os.readlink(p)
                if n in dirs:
                    dirs.remove(n)
            elif stat.S_ISDIR(st.st_mode):
                out[rel] = "dir"
            else:
                h = hashlib.sha256()
                with open(p, "rb") as f:
                    for chunk in iter(lambda: f.read(1 << 20), b""):
                        h.update(chunk)
                out[rel] = "file:" + h.hexdigest()
    return out


def clear(path):
    if os.path.lexists(path):
        subprocess.run(["chattr", "-R", "-i", path], capture_output=True)
        shutil.rmtree(path, ignore_errors=True)


def limit_memory(mb):
    def set_limit():
        resource.setrlimit(resource.RLIMIT_AS, (mb << 20, mb << 20))
    return set_limit


def run_case(c, bindir, runroot, base):
    work = os.path.join(runroot, c.group, c.name)
    clear(work)
    os.makedirs(work)
    try:
        if c.prep:
            c.prep(work, base)
    except Exception as e:  # a case whose inputs cannot be made is a failure of the suite
        return c, "prep failed: %r" % e, None
    before = snapshot(work)
    argv = [a.replace("{work}", work) for a in tool_argv(bindir, c.cmd)]
    try:
        p = subprocess.run(argv, cwd=work, capture_output=True, text=True, errors="replace",
                           input=c.stdin, timeout=c.timeout,
                           preexec_fn=limit_memory(c.memory_mb) if c.memory_mb else None)
    except subprocess.TimeoutExpired:
        clear_immutable(work)
        return c, "timed out after %d s" % c.timeout, None
    clear_immutable(work)
    after = snapshot(work)
    problems = judge(c, p, before, after, work)
    return c, problems, p


def pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def clear_immutable(work):
    subprocess.run(["chattr", "-R", "-i", work], capture_output=True)


def alternatives(s):
    return s if isinstance(s, tuple) else (s,)


def judge(c, p, before, after, work):
    out = (p.stdout or "") + "\n" + (p.stderr or "")
    lines = out.splitlines()
    bad = []
    if p.returncode not in c.exit:
        bad.append("exit %d, expected %s" % (p.returncode, "/".join(map(str, c.exit))))
    if c.msg:
        # the form "TOOL: FILE: FIELD: ...": the line starts with the tool's name
        prefix = c.cmd[0] + ":" if c.cmd[0] in WRITERS | {"carm-query"} else ""
        hit = [l for l in lines if l.startswith(prefix) and
               all(any(a in l for a in alternatives(s)) for s in c.msg)]
        if not hit:
            bad.append("no line %snames %s" % ("'%s ...' " % prefix if prefix else "", " + ".join(" or ".join(repr(a) for a in alternatives(s))
                                                       for s in c.msg)))
        elif c.msg_not and any(any(s in l for s in c.msg_not) for l in hit):
            bad.append("the line says %s" % "/".join(repr(s) for s in c.msg_not))
    for s in c.also:
        if s not in out:
            bad.append("no %r in the output" % s)
    for s in FORBID:
        if s in out:
            bad.append("prints %r" % s)
    if p.returncode < 0:
        bad.append("killed by signal %d" % -p.returncode)
    tmp = [k for k in after if ".tmp" in os.path.basename(k)]
    if tmp:
        bad.append("temporary files left: %s" % ", ".join(tmp[:3]))
    allowed = set(c.outputs) if p.returncode == 0 else set()
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k) and
                     k not in allowed and not any(k.startswith(o + "/") for o in allowed))
    if changed:
        bad.append("changed or added: %s" % ", ".join(changed[:4]))
    if p.returncode == 0:
        missing = [o for o in c.outputs if o not in after]
        if missing:
            bad.append("exit 0 but missing outputs: %s" % ", ".join(missing))
    elif (c.nothing and p.returncode in (1, 2, 4) and not (c.usage and p.returncode == 2)
          and "Nothing was written" not in out):
        bad.append("no 'Nothing was written'")
    if c.check:
        e = c.check(p, work)
        if e:
            bad.append(e)
    return "; ".join(bad)


def main():
    global BIN
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin")
    ap.add_argument("--work")
    ap.add_argument("--group", action="append")
    ap.add_argument("--case", help="only cases whose name contains this")
    ap.add_argument("--list", action="store_true", help="print the case counts and exit")
    ap.add_argument("--min", type=int, default=0, help="with --list: fail below this total")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("-v", "--verbose", action="store_true", help="print failing cases' output")
    ap.add_argument("--show", action="store_true", help="print every case's output")
    args = ap.parse_args()
    cases = build_cases()
    if args.list:
        counts = {}
        for c in cases:
            counts[c.group] = counts.get(c.group, 0) + 1
        for gname in sorted(counts):
            print("%-12s %4d" % (gname, counts[gname]))
        print("total        %4d" % len(cases))
        if not os.path.exists(PROJTABLE):
            print("(projtable: no ../shared/data, its cases are not generated)")
        return 0 if len(cases) >= args.min else 1
    if not args.bin or not args.work:
        ap.error("--bin and --work are required to run cases")
    BIN = args.bin
    sel = [c for c in cases if (not args.group or c.group in args.group) and
           (not args.case or args.case in c.name)]
    if not sel:
        print("no case selected%s" % (" (projtable needs ../shared/data)" if args.group == [
            "projtable"] else ""))
        print("0 passed, 0 failed")
        return 0
    base = os.path.join(args.work, "base")
    make_base(args.bin, base)
    # One folder per run, so that two runs (two ctest invocations) never share a case folder;
    # the folders of runs that are gone are removed, a failing case's folder is kept.
    for n in os.listdir(args.work):
        if n.startswith("run-") and not pid_alive(int(n[4:])):
            clear(os.path.join(args.work, n))
    runroot = os.path.join(args.work, "run-%d" % os.getpid())
    results = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futs = [pool.submit(run_case, c, args.bin, runroot, base) for c in sel]
        for f in futs:
            results.append(f.result())
    for c, problems, p in results:
        if not problems:
            clear(os.path.join(runroot, c.group, c.name))
    npass = 0
    width = max(len(c.group + "/" + c.name) for c in sel)
    for c, problems, p in results:
        status = "FAIL" if problems else "ok"
        npass += not problems
        code = p.returncode if p is not None else "-"
        print("%-4s %-*s exit %-4s %s%s" % (status, width, c.group + "/" + c.name, code,
                                           "[%s] " % c.area if problems else "", problems))
        if p is not None and (args.show or (problems and args.verbose)):
            print("     $ " + " ".join(c.cmd))
            shown = [l for l in (p.stderr or "").splitlines() if not l.rstrip().endswith("%")]
            for line in (shown + (p.stdout or "").splitlines())[:6]:
                print("     | " + line[:300])
    nfail = len(results) - npass
    if nfail:
        print("failing case folders: %s" % runroot)
    print("%d passed, %d failed" % (npass, nfail))
    return 1 if nfail else 0


BIN = None
if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""carm-check and carm-diff end to end: exit codes, reports, refusals (docs/check.md).

Usage: check_e2e.py CASE --bin DIR --work DIR
A C-arm is simulated with carm-sim, calibrated with carm-fit (M1 at SID 1000 mm), and
checked with 3 of a second simulation's views (another noise seed): the views of the same
C-arm, so the check passes at the default limits; limits below its figure warn or fail.
"""
import argparse
import hashlib
import json
import os
import shutil
import struct
import subprocess
import sys
import xml.dom.minidom
import zlib


class Failure(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Failure(what)


def run(cmd, expect):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if p.returncode != expect:
        raise Failure("%s\nexit %d, expected %d\nstdout:\n%s\nstderr:\n%s" %
                      (" ".join(cmd), p.returncode, expect, p.stdout, p.stderr))
    return p


def model_and_views(b, w, sid=1000):
    """A fitted M1 model at `sid` and 3 new views of the same C-arm (seed 2)."""
    run([b("carm-sim"), "-o", w("cal"), "--sid", str(sid), "--seed", "1"], 0)
    run([b("carm-fit"), w("cal/dataset.json"), "-o", w("m.carm"), "--model", "m1", "--quiet"], 0)
    run([b("carm-sim"), "-o", w("new"), "--sid", str(sid), "--seed", "2"], 0)
    with open(w("new/dataset.json")) as f:
        d = json.load(f)
    keep = {(-30, 0), (0, 20), (30, -20)}
    d["views"] = [v for v in d["views"] if (v["alpha_deg"], v["beta_deg"]) in keep]
    check(len(d["views"]) == 3, "the simulated grid lacks a check view")
    with open(w("three.json"), "w") as f:
        json.dump(d, f)
    return w("m.carm"), w("three.json")


def case_check_pass_warn_fail(b, w):
    model, views = model_and_views(b, w)
    run([b("carm-check"), model, views, "--report", w("r.json")], 0)
    with open(w("r.json")) as f:
        r = json.load(f)
    check(r["format"] == "carm-check-report" and r["verdict"] == "pass", "verdict %s" % r["verdict"])
    check(len(r["views"]) == 3, "3 views in the report")
    o = r["overall"]
    # Same C-arm, 0.1 px noise: the rms is the noise (0.14 px) plus M1's own small error.
    check(0.1 < o["rms_px"] < 0.3, "rms %.3f px" % o["rms_px"])
    worst = max(v["rms_px"] for v in r["views"])
    check(abs(o["worst_view_rms_px"] - worst) < 1e-12, "worst view rms")
    for v in r["views"]:
        check(abs(v["rms_mm_at_isocentre"] - v["rms_px"] * v["mm_per_px_at_isocentre"]) < 1e-9,
              "mm = px * mm_per_px")
    xml.dom.minidom.parse(w("r.svg"))
    # Limits below the figure: warn (5), fail (6); the report is written and says so.
    run([b("carm-check"), model, views, "--report", w("r.json"), "--warn-px", str(0.5 * worst),
         "--quiet"], 5)
    with open(w("r.json")) as f:
        check(json.load(f)["verdict"] == "warn", "warn verdict in the report")
    run([b("carm-check"), model, views, "--report", w("r.json"), "--warn-px", str(0.3 * worst),
         "--fail-px", str(0.6 * worst), "--quiet"], 6)
    run([b("carm-check"), model, views, "--report", w("r.json"), "--fail-mm",
         str(0.5 * o["worst_view_rms_mm_at_isocentre"]), "--quiet"], 6)


def moved_alpha_axis(model, out, axis, mm):
    """A copy of `model` whose alpha axis is moved `mm` along ref axis 0 (x, sideways) or 2
    (z, along the beam): KINE's point p (docs/blob-format.md 3.2), the CRC made good."""
    b = bytearray(open(model, "rb").read())
    off = 24
    for _ in range(struct.unpack_from("<I", b, 16)[0]):
        if b[off:off + 4] == b"KINE":
            at = off + 16 + 128 + 8 * axis
            struct.pack_into("<d", b, at, struct.unpack_from("<d", b, at)[0] + mm)
        off += 16 + struct.unpack_from("<I", b, off + 8)[0]
    b[-4:] = struct.pack("<I", zlib.crc32(bytes(b[:-4])) & 0xFFFFFFFF)
    with open(out, "wb") as f:
        f.write(b)
    return out


def check_rms(b, w, model, views, expect, name, extra=()):
    run([b("carm-check"), model, views, "--report", w(name + ".json"), "--quiet"] + list(extra),
        expect)
    with open(w(name + ".json")) as f:
        r = json.load(f)
    check(r["input"] == views and len(r["views"]) == 3, "%s: 3 views of %s" % (name, views))
    return r


def case_check_from_images(b, w):
    """The image path: 3 views rendered by carm-xray-sim (PNG named by an image-only dataset,
    and a DICOM folder whose tags carry the angles), detected by carm-check itself, against
    the M1 model of the same simulated C-arm (pass), of the C-arm with its alpha axis moved
    5 mm along the beam (fail) and 0.5 mm sideways (the 0.5 mm resolution)."""
    model, _ = model_and_views(b, w)
    views = "-30:0,0:20,30:-20"
    run([b("carm-xray-sim"), "-o", w("png"), "--views", views, "--seed", "5"], 0)
    run([b("carm-xray-sim"), "-o", w("dcm"), "--views", views, "--seed", "5", "--dicom"], 0)
    with open(w("png/dataset.json")) as f:
        d = json.load(f)
    for v in d["views"]:
        del v["points"]  # only the images: carm-check must detect them
    with open(w("png/images.json"), "w") as f:
        json.dump(d, f)
    far = moved_alpha_axis(model, w("far.carm"), 2, 5.0)
    near = moved_alpha_axis(model, w("near.carm"), 0, 0.5)
    for src in (w("png/images.json"), w("dcm")):
        name = os.path.basename(src).split(".")[0]
        same = check_rms(b, w, model, src, 0, name + "_same")
        check(same["verdict"] == "pass", "%s: the same C-arm: %s" % (src, same["verdict"]))
        # The same C-arm: what is left is M1's own error and the detection noise (~0.02 px).
        check(same["overall"]["rms_px"] < 0.1, "%s: rms %.3f px" % (src, same["overall"]["rms_px"]))
        moved = check_rms(b, w, far, src, 6, name + "_far")
        check(moved["verdict"] == "fail", "%s: 5 mm: %s" % (src, moved["verdict"]))
        half = check_rms(b, w, near, src, 0, name + "_near")
        # 0.5 mm at the isocentre: the figure moves by several times the detection noise.
        ratio = half["overall"]["rms_px"] / same["overall"]["rms_px"]
        check(ratio > 4, "%s: 0.5 mm sideways moves the rms only %.2fx" % (src, ratio))
        print("%s: same %.3f px, 0.5 mm %.3f px (%.1fx), 5 mm %.3f px" % (
            src, same["overall"]["rms_px"], half["overall"]["rms_px"], ratio,
            moved["overall"]["rms_px"]))
        xml.dom.minidom.parse(w(name + "_far.svg"))


def case_check_refusals(b, w):
    model, views = model_and_views(b, w)
    with open(w("bad.carm"), "wb") as f:
        f.write(b"x" * 64)
    p = run([b("carm-check"), w("bad.carm"), views], 3)
    check("bad.carm" in p.stderr and "bad_magic" in p.stderr, p.stderr)
    run([b("carm-check"), model], 2)
    run([b("carm-check"), model, views, "--warn-px", "3", "--fail-px", "2"], 2)
    digest = hashlib.sha256(open(views, "rb").read()).hexdigest()
    p = run([b("carm-check"), model, views, "--report", views], 2)
    check(hashlib.sha256(open(views, "rb").read()).hexdigest() == digest, "the input changed")
    check("Nothing was written" in p.stderr, p.stderr)
    # A view at another SID than the M1 model's: bad input, named.
    with open(views) as f:
        d = json.load(f)
    d["views"][1]["sid_mm"] = 1150
    with open(w("other_sid.json"), "w") as f:
        json.dump(d, f)
    p = run([b("carm-check"), model, w("other_sid.json"), "--report", w("o.json")], 1)
    check("view 1" in p.stderr and "sid_not_calibrated" in p.stderr, p.stderr)
    check(not os.path.exists(w("o.json")), "a report was written for bad input")


def case_diff_self_and_refusals(b, w):
    model, _ = model_and_views(b, w)
    run([b("carm-diff"), model, model, "--report", w("d.json"), "--grid", "5"], 0)
    with open(w("d.json")) as f:
        d = json.load(f)
    check(d["format"] == "carm-diff-report" and d["summary"]["max_px"] < 1e-6,
          "self diff %g px" % d["summary"]["max_px"])
    xml.dom.minidom.parse(w("d.svg"))
    # An M1 model at another SID: no common domain, refused by name (exit 1).
    run([b("carm-sim"), "-o", w("cal2"), "--sid", "1150", "--seed", "1"], 0)
    run([b("carm-fit"), w("cal2/dataset.json"), "-o", w("m1150.carm"), "--model", "m1",
         "--quiet"], 0)
    p = run([b("carm-diff"), model, w("m1150.carm"), "--report", w("x.json")], 1)
    check("no common domain" in p.stderr and "m1150.carm" in p.stderr, p.stderr)
    run([b("carm-diff"), model, w("nothing.carm")], 3)
    run([b("carm-diff"), model, model, "--grid", "0"], 2)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    work = os.path.join(a.work, a.case)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    b = lambda name: os.path.join(a.bin, name)
    w = lambda name: os.path.join(work, name)
    try:
        globals()["case_" + a.case](b, w)
    except Failure as e:
        print("FAIL: %s" % e)
        return 1
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""End-to-end tests of carm-sim -> carm-fit -> carm-query, against the simulator's truth.

Usage: cli_e2e.py CASE --bin DIR --work DIR
Each CASE is one CTest test. The error against truth is recomputed here, independently of
fitter/truth, from carm-query's P (the C runtime reading the blob) and the true P that
carm-sim wrote: the mean pixel distance over a 5x5x5 lattice spanning +-100 mm around the
point nearest to the true central rays (docs/usage.md, "Error against truth").
"""
import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as xml_etree

TARGET_M1_PX = 0.02   # issue: M1 at 0.1 px noise, mean error vs truth at calibrated views
TARGET_M2_PX = 0.3    # issue: M2 at held-out orientations inside the range
TARGET_M3_PX = 0.5    # issue: M3 at held-out SIDs

REPORT_FIELDS = ["rms_px", "mean_px", "max_px", "model", "views", "iterations", "parameters",
                 "rejected", "axis_check", "cross_validation", "uncertainty", "notes", "seed",
                 "dataset", "seconds", "baselines"]
VIEW_FIELDS = ["alpha_deg", "beta_deg", "sid_mm", "n_points", "n_rejected", "mean_px", "max_px"]
PARAM_FIELDS = ["name", "value", "sigma", "held", "why"]


class Failure(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Failure(what)


def run(cmd, expect=None, stdin=None):
    p = subprocess.run(cmd, capture_output=True, text=True, input=stdin, timeout=120)
    if expect is not None and p.returncode != expect:
        raise Failure("%s\nexit %d, expected %d\nstdout:\n%s\nstderr:\n%s" %
                      (" ".join(cmd), p.returncode, expect, p.stdout, p.stderr))
    return p


# --- a small independent implementation of the truth metric --------------------------
def det3(m):
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


def solve3(a, b):  # Cramer's rule; a is 3x3, well conditioned here
    d = det3(a)
    out = []
    for i in range(3):
        m = [row[:] for row in a]
        for r in range(3):
            m[r][i] = b[r]
        out.append(det3(m) / d)
    return out


def central_ray(P):
    M = [row[:3] for row in P]
    s = 1.0 if det3(M) > 0 else -1.0
    c = solve3(M, [-P[0][3], -P[1][3], -P[2][3]])
    d = [s * x for x in M[2]]
    n = math.sqrt(sum(x * x for x in d))
    return c, [x / n for x in d]


def rays_centre(rays):
    A = [[0.0] * 3 for _ in range(3)]
    b = [0.0] * 3
    for c, d in rays:
        Q = [[(1.0 if i == j else 0.0) - d[i] * d[j] for j in range(3)] for i in range(3)]
        for i in range(3):
            for j in range(3):
                A[i][j] += Q[i][j]
            b[i] += sum(Q[i][j] * c[j] for j in range(3))
    return solve3(A, b)


def lattice(centre):
    steps = [-100.0, -50.0, 0.0, 50.0, 100.0]
    return [[centre[0] + x, centre[1] + y, centre[2] + z] for x in steps for y in steps for z in steps]


def project(P, X):
    h = [sum(P[r][c] * X[c] for c in range(3)) + P[r][3] for r in range(3)]
    return h[0] / h[2], h[1] / h[2]


def mean_error(P_true, P_fit, pts):
    tot = 0.0
    for X in pts:
        ut, vt = project(P_true, X)
        uf, vf = project(P_fit, X)
        tot += math.hypot(ut - uf, vt - vf)
    return tot / len(pts)


def as34(P):
    if len(P) == 12:
        return [P[0:4], P[4:8], P[8:12]]
    return P


def truth_views(truth, key="views"):
    return [v for v in truth.get(key, []) if v.get("setup", "motion") == "motion"]


# --- helpers ---------------------------------------------------------------------------
class Env:
    def __init__(self, bin_dir, work):
        self.bin = bin_dir
        self.work = work

    def exe(self, name):
        return os.path.join(self.bin, name)

    def fresh(self, name):
        d = os.path.join(self.work, name)
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        return d

    def sim(self, out, *args):
        run([self.exe("carm-sim"), "-o", out] + list(args), expect=0)
        check(os.path.isfile(os.path.join(out, "dataset.json")), "carm-sim wrote no dataset.json")
        check(os.path.isfile(os.path.join(out, "truth.json")), "carm-sim wrote no truth.json")

    def query(self, blob, alpha, beta, sid):
        p = run([self.exe("carm-query"), blob, "--alpha", str(alpha), "--beta", str(beta),
                 "--sid", str(sid)], expect=0)
        q = json.loads(p.stdout)
        check(q.get("status") == "ok", "carm-query status %r" % q.get("status"))
        return as34(q["P"])


def load(path):
    with open(path) as f:
        return json.load(f)


def check_report(rep):
    for k in REPORT_FIELDS:
        check(k in rep, "report lacks %r" % k)
    check(len(rep["views"]) > 0, "report has no views")
    for k in VIEW_FIELDS:
        check(k in rep["views"][0], "report view lacks %r" % k)
    check(len(rep["parameters"]) > 0, "report has no parameters")
    for k in PARAM_FIELDS:
        check(k in rep["parameters"][0], "report parameter lacks %r" % k)
    check(len(rep["iterations"]) > 0, "report has an empty iteration log")
    check(len(rep["dataset"]["sha256"]) == 64, "dataset sha256 is not 64 hex digits")
    for k in ("rms_px", "mean_px", "max_px"):
        check(isinstance(rep[k], (int, float)) and rep[k] >= 0, "report %s not a number >= 0" % k)


def no_outputs(d, names=("model.carm", "model.json", "model.report.json", "model.report.svg")):
    left = [n for n in os.listdir(d) if n in names or ".tmp" in n]
    check(not left, "files left behind after a failure: %s" % left)


# --- cases -----------------------------------------------------------------------------
def case_usage(env):
    p = run([env.exe("carm-fit"), "--help"], expect=0)
    check("Exit status" in p.stdout and "--truth" in p.stdout, "--help lacks the exit codes")
    run([env.exe("carm-fit")], expect=2)
    run([env.exe("carm-fit"), "x.json", "-o", "m.carm", "--bogus"], expect=2)
    run([env.exe("carm-fit"), "x.json", "-o", "m.carm", "--model", "m9"], expect=2)
    run([env.exe("carm-fit"), "x.json", "-o", "m.txt"], expect=2)
    run([env.exe("carm-fit"), "x.json", "-o", "m.carm", "--deg", "2"], expect=2)
    # An output folder that does not exist is refused before any work (exit 2), naming it.
    p = run([env.exe("carm-fit"), "x.json", "-o", "/nonexistent-carm-dir/m.carm"], expect=2)
    check("/nonexistent-carm-dir" in p.stderr, "the message does not name the folder:\n" + p.stderr)


def case_m1_truth(env):
    d = env.fresh("m1_truth")
    env.sim(d, "--seed", "11", "--noise", "0.1")
    blob = os.path.join(d, "model.carm")
    p = run([env.exe("carm-fit"), os.path.join(d, "dataset.json"), "-o", blob, "--model", "m1",
             "--truth", os.path.join(d, "truth.json"), "--seed", "5"], expect=0)
    for n in ("model.carm", "model.json", "model.report.json", "model.report.svg"):
        check(os.path.isfile(os.path.join(d, n)), "missing output " + n)
    check("truth" in p.stdout and "dumay" in p.stdout, "summary lacks truth / dumay lines:\n" + p.stdout)
    rep = load(os.path.join(d, "model.report.json"))
    check_report(rep)
    check(rep["model"] == "m1", "model %r, expected m1" % rep["model"])
    check(rep["seed"] == 5, "seed not recorded")
    check(rep["truth"]["mean_px"] <= TARGET_M1_PX,
          "M1 mean error vs truth %.4f px > %.2f px" % (rep["truth"]["mean_px"], TARGET_M1_PX))
    dumay = rep["baselines"]["dumay"]
    check(dumay["ran"], "the Dumay baseline did not run: %s" % dumay.get("error"))
    check(dumay["mean_px"] > rep["mean_px"], "Dumay baseline fits better than M1")
    twin = load(os.path.join(d, "model.json"))
    check(twin.get("format") == "carm-model-json", "model.json is not the blob's JSON twin")

    # Independent check through the C runtime: carm-query's P at calibrated views vs the
    # true P carm-sim wrote, with the metric recomputed here.
    truth = load(os.path.join(d, "truth.json"))
    tv = truth_views(truth)
    pts = lattice(rays_centre([central_ray(as34(v["P"])) for v in tv]))
    errs = []
    for v in tv[::7]:
        P_fit = env.query(blob, v["alpha_deg"], v["beta_deg"], v["sid_mm"])
        errs.append(mean_error(as34(v["P"]), P_fit, pts))
    mean = sum(errs) / len(errs)
    check(mean <= TARGET_M1_PX, "carm-query P vs truth: mean %.4f px > %.2f" % (mean, TARGET_M1_PX))
    check(abs(mean - sum(e["mean_px"] for e in rep["truth"]["views"][::7]) / len(errs)) < 1e-6,
          "carm-fit's truth figure disagrees with this script's recomputation")


def case_auto_m3(env):
    d = env.fresh("auto_m3")
    env.sim(d, "--seed", "3", "--sid", "1000,1150", "--plate-series", "--holdout",
            "--holdout-sid", "1075")
    blob = os.path.join(d, "model.carm")
    # --no-baselines: case_m1_truth covers them; this keeps the case under 20 s.
    p = run([env.exe("carm-fit"), os.path.join(d, "dataset.json"), "-o", blob,
             "--truth", os.path.join(d, "truth.json"), "--no-baselines"], expect=0)
    check("m3" in p.stdout, "carm-fit did not say it chose M3:\n" + p.stdout)
    rep = load(os.path.join(d, "model.report.json"))
    check_report(rep)
    check(rep["model"] == "m3", "model %r, expected m3 (plate series + 2 SIDs)" % rep["model"])
    check(len(rep["notes"]) > 0, "no notes saying why the model was chosen")
    check(rep["truth"]["mean_px"] <= TARGET_M3_PX,
          "M3 mean error vs truth %.3f px > %.1f" % (rep["truth"]["mean_px"], TARGET_M3_PX))
    check(rep["truth"]["heldout"]["mean_px"] <= TARGET_M3_PX,
          "M3 at held-out SID (carm-fit's figure) %.3f px" % rep["truth"]["heldout"]["mean_px"])
    check(rep["baselines"] == {}, "--no-baselines still fitted baselines")
    # A held-out SID (1075 mm) at the held-out orientations, through carm-query.
    truth = load(os.path.join(d, "truth.json"))
    held = truth_views(truth.get("holdout", {}))
    check(held, "carm-sim --holdout wrote no held-out truth")
    check(all(v["sid_mm"] == 1075 for v in held), "held-out views not at SID 1075")
    pts = lattice(rays_centre([central_ray(as34(v["P"])) for v in truth_views(truth)]))
    errs = [mean_error(as34(v["P"]), env.query(blob, v["alpha_deg"], v["beta_deg"], v["sid_mm"]), pts)
            for v in held]
    mean = sum(errs) / len(errs)
    check(mean <= TARGET_M3_PX, "M3 at held-out views: mean %.3f px > %.1f" % (mean, TARGET_M3_PX))


def bad_dataset(env, name, text, expect_words):
    d = env.fresh(name)
    ds = os.path.join(d, "dataset.json")
    if text is not None:
        with open(ds, "w") as f:
            f.write(text)
    p = run([env.exe("carm-fit"), ds, "-o", os.path.join(d, "model.carm")])
    check(p.returncode == 1, "exit %d for a bad dataset, expected 1\n%s" % (p.returncode, p.stderr))
    check(ds in p.stderr, "the message does not name the file:\n" + p.stderr)
    for w in expect_words:
        check(w in p.stderr, "the message lacks %r:\n%s" % (w, p.stderr))
    no_outputs(d)


def case_bad_missing(env):
    bad_dataset(env, "bad_missing", None, [])


def case_bad_json(env):
    bad_dataset(env, "bad_json", '{"format": "carm-dataset", "version": 1, "views": [', [])


def case_bad_point_id(env):
    d = env.fresh("bad_point_src")
    env.sim(d, "--seed", "2")
    ds = load(os.path.join(d, "dataset.json"))
    ds["views"][3]["points"][0][0] = 987654
    bad_dataset(env, "bad_point_id", json.dumps(ds), ["987654"])


def case_fit_failure_keeps_old(env):
    # A dataset that parses but cannot be fitted (two views) must fail with exit 1 and
    # leave an older model untouched.
    d = env.fresh("fit_failure")
    env.sim(d, "--seed", "4")
    ds = load(os.path.join(d, "dataset.json"))
    ds["views"] = ds["views"][:2]
    with open(os.path.join(d, "small.json"), "w") as f:
        json.dump(ds, f)
    blob = os.path.join(d, "model.carm")
    with open(blob, "wb") as f:
        f.write(b"old")
    p = run([env.exe("carm-fit"), os.path.join(d, "small.json"), "-o", blob, "--model", "m1"])
    check(p.returncode == 1, "exit %d for an unfittable dataset, expected 1\n%s" % (p.returncode, p.stderr))
    check("small.json" in p.stderr, "the message does not name the input:\n" + p.stderr)
    with open(blob, "rb") as f:
        check(f.read() == b"old", "the old model was overwritten by a failed fit")
    no_outputs(d, ("model.json", "model.report.json"))


def case_bad_truth(env):
    # A truth file that is not carm-sim's: exit 1 before any fit, naming the truth file.
    d = env.fresh("bad_truth")
    env.sim(d, "--seed", "6")
    bad = os.path.join(d, "bad_truth.json")
    with open(bad, "w") as f:
        f.write('{"views": [{"alpha_deg": 0, "beta_deg": 0, "sid_mm": 1000}]}')
    p = run([env.exe("carm-fit"), os.path.join(d, "dataset.json"), "-o",
             os.path.join(d, "model.carm"), "--truth", bad])
    check(p.returncode == 1, "exit %d for a bad truth file, expected 1" % p.returncode)
    check(bad in p.stderr and '"P"' in p.stderr, "the message does not name the file and field:\n" + p.stderr)
    no_outputs(d)


# Image input (issue: phantom images): rendered X-ray images -> detection -> M1, against the
# renderer's truth. The end-to-end target is 0.05 px mean.
TARGET_IMAGES_M1_PX = 0.05


def image_only_dataset(src, dst):
    """carm-xray-sim's dataset with every view's points removed: only the images remain."""
    d = load(src)
    for v in d["views"]:
        v.pop("points", None)
    with open(dst, "w") as f:
        json.dump(d, f)


def case_images_m1(env):
    d = env.fresh("images_m1")
    run([env.exe("carm-xray-sim"), "-o", d, "--supersample", "2"], expect=0)
    images = os.path.join(d, "images.json")
    image_only_dataset(os.path.join(d, "dataset.json"), images)
    blob = os.path.join(d, "model.carm")
    p = run([env.exe("carm-fit"), images, "-o", blob, "--model", "m1", "--no-baselines",
             "--truth", os.path.join(d, "truth.json")], expect=0)
    check("view_000.png" in p.stderr, "no per-image progress on stderr:\n" + p.stderr[-2000:])
    rep = load(os.path.join(d, "model.report.json"))
    check_report(rep)
    check(len(rep["views"]) >= 50, "only %d of 56 views were detected" % len(rep["views"]))
    check(rep["truth"]["mean_px"] <= TARGET_IMAGES_M1_PX,
          "images -> M1 mean error vs truth %.4f px > %.2f px"
          % (rep["truth"]["mean_px"], TARGET_IMAGES_M1_PX))
    with open(os.path.join(d, "model.report.svg")) as f:
        check(f.read().lstrip().startswith("<"), "model.report.svg is not an SVG")


def case_images_bad(env):
    d = env.fresh("images_bad")
    # A view that names an image which is not there: exit 1, the message names it.
    ds = os.path.join(d, "images.json")
    with open(ds, "w") as f:
        json.dump({"format": "carm-dataset", "version": 1,
                   "image": {"width": 1024, "height": 1024},
                   "phantom": {"points": [[0, 0, 0, 0]]},
                   "views": [{"alpha_deg": 0, "beta_deg": 0, "sid_mm": 1000,
                              "image": "missing.png"}]}, f)
    p = run([env.exe("carm-fit"), ds, "-o", os.path.join(d, "model.carm")])
    check(p.returncode == 1, "exit %d for a missing image, expected 1" % p.returncode)
    check("missing.png" in p.stderr, "the message does not name the image:\n" + p.stderr)
    no_outputs(d)
    # A folder without images.
    empty = os.path.join(d, "empty")
    os.makedirs(empty)
    p = run([env.exe("carm-fit"), empty, "-o", os.path.join(d, "model.carm")])
    check(p.returncode == 1 and "no image files" in p.stderr,
          "an empty folder: exit %d\n%s" % (p.returncode, p.stderr))
    no_outputs(d)
    # --phantom on a dataset of points is a usage error.
    pts = os.path.join(d, "points")
    os.makedirs(pts)
    env.sim(pts, "--seed", "2")
    p = run([env.exe("carm-fit"), os.path.join(pts, "dataset.json"), "-o",
             os.path.join(d, "model.carm"), "--dewarp"])
    check(p.returncode == 2 and "image input only" in p.stderr,
          "--dewarp with a points dataset: exit %d\n%s" % (p.returncode, p.stderr))
    no_outputs(d)


# DICOM input (issue: "a folder of DICOM files with --phantom BOARD.json"): carm-xray-sim
# --dicom renders the views as XA files carrying alpha, beta, SID and pixel spacing in their
# tags; carm-fit gets the bare folder (no dataset), so the geometry can only come from the
# tags. Eight views at supersample 2 keep a case near 20 s on two busy cores.
DICOM_VIEWS = "-40:-20,-20:20,0:0,20:-20,40:20,-30:0,30:5,0:25"
DICOM_TAG_PRIMARY = b"\x18\x00\x10\x15"   # (0018,1510), little endian group, element
PIXEL_DATA_TAG = b"\xe0\x7f\x10\x00"


def render_dicom(env, d, views, *extra):
    run([env.exe("carm-xray-sim"), "-o", d, "--views", views, "--dicom"] + list(extra),
        expect=0)
    ds = load(os.path.join(d, "dataset.json"))
    names = [v.get("image", "") for v in ds["views"]]
    check(names and all(n.endswith(".dcm") for n in names),
          "dataset.json does not reference .dcm files: %s" % names[:3])
    check(not [n for n in os.listdir(d) if n.endswith(".png")], "--dicom also wrote PNGs")
    # The console's export: the .dcm files alone, no dataset beside them.
    export = os.path.join(d, "export")
    os.makedirs(export)
    for n in names:
        with open(os.path.join(d, n), "rb") as f:
            check(f.read(132)[128:] == b"DICM", "%s has no DICOM preamble" % n)
        shutil.copy(os.path.join(d, n), export)
    board = os.path.join(d, "board.json")
    run([env.exe("carm-board"), "--json", board], expect=0)
    return board, export


def check_dicom_fit(env, d, export, board, expect_views):
    """carm-fit on the bare folder, then the M1 error against the renderer's truth."""
    blob = os.path.join(d, "model.carm")
    p = run([env.exe("carm-fit"), export, "--phantom", board, "-o", blob, "--model", "m1",
             "--no-baselines", "--truth", os.path.join(d, "truth.json")], expect=0)
    check("view_000.dcm" in p.stderr, "no per-image progress on stderr:\n" + p.stderr[-2000:])
    check("no pixel spacing" not in p.stdout + p.stderr,
          "carm-fit did not take the pixel spacing from (0018,1164):\n" + p.stdout)
    rep = load(blob[:-len(".carm")] + ".report.json")
    check_report(rep)
    check(len(rep["views"]) == expect_views,
          "%d of %d DICOM views were detected" % (len(rep["views"]), expect_views))
    # The fitted views carry the tags' geometry: the renderer's own angles and SID.
    truth = load(os.path.join(d, "truth.json"))
    tv = truth_views(truth)
    want = sorted((v["alpha_deg"], v["beta_deg"], v["sid_mm"]) for v in tv)
    got = sorted((v["alpha_deg"], v["beta_deg"], v["sid_mm"]) for v in rep["views"])
    check(got == want, "views' geometry %s is not the rendered %s" % (got, want))
    check(rep["truth"]["mean_px"] <= TARGET_IMAGES_M1_PX,
          "DICOM -> M1 mean error vs truth %.4f px > %.2f px"
          % (rep["truth"]["mean_px"], TARGET_IMAGES_M1_PX))
    # The same figure recomputed here through carm-query, at every other view.
    pts = lattice(rays_centre([central_ray(as34(v["P"])) for v in tv]))
    errs = [mean_error(as34(v["P"]), env.query(blob, v["alpha_deg"], v["beta_deg"], v["sid_mm"]),
                       pts) for v in tv[::2]]
    mean = sum(errs) / len(errs)
    check(mean <= TARGET_IMAGES_M1_PX,
          "carm-query P vs truth: mean %.4f px > %.2f" % (mean, TARGET_IMAGES_M1_PX))
    print("%s: M1 vs truth mean %.4f px (carm-fit), %.4f px (carm-query, %d views)"
          % (os.path.basename(d), rep["truth"]["mean_px"], mean, len(errs)))
    return rep


def case_dicom_m1(env):
    d = env.fresh("dicom_m1")
    board, export = render_dicom(env, d, DICOM_VIEWS, "--supersample", "2")
    with open(os.path.join(export, "view_000.dcm"), "rb") as f:
        head = f.read(4096)
    check(b"MONOCHROME2" in head and b"carm-xray-sim" in head,
          "view_000.dcm lacks MONOCHROME2 / the model name")
    check_dicom_fit(env, d, export, board, 8)


def case_dicom_monochrome1(env):
    # Stored values inverted, as some consoles store them: detection must flip polarity.
    d = env.fresh("dicom_mono1")
    board, export = render_dicom(env, d, DICOM_VIEWS, "--supersample", "2", "--monochrome1")
    first = os.path.join(export, "view_000.dcm")
    with open(first, "rb") as f:
        raw = f.read()
    check(b"MONOCHROME1" in raw[:4096], "view_000.dcm is not MONOCHROME1")
    check_dicom_fit(env, d, export, board, 8)
    # Control: the same pixels labelled MONOCHROME2 read with the wrong polarity, so the
    # fit above did depend on the photometric tag.
    liar = os.path.join(d, "liar.dcm")
    with open(liar, "wb") as f:
        f.write(raw.replace(b"MONOCHROME1", b"MONOCHROME2", 1))
    p = run([env.exe("carm-detect"), liar, "--phantom", board, "-o",
             os.path.join(os.path.dirname(liar), "det.json")])
    check(p.returncode == 1 and "no usable board" in p.stdout,
          "inverted pixels labelled MONOCHROME2 were still detected: exit %d\n%s"
          % (p.returncode, p.stdout[-1000:]))


def drop_dicom_element(path, tag):
    """Removes one explicit-VR element of the main dataset, in place (byte splice)."""
    with open(path, "rb") as f:
        b = f.read()
    at = b.find(tag)
    check(132 < at < b.find(PIXEL_DATA_TAG), "%s: tag not found before the pixel data" % path)
    n = int.from_bytes(b[at + 6:at + 8], "little")
    with open(path, "wb") as f:
        f.write(b[:at] + b[at + 8 + n:])


def case_dicom_missing_angle(env):
    # One file of the folder lacks (0018,1510). carm-fit's documented behaviour (usage.md,
    # detection.md): the file is refused by name and tag, the run stops, nothing is written.
    d = env.fresh("dicom_missing")
    board, export = render_dicom(env, d, "0:0,20:-10,-20:15", "--supersample", "1")
    bad = os.path.join(export, "view_001.dcm")
    drop_dicom_element(bad, DICOM_TAG_PRIMARY)
    blob = os.path.join(d, "model.carm")
    p = run([env.exe("carm-fit"), export, "--phantom", board, "-o", blob, "--model", "m1",
             "--no-baselines"])
    check(p.returncode == 1, "exit %d for a file without (0018,1510), expected 1\n%s"
          % (p.returncode, p.stderr[-2000:]))
    check("view_001.dcm" in p.stderr and "(0018,1510)" in p.stderr,
          "the message does not name the file and the tag:\n" + p.stderr[-2000:])
    no_outputs(d)
    # The message's remedy works: carm-detect with the angle supplied reads the file.
    det_path = os.path.join(d, "detected.json")
    run([env.exe("carm-detect"), bad, "--phantom", board, "--alpha", "20", "-o", det_path],
        expect=0)
    det = load(det_path)
    check(len(det["views"]) == 1 and det["views"][0]["alpha_deg"] == 20 and
          det["views"][0]["beta_deg"] == -10 and det["views"][0]["sid_mm"] == 1000,
          "carm-detect --alpha: views %s" % [(v["alpha_deg"], v["beta_deg"], v["sid_mm"])
                                              for v in det["views"]])


def heldout_truth_error(env, blob, truth):
    """Mean over the held-out views of this script's truth metric, P through carm-query."""
    held = truth_views(truth.get("holdout", {}))
    check(held, "the truth file has no held-out views")
    pts = lattice(rays_centre([central_ray(as34(v["P"])) for v in truth_views(truth)]))
    errs = [mean_error(as34(v["P"]), env.query(blob, v["alpha_deg"], v["beta_deg"], v["sid_mm"]), pts)
            for v in held]
    return sum(errs) / len(errs)


def case_flex_phantom(env):
    # carm-sim --flex --holdout with a 3-D lattice (flex_phantom_sim; carm-sim has no phantom
    # option): the flex model must predict the bent C-arm at held-out orientations far
    # better than the rigid M2 fitted to the same points.
    d = env.fresh("flex_phantom")
    run([env.exe("flex_phantom_sim"), d], expect=0)
    ds, truth_path = os.path.join(d, "dataset.json"), os.path.join(d, "truth.json")
    truth = load(truth_path)
    check(truth["carm"].get("flex"), "the simulated C-arm does not bend (truth.carm.flex missing)")
    flex, m2 = os.path.join(d, "flex.carm"), os.path.join(d, "m2.carm")
    p = run([env.exe("carm-fit"), ds, "-o", flex, "--model", "flex", "--truth", truth_path,
             "--no-baselines"], expect=0)
    check("flex cv" in p.stdout, "the summary lacks the flex cv line:\n" + p.stdout)
    run([env.exe("carm-fit"), ds, "-o", m2, "--model", "m2", "--truth", truth_path,
         "--no-baselines", "--accept-poor-fit"], expect=0)
    rep = load(os.path.join(d, "flex.report.json"))
    check_report(rep)
    check(rep["model"] == "flex", "model %r, expected flex" % rep["model"])
    cv = rep["flex_cross_validation"]
    chosen = [r for r in cv if r["chosen"]]
    check(len(chosen) == 1, "flex_cross_validation has %d chosen rows: %s" % (len(chosen), cv))
    base = cv[0]
    check(base["candidate"] == "m2" and base["n_params"] == 0, "the first row is not the m2 base: %s" % base)
    check(chosen[0] is not base and chosen[0]["heldout_mean_px"] < base["heldout_mean_px"],
          "the chosen candidate %s does not beat the base %s" % (chosen[0], base))
    # The structured flex block carries the blob's coefficients exactly.
    twin = load(os.path.join(d, "flex.json"))["FLEX"]
    block = rep.get("flex")
    check(block and block["basis"] == twin["basis_kind_name"].lower() and
          block["order"] == twin["order"], "report flex block %s vs the twin's basis" % block)
    for ch in block["channels"]:
        check([t["value"] for t in ch["terms"]] == twin["coef"][ch["channel"]],
              "flex.%s: report and blob coefficients differ" % ch["channel"])
    check(len(block["channels"]) == sum(1 for n in twin["n_coef"].values() if n > 0),
          "the report's flex block has %d channels" % len(block["channels"]))
    # The truth error at the held-out orientations, recomputed here through the C runtime.
    e_flex, e_m2 = heldout_truth_error(env, flex, truth), heldout_truth_error(env, m2, truth)
    print("held-out truth error: flex %.4f px, m2 %.4f px (ratio %.3f)" % (e_flex, e_m2, e_flex / e_m2))
    # Measured 0.015 px against 0.53 px (ratio 0.03); the margins leave 3x room.
    check(e_flex < 0.05, "flex at held-out views %.4f px >= 0.05 px" % e_flex)
    check(e_flex < 0.1 * e_m2, "flex %.4f px is not below a tenth of m2's %.4f px" % (e_flex, e_m2))
    check(abs(e_flex - rep["truth"]["heldout"]["mean_px"]) < 1e-6,
          "carm-fit's held-out truth figure %.6f disagrees with this script's %.6f" %
          (rep["truth"]["heldout"]["mean_px"], e_flex))
    with open(os.path.join(d, "flex.report.svg")) as f:
        svg = f.read()
    check("6. Flex" in svg and svg.count('class="flex-cv-chosen"') == 1 and
          svg.count('class="flex-cv-point"') == len(cv), "the report SVG lacks the flex section")
    with open(os.path.join(d, "m2.report.svg")) as f:
        check("flex-" not in f.read(), "an m2 fit's SVG has a flex section")
    flex_users_tools(env, d, flex, m2)


def flex_users_tools(env, d, flex, m2):
    """carm-check, carm-diff and carm-export on the fitted flex blob (through the runtime)."""
    check_json = os.path.join(d, "check.json")
    run([env.exe("carm-check"), flex, os.path.join(d, "holdout.json"), "--report", check_json,
         "--quiet"], expect=0)
    rep = load(check_json)
    check(rep["model_kind"] == "flex" and rep["verdict"] == "pass",
          "carm-check: kind %r, verdict %r" % (rep["model_kind"], rep["verdict"]))
    # The held-out views' residuals are the noise (0.1 px): measured 0.143 px rms.
    check(rep["overall"]["rms_px"] < 0.2, "carm-check rms %.3f px" % rep["overall"]["rms_px"])
    diff_json = os.path.join(d, "diff.json")
    run([env.exe("carm-diff"), flex, m2, "--report", diff_json, "--quiet"], expect=0)
    rep = load(diff_json)
    check((rep["a_kind"], rep["b_kind"]) == ("flex", "m2"), "carm-diff kinds %r, %r" %
          (rep["a_kind"], rep["b_kind"]))
    # csv keeps the full matrix: equal to carm-query's, skew and aspect included.
    csv = os.path.join(d, "sweep.csv")
    run([env.exe("carm-export"), flex, "--format", "csv", "--grid", "alpha=-20:20:20,beta=10,sid=1000",
         "-o", csv], expect=0)
    with open(csv) as f:
        rows = [line.rstrip("\n").split(",") for line in f][1:]
    check(len(rows) == 3, "carm-export csv: %d rows" % len(rows))
    for r in rows:
        P = env.query(flex, r[0], r[1], r[2])
        got = [float(x) for x in r[3:15]]
        check(max(abs(g - w) for g, w in zip(got, sum(P, []))) < 1e-9 * max(abs(w) for w in sum(P, [])),
              "carm-export csv P differs from carm-query's at %s" % r[:3])
    # RTK's nine numbers hold no skew or aspect: the fitted flex camera is refused, by view.
    p = run([env.exe("carm-export"), flex, "--format", "rtk", "--grid", "alpha=0,beta=0,sid=1000",
             "-o", os.path.join(d, "sweep.xml")], expect=1)
    check("skew" in p.stderr and "csv" in p.stderr, "carm-export rtk refusal:\n" + p.stderr)
    check(not os.path.exists(os.path.join(d, "sweep.xml")), "a refused rtk export left a file")
    check("--square-pixels" in p.stderr, "the rtk refusal does not name --square-pixels")
    # --square-pixels: the nearest square-pixel camera, each view within the move the file
    # states, checked here against carm-query's exact P on a lattice around the isocentre.
    xml = os.path.join(d, "square.xml")
    run([env.exe("carm-export"), flex, "--format", "rtk", "--grid", "alpha=-20:20:20,beta=10,sid=1000",
         "--square-pixels", "5", "-o", xml], expect=0)
    text = open(xml).read()
    check("Approximated (square-pixels option, 5 px)" in text,
          "the rtk file does not say it is approximated")
    xml_etree.parse(xml)  # well-formed (no "--" inside a comment)
    modl = load(os.path.splitext(flex)[0] + ".json")["MODL"]  # the blob's JSON twin
    W, H, pitch = modl["image_width"], modl["image_height"], modl["pixel_pitch_mm"]
    views = re.findall(r"alpha (\S+) deg, beta (\S+) deg, sid (\S+) mm.*?moved by up to (\S+) px"
                       r".*?<Matrix>(.*?)</Matrix>", text, re.S)
    check(len(views) == 3, "%d approximated projections in the rtk file" % len(views))
    for a, b, sid, moved, mtext in views:
        M = [[float(x) for x in row.split()] for row in mtext.strip().splitlines()]
        P = env.query(flex, a, b, sid)
        worst = 0.0
        for X in [(x, y, z) for x in (-60, 0, 60) for y in (-60, 0, 60) for z in (-60, 0, 60)]:
            def proj(A):
                h = [sum(A[r][c] * v for c, v in enumerate(X + (1,))) for r in range(3)]
                return h[0] / h[2], h[1] / h[2]
            xr, yr = proj(M)  # RTK: detector mm, v up (docs/export.md)
            u, v = xr / pitch + (W - 1) / 2, -yr / pitch + (H - 1) / 2
            pu, pv = proj(P)
            worst = max(worst, math.hypot(u - pu, v - pv))
        check(worst <= float(moved) + 1e-6, "view %s,%s: rtk camera %.4f px off carm's, the file "
              "says at most %s" % (a, b, worst, moved))
    p = run([env.exe("carm-export"), flex, "--format", "rtk", "--grid", "alpha=0,beta=0,sid=1000",
             "--square-pixels", "1e-9", "-o", xml + ".tight"], expect=1)
    check("above --square-pixels" in p.stderr, "a move above --square-pixels was not refused:\n" +
          p.stderr)


CASES = {n[5:]: f for n, f in globals().items() if n.startswith("case_")}


def main(cases=None, env_type=None, skip=None, skip_code=77):
    """Runs the CASE named on the command line with an `env_type` (default Env); `skip`, an
    exception type, exits with skip_code (CTest's SKIP_RETURN_CODE)."""
    cases = cases or CASES
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=sorted(cases))
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    try:
        cases[a.case]((env_type or Env)(a.bin, a.work))
    except Failure as e:
        print("FAIL %s: %s" % (a.case, e))
        return 1
    except Exception as e:
        if skip is None or not isinstance(e, skip):
            raise
        print("SKIP %s: %s" % (a.case, e))
        return skip_code
    print("PASS " + a.case)
    return 0


if __name__ == "__main__":
    sys.exit(main())

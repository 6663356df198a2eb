#!/usr/bin/env python3
"""carm-export end to end: every format on a simulated model, bad trajectories named by
line, the model's domain, refused outputs, bad models, the projtable round trip.

Usage: export_e2e.py CASE --bin DIR --work DIR --blob-dump carm_blob_dump.py
The truth is carm-query's P (the C runtime) and, for the round trip, carm-import-projtable
reading the export back; the image size and pitch come from the independent blob decoder.
"""
import argparse
import csv
import hashlib
import json
import os
import sys
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from export_common import Env, Failure, check, run, grid_readouts, frange, rel_diff  # noqa: E402

GRID = "alpha=-30:30:15,beta=-45:30:25,sid=1000:1150:150"
READOUTS = grid_readouts(frange(-30, 30, 15), frange(-45, 30, 25), [1000.0, 1150.0])
BLOB_DUMP = None


def export(env, blob, fmt, out, *args, expect=0):
    return run([env.exe("carm-export"), blob, "--format", fmt, "-o", out] + list(args),
               expect=expect)


def detector(blob):
    m = json.loads(run([sys.executable, BLOB_DUMP, blob, "--json"], expect=0).stdout)["MODL"]
    return m["image_width"], m["image_height"], m["pixel_pitch_mm"]


def sha(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def unflip(P, W):
    """CONRAD's mirrored matrix back to carm's image: u = W - 1 - u' (an involution)."""
    return [[-P[0][c] + (W - 1) * P[2][c] for c in range(4)], list(P[1]), list(P[2])]


def read_projtable(path):
    """A small reader of the projtable layout (header, date, count, '@ n', angles, 3 rows)."""
    lines = [l for l in open(path).read().splitlines() if l.strip() and not l.lstrip().startswith("#")]
    check(lines[0] == "projtable version 3", "header %r" % lines[0])
    n = int(lines[2])
    views, i = [], 3
    for k in range(n):
        check(lines[i].split() == ["@", str(k + 1)], "expected '@ %d', got %r" % (k + 1, lines[i]))
        angles = [float(x) for x in lines[i + 1].split()]
        P = [[float(x) for x in lines[i + 2 + r].split()] for r in range(3)]
        views.append((angles, P))
        i += 5
    check(i == len(lines), "trailing lines in the projtable")
    return views


# --- cases -----------------------------------------------------------------------------
def case_formats(env):
    d = env.fresh("formats")
    blob = env.model(d)
    W, H, p = detector(blob)
    answers = env.query_all(blob, READOUTS)

    out = os.path.join(d, "g.csv")
    r = export(env, blob, "csv", out, "--grid", GRID)
    check("%d read-outs" % len(READOUTS) in r.stdout and "Wrote" in r.stdout, r.stdout)
    rows = list(csv.DictReader(open(out)))
    check(len(rows) == len(READOUTS), "csv has %d rows" % len(rows))
    for row, q, ro in zip(rows, answers, READOUTS):
        check((float(row["alpha_deg"]), float(row["beta_deg"]), float(row["sid_mm"])) == ro,
              "csv read-out %r != %r" % (row, ro))
        P = [[float(row["P%d%d" % (i, j)]) for j in range(4)] for i in range(3)]
        check(P == q["P"], "csv P differs from carm-query's at %r" % (ro,))
        check(row["flags"] == "", "unexpected flags %r" % row["flags"])

    # a trajectory file with the same read-outs (comments, commas, tabs) gives the same bytes
    traj = os.path.join(d, "traj.txt")
    with open(traj, "w") as f:
        f.write("# alpha beta sid\n\n")
        for i, (a, b, s) in enumerate(READOUTS):
            f.write(("%r,%r,%r  # view %d\n" if i % 2 else "%r\t%r %r\n") % ((a, b, s, i) if i % 2 else (a, b, s)))
    out2 = os.path.join(d, "t.csv")
    export(env, blob, "csv", out2, "--trajectory", traj)
    check(sha(out) == sha(out2), "the trajectory file and the grid give different csv")

    out = os.path.join(d, "g.json")
    export(env, blob, "json", out, "--grid", GRID)
    doc = json.load(open(out))
    check(doc["format"] == "carm-export" and doc["model_kind"] == "m3", "json header %r" % doc)
    check(doc["image"] == {"width": W, "height": H, "pixel_pitch_mm": p}, "json image %r" % doc["image"])
    check(len(doc["views"]) == len(READOUTS), "json has %d views" % len(doc["views"]))
    for v, q in zip(doc["views"], answers):
        check(v["P"] == q["P"] and v["flags"] == [], "json P differs from carm-query's")
    check(len(open(out).read().splitlines()) == len(READOUTS) + 6, "json: not one view per line")

    out = os.path.join(d, "g.txt")
    export(env, blob, "projtable", out, "--grid", GRID)
    views = read_projtable(out)
    check(len(views) == len(READOUTS), "projtable has %d views" % len(views))
    worst = 0.0
    for (angles, P), q, ro in zip(views, answers, READOUTS):
        check(angles == [ro[0], ro[1]], "projtable angles %r for %r" % (angles, ro))
        check(P[2][3] == 1.0, "projtable P(2,3) = %r, expected 1" % P[2][3])
        worst = max(worst, rel_diff(q["P"], unflip(P, W)))
    check(worst <= 1e-12, "projtable P differs from carm-query's by %.3g" % worst)

    out = os.path.join(d, "g.xml")
    export(env, blob, "rtk", out, "--grid", GRID)
    root = ET.parse(out).getroot()
    check(root.tag == "RTKThreeDCircularGeometry" and root.get("version") == "3", "rtk root %r" % root.tag)
    projs = root.findall("Projection")
    check(len(projs) == len(READOUTS), "rtk has %d projections" % len(projs))
    for pr in projs:
        for tag in ("SourceToIsocenterDistance", "SourceToDetectorDistance", "GantryAngle",
                    "OutOfPlaneAngle", "InPlaneAngle", "SourceOffsetX", "SourceOffsetY",
                    "ProjectionOffsetX", "ProjectionOffsetY", "Matrix"):
            check(pr.find(tag) is not None, "rtk projection lacks <%s>" % tag)
    print("formats: csv, json equal carm-query's P bit for bit; projtable within %.2g" % worst)


def case_projtable_roundtrip(env):
    d = env.fresh("roundtrip")
    blob = env.model(d)
    W, H, p = detector(blob)
    table = os.path.join(d, "export.txt")
    export(env, blob, "projtable", table, "--grid", GRID)
    back = os.path.join(d, "back")
    run([env.exe("carm-import-projtable"), table, "--out", back, "--stride", "1",
         "--width", str(W), "--height", str(H), "--pixel-spacing", repr(p)], expect=0)
    truth = json.load(open(os.path.join(back, "truth.json")))
    views = truth["views"]
    check(len(views) == len(READOUTS), "the importer kept %d of %d views" % (len(views), len(READOUTS)))
    answers = env.query_all(blob, READOUTS)
    worst = max(rel_diff(q["P"], v["P"]) for q, v in zip(answers, views))
    check(worst <= 1e-12, "round trip: P differs by %.3g relative" % worst)
    # the importer's decomposition sees carm's camera: f * pitch = SDD of the M3 law
    for q, v in zip(answers, views):
        check(abs(v["f_px"] / q["K"][0][0] - 1) < 1e-9, "importer f %r vs carm %r" % (v["f_px"], q["K"][0][0]))
    print("projtable round trip through carm-import-projtable: max relative difference %.3g" % worst)


def case_mirrored(env):
    """A model of a detector read out mirrored in u (image.readout, blob 1.2): the simulated
    dataset's points flipped, u' = W - 1 - u. carm-query's K has fx < 0; json and csv keep its
    P; the projtable holds the camera of the images as read out (carm-query's P itself, as
    CONRAD's Artis table), and carm-import-projtable gets the proper camera F P back."""
    d = env.fresh("mirrored")
    run([env.exe("carm-sim"), "-o", d, "--seed", "3", "--sid", "1000,1150", "--plate-series"],
        expect=0)
    data = json.load(open(os.path.join(d, "dataset.json")))
    W = data["image"]["width"]
    data["image"]["readout"] = "mirrored-u"
    for v in data["views"]:
        v["points"] = [[i, W - 1 - u, vv] for i, u, vv in v["points"]]
    with open(os.path.join(d, "mirrored.json"), "w") as f:
        json.dump(data, f)
    blob = os.path.join(d, "model.carm")
    run([env.exe("carm-fit"), os.path.join(d, "mirrored.json"), "-o", blob, "--model", "m3",
         "--no-baselines", "--quiet"], expect=0)
    dump = json.loads(run([sys.executable, BLOB_DUMP, blob, "--json"], expect=0).stdout)
    check((dump["MODL"]["flags"] & 6) == 2 and dump["blob_version"] == "1.2",
          "MODL flags %r, version %r" % (dump["MODL"]["flags"], dump["blob_version"]))
    W, H, p = detector(blob)
    answers = env.query_all(blob, READOUTS)
    check(all(q["K"][0][0] < 0 for q in answers), "carm-query's fx is not negative")

    out = os.path.join(d, "g.json")
    export(env, blob, "json", out, "--grid", GRID)
    doc = json.load(open(out))
    check(doc["image"].get("readout") == "mirrored-u", "json image %r" % doc["image"])
    check(all(v["P"] == q["P"] for v, q in zip(doc["views"], answers)), "json P is not carm-query's")

    table = os.path.join(d, "export.txt")
    export(env, blob, "projtable", table, "--grid", GRID)
    as_read = max(rel_diff(q["P"], P) for (_, P), q in zip(read_projtable(table), answers))
    check(as_read <= 1e-12, "projtable is not the read-out image's camera: %.3g" % as_read)
    back = os.path.join(d, "back")
    run([env.exe("carm-import-projtable"), table, "--out", back, "--stride", "1",
         "--width", str(W), "--height", str(H), "--pixel-spacing", repr(p)], expect=0)
    views = json.load(open(os.path.join(back, "truth.json")))["views"]
    check(len(views) == len(READOUTS), "the importer kept %d of %d views" % (len(views), len(READOUTS)))
    worst = max(rel_diff(unflip(q["P"], W), v["P"]) for q, v in zip(answers, views))
    check(worst <= 1e-12, "round trip: the proper camera differs by %.3g relative" % worst)
    for q, v in zip(answers, views):
        check(abs(v["f_px"] / -q["K"][0][0] - 1) < 1e-9, "importer f %r vs carm -fx %r" % (v["f_px"], q["K"][0][0]))

    out = os.path.join(d, "g.xml")
    export(env, blob, "rtk", out, "--grid", GRID)
    check("reads out mirrored in u" in open(out).read(), "rtk export does not say the read-out")
    print("mirrored-u: projtable = carm-query's P within %.2g; round trip to the proper camera "
          "within %.2g" % (as_read, worst))


def expect_refusal(env, blob, d, args, code, words, out_name="out.csv"):
    out = os.path.join(d, out_name)
    r = export(env, blob, "csv", out, *args, expect=code)
    for w in words:
        check(w in r.stderr, "message lacks %r:\n%s" % (w, r.stderr))
    check("Nothing was written" in r.stderr, "no 'Nothing was written':\n" + r.stderr)
    check(not os.path.exists(out), "output written despite the refusal")
    check(not [n for n in os.listdir(d) if ".tmp" in n or n.endswith(".lock")], "temp files left")


def case_bad_trajectory(env):
    d = env.fresh("bad_trajectory")
    blob = env.model(d)
    cases = [  # (text, words the message must hold)
        ("0 0 1000\n# ok\n10 20\n", ["t.txt:3", "three numbers"]),
        ("0 0 1000\n\n0 0 1000 7\n", ["t.txt:3", "found 4 fields"]),
        ("0 zero 1000\n", ["t.txt:1", "\"zero\" is not a finite number"]),
        ("0 0 1000\nnan 0 1000\n", ["t.txt:2", "\"nan\""]),
        ("0 0 1000\n0 0 1e999\n", ["t.txt:2", "1e999"]),
        ("200 0 1000\n", ["t.txt:1", "alpha", "200 deg", "physical range"]),
        ("0 -100 1000\n", ["t.txt:1", "beta", "-100 deg"]),
        ("0 0 100\n", ["t.txt:1", "sid", "100 mm", "[300, 2000]"]),
        ("0 0 1000\n0 0\x00 1000\n", ["t.txt:2", "NUL"]),
        ("# nothing\n\n", ["t.txt", "no read-outs"]),
    ]
    traj = os.path.join(d, "t.txt")
    for text, words in cases:
        with open(traj, "w") as f:
            f.write(text)
        expect_refusal(env, blob, d, ["--trajectory", traj], 1, words)
    expect_refusal(env, blob, d, ["--trajectory", os.path.join(d, "absent.txt")], 1,
                   ["absent.txt", "cannot open"])


def case_domain(env):
    d = env.fresh("domain")
    blob = env.model(d)
    expect_refusal(env, blob, d, ["--grid", "alpha=-40:30:10,beta=0,sid=1000"], 1,
                   ["--grid point 1", "alpha", "-40 deg is outside [-30, 30]", "--extrapolate"])
    expect_refusal(env, blob, d, ["--grid", "alpha=0,beta=0,sid=1300"], 1,
                   ["sid", "1300 mm is outside [900, 1200]"])
    out = os.path.join(d, "x.csv")
    r = export(env, blob, "csv", out, "--grid", "alpha=-40:30:10,beta=0,sid=1000", "--extrapolate")
    check("1 flagged" in r.stdout, "the summary does not count the flagged view:\n" + r.stdout)
    rows = list(csv.DictReader(open(out)))
    check(rows[0]["flags"] == "outside_domain" and all(x["flags"] == "" for x in rows[1:]),
          "flags %r" % [x["flags"] for x in rows])
    # M1: one SID, intrinsics only at its calibrated views
    m1 = env.model(env.fresh("domain_m1"), "m1")
    expect_refusal(env, m1, d, ["--grid", "alpha=0,beta=0,sid=1100"], 1, ["sid"])
    expect_refusal(env, m1, d, ["--grid", "alpha=0,beta=0,sid=1100", "--extrapolate"], 1,
                   ["cannot answer: sid_not_calibrated"])
    expect_refusal(env, m1, d, ["--grid", "alpha=2.5,beta=2.5,sid=1000"], 1,
                   ["no calibrated view", "not_calibrated_view"])


def case_usage(env):
    d = env.fresh("usage")
    blob = env.model(d)
    r = run([env.exe("carm-export"), "--help"], expect=0)
    check("exit status" in r.stdout and "--grid" in r.stdout, "--help lacks the essentials")
    out = os.path.join(d, "o.csv")
    bad = [
        ([blob, "--grid", GRID, "-o", out], "--format is required"),
        ([blob, "--format", "vtk", "--grid", GRID, "-o", out], "not \"vtk\""),
        ([blob, "--format", "csv", "-o", out], "exactly one of"),
        ([blob, "--format", "csv", "--grid", GRID, "--trajectory", "t.txt", "-o", out], "exactly one of"),
        ([blob, "--format", "csv", "--grid", GRID], "-o OUT is required"),
        ([blob, "--format", "csv", "--grid", GRID, "-o", out, "--bogus"], "unknown option --bogus"),
        ([blob, blob, "--format", "csv", "--grid", GRID, "-o", out], "one model file only"),
        ([blob, "--format", "csv", "--grid", "alpha=0:10,beta=0,sid=1000", "-o", out], "START:STOP:STEP"),
        ([blob, "--format", "csv", "--grid", "alpha=0,beta=0", "-o", out], "no sid="),
        ([blob, "--format", "csv", "--grid", "alpha=0,alpha=1,beta=0,sid=1000", "-o", out], "alpha is given twice"),
        ([blob, "--format", "csv", "--grid", "alpha=5:1:1,beta=0,sid=1000", "-o", out], "STOP >= START"),
        ([blob, "--format", "csv", "--grid", "alpha=0:10:0,beta=0,sid=1000", "-o", out], "STEP > 0"),
        ([blob, "--format", "csv", "--grid", "gamma=1,beta=0,sid=1000", "-o", out], "\"gamma=1\""),
        ([blob, "--format", "csv", "--grid", "alpha=x,beta=0,sid=1000", "-o", out], "\"x\" is not a finite number"),
        ([blob, "--format", "csv", "--grid", "alpha=0,beta=0,sid=10", "-o", out], "10 mm is outside [300, 2000]"),
        ([blob, "--format", "csv", "--grid", "alpha=0:1000:0.0001,beta=0,sid=1000", "-o", out], "more than"),
        ([blob, "--format", "csv", "--grid", GRID, "-o", out, "--square-pixels", "1"], "--format rtk only"),
        ([blob, "--format", "rtk", "--grid", GRID, "-o", out, "--square-pixels", "-1"], "positive number"),
        ([blob, "--format", "rtk", "--grid", GRID, "-o", out, "--square-pixels", "px"], "expected a number"),
    ]
    for args, words in bad:
        r = run([env.exe("carm-export")] + args, expect=2)
        check(words in r.stderr, "%s: message lacks %r:\n%s" % (args, words, r.stderr))
        check(not os.path.exists(out), "output written on a usage error")


def case_refused_outputs(env):
    d = env.fresh("refused")
    blob = env.model(d)
    traj = os.path.join(d, "t.txt")
    with open(traj, "w") as f:
        f.write("0 0 1000\n")
    os.symlink(blob, os.path.join(d, "link.csv"))
    os.link(traj, os.path.join(d, "hard.csv"))
    before = {n: sha(os.path.join(d, n)) for n in ("model.carm", "t.txt")}
    for out, words in [(blob, "model.carm"), (traj, "t.txt"), (os.path.join(d, "link.csv"), "link.csv"),
                       (os.path.join(d, "hard.csv"), "hard.csv"),
                       (os.path.join(d, "missing", "o.csv"), "missing")]:
        r = run([env.exe("carm-export"), blob, "--format", "csv", "--trajectory", traj, "-o", out], expect=2)
        check(words in r.stderr, "message does not name %r:\n%s" % (words, r.stderr))
    after = {n: sha(os.path.join(d, n)) for n in ("model.carm", "t.txt")}
    check(before == after, "an input changed after a refused output")
    # an existing output is replaced whole
    out = os.path.join(d, "o.csv")
    with open(out, "w") as f:
        f.write("old\n")
    run([env.exe("carm-export"), blob, "--format", "csv", "--trajectory", traj, "-o", out], expect=0)
    check(open(out).read().startswith("alpha_deg,"), "the old output was not replaced")


def case_bad_model(env):
    d = env.fresh("bad_model")
    blob = env.model(d)
    raw = open(blob, "rb").read()
    junk = os.path.join(d, "junk.carm")
    with open(junk, "wb") as f:
        f.write(b"not a model at all, just text\n" * 4)
    cut = os.path.join(d, "cut.carm")
    with open(cut, "wb") as f:
        f.write(raw[: len(raw) // 2])
    for path, words in [(os.path.join(d, "absent.carm"), "absent.carm"), (junk, "bad_magic"),
                        (cut, "not a valid .carm model")]:
        r = run([env.exe("carm-export"), path, "--format", "csv", "--grid", "alpha=0,beta=0,sid=1000",
                 "-o", os.path.join(d, "o.csv")], expect=3)
        check(words in r.stderr, "message lacks %r:\n%s" % (words, r.stderr))
        check(not os.path.exists(os.path.join(d, "o.csv")), "output written for a bad model")


CASES = {n[5:]: f for n, f in globals().items() if n.startswith("case_")}


def main():
    global BLOB_DUMP
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=sorted(CASES))
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--blob-dump", required=True)
    a = ap.parse_args()
    BLOB_DUMP = a.blob_dump
    try:
        CASES[a.case](Env(a.bin, a.work))
    except Failure as e:
        print("FAIL: %s" % e)
        return 1
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())

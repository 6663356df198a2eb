#!/usr/bin/env python3
"""carm-export --format rtk against RTK itself.

Usage: rtk_check.py --bin DIR --work DIR --python VENV_PYTHON --blob-dump carm_blob_dump.py
A simulated M3 model is exported along a non-circular grid (alpha and beta both move, two
SIDs); RTK 2.7's own XML reader reads the file (rtk_read.py, in the venv, one process) and
rebuilds its projection matrices. Each is mapped from RTK's detector millimetres to carm's
pixels with the convention docs/export.md states (x = (u - (W-1)/2) p, y = -(v - (H-1)/2) p;
W, H, p from the independent blob decoder) and compared with carm-query's P at the same
read-out. Prints the figures that bench/RESULTS.md quotes. Exit 77 (skip) without the venv
or without itk-rtk in it.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from export_common import Env, Failure, check, run, grid_readouts, frange, rel_diff, \
    max_pixel_diff, matmul  # noqa: E402

TOL_REL = 1e-9  # the brief's bound; %.17g text and RTK's double arithmetic give ~1e-14


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--python", required=True)
    ap.add_argument("--blob-dump", required=True)
    a = ap.parse_args()
    if not os.path.isfile(a.python):
        print("SKIP: the project venv %s is absent (tools/setup creates it); RTK check not run"
              % a.python)
        return 77
    env = Env(a.bin, a.work)
    d = env.fresh("rtk")
    blob = env.model(d, "m3")
    modl = json.loads(run([sys.executable, a.blob_dump, blob, "--json"], expect=0).stdout)["MODL"]
    W, H, p = modl["image_width"], modl["image_height"], modl["pixel_pitch_mm"]

    grid = "alpha=-30:30:5,beta=-45:30:15,sid=1000:1150:75"
    readouts = grid_readouts(frange(-30, 30, 5), frange(-45, 30, 15), frange(1000, 1150, 75))
    xml = os.path.join(d, "geometry.xml")
    run([env.exe("carm-export"), blob, "--format", "rtk", "--grid", grid, "-o", xml], expect=0)
    answers = env.query_all(blob, readouts)

    # The baseline: RTK's own AddProjection(source, detector, row, column) of carm-query's
    # poses, with the detector frame of docs/export.md (row = camera x, column = -camera y,
    # detector at the image centre).
    poses = os.path.join(d, "poses.json")
    with open(poses, "w") as f:
        json.dump([{"source": q["source_w"], "detector": q["detector_centre_w"],
                    "row": q["R"][0], "column": [-x for x in q["R"][1]]} for q in answers], f)
    r = run([a.python, os.path.join(os.path.dirname(os.path.abspath(__file__)), "rtk_read.py"),
             xml, poses], timeout=600)
    if r.returncode == 77:
        print(r.stderr.strip())
        return 77
    check(r.returncode == 0, "RTK could not read the export:\n" + r.stderr[-3000:])
    rtk = json.loads(r.stdout)
    projs = rtk["projections"]
    check(len(projs) == len(readouts), "RTK read %d projections, expected %d" % (len(projs), len(readouts)))

    # RTK's detector mm -> carm's pixels (docs/export.md, "rtk").
    pixel_from_rtk = [[1 / p, 0, (W - 1) / 2], [0, -1 / p, (H - 1) / 2], [0, 0, 1]]
    worst_rel = worst_px = worst_src = worst_sdd = worst_base = 0.0
    for i, (pr, q) in enumerate(zip(projs, answers)):
        check(q["status"] == "ok", "carm-query at %r: %s" % (readouts[i], q["status"]))
        P_carm = q["P"]
        P_rtk = matmul(pixel_from_rtk, pr["matrix"])
        worst_rel = max(worst_rel, rel_diff(P_carm, P_rtk))
        worst_base = max(worst_base, rel_diff(P_carm, matmul(pixel_from_rtk, rtk["general_form"][i])))
        worst_px = max(worst_px, max_pixel_diff(P_carm, P_rtk, (0.0, 0.0, 0.0)))
        S = q["source_w"]
        worst_src = max(worst_src, max(abs(x - y) for x, y in zip(pr["source"], S)) /
                        max(abs(x) for x in S))
        # positive distances (what FDK's weights expect), SDD = f * pitch of carm-query's K
        check(pr["sid"] > 0 and pr["sdd"] > 0,
              "projection %d: SID %g, SDD %g not positive" % (i, pr["sid"], pr["sdd"]))
        worst_sdd = max(worst_sdd, abs(pr["sdd"] / (q["K"][0][0] * p) - 1))
    print("RTK %s read %d projections of %s" % (rtk["rtk_version"], len(projs), grid))
    print("max relative difference of P (RTK matrix mapped to pixels vs carm-query): %.3g" % worst_rel)
    print("baseline, RTK's own AddProjection(source, detector, row, column) of the same poses: %.3g"
          % worst_base)
    print("ratio export / baseline: %.3g" % (worst_rel / worst_base if worst_base else float("nan")))
    print("max pixel difference over a 200 mm lattice at the world origin: %.3g px" % worst_px)
    print("max relative difference of the source position: %.3g" % worst_src)
    print("max relative difference of SDD vs f * pitch: %.3g" % worst_sdd)
    check(worst_rel <= TOL_REL, "P differs by %.3g relative > %g" % (worst_rel, TOL_REL))
    check(worst_base <= TOL_REL, "RTK's own general form disagrees by %.3g: the convention of "
          "docs/export.md is not RTK's" % worst_base)
    check(worst_src <= TOL_REL, "source differs by %.3g relative" % worst_src)
    check(worst_sdd <= TOL_REL, "SDD differs from f * pitch by %.3g relative" % worst_sdd)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Failure as e:
        print("FAIL: %s" % e)
        sys.exit(1)

#!/usr/bin/env python3
"""Every detected point within MAX_PX of the true projection of its id, every view kept:
TRUTH.json (carm-xray-sim's dataset.json) against DETECTED.json (carm-detect's), view by
view in order. Usage: points_near_truth.py TRUTH DETECTED VIEWS MIN_POINTS MAX_PX
(exit 0 pass, 1 fail)."""
import json
import math
import sys


def points(v):
    if v["points"] and isinstance(v["points"][0], list):
        return {p[0]: (p[1], p[2]) for p in v["points"]}
    return {p["id"]: (p["u"], p["v"]) for p in v["points"]}


def main():
    truth, det = (json.load(open(p)) for p in sys.argv[1:3])
    views, min_points, max_px = int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
    if len(det["views"]) != views:
        sys.exit("expected %d views, got %d" % (views, len(det["views"])))
    worst = 0
    for t, d in zip(truth["views"], det["views"]):
        tp, dp = points(t), points(d)
        if len(dp) < min_points:
            sys.exit("a view has %d points, fewer than %d" % (len(dp), min_points))
        for i, (u, v) in dp.items():
            worst = max(worst, math.hypot(u - tp[i][0], v - tp[i][1]))
    print("worst point %.3f px from its true projection" % worst)
    if worst >= max_px:
        sys.exit("a point %.3f px off: wrong label or bad centre" % worst)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Checks carm-query output. Modes:
  single FILE                    one object, status ok, every field of the right shape
  stdin FILE                     one object per answered or failed line, all valid JSON
  golden FILE EXPECTED RC        objects vs the golden status / flags / P (1e-9, scaled by row)
"""
import json
import math
import sys

STATUS = {0: "ok", 1: "nonfinite_input", 2: "sid_not_calibrated"}


def check_pose(o):
    assert o["status"] == "ok", o
    for key, shape in (("K", (3, 3)), ("R", (3, 3)), ("P", (3, 4))):
        m = o[key]
        assert len(m) == shape[0] and all(len(r) == shape[1] for r in m), key
        assert all(isinstance(v, float) or isinstance(v, int) for r in m for v in r), key
    for key in ("t", "source_w", "detector_centre_w"):
        assert len(o[key]) == 3 and all(math.isfinite(v) for v in o[key]), key
    assert o["K"][2] == [0, 0, 1], o["K"]
    assert o["K"][0][0] == o["K"][1][1] > 0, o["K"]
    R = o["R"]
    for i in range(3):
        for j in range(3):
            dot = sum(R[i][k] * R[j][k] for k in range(3))
            assert abs(dot - (i == j)) < 1e-9, (i, j, dot)
    assert isinstance(o["flags"], list)
    assert set(o["flags"]) <= {"outside_domain", "not_calibrated_view"}


def lines(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def main():
    mode, path = sys.argv[1], sys.argv[2]
    objs = lines(path)
    if mode == "single":
        assert len(objs) == 1, objs
        o = objs[0]
        assert (o["alpha_deg"], o["beta_deg"], o["sid_mm"]) == (12.5, -7, 1000), o
        check_pose(o)
    elif mode == "stdin":
        # lines 1, 4, 8 answer; 5 and 6 do not parse; 7 is NaN
        assert len(objs) == 6, objs
        check_pose(objs[0])
        check_pose(objs[1])
        assert objs[2] == {"line": 5, "status": "parse_error"}, objs[2]
        assert objs[3] == {"line": 6, "status": "parse_error"}, objs[3]
        assert objs[4]["status"] == "nonfinite_input" and objs[4]["sid_mm"] is None, objs[4]
        check_pose(objs[5])
        assert objs[1]["sid_mm"] == 1100 and objs[5]["alpha_deg"] == -20
    elif mode == "golden":
        expected = [l.split() for l in open(sys.argv[3]) if l.strip()]
        rc = int(sys.argv[4])
        assert len(objs) == len(expected), (len(objs), len(expected))
        any_bad = False
        worst = 0.0
        for o, e in zip(objs, expected):
            status, flags, P = int(e[0]), int(e[1]), [float(v) for v in e[2:14]]
            assert o["status"] == STATUS[status], (o, e)
            if status != 0:
                any_bad = True
                continue
            check_pose(o)
            want = (["outside_domain"] if flags & 1 else []) + \
                   (["not_calibrated_view"] if flags & 2 else [])
            assert o["flags"] == want, (o["flags"], want)
            for i in range(3):
                scale = max(1.0, max(abs(P[4 * i + j]) for j in range(4)))
                for j in range(4):
                    err = abs(o["P"][i][j] - P[4 * i + j]) / scale
                    worst = max(worst, err)
                    assert err <= 1e-9, (o, i, j, err)
        assert rc == (1 if any_bad else 0), ("exit status", rc, any_bad)
        print("golden: %d queries, largest scaled P error %.3g" % (len(objs), worst))
    else:
        raise SystemExit("unknown mode " + mode)
    print(mode + ": ok")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Images to model on every core (issue 14): wall times of carm-fit, as ratios measured in
the same run.

1. carm-xray-sim's default render (the paper's 56 views, 1024^2 PNG) through carm-fit
   --model m1 (detection, fit, baselines): --jobs 1 against the default (one per core).
2. carm-fit --model m1 on the detected points: the Dumay and per-view baselines one after
   the other (--jobs 1) against concurrently (the default), and without them.
3. With --scipy-python (an interpreter with numpy and scipy): scipy's sparse least-squares
   refinement of the same M1 problem on the same points (bench/fit/scipy_m1.py), and each
   carm-fit on points as a ratio to it (issue 14's target: the default at most 0.15x).

The runs alternate, so a change in the machine's load hits both sides; each figure is the
median of --repeat runs. Not a test: prints figures (bench/RESULTS.md, "Images to model").
"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time


CPU = []  # each run's CPU seconds (user + system), beside its wall time
STDOUT = [""]  # the last run's standard output


def run(cmd, env=None):
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.monotonic() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    if p.returncode != 0:
        sys.exit("bench: %s failed (exit %d):\n%s" % (" ".join(cmd), p.returncode, p.stderr))
    STDOUT[0] = p.stdout
    return wall


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True, help="the folder holding carm-fit and carm-xray-sim")
    ap.add_argument("--work", required=True, help="a scratch folder (the render is kept there)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per configuration (default 3)")
    ap.add_argument("--points-only", action="store_true",
                    help="only the configurations on points (no detection: minutes shorter)")
    ap.add_argument("--scipy-python", default="",
                    help="a Python with numpy and scipy for the scipy baseline (default: none, "
                         "the baseline is skipped)")
    a = ap.parse_args()
    exe = lambda name: os.path.join(a.bin, name)
    xray = os.path.join(a.work, "xray")
    truth_points = os.path.join(xray, "dataset.json")
    if not os.path.exists(truth_points):
        print("rendering the paper's 56 views into %s ..." % xray, flush=True)
        run([exe("carm-xray-sim"), "-o", xray])
    # The views without their true points: carm-fit detects the images they name.
    images = os.path.join(xray, "images.json")
    with open(truth_points) as f:
        d = json.load(f)
    for v in d["views"]:
        v.pop("points", None)
    with open(images, "w") as f:
        json.dump(d, f)
    points = os.path.join(a.work, "points.json")
    run([exe("carm-detect"), xray, "--angles-from", truth_points, "-o", points])

    def fit(src, tag, *extra):
        out = os.path.join(a.work, tag)
        os.makedirs(out, exist_ok=True)
        return run([exe("carm-fit"), src, "--model", "m1", "--quiet", "-o",
                    os.path.join(out, "m.carm"), "--report", os.path.join(out, "r.json")]
                   + list(extra))

    configs = [
        ("images, --jobs 1", lambda: fit(images, "img1", "--jobs", "1")),
        ("images, default jobs", lambda: fit(images, "imgN")),
        ("points, baselines sequential (--jobs 1)", lambda: fit(points, "pts1", "--jobs", "1")),
        ("points, baselines parallel (default)", lambda: fit(points, "ptsN")),
        ("points, --no-baselines", lambda: fit(points, "pts0", "--no-baselines")),
    ]
    scipy_m1 = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scipy_m1.py")
    scipy_seconds = []

    def scipy_fit():
        # The M1 twin of the --no-baselines run: the model scipy starts near.
        twin = os.path.join(a.work, "pts0", "m.json")
        # One thread, as carm-fit's fit: BLAS threads would only contend on a shared machine.
        env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
        wall = run([a.scipy_python, scipy_m1, points, twin], env=env)
        for line in STDOUT[0].splitlines():
            if line.startswith("scipy_seconds "):
                scipy_seconds.append(float(line.split()[1]))
            else:
                scipy_line[0] = line
        return wall

    scipy_line = [""]
    if a.scipy_python:
        configs.append(("scipy least_squares M1 (process)", scipy_fit))
    else:
        print("bench: no --scipy-python: the scipy baseline is skipped (it needs numpy and scipy)")
    if a.points_only:
        configs = [c for c in configs if not c[0].startswith("images")]
    times = {name: [] for name, _ in configs}
    cpu = {name: [] for name, _ in configs}
    for r in range(a.repeat):
        for name, f in configs:
            times[name].append(f())
            cpu[name].append(CPU[-1])
        print("run %d of %d done" % (r + 1, a.repeat), flush=True)
    med = {name: statistics.median(t) for name, t in times.items()}
    print("\ncores %d (os.cpu_count), load average %.1f %.1f %.1f at the end"
          % ((os.cpu_count() or 0,) + os.getloadavg()))
    for name, _ in configs:
        print("%-42s median %6.2f s wall, %6.2f s CPU  (walls %s)"
              % (name, med[name], statistics.median(cpu[name]),
                 ", ".join("%.2f" % t for t in times[name])))
    n = [name for name, _ in configs]
    if a.points_only:
        n = [None, None] + n
    else:
        print("\nimages to model, default / --jobs 1:            %.2fx the time" % (med[n[1]] / med[n[0]]))
    print("\ncarm-fit m1, parallel / sequential baselines:   %.2fx the time" % (med[n[3]] / med[n[2]]))
    print("carm-fit m1, no baselines / sequential ones:    %.2fx the time" % (med[n[4]] / med[n[2]]))
    if scipy_seconds:
        ref = statistics.median(scipy_seconds)
        print("\n%s" % scipy_line[0])
        print("scipy refinement alone (the least_squares call): median %.2f s (%s)"
              % (ref, ", ".join("%.2f" % t for t in scipy_seconds)))
        for name in n[2:5]:
            print("%-42s %.3fx the scipy refinement" % (name, med[name] / ref))


if __name__ == "__main__":
    main()

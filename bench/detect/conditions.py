#!/usr/bin/env python3
"""Detection under the conditions of other renderers and real C-arms (issue 11).

Renders the board with carm-xray-sim under one condition at a time (wire width 2-12 px
through pixel pitch and wire diameter, round or flat wires, inverted polarity, blur, dose,
smooth anatomical clutter), runs carm-detect with its default options (plus --detect-args)
and scores every detected point against the renderer's exact projections (dataset.json):

  labelled  views with points / views rendered
  wrong     points whose nearest true projection belongs to another id, or that lie more
            than 1 px from their own id's projection
  rms, bias point error (px) over the points that are not wrong; bias = the largest
            per-view |mean error vector| (what a fit cannot average away)
  M1        with --fit (clutter and dose rows): carm-fit --model m1 --truth, mean px error
            against truth over its 200 mm lattice

Base condition (the issue's independent renderer): 0.30 mm pixels, 1 mm flat wires, blur
sigma 0.8 px (no separate focal spot), 3000 quanta per unattenuated pixel, 12 bits.
Standard library only. Usage:
  python3 bench/detect/conditions.py --bin build/bin --work /tmp/cond [--full] [--fit]
      [--only REGEX] [--detect-args "--wire-width 4"]
"""

import argparse
import json
import math
import os
import re
import shlex
import subprocess
import sys
import time

# 14 views over the paper's grid (alpha -30..30, beta -45..30): 5 at alpha = 0 (the
# initialisation needs them), the corners and other oblique views.
REDUCED_VIEWS = ["0:0", "0:-45", "0:30", "0:-20", "0:10", "-30:-45", "30:30", "-30:30",
                 "30:-45", "-20:-10", "20:20", "10:-30", "-10:20", "30:0"]
PAPER_ALPHAS = [-30, -20, -10, 0, 10, 20, 30]
PAPER_BETAS = [-45, -30, -20, -10, 0, 10, 20, 30]

BASE = {"pixel_mm": 0.30, "wire_mm": 1.0, "profile": "flat", "blur": 0.8, "photons": 3000,
        "invert": False, "bright_hint": False, "clutter": 0.0, "wire_mu": None}

# Copper at an effective 50 keV (a 70 kVp beam behind the patient): mu/rho 2.613 cm^2/g
# (NIST XCOM), rho 8.96 g/cm^3 -> 2.34 / mm.
COPPER_MU_PER_MM = 2.613 * 8.96 / 10
CLUTTER_AMPLITUDE = 0.5  # mu * length; the 1 mm wire itself is 0.16


def run(cmd, log):
    with open(log, "a") as f:
        f.write("$ " + " ".join(shlex.quote(c) for c in cmd) + "\n")
        f.flush()
        r = subprocess.run(cmd, stdout=f, stderr=f)
    return r.returncode


def magnification_px_per_mm(args, work, pitch):
    """Median over the paper's views of f / depth of the board centre (px per board mm)."""
    out = os.path.join(work, "geometry")
    if run([os.path.join(args.bin, "carm-sim"), "-o", out, "--noise", "0"],
           os.path.join(work, "log.txt")) != 0:
        sys.exit("conditions.py: carm-sim failed; see " + os.path.join(work, "log.txt"))
    truth = json.load(open(os.path.join(out, "truth.json")))
    ratios = []
    for v in truth["views"]:
        depth = v["P"][2][3]  # P = K [R | t]: third row of P (0, 0, 0, 1) = depth in mm
        ratios.append(v["f_px"] / depth)
    ratios.sort()
    pitch0 = truth["carm"]["pixel_pitch_mm"]
    return ratios[len(ratios) // 2] * pitch0 / pitch


def conditions(args, work, views):
    """(name, group, settings) rows."""
    rows = []
    m04 = magnification_px_per_mm(args, work, 0.4)  # px per board mm at 0.4 mm
    for width in (2, 3, 4, 6, 8, 12):
        pitch = 0.4 if width <= 3 else 0.3 if width == 4 else 0.2 if width == 6 else 0.15
        diameter = round(width / (m04 * 0.4 / pitch), 3)
        for profile in ("round", "flat"):
            rows.append((f"width {width} px {profile} ({diameter} mm at {pitch} mm)", "width",
                         dict(BASE, pixel_mm=pitch, wire_mm=diameter, profile=profile)))
    rows.append(("inverted, --wires-bright", "polarity", dict(BASE, invert=True, bright_hint=True)))
    rows.append(("inverted, no hint", "polarity", dict(BASE, invert=True)))
    for blur in (0.8, 1.5):
        rows.append((f"blur {blur} px", "blur", dict(BASE, blur=blur)))
    for photons in (300, 600, 1000, 1500, 3000):
        rows.append((f"dose {photons}", "dose", dict(BASE, photons=photons)))
    for photons in (300, 600):
        rows.append((f"dose {photons}, copper 1 mm", "dose",
                     dict(BASE, photons=photons, wire_mu=COPPER_MU_PER_MM)))
    rows.append(("clutter off", "clutter", dict(BASE)))
    rows.append((f"clutter {CLUTTER_AMPLITUDE} smooth", "clutter",
                 dict(BASE, clutter=CLUTTER_AMPLITUDE)))
    return rows


def board_with_mu(args, work, mu):
    """A copy of the default board with the wires' attenuation set to mu (1/mm)."""
    path = os.path.join(work, f"board_mu{mu:.3f}.json")
    if not os.path.exists(path):
        default = os.path.join(work, "board_default.json")
        if not os.path.exists(default):
            if run([os.path.join(args.bin, "carm-board"), "--json", default],
                   os.path.join(work, "log.txt")) != 0:
                sys.exit("conditions.py: carm-board failed; see " + os.path.join(work, "log.txt"))
        b = json.load(open(default))
        b["material"]["wire_mu_per_mm"] = mu
        with open(path, "w") as f:
            json.dump(b, f)
    return path


def score(truth_ds, detected_ds):
    """Per condition: labelled views, wrong points, rms, largest per-view bias."""
    truth = {v["image"]: {p[0]: (p[1], p[2]) for p in v["points"]} for v in truth_ds["views"]}
    n_views = len(truth)
    labelled, wrong, good, sq, max_bias = 0, 0, 0, 0.0, 0.0
    biases = []
    for v in detected_ds["views"]:
        t = truth.get(os.path.basename(v.get("image", "")))
        if t is None or not v["points"]:
            continue
        labelled += 1
        su = sv = 0.0
        n = 0
        for pid, u, w in v["points"]:
            nearest = min(t, key=lambda k: (t[k][0] - u) ** 2 + (t[k][1] - w) ** 2)
            own = t.get(pid)
            err = math.hypot(own[0] - u, own[1] - w) if own else math.inf
            if nearest != pid or err > 1.0:
                wrong += 1
                continue
            good += 1
            sq += err * err
            su += u - own[0]
            sv += w - own[1]
            n += 1
        if n:
            b = math.hypot(su / n, sv / n)
            biases.append(b)
            max_bias = max(max_bias, b)
    return {"views": n_views, "labelled": labelled, "wrong": wrong, "points": good,
            "rms": math.sqrt(sq / good) if good else float("nan"), "max_bias": max_bias,
            "mean_bias": sum(biases) / len(biases) if biases else float("nan")}


def measured_wire(truth_json):
    """Projected wire width (px, median over views) from the truth's f, depth and diameter."""
    t = json.load(open(truth_json))
    d = t["rendering"]["wire_diameter_mm"]
    w = sorted(v["f_px"] / v["P"][2][3] * d for v in t["views"])
    return w[len(w) // 2]


def truth_of_detected(d, det):
    """truth.json cut to the views carm-detect kept (carm-fit wants one truth per view);
    the truth's views are parallel to the renderer's dataset.json, which names the images."""
    truth = json.load(open(os.path.join(d, "truth.json")))
    images = [v["image"] for v in json.load(open(os.path.join(d, "dataset.json")))["views"]]
    kept = {os.path.basename(v["image"]) for v in json.load(open(det))["views"]}
    truth["views"] = [v for v, im in zip(truth["views"], images) if im in kept]
    path = os.path.join(d, "truth_detected.json")
    with open(path, "w") as f:
        json.dump(truth, f)
    return path


def run_condition(args, work, index, name, group, c, views):
    d = os.path.join(work, f"c{index:02d}")
    log = os.path.join(work, "log.txt")
    subprocess.run(["rm", "-rf", d])
    cmd = [os.path.join(args.bin, "carm-xray-sim"), "-o", d, "--views", ",".join(views),
           "--pixel-mm", str(c["pixel_mm"]), "--wire-mm", str(c["wire_mm"]),
           "--wire-profile", c["profile"], "--focal-blur", "0", "--blur", str(c["blur"]),
           "--photons", str(c["photons"]), "--bits", "12", "--supersample",
           str(args.supersample), "--seed", str(args.seed)]
    if c["invert"]:
        cmd.append("--invert")
    if c["clutter"] > 0:
        cmd += ["--clutter", str(c["clutter"]), "--no-clutter-bars"]
    if c["wire_mu"] is not None:
        cmd += ["--board", board_with_mu(args, work, c["wire_mu"])]
    t0 = time.time()
    if run(cmd, log) != 0:
        return {"error": "carm-xray-sim failed (see " + log + ")"}
    t_render = time.time() - t0
    det = os.path.join(d, "detected.json")
    cmd = [os.path.join(args.bin, "carm-detect"), d, "-o", det, "--angles-from",
           os.path.join(d, "dataset.json")] + shlex.split(args.detect_args)
    if c["bright_hint"]:
        cmd.append("--wires-bright")
    t0 = time.time()
    rc = run(cmd, log)
    t_detect = time.time() - t0
    truth_ds = json.load(open(os.path.join(d, "dataset.json")))
    if rc != 0 or not os.path.exists(det):
        s = {"views": len(truth_ds["views"]), "labelled": 0, "wrong": 0, "points": 0,
             "rms": float("nan"), "max_bias": float("nan"), "mean_bias": float("nan")}
    else:
        s = score(truth_ds, json.load(open(det)))
    s["width_px"] = measured_wire(os.path.join(d, "truth.json"))
    s["seconds"] = t_render + t_detect
    s["m1"] = float("nan")
    if args.fit and group in ("dose", "clutter") and s["labelled"] >= 6:
        model = os.path.join(d, "m1.carm")
        if run([os.path.join(args.bin, "carm-fit"), det, "-o", model, "--model", "m1",
                "--truth", truth_of_detected(d, det), "--no-baselines", "-q",
                "--accept-poor-fit"], log) == 0:
            s["m1"] = json.load(open(os.path.join(d, "m1.report.json")))["truth"]["mean_px"]
    return s


def rose_dose(mu, diameter_mm, width_px, pitch_px, substrate_mu_t=0.04 * 1.6, k=5.0):
    """Rose criterion: the quanta per unattenuated pixel N at which a wire patch of A px^2
    reaches SNR k. Contrast from Beer-Lambert through a flat wire seen frontally,
    C = 1 - exp(-mu D); background counts per px N T with T = exp(-mu_s t_s) (substrate);
    the patch's signal C N T A against the noise sqrt(N T A): SNR = C sqrt(N T A), so
    N = k^2 / (C^2 T A). Two patches: a square of the wire's width (the smallest feature)
    and the wire between two crossings (width x pitch)."""
    c = 1 - math.exp(-mu * diameter_mm)
    t = math.exp(-substrate_mu_t)
    return c, k * k / (c * c * t * width_px * width_px), k * k / (c * c * t * width_px * pitch_px)


def fmt(x, spec):
    return "-" if isinstance(x, float) and math.isnan(x) else format(x, spec)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default="build/bin", help="folder of the built binaries")
    ap.add_argument("--work", default="bench_conditions", help="work folder (created)")
    ap.add_argument("--full", action="store_true", help="the paper's 56 views (default 14)")
    ap.add_argument("--fit", action="store_true", help="M1 error vs truth for dose, clutter")
    ap.add_argument("--only", default="", help="run the conditions whose name matches REGEX")
    ap.add_argument("--detect-args", default="", help="extra carm-detect options, one string")
    ap.add_argument("--supersample", type=int, default=2, help="renderer samples per axis")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    for tool in ("carm-sim", "carm-xray-sim", "carm-detect", "carm-board") + (("carm-fit",) if args.fit else ()):
        if not os.access(os.path.join(args.bin, tool), os.X_OK):
            ap.error(f"--bin {args.bin}: no executable {tool}; build it or give the right folder")
    try:
        only = re.compile(args.only)
    except re.error as e:
        ap.error(f"--only: {e}")
    os.makedirs(args.work, exist_ok=True)
    views = ([f"{a}:{b}" for a in PAPER_ALPHAS for b in PAPER_BETAS] if args.full
             else REDUCED_VIEWS)
    rows = [r for r in conditions(args, args.work, views) if only.search(r[0])]
    print(f"# detection conditions: {len(views)} views, carm-detect {args.detect_args or '(defaults)'}, "
          f"supersample {args.supersample}, seed {args.seed}")
    print("| condition | wire px | labelled | wrong | points | rms px | max bias px | "
          "mean bias px | M1 vs truth px | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    results = []
    for i, (name, group, c) in enumerate(rows):
        print(f"[{i + 1}/{len(rows)}] {name} ...", file=sys.stderr, flush=True)
        s = run_condition(args, args.work, i, name, group, c, views)
        if "error" in s:
            print(f"| {name} | {s['error']} |", flush=True)
            continue
        results.append((name, group, s))
        print(f"| {name} | {s['width_px']:.2f} | {s['labelled']}/{s['views']} | {s['wrong']} | "
              f"{s['points']} | {fmt(s['rms'], '.4f')} | {fmt(s['max_bias'], '.4f')} | "
              f"{fmt(s['mean_bias'], '.4f')} | {fmt(s['m1'], '.4f')} | {s['seconds']:.0f} |",
              flush=True)
    # The issue's targets, over the rows that ran.
    core = [s for n, g, s in results if g in ("width", "polarity", "blur")]
    if core:
        lab = sum(s["labelled"] for s in core) / sum(s["views"] for s in core)
        print(f"\nwidth/polarity/blur rows: {100 * lab:.1f} % of views labelled (target >= 95 %), "
              f"{sum(s['wrong'] for s in core)} wrong (target 0), worst rms "
              f"{fmt(max((s['rms'] for s in core), key=lambda x: -1 if math.isnan(x) else x), '.4f')} px "
              f"(target <= 0.06)")
    doses = [(int(n.split()[1].rstrip(",")), s) for n, g, s in results
             if g == "dose" and "copper" not in n]
    if doses:
        ok = [p for p, s in sorted(doses) if s["labelled"] >= 0.9 * s["views"]]
        w = doses[0][1]["width_px"]
        pitch_px = w / BASE["wire_mm"] * 10.0  # 10 mm grid pitch at the same magnification
        c, n_square, n_segment = rose_dose(0.16, BASE["wire_mm"], w, pitch_px)
        print(f"dose limit (board material, mu 0.16/mm): lowest dose with >= 90 % of views "
              f"labelled: {ok[0] if ok else 'none tried'} quanta/px (target <= 600); Rose (k = 5) "
              f"for contrast {100 * c:.1f} %: {n_square:.0f} quanta/px over a {w:.1f} x {w:.1f} px "
              f"patch, {n_segment:.1f} over a {w:.1f} x {pitch_px:.0f} px segment")
        c, n_square, n_segment = rose_dose(COPPER_MU_PER_MM, 1.0, w, pitch_px)
        print(f"copper 1 mm (mu {COPPER_MU_PER_MM:.2f}/mm): contrast {100 * c:.1f} %, Rose "
              f"{n_square:.1f} quanta/px (square), {n_segment:.2f} (segment)")
    clut = {n: s for n, g, s in results if g == "clutter"}
    if len(clut) == 2:
        off, on = clut["clutter off"], next(s for n, s in clut.items() if n != "clutter off")
        ratio = on["m1"] / off["m1"] if off["m1"] > 0 else float("nan")
        print(f"clutter: max per-view bias {fmt(on['max_bias'], '.4f')} px (target <= 0.01), "
              f"M1 on/off {fmt(ratio, '.2f')} (target <= 1.5; needs --fit)")


if __name__ == "__main__":
    main()

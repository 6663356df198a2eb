#!/usr/bin/env python3
"""FDK reconstructions of small spheres with carm's geometry and with the Dumay geometry.

Usage: fdk_sharpness.py --bin DIR --work DIR [--python VENV_PYTHON] [--step DEG]
       [--voxel MM] [--min-gain X]
(--python: the project venv with numpy and itk-rtk, which the script re-runs itself with;
by default the Python that runs it.)

A simulated non-ideal C-arm (carm-sim's default one: tilted, offset alpha axis, sagging
principal point) is calibrated with carm-fit twice from the same data: M3 and Dumay (the
ideal gantry). Seven spheres of 0.75 mm radius around the true isocentre are projected by
RTK (RayEllipsoidIntersectionImageFilter, exact line integrals) along the C-arm's usual
3-D run, a single-axis alpha sweep of 200 deg at beta 0, SID 1000 mm, with the TRUE geometry
(sim_truth.py: the truth file's chain, checked against its per-view matrices). The same
projections are then reconstructed with RTK's FDK (Parker short-scan weights) three times:
with the true geometry (the baseline of this run), with carm-export's RTK file of the M3
model and with carm-export's file of the Dumay model. The sweep lies outside the calibrated
domain (alpha -30..30 deg), so both exports use --extrapolate: the comparison is the claim
that the kinematic model holds at any orientation.

Figures per reconstruction (mean over the spheres): the peak, the equivalent diameter of
the region above half of the peak (an FWHM), the error of the intensity-weighted centroid
against the true centre (mm); and the reprojection error of each model against the truth at
the sphere centres over the sweep (px), independent of RTK. Writes WORK/fdk_sharpness.png
(slices through the sphere plane: true, M3, Dumay geometry) and WORK/fdk_sharpness.json.
Exit 0 when the M3 reconstruction's peak exceeds the Dumay one's by --min-gain (default
1.0: any gain), 1 otherwise or on failure, 77 without itk-rtk (CTest's skip).
"""
import argparse
import json
import os
import struct
import subprocess
import sys
import time
import zlib


def reexec_in_venv():
    """Runs this script again under --python (the venv) when another Python started it: the
    test suite starts it with the system's python3, which has neither numpy nor itk."""
    if "--python" not in sys.argv[:-1]:
        return
    i = sys.argv.index("--python")
    venv, rest = sys.argv[i + 1], sys.argv[:i] + sys.argv[i + 2:]
    if not os.path.isfile(venv):
        print("SKIP: the project venv %s is absent (tools/setup creates it); FDK comparison not "
              "run" % venv)
        sys.exit(77)
    # a venv's python is often a symlink to the system's: compare the prefixes
    if os.path.realpath(sys.prefix) != os.path.realpath(os.path.dirname(os.path.dirname(venv))):
        os.execv(venv, [venv] + rest)
    sys.argv = rest


reexec_in_venv()
try:
    import numpy as np
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from sim_truth import true_camera, true_camera_check
except ImportError as e:
    print("SKIP: numpy is not importable by %s (%s); run tools/setup for the venv"
          % (sys.executable, e))
    sys.exit(77)

SPHERE_RADIUS_MM = 0.75
SPHERE_OFFSETS_MM = [(0, 0, 0), (10, 0, 0), (-10, 0, 0), (0, 0, 10), (0, 0, -10), (0, 10, 0),
                     (0, -10, 0)]


def log(msg):
    print("fdk_sharpness: " + msg, flush=True)


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if p.returncode != 0:
        raise SystemExit("fdk_sharpness: %s exited %d\n%s" % (" ".join(cmd), p.returncode,
                                                             p.stderr[-2000:]))
    return p


def png_gray(path, img):
    """An 8-bit grayscale PNG from a 2-D array in [0, 1] (numpy + zlib only)."""
    a = (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
    raw = b"".join(b"\x00" + row.tobytes() for row in a)

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(
            ">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", a.shape[1],
                                                                  a.shape[0], 8, 0, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def isocentre(cams):
    """The point nearest (least squares) to the central rays of the cameras (K, R, t)."""
    A, b = np.zeros((3, 3)), np.zeros(3)
    for K, R, t in cams:
        c, d = -R.T @ t, R.T @ np.array([0, 0, 1.0])
        M = np.eye(3) - np.outer(d, d)
        A += M
        b += M @ c
    return np.linalg.solve(A, b)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--step", type=float, default=2.0, help="alpha step of the sweep, deg")
    ap.add_argument("--voxel", type=float, default=0.25, help="reconstruction voxel, mm")
    ap.add_argument("--min-gain", type=float, default=1.0,
                    help="exit 1 unless peak(M3) / peak(Dumay) exceeds this")
    a = ap.parse_args()
    try:
        import itk
        from itk import RTK as rtk
    except Exception as e:
        print("SKIP: itk-rtk is not importable by %s (%s: %s); run tools/setup for the venv"
              % (sys.executable, type(e).__name__, e))
        return 77
    t_start = time.time()
    os.makedirs(a.work, exist_ok=True)
    w = lambda n: os.path.join(a.work, n)
    exe = lambda n: os.path.join(a.bin, n)

    log("simulating the C-arm and fitting M3 and Dumay (carm-sim, carm-fit)")
    run([exe("carm-sim"), "-o", w("sim"), "--seed", "3", "--sid", "1000,1150", "--plate-series"])
    models = {}
    for kind in ("m3", "dumay"):
        models[kind] = w(kind + ".carm")
        run([exe("carm-fit"), w("sim/dataset.json"), "-o", models[kind], "--model", kind,
             "--no-baselines", "--quiet"])
    with open(w("sim/truth.json")) as f:
        truth = json.load(f)
    chain_err = true_camera_check(truth)
    if chain_err > 1e-9:
        raise SystemExit("fdk_sharpness: sim_truth.py disagrees with the truth file's P by "
                         "%.3g relative" % chain_err)
    carm = truth["carm"]
    W, H, pitch = carm["width"], carm["height"], carm["pixel_pitch_mm"]

    n_views = int(round(200 / a.step)) + 1
    alphas = [-100 + i * a.step for i in range(n_views)]
    sid = 1000.0
    grid = "alpha=-100:100:%g,beta=0,sid=%g" % (a.step, sid)
    cams = [true_camera(carm, al, 0.0, sid) for al in alphas]
    iso = isocentre(cams)
    centres = [iso + np.array(o, float) for o in SPHERE_OFFSETS_MM]

    # The true geometry in RTK's general form, with the detector frame of docs/export.md
    # (row = camera x, column = -camera y, origin under the image centre pixel).
    g_true = rtk.ThreeDCircularProjectionGeometry.New()
    for K, R, t in cams:
        f, u0, v0 = K[0, 0], K[0, 2], K[1, 2]
        src = -R.T @ t
        det = src + R.T @ (pitch * np.array([(W - 1) / 2 - u0, (H - 1) / 2 - v0, f]))
        pts = [itk.Point[itk.D, 3]() for _ in range(2)]
        vec = [itk.Vector[itk.D, 3]() for _ in range(2)]
        for k in range(3):
            pts[0][k], pts[1][k] = src[k], det[k]
            vec[0][k], vec[1][k] = R[0, k], -R[1, k]
        if not g_true.AddProjection(pts[0], pts[1], vec[0], vec[1]):
            raise SystemExit("fdk_sharpness: RTK refused a true pose")

    geoms = {"true": g_true}
    pitches = {"true": pitch}
    for kind, blob in models.items():
        xml = w(kind + ".xml")
        run([exe("carm-export"), blob, "--format", "rtk", "--grid", grid, "--extrapolate",
             "-o", xml, "--quiet"])
        reader = rtk.ThreeDCircularProjectionGeometryXMLFileReader.New()
        reader.SetFilename(xml)
        reader.GenerateOutputInformation()
        geoms[kind] = reader.GetOutputObject()
        dump = json.loads(run([sys.executable, os.path.join(os.path.dirname(__file__), "..", "..",
                                                            "tools", "carm_blob_dump.py"),
                               blob, "--json"]).stdout)
        pitches[kind] = dump["MODL"]["pixel_pitch_mm"]

    # Reprojection error of each model against the truth at the sphere centres (carm-query,
    # independent of RTK).
    reproj = {}
    lines = "".join("%r 0 %r\n" % (al, sid) for al in alphas)
    for kind, blob in models.items():
        ans = [json.loads(l) for l in subprocess.run(
            [exe("carm-query"), blob], input=lines, capture_output=True, text=True,
            check=True).stdout.splitlines()]
        errs = []
        for (K, R, t), q in zip(cams, ans):
            Pt, Pm = K @ np.hstack([R, t[:, None]]), np.array(q["P"])
            for c in centres:
                x = np.append(c, 1.0)
                ut, um = Pt @ x, Pm @ x
                errs.append(np.linalg.norm(ut[:2] / ut[2] - um[:2] / um[2]))
        reproj[kind] = (float(np.mean(errs)), float(np.max(errs)))

    # Projections: a window of the detector around its centre (the spheres project within
    # +-25 mm of it), native pixels, RTK's frame (docs/export.md: flipped rows, identity
    # direction). The stack is made in the true geometry's millimetres (true pitch).
    n_det = 256
    Img = itk.Image[itk.F, 3]

    def constant(size, spacing, origin):
        src = rtk.ConstantImageSource[Img].New()
        src.SetSize(size)
        src.SetSpacing(spacing)
        src.SetOrigin(origin)
        src.SetConstant(0.0)
        src.Update()
        return src.GetOutput()

    log("projecting %d spheres along %d views (%s) with the true geometry" % (
        len(centres), n_views, grid))
    proj = constant([n_det, n_det, n_views], [pitch, pitch, 1.0],
                    [-(n_det - 1) / 2 * pitch, -(n_det - 1) / 2 * pitch, 0.0])
    for c in centres:
        ell = rtk.RayEllipsoidIntersectionImageFilter[Img, Img].New()
        ell.SetInput(proj)
        ell.SetGeometry(g_true)
        ell.SetDensity(1.0)
        ell.SetAxis([SPHERE_RADIUS_MM] * 3)
        ell.SetCenter([float(x) for x in c])
        ell.Update()
        proj = ell.GetOutput()
        proj.DisconnectPipeline()
    proj_np = itk.array_from_image(proj).copy()
    # Every view sees every sphere: its largest line integral is at least most of one
    # diameter (spheres in line add up), else the window or the geometry is wrong.
    chord = 2 * SPHERE_RADIUS_MM
    per_view = proj_np.reshape(n_views, -1).max(axis=1)
    if per_view.min() < 0.9 * chord or per_view.max() > len(centres) * chord * 1.0001:
        raise SystemExit("fdk_sharpness: the views' largest line integrals span %.3f..%.3f mm, "
                         "expected %.3f..%.3f" % (per_view.min(), per_view.max(), 0.9 * chord,
                                                  len(centres) * chord))

    # Reconstruct with each geometry; the same pixels, spaced by that model's pitch.
    n_vox = int(round(28 / a.voxel))
    vox_origin = [float(iso[k] - (n_vox - 1) / 2 * a.voxel) for k in range(3)]
    recon = {}
    for name in ("true", "m3", "dumay"):
        log("FDK with the %s geometry" % name)
        p = itk.image_from_array(proj_np)
        p.SetSpacing([pitches[name], pitches[name], 1.0])
        p.SetOrigin([-(n_det - 1) / 2 * pitches[name], -(n_det - 1) / 2 * pitches[name], 0.0])
        parker = rtk.ParkerShortScanImageFilter[Img].New()
        parker.SetInput(p)
        parker.SetGeometry(geoms[name])
        fdk = rtk.FDKConeBeamReconstructionFilter[Img].New()
        fdk.SetInput(0, constant([n_vox] * 3, [a.voxel] * 3, vox_origin))
        fdk.SetInput(1, parker.GetOutput())
        fdk.SetGeometry(geoms[name])
        fdk.Update()
        recon[name] = itk.array_from_image(fdk.GetOutput()).copy()  # [z, y, x]

    # Sharpness per sphere: the peak and the region above half of it within 2.5 mm of the
    # true centre; the intensity-weighted centroid of that region.
    idx = np.indices((n_vox,) * 3).astype(float)
    pos = [vox_origin[2 - k] + a.voxel * idx[k] for k in range(3)]  # z, y, x in mm
    figures = {}
    for name, vol in recon.items():
        peaks, diam, cerr = [], [], []
        for c in centres:
            d2 = (pos[0] - c[2]) ** 2 + (pos[1] - c[1]) ** 2 + (pos[2] - c[0]) ** 2
            near = d2 <= 2.5 ** 2
            peak = vol[near].max()
            half = near & (vol >= peak / 2)
            wgt = vol[half]
            cen = np.array([(pos[2][half] * wgt).sum(), (pos[1][half] * wgt).sum(),
                            (pos[0][half] * wgt).sum()]) / wgt.sum()
            peaks.append(peak)
            diam.append((6 * half.sum() * a.voxel ** 3 / np.pi) ** (1 / 3))
            cerr.append(np.linalg.norm(cen - c))
        figures[name] = {"peak": float(np.mean(peaks)), "fwhm_diameter_mm": float(np.mean(diam)),
                         "centroid_error_mm": float(np.mean(cerr)),
                         "centroid_error_max_mm": float(np.max(cerr))}
        if name in reproj:
            figures[name]["reprojection_mean_px"], figures[name]["reprojection_max_px"] = reproj[name]

    # The figure: the slice through the five spheres of the y = iso plane, per geometry.
    k = int(round((iso[1] - vox_origin[1]) / a.voxel))
    top = max(recon["true"][:, k, :].max(), 1e-9)
    panels = [np.clip(recon[n][:, k, :] / top, 0, 1)[::-1] for n in ("true", "m3", "dumay")]
    gap = np.ones((n_vox, 4))
    png_gray(w("fdk_sharpness.png"), np.kron(np.hstack([panels[0], gap, panels[1], gap,
                                                        panels[2]]), np.ones((2, 2))))

    out = {"grid": grid, "views": n_views, "voxel_mm": a.voxel, "sphere_radius_mm": SPHERE_RADIUS_MM,
           "isocentre_mm": iso.tolist(), "truth_chain_check": chain_err, "figures": figures,
           "seconds": time.time() - t_start}
    with open(w("fdk_sharpness.json"), "w") as f:
        json.dump(out, f, indent=1)
    print("%d views, %s; %d spheres r = %.2f mm; voxel %.2f mm" % (
        n_views, grid, len(centres), SPHERE_RADIUS_MM, a.voxel))
    print("| geometry | reprojection mean / max px | peak | peak / true | FWHM diameter mm "
          "| centroid error mean / max mm |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for name in ("true", "m3", "dumay"):
        fg = figures[name]
        rp = ("%.3f / %.3f" % reproj[name]) if name in reproj else "0 (the truth)"
        print("| %s | %s | %.3f | %.3f | %.2f | %.3f / %.3f |" % (
            name, rp, fg["peak"], fg["peak"] / figures["true"]["peak"], fg["fwhm_diameter_mm"],
            fg["centroid_error_mm"], fg["centroid_error_max_mm"]))
    gain = figures["m3"]["peak"] / figures["dumay"]["peak"]
    print("peak M3 / peak Dumay: %.3f; figure %s; %.0f s" % (gain, w("fdk_sharpness.png"),
                                                             time.time() - t_start))
    if gain <= a.min_gain:
        print("FAIL: the M3 geometry's reconstruction is not sharper than the Dumay one's "
              "(peak ratio %.3f <= %.3f)" % (gain, a.min_gain))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

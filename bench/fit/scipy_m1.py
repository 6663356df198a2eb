#!/usr/bin/env python3
"""The baseline of issue 14's fit target: scipy's sparse least-squares refinement of the M1
model (MODEL.md's chain; E0, r, a, p, Eac, f and each view's u0, v0) on a dataset's points.

Starts from a carm-fit M1 model (its JSON twin) moved by a fixed offset of the size of an
initialisation's error, and refines with scipy.optimize.least_squares (trf, the Jacobian
by finite differences over its sparsity: each residual sees the 15 globals and its own
view's two). Prints the seconds of the least_squares call alone and the rms it reaches
(carm's own rms is in the twin's META). Needs numpy and scipy; bench/fit/pipeline.py calls
it when --scipy-python names an interpreter that has them.
"""
import argparse
import json
import sys
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix
from scipy.spatial.transform import Rotation

N_GLOBAL = 15  # E0 rot 3, E0 t 3, r, a tangent 2, p.x, p.z, Eac rot 3, f
TR_SOLVER = "lsmr"  # the sparse trust-region solver ("exact" refuses a sparsity)


def tangent_basis(a):
    h = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
    b1 = np.cross(a, h)
    b1 /= np.linalg.norm(b1)
    return np.stack([b1, np.cross(a, b1)], axis=1)


def load(points_path, twin_path):
    d = json.load(open(points_path))
    phantom = {int(p[0]): np.array(p[1:4], float) for p in d["phantom"]["points"]}
    m = json.load(open(twin_path))
    if m["MODL"]["model_kind_name"] != "m1":
        sys.exit("scipy_m1: %s is not an M1 model" % twin_path)
    doms = [tuple(v) for v in m["DOMN"]["views"]]
    views = []
    for v in d["views"]:
        if v.get("setup", "motion") != "motion":
            continue
        key = (v["alpha_deg"], v["beta_deg"], v["sid_mm"])
        if key not in doms:
            continue
        pts = [p for p in v["points"] if int(p[0]) in phantom]
        X = np.array([phantom[int(p[0])] for p in pts])
        uv = np.array([[p[1], p[2]] for p in pts])
        views.append((doms.index(key), np.radians(v["alpha_deg"]), np.radians(v["beta_deg"]), X, uv))
    views.sort(key=lambda t: t[0])
    return views, m


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("points", help="the carm dataset (points) carm-fit fitted")
    ap.add_argument("twin", help="carm-fit --model m1's JSON twin (MODEL.json)")
    a = ap.parse_args()
    views, m = load(a.points, a.twin)
    k = m["KINE"]
    E0_R = np.array(k["E0_R"]).reshape(3, 3)
    Eac_R = np.array(k["Eac_R"]).reshape(3, 3)
    a0 = np.array(k["a"], float)
    B = tangent_basis(a0)
    nv = len(views)
    pp0 = np.array([[r["u0"], r["v0"]] for r in m["VIEW"]["rows"]])

    def unpack(x):
        R0 = E0_R @ Rotation.from_rotvec(x[0:3]).as_matrix()
        ax = a0 + B @ x[7:9]
        ax /= np.linalg.norm(ax)
        Rac = Eac_R @ Rotation.from_rotvec(x[11:14]).as_matrix()
        return R0, x[3:6], x[6], ax, np.array([x[9], 0, x[10]]), Rac, x[14], x[N_GLOBAL:].reshape(nv, 2)

    # Every point at once (one array per quantity, view j's rotations gathered by index):
    # numpy's per-call overhead would otherwise dominate, which is not scipy's fault.
    vid = np.concatenate([np.full(len(v[3]), i) for i, v in enumerate(views)])
    X_all = np.concatenate([v[3] for v in views])
    uv_all = np.concatenate([v[4] for v in views])
    al_all = np.array([v[1] for v in views])
    be_all = np.array([v[2] for v in views])
    cb, sb = np.cos(be_all), np.sin(be_all)
    Rb_all = np.zeros((nv, 3, 3))
    Rb_all[:, 0, 0] = 1
    Rb_all[:, 1, 1], Rb_all[:, 1, 2], Rb_all[:, 2, 1], Rb_all[:, 2, 2] = cb, -sb, sb, cb
    pp_index = np.array([v[0] for v in views])

    def residuals(x):
        R0, t0, r, ax, p, Rac, f, pp = unpack(x)
        O = np.array([0, 0, r])
        Ra = Rotation.from_rotvec(al_all[:, None] * ax[None, :]).as_matrix()  # nv x 3 x 3
        Xref = (X_all - t0) @ R0                                  # R0^T (X - t0), row vectors
        Xa = np.einsum("ni,nij->nj", Xref - p, Ra[vid]) + p       # Ra^T (Xref - p) + p
        Xm = np.einsum("ni,nij->nj", Xa - O, Rb_all[vid]) + O     # Rb^T (Xa - O) + O
        Xc = Xm @ Rac                                             # Eac^T Xm
        return (f * Xc[:, :2] / Xc[:, 2:3] + pp[pp_index[vid]] - uv_all).ravel()

    x_fit = np.concatenate([np.zeros(6), [k["r"]], np.zeros(2), [k["p"][0], k["p"][2]], np.zeros(3),
                            [m["INTR"]["f_px"]], pp0.ravel()])
    x_fit[3:6] = k["E0_t"]
    # The start: an initialisation's error (mrad, mm, px), the same in every run.
    offset = np.zeros_like(x_fit)
    offset[0:3] = [2e-3, -1.5e-3, 1e-3]
    offset[3:6] = [1.5, -2.0, 3.0]
    offset[6] = 8.0
    offset[7:9] = [1.5e-3, -1e-3]
    offset[9:11] = [4.0, -5.0]
    offset[11:14] = [-1e-3, 2e-3, 1.5e-3]
    offset[14] = 6.0
    offset[N_GLOBAL:] = 1.5
    x_start = x_fit + offset

    n_res = sum(2 * len(v[3]) for v in views)
    S = lil_matrix((n_res, N_GLOBAL + 2 * nv), dtype=int)
    row = 0
    for j, _, _, X, _ in views:
        n = 2 * len(X)
        S[row:row + n, :N_GLOBAL] = 1
        S[row:row + n, N_GLOBAL + 2 * j:N_GLOBAL + 2 * j + 2] = 1
        row += n
    t0 = time.monotonic()
    sol = least_squares(residuals, x_start, jac_sparsity=S.tocsr(), method="trf", x_scale="jac", tr_solver=TR_SOLVER)
    seconds = time.monotonic() - t0
    rms_start = np.sqrt(np.mean(residuals(x_start).reshape(-1, 2) ** 2) * 2)
    rms = np.sqrt(np.mean(sol.fun.reshape(-1, 2) ** 2) * 2)
    rms_carm = np.sqrt(np.mean(residuals(x_fit).reshape(-1, 2) ** 2) * 2)
    print("scipy least_squares M1: %d views, %d residuals, %d parameters: %.3f s, %d evaluations, "
          "rms %.6f px from %.3f px (carm's model on all these points, no rejection: %.6f px)"
          % (nv, n_res, x_start.size, seconds, sol.nfev, rms, rms_start, rms_carm))
    print("scipy_seconds %.6f" % seconds)


if __name__ == "__main__":
    main()

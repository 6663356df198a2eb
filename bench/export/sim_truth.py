"""The simulated C-arm's true camera at any console read-out, from carm-sim's truth file.

Written from MODEL.md's chain, not from the fitter: T_w_cam = E0 Ealpha(alpha) Ebeta(beta)
Eac, f = k (sid + delta), the principal point by the truth's own formula. The caller checks
it against the truth file's per-view P (true_camera_check). numpy only.
"""
import math

import numpy as np


def _rodrigues(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _rigid(R, t):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def true_camera(carm, alpha_deg, beta_deg, sid_mm):
    """(K, R, t) of the truth's C-arm: world mm -> camera, u = K (R X + t)."""
    a, b = math.radians(alpha_deg), math.radians(beta_deg)
    E0 = _rigid(np.array(carm["E0_R"]), np.array(carm["E0_t_mm"]))
    Ra, p = _rodrigues(carm["a"], a), np.array(carm["p_mm"], float)
    Ealpha = _rigid(Ra, p - Ra @ p)
    r = carm["r_mm"]
    Ebeta = np.array([[1, 0, 0, 0],
                      [0, math.cos(b), -math.sin(b), r * math.sin(b)],
                      [0, math.sin(b), math.cos(b), r - r * math.cos(b)],
                      [0, 0, 0, 1]])
    Eac = _rigid(np.array(carm["Eac"]), np.zeros(3))
    E = np.linalg.inv(E0 @ Ealpha @ Ebeta @ Eac)
    pp = carm["principal_point"]
    su, sv = pp["su"], pp["sv"]
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    terms_u = (sa * cb, sb, sa * sb, 1 - ca * cb)
    terms_v = (sb, sa * cb, sa * sb, 1 - ca * cb)
    u0 = pp["cu"] + sum(s * x for s, x in zip(su, terms_u))
    v0 = pp["cv"] + sum(s * x for s, x in zip(sv, terms_v))
    f = carm["k_px_per_mm"] * (sid_mm + carm["delta_mm"])
    K = np.array([[f, 0, u0], [0, f, v0], [0, 0, 1.0]])
    return K, E[:3, :3], E[:3, 3]


def true_camera_check(truth):
    """The largest relative difference between true_camera's P and the truth file's per-view P
    over its motion views (plate views have another chain)."""
    worst = 0.0
    for v in truth["views"]:
        if v.get("setup") != "motion":
            continue
        K, R, t = true_camera(truth["carm"], v["alpha_deg"], v["beta_deg"], v["sid_mm"])
        P = K @ np.hstack([R, t[:, None]])
        Pt = np.array(v["P"])
        worst = max(worst, np.abs(P / P[2, 3] - Pt / Pt[2, 3]).max() / np.abs(Pt / Pt[2, 3]).max())
    return worst

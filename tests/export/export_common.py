"""Shared by the carm-export tests: a simulated model, carm-query's P, matrix comparison.

The truth every test compares with is carm-query's P (the C runtime reading the blob), read
back through another program (RTK's XML reader, carm-import-projtable); never carm-export's
output checked against itself.
"""
import json
import os
import subprocess
import sys


sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "cli"))
from cli_e2e import Env as CliEnv, Failure, check  # noqa: E402,F401  (one Env for the CLI tests)


def run(cmd, expect=None, stdin=None, timeout=300):
    """cli_e2e's run with a longer timeout: importing itk's RTK alone takes ~12 s."""
    p = subprocess.run(cmd, capture_output=True, text=True, input=stdin, timeout=timeout)
    if expect is not None and p.returncode != expect:
        raise Failure("%s\nexit %d, expected %d\nstdout:\n%s\nstderr:\n%s" %
                      (" ".join(cmd), p.returncode, expect, p.stdout, p.stderr))
    return p


class Env(CliEnv):
    def model(self, d, kind="m3"):
        """A simulated non-ideal C-arm fitted with carm-fit: M3 (two SIDs + plate series,
        any SID in the plate series' [900, 1200] mm) or M1 (one SID, 1000 mm)."""
        sim = ["--seed", "3"] + (["--sid", "1000,1150", "--plate-series"] if kind == "m3" else [])
        run([self.exe("carm-sim"), "-o", d] + sim, expect=0)
        blob = os.path.join(d, "model.carm")
        run([self.exe("carm-fit"), os.path.join(d, "dataset.json"), "-o", blob, "--model", kind,
             "--no-baselines", "--quiet"], expect=0)
        return blob

    def query_all(self, blob, readouts):
        """carm-query's answers (stdin mode, one process) at [(alpha, beta, sid), ...]."""
        lines = "".join("%r %r %r\n" % r for r in readouts)
        p = run([self.exe("carm-query"), blob], expect=0, stdin=lines)
        out = [json.loads(l) for l in p.stdout.splitlines()]
        check(len(out) == len(readouts), "carm-query answered %d of %d" % (len(out), len(readouts)))
        return out


def grid_readouts(alphas, betas, sids):
    """The order carm-export --grid documents: sid outer, then beta, alpha fastest."""
    return [(a, b, s) for s in sids for b in betas for a in alphas]


def frange(start, stop, step):
    n = int((stop - start) / step + 1e-9) + 1
    return [start + i * step for i in range(n)]


def normalised(P):
    """P scaled so that its depth row's first three entries have unit norm, with the sign
    that makes the largest of them positive: two matrices of one camera then agree entry by
    entry."""
    n = sum(x * x for x in P[2][:3]) ** 0.5
    k = max(range(3), key=lambda c: abs(P[2][c]))
    s = (1.0 if P[2][k] > 0 else -1.0) / n
    return [[x * s for x in row] for row in P]


def rel_diff(P, Q):
    """Largest difference of the normalised matrices, relative to the largest entry of
    the same block: the 3x3 part (px/mm) and the last column (px) have different units."""
    a, b = normalised(P), normalised(Q)
    m3 = max(abs(a[r][c]) for r in range(3) for c in range(3))
    m1 = max(abs(a[r][3]) for r in range(3))
    d3 = max(abs(a[r][c] - b[r][c]) for r in range(3) for c in range(3))
    d1 = max(abs(a[r][3] - b[r][3]) for r in range(3))
    return max(d3 / m3, d1 / m1)


def project(P, X):
    h = [P[r][0] * X[0] + P[r][1] * X[1] + P[r][2] * X[2] + P[r][3] for r in range(3)]
    return h[0] / h[2], h[1] / h[2]


def max_pixel_diff(P, Q, centre, half=100.0):
    """Largest pixel distance between the two projections of a 5x5x5 lattice of side
    2 * half mm around `centre`."""
    steps = [-half, -half / 2, 0.0, half / 2, half]
    worst = 0.0
    for x in steps:
        for y in steps:
            for z in steps:
                X = (centre[0] + x, centre[1] + y, centre[2] + z)
                (u1, v1), (u2, v2) = project(P, X), project(Q, X)
                worst = max(worst, ((u1 - u2) ** 2 + (v1 - v2) ** 2) ** 0.5)
    return worst


def matmul(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(len(B))) for j in range(len(B[0]))]
            for i in range(len(A))]

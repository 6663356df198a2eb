#!/usr/bin/env python3
"""Throughput of carm.Model.eval over arrays (one carm_eval_batch call) against a C loop
over carm_eval on the same read-outs, in the same run (bench/RESULTS.md).

    python bench/python/bench_eval.py --loop BUILD/bin/carm_bench_eval_loop [--n 1000000]

The read-outs are seeded uniform draws over the model's calibrated domain. Prints ns per
read-out for the C loop, carm_eval_batch called from C, and the Python call (best of
--reps each), and the ratios. Exit 1 if Python and C disagree on the sum of P."""
import argparse
import functools
import operator
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

try:
    import carm
except ImportError as e:
    print(f"SKIPPED: carm package not installed ({e}): run tools/setup")
    sys.exit(0)

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loop", required=True, help="the carm_bench_eval_loop executable")
    ap.add_argument("--model", default=str(ROOT / "tests/golden/v1.0/m3_deg4.carm"))
    ap.add_argument("--n", type=int, default=1_000_000, help="read-outs (default 1e6)")
    ap.add_argument("--reps", type=int, default=5, help="repetitions, best taken (default 5)")
    ap.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args()
    if args.n < 1 or args.reps < 1:
        ap.error("--n and --reps must be at least 1")

    model = carm.Model(args.model)
    info = model.info()
    rng = np.random.default_rng(args.seed)
    readouts = np.column_stack([rng.uniform(*info[k], args.n) for k in
                                ("alpha_range_deg", "beta_range_deg", "sid_range_mm")])
    alpha, beta, sid = (np.ascontiguousarray(readouts[:, i]) for i in range(3))

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "readouts.f64")
        readouts.astype(np.float64).tofile(path)
        r = subprocess.run([args.loop, args.model, path, str(args.reps)], capture_output=True,
                           text=True)
    if r.returncode != 0:
        print(f"bench_eval: {args.loop} failed: {r.stderr.strip()}", file=sys.stderr)
        return 1
    c = dict(line.split() for line in r.stdout.splitlines())

    best = float("inf")
    for _ in range(args.reps):
        t0 = time.perf_counter()
        poses = model.eval(alpha, beta, sid)
        best = min(best, time.perf_counter() - t0)
    py_ns = best * 1e9 / args.n
    # summed in the C program's order, so equal to the bit when both evaluated the same
    sum_p = functools.reduce(operator.add, poses.P.ravel().tolist(), 0.0)
    if sum_p != float(c["sum_P"]):
        print(f"bench_eval: sum of P differs: python {sum_p!r}, C {c['sum_P']}", file=sys.stderr)
        return 1
    loop_ns, batch_ns = float(c["c_loop_ns_per_readout"]), float(c["c_batch_ns_per_readout"])
    fresh_ns = float(c["c_loop_fresh_ns_per_readout"])
    print(f"model {pathlib.Path(args.model).name}, {args.n} read-outs, best of {args.reps}")
    print(f"c_loop (carm_eval, outputs copied to arrays)  {loop_ns:8.1f} ns/read-out")
    print(f"c carm_eval_batch                              {batch_ns:8.1f} ns/read-out")
    print(f"c_loop into newly allocated arrays             {fresh_ns:8.1f} ns/read-out")
    print(f"python Model.eval(arrays)                      {py_ns:8.1f} ns/read-out")
    print(f"ratio carm_eval_batch / c_loop  {batch_ns / loop_ns:.2f}")
    print(f"ratio python / c_loop           {py_ns / loop_ns:.2f}")
    print(f"ratio python / c_loop new arrays {py_ns / fresh_ns:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

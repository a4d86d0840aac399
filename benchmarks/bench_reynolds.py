"""Converged JFO solves of a converging-diverging gap, Taichi vs scipy, in one run.

The gap is the demo journal bearing (taichi_lube.demo: eps = 0.6, feed groove, JFO) on
n x n grids. For each grid: time per solve (median of repeats, kernels compiled and
warm-started from nothing), sweeps, node updates per second, the Taichi/scipy time
ratio, the fitted growth exponent of time against node count, and the fraction of this
machine's memory bandwidth (a large numpy copy, measured in the same run) the sweeps reach.

Traffic model of one red-black sweep: each colour pass streams the 8 float64 arrays and
the int32 mask once (cache lines hold both colours) and writes p and g back:
2 * (8*8 + 4) + 2*8 = 152 bytes per node per sweep.

    python benchmarks/bench_reynolds.py [--grids 64,128,256,512] [--scipy-max 256]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from taichi_lube import runtime, solve_reynolds
from taichi_lube.demo import setup

BYTES_PER_NODE_SWEEP = 2 * (8 * 8 + 4) + 2 * 8


def bandwidth_gbs(n_bytes=512 * 2 ** 20, repeats=5):
    a = np.ones(n_bytes // 8)
    b = np.empty_like(a)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t)
    return 2 * n_bytes / best / 1e9     # read + write


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--grids", default="64,128,256,512")
    ap.add_argument("--scipy-max", type=int, default=512)
    ap.add_argument("--tol", type=float, default=1e-8)
    args = ap.parse_args(argv)
    grids = [int(g) for g in args.grids.split(",")]
    cfg = runtime.ensure_init()
    bw = bandwidth_gbs()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Taichi arch={cfg.arch}; numpy copy bandwidth {bw:.1f} GB/s; tol {args.tol:g}")
    print()
    print("| grid | taichi [s] | sweeps | node updates/s | scipy [s] | active-set passes | scipy/taichi | "
          "bandwidth fraction | max abs(dp)/p_max |")
    print("|---|---|---|---|---|---|---|---|---|", flush=True)
    rows = []
    for n in grids:
        th, h, dx, dy, kw, _ = setup(n, n)
        solve_reynolds(h, dx, dy, tol=args.tol, **kw)            # compile / load kernels
        reps = 3 if n <= 256 else 1
        t_ti, s_ti = timed(lambda: solve_reynolds(h, dx, dy, tol=args.tol, **kw), reps)
        t_sp, s_sp = (timed(lambda: solve_reynolds(h, dx, dy, backend="scipy", **kw), 1)
                      if n <= args.scipy_max else (float("nan"), None))
        nodes = n * n
        ups = nodes * s_ti.iterations / t_ti
        frac = ups * BYTES_PER_NODE_SWEEP / 1e9 / bw
        diff = (np.abs(s_ti.p - s_sp.p).max() / s_sp.p.max()) if s_sp is not None else float("nan")
        passes = s_sp.iterations if s_sp is not None else 0
        rows.append((n, t_ti, t_sp))
        print(f"| {n}x{n} | {t_ti:.3f} | {s_ti.iterations} | {ups:.3g} | {t_sp:.3f} | {passes} | "
              f"{t_sp / t_ti:.1f} | {frac:.3f} | {diff:.1e} |", flush=True)
    nodes = np.array([r[0] ** 2 for r in rows], float)
    exp_ti = np.polyfit(np.log(nodes), np.log([r[1] for r in rows]), 1)[0] if len(rows) > 1 else float("nan")
    sp_ok = [r for r in rows if np.isfinite(r[2])]
    exp_sp = (np.polyfit(np.log([r[0] ** 2 for r in sp_ok]), np.log([r[2] for r in sp_ok]), 1)[0]
              if len(sp_ok) > 1 else float("nan"))
    print()
    print(f"growth exponent of time vs node count: taichi {exp_ti:.2f}, scipy {exp_sp:.2f}")


if __name__ == "__main__":
    main()

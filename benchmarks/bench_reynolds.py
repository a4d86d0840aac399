"""Converged JFO solves of a converging-diverging gap: multigrid, single-grid SOR and the
scipy direct path, in one run.

The gap is the demo journal bearing (taichi_lube.demo: eps = 0.6, feed groove, JFO) on
n x (n+1) grids (n round the journal, periodic; n+1 = 2^k + 1 across it, so both axes
coarsen). For each grid: time per solve (median of repeats; kernels compiled first; a cold
start from p = 0, g = 1), V-cycles or sweeps, the work in fine-grid sweep equivalents, the
time ratios, the fitted growth exponent of time against node count, the fraction of this
machine's memory bandwidth (a large numpy copy, measured in the same run) the sweeps reach,
and the largest pressure difference from the single-grid and the direct solutions.

Traffic model of one red-black sweep: each colour pass streams the 8 float64 arrays and
the int32 mask once (cache lines hold both colours) and writes p and g back:
2 * (8*8 + 4) + 2*8 = 152 bytes per node per sweep. Floating-point work of one node update
(kernels._update, counted by hand: control-volume weights 2, aP 5, R0 10, the two Couette
axes 14, the local JFO solution 7, the relaxed update 4): 42 flops. At 0.28 flop/byte the
sweep is bound by memory traffic, not arithmetic, so the bandwidth fraction is the measure. For multigrid the model counts its
sweeps on every level (weighted by node count) and leaves out the grid transfers and
residuals, so its fraction is a lower bound.

    python benchmarks/bench_reynolds.py [--grids 64,128,256,512] [--scipy-max 512] [--sor-max 512]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from taichi_lube import runtime, solve_reynolds
from taichi_lube.film import multigrid
from taichi_lube.demo import setup
from taichi_lube.film.problem import parse_bc

BYTES_PER_NODE_SWEEP = 2 * (8 * 8 + 4) + 2 * 8
FLOPS_PER_NODE_UPDATE = 42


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


def exponent(ns, ts):
    ok = [(n, t) for n, t in zip(ns, ts) if np.isfinite(t)]
    if len(ok) < 2:
        return float("nan")
    return float(np.polyfit(np.log([n for n, _ in ok]), np.log([t for _, t in ok]), 1)[0])


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--grids", default="64,128,256,512")
    ap.add_argument("--scipy-max", type=int, default=512)
    ap.add_argument("--sor-max", type=int, default=512)
    ap.add_argument("--tol", type=float, default=1e-8)
    args = ap.parse_args(argv)
    grids = [int(g) for g in args.grids.split(",")]
    cfg = runtime.ensure_init()
    bw = bandwidth_gbs()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Taichi arch={cfg.arch}; numpy copy bandwidth {bw:.1f} GB/s; tol {args.tol:g}")
    print(f"model of a sweep: {BYTES_PER_NODE_SWEEP} bytes and {FLOPS_PER_NODE_UPDATE} flops per node "
          f"({FLOPS_PER_NODE_UPDATE / BYTES_PER_NODE_SWEEP:.2f} flop/byte)")
    print()
    print("| grid | solver | time [s] | V-cycles / sweeps / passes | fine-sweep equivalents | "
          "node updates/s | bandwidth fraction | scipy / this | SOR / this | max abs(dp)/p_max vs SOR | vs scipy |")
    print("|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
    rows = []
    levels = {}
    for n in grids:
        th, h, dx, dy, kw, _ = setup(n, n + 1)
        nodes = n * (n + 1)
        reps = 3 if n <= 256 else 1

        def run(solver, backend="taichi"):
            return solve_reynolds(h, dx, dy, tol=args.tol, backend=backend, solver=solver, **kw)

        out = {}
        for solver in ("multigrid", "sor"):
            if solver == "sor" and n > args.sor_max:
                continue
            run(solver)                                           # compile / load kernels
            out[solver] = timed(lambda: run(solver), reps)
        if n <= args.scipy_max:
            out["direct"] = timed(lambda: run("auto", "scipy"), 1)
        ref_sor = out.get("sor", (None, None))[1]
        ref_sp = out.get("direct", (None, None))[1]
        t = {k: v[0] for k, v in out.items()}
        for solver, (sec, s) in out.items():
            work = s.sweep_equivalents if solver != "direct" else float("nan")
            ups = nodes * work / sec
            frac = ups * BYTES_PER_NODE_SWEEP / 1e9 / bw
            d_sor = np.abs(s.p - ref_sor.p).max() / ref_sor.p.max() if ref_sor is not None and solver != "sor" else float("nan")
            d_sp = np.abs(s.p - ref_sp.p).max() / ref_sp.p.max() if ref_sp is not None and solver != "direct" else float("nan")
            ratio_sp = t["direct"] / sec if "direct" in t and solver != "direct" else float("nan")
            ratio_sor = t["sor"] / sec if "sor" in t and solver != "sor" else float("nan")
            fmt = lambda v, f: "-" if not np.isfinite(v) else format(v, f)  # noqa: E731
            print(f"| {n}x{n + 1} | {solver} | {sec:.3f} | {s.iterations} | {fmt(work, '.1f')} | "
                  f"{fmt(ups, '.3g')} | {fmt(frac, '.3f')} | {fmt(ratio_sp, '.1f')} | "
                  f"{fmt(ratio_sor, '.1f')} | {fmt(d_sor, '.1e')} | {fmt(d_sp, '.1e')} |", flush=True)
        rows.append((nodes, t.get("multigrid", np.nan), t.get("sor", np.nan), t.get("direct", np.nan)))
        ax, ay = parse_bc(kw["bc"], n, n + 1, dx, dy)
        levels[n] = multigrid.describe(ax, ay)
    ns = [r[0] for r in rows]
    print()
    print(f"growth exponent of time vs node count, {grids[0]} to {grids[-1]}: multigrid "
          f"{exponent(ns, [r[1] for r in rows]):.2f}, SOR {exponent(ns, [r[2] for r in rows]):.2f}, "
          f"scipy {exponent(ns, [r[3] for r in rows]):.2f}")
    for n, text in levels.items():
        print(f"levels of {n}x{n + 1}: {text}")


if __name__ == "__main__":
    main()

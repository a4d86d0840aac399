"""Elasticity costs on the default case (one run, this machine):

1. building the compliance matrices: cold (empty cache folder) and cached;
2. one influence sum d = C x (n = film nodes): numpy BLAS, the dense Taichi kernel, and the
   truncated low-rank form with its rank and spectral error;
3. the coupling inside the cycle: one elastic and one rigid cycle from rest (numerics.max_cycles
   = 1, so they need not be periodic), time per crank-angle step and film solves per step.

    python benchmarks/bench_elastic.py [--set key=value ...]
"""

from __future__ import annotations

import os
import sys
import tempfile
import time

import numpy as np

from taichi_lube import load_config, runtime
from taichi_lube.cli import _setting
from taichi_lube.cycle import Simulation
from taichi_lube.deformation import Elasticity, InfluenceSum
from taichi_lube.film import SkirtGrid


def _best(f, repeat=200):
    f()
    t = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(repeat):
            f()
        t.append((time.perf_counter() - t0) / repeat)
    return min(t)


def main(argv):
    over = dict(_setting(a) for a in argv[argv.index("--set") + 1:]) if "--set" in argv else {}
    case = load_config(**over)
    runtime.ensure_init()
    grid = SkirtGrid.from_case(case)
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["TAICHI_LUBE_CACHE"] = tmp
        t0 = time.perf_counter()
        el = Elasticity.from_case(case, grid, progress=False)
        cold = time.perf_counter() - t0
        t0 = time.perf_counter()
        Elasticity.from_case(case, grid, progress=False)
        warm = time.perf_counter() - t0
    del os.environ["TAICHI_LUBE_CACHE"]
    n = grid.theta.size * grid.y.size
    print(f"grid {grid.theta.size}x{grid.y.size} (n = {n}), layers {case.compliance['layers']}")
    print(f"| compliance build | skirt [s] | barrel [s] | both [s] |\n|---|---|---|---|")
    print(f"| cold | {el.info['skirt']['seconds']:.1f} | {el.info['liner']['seconds']:.1f} | {cold:.1f} |")
    print(f"| cached | - | - | {warm:.3f} |\n")
    C = el.skirt.C
    x = np.random.default_rng(0).uniform(0, 1, n)
    print("| influence sum (skirt) | time [us] | rank | spectral error | max rel. error of C x |\n|---|---|---|---|---|")
    ref = C @ x
    for method, tol in (("numpy", None), ("taichi", None), ("lowrank", 1e-3), ("lowrank", 1e-2)):
        op = InfluenceSum(C, method, lowrank_tol=tol or 1e-3)
        err = np.abs(op(x) - ref).max() / np.abs(ref).max()
        print(f"| {method}{'' if tol is None else f' (tol {tol:g})'} | {1e6 * _best(lambda: op(x)):.1f} | "
              f"{op.rank} | {op.error:.2e} | {err:.2e} |")
    print()
    print("| one cycle from rest | wall [s] | steps | film solves/step | time/step [ms] | film solves of the accepted evaluation |")
    print("|---|---|---|---|---|---|")
    for elastic in (True, False):
        sim = Simulation(load_config(**{**over, "numerics.elastic": elastic, "numerics.max_cycles": 1}),
                         build_progress=False)
        t0 = time.perf_counter()
        res = sim.run()
        wall = time.perf_counter() - t0
        steps = len(res.crank)
        it = res.array("elastic_iters")
        print(f"| {'elastic' if elastic else 'rigid'} | {wall:.1f} | {steps} | {sim.solves / steps:.1f} | "
              f"{1e3 * wall / steps:.1f} | {it.mean() if elastic else 1:.1f} |")


if __name__ == "__main__":
    main(sys.argv[1:])

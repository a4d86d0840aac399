"""Elasticity costs on the default case (one run, this machine):

1. building the compliance matrices: cold (empty cache folder) and cached;
2. one influence sum d = C x (n = film nodes): numpy BLAS, the dense Taichi kernel, and the
   truncated low-rank form with its rank and spectral error;
3. the coupling inside the cycle: one cycle from rest (numerics.max_cycles = 1, so it need not
   be periodic) rigid, elastic, and elastic with the reference paths (finite-difference
   Jacobians at every step; the local-stiffness preconditioner, with its step 0.5): time per
   crank-angle step, film solves per step, and the step's cost in single-grid film solves,
   the reference being one film solve of the rigid cycle timed in the same run.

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
from taichi_lube.engine.cycle import Simulation
from taichi_lube.solid.deformation import Elasticity, InfluenceSum
from taichi_lube.film.skirt import SkirtGrid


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
    print(f"grid {grid.theta.size}x{grid.y.size} (n = {n}), layers {case.compliance.layers}")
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
    # the cost of a step in single-grid film solves: the reference is one film solve of the rigid
    # cycle (the same grid and numerics.reynolds_tol, warm-started), timed inside the same run
    print("| one cycle from rest | wall [s] | steps | film solves/step | time/step [ms] | "
          "single-grid solve equivalents/step | film solves per coupled solve | fresh Jacobians/step |")
    print("|---|---|---|---|---|---|---|---|")
    variants = (("rigid", {"numerics.elastic": False}),
                ("elastic (default)", {}),
                ("elastic, jacobian = fresh", {"numerics.jacobian": "fresh"}),
                ("elastic, local preconditioner", {"numerics.elastic_relax": 0.5, "numerics.preconditioner": "local"}))
    t_solve = None
    for name, settings in variants:
        sim = Simulation(load_config(**{**over, "numerics.max_cycles": 1, **settings}), build_progress=False)
        t0 = time.perf_counter()
        res = sim.run()
        wall = time.perf_counter() - t0
        steps = len(res.crank)
        if t_solve is None:
            t_solve = sim.model.film_seconds / sim.solves
            print(f"(reference: one single-grid film solve of the rigid cycle, {1e3 * t_solve:.2f} ms)")
        it = res.array("elastic_iters")
        print(f"| {name} | {wall:.1f} | {steps} | {sim.solves / steps:.1f} | {1e3 * wall / steps:.1f} | "
              f"{wall / steps / t_solve:.1f} | {it.mean() if settings.get('numerics.elastic', True) else 1:.1f} | "
              f"{sim.stepper.fresh_jacobians / steps:.2f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])

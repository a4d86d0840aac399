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
    # the cost of a step in single-grid film solves: the reference is one film solve of the rigid
    # cycle (the same grid and numerics.reynolds_tol, warm-started), timed inside the same run
    print("| one cycle from rest | wall [s] | steps | film solves/step | time/step [ms] | "
          "single-grid solve equivalents/step | film solves per coupled solve | fresh Jacobians/step |")
    print("|---|---|---|---|---|---|---|---|")
    import taichi_lube.cycle as cycle_mod

    variants = (("rigid", {"numerics.elastic": False}, {}),
                ("elastic (default)", {}, {}),
                ("elastic, jacobian = fresh", {"numerics.jacobian": "fresh"}, {}),
                ("elastic, local preconditioner", {"numerics.elastic_relax": 0.5}, {"PRECONDITIONER": "local"}))
    t_solve = None
    for name, settings, constants in variants:
        saved = {k: getattr(cycle_mod, k) for k in constants}
        for k, v in constants.items():
            setattr(cycle_mod, k, v)
        try:
            sim = Simulation(load_config(**{**over, "numerics.max_cycles": 1, **settings}), build_progress=False)
            film_time = [0.0]
            solve_film, jacobian = sim._solve_film, sim._jacobian
            n_jac = [0]

            def timed_film(*a, **k):
                t = time.perf_counter()
                out = solve_film(*a, **k)
                film_time[0] += time.perf_counter() - t
                return out

            def counted_jacobian(*a):
                n_jac[0] += 1
                return jacobian(*a)

            sim._solve_film, sim._jacobian = timed_film, counted_jacobian
            t0 = time.perf_counter()
            res = sim.run()
            wall = time.perf_counter() - t0
        finally:
            for k, v in saved.items():
                setattr(cycle_mod, k, v)
        steps = len(res.crank)
        if t_solve is None:
            t_solve = film_time[0] / sim.solves
            print(f"(reference: one single-grid film solve of the rigid cycle, {1e3 * t_solve:.2f} ms)")
        it = res.array("elastic_iters")
        print(f"| {name} | {wall:.1f} | {steps} | {sim.solves / steps:.1f} | {1e3 * wall / steps:.1f} | "
              f"{wall / steps / t_solve:.1f} | {it.mean() if settings.get('numerics.elastic', True) else 1:.1f} | "
              f"{n_jac[0] / steps:.2f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])

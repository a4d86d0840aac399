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
    python benchmarks/bench_elastic.py --grids 37x21,73x41,145x81 [--cold]

``--grids``: per film grid, in a fresh process each (``--cold``: with an empty cache folder;
else from the user cache, built there if absent), the build of the built-in compliance (``compliance.fe_grid = "auto"``: the film grid up to 73x41, the FE
model on a subsampled grid above) with its wall time and the process's peak memory, and the
influence sum of the film pressure (C_s + C_c, one operator) per call; then, from the user
cache, the error of the FE model on a grid half as fine, interpolated, against the FE model on
the film grid: max |d - d_ref| / max |d_ref| under a uniform and a patch load.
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


def _cold_build(case, grid):
    """(Elasticity, cold build [s], cached load [s]) in an empty cache folder."""
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["TAICHI_LUBE_CACHE"] = tmp
        t0 = time.perf_counter()
        el = Elasticity.from_case(case, grid, progress=False)
        cold = time.perf_counter() - t0
        t0 = time.perf_counter()
        Elasticity.from_case(case, grid, progress=False)
        warm = time.perf_counter() - t0
    del os.environ["TAICHI_LUBE_CACHE"]
    return el, cold, warm


def grid_row(spec, cold_build):
    """One grid's build (cold: in an empty cache folder) and influence sum (run in a child
    process: its peak memory is its own)."""
    import resource

    from taichi_lube.solid.coupling import Loading

    nt, ny = (int(v) for v in spec.split("x"))
    case = load_config(**{"numerics.grid_theta": nt, "numerics.grid_axial": ny})
    runtime.ensure_init()
    grid = SkirtGrid.from_case(case)
    if cold_build:
        el, cold, _ = _cold_build(case, grid)
    else:
        t0 = time.perf_counter()
        el = Elasticity.from_case(case, grid, progress=False)
        cold = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    op = Loading(el, case.numerics.deformation_load).film_op
    x = np.random.default_rng(0).uniform(0, 1, nt * ny)
    t_sum = _best(lambda: op(x), repeat=20)
    fe = el.info["skirt"]["fe_grid"]
    print(f"| {spec} | {nt * ny} | {fe} | {'cold' if cold_build else 'cached'} | {el.info['skirt']['seconds']:.1f} | "
          f"{el.info['liner']['seconds']:.1f} | {cold:.1f} | {peak / 1e9:.2f} | {op.method} (rank {op.rank}, "
          f"error {op.error:.1e}) | {op.nbytes / 1e6:.1f} | {1e3 * t_sum:.3f} |", flush=True)


def interpolation_error(spec):
    """The FE model on the subsampled grid, interpolated, against the FE model on the film grid
    ``spec`` (both from the user cache: built there if absent)."""
    nt, ny = (int(v) for v in spec.split("x"))
    half = f"{(nt - 1) // 2 + 1}x{(ny - 1) // 2 + 1}"
    out = []
    for fe in ("film", half):
        case = load_config(**{"numerics.grid_theta": nt, "numerics.grid_axial": ny, "compliance.fe_grid": fe})
        grid = SkirtGrid.from_case(case)
        out.append(Elasticity.from_case(case, grid, progress=False))
    TH, Y = np.meshgrid(grid.theta, grid.y, indexing="ij")
    loads = {"uniform": np.ones(nt * ny),
             "patch": np.exp(-((TH.ravel() - 0.3) ** 2 / 0.1 + (Y.ravel() - 0.8 * grid.L) ** 2 / (0.01 * grid.L ** 2)))}
    for part in ("skirt", "barrel"):
        for name, p in loads.items():
            F = p * grid.area.ravel()
            ref, d = getattr(out[0], part)(F), getattr(out[1], part)(F)
            print(f"| {spec} | {half} | {part} | {name} | {np.abs(d - ref).max() / np.abs(ref).max():.2e} |", flush=True)


def main(argv):
    if "--grid-row" in argv:
        return grid_row(argv[argv.index("--grid-row") + 1], "--cold" in argv)
    if "--grids" in argv:
        import subprocess

        specs = argv[argv.index("--grids") + 1].split(",")
        print("| film grid | nodes | FE grid | cache | skirt [s] | barrel [s] | both [s] | peak memory [GB] | "
              "influence sum (C_s + C_c) | its storage [MB] | one sum [ms] |")
        print("|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
        for spec in specs:
            subprocess.run([sys.executable, os.path.abspath(__file__), "--grid-row", spec]
                           + (["--cold"] if "--cold" in argv else []), check=True)
        print("\n| film grid | FE grid | body | load | max rel. error of d against the FE model on the film grid |")
        print("|---|---|---|---|---|", flush=True)
        for spec in specs:
            nt, ny = (int(v) for v in spec.split("x"))
            if nt * ny <= 2993:
                interpolation_error(spec)
        return
    over = dict(_setting(a) for a in argv[argv.index("--set") + 1:]) if "--set" in argv else {}
    case = load_config(**over)
    runtime.ensure_init()
    grid = SkirtGrid.from_case(case)
    el, cold, warm = _cold_build(case, grid)
    n = grid.theta.size * grid.y.size
    print(f"grid {grid.theta.size}x{grid.y.size} (n = {n}), layers {case.compliance.layers}")
    print("| compliance build | skirt [s] | barrel [s] | both [s] |\n|---|---|---|---|")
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

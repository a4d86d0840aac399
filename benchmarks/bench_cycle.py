"""Time one converged default cycle (elastic skirt, Omega = 12 um: mixed lubrication) of the
embedded F8L413 case, or with ``--rigid`` the rigid-skirt calibration (``examples/presets.RIGID``).

Prints the wall time, cycles, steps, Reynolds solves per step and time per solve, and the cost
of a step in single-grid solve equivalents: the wall time per step over the time of one
transient film solve on the same grid at ``numerics.reynolds_tol``, warm-started from the
step before (the last cycle's fields, every 12th step, re-solved after the run). The target
of issue 15 is at most 20.

    python benchmarks/bench_cycle.py [--rigid] [--set key=value ...]
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from taichi_lube import load_config, runtime
from taichi_lube.film import Transient, solve
from taichi_lube.cli import _setting
from taichi_lube.engine.cycle import Simulation


def single_solve_time(sim, res, every=12):
    """Median wall time [s] of one transient film solve of the cycle's own films (module docstring)."""
    f = res.fields
    if not f["h"]:
        raise SystemExit("bench_cycle: the solve equivalents re-solve the last cycle's films; "
                         "output.fields=false keeps none (leave it true)")
    v = res.array("v")
    tol = sim.case.numerics.reynolds_tol
    times = []
    for k in range(1, len(f["h"]), every):
        tr = Transient(sim.dt, f["h"][k - 1], f["g"][k - 1])
        t0 = time.perf_counter()
        solve(sim.model.problem, f["h"][k], (0.0, v[k]), transient=tr, p0=f["p"][k - 1], g0=f["g"][k - 1], tol=tol)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv):
    over = {}
    if "--rigid" in argv:
        sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples"))
        from presets import RIGID

        over.update(RIGID)
    if "--set" in argv:
        over.update(dict(_setting(a) for a in argv[argv.index("--set") + 1:] if a != "--rigid"))
    case = load_config(**over)
    runtime.ensure_init()
    sim = Simulation(case, build_progress=False)
    t0 = time.perf_counter()
    res = sim.run()
    wall = time.perf_counter() - t0
    s = res.summary()
    steps = s["cycles"] * sim.n_steps
    print(f"grid {case.numerics.grid_theta}x{case.numerics.grid_axial}, crank step "
          f"{case.numerics.crank_step:g} deg, {case.numerics.cavitation}, "
          f"{'elastic' if case.numerics.elastic else 'rigid'} skirt")
    t1 = single_solve_time(sim, res)
    print("| wall [s] | cycles | steps | solves/step | time/solve [ms] | time/step [ms] | one solve [ms] "
          "| solve equivalents/step | h_min [um] | P_c,max [MPa] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    print(f"| {wall:.1f} | {s['cycles']} | {steps} | {sim.solves / steps:.2f} | "
          f"{1e3 * wall / sim.solves:.2f} | {1e3 * wall / steps:.1f} | {1e3 * t1:.2f} | "
          f"{wall / steps / t1:.1f} | {s['h_min_um']:.3f} | {s['p_c_max_MPa']:.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])

"""Time one converged default cycle (rigid skirt, no contact) of the embedded F8L413 case.

Prints the wall time, cycles, steps, Reynolds solves per step and time per solve.

    python benchmarks/bench_cycle.py [--set key=value ...]
"""

from __future__ import annotations

import sys
import time

from taichi_lube import load_config, runtime
from taichi_lube.cli import _setting
from taichi_lube.cycle import Simulation


def main(argv):
    over = dict(_setting(a) for a in argv[argv.index("--set") + 1:]) if "--set" in argv else {}
    case = load_config(**over)
    runtime.ensure_init()
    sim = Simulation(case)
    t0 = time.perf_counter()
    res = sim.run()
    wall = time.perf_counter() - t0
    s = res.summary()
    steps = s["cycles"] * sim.n_steps
    print(f"grid {case.numerics['grid_theta']}x{case.numerics['grid_axial']}, crank step "
          f"{case.numerics['crank_step']:g} deg, {case.numerics['cavitation']}")
    print(f"| wall [s] | cycles | steps | solves/step | time/solve [ms] | time/step [ms] | h_min [um] |")
    print(f"|---|---|---|---|---|---|---|")
    print(f"| {wall:.1f} | {s['cycles']} | {steps} | {sim.solves / steps:.2f} | "
          f"{1e3 * wall / sim.solves:.2f} | {1e3 * wall / steps:.1f} | {s['h_min_um']:.3f} |")


if __name__ == "__main__":
    main(sys.argv[1:])

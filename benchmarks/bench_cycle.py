"""Time one converged default cycle (elastic skirt, no contact) of the embedded F8L413 case,
or with ``--rigid`` the rigid-skirt calibration (``examples/presets.RIGID``).

Prints the wall time, cycles, steps, Reynolds solves per step and time per solve.

    python benchmarks/bench_cycle.py [--rigid] [--set key=value ...]
"""

from __future__ import annotations

import os
import sys
import time

from taichi_lube import load_config, runtime
from taichi_lube.cli import _setting
from taichi_lube.engine.cycle import Simulation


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
    print(f"| wall [s] | cycles | steps | solves/step | time/solve [ms] | time/step [ms] | h_min [um] |")
    print(f"|---|---|---|---|---|---|---|")
    print(f"| {wall:.1f} | {s['cycles']} | {steps} | {sim.solves / steps:.2f} | "
          f"{1e3 * wall / sim.solves:.2f} | {1e3 * wall / steps:.1f} | {s['h_min_um']:.3f} |")


if __name__ == "__main__":
    main(sys.argv[1:])

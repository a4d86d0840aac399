"""Time one converged default cycle (elastic skirt, Omega = 12 um: mixed lubrication) of the
embedded F8L413 case, or with ``--rigid`` the rigid-skirt calibration (``examples/presets.RIGID``).

Prints the wall time, cycles, steps, Reynolds solves per step and time per solve, and the cost
of a step in single-grid solve equivalents: the time per step over the time of one transient
film solve on the same grid at ``numerics.reynolds_tol``, warm-started from the step before.
The unit is measured during the run (``UnitProbe``: after every 12th step, that step's film
solved again from the step before's fields, outside the cycle's state), so that it samples the
same machine as the steps: on this shared 2-core machine the speed drifts by tens of percent
within minutes, and a unit timed after the run, in one burst, moved by a factor of 1.9 between
runs of one code. The probe's solves are taken off the run's time. The target of issue 15 is
at most 20.

    python benchmarks/bench_cycle.py [--rigid] [--set key=value ...]
    python benchmarks/bench_cycle.py --grids 37x21,73x41,145x81 [--cold]
    python benchmarks/bench_cycle.py --against TREE [--rounds N] [--set key=value ...]

``--against TREE``: the default case (with any ``--set``) run by this installation and by the
package in the folder TREE (another version: ``git archive REV taichi_lube | tar -x -C TREE``),
each in a fresh process, alternating for ``--rounds`` rounds (default 2), so that both sides
sample the same machine; it prints each run's time to the periodic cycle and answers, and the
answers' largest relative difference from the reference's.

``--grids``: the default case on each film grid, each in a fresh process (``--cold``: with an
empty cache folder, so the compliance build is timed too): the build, the coarse-grid start
(``numerics.start_grid``), the cycles on the grid itself to periodicity, the cost of a step
there in ms and in single-grid solve equivalents, the total wall time to the periodic cycle and
the process's peak memory. The start column lists the levels of the start (145x81: 73x41,
itself started from 37x21) with their cycles, and their time together.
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


class UnitProbe:
    """Observer of a run (``Simulation.run(observer=...)``) that times the unit of the
    equivalents (module docstring): after every ``every``-th step, one transient film solve of
    that step's film in the cycle's own scheme, warm-started from the step before's fields, at
    ``numerics.reynolds_tol``. Its solutions are thrown away, so the run is unchanged."""

    def __init__(self, sim, every=12):
        if not sim.case.output.fields:
            raise SystemExit("bench_cycle: the unit re-solves the cycle's films; output.fields=false keeps "
                             "none (leave it true)")
        self.sim, self.every, self.times = sim, every, []
        self.bdf2 = sim.case.numerics.time_scheme == "bdf2"

    def on_step(self, cycle, n, values, fields):
        f = self.sim.result.fields
        if n % self.every or len(f["h"]) < 3:
            return
        older = (f["h"][-3], f["g"][-3]) if self.bdf2 else ()
        tr = Transient(self.sim.dt, f["h"][-2], f["g"][-2], *older)
        t0 = time.perf_counter()
        solve(self.sim.model.problem, f["h"][-1], (0.0, values["v"]), transient=tr, p0=f["p"][-2], g0=f["g"][-2],
              tol=self.sim.case.numerics.reynolds_tol)
        self.times.append(time.perf_counter() - t0)

    @property
    def spent(self) -> float:
        """Seconds the probe took from the run."""
        return float(np.sum(self.times))

    @property
    def unit(self) -> float:
        """Mean time [s] of one probe solve: the mean, as the step's time is one."""
        return float(np.mean(self.times))

    def spread(self) -> str:
        """The unit's quartiles over the run [ms], to show how steady the machine was."""
        q = 1e3 * np.percentile(self.times, [25, 50, 75])
        return f"{q[0]:.2f} / {q[1]:.2f} / {q[2]:.2f}"


def grid_row(spec, cold):
    import resource
    import tempfile

    nt, ny = (int(v) for v in spec.split("x"))
    tmp = tempfile.mkdtemp() if cold else None
    if tmp:
        os.environ["TAICHI_LUBE_CACHE"] = tmp
    case = load_config(**{"numerics.grid_theta": nt, "numerics.grid_axial": ny})
    runtime.ensure_init()
    t0 = time.perf_counter()
    sim = Simulation(case, build_progress=False)
    build = time.perf_counter() - t0
    probe = UnitProbe(sim)
    t1 = time.perf_counter()
    res = sim.run(observer=probe)
    run = time.perf_counter() - t1 - probe.spent
    s = res.summary()
    start = s["start"] or {}
    t_start = start.get("seconds", 0.0)
    steps = s["cycles"] * sim.n_steps
    step = (run - t_start) / steps
    one = probe.unit
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    levels, lv = [], s["start"]
    while lv:
        levels.append(f"{lv['grid']} ({lv['cycles']} cycles)")
        lv = lv.get("start")
    print(f"| {spec} | {build:.0f} | {' <- '.join(levels) or '-'}{f', {t_start:.0f} s' if levels else ''} | "
          f"{s['cycles']} | {sim.solves / steps:.1f} | {1e3 * step:.0f} | {1e3 * one:.2f} | {step / one:.1f} | "
          f"{build + run:.0f} | {peak / 1e9:.2f} | {s['h_min_um']:.3f} | {s['p_c_max_MPa']:.2f} | {s['E_f_J']:.2f} | "
          f"{'yes' if s['converged'] else 'no'} |", flush=True)
    if tmp:
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)


ANSWERS = ("h_min_um", "E_c_J", "E_h_J", "E_f_J", "p_c_max_MPa")

_ONE_RUN = """
import json, sys, time
from taichi_lube import load_config, runtime
from taichi_lube.cli import _setting
from taichi_lube.engine.cycle import Simulation
case = load_config(**dict(_setting(a) for a in sys.argv[1:]))
runtime.ensure_init()
sim = Simulation(case, build_progress=False)
t0 = time.perf_counter()
res = sim.run()
s = res.summary()
print(json.dumps(dict(s, wall=time.perf_counter() - t0, where=__import__("taichi_lube").__file__)))
"""


def against(tree, rounds, sets):
    """Alternate runs of this installation and of the package under ``tree`` (module docstring)."""
    import json
    import subprocess
    import tempfile

    env_ref = dict(os.environ, PYTHONPATH=os.path.abspath(tree))
    env_new = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    rows, ref = [], None
    print("| code | round | wall [s] | cycles | solves/step | " + " | ".join(ANSWERS) + " | max rel. diff |")
    print("|---|---|---|---|---|" + "---|" * len(ANSWERS) + "---|", flush=True)
    for r in range(1, rounds + 1):
        for name, env in (("reference", env_ref), ("this", env_new)):
            # "python -c" puts its folder first on the path: run this side outside any checkout
            out = subprocess.run([sys.executable, "-c", _ONE_RUN, *sets], env=env, cwd=tree if name == "reference"
                                 else tempfile.gettempdir(), capture_output=True, text=True, check=True)
            s = json.loads(out.stdout.strip().splitlines()[-1])
            if name == "reference" and not s["where"].startswith(os.path.abspath(tree)):
                raise SystemExit(f"bench_cycle: the reference run imported {s['where']}, not {tree}")
            ref = s if ref is None else ref
            diff = max(abs(s[k] - ref[k]) / abs(ref[k]) for k in ANSWERS if ref[k])
            rows.append(s)
            print(f"| {name} | {r} | {s['wall']:.1f} | {s['cycles']} | {s['solves_per_step']:.2f} | "
                  + " | ".join(f"{s[k]:.6g}" for k in ANSWERS) + f" | {diff:.1e} |", flush=True)
    return rows


def main(argv):
    if "--against" in argv:
        sets = argv[argv.index("--set") + 1:] if "--set" in argv else []
        rounds = int(argv[argv.index("--rounds") + 1]) if "--rounds" in argv else 2
        against(argv[argv.index("--against") + 1], rounds, [a for a in sets if not a.startswith("--")])
        return
    if "--grid-row" in argv:
        return grid_row(argv[argv.index("--grid-row") + 1], "--cold" in argv)
    if "--grids" in argv:
        import subprocess

        print("| grid | build [s] | start | cycles | solves/step | ms/step | one solve [ms] | solve equivalents/step "
              "| total [s] | peak memory [GB] | h_min [um] | P_c,max [MPa] | E_f [J] | converged |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
        for spec in argv[argv.index("--grids") + 1].split(","):
            subprocess.run([sys.executable, os.path.abspath(__file__), "--grid-row", spec]
                           + (["--cold"] if "--cold" in argv else []), check=False)
        return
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
    probe = UnitProbe(sim)
    t0 = time.perf_counter()
    res = sim.run(observer=probe)
    wall = time.perf_counter() - t0 - probe.spent
    s = res.summary()
    steps = s["cycles"] * sim.n_steps
    print(f"grid {case.numerics.grid_theta}x{case.numerics.grid_axial}, crank step "
          f"{case.numerics.crank_step:g} deg, {case.numerics.cavitation}, "
          f"{'elastic' if case.numerics.elastic else 'rigid'} skirt")
    t1 = probe.unit
    print("| wall [s] | cycles | steps | solves/step | time/solve [ms] | time/step [ms] | one solve [ms] "
          "| its quartiles [ms] | solve equivalents/step | h_min [um] | P_c,max [MPa] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print(f"| {wall:.1f} | {s['cycles']} | {steps} | {sim.solves / steps:.2f} | "
          f"{1e3 * wall / sim.solves:.2f} | {1e3 * wall / steps:.1f} | {1e3 * t1:.2f} | {probe.spread()} | "
          f"{wall / steps / t1:.1f} | {s['h_min_um']:.3f} | {s['p_c_max_MPa']:.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])

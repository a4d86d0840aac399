"""A new process's first film solve, with the kernels in Taichi's offline cache (issue 37, point 7).

Each row is a fresh ``python`` process that imports taichi_lube, starts Taichi and solves the
cycle's film once: the default skirt's transient JFO film at 400 deg (e_t = -20 um, e_b = -30
um), 37x21, rigid, as ``taichi-lube run`` solves it. The process reports the time to import,
to start Taichi, and the first solve, which compiles its kernels (Taichi turns each kernel's
Python into IR afresh in every process, then finds the compiled kernel in the cache) and then
solves; "second solve" is the same solve again, the solve alone. One warm-up process fills the
cache first. Rows alternate between the default and ``TAICHI_LUBE_KERNEL_SOURCE=full``
(Taichi's own source excerpts for compile errors, which it formats for every AST node), so
that both sides share the machine's state.

    python benchmarks/bench_startup.py [--rounds 3]
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys

CHILD = r"""
import json, time
t0 = time.perf_counter()
import numpy as np
from taichi_lube import load_config, runtime
from taichi_lube.engine.cycle import Simulation
from taichi_lube.film import Transient, solve
t1 = time.perf_counter()
runtime.ensure_init()
t2 = time.perf_counter()
case = load_config(**{"numerics.elastic": False})
sim = Simulation(case, build_progress=False)
v = sim.crank(400.0).v
h = sim.grid.thickness(sim.c, -20e-6, -30e-6)
tr = Transient(sim.dt, h, np.ones_like(h))
t3 = time.perf_counter()
s = solve(sim.model.problem, h, (0.0, v), transient=tr, tol=1e-7)
t4 = time.perf_counter()
solve(sim.model.problem, h, (0.0, v), transient=tr, tol=1e-7)
t5 = time.perf_counter()
print(json.dumps(dict(imports=t1 - t0, start=t2 - t1, first=t4 - t3, second=t5 - t4, p_max=float(s.p.max()))))
"""


def child(source):
    env = dict(os.environ)
    env.pop("TAICHI_LUBE_KERNEL_SOURCE", None)
    if source == "full":
        env["TAICHI_LUBE_KERNEL_SOURCE"] = "full"
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv):
    rounds = int(argv[argv.index("--rounds") + 1]) if "--rounds" in argv else 3
    child("short")
    child("full")                   # the warm-up: both sides' kernels in the cache
    rows = {"short": [], "full": []}
    for _ in range(rounds):
        for side in ("short", "full"):
            rows[side].append(child(side))
    print("| kernel source info | rounds | import [s] | Taichi start [s] | first solve [s] | second solve [ms] | "
          "import to first solve done [s] |")
    print("|---|---|---|---|---|---|---|")
    for side, label in (("short", "file and line (default)"), ("full", "Taichi's excerpts (`TAICHI_LUBE_KERNEL_SOURCE=full`)")):
        r = rows[side]
        med = {k: statistics.median(x[k] for x in r) for k in ("imports", "start", "first", "second")}
        total = statistics.median(x["imports"] + x["start"] + x["first"] for x in r)
        print(f"| {label} | {len(r)} | {med['imports']:.2f} | {med['start']:.2f} | {med['first']:.2f} | "
              f"{1e3 * med['second']:.2f} | {total:.2f} |")
    pm = {side: [x["p_max"] for x in r] for side, r in rows.items()}
    assert len(set(pm["short"] + pm["full"])) == 1, f"the solves differ: {pm}"


if __name__ == "__main__":
    main(sys.argv[1:])

"""The speed-up from 1 to 2 threads (this machine has 2 cores), each in a fresh process:

1. the film solve of the cycle: a transient JFO solve of the default skirt's film (e_t = -20 um,
   e_b = -30 um, the crank at 400 deg's sliding speed), warm-started from the solve at a
   nearby position, on the film grids given (the Taichi kernels' threads,
   ``TAICHI_LUBE_THREADS``), by multigrid, by SOR in one serial launch (what ``auto`` runs up
   to ``film.tolerances.SERIAL_MAX_NODES``) and by SOR with parallel sweeps (on the listed
   terms, the serial solve's iterates);
2. the influence sum of a dense 2993-node compliance (OpenBLAS's threads; the cycle itself runs
   BLAS single-threaded, ``engine.tolerances.BLAS_THREADS``, its sums being small);
3. a Dask sweep of four coarse elastic cases (19x11, 4 deg) on 1 and on 2 worker processes.

    python benchmarks/bench_threads.py [--grids 145x81,289x161]
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np


def film_row(spec):
    from taichi_lube import load_config, runtime
    from taichi_lube.engine.cycle import Simulation
    from taichi_lube.film import Transient, solve

    nt, ny = (int(v) for v in spec.split("x"))
    case = load_config(**{"numerics.grid_theta": nt, "numerics.grid_axial": ny, "numerics.elastic": False})
    runtime.ensure_init()
    sim = Simulation(case, build_progress=False)
    v = sim.crank(400.0).v
    h0 = sim.grid.thickness(sim.c, -19.8e-6, -29.7e-6)
    h1 = sim.grid.thickness(sim.c, -20e-6, -30e-6)
    from taichi_lube.film import tolerances as FT

    SERIAL = FT.SERIAL_MAX_NODES
    out = []
    for solver in ("multigrid", "sor", "sor-parallel"):
        FT.SERIAL_MAX_NODES = 0 if solver == "sor-parallel" else SERIAL
        solver = solver.split("-")[0]
        s0 = solve(sim.model.problem, h0, (0.0, v), transient=Transient(sim.dt, h0, np.ones_like(h0)), tol=1e-7,
                   solver=solver)
        tr = Transient(sim.dt, h0, s0.g)
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            s1 = solve(sim.model.problem, h1, (0.0, v), transient=tr, p0=s0.p, g0=s0.g, tol=1e-7, solver=solver)
            best = min(best, time.perf_counter() - t0)
        out.append((solver, best, s1.iterations))
    FT.SERIAL_MAX_NODES = SERIAL
    print(" ".join(f"{k} {t:.6f} {it}" for k, t, it in out), flush=True)


def blas_row():
    C = np.random.default_rng(0).standard_normal((2993, 2993))
    x = np.ones(2993)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(20):
            C @ x
        best = min(best, (time.perf_counter() - t0) / 20)
    print(f"{best:.6f}", flush=True)


def child(what, threads, *args):
    env = dict(os.environ, TAICHI_LUBE_THREADS=str(threads), OPENBLAS_NUM_THREADS=str(threads),
               OMP_NUM_THREADS=str(threads), TI_SKIP_VERSION_CHECK="ON")
    r = subprocess.run([sys.executable, os.path.abspath(__file__), f"--{what}", *args], env=env, check=True,
                       capture_output=True, text=True)
    return r.stdout.strip().splitlines()[-1].split()


def sweep_time(workers):
    with tempfile.TemporaryDirectory() as tmp:
        sw = os.path.join(tmp, "s.toml")
        with open(sw, "w") as f:
            f.write('[sweep]\n"operating.rpm" = [800, 1000, 1200, 1400]\n"numerics.grid_theta" = [19]\n'
                    '"numerics.grid_axial" = [11]\n"numerics.crank_step" = [4]\n')
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "taichi_lube.cli", "sweep", sw, "--out", os.path.join(tmp, "out"),
                        "--workers", str(workers)], check=True, capture_output=True,
                       env=dict(os.environ, TI_SKIP_VERSION_CHECK="ON"))
        return time.perf_counter() - t0


def main(argv):
    if "--film" in argv:
        return film_row(argv[argv.index("--film") + 1])
    if "--blas" in argv:
        return blas_row()
    grids = argv[argv.index("--grids") + 1].split(",") if "--grids" in argv else ["145x81", "289x161"]
    print("| work | 1 thread | 2 threads | speed-up |\n|---|---|---|---|")
    for spec in grids:
        one, two = child("film", 1, spec), child("film", 2, spec)
        for k, name in ((0, "multigrid"), (3, "sor (one serial launch, the cycle's)"),
                        (6, "sor, parallel sweeps on the listed terms")):
            t1, t2 = float(one[k + 1]), float(two[k + 1])
            print(f"| film solve {spec}, {name} ({one[k + 2]} cycles/sweeps) | {1e3 * t1:.1f} ms | {1e3 * t2:.1f} ms | "
                  f"{t1 / t2:.2f} |", flush=True)
    t1, t2 = float(child("blas", 1)[0]), float(child("blas", 2)[0])
    print(f"| dense influence sum, 2993 nodes | {1e3 * t1:.2f} ms | {1e3 * t2:.2f} ms | {t1 / t2:.2f} |", flush=True)
    w1, w2 = sweep_time(1), sweep_time(2)
    print(f"| Dask sweep, 4 coarse elastic cases | {w1:.1f} s | {w2:.1f} s | {w1 / w2:.2f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])

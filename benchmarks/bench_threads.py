"""The speed-up from 1 to 2 threads (this machine has 2 cores), each in a fresh process:

1. the film solve of the cycle: a transient JFO solve of the default skirt's film (e_t = -20 um,
   e_b = -30 um, the crank at 400 deg's sliding speed), warm-started from the solve at a
   nearby position, on the film grids given (the Taichi kernels' threads,
   ``TAICHI_LUBE_THREADS``), by multigrid, by SOR in one serial launch (what ``auto`` runs up
   to ``film.tolerances.SERIAL_MAX_NODES``) and by SOR with parallel sweeps (on the listed
   terms, the serial solve's iterates);
2. the influence sum of a dense 2993-node compliance (OpenBLAS's threads; the cycle itself runs
   BLAS single-threaded, ``engine.tolerances.BLAS_THREADS``, its sums being small);
3. a Dask sweep of four coarse elastic cases (19x11, 4 deg) on 1 and on 2 worker processes;
4. (``--smoother 512``) what the second core gives the red-black smoother on an n x (n+1)
   journal film and the multigrid on the n x n cosine JFO film, with two controls timed in
   the same processes: arithmetic alone (a Taichi kernel that touches no memory), which shows
   whether the run had both cores, and a Taichi copy of two 256 MB arrays, which shows what the
   second core adds to memory-bound work. A sweep's time scatters between launches here by up
   to 1.6x even on one thread: each is timed many times and reported as the fastest time (what
   the code does with both cores) and the median.

    python benchmarks/bench_threads.py [--grids 145x81,289x161]
    python benchmarks/bench_threads.py --smoother 512,1024 [--rounds 3]
"""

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


def _min_median(fn, reps):
    import taichi as ti

    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ti.sync()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times))


def _controls():
    """(arithmetic kernel [s], Taichi copy [GB/s]) each as (fastest, median)."""
    import taichi as ti

    from taichi_lube import runtime

    runtime.ensure_init()
    f64 = ti.types.ndarray(dtype=ti.f64, ndim=1)

    @ti.kernel
    def arithmetic(out: f64, n: ti.i32):
        for q in range(64 * 512):          # 64 tasks of Taichi's 512 iterations
            x = 1.0 + q * 1e-9
            for _ in range(n):
                x = x * 0.999999 + 1e-7 / x
            out[q] = x

    @ti.kernel
    def copy(a: f64, b: f64):
        for q in range(a.shape[0]):
            b[q] = a[q]

    out = ti.ndarray(ti.f64, 64 * 512)
    arithmetic(out, 10)
    t_ar = _min_median(lambda: arithmetic(out, 1000), 9)
    a, b = ti.ndarray(ti.f64, 2 ** 25), ti.ndarray(ti.f64, 2 ** 25)
    copy(a, b)
    t_cp = _min_median(lambda: copy(a, b), 9)
    gbs = tuple(2 * 8 * 2 ** 25 / t / 1e9 for t in t_cp)
    return t_ar, (gbs[0], gbs[1])


def smoother_row(n):
    """One process's times (fastest, median) for ``--smoother``: the controls, the streamed
    sweep in one block per thread and in the default's (``multigrid.stream_blocks``), the sweep
    on the listed terms (2 sweeps a launch, per sweep), and a whole multigrid solve of the
    cosine film to 1e-8."""
    import bench_reynolds as B

    from taichi_lube import runtime
    from taichi_lube.film import kernels, multigrid, solve
    from taichi_lube.film.balance import film_pack

    threads = runtime.cpu_threads()
    t_ar, gbs = _controls()
    d, p, g = B.smoother_state(n)
    nodes = n * (n + 1)
    reps = max(20, int(2e8 / nodes))
    rows = []
    for blocks in (threads, multigrid.stream_blocks(n)):
        a = (film_pack(d, p, g), int(d.x.periodic), int(d.y.periodic), d.mode, 1.0, np.zeros_like(p))
        sweeps = kernels.Sweeps(2, False, True)
        kernels.reynolds_smooth(*a, sweeps, blocks)
        rows.append(tuple(t / 2 for t in _min_median(lambda: kernels.reynolds_smooth(*a, sweeps, blocks), reps)))
    S, nb = np.zeros((nodes, 11)), np.zeros((nodes, 6), np.int32)
    f = film_pack(d, p, g)
    n_red, n_all = kernels.list_terms(f, int(d.x.periodic), int(d.y.periodic), S, nb)
    kernels.listed_smooth(f, d.mode, 1.0, S, nb, n_red, n_all, 2)
    rows.append(tuple(t / 2 for t in _min_median(lambda: kernels.listed_smooth(f, d.mode, 1.0, S, nb, n_red,
                                                                                n_all, 2), reps)))
    pb, hc, U = B._cosine(n)
    solve(pb, hc, U, tol=1e-8, solver="multigrid", max_iter=2, raise_on_failure=False)     # compiles
    rows.append(_min_median(lambda: solve(pb, hc, U, tol=1e-8, solver="multigrid", max_iter=300), 5))
    print(" ".join(f"{a:.6g} {b:.6g}" for a, b in (t_ar, gbs, *rows)), flush=True)


SMOOTHER_ROWS = ("arithmetic alone (control) [ms]", "Taichi copy, 2 x 256 MB (control) [GB/s]",
                 "streamed sweep, one block a thread [ms/sweep]",
                 "streamed sweep, the default's blocks (stream_blocks: eight a thread, one on one) [ms/sweep]",
                 "sweep on the listed terms [ms/sweep]", "multigrid solve, cosine JFO film {n}x{n} [ms]")


def smoother_table(sizes, rounds):
    import bench_reynolds as B

    print("| work | grid | 1 thread, fastest (median) | 2 threads, fastest (median) | speed-up, fastest | "
          "speed-up, medians |\n|---|---|---|---|---|---|")
    fractions = []
    for n in sizes:
        nodes = n * (n + 1)
        got = {1: [], 2: []}
        for _ in range(rounds):
            for threads in (1, 2):
                got[threads].append([float(v) for v in child("smoother", threads, str(n))])
        best = {}
        for k, name in enumerate(SMOOTHER_ROWS):
            rate = k == 1                        # GB/s: larger is faster
            fastest = max if rate else min
            # over the rounds: the fastest of the fastest, the median of the medians
            one, two = ((fastest(r[2 * k] for r in got[t]), float(np.median([r[2 * k + 1] for r in got[t]])))
                        for t in (1, 2))
            best[1, k], best[2, k] = one[0], two[0]
            scale = 1.0 if rate else 1e3
            up = [(b / a) if rate else (a / b) for a, b in zip(one, two)]
            grid = "-" if k < 2 else f"{n}x{n}" if k == 5 else f"{n}x{n + 1}"
            print(f"| {name.format(n=n)} | {grid} | {scale * one[0]:.3g} "
                  f"({scale * one[1]:.3g}) | {scale * two[0]:.3g} ({scale * two[1]:.3g}) | {up[0]:.2f} | "
                  f"{up[1]:.2f} |", flush=True)
        parts = []
        for k, name, per_node in ((3, "streamed", B.BYTES_PER_NODE_SWEEP), (4, "listed", B.LISTED_BYTES_PER_NODE)):
            gbs = nodes * per_node / best[2, k] / 1e9
            parts.append(f"{name} {gbs:.3g} GB/s ({gbs / best[2, 1]:.2f} of the 2-thread copy, "
                         f"{gbs / best[1, 1]:.2f} of the 1-thread copy)")
        fractions.append(f"{n}x{n + 1}: " + "; ".join(parts))
    print(f"\nThe fastest 2-thread sweeps' memory traffic (bytes a node: streamed {B.BYTES_PER_NODE_SWEEP}, "
          f"listed {B.LISTED_BYTES_PER_NODE}) against the fastest copies:")
    for line in fractions:
        print("- " + line)


def child(what, threads, *args):
    env = dict(os.environ, TAICHI_LUBE_THREADS=str(threads), OPENBLAS_NUM_THREADS=str(threads),
               OMP_NUM_THREADS=str(threads), TI_SKIP_VERSION_CHECK="ON")
    extra = ["--child"] if what == "smoother" else []
    r = subprocess.run([sys.executable, os.path.abspath(__file__), f"--{what}", *args, *extra], env=env, check=True,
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
    if "--smoother" in argv:
        if argv.index("--smoother") + 1 >= len(argv):
            raise SystemExit("bench_threads: --smoother needs the grid sizes, e.g. --smoother 512,1024")
        value = argv[argv.index("--smoother") + 1]
        if "--child" in argv:
            return smoother_row(int(value))
        rounds = int(argv[argv.index("--rounds") + 1]) if "--rounds" in argv else 2
        return smoother_table([int(v) for v in value.split(",")], rounds)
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

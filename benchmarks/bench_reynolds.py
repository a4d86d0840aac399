"""Converged JFO solves of a converging-diverging gap: multigrid, single-grid SOR and the
scipy direct path, in one run.

The gap is the demo journal bearing (taichi_lube.demo: eps = 0.6, feed groove, JFO) on
n x (n+1) grids (n round the journal, periodic; n+1 = 2^k + 1 across it, so both axes
coarsen). For each grid: time per solve (median of repeats; kernels compiled first; a cold
start from p = 0, g = 1), V-cycles or sweeps, the work in fine-grid sweep equivalents, the
time ratios, the fitted growth exponent of time against node count, the fraction of this
machine's memory bandwidth (a large numpy copy, measured in the same run) the sweeps reach,
and the largest pressure difference from the single-grid and the direct solutions.

Traffic model of one red-black sweep: the streamed sweep (kernels._streamed: red row i, then
black row i - 1 while its data is in cache) reads the 8 float64 arrays and the int32 mask once
and writes p and g back: 8*8 + 4 + 2*8 = 84 bytes per node per sweep, the least any sweep can
move. (The two-pass sweep before it read everything once per colour, 152 bytes; its fractions
in older tables were computed with 152.) Floating-point work of one node update
(kernels._update, counted by hand: control-volume weights 2, aP 5, R0 10, the two Couette
axes 14, the local JFO solution 7, the relaxed update 4): 42 flops. At 0.5 flop/byte the
sweep would be bound by memory traffic, not arithmetic, so the bandwidth fraction is the measure.
The sweep on the listed terms (kernels.listed_smooth: SOR above the serial range, multigrid's
finest level) reads each node's 11 terms and 6 indices instead of forming them, and p and g in
each colour's pass: LISTED_BYTES_PER_NODE, 160, for 11 flops of terms. For multigrid the model counts its
sweeps on every level (weighted by node count) and leaves out the grid transfers and
residuals, so its fraction is a lower bound.

Two more families, each against the host (scipy) path in the same run:
- ``--square``: n x n grids, every edge at ambient pressure (the journal's gap and groove), on
  sizes that do not halve (100, 200, 384, 512): the default solve (``solver="auto"``), its
  V-cycles or sweeps and work, the growth exponent of its time from 128x128 to 512x512;
- the pockets family (``--no-pockets`` leaves it out): films with steps and pockets (1-D strips of 400 to 2000 nodes and a 400x33
  slider), at depth ratios 2 to 10: the default solve against the host path.
- ``--linear``: the linear models (no cavitation, half-Sommerfeld) on a cosine film, n x n,
  every edge ambient, from a cold start: the default solve against each of the project's own
  paths (SOR, multigrid, the direct sparse solve), the median of 3 each.

- ``--films``: only the three films of issue 37's multigrid target, n x n (n from 64 to 1024,
  the even sizes through non-nested transfers, the 2^k + 1 ones nested): the cosine film under
  JFO with a 45% cavity, the skirt-like film at the paper's waviness (phi_y near 0 beside the
  narrowest gap: anisotropic) and the demo journal with its feed groove (n x (n+1)); multigrid's
  V-cycles to tol 1e-8 and time, the default solve's pick and time, SOR's sweeps and time up to
  257 a side (FILMS_SOR_MAX), the host path's time up to 513 a side, and the default's time
  over the fastest of the others (``--films-only cosine,journal`` leaves the skirt's slow rows out).
- ``--ross 32,64,128``: only a finite journal bearing (half-Sommerfeld, L/D = 1) against ROSS's
  ``FluidFlow`` (``ross-rotordynamics``, the ``bench`` extra) on the same nodes: times and load
  errors (ROSS assembles a dense matrix: up to ROSS_MAX_NODES).
- ``--faces``: only the accuracy of the two face rules (``face_thickness``, docs/model.md): a
  journal at eps = 0.8 (``JournalBearing``, L/D = 1), n x n from 16 to 256, half-Sommerfeld and
  JFO, each rule's Sommerfeld number against Richardson's estimate from the two finest grids,
  and the time of each solve.

    python benchmarks/bench_reynolds.py --films [--films-max 1025]
    python benchmarks/bench_reynolds.py --faces
    python benchmarks/bench_reynolds.py --ross 32,64,128,256
    python benchmarks/bench_reynolds.py [--grids 64,128,256,512] [--scipy-max 512] [--sor-max 512]
                                        [--square 64,100,128,200,256,384,512] [--no-pockets]
                                        [--skip-journal] [--linear 32,64,128,256]
"""


import argparse
import os
import platform
import time

import numpy as np

from taichi_lube import runtime, solve_reynolds
from taichi_lube.film import multigrid
from taichi_lube.demo import setup
from taichi_lube.film.problem import parse_bc

import taichi as ti  # noqa: E402  (after taichi_lube, which sets Taichi's environment)

BYTES_PER_NODE_SWEEP = 8 * 8 + 4 + 2 * 8
FLOPS_PER_NODE_UPDATE = 42


def bandwidth_gbs(n_bytes=512 * 2 ** 20, repeats=5):
    a = np.ones(n_bytes // 8)
    b = np.empty_like(a)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t)
    return 2 * n_bytes / best / 1e9     # read + write


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), out


def exponent(ns, ts):
    ok = [(n, t) for n, t in zip(ns, ts) if np.isfinite(t)]
    if len(ok) < 2:
        return float("nan")
    return float(np.polyfit(np.log([n for n, _ in ok]), np.log([t for _, t in ok]), 1)[0])


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--grids", default="64,128,256,512")
    ap.add_argument("--scipy-max", type=int, default=512)
    ap.add_argument("--sor-max", type=int, default=512)
    ap.add_argument("--tol", type=float, default=1e-8)
    ap.add_argument("--square", default="64,100,128,200,256,384,512")
    ap.add_argument("--no-pockets", dest="pockets", action="store_false",
                    help="leave out the steps-and-pockets family")
    ap.add_argument("--skip-journal", action="store_true")
    ap.add_argument("--linear", default="", help="sizes of the linear-model table (e.g. 32,64,128,256)")
    ap.add_argument("--faces", action="store_true", help="only the face rules' accuracy on a journal")
    ap.add_argument("--films", action="store_true", help="only the multigrid target's three films")
    ap.add_argument("--ross", default="", help="only the journal against ROSS's FluidFlow at these n (e.g. 32,64,128)")
    ap.add_argument("--films-max", type=int, default=1025, help="largest n of --films")
    ap.add_argument("--films-only", default="cosine,skirt,journal", help="which of --films' films")
    args = ap.parse_args(argv)
    if args.faces:
        return face_rules()
    if args.ross:
        return ross_journal([int(n) for n in args.ross.split(",")])
    if args.films:
        return films(args.films_max, args.films_only.split(","), sor_max=min(args.sor_max, FILMS_SOR_MAX))
    grids = [int(g) for g in args.grids.split(",")]
    cfg = runtime.ensure_init()
    bw = bandwidth_gbs()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Taichi arch={cfg.arch}; numpy copy bandwidth {bw:.1f} GB/s; tol {args.tol:g}")
    print(f"model of a sweep: {BYTES_PER_NODE_SWEEP} bytes and {FLOPS_PER_NODE_UPDATE} flops per node "
          f"({FLOPS_PER_NODE_UPDATE / BYTES_PER_NODE_SWEEP:.2f} flop/byte)")
    print()
    smoother(grids, bw)
    if not args.skip_journal:
        journal(args, grids, bw)
    if args.square:
        square(args, [int(g) for g in args.square.split(",")], bw)
    if args.pockets:
        pockets(args)
    if args.linear:
        linear(args, [int(g) for g in args.linear.split(",")])


def _cosine(n):
    from taichi_lube.film import FilmProblem

    x = np.linspace(0.0, 2 * np.pi, n)[:, None]
    h = np.repeat(50e-6 * (1 + 0.6 * np.cos(x)), n, axis=1)
    pb = FilmProblem.build((n, n), 2 * np.pi * 0.025 / (n - 1), 0.025 / (n - 1), mu=0.02, cavitation="jfo",
                           bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0})
    return pb, h, (10.0, 0.0)


def _skirt(n):
    """Half a skirt's circumference (symmetry edges) by its height (ambient edges), the gap
    0.2 um above the waviness at the thrust line and barrelled along the height, the paper's
    waviness factors (12 um), the piston sliding down at 10 m/s."""
    from taichi_lube.film import FilmProblem
    from taichi_lube.film.flow_factors import PaperWaviness

    R, L = 0.0413, 0.05
    th = np.linspace(0.0, np.pi, n)[:, None]
    y = np.linspace(0.0, L, n)[None, :]
    h = 12.2e-6 + 10e-6 * (1 - np.cos(th)) + 3e-6 * ((y - 0.5 * L) / (0.5 * L)) ** 2
    pb = FilmProblem.build((n, n), R * np.pi / (n - 1), L / (n - 1), mu=0.01, cavitation="jfo",
                           bc={"x-": "symmetry", "x+": "symmetry", "y-": 0.0, "y+": 0.0},
                           flow_factors=PaperWaviness(12e-6))
    return pb, h, (0.0, -10.0)


def _journal(n):
    from taichi_lube.film.problem import one_call

    _, h, dx, dy, kw, _ = setup(n, n + 1)
    kw = dict(kw)
    U = kw.pop("U")
    pb, _, _ = one_call(h, dx, dy, kw.pop("mu"), kw.pop("bc"), kw)
    return pb, h, U


FILMS_SOR_MAX = 257
"""SOR's column of ``--films`` stops here: above it SOR takes minutes a solve (thousands of sweeps)."""


def films(n_max, which=("cosine", "skirt", "journal"), sizes=(64, 65, 128, 129, 256, 257, 512, 513, 1024, 1025),
          max_cycles=300, host_max=513, sor_max=FILMS_SOR_MAX):
    """Multigrid's V-cycles and time on the three films (``which``), the default solve's, SOR's
    up to ``sor_max`` a side and the host path's (the smoothing Newton's sparse direct steps) up
    to ``host_max``: issue 37's point 3, the default against each of the project's own paths."""
    from taichi_lube.film import solve

    print("| film | grid | cavity | V-cycles | multigrid [s] | sor sweeps | sor [s] | default | default [s] | "
          "host [s] | host / default | default / best |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
    for key, name, make in (("cosine", "cosine, JFO", _cosine), ("skirt", "skirt, paper waviness", _skirt),
                            ("journal", "journal, feed groove", _journal)):
        if key not in which:
            continue
        for n in sizes:
            if n > n_max:
                continue
            if name.startswith("journal") and n % 2:       # the journal's n is round it (periodic): even
                continue
            pb, h, U = make(n)
            solve(pb, h, U, tol=1e-8, solver="multigrid", max_iter=2, raise_on_failure=False)   # compiles
            t0 = time.perf_counter()
            mg = solve(pb, h, U, tol=1e-8, solver="multigrid", max_iter=max_cycles, raise_on_failure=False)
            t_mg = time.perf_counter() - t0
            t0 = time.perf_counter()
            de = solve(pb, h, U, tol=1e-8, raise_on_failure=False)
            t_de = time.perf_counter() - t0
            paths = {"multigrid": t_mg if mg.converged else np.inf}
            sor = "- | -"
            if n <= sor_max:
                t0 = time.perf_counter()
                so = solve(pb, h, U, tol=1e-8, solver="sor", raise_on_failure=False)
                paths["sor"] = time.perf_counter() - t0 if so.converged else np.inf
                sor = f"{so.iterations} | {paths['sor']:.2f}" if so.converged else f">{so.iterations} | -"
            host = "- | -"
            if n <= host_max:
                t0 = time.perf_counter()
                solve(pb, h, U, tol=1e-8, solver="newton")
                paths["host"] = time.perf_counter() - t0
                host = f"{paths['host']:.2f} | {paths['host'] / t_de:.1f}"
            cyc = f"{mg.iterations}" if mg.converged else f">{max_cycles} (res {mg.residual:.0e})"
            print(f"| {name} | {h.shape[0]}x{h.shape[1]} | {float((mg.g < 1).mean()):.0%} | {cyc} | {t_mg:.2f} | "
                  f"{sor} | {de.solver} | {t_de:.2f} | {host} | {t_de / min(paths.values()):.2f} |", flush=True)


def face_rules(sizes=(16, 32, 64, 128, 256), eps=0.8):
    """Each face rule's Sommerfeld number at ``eps`` on n x n grids, against Richardson's
    estimate of its limit from the two finest (second order), and each solve's time."""
    from taichi_lube import JournalBearing

    geo = dict(radius="25 mm", length="50 mm", clearance="50 um", viscosity="20 mPa s", speed="3000 rpm")
    print(f"journal, L/D = 1, eps = {eps}: Sommerfeld number and its error against each rule's limit")
    for cav in ("half-sommerfeld", "jfo"):
        for face in ("mean", "interpolated"):
            S, t = [], []
            for n in sizes:
                b = JournalBearing(grid=(n, n), cavitation=cav, face_thickness=face, **geo)
                b.at(eps, coefficients=False)                              # compiles, first solve
                t0 = time.perf_counter()
                S.append(b.at(eps, coefficients=False).sommerfeld)
                t.append(time.perf_counter() - t0)
            ref = S[-1] + (S[-1] - S[-2]) / 3.0
            cells = "  ".join(f"{n}: {s:.6f} ({100 * (s / ref - 1):+.2f}%, {1e3 * dt:.0f} ms)"
                              for n, s, dt in zip(sizes, S, t))
            print(f"{cav:16s} {face:12s} limit {ref:.6f}  {cells}", flush=True)


def linear(args, sizes):
    """The linear models from a cold start: the default solve against each path."""
    from taichi_lube.film import FilmProblem, solve

    paths = (("default", {}), ("sor", {"solver": "sor"}), ("multigrid", {"solver": "multigrid"}),
             ("direct", {"solver": "newton"}))
    print("\n**Linear models, cosine film n x n** (cold starts, median of 3, ms; the default's pick in brackets)\n")
    print("| model | grid | " + " | ".join(k for k, _ in paths) + " | default / best | max abs(dp)/p_max |")
    print("|---|---|" + "---|" * len(paths) + "---|---|", flush=True)
    for cav in ("none", "half-sommerfeld"):
        for n in sizes:
            x = np.linspace(0.0, 2 * np.pi, n)[:, None]
            h = np.repeat(50e-6 * (1 + 0.6 * np.cos(x)), n, axis=1)
            pb = FilmProblem.build((n, n), 2 * np.pi * 0.025 / (n - 1), 0.025 / (n - 1), mu=0.02, cavitation=cav,
                                   bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0})
            times, sols = {}, {}
            for name, kw in paths:
                if name == "sor" and n > args.sor_max:
                    continue
                try:
                    solve(pb, h, (10.0, 0.0), tol=args.tol, **kw)
                except ValueError:          # a grid multigrid cannot coarsen
                    continue
                times[name], sols[name] = timed(lambda: solve(pb, h, (10.0, 0.0), tol=args.tol, **kw), 3)
            best = min(v for k, v in times.items() if k != "default")
            ref = sols["direct"].p
            dp = max(np.abs(s.p - ref).max() for s in sols.values()) / ref.max()
            cells = " | ".join(f"{1e3 * times[k]:.1f}" if k in times else "-" for k, _ in paths)
            print(f"| {cav} | {n}x{n} | {cells} ({sols['default'].solver}) | {times['default'] / best:.2f} | "
                  f"{dp:.1e} |", flush=True)


ROSS_MAX_NODES = 20_000
"""ROSS's FluidFlow assembles its system as a dense matrix, (nodes)^2 doubles: 2.2 GB at 129 x 129,
34 GB at 257 x 257, so its column stops here."""


def ross_journal(sizes=(32, 64, 128), eps=0.6, ref_n=512):
    """A finite journal bearing (L/D = 1, both ends ambient, no feed line; half-Sommerfeld: the
    linear film's pressure clipped at 0) by ROSS's ``FluidFlow`` (``ross-rotordynamics``, the
    ``bench`` extra) and by ``JournalBearing`` on the same nodes (n round the journal, n + 1
    across; ROSS repeats the first angle at 2 pi, so its ``ntheta`` is n + 1): the time from
    the bearing's description to its pressure field and load (the second call, each warm), and
    each load's error against this project's own ``ref_n`` x (``ref_n`` + 1) solve."""
    try:
        from ross.bearings.fluid_flow import FluidFlow
    except ImportError:
        print("ROSS's journal: ross-rotordynamics is not installed (pip install '.[bench]')")
        return
    from taichi_lube import JournalBearing

    R, L, c, mu, rpm = 0.025, 0.05, 50e-6, 0.02, 3000.0
    geo = dict(radius=R, length=L, clearance=c, viscosity=mu, speed=rpm, supply_pressure=None,
               cavitation="half-sommerfeld")
    ref = JournalBearing(grid=(ref_n, ref_n + 1), **geo).at(eps, coefficients=False).load

    def ross(n):
        ff = FluidFlow(n + 1, n + 1, L, rpm * np.pi / 30.0, 0.0, 0.0, R, R + c, mu, 860.0,
                       attitude_angle=0.0, eccentricity=eps * c, immediately_calculate_pressure_matrix_numerically=False)
        P = ff.calculate_pressure_matrix_numerical()[:, :-1]          # (nz, ntheta): the repeated angle off
        w = np.full(n + 1, ff.dz)
        w[[0, -1]] *= 0.5
        gam = ff.gama[0, :-1]
        return float(np.hypot(*(R * ff.dtheta * (w @ P) @ np.column_stack([np.cos(gam), np.sin(gam)]))))

    print(f"**ROSS's FluidFlow and JournalBearing**, half-Sommerfeld, L/D = 1, eps = {eps:g}; load error "
          f"against JournalBearing on {ref_n}x{ref_n + 1} ({ref:.6g} N)\n")
    print("| grid | ROSS [s] | its load error | this, mean faces [s] | its load error | this, interpolated "
          "faces [s] | its load error | ROSS / this (interpolated) |")
    print("|---|---|---|---|---|---|---|---|", flush=True)
    for n in sizes:
        cells = []
        t_ross = None
        if (n + 1) ** 2 <= ROSS_MAX_NODES:
            t0 = time.perf_counter()
            W = ross(n)
            t_ross = time.perf_counter() - t0
            cells.append(f"{t_ross:.3f} | {100 * (W / ref - 1):+.2f}%")
        else:
            cells.append(f"- ({8 * (n + 1) ** 4 / 1e9:.0f} GB dense) | -")
        for face in ("mean", "interpolated"):
            b = JournalBearing(grid=(n, n + 1), face_thickness=face, **geo)
            b.at(eps, coefficients=False)                                   # compiles
            t, pt = timed(lambda: b.at(eps, coefficients=False), 3)
            cells.append(f"{t:.3f} | {100 * (pt.load / ref - 1):+.2f}%")
        ratio = f"{t_ross / t:.1f}" if t_ross is not None else "-"
        print(f"| {n}x{n + 1} | " + " | ".join(cells) + f" | {ratio} |", flush=True)
    print()


LISTED_BYTES_PER_NODE = 11 * 8 + 6 * 4 + 2 * 2 * 8 + 2 * 8
"""Traffic of one sweep on the listed terms (kernels.listed_smooth): the node's 11 terms and 6
indices once, p and g of every node read in each colour's pass, its own p and g written."""


FLOOR_BYTES_PER_NODE = 5 * 8
"""Traffic of the floor sweep (``floor_sweep``): five float64 arrays read, p written back."""


_F64_2D = ti.types.ndarray(dtype=ti.f64, ndim=2)


@ti.kernel
def floor_sweep(p: _F64_2D, kx: _F64_2D, ky: _F64_2D, s: _F64_2D, aP: _F64_2D):
    """The simplest sweep of the same shape, a reference for what Taichi's CPU code reaches on
    this machine: red-black Gauss-Seidel of a five-point stencil with variable coefficients,
    ``p = (kx_w p_w + kx_e p_e + ky_s p_s + ky_n p_n + s) / aP`` on the interior, each colour a
    parallel loop, no cavitation, no Couette terms, no edge cases (9 flops a node against 42)."""
    nx, ny = p.shape[0] - 1, p.shape[1] - 1
    for colour in ti.static(range(2)):
        for i, jj in ti.ndrange((1, nx - 1), (ny - 1) // 2):
            j = 2 * jj + 1 - (i + colour) % 2
            if 1 <= j < ny - 1:
                p[i, j] = (kx[i, j] * p[i - 1, j] + kx[i + 1, j] * p[i + 1, j] + ky[i, j] * p[i, j - 1]
                           + ky[i, j + 1] * p[i, j + 1] + s[i, j]) / aP[i, j]


SPLIT_BYTES_PER_NODE = 6 * 8 + 8 + 8
"""Traffic of the floor sweep with the colours apart (``split_floor_sweep``): six float64
terms of the node read, the other colour's row read once, its own value written."""


@ti.func
def _colour_pass(a: ti.template(), b: ti.template(), W: ti.template(), E: ti.template(), S: ti.template(),
                 N: ti.template(), f: ti.template(), aP: ti.template(), colour: ti.i32, ny: ti.i32):
    """One colour of ``split_floor_sweep``: rows in parallel, each row's nodes a contiguous
    inner loop over the colour's own array (node (i, k) is column j = 2 k + off, off = (i + 1 +
    colour) % 2 of the full grid); the other colour ``b`` holds the vertical neighbours at
    (i -+ 1, k) and the row's at k - 1 + off and k + off."""
    for i in range(1, a.shape[0] - 2):      # floor_sweep's rows
        off = (i + 1 + colour) % 2
        for k in range(1 - off, (ny - off + 1) // 2):
            a[i, k] = (W[i, k] * b[i - 1, k] + E[i, k] * b[i + 1, k] + S[i, k] * b[i, k - 1 + off]
                       + N[i, k] * b[i, k + off] + f[i, k]) / aP[i, k]


@ti.kernel
def split_floor_sweep(r: _F64_2D, b: _F64_2D, rW: _F64_2D, rE: _F64_2D, rS: _F64_2D, rN: _F64_2D, rs: _F64_2D,
                      raP: _F64_2D, bW: _F64_2D, bE: _F64_2D, bS: _F64_2D, bN: _F64_2D, bs: _F64_2D, baP: _F64_2D,
                      ny: ti.i32):
    """``floor_sweep`` with the two colours in arrays of their own (its iterate to round-off,
    checked where it is timed): each colour's inner loop is contiguous, where the one-array
    sweep strides by two."""
    _colour_pass(r, b, rW, rE, rS, rN, rs, raP, 0, ny)
    _colour_pass(b, r, bW, bE, bS, bN, bs, baP, 1, ny)


def split_arrays(p, kx, ky, s, aP):
    """The arrays of ``split_floor_sweep`` from those of ``floor_sweep`` (numpy, shape (nx + 1,
    ny + 1) with ny + 1 even): each colour's p, then its W, E, S, N, s, aP terms."""
    nx1, m = p.shape
    i = np.arange(nx1)[:, None]
    out = []
    for colour in (0, 1):
        j = 2 * np.arange(m // 2)[None, :] + (i + 1 + colour) % 2
        jn = np.minimum(j + 1, m - 1)
        ip = np.minimum(i + 1, nx1 - 1)
        out.append([p[i, j], kx[i, j], kx[ip, j], ky[i, j], ky[i, jn], s[i, j], aP[i, j]])
    (r, *rt), (b, *bt) = out
    return [r, b, *rt, *bt]


def merge_colours(r, b):
    """The full grid's p from ``split_floor_sweep``'s two colour arrays."""
    p = np.empty((r.shape[0], 2 * r.shape[1]))
    i = np.arange(r.shape[0])[:, None]
    for colour, a in ((0, r), (1, b)):
        p[i, 2 * np.arange(r.shape[1])[None, :] + (i + 1 + colour) % 2] = a
    return p


def smoother_state(n):
    """What the smoother tables sweep: the journal's n x (n+1) film discretised, with a realistic
    state on it (film and cavity, solved to 1e-6): (discretisation, p, g)."""
    from taichi_lube.film.problem import FilmProblem

    _, h, dx, dy, kw, _ = setup(n, n + 1)
    problem = FilmProblem.build(h.shape, dx, dy, mu=kw["mu"], bc=kw["bc"], cavitation=kw.get("cavitation", "jfo"))
    s = solve_reynolds(h, dx, dy, tol=1e-6, **kw)
    return problem.discretise(h, kw["U"], None), s.p.copy(), s.g.copy()


def smoother(grids, bw):
    """The red-black sweep alone on the journal's grids: the two-pass sweep (a parallel loop
    per colour) against the streamed sweep in one block of rows and in the default's blocks
    (``multigrid.stream_blocks``), and the sweep on the listed terms (what SOR above the serial
    range and multigrid's finest level run) on every thread and on one (a restart of the
    runtime between), and the floor sweep (``floor_sweep``) on every thread."""
    from taichi_lube.film import kernels
    from taichi_lube.film.balance import film_pack

    threads = runtime.cpu_threads()
    print(f"**The smoother alone** (2 sweeps a launch; bandwidth fraction at {BYTES_PER_NODE_SWEEP} B/node, "
          f"listed at {LISTED_BYTES_PER_NODE})\n")
    print(f"| grid | two-pass [ms/sweep] | streamed, 1 block | "
          f"streamed, the default's blocks on {threads} threads | speed-up 1 block -> the default's | "
          f"listed, 1 thread | listed, {threads} threads | "
          f"speed-up 1 -> {threads} threads | node updates/s, streamed / listed | bandwidth fraction, streamed / listed | "
          f"floor sweep [ms] | its node updates/s | its bandwidth fraction | "
          f"colours apart [ms] | its node updates/s | its bandwidth fraction |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
    for n in grids:
        d, p, g = smoother_state(n)
        r = np.zeros_like(p)
        nodes = n * (n + 1)
        reps = max(5, int(4e7 / nodes))
        a = (film_pack(d, p, g), int(d.x.periodic), int(d.y.periodic), d.mode, 1.0, r)
        t = []
        for blocks, stream in ((1, False), (1, True), (multigrid.stream_blocks(n), True)):
            sweeps = kernels.Sweeps(2, False, stream)
            kernels.reynolds_smooth(*a, sweeps, blocks)
            t.append(timed(lambda: kernels.reynolds_smooth(*a, sweeps, blocks), reps)[0] / 2)
        S, nb = np.zeros((nodes, 11)), np.zeros((nodes, 6), np.int32)
        listed = []
        cfg = runtime.current()
        for k in (threads, 1):
            runtime.configure(cache_dir=cfg.cache_dir, threads=k)
            f = film_pack(d, p, g)
            n_red, n_all = kernels.list_terms(f, int(d.x.periodic), int(d.y.periodic), S, nb)
            kernels.listed_smooth(f, d.mode, 1.0, S, nb, n_red, n_all, 2)
            listed.append(timed(lambda: kernels.listed_smooth(f, d.mode, 1.0, S, nb, n_red, n_all, 2), reps)[0] / 2)
        runtime.configure(cache_dir=cfg.cache_dir, threads=cfg.threads)
        rng = np.random.default_rng(0)
        fa = [ti.ndarray(ti.f64, (n + 1, n + 2)) for _ in range(5)]
        for k, arr in enumerate(fa):
            arr.from_numpy(rng.random((n + 1, n + 2)) + (4.0 if k == 4 else 0.5))   # aP dominant
        sa = []
        for a in split_arrays(*(arr.to_numpy() for arr in fa)):
            sa.append(ti.ndarray(ti.f64, a.shape))
            sa[-1].from_numpy(np.ascontiguousarray(a))
        floor_sweep(*fa)
        split_floor_sweep(*sa, n)
        # the same iterate: one sweep of each from the same state
        p_floor = fa[0].to_numpy()
        gap = np.abs(merge_colours(sa[0].to_numpy(), sa[1].to_numpy()) - p_floor)[1:n - 1, 1:n].max()
        if gap > 1e-12 * np.abs(p_floor).max():
            raise SystemExit(f"bench_reynolds: the split floor sweep left the floor sweep's iterate by {gap:.3g}")
        t_floor = timed(lambda: (floor_sweep(*fa), ti.sync()), reps)[0]
        t_split = timed(lambda: (split_floor_sweep(*sa, n), ti.sync()), reps)[0]
        ups, upl = nodes / t[2], nodes / listed[0]
        print(f"| {n}x{n + 1} | {1e3 * t[0]:.3f} | {1e3 * t[1]:.3f} | {1e3 * t[2]:.3f} | {t[1] / t[2]:.2f} | "
              f"{1e3 * listed[1]:.3f} | {1e3 * listed[0]:.3f} | {listed[1] / listed[0]:.2f} | {ups:.3g} / {upl:.3g} | "
              f"{ups * BYTES_PER_NODE_SWEEP / 1e9 / bw:.3f} / {upl * LISTED_BYTES_PER_NODE / 1e9 / bw:.3f} | "
              f"{1e3 * t_floor:.3f} | {nodes / t_floor:.3g} | {nodes / t_floor * FLOOR_BYTES_PER_NODE / 1e9 / bw:.3f} | "
              f"{1e3 * t_split:.3f} | {nodes / t_split:.3g} | {nodes / t_split * SPLIT_BYTES_PER_NODE / 1e9 / bw:.3f} |",
              flush=True)
    print()


def journal(args, grids, bw):
    print("| grid | solver | time [s] | V-cycles / sweeps / passes | fine-sweep equivalents | "
          "node updates/s | bandwidth fraction | scipy / this | SOR / this | max abs(dp)/p_max vs SOR | vs scipy |")
    print("|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
    rows = []
    levels = {}
    for n in grids:
        th, h, dx, dy, kw, _ = setup(n, n + 1)
        nodes = n * (n + 1)
        reps = 3 if n <= 256 else 1

        def run(solver, backend="taichi"):
            return solve_reynolds(h, dx, dy, tol=args.tol, backend=backend, solver=solver, **kw)

        out = {}
        for solver in ("multigrid", "sor"):
            if solver == "sor" and n > args.sor_max:
                continue
            run(solver)                                           # compile / load kernels
            out[solver] = timed(lambda: run(solver), reps)
        if n <= args.scipy_max:
            out["direct"] = timed(lambda: run("auto", "scipy"), 1)
        ref_sor = out.get("sor", (None, None))[1]
        ref_sp = out.get("direct", (None, None))[1]
        t = {k: v[0] for k, v in out.items()}
        for solver, (sec, s) in out.items():
            work = s.sweep_equivalents if solver != "direct" else float("nan")
            ups = nodes * work / sec
            frac = ups * BYTES_PER_NODE_SWEEP / 1e9 / bw
            d_sor = np.abs(s.p - ref_sor.p).max() / ref_sor.p.max() if ref_sor is not None and solver != "sor" else float("nan")
            d_sp = np.abs(s.p - ref_sp.p).max() / ref_sp.p.max() if ref_sp is not None and solver != "direct" else float("nan")
            ratio_sp = t["direct"] / sec if "direct" in t and solver != "direct" else float("nan")
            ratio_sor = t["sor"] / sec if "sor" in t and solver != "sor" else float("nan")
            fmt = lambda v, f: "-" if not np.isfinite(v) else format(v, f)  # noqa: E731
            print(f"| {n}x{n + 1} | {solver} | {sec:.3f} | {s.iterations} | {fmt(work, '.1f')} | "
                  f"{fmt(ups, '.3g')} | {fmt(frac, '.3f')} | {fmt(ratio_sp, '.1f')} | "
                  f"{fmt(ratio_sor, '.1f')} | {fmt(d_sor, '.1e')} | {fmt(d_sp, '.1e')} |", flush=True)
        rows.append((nodes, t.get("multigrid", np.nan), t.get("sor", np.nan), t.get("direct", np.nan)))
        ax, ay = parse_bc(kw["bc"], n, n + 1, dx, dy)
        levels[n] = multigrid.describe(ax, ay)
    ns = [r[0] for r in rows]
    print()
    print(f"growth exponent of time vs node count, {grids[0]} to {grids[-1]}: multigrid "
          f"{exponent(ns, [r[1] for r in rows]):.2f}, SOR {exponent(ns, [r[2] for r in rows]):.2f}, "
          f"scipy {exponent(ns, [r[3] for r in rows]):.2f}")
    for n, text in levels.items():
        print(f"levels of {n}x{n + 1}: {text}")


def square(args, sizes, bw):
    """The journal's gap on n x n grids with every edge at ambient pressure."""
    print("\n**n x n, every edge fixed** (default solve against the host path)\n")
    print("| grid | default solver | time [s] | V-cycles / sweeps | fine-sweep equivalents | bandwidth fraction "
          "| host path [s] | host / default | max abs(dp)/p_max |")
    print("|---|---|---|---|---|---|---|---|---|", flush=True)
    fixed = {"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0}
    ns, ts = [], []
    for n in sizes:
        _, h, dx, dy, kw, _ = setup(n, n)
        kw = {**kw, "bc": fixed}

        def run(backend="taichi"):
            return solve_reynolds(h, dx, dy, tol=args.tol, backend=backend, **kw)

        run()
        sec, s = timed(run, 3 if n <= 256 else 1)
        host, ref = timed(lambda: run("scipy"), 1) if n <= args.scipy_max else (float("nan"), None)
        work = s.sweep_equivalents
        frac = n * n * work / sec * BYTES_PER_NODE_SWEEP / 1e9 / bw if np.isfinite(work) else float("nan")
        dp = np.abs(s.p - ref.p).max() / ref.p.max() if ref is not None else float("nan")
        fmt = lambda v, f: "-" if not np.isfinite(v) else format(v, f)  # noqa: E731
        print(f"| {n}x{n} | {s.solver} | {sec:.3f} | {s.iterations} | {fmt(work, '.1f')} | {fmt(frac, '.3f')} | "
              f"{fmt(host, '.3f')} | {fmt(host / sec, '.1f')} | {fmt(dp, '.1e')} |", flush=True)
        ns.append(n * n)
        ts.append(sec)
    big = [(a, b) for a, b in zip(ns, ts) if a >= 128 * 128]
    print(f"\ngrowth exponent of the default solve's time vs node count, 128x128 to {sizes[-1]}x{sizes[-1]}: "
          f"{exponent([a for a, _ in big], [b for _, b in big]):.2f}")


def pockets(args):
    """Films with steps and pockets: the default solve against the host path."""
    import sys

    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
    from test_discontinuous_films import MU, U, film

    print("\n**Steps and pockets** (JFO, tol 1e-8; default solve against the host path)\n")
    print("| film | nodes | depth ratio | default solver | time [s] | host path [s] | host / default |")
    print("|---|---|---|---|---|---|---|", flush=True)
    cases = [(n, 1, r, k) for n in (400, 2000) for r in (2, 3, 10) for k in ("pocket", "texture", "parallel", "step")]
    cases += [(400, 33, r, k) for r in (3, 10) for k in ("pocket", "texture")]
    worst = np.inf
    for n, ny, ratio, kind in cases:
        h = film(n, ratio, kind, ny=ny)
        dx, dy = 0.02 / (n - 1), (0.01 / (ny - 1) if ny > 1 else 1e-3)
        bc = {"x-": 0.0, "x+": 0.0, "y-": 0.0 if ny > 1 else "symmetry", "y+": 0.0 if ny > 1 else "symmetry"}

        def run(backend="taichi"):
            return solve_reynolds(h, dx, dy, mu=MU, U=(U, 0.0), bc=bc, tol=1e-8, backend=backend)

        run()
        sec, s = timed(run, 3)
        host, _ = timed(lambda: run("scipy"), 3)
        worst = min(worst, host / sec)
        print(f"| {kind} | {n}x{ny} | {ratio} | {s.solver} | {sec:.4f} | {host:.4f} | {host / sec:.2f} |", flush=True)
    print(f"\nslowest default solve against the host path: {worst:.2f} times its speed")


if __name__ == "__main__":
    main()

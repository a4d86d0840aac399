"""The multigrid's downstream sweep (``kernels.reynolds_sweep_downstream``): a Gauss-Seidel
sweep in the order of the Couette flow, its lines across the flow in blocks of
``DOWNSTREAM_LINES``, the even blocks in parallel, then the odd ones. Its iterates are those of
that order done one node at a time (a host computation from the assembled stencil), and the
same bits on one thread or two: before the blocks, lines on different threads read each
other's nodes mid-update, and the result changed with the number of threads."""

import numpy as np
import pytest

from conftest import host_jfo_update
from taichi_lube import runtime
from taichi_lube.film import FilmProblem, kernels, solve
from taichi_lube.film import tolerances as T
from taichi_lube.film.balance import film_pack

B = T.DOWNSTREAM_LINES


def _case(nx, ny, U, bc, seed=5):
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, 2 * np.pi, nx)[:, None]
    y = np.linspace(0.0, 1.0, ny)[None, :]
    h = 2e-5 * (1 + 0.5 * np.cos(x) * (1 + 0.2 * y)) * (1 + 0.05 * rng.random((nx, ny)))
    problem = FilmProblem.build((nx, ny), 1e-3, 0.7e-3, mu=0.01, bc=bc, cavitation="jfo")
    d = problem.discretise(h, U, None)
    p = 3e4 * rng.random((nx, ny))
    p[rng.random((nx, ny)) < 0.4] = 0.0          # a cavitated scatter: the fill fraction moves
    g = np.where(p == 0.0, rng.random((nx, ny)), 1.0)
    p[d.fixed != 0], g[d.fixed != 0] = 0.0, d.g_in
    return d, p, g


def _host_downstream(d, p, g, axis, forward, lines):
    """The documented order, one node at a time from the assembled stencil: blocks of ``lines``
    lines across the flow, even blocks then odd ones (on a periodic line axis with an odd
    number of blocks the last one after both, as it borders block 0), each block's lines in
    turn, each line marched downstream; the JFO local solution, omega = 1."""
    st = d.stencil
    p, g = p.copy(), g.copy()
    nx, ny = p.shape
    n_line, n_march = (ny, nx) if axis == 0 else (nx, ny)
    passes = _colours_apart(n_line, lines, (d.y if axis == 0 else d.x).periodic)
    for b in [b for p in passes for b in p]:
        for line in range(b * lines, min((b + 1) * lines, n_line)):
            for s in range(n_march) if forward else range(n_march - 1, -1, -1):
                i, j = (s, line) if axis == 0 else (line, s)
                if not d.fixed[i, j]:
                    host_jfo_update(d, st, p, g, i, j)
    return p, g


CASES = {
    # (nx, ny, U, bc): flow along x, lines along y in 3 blocks with a short last one
    "x, bounded lines": (30, 2 * B + 5, (4.0, 0.0), {"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": "symmetry"}),
    # flow toward -y; lines along a periodic x in an odd count of blocks: the last runs alone
    "-y, periodic lines": (3 * B, 22, (0.5, -4.0), {"x-": "periodic", "x+": "periodic", "y-": 0.0, "y+": 0.0}),
    # four blocks round a periodic axis: the last borders block 0 in the other colour
    "x, periodic lines": (26, 4 * B, (-4.0, 0.3), {"x-": 0.0, "x+": 0.0, "y-": "periodic", "y+": "periodic"}),
    # round a periodic axis, a last block of one line (in one-line blocks an odd count: lone)
    "-y, periodic lines, short last block": (3 * B + 1, 20, (0.4, -4.0),
                                             {"x-": "periodic", "x+": "periodic", "y-": 0.0, "y+": 0.0}),
}


def _colours_apart(n_line, lines, periodic):
    """The blocks each pass of the sweep runs at once, from the kernel's rule; asserted here
    apart from it: no two of a pass are neighbours, round the wrap included."""
    blocks = -(-n_line // lines)
    lone = periodic and blocks > 1 and blocks % 2 == 1
    passes = [list(range(0, blocks - lone, 2)), list(range(1, blocks - lone, 2))] + ([[blocks - 1]] if lone else [])
    assert sorted(b for p in passes for b in p) == list(range(blocks))
    for p in passes:
        for a in p:
            for b in p:
                near = abs(a - b) == 1 or (periodic and blocks > 2 and abs(a - b) == blocks - 1)
                assert not near, (n_line, lines, periodic, a, b)
    return passes


@pytest.mark.parametrize("lines, task", [(B, kernels._TASK), (1, 1)])
@pytest.mark.parametrize("name", list(CASES))
def test_downstream_sweep_follows_its_documented_order(name, lines, task):
    """Blocks of ``DOWNSTREAM_LINES`` spaced a thread's share of the loop apart (the CPU's) and
    of one line each, side by side (a GPU's)."""
    nx, ny, U, bc = CASES[name]
    d, p0, g0 = _case(nx, ny, U, bc)
    from taichi_lube.film.multigrid import flow_direction

    axis, forward = flow_direction(d)
    assert (axis, forward) == ((0, int(U[0] > 0)) if abs(U[0]) > abs(U[1]) else (1, int(U[1] > 0)))
    p, g = p0.copy(), g0.copy()
    kernels.reynolds_sweep_downstream(film_pack(d, p, g), int(d.x.periodic), int(d.y.periodic), d.mode, 1.0,
                                      axis, forward, lines, task)
    ref_p, ref_g = _host_downstream(d, p0, g0, axis, forward, lines)
    assert not np.allclose(ref_p, p0) and not np.allclose(ref_g, g0)    # the sweep moved both
    scale = np.abs(ref_p).max()
    assert np.abs(p - ref_p).max() <= 1e-11 * scale and np.abs(g - ref_g).max() <= 1e-11


def test_the_sweep_and_a_jfo_multigrid_solve_give_the_same_bits_on_one_thread_and_two():
    """The cosine film with its 45% cavity at 640x640 (the size from which Taichi ran the lines
    of the sweep before the blocks on both threads, and its iterates changed with their count):
    one downstream sweep from a scattered state, and a whole multigrid solve, on one thread,
    then two, bit for bit; and a sweep across the flow round a periodic axis of 41 blocks (the
    last one alone)."""
    if runtime.ensure_init().arch != "cpu":
        pytest.skip("thread counts are the CPU's")
    n = 640
    x = np.linspace(0.0, 2 * np.pi, n)[:, None]
    h = np.repeat(50e-6 * (1 + 0.6 * np.cos(x)), n, axis=1)
    build = dict(shape=(n, n), dx=2 * np.pi * 0.025 / (n - 1), dy=0.025 / (n - 1), mu=0.02, cavitation="jfo",
                 bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0})
    cache, threads = runtime.current().cache_dir, runtime.current().threads
    sweeps, solves = [], []
    try:
        for t in (1, 2):
            runtime.configure(cache_dir=cache, threads=t)
            problem = FilmProblem.build(**build)
            d, p, g = _case(n, n, (10.0, 0.0), build["bc"])
            kernels.reynolds_sweep_downstream(film_pack(d, p, g), 0, 0, d.mode, 1.0, 0, 1, B, kernels._TASK)
            e, q, f = _case(41 * B, 48, (0.4, -4.0), CASES["-y, periodic lines"][3])
            kernels.reynolds_sweep_downstream(film_pack(e, q, f), 1, 0, e.mode, 1.0, 1, 0, B, kernels._TASK)
            sweeps.append((p, g, q, f))
            solves.append(solve(problem, h, (10.0, 0.0), tol=1e-8, solver="multigrid"))
    finally:
        runtime.configure(cache_dir=cache, threads=threads)
    assert all(np.array_equal(a, b) for a, b in zip(*sweeps))
    one, two = solves
    assert one.iterations == two.iterations and (one.g < 1.0).mean() > 0.3
    assert np.array_equal(one.p, two.p) and np.array_equal(one.g, two.g)

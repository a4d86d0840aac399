"""FAS multigrid (taichi_lube.film.multigrid) against the scipy direct path and single-grid SOR:
the same solutions for every cavitation model and boundary type, and a cost per solve that
stays flat as the grid is refined where SOR's grows."""

import zlib

import numpy as np
import pytest

from taichi_lube import solve_reynolds
from taichi_lube.demo import setup

from test_backends import BCS, MODELS, random_gap

# node counts that coarsen: even round a periodic axis, 2^k + 1 along a bounded one
SHAPES = {"x-periodic": (64, 33), "mixed-symmetry": (65, 33), "y-periodic": (65, 32),
          "all-fixed": (65, 33)}


# the default run keeps JFO, the linear and the half-Sommerfeld models on the all-fixed film and
# the symmetry edges under JFO (the periodic edges are in test_multigrid_any_grid's default
# grids); the other combinations, the projected (Reynolds) model's among them, whose kernels and
# hierarchies take tens of seconds, run with the long studies (--full)
_DEFAULT_MG = {(m, "all-fixed") for m in MODELS if m != "reynolds"} | {("jfo", "mixed-symmetry")}


@pytest.mark.parametrize("model, bcname", [
    pytest.param(m, b, id=f"{b}-{m}", marks=[] if (m, b) in _DEFAULT_MG else [pytest.mark.slow])
    for b in BCS for m in MODELS])
def test_multigrid_agrees_with_the_direct_path(model, bcname):
    rng = np.random.default_rng(zlib.crc32(f"mg {model} {bcname}".encode()))
    nx, ny = SHAPES[bcname]
    h = random_gap(rng, nx, ny)
    kw = dict(mu=0.02, U=(rng.uniform(1, 5), rng.uniform(-2, 2)), bc=BCS[bcname], cavitation=model,
              p_cav=-2e3 if bcname == "all-fixed" else 0.0)
    a = solve_reynolds(h, 1e-3, 0.7e-3, solver="multigrid", tol=1e-11, **kw)
    b = solve_reynolds(h, 1e-3, 0.7e-3, backend="scipy", **kw)
    assert a.solver == "multigrid" and a.converged
    scale = np.abs(b.p).max()
    assert np.abs(a.p - b.p).max() <= 1e-7 * scale
    assert np.abs(a.g - b.g).max() <= 1e-6
    if model == "jfo":
        assert (b.g < 1).any()


def test_multigrid_transient_with_flow_factors_and_warm_start():
    from taichi_lube.film.flow_factors import PaperWaviness

    rng = np.random.default_rng(11)
    nx, ny = 64, 33
    h = random_gap(rng, nx, ny)
    h_old = h * (1 + 0.05 * random_gap(rng, nx, ny) / 20e-6)
    g_old = np.clip(1 - 0.5 * rng.random((nx, ny)), 0, 1)
    kw = dict(mu=0.02 * (1 + 0.2 * rng.random((nx, ny))), U=(0.0, 3.0), bc=BCS["x-periodic"],
              cavitation="jfo", dt=1e-4, h_old=h_old, g_old=g_old, flow_factors=PaperWaviness(6e-6))
    cold = solve_reynolds(h, 1e-3, 1e-3, solver="multigrid", tol=1e-11, **kw)
    ref = solve_reynolds(h, 1e-3, 1e-3, backend="scipy", **kw)
    assert np.abs(cold.p - ref.p).max() <= 1e-7 * np.abs(ref.p).max()
    # a warm start from a nearby state (the next crank-angle step) skips the full-multigrid start
    # and needs no more cycles (both take about 3 here: each truncated cycle gains 3 to 4 decades)
    h2 = h * (1 + 1e-3 * np.cos(np.arange(nx) * 2 * np.pi / nx))[:, None]
    warm = solve_reynolds(h2, 1e-3, 1e-3, solver="multigrid", tol=1e-11, p0=cold.p, g0=cold.g, **kw)
    ref2 = solve_reynolds(h2, 1e-3, 1e-3, backend="scipy", **kw)
    assert np.abs(warm.p - ref2.p).max() <= 1e-7 * np.abs(ref2.p).max()
    assert warm.iterations <= cold.iterations <= 4


def _work(n, solver):
    _, h, dx, dy, kw, _ = setup(n, n + 1)
    s = solve_reynolds(h, dx, dy, tol=1e-8, solver=solver, **kw)
    assert s.solver == solver
    return s.sweep_equivalents


def test_multigrid_work_per_solve_stays_flat_with_the_grid():
    # fitted growth exponent of the work (fine-grid sweep equivalents) against node count, on
    # the JFO journal bearing: about 0 for multigrid; single-grid SOR grows (sweeps ~ n)
    grids = [32, 64, 128, 256]
    nodes = np.array([n * (n + 1) for n in grids], float)
    mg = np.array([_work(n, "multigrid") for n in grids])
    slope_mg = np.polyfit(np.log(nodes), np.log(mg), 1)[0]
    sor = np.array([_work(n, "sor") for n in grids[:3]])
    slope_sor = np.polyfit(np.log(nodes[:3]), np.log(sor), 1)[0]
    assert slope_mg < 0.25, (mg, slope_mg)
    assert slope_sor > 0.5, (sor, slope_sor)


def test_multigrid_and_sor_give_the_same_journal_solution():
    _, h, dx, dy, kw, _ = setup(128, 129)
    a = solve_reynolds(h, dx, dy, tol=1e-10, solver="multigrid", **kw)
    b = solve_reynolds(h, dx, dy, tol=1e-10, solver="sor", **kw)
    assert np.abs(a.p - b.p).max() <= 1e-7 * b.p.max()
    assert np.abs(a.g - b.g).max() <= 1e-5
    assert a.sweep_equivalents < 0.5 * b.sweep_equivalents


def test_auto_picks_multigrid_on_large_coarsenable_grids_only():
    # the crossover measured by benchmarks/bench_reynolds.py lies between 128x129 and 256x257
    _, h, dx, dy, kw, _ = setup(256, 257)
    assert solve_reynolds(h, dx, dy, **kw).solver == "multigrid"
    _, h, dx, dy, kw, _ = setup(128, 129)
    assert solve_reynolds(h, dx, dy, **kw).solver == "sor"
    _, h, dx, dy, kw, _ = setup(36, 21)                  # 756 nodes: one launch of SOR
    assert solve_reynolds(h, dx, dy, **kw).solver == "sor"


def test_auto_solves_a_cold_linear_film_directly_between_sor_and_multigrid():
    """A linear model (no cavitation, or half-Sommerfeld) from a cold start: auto takes one sparse
    direct solve from LINEAR_DIRECT_MIN_NODES up to multigrid's range, where it is faster than
    either iteration (benchmarks/bench_reynolds.py), with the pressures SOR converges to; a warm
    start, and grids below that size, stay on SOR."""
    from taichi_lube.film import FilmProblem, solve
    from taichi_lube.film import tolerances as T

    def film(n, cav):
        x = np.linspace(0.0, 2 * np.pi, n)[:, None]
        h = np.repeat(50e-6 * (1 + 0.6 * np.cos(x)), n, axis=1)
        pb = FilmProblem.build((n, n), 2 * np.pi * 0.025 / (n - 1), 0.025 / (n - 1), mu=0.02, cavitation=cav,
                               bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0})
        return pb, h

    assert 48 * 48 >= T.LINEAR_DIRECT_MIN_NODES > 40 * 40
    for cav in ("none", "half-sommerfeld"):
        pb, h = film(64, cav)
        a = solve(pb, h, (10.0, 0.0), tol=1e-10)
        b = solve(pb, h, (10.0, 0.0), tol=1e-10, solver="sor")
        assert a.solver == "direct" and b.solver == "sor" and a.converged
        assert np.abs(a.p - b.p).max() <= 1e-7 * b.p.max()
        assert solve(pb, h * 1.001, (10.0, 0.0), p0=a.p, g0=a.g).solver == "sor"       # warm: the iteration
        pb, h = film(40, cav)
        assert solve(pb, h, (10.0, 0.0)).solver == "sor"
        pb, h = film(64, "jfo")
        assert solve(pb, h, (10.0, 0.0)).solver == "sor"                                # cavitation: not linear


def test_multigrid_refuses_a_grid_it_cannot_coarsen():
    _, h, dx, dy, kw, _ = setup(6, 4)                    # 6 round a periodic axis, 4 across
    with pytest.raises(ValueError, match="solver='multigrid'.*cannot be coarsened.*solver='sor'"):
        solve_reynolds(h, dx, dy, solver="multigrid", **kw)
    with pytest.raises(ValueError, match="solver='fast': expected one of auto, sor, multigrid, newton"):
        solve_reynolds(h, dx, dy, solver="fast", **kw)



@pytest.mark.parametrize("shape, all_fixed", [((64, 65), False), ((100, 100), True)])
def test_the_device_path_of_the_hierarchy_gives_the_host_path_answer(shape, all_fixed):
    # on a GPU arch the levels live in Taichi ndarrays (multigrid._kept); the CPU runs the
    # same code path here, and it must give the host arrays' answer bit for bit; 100x100 with
    # every edge fixed does not halve, so its levels carry AxisMaps to the device too
    from taichi_lube.film import FilmProblem, multigrid

    _, h, dx, dy, kw, _ = setup(*shape)
    bc = {"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0} if all_fixed else kw["bc"]
    problem = FilmProblem.build(h.shape, dx, dy, mu=kw["mu"], bc=bc, cavitation="jfo", fixed=kw["fixed"],
                                p_fixed=kw["p_fixed"])
    d = problem.discretise(h, kw["U"])
    out = []
    for device in (False, True):
        p = np.where(d.fixed == 1, d.p_fixed, 0.0)
        g = np.where(d.fixed == 1, d.g_in, 1.0)
        out.append(multigrid.solve_multigrid(d, p, g, 1e-9, 100, device=device))
    (p0, g0, c0, r0, _, _), (p1, g1, c1, r1, _, _) = out
    assert c0 == c1 and r0 == r1 and r0 <= 1e-9
    assert np.array_equal(p0, p1) and np.array_equal(g0, g1)


def _cosine_film(n, cavitation, fixed=None):
    """h = c (1 + 0.6 cos x) over one period on n x n nodes, every edge ambient, sliding along x
    at 10 m/s: under JFO a cavity over 45% of the film, from the rupture past the narrowest gap
    to the outlet."""
    x = np.linspace(0.0, 2 * np.pi, n)[:, None]
    h = np.repeat(50e-6 * (1 + 0.6 * np.cos(x)), n, axis=1)
    from taichi_lube.film import FilmProblem

    pb = FilmProblem.build((n, n), 2 * np.pi * 0.025 / (n - 1), 0.025 / (n - 1), mu=0.02, cavitation=cavitation,
                           bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0}, fixed=fixed, p_fixed=0.0)
    return pb, h


@pytest.mark.parametrize("shift", [1, 3])
def test_v_cycles_do_not_grow_with_a_fixed_region_off_the_coarse_nodes(shift):
    """A fixed region whose edge falls between coarse nodes: the coarse problems place their
    boundary where the fine one's is (``multigrid._boundary_scales``), so the V-cycle count
    stays that of a region on the coarse nodes, and does not grow from 129 to 513 a side
    (without the placement: 40 cycles, rate 0.61 a cycle, at 513 with the edge one node off)."""
    from taichi_lube.film import solve

    cycles = []
    for n in (129, 257, 513):
        fixed = np.zeros((n, n), bool)
        fixed[(n - 1) // 2 + shift:, :] = True
        pb, h = _cosine_film(n, "none", fixed)
        s = solve(pb, h, (10.0, 0.0), tol=1e-9, solver="multigrid")
        cycles.append(s.iterations)
        if n == 129:
            ref = solve(pb, h, (10.0, 0.0), tol=1e-9, backend="scipy")
            assert np.abs(s.p - ref.p).max() <= 1e-7 * np.abs(ref.p).max()
    assert max(cycles) <= 8 and cycles[-1] <= cycles[0] + 1, cycles


def test_jfo_v_cycles_do_not_grow_with_the_grid_on_a_large_cavity():
    """The cosine film under JFO (45% cavity): once the free boundary has settled the V-cycles
    are truncated with the boundary placed, and converge as the linear film's do, 5 or 6 cycles
    to 1e-8 from 129 to 513 a side, even (non-nested transfers) or 2^k + 1 (they took 7 to 17
    with the coarse problems' own free boundaries); the answer is the host path's."""
    from taichi_lube.film import solve

    cycles = {}
    for n in (128, 129, 256, 257, 512, 513):
        pb, h = _cosine_film(n, "jfo")
        s = solve(pb, h, (10.0, 0.0), tol=1e-8, solver="multigrid")
        cycles[n] = s.iterations
        assert 0.4 < (s.g < 1).mean() < 0.5
        if n == 129:
            ref = solve(pb, h, (10.0, 0.0), tol=1e-10, solver="newton")
            assert np.abs(s.p - ref.p).max() <= 1e-6 * np.abs(ref.p).max()
            assert np.abs(s.g - ref.g).max() <= 1e-5
    assert max(cycles.values()) <= 10, cycles

"""The multigrid on the grids users pick: any node count (even along a bounded axis, odd round a
periodic one, prime), strips, strongly anisotropic cells and coefficients that jump 1000-fold
across a face. Levels that do not nest (multigrid.AxisMap) transfer by linear interpolation and
its volume-weighted transpose; each solve must agree with the host path, converge in a bounded
number of V-cycles, and keep a cost per solve that hardly grows with the grid."""

import zlib

import numpy as np
import pytest

from taichi_lube import solve_reynolds
from taichi_lube.demo import setup
from taichi_lube.film import multigrid
from taichi_lube.film.problem import parse_bc

FIXED = {"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0}
PERIODIC = {"x-": "periodic", "x+": "periodic", "y-": 1e5, "y+": 0.0}


def _gap(nx, ny, seed):
    rng = np.random.default_rng(seed)
    x = np.linspace(0, 1, nx)[:, None]
    y = np.linspace(0, 1, ny)[None, :]
    return 1e-5 * (1.3 + 0.5 * np.cos(2 * np.pi * x + rng.uniform(0, 1)) + 0.1 * np.sin(3 * y) + 0 * x * y)


def _agree(a, b, scale=0.0):
    """p to 1e-7 of the larger of its peak and ``scale`` [Pa], g to 1e-6."""
    return (np.abs(a.p - b.p).max() <= 1e-7 * max(np.abs(b.p).max(), scale)
            and np.abs(a.g - b.g).max() <= 1e-6)


# the default run keeps JFO on a periodic grid that does not halve along either axis and on the
# degenerate strips (test_multigrid has every model); the rest (the largest grids take 25-50 s
# a model) run with the long studies (--full)
_GRIDS = [(100, 100, FIXED), (97, 89, FIXED), (64, 50, FIXED), (101, 60, PERIODIC), (63, 41, PERIODIC),
          (200, 3, FIXED), (3, 150, FIXED)]
_DEFAULT_GRIDS = {("jfo", 63, 41), ("jfo", 200, 3), ("jfo", 3, 150)}


@pytest.mark.parametrize("model, nx, ny, bc", [
    pytest.param(m, nx, ny, bc, id=f"{m}-{nx}-{ny}-bc{k}",
                 marks=[] if (m, nx, ny) in _DEFAULT_GRIDS else [pytest.mark.slow])
    for k, (nx, ny, bc) in enumerate(_GRIDS) for m in ["none", "jfo", "reynolds"]])
def test_any_node_count_coarsens_and_agrees_with_the_host_path(model, nx, ny, bc):
    ax, ay = parse_bc(bc, nx, ny, 1e-4, 1e-4)
    assert len(multigrid.level_shapes(ax, ay)) >= 3
    h = _gap(nx, ny, zlib.crc32(f"{nx} {ny} {model}".encode()))
    kw = dict(mu=0.01, U=(5.0, 1.0), bc=bc, cavitation=model, tol=1e-10)
    a = solve_reynolds(h, 1e-4, 1e-4, solver="multigrid", **kw)
    b = solve_reynolds(h, 1e-4, 1e-4, backend="scipy", **kw)
    assert a.converged and _agree(a, b)
    if model == "none":
        assert a.iterations <= 12                   # the linear problem: a few V-cycles


@pytest.mark.parametrize("aspect", [0.05, 20.0])
def test_strongly_anisotropic_cells(aspect):
    nx, ny = 97, 64
    h = _gap(nx, ny, 3)
    kw = dict(mu=0.01, U=(5.0, 0.0), bc=FIXED, cavitation="none", tol=1e-10)
    a = solve_reynolds(h, 1e-4, aspect * 1e-4, solver="multigrid", **kw)
    b = solve_reynolds(h, 1e-4, aspect * 1e-4, backend="scipy", **kw)
    assert a.converged and _agree(a, b) and a.iterations <= 20


@pytest.mark.parametrize("nx, ny", [(65, 33), (64, 40)])
def test_coefficients_jumping_a_thousandfold(nx, ny):
    # h jumps tenfold across a face (h^3: 1000-fold), a pocket in both directions: the linear
    # problem converges by multigrid alone (operator-dependent interpolation; bilinear diverged);
    # under JFO the multigrid stagnates, and "auto" finishes by the smoothing Newton
    h = np.full((nx, ny), 1e-5)
    h[nx // 4: nx // 2, ny // 3: 2 * ny // 3] = 1e-4
    kw = dict(mu=0.01, U=(5.0, 0.0), bc=FIXED, tol=1e-10)
    a = solve_reynolds(h, 1e-4, 1e-4, solver="multigrid", cavitation="none", **kw)
    b = solve_reynolds(h, 1e-4, 1e-4, backend="scipy", cavitation="none", **kw)
    assert a.converged and _agree(a, b) and a.iterations <= 100
    a = solve_reynolds(h, 1e-4, 1e-4, cavitation="jfo", **kw)
    b = solve_reynolds(h, 1e-4, 1e-4, backend="scipy", cavitation="jfo", **kw)
    # this film cavitates almost everywhere (p ~ 0): p compared on the slider's scale 6 mu U L/h^2
    assert a.converged and _agree(a, b, scale=6 * 0.01 * 5.0 * nx * 1e-4 / 1e-10) and (b.g < 1).any()


def test_work_hardly_grows_on_grids_that_do_not_halve():
    # the journal with every edge fixed on n x n grids: V-cycle work per solve at the fitted
    # exponent of node count, where SOR's grows above 0.5 (tests/test_multigrid.py)
    work = []
    ns = (50, 100, 200)
    for n in ns:
        _, h, dx, dy, kw, _ = setup(n, n)
        s = solve_reynolds(h, dx, dy, tol=1e-8, solver="multigrid", **{**kw, "bc": FIXED})
        assert s.converged
        work.append(s.sweep_equivalents)
    slope = np.polyfit(np.log(np.square(ns)), np.log(work), 1)[0]
    assert slope < 0.25, (work, slope)

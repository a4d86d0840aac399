"""Line relaxation (taichi_lube.film.lines): each line's tridiagonal (or cyclic) solve is exact,
and as the multigrid's smoother on the skirt's wavy film its V-cycles stay flat with the grid
where a point smoother's grew with it, with the host path's answer."""

import dataclasses

import numpy as np
import pytest

from taichi_lube.film import FilmProblem, kernels, lines, multigrid, solve
from taichi_lube.film.balance import film_pack
from taichi_lube.film.flow_factors import PaperWaviness


def _line_film(shape, bc, axis, seed):
    """A random film whose faces across the lines along ``axis`` carry nothing (k = 0 and no
    Couette flow there), so that each line is a problem of its own; one node of each line is
    held at 1 kPa (a periodic line alone would fix its pressure only up to a constant)."""
    rng = np.random.default_rng(seed)
    h = 20e-6 * (1.0 + 0.5 * rng.random(shape))
    fixed = np.zeros(shape, bool)
    fixed[(7, slice(None)) if axis == 0 else (slice(None), 7)] = True
    pb = FilmProblem.build(shape, 1e-3, 0.7e-3, mu=0.02, bc=bc, cavitation="none", fixed=fixed, p_fixed=1e3)
    d = pb.discretise(h, (3.0, -2.0))
    cut = {"ky": np.zeros_like(d.ky), "hy": np.zeros_like(d.hy)} if axis == 0 else \
        {"kx": np.zeros_like(d.kx), "hx": np.zeros_like(d.hx)}
    return dataclasses.replace(d, **cut)


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("bc, shape", [
    ({"x-": 1e4, "x+": "symmetry", "y-": 0.0, "y+": "symmetry"}, (33, 17)),
    ({"x-": "periodic", "x+": "periodic", "y-": 2e3, "y+": 0.0}, (31, 17)),     # cyclic x-lines
    ({"x-": 0.0, "x+": 5e3, "y-": "periodic", "y+": "periodic"}, (17, 31)),     # cyclic y-lines, odd count
])
def test_one_line_sweep_solves_uncoupled_lines_exactly(axis, bc, shape):
    """With nothing coupling the lines, one sweep of every line (each colour of the zebra once)
    is a direct solve of the whole linear film: the residual falls to round-off from a start
    of zeros, on bounded, symmetric and periodic lines (Sherman-Morrison) and across a periodic
    axis of odd count (its last line alone)."""
    d = _line_film(shape, bc, axis, seed=7 + axis)
    p = np.where(d.fixed == 1, d.p_fixed, 0.0)
    g = np.ones(shape)
    film = film_pack(d, p, g)
    px, py = int(d.x.periodic), int(d.y.periodic)
    n_lines = shape[1] if axis == 0 else shape[0]
    sets = lines.colours(n_lines, bool(py if axis == 0 else px))
    assert sorted(sum((list(range(f, f + s * c, s)) for f, s, c in sets), [])) == list(range(n_lines))
    T = lines.scratch(*shape)
    r0, _ = kernels.reynolds_residual(film, px, py, 0)
    for first, step, count in sets:
        lines.line_sweep(film, px, py, 0, axis, first, step, count, T)
    r, nbad = kernels.reynolds_residual(film, px, py, 0)
    assert nbad == 0 and r0 > 0.0
    assert r <= 1e-11 * d.scale, (r, d.scale)


def _skirt(n, cavitation="jfo"):
    """Half a skirt's circumference (symmetry edges) by its height (ambient edges), the gap 0.2 um
    above the paper's waviness (12 um) at the thrust line, so that phi_y falls to 1e-3 there."""
    R, L = 0.0413, 0.05
    th = np.linspace(0.0, np.pi, n)[:, None]
    y = np.linspace(0.0, L, n)[None, :]
    h = 12.2e-6 + 10e-6 * (1 - np.cos(th)) + 3e-6 * ((y - 0.5 * L) / (0.5 * L)) ** 2
    pb = FilmProblem.build((n, n), R * np.pi / (n - 1), L / (n - 1), mu=0.01, cavitation=cavitation,
                           bc={"x-": "symmetry", "x+": "symmetry", "y-": 0.0, "y+": 0.0},
                           flow_factors=PaperWaviness(12e-6))
    return pb, h, (0.0, -10.0)


def test_the_skirt_film_is_smoothed_by_lines_and_its_v_cycles_stay_flat():
    """The wavy skirt film under JFO: its anisotropy varies a thousandfold over the nodes, so
    the multigrid smooths by lines, and takes at most 10 V-cycles to 1e-8 at 65, 129 and 257 a
    side (a point smoother took 80, 141 and 273), with the host path's answer; the isotropic
    cosine film keeps the point smoother."""
    cycles = []
    for n in (65, 129, 257):
        pb, h, U = _skirt(n)
        assert multigrid.line_smoothed(pb.discretise(h, U))
        s = solve(pb, h, U, tol=1e-8, solver="multigrid")
        cycles.append(s.iterations)
        if n <= 129:
            ref = solve(pb, h, U, tol=1e-10, solver="newton")
            assert np.abs(s.p - ref.p).max() <= 1e-8 * np.abs(ref.p).max()
            assert np.abs(s.g - ref.g).max() <= 1e-6
            assert 0.05 < (ref.g < 1).mean() < 0.95          # a cavity to move
    assert max(cycles) <= 10, cycles
    x = np.linspace(0.0, 2 * np.pi, 65)[:, None]
    iso = FilmProblem.build((65, 65), 2.4e-3, 0.4e-3, mu=0.02, cavitation="jfo",
                            bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0})
    assert not multigrid.line_smoothed(iso.discretise(np.repeat(50e-6 * (1 + 0.6 * np.cos(x)), 65, axis=1),
                                                      (10.0, 0.0)))


@pytest.mark.parametrize("cavitation", ["none", "reynolds"])
def test_lines_give_the_host_answer_for_the_other_models(cavitation):
    """The same film without cavitation (linear) and with Reynolds' projection: the line-smoothed
    multigrid converges to the host path's solution."""
    pb, h, U = _skirt(65, cavitation)
    s = solve(pb, h, U, tol=1e-9, solver="multigrid")
    ref = solve(pb, h, U, tol=1e-11, backend="scipy") if cavitation == "none" else \
        solve(pb, h, U, tol=1e-11, solver="newton")
    assert s.converged and s.iterations <= 12
    assert np.abs(s.p - ref.p).max() <= 1e-7 * np.abs(ref.p).max()

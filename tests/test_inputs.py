"""Bad input raises ValueError naming the argument and what is expected; no silent NaN."""

import numpy as np
import pytest

from taichi_lube import ConvergenceError, solve_reynolds
from taichi_lube.film import FilmProblem

H = np.full((8, 6), 10e-6)
BC = {"x-": 0.0, "x+": 0.0, "y-": "symmetry", "y+": "symmetry"}
OK = dict(mu=0.01, U=(1.0, 0.0), bc=BC)


def call(h=H, dx=1e-3, dy=1e-3, **kw):
    args = {**OK, **kw}
    return solve_reynolds(h, dx, dy, **args)


@pytest.mark.parametrize("kw, match", [
    (dict(h=np.where(np.eye(8, 6) > 0, np.nan, 1e-5)), r"h: non-finite value nan at index \(0, 0\)"),
    (dict(h=-H), r"h: film thickness must be > 0, got -1e-05 m at index \(0, 0\)"),
    (dict(h=np.zeros((8, 6))), r"h: film thickness must be > 0"),
    (dict(h=np.ones(8) * 1e-5), r"h: expected a 2-D array \(nx, ny\), got shape \(8,\)"),
    (dict(dx=0.0), r"dx=0.0: expected a finite number > 0"),
    (dict(dy=-1.0), r"dy=-1.0: expected a finite number > 0"),
    (dict(mu=0.0), r"mu=0.0: expected a finite number > 0"),
    (dict(mu=np.full((8, 5), 0.01)), r"mu: expected shape \(8, 6\)"),
    (dict(U=(1.0,)), r"U=\(1.0,\): expected a pair"),
    (dict(U=(np.inf, 0.0)), r"expected a pair \(Ux, Uy\) of finite velocities"),
    (dict(cavitation="elrod"), r"cavitation='elrod': expected one of jfo, reynolds, half-sommerfeld, none"),
    (dict(backend="cuda"), r"backend='cuda': expected one of taichi, scipy"),
    (dict(bc={**BC, "x-": "periodic"}), r"axis x is periodic on one edge only"),
    (dict(bc={"x-": 0.0, "x+": 0.0, "y-": "symmetry"}), r"bc: keys must be exactly.*missing \['y\+'\]"),
    (dict(bc={**BC, "z+": 0.0}), r"unknown \['z\+'\]"),
    (dict(bc={**BC, "y+": "wall"}), r"bc\['y\+'\]='wall': expected 'periodic', 'symmetry' or a pressure"),
    (dict(bc={**BC, "x+": float("nan")}), r"bc\['x\+'\]=nan: expected"),
    (dict(g_in=1.5), r"g_in=1.5: expected a fill fraction in \[0, 1\]"),
    (dict(dt=1e-3), r"h_old: required with dt"),
    (dict(h_old=H), r"h_old: given without dt"),
    (dict(h_old=H, h_older=H), r"h_old/h_older: given without dt"),
    (dict(dt=1e-3, h_old=H, g_old=np.full((8, 6), 2.0)), r"g_old: fill fraction must lie in \[0, 1\]"),
    (dict(dt=1e-3, h_old=H, h_older=-H), r"h_older: film thickness must be > 0"),
    (dict(dt=1e-3, h_old=H, h_older=H, g_older=np.full((8, 6), -0.1)), r"g_older: fill fraction must lie"),
    (dict(dt=1e-3, h_old=H, g_older=H), r"g_older: given without h_older"),
    (dict(tol=0), r"tol=0: expected a finite number > 0"),
    (dict(max_iter=0), r"max_iter=0: expected a whole number >= 1"),
    (dict(omega=2.0), r"omega=2.0: expected a number in \(0, 2\)"),
    (dict(p0=np.zeros((3, 3))), r"p0: expected shape \(8, 6\)"),
    (dict(fixed=np.zeros((8, 6))), r"fixed: expected a boolean array"),
    (dict(flow_factors="paper"), r"flow_factors='paper': expected None or a model"),
    (dict(bc={"x-": "symmetry", "x+": "symmetry", "y-": "symmetry", "y+": "symmetry"}, cavitation="none"),
     r"no fixed pressure anywhere"),
])
def test_bad_input_names_the_argument(kw, match):
    with pytest.raises(ValueError, match=match):
        call(**kw)


def test_non_convergence_raises_or_reports():
    # an explicit solver that runs out of sweeps says so ("auto" would finish by the Newton)
    kw = dict(h=np.full((40, 40), 10e-6) * (1 + np.linspace(0, 1, 40))[:, None], max_iter=8, tol=1e-12,
              solver="sor")
    with pytest.raises(ConvergenceError) as e:
        call(**kw)
    assert e.value.iterations == 8 and e.value.residual > 1e-12
    assert "did not converge" in str(e.value) and "max_iter" in str(e.value)
    sol = call(raise_on_failure=False, **kw)
    assert not sol.converged and sol.iterations == 8 and np.all(np.isfinite(sol.p))


def test_divergence_is_reported_not_silent_nan():
    # a factor far outside the SOR range on purpose: the iteration blows up, and the
    # solver must say so instead of returning inf/NaN
    from taichi_lube.film import FilmProblem, solvers

    h = np.full((40, 40), 10e-6) * (1 + np.linspace(0, 1, 40))[:, None]
    d = FilmProblem.build(h.shape, 1e-3, 1e-3, mu=0.01, bc=BC, cavitation="none").discretise(h, (1.0, 0.0))
    st = d.stencil
    with pytest.raises(ConvergenceError, match="non-finite values"):
        solvers._solve_taichi(d, np.zeros((40, 40)), np.ones((40, 40)), 1e-10, 100000, 2.6)


@pytest.mark.parametrize("shape", [(-3, 5), (0, 5), (10**6, 10**6), (32.5, 9), (True, 5), (5,), "5x5"])
def test_a_film_grid_shape_must_be_two_whole_counts_within_the_limit(shape):
    """Issue 41, 18: negative, empty, astronomical and fractional shapes were accepted (32.5
    truncated to 32)."""
    with pytest.raises(ValueError, match="shape"):
        FilmProblem.build(shape, 1e-3, 1e-3, mu=0.01, bc=BC)


def test_a_complex_film_is_refused_not_cut_to_its_real_part():
    problem = FilmProblem.build((6, 5), 1e-3, 1e-3, mu=0.01, bc=BC)
    with pytest.raises(ValueError, match="complex"):
        problem.thickness(np.full((6, 5), 1e-5 + 1e-6j))


def test_linearise_names_a_solution_of_another_grid():
    from taichi_lube.film import linearise, solve

    a = FilmProblem.build((6, 5), 1e-3, 1e-3, mu=0.01, bc=BC)
    b = FilmProblem.build((7, 5), 1e-3, 1e-3, mu=0.01, bc=BC)
    sol = solve(a, np.full((6, 5), 1e-5), (1.0, 0.0))
    with pytest.raises(ValueError, match="this problem's grid"):
        linearise(b, sol)


@pytest.mark.parametrize("case", [None, {}, "taichi_lube/cases/f8l413.toml"])
def test_simulate_names_what_it_needs(case):
    from taichi_lube import simulate

    with pytest.raises(TypeError, match="load_config"):
        simulate(case)

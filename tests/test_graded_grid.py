"""The axial grid graded toward the skirt's free lower edge (``numerics.axial_grading``): the
nodes, the film on them against closed forms at second order as on a uniform grid, every
solver the same answer, and the skirt's integrals on them."""

import math

import numpy as np
import pytest

from taichi_lube import ConfigError, load_config
from taichi_lube.film import FilmProblem, solve
from taichi_lube.film.skirt import SkirtGrid
from taichi_lube.grid import graded_arc, graded_axis, trapezoid_weights
from taichi_lube.reference import ReferenceSolutions as RS

SIDES = {"x-": "symmetry", "x+": "symmetry"}


def test_the_graded_angles():
    t = graded_arc(37, 4.0)
    d = np.diff(t)
    assert t[0] == 0.0 and t[-1] == np.pi and (np.diff(d) > 0).all()     # finer toward the thrust line
    assert 3.5 < d[-1] / d[0] < 4.0
    assert np.array_equal(graded_arc(73, 4.0)[::2], t)
    g = SkirtGrid.from_case(load_config(**{"numerics.theta_grading": 4.0, "numerics.axial_grading": 3.0}))
    assert g.graded_theta and g.graded
    # the skirt outside the relief (60-120 deg), exact although its edges fall between nodes
    assert 2 * g.area.sum() == pytest.approx(2 * (2 * math.pi / 3) * g.R * g.L, rel=1e-12)
    with pytest.raises(ConfigError, match="numerics.theta_grading=4.*full domain"):
        load_config(**{"numerics.theta_grading": 4.0, "numerics.domain": "full"})


def test_the_graded_nodes():
    y = graded_axis(0.07, 21, 4.0)
    d = np.diff(y)
    assert y[0] == 0.0 and y[-1] == 0.07 and (d > 0).all()
    assert (np.diff(d) < 0).all()                               # finer toward the lower edge
    assert 3.5 < d[0] / d[-1] < 4.0
    assert np.array_equal(graded_axis(0.07, 41, 4.0)[::2], y)   # they nest
    assert np.array_equal(graded_axis(0.07, 21, 1.0), np.linspace(0.0, 0.07, 21))


def _slider(n, ratio, solver="auto", backend="taichi"):
    """The inclined slider along y (the skirt's sliding direction) on a graded grid: its load
    over the closed form's, less one."""
    K, mu, U, B, h0 = 1.0, 0.01, 5.0, 0.01, 10e-6
    y = graded_axis(B, n + 1, ratio)
    h = np.repeat(RS.slider_gap(y / B, K=K, h0=h0)[None, :], 3, axis=0)
    pb = FilmProblem.build(h.shape, 1e-3, B / n, mu=mu, cavitation="none", y_nodes=y,
                           bc={**SIDES, "y-": 0.0, "y+": 0.0})
    sol = solve(pb, h, (0.0, U), tol=1e-11, solver=solver, backend=backend)
    return float(sol.p[1] @ trapezoid_weights(y)) / RS.slider_load(K=K, mu=mu, U=U, B=B, h0=h0) - 1.0, sol


@pytest.mark.parametrize("ratio", [1.0, 4.0, 12.0])
def test_the_slider_on_a_graded_grid_converges_at_second_order(ratio):
    err = {n: _slider(n, ratio)[0] for n in (50, 100)}
    assert abs(err[100]) < 5e-4
    assert math.log2(err[50] / err[100]) == pytest.approx(2.0, abs=0.15)


@pytest.mark.parametrize("ratio", [1.0, 6.0])
def test_the_slider_across_a_graded_x_axis_converges_at_second_order(ratio):
    """The same slider along x (the circumferential axis), on x nodes graded toward x = 0."""
    K, mu, U, B, h0 = 1.0, 0.01, 5.0, 0.01, 10e-6
    err = {}
    for n in (50, 100):
        x = B * graded_arc(n + 1, ratio) / np.pi
        h = np.repeat(RS.slider_gap(x / B, K=K, h0=h0)[:, None], 3, axis=1)
        pb = FilmProblem.build(h.shape, B / n, 1e-3, mu=mu, cavitation="none", x_nodes=x,
                               bc={"x-": 0.0, "x+": 0.0, "y-": "symmetry", "y+": "symmetry"})
        sol = solve(pb, h, (U, 0.0), tol=1e-11)
        err[n] = float(sol.p[:, 1] @ trapezoid_weights(x)) / RS.slider_load(K=K, mu=mu, U=U, B=B, h0=h0) - 1.0
    # coarser cells at the outlet, where the pressure falls steeply: a larger constant, the same order
    assert abs(err[100]) < (5e-4 if ratio == 1.0 else 1.5e-3)
    assert math.log2(err[50] / err[100]) == pytest.approx(2.0, abs=0.15)


def test_every_solver_solves_the_graded_film_alike():
    ref = _slider(64, 6.0, backend="scipy")[1].p
    for solver in ("sor", "multigrid"):
        p = _slider(64, 6.0, solver=solver)[1].p
        assert np.abs(p - ref).max() < 1e-8 * ref.max(), solver


def test_the_squeeze_film_on_a_graded_grid_is_exact():
    # a parabola in y: the finite volumes are exact on it on any grid
    L, mu, h0, hdot = 0.01, 0.01, 10e-6, -1e-3
    y = graded_axis(L, 21, 8.0)
    h = np.full((3, 21), h0)
    pb = FilmProblem.build(h.shape, 1e-3, L / 20, mu=mu, cavitation="none", y_nodes=y,
                           bc={**SIDES, "y-": 0.0, "y+": 0.0})
    dt = 1e-3
    sol = solve(pb, h, (0.0, 0.0), transient=pb.transient(dt, h - hdot * dt), tol=1e-12)
    exact = RS.squeeze_plates_pressure(y, L=L, mu=mu, h=h0, h_dot=hdot)
    np.testing.assert_allclose(sol.p[1], exact, rtol=0, atol=1e-9 * np.abs(exact).max())


def test_the_skirt_on_a_graded_grid():
    uniform = SkirtGrid.from_case(load_config())
    graded = SkirtGrid.from_case(load_config(**{"numerics.axial_grading": 6.0}))
    assert graded.graded and not uniform.graded
    assert graded.area.sum() == pytest.approx(uniform.area.sum(), rel=1e-12)       # the same skirt
    # the trapezoid integral of a field linear in y is exact on both
    f = 1.0 + graded.y / graded.L
    assert float((graded.area * f[None, :]).sum()) == pytest.approx(float((uniform.area * (1.0 + uniform.y / uniform.L)[None, :]).sum()), rel=1e-12)
    assert np.diff(graded.y)[-1] < np.diff(uniform.y)[-1] / 2


def test_a_grading_out_of_range_is_refused():
    for bad in (0.5, 80.0):
        with pytest.raises(ConfigError, match=f"numerics.axial_grading={bad:g}.*\\[1, 50\\]"):
            load_config(**{"numerics.axial_grading": bad})

"""solve_reynolds against closed forms, each at a stated grid and tolerance, and the
observed order of accuracy fitted over several grids (examples/convergence_study.py)."""

import math

import numpy as np
import pytest

from examples import convergence_study as cs
from taichi_lube import solve_reynolds
from taichi_lube.reference import ReferenceSolutions as RS

WIDE = {"y-": "symmetry", "y+": "symmetry"}


@pytest.mark.parametrize("backend", ["taichi", "scipy"])
def test_inclined_slider_load_peak_and_position(backend):
    # 200 cells: load within 1e-4, peak within 2e-4, peak position within one cell
    s = cs.SLIDER
    n = 200
    X = np.linspace(0, 1, n + 1)
    h = np.repeat(RS.slider_gap(X, K=s["K"], h0=s["h0"])[:, None], 3, axis=1)
    dx = s["B"] / n
    sol = solve_reynolds(h, dx, 1e-3, mu=s["mu"], U=(s["U"], 0.0), cavitation="none",
                         bc={"x-": 0.0, "x+": 0.0, **WIDE}, tol=1e-10, backend=backend)
    p = sol.p[:, 1]
    assert np.allclose(sol.p, p[:, None], rtol=0, atol=1e-9 * p.max())  # uniform across y
    load = np.trapezoid(p, dx=dx)
    assert load == pytest.approx(RS.slider_load(**s), rel=1e-4)
    xm, pm = RS.slider_peak(**s)
    assert p.max() == pytest.approx(pm, rel=2e-4)
    assert abs(X[np.argmax(p)] - xm) <= 1.0 / n


@pytest.mark.parametrize("backend", ["taichi", "scipy"])
def test_long_journal_full_sommerfeld_load_and_attitude(backend):
    # 192 cells over the circumference: load within 3e-4, attitude 90 deg within 0.05 deg
    s = cs.JOURNAL
    n = 192
    th = np.linspace(0, 2 * np.pi, n + 1)
    h = np.repeat((s["c"] * (1 + s["eps"] * np.cos(th)))[:, None], 2, axis=1)
    dx = s["R"] * 2 * np.pi / n
    sol = solve_reynolds(h, dx, 1e-3, mu=s["mu"], U=(s["U"], 0.0), cavitation="none",
                         bc={"x-": 0.0, "x+": 0.0, **WIDE}, tol=1e-10, backend=backend)
    p = sol.p[:-1, 0]
    w_sin = np.sum(p * np.sin(th[:-1])) * dx
    w_cos = np.sum(p * np.cos(th[:-1])) * dx
    assert w_sin == pytest.approx(RS.sommerfeld_load(**s)[1], rel=3e-4)
    attitude = np.degrees(np.arctan2(w_sin, -w_cos))
    assert attitude == pytest.approx(90.0, abs=0.05)
    pe = RS.sommerfeld_pressure(th, **s)
    assert np.abs(sol.p[:, 0] - pe).max() < 1e-3 * pe.max()


def test_short_journal_half_sommerfeld_approaches_ocvirk():
    # L/D = 0.05 on 256 x 33: load within 1% and attitude within 0.5 deg of Ocvirk; the
    # short-bearing error must fall about as (L/D)^2 from L/D = 0.1
    R, c, mu, U, eps = 0.02, 40e-6, 0.02, 5.0, 0.4
    nx, ny = 256, 33
    th = np.arange(nx) * 2 * np.pi / nx
    errs = []
    for LD in (0.1, 0.05):
        L = LD * 2 * R
        h = np.repeat((c * (1 + eps * np.cos(th)))[:, None], ny, axis=1)
        sol = solve_reynolds(h, 2 * np.pi * R / nx, L / (ny - 1), mu=mu, U=(U, 0.0),
                             bc={"x-": "periodic", "x+": "periodic", "y-": 0.0, "y+": 0.0},
                             cavitation="half-sommerfeld", tol=1e-10)
        assert sol.p.min() >= 0.0
        wz = np.full(ny, L / (ny - 1))
        wz[[0, -1]] /= 2
        area = np.outer(np.full(nx, 2 * np.pi * R / nx), wz)
        wc = np.sum(sol.p * np.cos(th)[:, None] * area)
        ws = np.sum(sol.p * np.sin(th)[:, None] * area)
        ec, es = RS.ocvirk_load(eps=eps, mu=mu, U=U, c=c, L=L)
        errs.append(abs(np.hypot(wc, ws) / np.hypot(ec, es) - 1))
        att, att_ref = np.degrees(np.arctan2(ws, -wc)), np.degrees(np.arctan2(es, -ec))
    assert errs[1] < 0.01
    assert abs(att - att_ref) < 0.5
    assert 2.5 < errs[0] / errs[1] < 5.5


def test_observed_order_is_two():
    for fn in (cs.slider_errors, cs.journal_errors):
        dx, err = fn()
        assert len(dx) >= 3
        assert 1.9 < cs.fitted_order(dx, err) < 2.1


@pytest.mark.parametrize("scheme", ["euler", "bdf2"])
def test_squeeze_film_time_order(scheme):
    # plates oscillating in full film, h = h0 (1 + A sin(w t)): the pressure at t* against the
    # closed form at three steps. The y-discretisation is exact for the parabola, so what is
    # left is the squeeze rate's time error, whose leading term is known: backward Euler's
    # (dt/2) h''/h' = (dt/2) w tan(w t*), BDF2's (dt^2/3) (d3h/dt3)/h' = -(dt^2/3) w^2
    L, mu, h0, A, T = 0.02, 0.01, 10e-6, 0.3, 1e-2
    w = 2 * np.pi / T
    ny = 41
    y = np.linspace(0.0, L, ny)

    def gap(t):
        return h0 * (1.0 + A * np.sin(w * t))

    t_end = 0.1 * T
    exact = RS.squeeze_plates_pressure(y, L=L, mu=mu, h=gap(t_end), h_dot=h0 * A * w * np.cos(w * t_end))
    bc = {"x-": "symmetry", "x+": "symmetry", "y-": 0.0, "y+": 0.0}
    dts, errs = [], []
    for n in (30, 60, 120):
        dt = t_end / n
        hist = [np.full((3, ny), gap(k * dt)) for k in range(n + 1)]
        older = {} if scheme == "euler" else dict(h_older=hist[n - 2])
        sol = solve_reynolds(hist[n], 1e-3, L / (ny - 1), mu=mu, U=(0.0, 0.0), bc=bc, cavitation="none",
                             dt=dt, h_old=hist[n - 1], tol=1e-12, **older)
        dts.append(dt)
        errs.append(np.abs(sol.p[1] - exact).max() / np.abs(exact).max())
    lead = dts[-1] / 2 * w * np.tan(w * t_end) if scheme == "euler" else dts[-1] ** 2 / 3 * w ** 2
    assert cs.fitted_order(dts, errs) == pytest.approx(1.0 if scheme == "euler" else 2.0, abs=0.05)
    assert errs[-1] == pytest.approx(lead, rel=0.02)


@pytest.mark.parametrize("backend", ["taichi", "scipy"])
def test_starved_inclined_slider_against_its_closed_form(backend):
    """The inclined slider fed a layer of oil half-way between the outlet gap and what it takes
    (``g_fixed`` at the inlet node, JFO): the inlet zone carries the layer at p = 0 up to the
    meniscus, then a shorter slider's full film (``ReferenceSolutions.starved_slider``). The
    meniscus lies within a cell, so the load converges at first order: 2.7% and 1.3% low at 200
    and 400 cells. The fill of the inlet zone is the layer's h_oil/h; fed the whole flux, the
    film is the flooded one exactly."""
    from taichi_lube.film import FilmProblem, solve
    from taichi_lube.film.problem import Edges, Pressure, Symmetry

    K, mu, U, B, h0 = 1.0, 0.01, 5.0, 0.01, 10e-6
    h_oil = h0 + 0.5 * (2 * h0 * (1 + K) / (2 + K) - h0)
    ny = 5 if backend == "taichi" else 3          # a strip of 3 goes to the host path anyway
    err = {}
    for n in (200, 400):
        X = np.linspace(0, 1, n + 1)
        h = np.repeat(RS.slider_gap(X, K=K, h0=h0)[:, None], ny, axis=1)
        pr, gr, Xm = RS.starved_slider(X, K=K, mu=mu, U=U, B=B, h0=h0, h_oil=h_oil)
        pb = FilmProblem.build(h.shape, B / n, 1e-3, mu=mu, bc=Edges(Pressure(0.0), Pressure(0.0), Symmetry(),
                                                                        Symmetry()))
        fill = np.ones(h.shape)
        fill[0] = h_oil / h[0]
        sol = solve(pb, h, (U, 0.0), g_fixed=fill, tol=1e-10, backend=backend)
        p, g = sol.p[:, 1], sol.g[:, 1]
        load = np.trapezoid(p, dx=B / n)
        err[n] = load / np.trapezoid(pr, dx=B / n) - 1.0
        meniscus = X[np.argmax(g >= 1.0 - 1e-12)]
        assert abs(meniscus - Xm) <= 1.5 / n
        inlet = X < Xm - 2.0 / n
        assert np.abs(g[inlet] - gr[inlet]).max() < 1e-3 and np.abs(p[inlet]).max() < 1e-6 * p.max()
        if n == 400:
            flooded = solve(pb, h, (U, 0.0), tol=1e-10, backend=backend)
            same = solve(pb, h, (U, 0.0), g_fixed=1.0, tol=1e-10, backend=backend)
            assert np.array_equal(flooded.p, same.p) and np.array_equal(flooded.g, same.g)
            assert np.trapezoid(flooded.p[:, 1], dx=B / n) > 2.0 * load      # starving costs load
    assert abs(err[400]) < 0.015
    assert math.log2(err[200] / err[400]) == pytest.approx(1.0, abs=0.1)


def _variable_viscosity_slider_load(mu, gap, U, B):
    """The load per unit width of a slider on [0, B] of the gap ``gap(x)`` and the viscosity
    ``mu(x)``, p = 0 at both ends: the 1-D equation integrates to p' = 12 mu (U h/2 - q)/h^3 with
    q = (U/2) int mu/h^2 / int mu/h^3, and the load int p dx = int (B - x) p'(x) dx, by adaptive
    quadrature."""
    from scipy.integrate import quad

    q = 0.5 * U * quad(lambda x: mu(x) / gap(x) ** 2, 0, B)[0] / quad(lambda x: mu(x) / gap(x) ** 3, 0, B)[0]
    return quad(lambda x: (B - x) * 12.0 * mu(x) * (0.5 * U * gap(x) - q) / gap(x) ** 3, 0, B,
                epsabs=0, epsrel=1e-12)[0]


def test_slider_with_a_viscosity_that_varies_along_it():
    """The inclined slider with mu = mu0 exp(beta x), the viscosity field of a film whose
    temperature falls along it: the 1-D Reynolds equation integrates to
    p(x) = int_0^x 12 mu (U h/2 - q)/h^3 with q = (U/2) int mu/h^2 / int mu/h^3 (p = 0 at both
    ends), evaluated here by adaptive quadrature. The solver's load converges to it at second
    order, as with a constant viscosity."""
    K, mu0, U, B, h0, beta = 1.0, 0.01, 5.0, 0.01, 10e-6, 150.0       # mu grows 4.5-fold along it
    gap = lambda x: h0 * (1.0 + K * (1.0 - x / B))                    # noqa: E731
    mu = lambda x: mu0 * np.exp(beta * x)                              # noqa: E731
    load = _variable_viscosity_slider_load(mu, gap, U, B)
    err = {}
    for n in (100, 200):
        X = np.linspace(0, B, n + 1)
        h = np.repeat(gap(X)[:, None], 3, axis=1)
        sol = solve_reynolds(h, B / n, 1e-3, mu=np.repeat(mu(X)[:, None], 3, axis=1), U=(U, 0.0),
                             cavitation="none", bc={"x-": 0.0, "x+": 0.0, **WIDE}, tol=1e-10)
        err[n] = np.trapezoid(sol.p[:, 1], dx=B / n) / load - 1.0
    assert abs(err[200]) < 2e-4
    assert math.log2(err[100] / err[200]) == pytest.approx(2.0, abs=0.15)


@pytest.mark.parametrize("backend", ["taichi", "scipy"])
def test_slider_with_cross_shear_thinning(backend):
    """The inclined slider of a shear-thinning oil (``film.viscosity.CrossThinning``): at the
    Couette shear rate U/h the viscosity is mu0 phi(U/h(x)), a viscosity that varies along the
    slider with the gap, so the quadrature of the 1-D equation above is its answer. Here the
    thinning takes 15% (inlet) to 20% (outlet) off; the solver builds it from h and U itself, and
    converges to the quadrature at second order."""
    from taichi_lube.film import FilmProblem, solve
    from taichi_lube.film.viscosity import CrossThinning, cross_factor

    K, mu0, U, B, h0 = 1.0, 0.01, 5.0, 0.01, 10e-6
    thin = CrossThinning(ratio=0.6, critical_shear_rate=5e5, exponent=0.8)
    gap = lambda x: h0 * (1.0 + K * (1.0 - x / B))                    # noqa: E731
    mu = lambda x: mu0 * cross_factor(U / gap(x), 0.6, 5e5, 0.8)       # noqa: E731
    assert 0.19 < 1 - mu(B) / mu0 < 0.21 and 0.13 < 1 - mu(0) / mu0 < 0.16
    load = _variable_viscosity_slider_load(mu, gap, U, B)
    err = {}
    for n in (100, 200):
        X = np.linspace(0, B, n + 1)
        h = np.repeat(gap(X)[:, None], 3, axis=1)
        pb = FilmProblem.build(h.shape, B / n, 1e-3, mu=mu0, cavitation="none", thinning=thin,
                               bc={"x-": 0.0, "x+": 0.0, **WIDE})
        sol = solve(pb, h, (U, 0.0), tol=1e-10, backend=backend)
        err[n] = np.trapezoid(sol.p[:, 1], dx=B / n) / load - 1.0
        # the shear stress takes the same viscosity
        np.testing.assert_allclose(pb.viscosity(sol.p, h, sol.U)[:, 1], mu(X), rtol=1e-14)
    assert abs(err[200]) < 2e-4
    assert math.log2(err[100] / err[200]) == pytest.approx(2.0, abs=0.15)


@pytest.mark.parametrize("backend", ["taichi", "scipy"])
def test_slider_with_barus_viscosity_against_a_shooting_solution(backend):
    """The inclined slider with mu0 exp(alpha p), alpha p reaching 0.5 (the film's viscosity
    up 65% at the peak): the 1-D equation dp/dx = 12 mu0 exp(alpha p)(U h/2 - q)/h^3 with
    p(0) = p(B) = 0, integrated by an adaptive ODE solver and shot on the flux q, an answer
    that knows nothing of the reduced pressure the solver uses. The load converges to it at
    second order; at alpha = 0 the solve is the isoviscous one, bit for bit."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    K, mu0, U, B, h0 = 1.0, 0.01, 5.0, 0.01, 10e-6
    alpha = 0.5 / RS.slider_peak(K=K, mu=mu0, U=U, B=B, h0=h0)[1]
    gap = lambda x: h0 * (1.0 + K * (1.0 - x / B))                    # noqa: E731

    def shoot(q):
        rhs = lambda x, y: [12.0 * mu0 * np.exp(alpha * y[0]) * (0.5 * U * gap(x) - q) / gap(x) ** 3, y[0]]  # noqa: E731
        return solve_ivp(rhs, (0.0, B), [0.0, 0.0], rtol=1e-11, atol=1e-14 * B * 1e7)

    q_iso = U * gap(0.0) * h0 / (gap(0.0) + h0)
    q = brentq(lambda q: shoot(q).y[0, -1], 0.8 * q_iso, 1.0 * q_iso, xtol=1e-18, rtol=1e-14)
    load = shoot(q).y[1, -1]
    err = {}
    for n in (100, 200):
        X = np.linspace(0, B, n + 1)
        h = np.repeat(gap(X)[:, None], 3, axis=1)
        kw = dict(mu=mu0, U=(U, 0.0), cavitation="none", bc={"x-": 0.0, "x+": 0.0, **WIDE}, tol=1e-10,
                  backend=backend)
        sol = solve_reynolds(h, B / n, 1e-3, alpha=alpha, **kw)
        err[n] = np.trapezoid(sol.p[:, 1], dx=B / n) / load - 1.0
        if n == 200:
            iso, zero = solve_reynolds(h, B / n, 1e-3, **kw), solve_reynolds(h, B / n, 1e-3, alpha=0.0, **kw)
            assert np.array_equal(iso.p, zero.p)
            assert np.trapezoid(iso.p[:, 1], dx=B / n) < 0.9 * load      # the pressure's own viscosity lifts it
    assert abs(err[200]) < 3e-4
    assert math.log2(err[100] / err[200]) == pytest.approx(2.0, abs=0.15)

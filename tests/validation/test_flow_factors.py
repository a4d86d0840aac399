"""Waviness flow factors: the sinusoidal averages against direct averaging over a
wavelength, and against a fine-scale Reynolds solve that resolves every ridge."""

import numpy as np
import pytest

from taichi_lube import solve_reynolds
from taichi_lube.film.flow_factors import FlowFactors, PaperWaviness, SinusoidalWaviness, Smooth


@pytest.mark.parametrize("a", [0.0, 0.2, 0.5, 0.8])
def test_sinusoidal_factors_equal_direct_averages(a):
    hbar = 10e-6
    s = np.linspace(0, 2 * np.pi, 200001)[:-1]
    hl = hbar * (1 + a * np.sin(s))
    ff = SinusoidalWaviness(a * hbar)(np.array([hbar]))
    assert ff.phi_x[0] == pytest.approx(np.mean(hl ** 3) / hbar ** 3, rel=1e-10)
    assert ff.phi_y[0] == pytest.approx(1 / (hbar ** 3 * np.mean(hl ** -3.0)), rel=1e-8)
    assert ff.hc_y[0] == pytest.approx(np.mean(hl ** -2.0) / np.mean(hl ** -3.0), rel=1e-8)


def test_factors_bounded_at_and_beyond_contact():
    h = np.array([20e-6, 12e-6, 8e-6, 1e-6])
    for model in (PaperWaviness(12e-6), SinusoidalWaviness(12e-6)):
        ff = model(h)
        for arr in (ff.phi_x, ff.phi_y, ff.hc_x, ff.hc_y):
            assert np.all(np.isfinite(arr)) and np.all(arr >= 0)
        assert np.all(ff.phi_y[1:] == 0.0) and np.all(ff.hc_y[1:] == 0.0)   # channels closed
        assert ff.phi_y[0] < 1 < ff.phi_x[0]


def test_smooth_is_identity():
    h = np.linspace(1e-6, 2e-5, 5)
    ff = Smooth()(h)
    assert np.all(ff.phi_x == 1) and np.all(ff.hc_y == h)


def test_averaged_slider_matches_ridge_resolved_slider():
    """Slider sliding across circumferential ridges (along y): the average equation with
    the sinusoidal factors must give the load that ridge-resolved solves tend to as the
    wavelength shrinks (O(lambda), so Richardson-extrapolated from 40 and 80 ridges). This
    also fixes the sign of the shear-flow term: hc_y < h."""
    B, h0, K, mu, U = 0.01, 10e-6, 1.0, 0.01, 1.0
    amp = 4e-6
    bc = {"x-": "symmetry", "x+": "symmetry", "y-": 0.0, "y+": 0.0}
    fine = []
    for ridges in (40, 80):
        n = ridges * 64 + 1          # 64 nodes per wavelength
        y = np.linspace(0, B, n)
        h = h0 * (1 + K * (1 - y / B)) + amp * np.sin(2 * np.pi * y * ridges / B)
        s = solve_reynolds(h[None, :], 1.0, B / (n - 1), mu=mu, U=(0.0, U), bc=bc,
                           cavitation="none", backend="scipy")
        fine.append(np.trapezoid(s.p[0], dx=B / (n - 1)))
    w_limit = 2 * fine[1] - fine[0]
    m = 201                           # averaged: a grid that does not see the ridges
    yc = np.linspace(0, B, m)
    hc = h0 * (1 + K * (1 - yc / B))
    flipped = lambda h: FlowFactors(*(lambda f: (f.phi_x, f.phi_y, h, 2 * h - f.hc_y))(SinusoidalWaviness(amp)(h)))  # noqa: E731
    loads = {}
    for name, ff in (("sinusoidal", SinusoidalWaviness(amp)), ("flipped", flipped), ("smooth", None)):
        s = solve_reynolds(hc[None, :], 1.0, B / (m - 1), mu=mu, U=(0.0, U), bc=bc,
                           cavitation="none", flow_factors=ff, backend="scipy")
        loads[name] = np.trapezoid(s.p[0], dx=B / (m - 1))
    assert loads["sinusoidal"] == pytest.approx(w_limit, rel=5e-3)
    assert abs(loads["flipped"] / w_limit - 1) > 0.1       # the other sign is clearly wrong
    assert abs(loads["smooth"] / w_limit - 1) > 0.1


@pytest.mark.parametrize("a", [0.0, 0.3, 0.6, 0.9])
def test_sinusoidal_shear_factors_equal_direct_averages(a):
    """Eq. 14 on the liner, averaged over one wavelength of the local 1-D flow (constant flux,
    mean gradient G), against the closed-form factors."""
    hbar, mu, U, G = 10e-6, 0.01, 5.0, -3e9
    s = np.linspace(0, 2 * np.pi, 400001)[:-1]
    hl = hbar * (1 + a * np.sin(s))
    q = 0.5 * U * np.mean(hl ** -2.0) / np.mean(hl ** -3.0) - G / (12 * mu * np.mean(hl ** -3.0))
    dpdy = 12 * mu * (0.5 * U * hl - q) / hl ** 3
    assert np.mean(dpdy) == pytest.approx(G, rel=1e-9)
    tau_liner = np.mean(mu * U / hl + 0.5 * hl * dpdy)
    sf = SinusoidalWaviness(a * hbar).shear(np.array([hbar]))
    model = mu * U / hbar * (sf.phi_f[0] + sf.phi_fs[0]) + 0.5 * hbar * sf.phi_fp[0] * G
    assert model == pytest.approx(tau_liner, rel=1e-8)
    assert sf.phi_f[0] == pytest.approx(hbar * np.mean(1 / hl), rel=1e-8)


def test_paper_shear_factors_follow_its_flow_factors():
    """The paper's eq. 6 has (hc_y/h)^2/phi_y = 1, so phi_f + phi_fs = 4 phi_f - 3 and
    phi_fp = hc_y/h; to second order in a = Omega/h, phi_f + phi_fs is the sinusoid's (phi_fp
    is eq. 6's hc_y/h, which differs from the sinusoid's at second order, as its flux does)."""
    h = np.array([40e-6, 20e-6, 14e-6, 12e-6, 6e-6])
    m = PaperWaviness(12e-6)
    ff, sf = m(h), m.shear(h)
    np.testing.assert_allclose(sf.phi_f + sf.phi_fs, 4 * sf.phi_f - 3, rtol=1e-12)
    np.testing.assert_allclose(sf.phi_fp, ff.hc_y / h, rtol=1e-12)
    assert np.all(np.isfinite(sf.phi_f + sf.phi_fs)) and (sf.phi_f + sf.phi_fs)[-1] == pytest.approx(3.0)
    for a in (0.05, 0.1):
        hh = np.array([1.0])
        p, s = PaperWaviness(a).shear(hh), SinusoidalWaviness(a).shear(hh)
        assert abs((p.phi_f + p.phi_fs - s.phi_f - s.phi_fs)[0]) < 2 * a ** 4


def test_sinusoidal_shear_bounded_at_contact():
    sf = SinusoidalWaviness(12e-6).shear(np.array([12e-6, 8e-6]))
    assert np.all(np.isfinite(sf.phi_f)) and sf.phi_f.max() == pytest.approx(1 / np.sqrt(1 - 0.99 ** 2))


def test_shear_of_averaged_slider_matches_ridge_resolved_slider():
    """The friction of the averaged equation against a slider that resolves every ridge
    (Richardson from 40 and 80 ridges): the liner's shear (eq. 14), and the force on the wavy
    stationary wall, its shear plus the pressure on the ridges' flanks, each computed directly
    from the resolved flow. Smooth shear factors miss both by more than 10%."""
    from taichi_lube.film.skirt import SkirtGrid, film_loads

    B, h0, K, mu, U = 0.01, 10e-6, 1.0, 0.01, 1.0
    amp = 4e-6
    bc = {"x-": "symmetry", "x+": "symmetry", "y-": 0.0, "y+": 0.0}
    liner, wall = [], []
    for ridges in (40, 80):
        n = ridges * 64 + 1
        y = np.linspace(0, B, n)
        w = amp * np.sin(2 * np.pi * y * ridges / B)
        h = h0 * (1 + K * (1 - y / B)) + w
        p = solve_reynolds(h[None, :], 1.0, B / (n - 1), mu=mu, U=(0.0, U), bc=bc,
                           cavitation="none", backend="scipy").p[0]
        dp = np.gradient(p, y)
        liner.append(np.trapezoid(mu * U / h + 0.5 * h * dp, y))
        dw = 2 * np.pi * ridges / B * amp * np.cos(2 * np.pi * y * ridges / B)
        wall.append(np.trapezoid(mu * U / h - 0.5 * h * dp - p * dw, y))
    liner_limit, wall_limit = 2 * liner[1] - liner[0], 2 * wall[1] - wall[0]
    m = 401
    yc = np.linspace(0, B, m)
    hc = h0 * (1 + K * (1 - yc / B))
    # the averaged slider as a skirt grid of two circumferential nodes, width R pi = 1 m:
    # film_loads' friction is then -2 (trapezoid integral of the traction)
    wy = np.full(m, B / (m - 1))
    wy[[0, -1]] *= 0.5
    grid = SkirtGrid(theta=np.array([0.0, np.pi]), y=yc, R=1 / np.pi, L=B, f=np.zeros(m),
                     relief=np.zeros((2, m), bool), area=np.outer([0.5, 0.5], wy))
    for model, close in ((SinusoidalWaviness(amp), True), (None, False)):
        p = solve_reynolds(hc[None, :], 1.0, B / (m - 1), mu=mu, U=(0.0, U), bc=bc, cavitation="none",
                           flow_factors=model, backend="scipy").p[0]
        sf = (model or Smooth()).shear(hc)
        dp = np.gradient(p, yc)
        liner_avg = np.trapezoid(mu * U / hc * (sf.phi_f + sf.phi_fs) + 0.5 * hc * sf.phi_fp * dp, yc)
        P, H = np.vstack([p, p]), np.vstack([hc, hc])
        wall_avg = -0.5 * film_loads(grid, P, np.ones_like(P), H, mu, U, 0.0, 0.0, shear=sf).F_f
        for avg, limit in ((liner_avg, liner_limit), (wall_avg, wall_limit)):
            if close:
                assert avg == pytest.approx(limit, rel=5e-3)
            else:
                assert abs(avg / limit - 1) > 0.1

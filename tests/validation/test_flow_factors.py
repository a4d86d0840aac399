"""Waviness flow factors: the sinusoidal averages against direct averaging over a
wavelength, and against a fine-scale Reynolds solve that resolves every ridge."""

import numpy as np
import pytest

from taichi_lube import solve_reynolds
from taichi_lube.film.flow_factors import (SHEAR_A_MAX, FlowFactors, PaperWaviness, PrintedSignWaviness,
                                          SinusoidalWaviness, Smooth)


def gap(a, n=20000):
    """h/h_mean of a sinusoidal gap, 1 + a sin, at n equally spaced points of one wavelength: their
    means are the periodic rectangle rule, which converges exponentially."""
    return 1 + a * np.sin(2 * np.pi * np.arange(n) / n)


def resolved_liner_shear(a):
    """``(phi_f, phi_f + phi_fs, phi_fp)`` of eq. 14 from the local 1-D flow across one wavelength
    of a sinusoidal gap (h_mean = 1, mu = 1): constant flux ``q``, ``dp/dy = 12 (U h/2 - q)/h^3``
    with the mean gradient ``G``, and the liner's shear ``U/h + (h/2) dp/dy`` averaged; its
    Couette part (G = 0) is ``phi_f + phi_fs``, its Poiseuille part (U = 0) ``phi_fp G/2``."""
    h = gap(a)

    def shear(U, G):
        q = 0.5 * U * np.mean(h ** -2.0) / np.mean(h ** -3.0) - G / (12 * np.mean(h ** -3.0))
        dpdy = 12 * (0.5 * U * h - q) / h ** 3
        assert np.mean(dpdy) == pytest.approx(G, rel=1e-9, abs=1e-12)
        return np.mean(U / h + 0.5 * h * dpdy)

    return np.mean(1 / h), shear(1.0, 0.0), 2 * shear(0.0, 1.0)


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
    for name, ff in (("sinusoidal", SinusoidalWaviness(amp)), ("flipped", flipped), ("smooth", None),
                     ("paper", PaperWaviness(amp)), ("printed sign", PrintedSignWaviness(amp))):
        s = solve_reynolds(hc[None, :], 1.0, B / (m - 1), mu=mu, U=(0.0, U), bc=bc,
                           cavitation="none", flow_factors=ff, backend="scipy")
        loads[name] = np.trapezoid(s.p[0], dx=B / (m - 1))
    assert loads["sinusoidal"] == pytest.approx(w_limit, rel=5e-3)
    assert abs(loads["flipped"] / w_limit - 1) > 0.1       # the other sign is clearly wrong
    assert abs(loads["smooth"] / w_limit - 1) > 0.1
    # eq. 6 with the shear-flow sign as printed is off the ridge-resolved load as the flipped
    # sinusoid is, and further off than eq. 6 read with the exact average's sign
    assert abs(loads["printed sign"] / w_limit - 1) > 0.1
    assert abs(loads["paper"] / w_limit - 1) < abs(loads["printed sign"] / w_limit - 1)


@pytest.mark.parametrize("a", [0.0, 0.3, 0.6, 0.9])
def test_sinusoidal_shear_factors_equal_direct_averages(a):
    """Eq. 14 on the liner, averaged over one wavelength of the local 1-D flow, against the
    closed-form factors."""
    hbar = 10e-6
    sf = SinusoidalWaviness(a * hbar).shear(np.array([hbar]))
    phi_f, couette, phi_fp = resolved_liner_shear(a)
    assert sf.phi_f[0] == pytest.approx(phi_f, rel=1e-10)
    assert sf.phi_f[0] + sf.phi_fs[0] == pytest.approx(couette, rel=1e-10)
    assert sf.phi_fp[0] == pytest.approx(phi_fp, rel=1e-10)


def factors(model, h):
    """The factors of ``model`` at ``h``, each a ratio that is 1 for a smooth film:
    phi_x, phi_y, h_c/h, phi_f, phi_f + phi_fs, phi_fp."""
    ff, sf = model(h), model.shear(h)
    return {"phi_x": ff.phi_x, "phi_y": ff.phi_y, "hc_y/h": ff.hc_y / h, "phi_f": sf.phi_f,
            "phi_f+phi_fs": sf.phi_f + sf.phi_fs, "phi_fp": sf.phi_fp}


@pytest.mark.parametrize("model", [PaperWaviness, SinusoidalWaviness])
def test_factors_tend_to_the_smooth_film_at_second_order_and_move_one_way_toward_contact(model):
    """As a = Omega/h -> 0 every factor tends to the smooth film's 1, at second order: waviness
    of amplitude -Omega is the same surface shifted by half a wavelength, so a factor is even in
    a (its deviation from 1 falls fourfold as a halves). Toward contact (h from 20 Omega down
    to Omega) the flow along the ridges grows, the flow across them and the Couette transport
    shrink, and the liner's Couette shear grows, each monotonically."""
    amp = 12e-6
    for name, f in factors(model(amp), amp / np.array([0.04, 0.02, 0.01])).items():
        dev = f - 1
        assert np.all(dev != 0) and np.all(np.abs(dev) < 0.01), (name, dev)
        assert dev[0] / dev[1] == pytest.approx(4, rel=0.01) and dev[1] / dev[2] == pytest.approx(4, rel=0.01), name
    f = factors(model(amp), np.geomspace(20 * amp, amp, 60))
    assert all(np.all(np.isfinite(v)) for v in f.values())
    assert np.all(np.diff(f["phi_x"]) > 0) and np.all(f["phi_x"] > 1)
    for name in ("phi_y", "hc_y/h"):
        assert np.all(np.diff(f[name]) < 0) and np.all(f[name] < 1) and f[name][-1] == 0.0, name
    assert np.all(np.diff(f["phi_f+phi_fs"]) > 0) and np.all(f["phi_f+phi_fs"] > 1)


@pytest.mark.parametrize("model", [Smooth, PaperWaviness, SinusoidalWaviness])
def test_the_poiseuille_shear_is_the_couette_transport_by_reciprocity(model):
    """The liner's shear under a pressure gradient and the flux the sliding liner drags are the
    two cross terms of one linear Stokes flow, equal by reciprocity: phi_fp = h_c/h, as the
    resolved 1-D flow has it (checked here on the sinusoid), for every model, wherever the shear
    factors are not held (a <= SHEAR_A_MAX)."""
    for a in (0.3, 0.9):
        _, _, phi_fp = resolved_liner_shear(a)
        h = gap(a)
        assert phi_fp == pytest.approx(np.mean(h ** -2.0) / np.mean(h ** -3.0), rel=1e-12)
    h = np.geomspace(40e-6, 12e-6 / SHEAR_A_MAX, 9)
    m = model() if model is Smooth else model(12e-6)
    np.testing.assert_allclose(m.shear(h).phi_fp, m(h).hc_y / h, rtol=1e-12, atol=1e-15)


def test_paper_couette_shear_is_the_sinusoids_to_second_order():
    """Eq. 6's shear factors against the resolved sinusoid's: their sum phi_f + phi_fs, the
    liner's Couette shear, agrees at second order in a = Omega/h (the difference falls as a^4,
    16-fold as a halves), where eq. 6's flow factors themselves differ from the sinusoid's at
    second order (phi_x 1 + a^2 against 1 + 3 a^2/2)."""
    err = []
    for a in (0.1, 0.05, 0.025):
        paper = factors(PaperWaviness(a), np.array([1.0]))
        err.append(paper["phi_f+phi_fs"][0] - resolved_liner_shear(a)[1])
        assert abs(paper["phi_x"][0] - np.mean(gap(a) ** 3)) > 0.4 * a ** 2
    assert err[0] / err[1] == pytest.approx(16, rel=0.02) and err[1] / err[2] == pytest.approx(16, rel=0.02)
    assert abs(err[0]) < 2 * 0.1 ** 4


def test_sinusoidal_shear_at_contact_is_that_of_a_crest_gap_of_one_percent():
    """At and below h = Omega the sinusoidal shear factors are held at those of a gap whose crest
    leaves 1% of h (a = 0.99, module docstring): the resolved flow's at that gap, bounded at 7.1
    (phi_f) and 14.1 (phi_f + phi_fs)."""
    assert SHEAR_A_MAX == pytest.approx(1 - 0.01)
    phi_f, couette, phi_fp = resolved_liner_shear(1 - 0.01)
    for h in (12e-6, 8e-6):
        sf = SinusoidalWaviness(12e-6).shear(np.array([h]))
        assert sf.phi_f[0] == pytest.approx(phi_f, rel=1e-9) and sf.phi_fp[0] == pytest.approx(phi_fp, rel=1e-9)
        assert sf.phi_f[0] + sf.phi_fs[0] == pytest.approx(couette, rel=1e-9)
    assert phi_f == pytest.approx(7.1, abs=0.05) and couette == pytest.approx(14.1, abs=0.05)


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

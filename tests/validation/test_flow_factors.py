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

"""The closed forms themselves, checked by quadrature and by the 1-D flux balance."""

import math

import numpy as np
import pytest
from scipy import integrate

from taichi_lube.reference import ReferenceSolutions as RS

S = dict(K=1.3, mu=0.01, U=2.0, B=0.02, h0=8e-6)
J = dict(eps=0.55, mu=0.02, U=4.0, R=0.03, c=50e-6)


def test_slider_load_and_peak_by_quadrature():
    load, _ = integrate.quad(lambda X: RS.slider_pressure(X, **S), 0.0, 1.0, epsabs=0, epsrel=1e-13)
    assert load * S["B"] == pytest.approx(RS.slider_load(**S), rel=1e-10)
    X = np.linspace(0.0, 1.0, 200001)
    p = RS.slider_pressure(X, **S)
    xm, pm = RS.slider_peak(**S)
    assert X[np.argmax(p)] == pytest.approx(xm, abs=1e-5)
    assert p.max() == pytest.approx(pm, rel=1e-9)


def test_slider_satisfies_the_reynolds_flux_balance():
    # q = U h/2 - h^3/(12 mu) dp/dx must be constant along x
    X = np.linspace(0.0, 1.0, 20001)
    x = X * S["B"]
    h = RS.slider_gap(X, K=S["K"], h0=S["h0"])
    p = RS.slider_pressure(X, **S)
    q = S["U"] * h / 2 - h ** 3 / (12 * S["mu"]) * np.gradient(p, x, edge_order=2)
    assert np.ptp(q[5:-5]) / q.mean() < 1e-6
    assert p[0] == p[-1] == 0.0


def test_sommerfeld_flux_balance_and_load():
    th = np.linspace(0.0, 2 * np.pi, 40001)
    h = J["c"] * (1 + J["eps"] * np.cos(th))
    p = RS.sommerfeld_pressure(th, **J)
    q = J["U"] * h / 2 - h ** 3 / (12 * J["mu"]) * np.gradient(p, th * J["R"], edge_order=2)
    assert np.ptp(q[5:-5]) / q.mean() < 1e-6
    wc, ws = RS.sommerfeld_load(**J)
    f = lambda t, w: RS.sommerfeld_pressure(t, **J) * w(t) * J["R"]  # noqa: E731
    assert integrate.quad(f, 0, 2 * np.pi, args=(np.sin,), epsrel=1e-12)[0] == pytest.approx(ws, rel=1e-9)
    assert abs(integrate.quad(f, 0, 2 * np.pi, args=(np.cos,), epsabs=1e-9 * ws)[0]) < 1e-8 * ws
    assert wc == 0.0


def test_ocvirk_satisfies_short_bearing_equation_and_load():
    L = 0.01
    # d/dz(h^3/12mu dp/dz) = U/2 dh/dx exactly, for each theta
    th = 1.1
    z = np.linspace(-L / 2, L / 2, 2001)
    p = RS.ocvirk_pressure(th, z, L=L, **J)
    h = J["c"] * (1 + J["eps"] * math.cos(th))
    dhdx = -J["c"] * J["eps"] * math.sin(th) / J["R"]
    lhs = h ** 3 / (12 * J["mu"]) * np.gradient(np.gradient(p, z), z)
    assert np.allclose(lhs[5:-5], J["U"] / 2 * dhdx, rtol=1e-5)
    wc, ws = RS.ocvirk_load(eps=J["eps"], mu=J["mu"], U=J["U"], c=J["c"], L=L)
    for w, ref in ((np.cos, wc), (np.sin, ws)):
        val, _ = integrate.dblquad(lambda zz, t: RS.ocvirk_pressure(t, zz, L=L, **J) * w(t) * J["R"],
                                   0, np.pi, -L / 2, L / 2, epsrel=1e-11)
        assert val == pytest.approx(ref, rel=1e-8)

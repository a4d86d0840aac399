"""The film's linearised response dp/dh (film.linearise) against differences of
real solves, and the coupling's Woodbury preconditioner against the dense inverse it replaces."""

import numpy as np
import pytest

from taichi_lube import solve_reynolds


def _squeeze_film(cavitation):
    nx, ny = 37, 21
    x = np.linspace(0, 1, nx)[:, None]
    y = np.linspace(0, 1, ny)[None, :]
    h = 10e-6 * (1 + 0.7 * np.cos(2 * np.pi * y)) * (1 + 0.2 * x)
    kw = dict(mu=0.01, U=(0.0, 5.0), bc={"x-": "symmetry", "x+": "symmetry", "y-": 0.0, "y+": 0.0},
              cavitation=cavitation, dt=1e-4, h_old=h * 1.01)
    return h, 1e-3, 1e-3, kw, x, y


@pytest.mark.parametrize("cavitation", ["jfo", "none", "half-sommerfeld"])
def test_film_sensitivity_matches_differences_of_real_solves(cavitation):
    from taichi_lube.film import film_linearisation

    h, dx, dy, kw, x, y = _squeeze_film(cavitation)
    s = solve_reynolds(h, dx, dy, tol=1e-12, **kw)
    if cavitation == "jfo":
        assert 0.2 < (s.g < 1).mean() < 0.6           # a cavitated zone the linearisation keeps
    if cavitation == "half-sommerfeld":
        assert 0.2 < (s.p <= 0).mean() < 0.6          # a clipped zone beside the loaded one
    J = film_linearisation(s, h, dx, dy, **kw).dense()
    dh = 1e-4 * h * np.cos(5 * x) * np.sin(4 * y + 0.3)
    up = solve_reynolds(h + dh, dx, dy, tol=1e-12, p0=s.p, g0=s.g, **kw)
    dn = solve_reynolds(h - dh, dx, dy, tol=1e-12, p0=s.p, g0=s.g, **kw)
    fd = (up.p - dn.p).ravel() / 2.0
    assert np.abs(J @ dh.ravel() - fd).max() <= 1e-4 * np.abs(fd).max()


def test_woodbury_preconditioner_is_the_inverse_of_the_film_jacobian():
    from types import SimpleNamespace

    from taichi_lube.solid.coupling import Preconditioner
    from taichi_lube.film import film_linearisation

    h, dx, dy, kw, _, _ = _squeeze_film("jfo")
    s = solve_reynolds(h, dx, dy, tol=1e-12, **kw)
    lin = film_linearisation(s, h, dx, dy, **kw)
    n = h.size
    rng = np.random.default_rng(5)
    A = np.full(n, dx * dy)
    Q = rng.standard_normal((n, n))
    C = 1e-12 * (Q @ Q.T / n + np.eye(n))            # symmetric positive definite [m/N]
    el = SimpleNamespace(skirt=SimpleNamespace(C=C), area=A)
    pre = Preconditioner(el, h, s, lin)
    f = rng.standard_normal(n)
    M = np.eye(n) - (C * A) @ lin.dense()
    assert np.abs(M @ pre(f) - f).max() <= 1e-10 * np.abs(f).max()

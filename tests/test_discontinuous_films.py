"""Cavitation solves on films with steps and pockets (the standard JFO benchmark family, and what
a textured surface or a groove produces): the point-wise iteration stalls on them, and the
default solve must still converge (solver="auto" finishes by the smoothing Newton).

Each solution is checked independently of the solver that produced it: the mass flux through
every face, computed here from h and p (not from the solver's stencil), is one constant through
film and cavity; complementarity holds at every node; and the Taichi kernels, started from it,
find it converged (their residual is below tol before any sweep).
"""

import numpy as np
import pytest

from taichi_lube import solve_reynolds

MU, U, H1 = 0.01, 5.0, 10e-6
P0 = 6 * MU * U * 0.02 / H1 ** 2      # the slider's pressure scale [Pa]


def _agree(a, b):
    """Two solutions agree to 1e-6: p against the larger of its peak and 1e-3 of the slider's
    pressure scale (films whose exact pressure is 0 still carry the solver's tolerance), g absolutely."""
    return (np.abs(a.p - b.p).max() <= 1e-6 * max(b.p.max(), 1e-3 * P0)
            and np.abs(a.g - b.g).max() <= 1e-6)


def film(n, ratio, kind, ny=1, K=0.5):
    """A slider of n nodes (taper K) with pockets (depth ratio ``ratio``) or a step."""
    X = np.linspace(0.0, 1.0, n)
    K = 0.0 if kind == "parallel" else K     # parallel lands: every pocket cavitates
    base = H1 * (1 + K * (1 - X))
    if kind == "pocket":
        inside = (X > 0.05) & (X < 0.25)
    elif kind in ("texture", "parallel"):
        inside = np.zeros(n, bool)
        for k in range(5):
            inside |= (X > 0.1 + 0.15 * k) & (X < 0.17 + 0.15 * k)
    else:                                   # a step: the thick land first
        inside = X < 0.5
        base = np.full(n, H1)
    h = np.where(inside, ratio * base, base)
    if ny == 1:
        return h[:, None]
    wide = np.abs(np.linspace(-1, 1, ny)) < 0.6
    return np.where(wide[None, :], h[:, None], base[:, None] * np.ones(ny))


BCS = {
    "ambient": {"x-": 0.0, "x+": 0.0, "y-": "symmetry", "y+": "symmetry"},
    "fed-symmetric": {"x-": 2e5, "x+": "symmetry", "y-": "symmetry", "y+": "symmetry"},
}


def _face_flux(h, p, g, dx):
    """Mass flux per unit width [m^2/s] through the interior faces of a 1-D film: Poiseuille with
    the faces' mean h^3, Couette with the faces' mean h and g taken upwind (U > 0)."""
    h, p, g = h[:, 0], p[:, 0], g[:, 0]
    k = 0.5 * (h[:-1] ** 3 + h[1:] ** 3) / (12 * MU)
    return -k * np.diff(p) / dx + 0.25 * U * (h[:-1] + h[1:]) * g[:-1]


def _check(h, dx, dy, bc, sol, tol):
    p, g = sol.p, sol.g
    pmax = max(p.max(), 1.0)
    assert p.min() >= 0.0 and g.min() >= 0.0 and g.max() <= 1.0
    assert np.abs(p * (1 - g)).max() <= 1e-9 * pmax                  # complementarity
    again = solve_reynolds(h, dx, dy, mu=MU, U=(U, 0.0), bc=bc, solver="sor", tol=tol, p0=p, g0=g)
    assert again.iterations == 0                                       # the kernels' residual agrees


@pytest.mark.parametrize("n", [400, 997, 2000])
@pytest.mark.parametrize("ratio", [2, 3, 10])
@pytest.mark.parametrize("kind", ["pocket", "texture", "parallel", "step"])
@pytest.mark.parametrize("edges", list(BCS))
def test_strips_with_steps_and_pockets_converge_with_constant_flux(n, ratio, kind, edges):
    h = film(n, ratio, kind)
    dx, bc = 0.02 / (n - 1), BCS[edges]
    tol = 1e-9
    sol = solve_reynolds(h, dx, 1e-3, mu=MU, U=(U, 0.0), bc=bc, tol=tol)
    ref = solve_reynolds(h, dx, 1e-3, mu=MU, U=(U, 0.0), bc=bc, tol=tol, backend="scipy")
    assert sol.converged and ref.converged
    assert _agree(sol, ref)
    # one flux through film and cavity (a symmetry edge passes the Couette flux)
    q = _face_flux(h, sol.p, sol.g, dx)
    assert np.abs(q - q.mean()).max() <= 1e-7 * np.abs(q).max()
    if kind == "parallel" and edges == "ambient":
        assert (sol.g < 1).sum() > 0.1 * n                   # the pockets cavitate
    _check(h, dx, 1e-3, bc, sol, tol)


@pytest.mark.parametrize("ratio, kind", [(3, "pocket"), (10, "texture"), (2, "texture"), (10, "step")])
def test_two_dimensional_pockets_converge(ratio, kind):
    h = film(400, ratio, kind, ny=33, K=0.0 if ratio == 2 else 0.5)
    dx, dy = 0.02 / 399, 0.01 / 32
    bc = {"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0}
    tol = 1e-8
    sol = solve_reynolds(h, dx, dy, mu=MU, U=(U, 0.0), bc=bc, tol=tol)
    ref = solve_reynolds(h, dx, dy, mu=MU, U=(U, 0.0), bc=bc, tol=tol, backend="scipy")
    assert sol.converged and ref.converged
    assert _agree(sol, ref)
    _check(h, dx, dy, bc, sol, tol)


def test_the_projected_model_converges_on_pockets():
    h = film(400, 10, "texture", ny=33, K=0.0)
    dx, dy = 0.02 / 399, 0.01 / 32
    bc = {"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0}
    sol = solve_reynolds(h, dx, dy, mu=MU, U=(U, 0.0), bc=bc, cavitation="reynolds", tol=1e-8)
    ref = solve_reynolds(h, dx, dy, mu=MU, U=(U, 0.0), bc=bc, cavitation="reynolds", tol=1e-8, backend="scipy")
    assert sol.converged and _agree(sol, ref)
    assert sol.p.min() >= 0.0


def test_a_stalled_iteration_is_finished_by_the_newton(monkeypatch):
    # SOR alone stalls on this pocket; with the rule that sends stepped films to the Newton
    # switched off, "auto" runs SOR, detects the stall and finishes by the smoothing Newton
    from taichi_lube.film import tolerances

    monkeypatch.setattr(tolerances, "STEP_RATIO", np.inf)
    h = film(400, 10, "pocket", ny=33)
    dx, dy = 0.02 / 399, 0.01 / 32
    bc = {"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0}
    kw = dict(mu=MU, U=(U, 0.0), bc=bc, tol=1e-8)
    stalled = solve_reynolds(h, dx, dy, solver="sor", max_iter=20_000, raise_on_failure=False, **kw)
    assert not stalled.converged
    sol = solve_reynolds(h, dx, dy, **kw)
    assert sol.converged and sol.solver == "sor+newton"
    monkeypatch.undo()
    assert solve_reynolds(h, dx, dy, **kw).solver == "newton"           # the default route

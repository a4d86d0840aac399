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


@pytest.mark.parametrize("face", ["mean", "interpolated"])
@pytest.mark.parametrize("cavitation", ["jfo", "none", "half-sommerfeld"])
def test_film_sensitivity_matches_differences_of_real_solves(cavitation, face):
    from taichi_lube.film import film_linearisation

    h, dx, dy, kw, x, y = _squeeze_film(cavitation)
    kw["face_thickness"] = face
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


@pytest.mark.parametrize("face", ["mean", "interpolated"])
@pytest.mark.parametrize("bc, U, wavy, thin", [
    ({"x-": "symmetry", "x+": "symmetry", "y-": 0.0, "y+": 0.0}, (0.0, 5.0), False, False),
    ({"x-": 2e5, "x+": 0.0, "y-": "periodic", "y+": "periodic"}, (-4.0, 2.0), True, False),
    ({"x-": "symmetry", "x+": 0.0, "y-": 0.0, "y+": "symmetry"}, (2.0, 5.0), True, False),
    ({"x-": "symmetry", "x+": 0.0, "y-": 0.0, "y+": "symmetry"}, (2.0, 5.0), True, True),
    ({"x-": "symmetry", "x+": 0.0, "y-": 0.0, "y+": 0.0}, (2.0, 5.0), True, "graded"),
])
def test_thickness_jacobian_is_the_derivative_of_the_assembled_balance(bc, U, wavy, thin, face):
    """dR/dh from the balance's terms (``linearise.thickness_jacobian``) against central
    differences of the whole assembly, one node's h at a time, at a JFO solution with a
    cavitated zone: symmetry, fixed and periodic edges, upwinding either way along both axes,
    waviness flow factors, Cross's shear thinning (a viscosity that moves with h), graded x and
    y axes and the BDF2 squeeze; for both face rules (``FilmProblem.build(face_thickness=)``)."""
    import sys

    import taichi_lube.film.linearise  # noqa: F401  (the module: the package exports the function)
    from taichi_lube.film import solve
    from taichi_lube.film.discretisation import balance
    from taichi_lube.film.flow_factors import SinusoidalWaviness
    from taichi_lube.film.problem import FilmProblem

    L = sys.modules["taichi_lube.film.linearise"]
    nx, ny = 13, 9
    x = np.linspace(0, 1, nx)[:, None]
    y = np.linspace(0, 1, ny)[None, :]
    # the phase keeps the nodes off the cosine's symmetric samples, where the interpolated face's
    # two second differences would tie or vanish: its limiter's kinks, which no derivative has
    h = 10e-6 * (1 + 0.7 * np.cos(2 * np.pi * y + 0.3)) * (1 + 0.2 * x) * (1 + 0.1 * np.sin(6 * x))
    from taichi_lube.film.viscosity import CrossThinning

    from taichi_lube.grid import graded_axis

    graded = thin == "graded"
    pr = FilmProblem.build(h.shape, 1e-3, 1e-3, mu=0.01, bc=bc, cavitation="jfo",
                           flow_factors=SinusoidalWaviness(8e-6) if wavy else None,
                           thinning=CrossThinning(0.6, 3e5, 0.8) if thin is True else None,
                           y_nodes=graded_axis(8e-3, ny, 5.0) if graded else None,
                           x_nodes=12e-3 * graded_axis(1.0, nx, 3.0) if graded else None, face_thickness=face)
    tr = pr.transient(1e-4, 1.01 * h, None, 1.02 * h, None)
    s = solve(pr, h, U, transient=tr, tol=1e-11)
    assert (s.g < 1).any()
    d = pr.discretise(h, s.U, tr)
    B = L.thickness_jacobian(pr, d, h, s.U, s.p, s.g, tr).toarray()
    fd = np.empty_like(B)
    for k in range(h.size):
        e = np.zeros(h.size)
        e[k] = 1e-6 * h.ravel()[k]
        up = balance(pr.discretise(h + e.reshape(h.shape), s.U, tr).stencil, s.p, s.g)
        dn = balance(pr.discretise(h - e.reshape(h.shape), s.U, tr).stencil, s.p, s.g)
        fd[:, k] = (up - dn).ravel() / (2 * e[k])
    assert np.abs(B - fd).max() <= 1e-5 * np.abs(fd).max()


@pytest.mark.parametrize("operator", ["dense", "interpolated"])
@pytest.mark.parametrize("rank_tol", [None, 1e-14])
@pytest.mark.parametrize("with_contact", [False, True])
def test_woodbury_preconditioner_is_the_inverse_of_the_film_jacobian(operator, rank_tol, with_contact):
    """Both Woodbury forms (the exact one, and the low-rank one keeping every eigenpair) invert
    M = I - C A J S, for a dense compliance and for one on a coarser grid, interpolated."""
    from types import SimpleNamespace

    from taichi_lube.film import film_linearisation
    from taichi_lube.solid.coupling import Preconditioner
    from taichi_lube.grid import tensor_interpolation
    from taichi_lube.solid.deformation import InfluenceSum, InterpolatedSum

    h, dx, dy, kw, _, _ = _squeeze_film("jfo")
    s = solve_reynolds(h, dx, dy, tol=1e-12, **kw)
    lin = film_linearisation(s, h, dx, dy, **kw)
    n = h.size
    rng = np.random.default_rng(5)
    A = np.full(n, dx * dy)
    if operator == "dense":
        Q = rng.standard_normal((n, n))
        op = InfluenceSum(1e-12 * (Q @ Q.T / n + np.eye(n)), "numpy")     # SPD [m/N]
    else:
        nc = (h.shape[0] // 2 + 1, h.shape[1] // 2 + 1)
        Q = rng.standard_normal((nc[0] * nc[1],) * 2)
        P = tensor_interpolation(np.linspace(0, 1, nc[0]), np.linspace(0, 1, nc[1]),
                                 np.linspace(0, 1, h.shape[0]), np.linspace(0, 1, h.shape[1]))
        op = InterpolatedSum(P, InfluenceSum(1e-12 * (Q @ Q.T / Q.shape[0] + np.eye(Q.shape[0])), "numpy"))
    C = op.dense()
    S, contact = np.eye(n), None
    if with_contact:
        a = np.array([3, 17, 40])
        Qc = 0.3 * rng.standard_normal((n, a.size))
        S[:, a] -= Qc
        contact = (a, Qc)
    el = SimpleNamespace(skirt=op, area=A)
    pre = Preconditioner(el, h, s, lin, contact, rank_tol=rank_tol)
    f = rng.standard_normal(n)
    M = np.eye(n) - (C * A) @ lin.dense() @ S
    assert np.abs(M @ pre(f) - f).max() <= 1e-9 * np.abs(f).max()

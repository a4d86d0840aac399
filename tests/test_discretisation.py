"""The mass balance's numpy and Taichi forms (film/discretisation.py) agree term by term.

The numpy form assembles every node's coefficients (``stencil``) for the direct solver and the
linearisation; the Taichi form (``node_terms_ti``) computes a node's R0, aP, bP on the fly from
its neighbours. Evaluated at the same random fields, with the pressure terms alone (g = 0), the
Couette and squeeze terms alone (p = 0), and both, they must agree to round-off; the local
complementarity solution is compared through the residual field of each form.
"""

import zlib

import numpy as np
import pytest

from taichi_lube import runtime
from taichi_lube.film import FilmProblem, kernels
from taichi_lube.film.discretisation import MODE_LINEAR, r0, residual_field

BCS = {
    "bounded": {"x-": 1e5, "x+": 0.0, "y-": "symmetry", "y+": 2e4},
    "periodic-x": {"x-": "periodic", "x+": "periodic", "y-": 0.0, "y+": 0.0},
    "periodic-both": {"x-": "periodic", "x+": "periodic", "y-": "periodic", "y+": "periodic"},
    "symmetry-x": {"x-": "symmetry", "x+": "symmetry", "y-": 0.0, "y+": 3e4},
}


def _problem(bc, cavitation, seed, transient):
    rng = np.random.default_rng(seed)
    nx, ny = 17, 12
    h = 1e-5 * (1 + 0.5 * rng.random((nx, ny)))
    fixed = np.zeros((nx, ny), bool)
    fixed[5:7, 4:6] = True
    problem = FilmProblem.build((nx, ny), 1e-3, 0.6e-3, mu=0.01 * (1 + rng.random((nx, ny))), bc=BCS[bc],
                                cavitation=cavitation, fixed=fixed, p_fixed=5e4, g_in=0.8)
    tr = problem.transient(1e-4, h * (1 + 0.1 * rng.random((nx, ny))), rng.random((nx, ny))) if transient else None
    # a velocity with both signs of each component over the cases
    U = (rng.choice([-1, 1]) * 3.0, rng.choice([-1, 1]) * 1.5)
    d, st = problem.discretise(h, U, tr)
    return problem, d, st, rng


@pytest.fixture(autouse=True)
def _taichi():
    runtime.ensure_init()


def _taichi_terms(d, p, g):
    out = [np.zeros_like(p) for _ in range(3)]
    kernels.node_terms_field(p, g, d.kx, d.ky, d.hx, d.hy, d.sq, d.s0, 1.0 / d.x.d, 1.0 / d.y.d,
                             int(d.x.periodic), int(d.y.periodic), d.g_in, *out)
    return out


@pytest.mark.parametrize("transient", [False, True])
@pytest.mark.parametrize("bc", list(BCS))
def test_node_terms_agree_term_by_term(bc, transient):
    _, d, st, rng = _problem(bc, "jfo", zlib.crc32(bc.encode()) + transient, transient)
    p = 1e5 * rng.random(d.sq.shape)
    g = rng.random(d.sq.shape)
    free = d.fixed == 0
    for name, pp, gg in (("pressure terms", p, 0 * g), ("Couette and squeeze terms", 0 * p, g), ("all", p, g)):
        R0, aP, bP = _taichi_terms(d, np.ascontiguousarray(pp), np.ascontiguousarray(gg))
        ref = r0(st, pp, gg)
        scale = np.abs(st.aP * pp).max() + np.abs(st.bP).max() + np.abs(st.rc).max()
        assert np.abs(R0 - ref)[free].max() <= 1e-13 * scale, name
    assert np.allclose(aP, st.aP, rtol=1e-14, atol=0)
    assert np.allclose(bP, st.bP, rtol=1e-14, atol=1e-14 * np.abs(st.bP).max())


@pytest.mark.parametrize("cavitation", ["jfo", "reynolds", "none"])
@pytest.mark.parametrize("bc", ["bounded", "periodic-x"])
def test_local_solution_and_residual_agree(bc, cavitation):
    problem, d, st, rng = _problem(bc, cavitation, 7, True)
    # a state with full-film, cavitated and dry nodes
    p = np.where(rng.random(d.sq.shape) < 0.5, 0.0, 1e5 * rng.random(d.sq.shape))
    g = np.where(p > 0, 1.0, rng.random(d.sq.shape)) if problem.mode == 2 else np.ones_like(p)
    r = np.zeros_like(p)
    kernels.reynolds_residual_field(p, g, d.kx, d.ky, d.hx, d.hy, d.sq, d.s0, d.fixed, 1.0 / d.x.d, 1.0 / d.y.d,
                                    int(d.x.periodic), int(d.y.periodic), d.g_in, d.mode, d.p_cav, r)
    ref = residual_field(d, st, p, g)          # |aP (p_loc - p) + bP (g_loc - g)|, or |R| if linear
    assert np.abs(np.abs(r) - ref).max() <= 1e-12 * ref.max()
    assert (ref > 0).mean() > 0.25           # the comparison is not between zeros
    if d.mode != MODE_LINEAR:
        # the local solution is interior somewhere and at its bound elsewhere
        R0 = r0(st, p, g)
        assert ((R0 - st.bP) / st.aP < d.p_cav)[d.fixed == 0].any() and ((R0 - st.bP) / st.aP > d.p_cav).any()

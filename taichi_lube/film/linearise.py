"""The film solution's response to the film thickness, linearised: :func:`linearise`.

Units: dh [m], p [Pa], dp/dh [Pa/m]; fields flattened in C order over (nx, ny). The elastic
coupling's preconditioner (``solid/coupling.py``) uses it; ``tests/test_sensitivity.py``
checks it against central differences of real solves.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import tolerances as T
from .discretisation import MODE_JFO, MODE_PROJECTED, balance, neighbours, sparse_operators
from .inputs import film_thickness
from .problem import FilmProblem


def _axis_terms(dK, Hc, dHc, p, g, a, u, g_in, inv_w):
    """One axis's part of dR/dh (the axis first: arrays (n, m)), as three fields of
    coefficients: of the node's own h, its low neighbour's and its high neighbour's.

    R is linear in the nodal conductances K = phi h^3/(12 mu) and Couette heights Hc (faces
    average them: ``discretisation.faces``), so dR/dh = dR/dK dK/dh + dR/dHc dHc/dh with
    dR/dK and dR/dHc read off the balance at the solution's (p, g):

    - pressure: R_i += w_i/d [k_hi (p_hi - p_i) + k_lo (p_lo - p_i)], k_face = (K_a + K_b)/2;
    - Couette: R_i += w_i [f_lo g_up,lo - f_hi g_up,hi], f_face = u (Hc_a + Hc_b)/4, or
      u Hc_i/2 through a bounded edge, g upwind of the face (g_in entering through an edge).
    """
    n = dK.shape[0]
    idx = np.arange(n)
    lo, hi = (idx - 1) % n, (idx + 1) % n
    has_lo = np.ones(n, bool)
    has_hi = np.ones(n, bool)
    if not a.periodic:
        lo[0], hi[-1] = 0, n - 1
        has_lo[0] = has_hi[-1] = False
    w = inv_w[:, None]
    wl, wh = has_lo[:, None], has_hi[:, None]
    dp_lo = np.where(wl, p[lo] - p, 0.0)
    dp_hi = np.where(wh, p[hi] - p, 0.0)
    c = 0.5 * w / a.d
    own = c * (dp_lo + dp_hi) * dK
    low = c * dp_lo * dK[lo]
    high = c * dp_hi * dK[hi]
    if u != 0.0:
        # face heights' derivatives: interior faces share u/4 between their nodes, a bounded
        # edge's face is u/2 of its one node's
        f_lo = np.where(wl, 0.25 * u * (Hc[lo] + Hc), 0.5 * u * Hc)
        f_hi = np.where(wh, 0.25 * u * (Hc + Hc[hi]), 0.5 * u * Hc)
        g_lo = np.where(f_lo > 0.0, np.where(wl, g[lo], g_in), g)
        g_hi = np.where(f_hi > 0.0, g, np.where(wh, g[hi], g_in))
        s_lo = np.where(wl, 0.25 * u, 0.5 * u)
        s_hi = np.where(wh, 0.25 * u, 0.5 * u)
        own = own + w * (s_lo * g_lo - s_hi * g_hi) * dHc
        low = low + w * np.where(wl, 0.25 * u * g_lo, 0.0) * dHc[lo]
        high = high - w * np.where(wh, 0.25 * u * g_hi, 0.0) * dHc[hi]
    return own, low, high, lo, hi


def thickness_jacobian(problem: FilmProblem, d, h, U, p, g, transient):
    """dR/dh [1/s] (n, n, sparse CSR, C order) of the balance at (p, g), the film ``h`` [m]
    sliding at ``U`` (Ux, Uy) [m/s] and its discretisation ``d`` (``_axis_terms``; the squeeze
    adds -c_now g on the diagonal). The flow factors are differentiated pointwise, one-sided by
    ``LINEARISATION_STEP``: the differences coloured re-assemblies would take, from one more
    evaluation of the flow factors."""
    eps = T.LINEARISATION_STEP * h
    f0, f1 = problem.flow_factors(h), problem.flow_factors(h + eps)
    base0 = h ** 3 / (12.0 * problem.mu)
    base1 = (h + eps) ** 3 / (12.0 * problem.mu)
    k = np.arange(h.size).reshape(h.shape)
    rows, cols, vals = [], [], []
    for axis, a, u, phi, hc in ((0, d.x, U[0], "phi_x", "hc_x"), (1, d.y, U[1], "phi_y", "hc_y")):
        dK = (getattr(f1, phi) * base1 - getattr(f0, phi) * base0) / eps
        H0, H1 = getattr(f0, hc), getattr(f1, hc)
        dK, Hc, dHc, pa, ga, ka = (np.moveaxis(x, axis, 0) for x in (dK, H0, (H1 - H0) / eps, p, g, k))
        own, low, high, lo, hi = _axis_terms(dK, Hc, dHc, pa, ga, a, float(u), d.g_in, neighbours(a)[2])
        for coef, col in ((own, ka), (low, ka[lo]), (high, ka[hi])):
            rows.append(ka.ravel())
            cols.append(col.ravel())
            vals.append(coef.ravel())
    if transient is not None:
        rows.append(k.ravel())
        cols.append(k.ravel())
        vals.append(-transient.coefficients[0] * g.ravel())
    n = h.size
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


@dataclass(frozen=True)
class FilmLinearisation:
    """The discrete film problem linearised at a solution (``film_linearisation``):

    ``M z = -B dh``, z the response of the active unknowns (p on full-film nodes, then g on
    cavitated JFO nodes), dh [m] the film change at every node (C order); ``resp`` (n_p,) the
    node index of each p unknown, -1 where its pressure does not answer (half-Sommerfeld: clipped
    to p_cav). M (m, m) and B (m, n) are sparse.
    """

    M: object
    B: object
    resp: np.ndarray
    n: int

    def dense(self) -> np.ndarray:
        """dp/dh [Pa/m] (n, n)."""
        Z = spla.splu(self.M.tocsc()).solve(-self.B.toarray())
        J = np.zeros((self.n, self.n))
        on = self.resp >= 0
        J[self.resp[on]] = Z[: self.resp.size][on]
        return J


def linearise(problem: FilmProblem, sol) -> FilmLinearisation:
    """The response of the discrete solution ``sol`` (of ``solvers.solve(problem, ...)``, which
    records the film, velocity and transient state it solved) to the film thickness, linearised
    on its active set (the unknowns of the scipy path's last pass: p on full-film nodes, g on
    cavitated JFO nodes; nodes held at p_cav or fixed do not respond). dR/dh is
    ``thickness_jacobian``'s."""
    h, shape = sol.h, problem.shape
    d, st = problem.discretise(h, sol.U, sol.transient)
    p, g = np.asarray(sol.p, float), np.asarray(sol.g, float)
    n = h.size
    Ap, Ag = sparse_operators(d, st)
    free = (d.fixed == 0).ravel()
    if d.clip:
        # half-Sommerfeld: the film is the linear solve, clipped afterwards, so the pressures that
        # answer depend on h through the unclipped solution (its negative lobe too). dR/dh is taken
        # there: one Newton step of the linear balance from the clipped field recovers it
        R = balance(st, p, g).ravel()
        pf = p.ravel().copy()
        pf[free] -= spla.spsolve(Ap[free][:, free].tocsc(), R[free])
        p = pf.reshape(shape)
    B = thickness_jacobian(problem, d, h, sol.U, p, g, sol.transient)
    pf, gf = p.ravel(), g.ravel()
    if d.mode == MODE_JFO:
        up = free & (gf >= 1.0)
        ug = free & ~up & (st.bP.ravel() > 0.0) & (gf > 0.0)
    elif d.mode == MODE_PROJECTED:
        up = free & (pf > d.p_cav)
        ug = np.zeros_like(free)
    else:
        up = free.copy()
        ug = np.zeros_like(free)
    rowset = up | ug
    M = sp.hstack([Ap[:, up], Ag[:, ug]]).tocsc()[rowset]
    resp = np.flatnonzero(up)
    if d.clip:
        resp = np.where(np.asarray(sol.p, float).ravel()[resp] > d.p_cav, resp, -1)
    return FilmLinearisation(M.tocsc(), B[rowset].tocsr(), resp, n)


def film_linearisation(sol, h, dx, dy, *, mu, U, bc, cavitation="jfo", p_cav=0.0, g_in=1.0, dt=None,
                       h_old=None, g_old=None, h_older=None, g_older=None, flow_factors=None, fixed=None,
                       p_fixed=0.0) -> FilmLinearisation:
    """:func:`linearise` with the arguments of ``solve_reynolds`` (the one-call convenience)."""
    h = film_thickness("h", h)
    problem = FilmProblem.build(h.shape, dx, dy, mu=mu, bc=bc, cavitation=cavitation, p_cav=p_cav, g_in=g_in,
                                flow_factors=flow_factors, fixed=fixed, p_fixed=p_fixed)
    transient = None if dt is None else problem.transient(dt, h_old, g_old, h_older, g_older)
    return linearise(problem, replace(sol, h=h, U=problem.velocity(U), transient=transient))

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
from .discretisation import MODE_JFO, MODE_PROJECTED, Stencil, balance, sparse_operators
from .inputs import film_thickness
from .problem import FilmProblem


def _stencil_rows(st: Stencil, shape):
    """(5, n): the rows of R that h at node k enters (k and its four neighbours), C order;
    a repeat within a column (an edge node's missing neighbour is itself) is -1."""
    ny = shape[1]
    i, j = np.indices(shape)
    rows = np.stack([i * ny + j, st.iw[i] * ny + j, st.ie[i] * ny + j, i * ny + st.js[j],
                     i * ny + st.jn[j]]).reshape(5, -1)
    s = np.sort(rows, axis=0)
    s[1:][s[1:] == s[:-1]] = -1
    return s


def _colouring(rows, shape):
    """Node colours (C order) such that no two nodes of a colour share a row of ``rows``
    (``_stencil_rows``), so one assembly per colour gives those columns of dR/dh: the
    pattern (i + 2j) mod 5 where it holds, else greedy (a periodic axis whose length does
    not suit the pattern)."""
    n = rows.shape[1]
    i, j = np.indices(shape)
    colour = ((i + 2 * j) % 5).ravel()
    if all(np.bincount(rows[:, colour == c][rows[:, colour == c] >= 0], minlength=n).max() <= 1
           for c in range(5)):
        return colour
    taken: set = set()
    for k in range(n):
        own = [int(r) for r in rows[:, k] if r >= 0]
        c = 0
        while any((c, r) in taken for r in own):
            c += 1
        colour[k] = c
        taken.update((c, r) for r in own)
    return colour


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
    cavitated JFO nodes; nodes held at p_cav or fixed do not respond). dR/dh comes from
    coloured finite differences of the assembly, one per colour of ``_colouring``."""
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
    R0 = balance(st, p, g).ravel()
    rows5 = _stencil_rows(st, shape)
    colour = _colouring(rows5, shape)
    eps = T.LINEARISATION_STEP * h.ravel()
    rows, cols, vals = [], [], []
    for c in range(colour.max() + 1):
        on = colour == c
        hp = h + np.where(on, eps, 0.0).reshape(shape)
        stc = problem.discretise(hp, sol.U, sol.transient)[1]
        dR = balance(stc, p, g).ravel() - R0
        rr = rows5[:, on]
        kk = np.broadcast_to(np.flatnonzero(on), rr.shape)
        keep = rr >= 0
        rows.append(rr[keep])
        cols.append(kk[keep])
        vals.append(dR[rr[keep]] / eps[kk[keep]])
    B = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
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

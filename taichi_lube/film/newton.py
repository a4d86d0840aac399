"""A smoothing Newton method for the discrete cavitation problem, with a sparse direct inner
solve: robust where the point-wise iterations stall (films with steps and pockets).

Units SI; fields flattened in C order over (nx, ny); the balance R(p, g) = Ap p + Ag g + rc
[m/s] of ``discretisation.py``. Each free node carries one universal variable u [Pa] (after
Elrod, Giacopini et al. 2010 and the LCP of Almqvist et al. 2014):

    p = p_cav + u+,   u+ = max(u, 0),   u- = max(-u, 0)
    JFO, where the node's g enters R (bP > 0):     g = 1 - u- / c,  c = bP/aP [Pa]
    otherwise (projected model; JFO with bP = 0):  a slack aP u- added to R, g kept

so that the complementarity of the kernels' local solution (p >= p_cav, g <= 1, one of them
at its bound; or p >= p_cav, R <= 0, one of them zero) holds by construction, and the
problem is the piecewise-linear equation E(u) = R(p(u), g(u)) + slack = 0. It is solved by
Newton's method on its smoothed form (max(u, 0) -> (u + sqrt(u^2 + mu^2))/2), with mu driven
to 0 (continuation, as in Chen-Harker-Kanzow-Smale smoothing methods) and a backtracking line
search on |E/aP|^2; the last steps, at mu = 0, are exact Newton steps. Exact steps without
a line search (a primal-dual active-set method) are tried first, from the start given: from
the full film or a warm start they settle in a few (a cavity boundary moving by about a node a
step on the largest grids), and they find the solution nearest the start where the discrete
problem has more than one; where an active set comes back (the method cycles) the
continuation takes over. Nodes that
run dry (g would fall below 0) are held at g = 0 with R <= 0, and the solve repeats.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import ConvergenceError
from . import tolerances as T
from .balance import MODE_JFO, MODE_LINEAR
from .discretisation import Discretisation, Stencil, residual_field, sparse_operators


class _System:
    """E(u) of one discretisation over the free nodes (module docstring)."""

    def __init__(self, d: Discretisation, st: Stencil, p, g, dry):
        self.d = d
        Ap, Ag = sparse_operators(d, st)
        free = (d.fixed == 0).ravel()
        self.free = np.flatnonzero(free)
        self.aP = st.aP.ravel()[self.free]
        bP = st.bP.ravel()[self.free]
        self.jfo = d.mode == MODE_JFO
        # g an unknown where it enters R; dry nodes (g = 0, R <= 0) take the slack instead
        self.gnode = (bP > 0.0) & ~dry if self.jfo else np.zeros(self.free.size, bool)
        self.c = np.where(self.gnode, bP / self.aP, 1.0)
        self.Ap = Ap.tocsr()[self.free][:, self.free].tocsc()
        self.Ag = Ag.tocsr()[self.free][:, self.free].tocsc()
        # the known part of R: fixed nodes' p and g; the g kept on nodes without a g unknown
        p_known = np.where(free, 0.0, p.ravel())
        g_known = g.ravel().copy()
        if self.jfo:
            gf = g_known[self.free]
            gf[self.gnode] = 0.0
            gf[dry] = 0.0
            g_known[self.free] = gf
        else:
            g_known[free] = 1.0
        self.r_known = (Ap @ p_known + Ag @ g_known + st.rc.ravel())[self.free]
        self.r_known = self.r_known + self.Ap @ np.full(self.free.size, d.p_cav)

    def full_film(self):
        """u of the full film: the linear solve with g = 1 on every node [Pa]."""
        ones = np.where(self.gnode, 1.0, 0.0)
        return spla.spsolve(self.Ap, -(self.r_known + self.Ag @ ones))

    def split(self, u, mu):
        """(u+, u-) smoothed by mu [Pa], and their derivatives."""
        r = np.sqrt(u * u + mu * mu)
        up = 0.5 * (u + r)
        safe = np.where(r > 0.0, r, 1.0)
        dup = np.where(r > 0.0, 0.5 * (1.0 + u / safe), np.where(u > 0.0, 1.0, 0.0))
        return up, up - u, dup, dup - 1.0

    def equations(self, u, mu, jacobian=False):
        up, um, dup, dum = self.split(u, mu)
        G = self.gnode
        g = np.where(G, 1.0 - um / self.c, 0.0)
        slack = np.where(G, 0.0, self.aP * um)
        E = (self.Ap @ up + self.Ag @ g + self.r_known + slack) / self.aP
        if not jacobian:
            return E
        cols = sp.diags(dup)
        J = self.Ap @ cols + self.Ag @ sp.diags(np.where(G, -dum / self.c, 0.0)) \
            + sp.diags(np.where(G, 0.0, self.aP * dum))
        return E, (sp.diags(1.0 / self.aP) @ J).tocsc()

    def fields(self, u, p0, g0, dry):
        """Full (nx, ny) p and g at u (mu = 0)."""
        d = self.d
        up, um = np.maximum(u, 0.0), np.maximum(-u, 0.0)
        p = p0.ravel().copy()
        g = g0.ravel().copy()
        p[self.free] = d.p_cav + up
        if self.jfo:
            gf = g[self.free]
            gf[self.gnode] = 1.0 - um[self.gnode] / self.c[self.gnode]
            gf[dry] = 0.0
            g[self.free] = gf
        return p.reshape(d.fixed.shape), g.reshape(d.fixed.shape)


def _start(sysm: _System, p, g, cold):
    if cold:
        return sysm.full_film()
    pf = p.ravel()[sysm.free] - sysm.d.p_cav
    gf = g.ravel()[sysm.free]
    return np.where(pf > 0.0, pf, -sysm.c * np.clip(1.0 - gf, 0.0, None) if sysm.jfo else pf)


def _newton(sysm: _System, u, mu, target, max_iter, counts):
    """Newton steps on E at fixed mu until max |E| <= target (an array: per node [Pa])."""
    E, J = sysm.equations(u, mu, jacobian=True)
    for _ in range(max_iter):
        if np.all(np.abs(E) <= target):
            return u, True
        counts[0] += 1
        try:
            step = spla.splu(J).solve(-E)
        except RuntimeError:
            return u, False
        merit = float(E @ E)
        t = 1.0
        while True:
            Et = sysm.equations(u + t * step, mu)
            if float(Et @ Et) <= (1.0 - 2.0 * T.NEWTON_ARMIJO * t) * merit:
                break
            t *= 0.5
            if t < T.NEWTON_MIN_STEP:
                return u, False
        u = u + t * step
        E, J = sysm.equations(u, mu, jacobian=True)
    return u, bool(np.all(np.abs(E) <= target))


def _active_set(sysm: _System, u, target, max_steps, counts):
    """Exact Newton steps without a line search (a primal-dual active-set method): each solves
    the linear problem of the current active set; stops where E is below target, or where an
    active set comes back (the method cycles)."""
    seen = set()
    E, J = sysm.equations(u, 0.0, jacobian=True)
    for _ in range(max_steps):
        if np.all(np.abs(E) <= target):
            return u, True
        key = np.packbits(u > 0.0).tobytes()
        if key in seen:
            return u, False
        seen.add(key)
        counts[0] += 1
        try:
            u = u + spla.splu(J).solve(-E)
        except RuntimeError:
            return u, False
        E, J = sysm.equations(u, 0.0, jacobian=True)
    return u, bool(np.all(np.abs(E) <= target))


def solve_newton(d: Discretisation, st: Stencil, p, g, tol, cold=True):
    """Solve the discretised problem (``d.mode`` 1 or 2) from ``p``, ``g`` (``cold``: from the
    full film instead, and where that fails from ``p``, ``g`` themselves): return (p, g, Newton
    steps, relative residual). Raises ConvergenceError where the continuation does not reach
    ``tol``. The full film is the better start for most films; a starved inlet's is not (its
    inlet zone carries the oil at p_cav, where the full film has a deep negative lobe), and the
    plain start p = p_cav, g = 1 settles it (the 1-D starved slider from 150 cells)."""
    if d.mode == MODE_LINEAR:
        raise ValueError("solve_newton: the linear models are one direct solve")
    try:
        return _solve_newton(d, st, p, g, tol, cold)
    except ConvergenceError as first:
        if not cold:
            raise
        try:
            pf, gf, steps, res = _solve_newton(d, st, p, g, tol, False)
        except ConvergenceError:
            raise first from None
        return pf, gf, steps + first.iterations, res


def _solve_newton(d: Discretisation, st: Stencil, p, g, tol, cold):
    dry = np.zeros(int((d.fixed == 0).sum()), bool)
    counts = [0]
    res = np.inf
    for _ in range(T.NEWTON_DRY_PASSES):
        sysm = _System(d, st, p, g, dry)
        u0 = _start(sysm, p, g, cold)
        # exact active-set steps first: from a good start (the full film, or the last
        # solution) they settle in a few; where they stall, follow the smoothed path instead
        exact = T.NEWTON_TOL_FACTOR * tol * d.scale / sysm.aP      # |R| <= this share of tol
        u, ok = _active_set(sysm, u0, exact, T.NEWTON_ACTIVE_SET_STEPS, counts)
        if not ok:
            scale = max(float(np.abs(u0).max()), 1.0)
            u, mu = u0, T.NEWTON_MU0 * scale
            while mu > T.NEWTON_MU_END * scale:
                u, _ = _newton(sysm, u, mu, mu, T.NEWTON_STEPS_PER_MU, counts)
                mu *= T.NEWTON_MU_FACTOR
            u, ok = _newton(sysm, u, 0.0, exact, T.NEWTON_MAX_ITER, counts)
        pf, gf = sysm.fields(u, p, g, dry)
        went_dry = sysm.gnode & (gf.ravel()[sysm.free] < 0.0)
        if not went_dry.any():
            res = float(residual_field(d, pf, np.clip(gf, 0.0, 1.0)).max() / d.scale)
            if res <= tol:
                return pf, np.clip(gf, 0.0, 1.0), counts[0], res
            break
        dry |= went_dry
        p, g, cold = pf, np.clip(gf, 0.0, 1.0), False
    raise ConvergenceError(
        f"smoothing Newton (cavitation complementarity) reached relative residual {res:.3e} > tol "
        f"{tol:.1e} after {counts[0]} steps; check h, U and the edges for a problem without a solution "
        "(no fixed pressure, or a closed cavity that no fluid reaches)",
        iterations=counts[0], residual=res, tol=tol)

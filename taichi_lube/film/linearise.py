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
from .balance import MODE_JFO, MODE_PROJECTED
from .discretisation import balance, sparse_operators
from .inputs import film_thickness
from .workspace import workspace_of
from .problem import FilmProblem, one_call


def _face_derivatives(problem, h, U, axis, a, f0, f1, base0, base1, eps):
    """The faces' coefficients' derivatives by the nodal film along ``axis``, in the layout of
    axis 0 of the swapped view: ``(dk, dh, cols)``, entry ``[m, f]`` the derivative of face f's
    conductance and Couette coefficient by the film at node ``cols[m, f]`` (m over the nodes a
    face depends on). ``mean``: half the node's own derivative for each of the two nodes (a
    bounded axis's edge face, which is its node's, the whole); ``interpolated``: the face's own
    derivative at its thickness times the interpolation's weights (``face_thickness``)."""
    n, u = a.n, float(U[axis])
    if problem.face_thickness == "interpolated":
        from .discretisation import face_coefficients, thickness_at_faces

        hf, cols, W = thickness_at_faces(problem, h, axis, weights=True)
        step = T.LINEARISATION_STEP * hf
        k0, c0 = face_coefficients(problem, hf, U, axis)
        k1, c1 = face_coefficients(problem, hf + step, U, axis)
        dk, dc = (np.moveaxis((v1 - v0) / step, axis, 0) for v0, v1 in ((k0, k1), (c0, c1)))
        return dk[None] * W, dc[None] * W, cols
    phi, hc = ("phi_x", "hc_x") if axis == 0 else ("phi_y", "hc_y")
    dK = np.moveaxis((getattr(f1, phi) * base1 - getattr(f0, phi) * base0) / eps, axis, 0)
    dHc = np.moveaxis((getattr(f1, hc) - getattr(f0, hc)) / eps, axis, 0)
    f = np.arange(n + 1)
    cols = np.stack([(f - 1) % n, f % n]) if a.periodic else np.stack([np.clip(f - 1, 0, n - 1), np.clip(f, 0, n - 1)])
    dk = 0.5 * dK[cols]
    dh = 0.25 * u * dHc[cols]
    if not a.periodic:                      # the edge faces: no conductance, the node's Couette
        dk[:, [0, n]] = 0.0
        dh[:, [0, n]] = 0.0
        dh[1, 0] = 0.5 * u * dHc[0]
        dh[0, n] = 0.5 * u * dHc[n - 1]
    return dk, dh, cols


def thickness_jacobian(problem: FilmProblem, d, h, U, p, g, transient):
    """dR/dh [1/s] (n, n, sparse CSR, C order) of the balance at (p, g), the film ``h`` [m]
    sliding at ``U`` (Ux, Uy) [m/s] and its discretisation ``d``: the kernels' derivatives of
    each node's R by its face coefficients (``kernels.face_sensitivities``) times the faces'
    derivatives by the nodal film (``_face_derivatives``); the squeeze adds -c_now g on the
    diagonal. The flow factors are differentiated pointwise, one-sided by
    ``LINEARISATION_STEP``."""
    from . import kernels

    eps = T.LINEARISATION_STEP * h
    f0 = f1 = base0 = base1 = None
    if problem.face_thickness != "interpolated":
        f0, f1 = problem.flow_factors(h), problem.flow_factors(h + eps)
        base0, base1 = problem.conductance(h, U), problem.conductance(h + eps, U)
    dRdk, dRdh = np.zeros(h.shape + (4,)), np.zeros(h.shape + (4,))
    ws = workspace_of(d.workspaces, h.shape)
    kernels.face_sensitivities(ws.host_film(d, p, g), int(d.x.periodic), int(d.y.periodic), dRdk, dRdh, ws.serial)
    k = np.arange(h.size).reshape(h.shape)
    rows, cols, vals = [], [], []
    grading = problem.grading                   # the scales of graded axes, as assemble's
    for axis, a in ((0, d.x), (1, d.y)):
        dk, dh, node = _face_derivatives(problem, h, U, axis, a, f0, f1, base0, base1, eps)
        if grading is not None:
            other = grading[1 - axis][0]        # the other axis's row scale, on the nodes
            dk, dh = dk * other, dh * other
            dk = dk * grading[axis][1][None, :, None]   # this axis's face scales
        sk, sh, ka = (np.moveaxis(x, axis, 0) for x in (dRdk, dRdh, k))
        for side, faces_of in ((0, slice(None, -1)), (1, slice(1, None))):   # each node's low face, high face
            f = 2 * axis + side          # W, E, S, N
            for m in range(node.shape[0]):
                rows.append(ka.ravel())
                cols.append(ka[node[m, faces_of]].ravel())
                vals.append((sk[..., f] * dk[m, faces_of] + sh[..., f] * dh[m, faces_of]).ravel())
    if transient is not None:
        rows.append(k.ravel())
        cols.append(k.ravel())
        row = 1.0 if grading is None else grading[0][0][:, None] * grading[1][0][None, :]
        sq = transient.coefficients[0] * g * row
        vals.append(-sq.ravel())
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
    if h is None or np.shape(h) != shape:
        raise ValueError(f"sol: a solution of shape {None if h is None else np.shape(h)}, not of this problem's "
                         f"grid {shape}; linearise the solution of solve(problem, ...) with that problem")
    d = problem.discretise(h, sol.U, sol.transient)
    st = d.stencil
    p, g = problem.reduced(np.asarray(sol.p, float)), np.asarray(sol.g, float)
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
    if problem.alpha:
        # Barus: the balance is linear in q, and dq = exp(-alpha p) dp, so the p unknowns'
        # columns scaled by it give the response in p itself
        Ap = Ap @ sp.diags(np.exp(-problem.alpha * np.asarray(sol.p, float).ravel()))
    M = sp.hstack([Ap[:, up], Ag[:, ug]]).tocsc()[rowset]
    resp = np.flatnonzero(up)
    if d.clip:
        resp = np.where(np.asarray(sol.p, float).ravel()[resp] > d.p_cav, resp, -1)
    return FilmLinearisation(M.tocsc(), B[rowset].tocsr(), resp, n)


def film_linearisation(sol, h, dx, dy, *, mu, U, bc, **options) -> FilmLinearisation:
    """:func:`linearise` with the arguments of ``solve_reynolds`` (the one-call convenience):
    the problem's and the transient state's keywords; ``sol`` the solution of that call."""
    h = film_thickness("h", h)
    problem, transient, rest = one_call(h, dx, dy, mu, bc, dict(options))
    if rest:
        raise TypeError(f"film_linearisation: unexpected keyword arguments {sorted(rest)}")
    return linearise(problem, replace(sol, h=h, U=problem.velocity(U), transient=transient))

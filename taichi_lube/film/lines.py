"""Line relaxation of the Reynolds/cavitation balance: the multigrid's smoother for films whose
coupling is much stronger one way than the other (``multigrid.py``).

A point smoother (red-black Gauss-Seidel) damps the error only in the strongly coupled
direction where the film's conductances differ greatly between the axes: on the skirt's wavy
film, whose axial flow factor phi_y falls to 0 as h nears the waviness amplitude, the V-cycles
grew from 80 to 273 between 65 and 257 nodes a side. Solving whole lines at once removes that:
alternating zebra line Gauss-Seidel, every other line along x solved together (the lines of one
colour are independent, so they run in parallel), then the others, then the same along y.

Each line is a tridiagonal system in the nodes' unknowns with the neighbours across the line
frozen (``_terms_at``: the balance's terms, the same ``kernels._stencil_terms`` the sweeps and the
host stencil use). Under JFO a node's unknown is p where the film is full and g where it is
cavitated (p = p_cav); after a solve, a full node below p_cav cavitates and a cavitated one
above g = 1 fills, and the line is solved again with the new split, at most ``PASSES`` times.
Under Reynolds' projection a node at p_cav whose balance would pull it lower is held there,
and one solved below p_cav is set to it and the line solved again.
A line along a periodic axis is cyclic, solved by the Sherman-Morrison correction of two
Thomas solves. The readable form it replaces is, for one line ``l`` along x (j = l)::

    for _ in range(PASSES):
        full = g[:, l] >= 1                                     # the unknown: p, else g
        A = tridiag(lo, diag, up)                               # the balance's terms on them
        u = solve(A, -const)                                    # across-line p, g frozen
        p[full, l], g[~full, l] = u[full], u[~full]
        if not switch(full, p, g):                              # complementarity
            break
"""


import numpy as np

from .. import runtime  # noqa: F401  (sets Taichi's environment before the import below)
from .balance import F64_3D, MODE_JFO, MODE_LINEAR, MODE_PROJECTED, STATE, Film, axis_neighbours_ti
from .balance import node_terms_ti as _node_terms
from .kernels import _stencil_terms

import taichi as ti  # noqa: E402

PASSES = 3
"""Line solves a node's split (full or cavitated, held or free) may change over, per line."""

_A, _B, _C, _D, _CP, _X, _Z, _T = range(8)
"""Scratch planes per node of a line: sub-, main and super-diagonal, right side, Thomas's
modified super-diagonal, the solution, the Sherman-Morrison vector, the node's kind."""
_FIXED, _FULL, _CAV, _HELD = 0.0, 1.0, 2.0, 3.0


@ti.func
def _terms_at(F: ti.template(), i, j, px, py):
    """Node (i, j)'s stencil terms (``kernels.STENCIL_TERMS``' order) and its neighbours."""
    nx = F.p.shape[0]
    ny = F.p.shape[1]
    iw, ie, inv_wx = axis_neighbours_ti(i, nx, px, F.inv_dx)
    js, jn, inv_wy = axis_neighbours_ti(j, ny, py, F.inv_dy)
    v = _stencil_terms(F.kx[i, j], F.kx[i + 1, j], F.ky[i, j], F.ky[i, j + 1], F.hx[i + 1, j], F.hx[i, j],
                       F.hy[i, j + 1], F.hy[i, j], F.sq[i, j], F.s0[i, j], inv_wx, inv_wy, F.inv_dx, F.inv_dy,
                       px == 1 or i < nx - 1, px == 1 or i > 0, py == 1 or j < ny - 1, py == 1 or j > 0, F.g_in)
    return v, iw, ie, js, jn


@ti.func
def _node(axis: ti.template(), l, k):
    i, j = k, l
    if ti.static(axis == 1):
        i, j = l, k
    return i, j


@ti.func
def _unknown_terms(kind, a, c, p_cav):
    """(coefficient on the node's unknown, constant) of a term a p - c g of a node of ``kind``."""
    coef = a
    const = -c
    if kind == _CAV:
        coef = -c
        const = a * p_cav
    elif kind == _HELD:
        coef = 0.0
        const = a * p_cav - c
    return coef, const


@ti.func
def _thomas(T: ti.template(), l, n, rhs: ti.template(), out: ti.template()):
    """Solve the tridiagonal rows (_A, _B, _C) of line l for the right side in plane ``rhs``
    into plane ``out``."""
    T[l, 0, _CP] = T[l, 0, _C] / T[l, 0, _B]
    T[l, 0, out] = T[l, 0, rhs] / T[l, 0, _B]
    for k in range(1, n):
        m = T[l, k, _B] - T[l, k, _A] * T[l, k - 1, _CP]
        T[l, k, _CP] = T[l, k, _C] / m
        T[l, k, out] = (T[l, k, rhs] - T[l, k, _A] * T[l, k - 1, out]) / m
    for kk in range(1, n):
        k = n - 1 - kk
        T[l, k, out] = T[l, k, out] - T[l, k, _CP] * T[l, k + 1, out]


@ti.func
def _solve_line(T: ti.template(), l, n, cyclic):
    """The line's system into plane _X: tridiagonal, or with the corner terms of a periodic line
    (row 0's coefficient on x[n-1] in _A of row 0, row n-1's on x[0] in _C of row n-1) by
    Sherman-Morrison: (T + u v^T) x = d with u = (gamma, 0, .., alpha), v = (1, 0, .., beta/gamma)."""
    if cyclic and n > 2:
        beta = T[l, 0, _A]
        alpha = T[l, n - 1, _C]
        gamma = -T[l, 0, _B]
        T[l, 0, _A] = 0.0
        T[l, n - 1, _C] = 0.0
        T[l, 0, _B] -= gamma
        T[l, n - 1, _B] -= alpha * beta / gamma
        for k in range(n):
            T[l, k, _Z] = 0.0
        T[l, 0, _Z] = gamma
        T[l, n - 1, _Z] = alpha
        _thomas(T, l, n, _D, _X)
        _thomas(T, l, n, _Z, _Z)
        fact = (T[l, 0, _X] + beta * T[l, n - 1, _X] / gamma) / (1.0 + T[l, 0, _Z] + beta * T[l, n - 1, _Z] / gamma)
        for k in range(n):
            T[l, k, _X] -= fact * T[l, k, _Z]
    else:
        if cyclic and n == 2:                       # both neighbours are the other node
            T[l, 0, _C] += T[l, 0, _A]
            T[l, 1, _A] += T[l, 1, _C]
            T[l, 0, _A] = 0.0
            T[l, 1, _C] = 0.0
        _thomas(T, l, n, _D, _X)


@ti.kernel
def line_sweep(F: Film, px: ti.template(), py: ti.template(), mode: ti.template(), axis: ti.template(),
               first: ti.i32, step: ti.i32, count: ti.i32, T: F64_3D):
    """Solve the lines ``first``, ``first + step``, ... (``count`` of them) along ``axis`` (0: x,
    the line at j = l; 1: y), in parallel, each at most ``PASSES`` times as its split changes
    (module docstring). ``T`` (lines, nodes along, 8): scratch, one row per line."""
    n = F.p.shape[axis]
    periodic = px if ti.static(axis == 0) else py
    for m in range(count):
        l = first + m * step
        for _pass in range(PASSES):
            changed = 0
            for k in range(n):
                i, j = _node(axis, l, k)
                T[l, k, _A] = 0.0
                T[l, k, _C] = 0.0
                T[l, k, _B] = 1.0
                T[l, k, _D] = 0.0
                T[l, k, _T] = _FIXED
                if F.fixed[i, j] == 0:
                    kind = _FULL
                    if ti.static(mode == MODE_JFO):
                        if F.g[i, j] < 1.0:
                            kind = _CAV
                    elif ti.static(mode == MODE_PROJECTED):
                        if F.p[i, j] <= F.p_cav:            # held where its balance would pull it below
                            R0, aP, bP = _node_terms(F, i, j, px, py, True, STATE)
                            if R0 - aP * F.p_cav - bP * F.g[i, j] <= 0.0:
                                kind = _HELD
                    T[l, k, _T] = kind
            for k in range(n):
                i, j = _node(axis, l, k)
                kind = T[l, k, _T]
                if kind == _HELD:
                    T[l, k, _D] = F.p_cav
                elif kind != _FIXED:
                    v, iw, ie, js, jn = _terms_at(F, i, j, px, py)
                    # own terms, -aP p - bP g
                    diag, const = _unknown_terms(kind, -v[4], v[9], F.p_cav)
                    const += v[10]
                    lo = 0.0
                    up = 0.0
                    # along the line: (a, c, neighbour) low then high; across it: known
                    a_lo, c_lo, a_hi, c_hi = v[1], v[6], v[0], v[5]
                    k_lo, k_hi = iw, ie
                    a_x1, c_x1, a_x2, c_x2 = v[3], v[8], v[2], v[7]
                    if ti.static(axis == 1):
                        a_lo, c_lo, a_hi, c_hi = v[3], v[8], v[2], v[7]
                        k_lo, k_hi = js, jn
                        a_x1, c_x1, a_x2, c_x2 = v[1], v[6], v[0], v[5]
                    for s in ti.static(range(2)):
                        kn = k_lo if s == 0 else k_hi
                        a = a_lo if s == 0 else a_hi
                        c = c_lo if s == 0 else c_hi
                        kind_n = T[l, kn, _T]
                        if kn == k:                         # off a bounded edge: the node itself
                            cf, cs = _unknown_terms(kind, a, c, F.p_cav)
                            diag += cf
                            const += cs
                        elif kind_n == _FIXED:
                            ni, nj = _node(axis, l, kn)
                            const += a * F.p[ni, nj] - c * F.g[ni, nj]
                        else:
                            cf, cs = _unknown_terms(kind_n, a, c, F.p_cav)
                            const += cs
                            if s == 0:
                                lo = cf
                            else:
                                up = cf
                    for s in ti.static(range(2)):
                        a = a_x1 if s == 0 else a_x2
                        c = c_x1 if s == 0 else c_x2
                        ni, nj = i, j
                        if ti.static(axis == 0):
                            nj = js if s == 0 else jn
                        else:
                            ni = iw if s == 0 else ie
                        if ni == i and nj == j:
                            cf, cs = _unknown_terms(kind, a, c, F.p_cav)
                            diag += cf
                            const += cs
                        else:
                            const += a * F.p[ni, nj] - c * F.g[ni, nj]
                    # a periodic line's wrap-around terms sit in the corners (_solve_line)
                    T[l, k, _A] = lo
                    T[l, k, _C] = up
                    T[l, k, _B] = diag
                    T[l, k, _D] = -const
            _solve_line(T, l, n, periodic == 1)
            for k in range(n):
                i, j = _node(axis, l, k)
                kind = T[l, k, _T]
                u = T[l, k, _X]
                if kind == _FULL:
                    if ti.static(mode == MODE_LINEAR):
                        F.p[i, j] = u
                    elif ti.static(mode == MODE_PROJECTED):
                        F.p[i, j] = ti.max(u, F.p_cav)
                        if u < F.p_cav:
                            changed += 1
                    else:
                        if u < F.p_cav:
                            F.p[i, j] = F.p_cav
                            F.g[i, j] = 1.0 - 1e-12
                            changed += 1
                        else:
                            F.p[i, j] = u
                elif kind == _CAV:
                    F.p[i, j] = F.p_cav
                    if u > 1.0:
                        F.g[i, j] = 1.0
                        changed += 1
                    else:
                        F.g[i, j] = ti.max(u, 0.0)
            if changed == 0:
                break


def colours(n: int, periodic: bool):
    """The line sets of a zebra sweep over ``n`` lines as (first, step, count): the even lines,
    then the odd ones; across a periodic axis of odd count the last even line touches line 0
    and goes alone, last."""
    if periodic and n % 2 == 1 and n > 1:
        return [(0, 2, (n - 1) // 2), (1, 2, (n - 1) // 2), (n - 1, 1, 1)]
    return [(0, 2, (n + 1) // 2), (1, 2, n // 2)]


def scratch(nx: int, ny: int) -> np.ndarray:
    """The line sweeps' scratch for an nx x ny grid: a row per line of the longer count."""
    return np.zeros((max(nx, ny), max(nx, ny), 8))


def alternating(film, px: int, py: int, mode: int, nx: int, ny: int, T: np.ndarray, sweeps: int = 1):
    """``sweeps`` alternating zebra line sweeps: the lines along x (one per j), then along y."""
    for _ in range(sweeps):
        for first, step, count in colours(ny, bool(py)):
            line_sweep(film, px, py, mode, 0, first, step, count, T)
        for first, step, count in colours(nx, bool(px)):
            line_sweep(film, px, py, mode, 1, first, step, count, T)

"""The finite-volume mass balance of the film, each term once, in numpy and Taichi side by side.

Units SI (m, s, Pa, Pa s). Node (i, j) of an (nx, ny) array sits at x = i dx, y = j dy; on a
periodic axis the last node is one step short of the period. Coefficient arrays:

- ``kx`` (nx+1, ny): x-face conductance phi_x h^3/(12 mu) [m^3/(Pa s)]; face f lies between
  nodes f-1 and f (face 0 and face nx are the domain's edges, equal on a periodic axis);
- ``hx`` (nx+1, ny): x-face Couette coefficient Ux/2 * h_c [m^2/s];
- ``ky``, ``hy`` (nx, ny+1): the same for y;
- ``sq`` (nx, ny): c_now h [m/s] (0 when steady); ``s0`` (nx, ny): the older states' part
  c_old g_old h_old + c_older g_older h_older [m/s] (``problem.Transient.coefficients``);
- ``fixed`` (nx, ny) int32: 1 where the pressure is prescribed (Dirichlet edges, masks).

Mass balance at a free node, per unit area [m/s] (docs/derivations.md; docs/model.md eq. 3a):

    R(p_P, g_P) = R0 - aP p_P - bP g_P = 0,
    R0 = sum_X aX p_X - sum_X cX g_X + rc      (X the neighbours E, W, N, S)

- face conductance: arithmetic mean of the two nodes' phi h^3/(12 mu);
- Couette flux through a face: U/2 * (mean hc of the two nodes) * g taken upwind of the face
  (upwinding acts on g only, so full-film solutions keep second order); an edge that is not
  periodic has a half-wide control volume, and fluid entering through it carries ``g_in``;
- squeeze by backward Euler, (g h - g_old h_old)/dt, or BDF2,
  (3 g h - 4 g_old h_old + g_older h_older)/(2 dt): bP g - s0 either way.

The local problem of one node with its neighbours frozen (``local_solution``), under
``mode`` 0 linear (full Sommerfeld), 1 Swift-Stieber projection (p >= p_cav, g = 1) or 2 JFO
p-g complementarity (Elrod-Adams/Ausas), defines the residual aP (p_loc - p) + bP (g_loc - g):
R itself where the local solution is interior, the violation otherwise.

Numpy forms (``faces``, ``neighbours``, ``stencil``, ``balance``, ``local_solution``,
``residual_field``) serve the direct solver, the linearisation and the tests; the Taichi forms
(``axis_neighbours_ti``, ``couette_axis_ti``, ``node_terms_ti``, ``local_solution_ti``) are
inlined by the kernels of ``kernels.py``. ``tests/test_discretisation.py`` checks each pair
term by term.
"""

# no "from __future__ import annotations": Taichi reads the ti.func annotations at definition
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .. import runtime  # noqa: F401  (sets Taichi's environment before the import below)
from .flow_factors import FlowFactors
from .inputs import as_float_array
from . import tolerances as T

import taichi as ti  # noqa: E402

MODE_LINEAR = 0
MODE_PROJECTED = 1
MODE_JFO = 2
MODES = {"jfo": MODE_JFO, "reynolds": MODE_PROJECTED, "half-sommerfeld": MODE_LINEAR, "none": MODE_LINEAR}
"""The kernels' local problem of each cavitation model (half-Sommerfeld: linear, clipped after)."""


@dataclass(frozen=True)
class Axis:
    """One grid axis: ``n`` nodes ``d`` [m] apart, periodic or bounded; ``lo``/``hi`` the
    fixed pressure [Pa] of a bounded edge, None for a symmetry edge (or a periodic axis)."""

    n: int
    d: float
    periodic: bool
    lo: float | None
    hi: float | None


@dataclass(frozen=True)
class Discretisation:
    """Face and node coefficient arrays of one solve (layout in the module docstring)."""

    kx: np.ndarray
    ky: np.ndarray
    hx: np.ndarray
    hy: np.ndarray
    sq: np.ndarray
    s0: np.ndarray
    fixed: np.ndarray      # int32 mask
    p_fixed: np.ndarray    # prescribed pressure where fixed (0 elsewhere)
    x: Axis
    y: Axis
    g_in: float
    mode: int
    p_cav: float
    clip: bool             # half-Sommerfeld: clip after the linear solve
    scale: float = field(default=1.0)
    """The residual's scale [m/s]: the largest source term (see ``assemble``)."""


# --------------------------------------------------------------------------- numpy forms

def faces(k, hc, u, axis, periodic):
    """Face conductance and Couette coefficient along ``axis`` (length n+1 on that axis)."""
    k = np.moveaxis(k, axis, 0)
    hc = np.moveaxis(hc, axis, 0)
    n = k.shape[0]
    kf = np.zeros((n + 1,) + k.shape[1:])
    hf = np.zeros_like(kf)
    kf[1:n] = 0.5 * (k[:-1] + k[1:])
    hf[1:n] = 0.25 * u * (hc[:-1] + hc[1:])
    if periodic:
        kf[0] = kf[n] = 0.5 * (k[-1] + k[0])
        hf[0] = hf[n] = 0.25 * u * (hc[-1] + hc[0])
    else:
        hf[0] = 0.5 * u * hc[0]
        hf[n] = 0.5 * u * hc[-1]
    return np.ascontiguousarray(np.moveaxis(kf, 0, axis)), np.ascontiguousarray(np.moveaxis(hf, 0, axis))


def assemble(h, U, transient, *, mu, ax, ay, cavitation, p_cav, g_in, flow_factors, fixed_mask,
             p_fixed) -> tuple[Discretisation, "Stencil"]:
    """The coefficients and stencil of the film ``h`` [m] (inputs already validated:
    ``problem.FilmProblem`` does that once). ``U`` (Ux, Uy) [m/s]; ``transient`` a
    ``problem.Transient``, None when steady.

    The residual's scale is the largest source term: the balance with p = 0 and g = 1 on the
    free nodes (Couette, squeeze and fixed-pressure contributions)."""
    cav = cavitation
    nx, ny = h.shape
    ffv = flow_factors(h)
    if not isinstance(ffv, FlowFactors):
        raise ValueError(f"flow_factors: the model must return FlowFactors, got {type(ffv).__name__}")
    for name in ("phi_x", "phi_y", "hc_x", "hc_y"):
        arr = as_float_array(f"flow_factors.{name}", getattr(ffv, name), h.shape)
        if np.any(arr < 0.0):
            raise ValueError(f"flow_factors.{name}: negative values (min {arr.min():g})")
    base = h ** 3 / (12.0 * mu)
    kx, hx = faces(ffv.phi_x * base, ffv.hc_x, U[0], 0, ax.periodic)
    ky, hy = faces(ffv.phi_y * base, ffv.hc_y, U[1], 1, ay.periodic)
    if transient is None:
        sq = np.zeros_like(h)
        s0 = np.zeros_like(h)
    else:
        c_now, c_old, c_older = transient.coefficients
        sq = c_now * h
        s0 = c_old * transient.g_old * transient.h_old
        if c_older:
            s0 = s0 + c_older * transient.g_older * transient.h_older

    fixed = np.zeros((nx, ny), dtype=np.int32)
    pf = np.zeros((nx, ny))
    if fixed_mask is not None:
        fixed[fixed_mask] = 1
        pf[fixed_mask] = np.broadcast_to(p_fixed, h.shape)[fixed_mask]
    # edges in the order y then x, so a corner shared by two fixed edges takes x's value
    for axis, a in ((1, ay), (0, ax)):
        for idx, val in ((0, a.lo), (-1, a.hi)):
            if val is None:
                continue
            sl = [slice(None), slice(None)]
            sl[axis] = idx
            fixed[tuple(sl)] = 1
            pf[tuple(sl)] = val
    d = Discretisation(kx, ky, hx, hy, sq, s0, fixed, pf, ax, ay, float(g_in), MODES[cav],
                       float(p_cav), cav == "half-sommerfeld")
    st = stencil(d)
    free = fixed == 0
    p_src = np.where(free, 0.0, pf)
    g_src = np.where(free, 1.0, g_in)
    f = np.abs(balance(st, p_src, g_src))[free]
    # the net source can be a cancellation (a film that barely moves: h/dt - h_old/dt), whose
    # round-off a residual relative to it could never get below; floor it at GROSS_FLOOR of
    # the gross accumulation and transport terms
    gross = (np.abs(st.bP) + np.abs(st.rc))[free]
    scale = max(float(f.max()), T.GROSS_FLOOR * float(gross.max())) if f.size else 0.0
    return Discretisation(**{**d.__dict__, "scale": scale if scale > 0.0 else 1e-300}), st


def neighbours(a: Axis):
    """(low neighbours, high neighbours, inverse control-volume widths [1/m]) along one axis:
    off a bounded edge the neighbour is the node itself and the cell half wide; an axis of
    one node contributes nothing. Taichi form: ``axis_neighbours_ti``."""
    idx = np.arange(a.n)
    lo, hi = idx - 1, idx + 1
    inv_w = np.full(a.n, 1.0 / a.d)
    if a.periodic:
        lo %= a.n
        hi %= a.n
    else:
        lo[0] = 0
        hi[-1] = a.n - 1
        inv_w[0] = inv_w[-1] = 2.0 / a.d
    if a.n == 1:
        inv_w[:] = 0.0
    return lo, hi, inv_w


def couette_axis(bP, rc, hf_lo, hf_hi, w, axis, a: Axis, g_in):
    """Couette terms of one axis: adds the node's own outflow to ``bP`` and the edge inflow
    of ``g_in`` to ``rc`` (in place), and returns the neighbour coefficients (c_lo, c_hi).
    ``hf_lo``/``hf_hi``: the low and high faces' U/2 hc (> 0: flow toward +); an outflow face
    carries g_P, an inflow face the upwind neighbour's g, or g_in through a bounded edge.
    Taichi form: ``couette_axis_ti``."""
    edge_hi = np.zeros(hf_hi.shape, bool)
    edge_lo = np.zeros(hf_lo.shape, bool)
    if not a.periodic:
        sl = [slice(None), slice(None)]
        sl[axis] = -1
        edge_hi[tuple(sl)] = True
        sl[axis] = 0
        edge_lo[tuple(sl)] = True
    out_hi = hf_hi > 0.0
    bP += np.where(out_hi, w * hf_hi, 0.0)
    c_hi = np.where(~out_hi & ~edge_hi, w * hf_hi, 0.0)
    rc -= np.where(~out_hi & edge_hi, w * hf_hi * g_in, 0.0)
    in_lo = hf_lo > 0.0
    c_lo = np.where(in_lo & ~edge_lo, -w * hf_lo, 0.0)
    rc += np.where(in_lo & edge_lo, w * hf_lo * g_in, 0.0)
    bP -= np.where(~in_lo, w * hf_lo, 0.0)
    return c_lo, c_hi


@dataclass(frozen=True)
class Stencil:
    """R(p, g) = sum aX p_X - aP p - sum cX g_X - bP g + rc at every node (X in E, W, N, S)."""

    iw: np.ndarray
    ie: np.ndarray
    js: np.ndarray
    jn: np.ndarray
    aE: np.ndarray
    aW: np.ndarray
    aN: np.ndarray
    aS: np.ndarray
    aP: np.ndarray
    cE: np.ndarray
    cW: np.ndarray
    cN: np.ndarray
    cS: np.ndarray
    bP: np.ndarray
    rc: np.ndarray


def stencil(d: Discretisation) -> Stencil:
    """Every node's terms of the balance: pressure conductances aX = k_face inv_w / d, aP their
    sum, and the Couette and squeeze terms (``couette_axis``). Taichi form: ``node_terms_ti``,
    which gives R0, aP, bP of one node from its neighbours' current values."""
    ax, ay = d.x, d.y
    iw, ie, wx = neighbours(ax)
    js, jn, wy = neighbours(ay)
    wx = wx[:, None]
    wy = wy[None, :]
    aW = wx / ax.d * d.kx[:-1]
    aE = wx / ax.d * d.kx[1:]
    aS = wy / ay.d * d.ky[:, :-1]
    aN = wy / ay.d * d.ky[:, 1:]
    aP = aE + aW + aN + aS
    bP = d.sq.copy()
    rc = d.s0.copy()
    cW, cE = couette_axis(bP, rc, d.hx[:-1], d.hx[1:], wx, 0, ax, d.g_in)
    cS, cN = couette_axis(bP, rc, d.hy[:, :-1], d.hy[:, 1:], wy, 1, ay, d.g_in)
    return Stencil(iw, ie, js, jn, aE, aW, aN, aS, aP, cE, cW, cN, cS, bP, rc)


def r0(st: Stencil, p, g):
    """Everything in R except the node's own p and g terms."""
    return (st.aE * p[st.ie, :] + st.aW * p[st.iw, :] + st.aN * p[:, st.jn] + st.aS * p[:, st.js]
            - st.cE * g[st.ie, :] - st.cW * g[st.iw, :] - st.cN * g[:, st.jn] - st.cS * g[:, st.js]
            + st.rc)


def balance(st: Stencil, p, g):
    """R(p, g) [m/s] at every node (fixed nodes included: their rows are not equations)."""
    return r0(st, p, g) - st.aP * p - st.bP * g


def local_solution(R0, aP, bP, g, mode, p_cav):
    """Unrelaxed solution (p_loc, g_loc) of each node's own balance with its neighbours frozen
    (``mode`` 1 or 2; the Taichi form is ``local_solution_ti``)."""
    p_ff = (R0 - bP) / aP              # full film, g = 1
    if mode == MODE_PROJECTED:
        return np.maximum(p_ff, p_cav), np.ones_like(p_ff)
    cav = p_ff < p_cav
    with np.errstate(divide="ignore", invalid="ignore"):
        g_cav = np.clip((R0 - aP * p_cav) / bP, 0.0, 1.0)
    return np.where(cav, p_cav, p_ff), np.where(cav, np.where(bP > 0.0, g_cav, g), 1.0)


def residual_field(d: Discretisation, st: Stencil, p, g):
    """Absolute residual [m/s] at each free node (0 on fixed ones), the kernels' definition."""
    R0 = r0(st, p, g)
    if d.mode == MODE_LINEAR:
        r = np.abs(R0 - st.aP * p - st.bP * g)
    else:
        p_loc, g_loc = local_solution(R0, st.aP, st.bP, g, d.mode, d.p_cav)
        r = np.abs(st.aP * (p_loc - p) + st.bP * (g_loc - g))
    return np.where(d.fixed == 0, r, 0.0)


def sparse_operators(d: Discretisation, st: Stencil):
    """The balance as sparse matrices, R(p, g) = Ap p + Ag g + rc (every row, C order)."""
    nx, ny = d.fixed.shape
    n = nx * ny
    k = np.arange(n).reshape(nx, ny)
    rows, cols_p, vals_p, vals_g = [], [], [], []
    for nb, a, c in ((k[st.ie, :], st.aE, st.cE), (k[st.iw, :], st.aW, st.cW),
                     (k[:, st.jn], st.aN, st.cN), (k[:, st.js], st.aS, st.cS),
                     (k, -st.aP, st.bP)):
        rows.append(k.ravel())
        cols_p.append(nb.ravel())
        vals_p.append(a.ravel())
        vals_g.append(-c.ravel())
    r = np.concatenate(rows)
    c = np.concatenate(cols_p)
    Ap = sp.csr_matrix((np.concatenate(vals_p), (r, c)), shape=(n, n))
    Ag = sp.csr_matrix((np.concatenate(vals_g), (r, c)), shape=(n, n))
    return Ap, Ag


def omega_auto(d: Discretisation) -> float:
    """Optimal SOR factor of the constant-coefficient problem on this grid and these edges."""
    return omega_for(d.x, d.y, d.mode)


def omega_for(ax: Axis, ay: Axis, mode: int) -> float:
    """The optimal SOR factor of the constant-coefficient problem on these axes, capped at
    ``OMEGA_MAX_CAVITATION`` under a cavitation model."""
    terms, weights = [], []
    for a in (ax, ay):
        if a.n == 1:
            continue
        n_fixed = (a.lo is not None) + (a.hi is not None)
        if n_fixed == 2:
            c = math.cos(math.pi / (a.n - 1))
        elif n_fixed == 1:
            c = math.cos(math.pi / (2 * (a.n - 1)))
        else:
            c = 1.0
        terms.append(c / a.d ** 2)
        weights.append(1.0 / a.d ** 2)
    rho = sum(terms) / sum(weights)
    if rho >= 1.0:  # pinned only by interior fixed nodes or cavitation: take the longest axis
        n = max(ax.n, ay.n)
        rho = math.cos(math.pi / (2 * n))
    omega = 2.0 / (1.0 + math.sqrt(max(1.0 - rho * rho, 0.0)))
    if mode != 0:
        # the switch at the cavitation boundary does not tolerate factors much closer to 2:
        # at 512x512 the linear optimum 1.988 stalled the JFO journal at a residual of 3e-2
        # after 30000 sweeps, where 1.95 converged in 8304
        omega = min(omega, T.OMEGA_MAX_CAVITATION)
    return omega


# --------------------------------------------------------------------------- Taichi forms

@ti.func
def axis_neighbours_ti(i, n, periodic, inv_d):
    """(low neighbour, high neighbour, inverse control-volume width) along one axis.

    Off a non-periodic edge the neighbour is the node itself and the cell is half wide; an
    axis of one node contributes nothing.
    """
    lo = i - 1
    hi = i + 1
    inv_w = inv_d
    if periodic == 1:
        if lo < 0:
            lo = n - 1
        if hi >= n:
            hi = 0
    else:
        if lo < 0:
            lo = i
            inv_w = 2.0 * inv_d
        if hi >= n:
            hi = i
            inv_w = 2.0 * inv_d
    if n == 1:
        inv_w = 0.0
    return lo, hi, inv_w


@ti.func
def couette_axis_ti(g: ti.template(), i_lo, j_lo, i_hi, j_hi, h_lo, h_hi, k, n, periodic, inv_w, g_in):
    """Couette terms of one axis: (part of R0, part of bP).

    ``h_lo``/``h_hi``: the low and high faces' coefficients U/2 hc (> 0: flow toward +); ``k`` is
    the node's index along the axis of ``n`` nodes;
    an outflow face carries g_P (into bP), an inflow face the upwind neighbour's g (read only
    then: this kernel is load-bound), or g_in on a domain edge that is not periodic.
    """
    dR = 0.0
    dB = 0.0
    if h_hi > 0.0:
        dB += inv_w * h_hi
    else:
        gh = g_in
        if periodic == 1 or k < n - 1:
            gh = g[i_hi, j_hi]
        dR -= inv_w * h_hi * gh
    if h_lo > 0.0:
        gl = g_in
        if periodic == 1 or k > 0:
            gl = g[i_lo, j_lo]
        dR += inv_w * h_lo * gl
    else:
        dB -= inv_w * h_lo
    return dR, dB


@ti.func
def node_terms_ti(i, j, p: ti.template(), g: ti.template(), kx: ti.template(), ky: ti.template(),
                hx: ti.template(), hy: ti.template(), sq: ti.template(), s0: ti.template(),
                inv_dx, inv_dy, px, py, g_in):
    """(R0, aP, bP) of node (i, j) from the current neighbour values."""
    iw, ie, inv_wx = axis_neighbours_ti(i, p.shape[0], px, inv_dx)
    js, jn, inv_wy = axis_neighbours_ti(j, p.shape[1], py, inv_dy)
    kw = kx[i, j]
    ke = kx[i + 1, j]
    ks = ky[i, j]
    kn = ky[i, j + 1]
    sx = inv_wx * inv_dx
    sy = inv_wy * inv_dy
    aP = sx * (ke + kw) + sy * (kn + ks)
    R0 = sx * (ke * p[ie, j] + kw * p[iw, j]) + sy * (kn * p[i, jn] + ks * p[i, js]) + s0[i, j]
    bP = sq[i, j]

    # Couette fluxes F = H * g_upwind through each face; R gets -(F_out - F_in).
    dR, dB = couette_axis_ti(g, iw, j, ie, j, hx[i, j], hx[i + 1, j], i, p.shape[0], px, inv_wx, g_in)
    R0 += dR
    bP += dB
    dR, dB = couette_axis_ti(g, i, js, i, jn, hy[i, j], hy[i, j + 1], j, p.shape[1], py, inv_wy, g_in)
    R0 += dR
    bP += dB
    return R0, aP, bP


@ti.func
def local_solution_ti(R0, aP, bP, p_old, g_old, mode, p_cav):
    """Unrelaxed solution (p, g) of the node's own balance with its neighbours frozen."""
    p_ff = (R0 - bP) / aP          # full film, g = 1
    p_loc = p_ff
    g_loc = 1.0
    if mode == MODE_PROJECTED:
        p_loc = ti.max(p_ff, p_cav)
    elif mode == MODE_JFO:
        if p_ff < p_cav:
            p_loc = p_cav
            g_loc = g_old
            if bP > 0.0:
                g_loc = ti.min(ti.max((R0 - aP * p_cav) / bP, 0.0), 1.0)
    return p_loc, g_loc


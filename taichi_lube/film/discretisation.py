"""The finite-volume mass balance of the film, defined once: the Taichi node functions.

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

The Taichi functions (``axis_neighbours_ti``, ``couette_face_ti``, ``couette_axis_ti``,
``node_terms_ti``, ``local_solution_ti``) are the definition: the sweeps of ``kernels.py`` inline
them, and ``kernels.fill_stencil``, ``kernels.residual_magnitude`` and
``kernels.face_sensitivities`` lay them out for the host paths (``stencil``, ``residual_field``,
``sparse_operators``, ``linearise.thickness_jacobian``). On the host only the face averaging
(``faces``) and the edges and fixed nodes are built. ``tests/test_discretisation.py`` checks the
balance against closed forms and conservation.
"""

# no "from __future__ import annotations": Taichi reads the ti.func annotations at definition
import functools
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
    workspaces: dict | None = field(default=None, repr=False, compare=False)
    """The owning problem's workspaces (``workspace.py``), whose arrays and packs the host paths'
    kernels run on; None: arrays built for each call."""


# --------------------------------------------------------------------------- the host side

def faces(k, hc, u, axis, periodic):
    """Face conductance and Couette coefficient along ``axis`` (length n+1 on that axis)."""
    if axis != 0:
        # the same along axis 0 of the swapped views (no moveaxis: every solve comes here twice)
        kf, hf = faces(k.swapaxes(0, axis), hc.swapaxes(0, axis), u, 0, periodic)
        return np.ascontiguousarray(kf.swapaxes(0, axis)), np.ascontiguousarray(hf.swapaxes(0, axis))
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
    return kf, hf


def assemble(problem, h, U, transient) -> tuple[Discretisation, "Stencil"]:
    """The coefficients and stencil of ``problem`` (a ``problem.FilmProblem``, its inputs
    validated once there) at the film ``h`` [m]; ``U`` (Ux, Uy) [m/s]; ``transient`` a
    ``problem.Transient``, None when steady.

    The residual's scale is the largest source term: the balance with p = 0 and g = 1 on the
    free nodes (Couette, squeeze and fixed-pressure contributions)."""
    cav, ax, ay = problem.cavitation, problem.x, problem.y
    nx, ny = h.shape
    ffv = problem.flow_factors(h)
    if not isinstance(ffv, FlowFactors):
        raise ValueError(f"flow_factors: the model must return FlowFactors, got {type(ffv).__name__}")
    for name in ("phi_x", "phi_y", "hc_x", "hc_y"):
        arr = as_float_array(f"flow_factors.{name}", getattr(ffv, name), h.shape)
        if (arr < 0.0).any():
            raise ValueError(f"flow_factors.{name}: negative values (min {arr.min():g})")
    base = h ** 3 / (12.0 * problem.mu)
    kx, hx = faces(ffv.phi_x * base, ffv.hc_x, U[0], 0, ax.periodic)
    ky, hy = faces(ffv.phi_y * base, ffv.hc_y, U[1], 1, ay.periodic)
    sq, s0 = _squeeze(h, transient)
    nodes = problem.nodes
    d = Discretisation(kx, ky, hx, hy, sq, s0, nodes.fixed, nodes.p_fixed, ax, ay, float(problem.g_in), MODES[cav],
                       float(problem.p_cav), cav == "half-sommerfeld", workspaces=problem.workspaces)
    st = stencil(d)
    f = np.abs(balance(st, nodes.p_src, nodes.g_src))[nodes.free]
    # the net source can be a cancellation (a film that barely moves: h/dt - h_old/dt), whose
    # round-off a residual relative to it could never get below; floor it at GROSS_FLOOR of
    # the gross accumulation and transport terms
    gross = (np.abs(st.bP) + np.abs(st.rc))[nodes.free]
    scale = max(float(f.max()), T.GROSS_FLOOR * float(gross.max())) if f.size else 0.0
    return Discretisation(**{**d.__dict__, "scale": scale if scale > 0.0 else 1e-300}), st


def _squeeze(h, transient):
    """(sq, s0) of the module docstring: c_now h, and the older states' part."""
    if transient is None:
        return np.zeros_like(h), np.zeros_like(h)
    c_now, c_old, c_older = transient.coefficients
    s0 = c_old * transient.g_old * transient.h_old
    if c_older:
        s0 = s0 + c_older * transient.g_older * transient.h_older
    return c_now * h, s0


@dataclass(frozen=True)
class Nodes:
    """The nodes held at a pressure (the edges' and the mask's) of a problem, and the state its
    residual's scale is the balance at (p = 0, g = 1 on the free nodes, the fixed values on the
    others): constants of the problem (``FilmProblem.nodes``), built once, read-only."""

    fixed: np.ndarray       # int32 mask
    p_fixed: np.ndarray     # prescribed pressure [Pa] where fixed (0 elsewhere)
    free: np.ndarray        # bool, fixed == 0
    p_src: np.ndarray
    g_src: np.ndarray


def fixed_nodes(shape, ax: Axis, ay: Axis, mask, p_fixed, g_in) -> Nodes:
    """The :class:`Nodes` of a grid with these axes, fixed ``mask`` and ``p_fixed`` [Pa]."""
    fixed, pf = _fixed_nodes(shape, ax, ay, mask, p_fixed)
    free = fixed == 0
    out = Nodes(fixed, pf, free, np.where(free, 0.0, pf), np.where(free, 1.0, g_in))
    for a in out.__dict__.values():
        a.flags.writeable = False
    return out


def _fixed_nodes(shape, ax: Axis, ay: Axis, mask, p_fixed):
    """(fixed int32 mask, prescribed pressure [Pa]) of the fixed nodes and the fixed edges."""
    fixed = np.zeros(shape, dtype=np.int32)
    pf = np.zeros(shape)
    if mask is not None:
        fixed[mask] = 1
        pf[mask] = np.broadcast_to(p_fixed, shape)[mask]
    # edges in the order y then x, so a corner shared by two fixed edges takes x's value
    for axis, a in ((1, ay), (0, ax)):
        for idx, val in ((0, a.lo), (-1, a.hi)):
            if val is None:
                continue
            sl = [slice(None), slice(None)]
            sl[axis] = idx
            fixed[tuple(sl)] = 1
            pf[tuple(sl)] = val
    return fixed, pf


@dataclass(frozen=True)
class Stencil:
    """R(p, g) = sum aX p_X - aP p - sum cX g_X - bP g + rc at every node (X in E, W, N, S);
    iw, ie (js, jn) the neighbours along x (y). Filled by ``kernels.fill_stencil``."""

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


def film_pack(d: Discretisation, p, g, s0=None, fixed=None):
    """``d`` as the kernels' ``Film`` argument pack, on the state arrays ``p``, ``g`` (updated in
    place); ``s0``, ``fixed``: another source or mask than ``d``'s (the multigrid's levels)."""
    from .. import runtime

    runtime.ensure_init()
    return Film(p=p, g=g, kx=d.kx, ky=d.ky, hx=d.hx, hy=d.hy, sq=d.sq, s0=d.s0 if s0 is None else s0,
                fixed=d.fixed if fixed is None else fixed, inv_dx=1.0 / d.x.d, inv_dy=1.0 / d.y.d,
                g_in=d.g_in, p_cav=d.p_cav)


def stencil(d: Discretisation) -> Stencil:
    """Every node's terms of the balance, from the kernels' definition (``kernels.fill_stencil``),
    filled on the workspace's arrays and copied out."""
    from .workspace import workspace_of

    nx, ny = d.fixed.shape
    terms, nb = workspace_of(d.workspaces, (nx, ny)).fill_stencil(d)
    return Stencil(nb[0, :nx], nb[1, :nx], nb[2, :ny], nb[3, :ny], *terms)


def balance(st: Stencil, p, g):
    """R(p, g) [m/s] at every node from the assembled stencil (fixed nodes included: their rows
    are not equations)."""
    return (st.aE * p[st.ie, :] + st.aW * p[st.iw, :] + st.aN * p[:, st.jn] + st.aS * p[:, st.js]
            - st.cE * g[st.ie, :] - st.cW * g[st.iw, :] - st.cN * g[:, st.jn] - st.cS * g[:, st.js]
            + st.rc - st.aP * p - st.bP * g)


def residual_field(d: Discretisation, p, g):
    """Absolute residual [m/s] at each free node (0 on fixed ones), the kernels' definition
    (``kernels.residual_magnitude``)."""
    from . import kernels
    from .workspace import workspace_of

    r = np.zeros(d.fixed.shape)
    ws = workspace_of(d.workspaces, d.fixed.shape)
    kernels.residual_magnitude(ws.host_film(d, p, g), int(d.x.periodic), int(d.y.periodic), d.mode, r, ws.serial)
    return r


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


@functools.lru_cache(maxsize=256)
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

F64_1D = ti.types.ndarray(dtype=ti.f64, ndim=1)
F64_2D = ti.types.ndarray(dtype=ti.f64, ndim=2)
F64_3D = ti.types.ndarray(dtype=ti.f64, ndim=3)
I32_1D = ti.types.ndarray(dtype=ti.i32, ndim=1)
I32_2D = ti.types.ndarray(dtype=ti.i32, ndim=2)

Film = ti.types.argpack(p=F64_2D, g=F64_2D, kx=F64_2D, ky=F64_2D, hx=F64_2D, hy=F64_2D, sq=F64_2D,
                        s0=F64_2D, fixed=I32_2D, inv_dx=ti.f64, inv_dy=ti.f64, g_in=ti.f64, p_cav=ti.f64)
"""One discretisation's arrays as one kernel argument (a Taichi argument pack; the layout of the
module docstring; ``fixed`` the nodes the kernels leave alone, ``s0`` the source they see).
Building one costs 0.4 to 0.8 ms, as much as a whole solve of a small grid, so the solvers build
theirs once per problem, on the persistent arrays of its workspace (``workspace.py``), and copy
each solve's coefficients in. Taichi 1.7 cannot take two packs with the same member names in
one kernel: a kernel takes one ``Film``, other arrays beside it."""

OUTFLOW = 0
INFLOW = 1
EDGE = 2
"""What carries the Couette flux through a face of a node: the node's own g (the flow leaves),
the upwind neighbour's g (it enters), or ``g_in`` (it enters through a bounded edge)."""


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
def couette_face_ti(h, hi_face: ti.template(), inner, inv_w):
    """(carrier, f) of one face of a node: the Couette coefficient ``h`` = U/2 hc of the face
    (> 0: flow toward +) enters R as ``f`` times the carried g (``OUTFLOW``: the node's own,
    ``INFLOW``: the neighbour's across the face, ``EDGE``: g_in), f = -inv_w h on the high face
    (flux out), +inv_w h on the low one (flux in). ``inner``: the face has a neighbour (not a
    bounded edge)."""
    toward = h > 0.0
    f = inv_w * h
    if ti.static(hi_face):
        toward = not toward
        f = -f
    kind = OUTFLOW
    if toward:
        kind = EDGE
        if inner:
            kind = INFLOW
    return kind, f


@ti.func
def couette_axis_ti(F: ti.template(), i, j, axis: ti.template(), lo, hi, inv_w, periodic):
    """Couette terms of one axis of node (i, j): (part of R0, part of bP), the faces' carriers
    by ``couette_face_ti``; ``lo``/``hi`` the neighbours along ``axis``. The neighbour's g is read
    only where it carries the flux (the sweeps are load-bound)."""
    k = i if ti.static(axis == 0) else j
    n = F.p.shape[axis]
    h_lo = F.hx[i, j] if ti.static(axis == 0) else F.hy[i, j]
    h_hi = F.hx[i + 1, j] if ti.static(axis == 0) else F.hy[i, j + 1]
    dR = 0.0
    dB = 0.0
    kind, f = couette_face_ti(h_hi, True, periodic == 1 or k < n - 1, inv_w)
    if kind == OUTFLOW:
        dB -= f
    else:
        gh = F.g_in
        if kind == INFLOW:
            gh = F.g[hi, j] if ti.static(axis == 0) else F.g[i, hi]
        dR += f * gh
    kind, f = couette_face_ti(h_lo, False, periodic == 1 or k > 0, inv_w)
    if kind == OUTFLOW:
        dB -= f
    else:
        gl = F.g_in
        if kind == INFLOW:
            gl = F.g[lo, j] if ti.static(axis == 0) else F.g[i, lo]
        dR += f * gl
    return dR, dB


@ti.func
def node_cell_ti(F: ti.template(), i, j, px, py):
    """(iw, ie, js, jn, inv_wx, inv_wy) of node (i, j): its neighbours and control-volume widths."""
    iw, ie, inv_wx = axis_neighbours_ti(i, F.p.shape[0], px, F.inv_dx)
    js, jn, inv_wy = axis_neighbours_ti(j, F.p.shape[1], py, F.inv_dy)
    return iw, ie, js, jn, inv_wx, inv_wy


@ti.func
def node_terms_ti(F: ti.template(), i, j, px, py, source: ti.template()):
    """(R0, aP, bP) of node (i, j) from the current neighbour values: the pressure conductances
    aX = k_face inv_w / d, aP their sum, the Couette terms (``couette_axis_ti``) and the squeeze
    (bP += c_now h, R0 += the older states' part; ``source`` False: without ``s0``)."""
    iw, ie, js, jn, inv_wx, inv_wy = node_cell_ti(F, i, j, px, py)
    kw = F.kx[i, j]
    ke = F.kx[i + 1, j]
    ks = F.ky[i, j]
    kn = F.ky[i, j + 1]
    sx = inv_wx * F.inv_dx
    sy = inv_wy * F.inv_dy
    aP = sx * (ke + kw) + sy * (kn + ks)
    R0 = sx * (ke * F.p[ie, j] + kw * F.p[iw, j]) + sy * (kn * F.p[i, jn] + ks * F.p[i, js])
    if ti.static(source):
        R0 += F.s0[i, j]
    bP = F.sq[i, j]
    # Couette fluxes F = H * g_upwind through each face; R gets -(F_out - F_in).
    dR, dB = couette_axis_ti(F, i, j, 0, iw, ie, inv_wx, px)
    R0 += dR
    bP += dB
    dR, dB = couette_axis_ti(F, i, j, 1, js, jn, inv_wy, py)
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

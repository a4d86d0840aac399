"""The film's discretisation on the host: the face averages, the squeeze, the edges and fixed
nodes (``assemble``), and the balance of ``balance.py`` (the one definition, Taichi node
functions) laid out as a stencil and sparse matrices for the host paths (``stencil``,
``residual_field``, ``sparse_operators``). Layout of the arrays and the balance itself: see
``balance.py``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .flow_factors import FlowFactors
from .inputs import as_float_array
from . import tolerances as T
from . import kernels
from .balance import MODES
from .workspace import workspace_of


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
    workspaces: dict | None = field(default=None, repr=False, compare=False)
    """The owning problem's workspaces (``workspace.py``), whose arrays and packs the host paths'
    kernels run on; None: arrays built for each call."""

    @functools.cached_property
    def stencil(self) -> "Stencil":
        """Every node's terms of the balance (``stencil``), laid out when a host path first asks:
        the Taichi iteration reads the coefficients themselves."""
        return stencil(self)

    @functools.cached_property
    def scale(self) -> float:
        """The residual's scale [m/s]: the largest source term, the balance with p = 0 and g = 1
        on the free nodes (Couette, squeeze and fixed-pressure contributions). The net source
        can be a cancellation (a film that barely moves: h/dt - h_old/dt), whose round-off a
        residual relative to it could never get below, so it is floored at ``GROSS_FLOOR`` of
        the gross accumulation and transport terms. ``kernels.reynolds_solve_serial`` finds the
        same in its launch."""
        st, free = self.stencil, self.fixed == 0
        p_src = np.where(free, 0.0, self.p_fixed)
        g_src = np.where(free, 1.0, self.g_in)
        f = np.abs(balance(st, p_src, g_src))[free]
        gross = (np.abs(st.bP) + np.abs(st.rc))[free]
        scale = max(float(f.max()), T.GROSS_FLOOR * float(gross.max())) if f.size else 0.0
        return scale if scale > 0.0 else 1e-300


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


def assemble(problem, h, U, transient) -> Discretisation:
    """The coefficients of ``problem`` (a ``problem.FilmProblem``, its inputs validated once
    there) at the film ``h`` [m]; ``U`` (Ux, Uy) [m/s]; ``transient`` a ``problem.Transient``,
    None when steady. Its stencil and residual scale are laid out when first asked for."""
    cav, ax, ay = problem.cavitation, problem.x, problem.y
    ffv = problem.flow_factors(h)
    if not isinstance(ffv, FlowFactors):
        raise ValueError(f"flow_factors: the model must return FlowFactors, got {type(ffv).__name__}")
    for name in ("phi_x", "phi_y", "hc_x", "hc_y"):
        arr = as_float_array(f"flow_factors.{name}", getattr(ffv, name), h.shape)
        if (arr < 0.0).any():
            raise ValueError(f"flow_factors.{name}: negative values (min {arr.min():g})")
    base = problem.conductance(h, U)
    kx, hx = faces(ffv.phi_x * base, ffv.hc_x, U[0], 0, ax.periodic)
    ky, hy = faces(ffv.phi_y * base, ffv.hc_y, U[1], 1, ay.periodic)
    sq, s0 = _squeeze(h, transient)
    if problem.grading is not None:             # graded axes, scaled onto the uniform balance
        (rx, fx), (ry, fy) = problem.grading
        kx, hx = kx * fx[:, None] * ry[None, :], hx * ry[None, :]
        ky, hy = ky * rx[:, None] * fy[None, :], hy * rx[:, None]
        row = rx[:, None] * ry[None, :]
        sq, s0 = sq * row, s0 * row
    nodes = problem.nodes
    return Discretisation(kx, ky, hx, hy, sq, s0, nodes.fixed, nodes.p_fixed, ax, ay, float(problem.g_in), MODES[cav],
                          float(problem.p_cav), cav == "half-sommerfeld", workspaces=problem.workspaces)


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
    """The nodes held at a pressure (the edges' and the mask's) of a problem: constants of the
    problem (``FilmProblem.nodes``), built once, read-only."""

    fixed: np.ndarray       # int32 mask
    p_fixed: np.ndarray     # prescribed pressure [Pa] where fixed (0 elsewhere)


def fixed_nodes(shape, ax: Axis, ay: Axis, mask, p_fixed) -> Nodes:
    """The :class:`Nodes` of a grid with these axes, fixed ``mask`` and ``p_fixed`` [Pa]."""
    fixed, pf = _fixed_nodes(shape, ax, ay, mask, p_fixed)
    out = Nodes(fixed, pf)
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


def stencil(d: Discretisation) -> Stencil:
    """Every node's terms of the balance, from the kernels' definition (``kernels.fill_stencil``),
    filled on the workspace's arrays and copied out."""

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

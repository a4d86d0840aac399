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

    @property
    def wraps_odd(self) -> bool:
        """A periodic axis with an odd node count: a red-black colouring meets its own colour
        across the wrap, so the sweeps that need a consistent colouring leave its last line."""
        return self.periodic and self.n % 2 == 1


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
    """Face conductance and Couette coefficient along ``axis`` (length n+1 on that axis), written
    on an index along ``axis`` (``at``) so both axes fill C-ordered arrays in place (every
    solve comes here twice)."""
    n = k.shape[axis]
    shape = list(k.shape)
    shape[axis] = n + 1
    kf = np.zeros(shape)
    hf = np.zeros(shape)

    def at(i):
        ix = [slice(None)] * k.ndim
        ix[axis] = i
        return tuple(ix)

    lo, hi = at(slice(None, -1)), at(slice(1, None))
    kf[at(slice(1, n))] = 0.5 * (k[lo] + k[hi])
    hf[at(slice(1, n))] = 0.25 * u * (hc[lo] + hc[hi])
    if periodic:
        kf[at(0)] = kf[at(n)] = 0.5 * (k[at(-1)] + k[at(0)])
        hf[at(0)] = hf[at(n)] = 0.25 * u * (hc[at(-1)] + hc[at(0)])
    else:
        hf[at(0)] = 0.5 * u * hc[at(0)]
        hf[at(n)] = 0.5 * u * hc[at(-1)]
    return kf, hf


FACE_THICKNESS = ("mean", "interpolated")
"""How a face's coefficients are taken (``FilmProblem.build(face_thickness=...)``): ``mean``, the
mean of its two nodes' conductances and Couette thicknesses; ``interpolated``, the conductance
and Couette thickness of the film thickness interpolated to the face (``face_thickness``). Both
are second order; the mean of h^3 carries (h^3)'' dx^2/8, 3 h h'^2 dx^2/4 more than h^3 of the
face's own thickness, which dominates where the film narrows fast (a journal at eps = 0.8)."""


@functools.lru_cache(maxsize=64)
def _interpolation(n, d, periodic, x_bytes):
    """What ``face_thickness`` needs of an axis, built once per axis: the nodes' positions'
    second-divided-difference weights (``wd`` (3, n), on the nodes ``node + off`` (3, n); a
    bounded axis's end nodes take their neighbour's difference), each face's two nodes (``lo``,
    ``hi``), the differences centred on its left and right node, ``q`` = dhf/dD = -(spacing/2)^2
    (0 on a bounded axis's edge faces) and ``cols`` (4, n+1), the nodes f-2..f+1 (wrapped, or
    clipped to the axis)."""
    x = d * np.arange(n) if x_bytes is None else np.frombuffer(x_bytes)
    j, f = np.arange(n), np.arange(n + 1)
    if periodic:
        off = np.tile(np.array([-1, 0, 1])[:, None], (1, n))
        wd = np.tile(np.array([1.0, -2.0, 1.0])[:, None] / (2.0 * d * d), (1, n))
        spacing = np.full(n + 1, d)
    else:
        c = np.clip(j, 1, n - 2)                    # the centre each node's difference uses
        xa, xb, xc = x[c - 1], x[c], x[c + 1]
        wd = np.stack([1.0 / ((xb - xa) * (xc - xa)), -(1.0 / (xc - xb) + 1.0 / (xb - xa)) / (xc - xa),
                       1.0 / ((xc - xb) * (xc - xa))])
        off = np.stack([c - 1 - j, c - j, c + 1 - j])
        spacing = np.concatenate([[0.0], np.diff(x), [0.0]])   # the edge faces sit on their nodes
    cols = f[None, :] + np.arange(-2, 2)[:, None]
    cols = cols % n if periodic else np.clip(cols, 0, n - 1)
    out = dict(nodes=(j + off) % n, wd=wd, left=(f - 1) % n, right=f % n, q=-0.25 * spacing ** 2, cols=cols,
               lo=cols[1], hi=cols[2])
    for v in out.values():
        v.flags.writeable = False
    return out


def face_thickness(h, a: Axis, x=None, weights=False):
    """The film thickness at the faces along axis 0 of ``h`` (n+1 faces, face f between nodes
    f-1 and f; a bounded axis's faces 0 and n its end nodes, a periodic axis's both the face
    between n-1 and 0); with ``weights`` also its derivatives, ``(hf, cols, W)``: ``W[k]`` =
    dhf/dh at the node ``cols[k]`` (k over the four nodes f-2..f+1; zero weights where a node is
    outside).

    hf is the mean of the two nodes plus the quadratic's correction -(D/2)^2 h[., ., .], the
    second divided difference of the nodes f-2..f or f-1..f+1 taken by minmod (the smaller of
    the two where they agree in sign, else none): exact for a parabola, third order on a smooth
    film, the plain mean at a step or a kink (no overshoot), and never below half the smaller
    node. Where the two differences tie or one vanishes it has a kink, and ``W`` is one side's
    derivative there. ``x``: the nodes' positions [m] (a graded axis); None: evenly spaced at
    ``a.d``."""
    n = h.shape[0]
    xb = None if x is None else np.ascontiguousarray(x, dtype=float).tobytes()
    it = _interpolation(n, float(a.d), bool(a.periodic), xb) if n >= 3 else None
    tail = (slice(None),) + (None,) * (h.ndim - 1)
    if it is None:                                  # too few nodes for a curvature: the mean
        f = np.arange(n + 1)
        lo, hi = np.clip(f - 1, 0, n - 1), np.clip(f, 0, n - 1)
        hf = 0.5 * (h[lo] + h[hi])
        if not weights:
            return hf
        W = np.zeros((4, n + 1) + h.shape[1:])
        W[1] += 0.5
        W[2] += 0.5
        return hf, np.stack([lo, lo, hi, hi]), W
    wd, nodes = it["wd"], it["nodes"]
    D = wd[0][tail] * h[nodes[0]] + wd[1][tail] * h[nodes[1]] + wd[2][tail] * h[nodes[2]]
    Dl, Dr = D[it["left"]], D[it["right"]]
    agree = Dl * Dr > 0.0
    use_left = agree & (np.abs(Dl) <= np.abs(Dr))
    use_right = agree & ~use_left
    q = it["q"][tail]
    hlo, hhi = h[it["lo"]], h[it["hi"]]
    hf = 0.5 * (hlo + hhi) + q * np.where(use_left, Dl, np.where(use_right, Dr, 0.0))
    floor = 0.5 * np.minimum(hlo, hhi)
    low = hf < floor                                # a narrow valley's parabola: held there
    hf = np.where(low, floor, hf)
    if not weights:
        return hf
    cols = it["cols"]
    W = np.zeros((4, n + 1) + h.shape[1:])
    W[1] += 0.5
    W[2] += 0.5
    f = np.arange(n + 1)
    for centre, use in ((it["left"], use_left), (it["right"], use_right)):
        for k in range(3):
            col = nodes[k][centre]                  # the node this weight is on
            slot = np.argmax(col[:, None] == cols.T, axis=1)    # its place among f-2..f+1
            W[slot, f] += np.where(use, q * wd[k][centre][tail], 0.0)
    if not a.periodic:                              # the edge faces are their nodes (q = 0 there)
        W[:, 0], W[:, n] = 0.0, 0.0
        W[2, 0] = W[1, n] = 1.0
    if low.any():
        lo_min = hlo <= hhi
        W = np.where(low[None], 0.0, W)
        W[1] = np.where(low & lo_min, 0.5, W[1])
        W[2] = np.where(low & ~lo_min, 0.5, W[2])
    return hf, cols, W


def assemble(problem, h, U, transient) -> Discretisation:
    """The coefficients of ``problem`` (a ``problem.FilmProblem``, its inputs validated once
    there) at the film ``h`` [m]; ``U`` (Ux, Uy) [m/s]; ``transient`` a ``problem.Transient``,
    None when steady. Its stencil and residual scale are laid out when first asked for."""
    cav, ax, ay = problem.cavitation, problem.x, problem.y
    if problem.face_thickness == "interpolated":
        kx, hx = face_coefficients(problem, thickness_at_faces(problem, h, 0), U, 0)
        ky, hy = face_coefficients(problem, thickness_at_faces(problem, h, 1), U, 1)
    else:
        ffv = flow_factors_of(problem, h)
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


def flow_factors_of(problem, h):
    """The problem's flow factors at the film ``h`` (nodes or faces), checked: FlowFactors of
    arrays of h's shape, none negative."""
    ffv = problem.flow_factors(h)
    if not isinstance(ffv, FlowFactors):
        raise ValueError(f"flow_factors: the model must return FlowFactors, got {type(ffv).__name__}")
    for name in ("phi_x", "phi_y", "hc_x", "hc_y"):
        arr = as_float_array(f"flow_factors.{name}", getattr(ffv, name), h.shape)
        if (arr < 0.0).any():
            raise ValueError(f"flow_factors.{name}: negative values (min {arr.min():g})")
    return ffv


def thickness_at_faces(problem, h, axis, weights=False):
    """``face_thickness`` along ``axis`` of the film ``h`` [m] on the problem's grid: hf with n+1
    faces on that axis; with ``weights`` (hf, cols (4, n+1), W (4, n+1, other axis) along axis 0
    of the swapped view)."""
    a, x = (problem.x, problem.x_nodes) if axis == 0 else (problem.y, problem.y_nodes)
    out = face_thickness(h.swapaxes(0, axis), a, x, weights)
    hf = out[0] if weights else out
    hf = np.ascontiguousarray(hf.swapaxes(0, axis))
    return (hf,) + tuple(out[1:]) if weights else hf


def face_coefficients(problem, hf, U, axis):
    """(conductance phi h^3/(12 mu) [m^3/(Pa s)], Couette coefficient U/2 hc [m^2/s]) of the
    faces along ``axis`` at their film ``hf`` [m]: the flow factors and the shear thinning at the
    face's own thickness, the viscosity the mean of the two nodes'. A bounded axis's edge faces
    conduct nothing (as ``faces``)."""
    a = problem.x if axis == 0 else problem.y
    ffv = flow_factors_of(problem, hf)
    mu = problem.mu
    if np.ndim(mu):
        m = np.moveaxis(mu, axis, 0)
        mf = np.concatenate([m[-1:] if a.periodic else m[:1], m, m[:1] if a.periodic else m[-1:]])
        mu = np.moveaxis(0.5 * (mf[:-1] + mf[1:]), 0, axis)
    k = (ffv.phi_x, ffv.phi_y)[axis] * problem.conductance(hf, U, mu=mu)
    if not a.periodic:
        edge = [slice(None), slice(None)]
        for i in (0, -1):
            edge[axis] = i
            k[tuple(edge)] = 0.0
    return k, 0.5 * U[axis] * (ffv.hc_x, ffv.hc_y)[axis]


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

"""Average Reynolds equation with cavitation on a uniform grid: :func:`solve_reynolds`.

Units: SI throughout (m, s, Pa, Pa s). Indexing: node (i, j) of an (nx, ny) array sits at
x = i*dx, y = j*dy; on a periodic axis the last node is one step short of the period.

Equation (mass balance of the gap, moving surface at velocity U against the stationary one):

    div( phi h^3/(12 mu) grad p ) = div( U g hc / 2 ) + d(g h)/dt

with fill fraction g (g = 1 in full film) and, for ``cavitation="jfo"``, the complementarity
p >= p_cav, 0 <= g <= 1, (p - p_cav)(1 - g) = 0 (Jakobsson-Floberg-Olsson, Elrod-Adams).

Discretisation (finite volumes centred on the nodes, second order in full film):
- face conductance k = phi h^3/(12 mu), arithmetic mean of the two nodes;
- Couette flux through a face: U/2 * (mean hc of the two nodes) * g taken upwind of the face
  (first-order upwinding acts on g only, so full-film solutions keep second order);
- on an edge that is not periodic the control volume is half a cell wide; a symmetry edge
  has zero pressure-gradient flux and passes the Couette flux U/2 hc g with g upwind
  (g_in when fluid enters); a fixed-pressure edge holds p and g = g_in on its nodes;
- squeeze by backward Euler, (g h - g_old h_old)/dt, so successive transient calls
  conserve fluid volume exactly (to the solver tolerance).

Residual: at each free node the mass-balance residual [m/s] of the local complementarity
problem (see ``kernels.py``), its maximum divided by the largest source term of the
problem (Couette, squeeze and fixed-pressure contributions with p = 0 and g = 1 on free
nodes). ``tol`` applies to this relative residual.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import ConvergenceError
from .flow_factors import FlowFactors, Smooth

CAVITATION_MODELS = ("jfo", "reynolds", "half-sommerfeld", "none")
BACKENDS = ("taichi", "scipy")
SOLVERS = ("auto", "sor", "multigrid")
MULTIGRID_MIN_NODES = 32768
"""``solver="auto"`` takes multigrid from this many nodes (and 3 levels) up, SOR below."""
MULTIGRID_MAX_CYCLES = 500
BC_KEYS = ("x-", "x+", "y-", "y+")
_MODE = {"none": 0, "half-sommerfeld": 0, "reynolds": 1, "jfo": 2}
OMEGA_MAX_CAVITATION = 1.95
GROSS_FLOOR = 1e-6
"""Least residual scale, relative to the gross terms of the mass balance (see _discretise)."""


@dataclass(frozen=True)
class ReynoldsSolution:
    """Result of :func:`solve_reynolds`.

    p : (nx, ny) pressure [Pa]; g : (nx, ny) fill fraction [-] (1 in full film, g_in on
    fixed-pressure nodes); iterations : sweeps (taichi SOR), V-cycles (taichi multigrid) or
    active-set passes (scipy); residual : relative residual reached; converged : residual <=
    tol; solver : "sor", "multigrid" or "direct"; sweep_equivalents : the work in sweeps of
    the finest grid (all levels' sweeps weighted by their node counts; SOR: its sweeps).
    """

    p: np.ndarray
    g: np.ndarray
    iterations: int
    residual: float
    converged: bool
    backend: str = "taichi"
    omega: float = float("nan")
    solver: str = "sor"
    sweep_equivalents: float = float("nan")


@dataclass(frozen=True)
class _Axis:
    n: int
    d: float
    periodic: bool
    lo: float | None   # fixed pressure on the low edge, None for symmetry/periodic
    hi: float | None


@dataclass(frozen=True)
class Discretisation:
    """Face and node coefficient arrays of one solve (see ``kernels.py`` for the layout)."""

    kx: np.ndarray
    ky: np.ndarray
    hx: np.ndarray
    hy: np.ndarray
    sq: np.ndarray
    s0: np.ndarray
    fixed: np.ndarray      # int32 mask
    p_fixed: np.ndarray    # prescribed pressure where fixed (0 elsewhere)
    x: _Axis
    y: _Axis
    g_in: float
    mode: int
    p_cav: float
    clip: bool             # half-Sommerfeld: clip after the linear solve
    scale: float = field(default=1.0)


# --------------------------------------------------------------------------- validation

def _as_float_array(name, value, shape=None):
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected an array of numbers, got {type(value).__name__}") from None
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape} (the shape of h), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: non-finite value {arr[tuple(bad)]} at index {tuple(int(b) for b in bad)}")
    return arr


def _positive_scalar(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}={value!r}: expected a positive number")
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name}={value!r}: expected a finite number > 0")
    return v


def _parse_bc(bc, nx, ny, dx, dy):
    if not isinstance(bc, dict):
        raise ValueError(f"bc: expected a dict with keys {BC_KEYS}, got {type(bc).__name__}")
    unknown = sorted(set(bc) - set(BC_KEYS))
    missing = [k for k in BC_KEYS if k not in bc]
    if unknown or missing:
        raise ValueError(f"bc: keys must be exactly {list(BC_KEYS)}; missing {missing}, unknown {unknown}")
    kinds = {}
    for key in BC_KEYS:
        v = bc[key]
        if isinstance(v, str):
            if v not in ("periodic", "symmetry"):
                raise ValueError(f"bc[{key!r}]={v!r}: expected 'periodic', 'symmetry' or a pressure [Pa]")
            kinds[key] = v
        elif isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(float(v)):
            kinds[key] = float(v)
        else:
            raise ValueError(f"bc[{key!r}]={v!r}: expected 'periodic', 'symmetry' or a finite pressure [Pa]")
    axes = []
    for ax, n, d in (("x", nx, dx), ("y", ny, dy)):
        lo, hi = kinds[ax + "-"], kinds[ax + "+"]
        per = lo == "periodic", hi == "periodic"
        if per[0] != per[1]:
            raise ValueError(
                f"bc: axis {ax} is periodic on one edge only ({ax}-={lo!r}, {ax}+={hi!r}); "
                "periodic must be given on both edges of an axis"
            )
        fixed_lo = lo if isinstance(lo, float) else None
        fixed_hi = hi if isinstance(hi, float) else None
        if n == 1 and (fixed_lo is not None or fixed_hi is not None):
            raise ValueError(f"bc: axis {ax} has one node; its edges must be 'symmetry' or 'periodic'")
        axes.append(_Axis(n, d, per[0], fixed_lo, fixed_hi))
    return axes[0], axes[1]


# --------------------------------------------------------------------------- assembly

def _faces(k, hc, u, axis, periodic):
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


def _assemble(h, mu, U, ax, ay, cav, p_cav, g_in, dt, h_old, g_old, ff, fixed_mask, p_fixed):
    nx, ny = h.shape
    ffv = ff(h)
    if not isinstance(ffv, FlowFactors):
        raise ValueError(f"flow_factors: the model must return FlowFactors, got {type(ffv).__name__}")
    for name in ("phi_x", "phi_y", "hc_x", "hc_y"):
        arr = _as_float_array(f"flow_factors.{name}", getattr(ffv, name), h.shape)
        if np.any(arr < 0.0):
            raise ValueError(f"flow_factors.{name}: negative values (min {arr.min():g})")
    base = h ** 3 / (12.0 * mu)
    kx, hx = _faces(ffv.phi_x * base, ffv.hc_x, U[0], 0, ax.periodic)
    ky, hy = _faces(ffv.phi_y * base, ffv.hc_y, U[1], 1, ay.periodic)
    if dt is None:
        sq = np.zeros_like(h)
        s0 = np.zeros_like(h)
    else:
        sq = h / dt
        s0 = g_old * h_old / dt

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
    d = Discretisation(kx, ky, hx, hy, sq, s0, fixed, pf, ax, ay, float(g_in), _MODE[cav],
                       float(p_cav), cav == "half-sommerfeld")
    st = _stencil(d)
    free = fixed == 0
    p_src = np.where(free, 0.0, pf)
    g_src = np.where(free, 1.0, g_in)
    f = np.abs(_balance(st, p_src, g_src))[free]
    # the net source can be a cancellation (a film that barely moves: h/dt - h_old/dt), whose
    # round-off a residual relative to it could never get below; floor it at GROSS_FLOOR of
    # the gross accumulation and transport terms
    gross = (np.abs(st.bP) + np.abs(st.rc))[free]
    scale = max(float(f.max()), GROSS_FLOOR * float(gross.max())) if f.size else 0.0
    return Discretisation(**{**d.__dict__, "scale": scale if scale > 0.0 else 1e-300}), st


def _neighbours(a: _Axis):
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


@dataclass(frozen=True)
class _Stencil:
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


def _stencil(d: Discretisation) -> _Stencil:
    ax, ay = d.x, d.y
    iw, ie, wx = _neighbours(ax)
    js, jn, wy = _neighbours(ay)
    wx = wx[:, None]
    wy = wy[None, :]
    aW = wx / ax.d * d.kx[:-1]
    aE = wx / ax.d * d.kx[1:]
    aS = wy / ay.d * d.ky[:, :-1]
    aN = wy / ay.d * d.ky[:, 1:]
    aP = aE + aW + aN + aS
    bP = d.sq.copy()
    rc = d.s0.copy()
    c = {}
    for name, hf_lo, hf_hi, w, axis, a in (("x", d.hx[:-1], d.hx[1:], wx, 0, ax),
                                           ("y", d.hy[:, :-1], d.hy[:, 1:], wy, 1, ay)):
        edge_hi = np.zeros(hf_hi.shape, bool)
        edge_lo = np.zeros(hf_lo.shape, bool)
        if not a.periodic:
            sl = [slice(None), slice(None)]
            sl[axis] = -1
            edge_hi[tuple(sl)] = True
            sl[axis] = 0
            edge_lo[tuple(sl)] = True
        # high face: outflow carries g_P, inflow g of the high neighbour (g_in at an edge)
        out_hi = hf_hi > 0.0
        bP += np.where(out_hi, w * hf_hi, 0.0)
        c_hi = np.where(~out_hi & ~edge_hi, w * hf_hi, 0.0)
        rc -= np.where(~out_hi & edge_hi, w * hf_hi * d.g_in, 0.0)
        # low face: inflow (H > 0) carries g of the low neighbour, outflow g_P
        in_lo = hf_lo > 0.0
        c_lo = np.where(in_lo & ~edge_lo, -w * hf_lo, 0.0)
        rc += np.where(in_lo & edge_lo, w * hf_lo * d.g_in, 0.0)
        bP -= np.where(~in_lo, w * hf_lo, 0.0)
        c[name] = (c_lo, c_hi)
    return _Stencil(iw, ie, js, jn, aE, aW, aN, aS, aP, c["x"][1], c["x"][0], c["y"][1],
                    c["y"][0], bP, rc)


def _r0(st: _Stencil, p, g):
    """Everything in R except the node's own p and g terms."""
    return (st.aE * p[st.ie, :] + st.aW * p[st.iw, :] + st.aN * p[:, st.jn] + st.aS * p[:, st.js]
            - st.cE * g[st.ie, :] - st.cW * g[st.iw, :] - st.cN * g[:, st.jn] - st.cS * g[:, st.js]
            + st.rc)


def _balance(st: _Stencil, p, g):
    return _r0(st, p, g) - st.aP * p - st.bP * g


def residual_field(d: Discretisation, st: _Stencil, p, g):
    """Absolute residual [m/s] at each free node, the same definition as the kernel."""
    R0 = _r0(st, p, g)
    if d.mode == 0:
        r = np.abs(R0 - st.aP * p - st.bP * g)
    else:
        p_ff = (R0 - st.bP) / st.aP
        if d.mode == 1:
            p_loc, g_loc = np.maximum(p_ff, d.p_cav), np.ones_like(p)
        else:
            cav = p_ff < d.p_cav
            p_loc = np.where(cav, d.p_cav, p_ff)
            with np.errstate(divide="ignore", invalid="ignore"):
                g_cav = np.clip((R0 - st.aP * d.p_cav) / st.bP, 0.0, 1.0)
            g_loc = np.where(cav, np.where(st.bP > 0.0, g_cav, g), 1.0)
        r = np.abs(st.aP * (p_loc - p) + st.bP * (g_loc - g))
    return np.where(d.fixed == 0, r, 0.0)


# --------------------------------------------------------------------------- backends

def _omega_auto(d: Discretisation) -> float:
    """Optimal SOR factor of the constant-coefficient problem on this grid and these edges."""
    return _omega_for(d.x, d.y, d.mode)


def _omega_for(ax: _Axis, ay: _Axis, mode: int) -> float:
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
        omega = min(omega, OMEGA_MAX_CAVITATION)
    return omega


class _Workspace:
    """Device arrays reused across solves of one grid shape (one copy in, one copy out)."""

    _cache: dict = {}

    @classmethod
    def get(cls, nx, ny):
        import taichi as ti

        key = (nx, ny)
        ws = cls._cache.get(key)
        if ws is None:
            f = lambda *s: ti.ndarray(ti.f64, shape=s)  # noqa: E731
            ws = dict(p=f(nx, ny), g=f(nx, ny), kx=f(nx + 1, ny), ky=f(nx, ny + 1),
                      hx=f(nx + 1, ny), hy=f(nx, ny + 1), sq=f(nx, ny), s0=f(nx, ny),
                      fixed=ti.ndarray(ti.i32, shape=(nx, ny)))
            cls._cache[key] = ws
        return ws

    @classmethod
    def clear(cls):
        cls._cache.clear()


def _solve_taichi(d: Discretisation, p, g, tol, max_iter, omega, solver="sor", cold=True):
    from . import kernels, runtime

    cfg = runtime.ensure_init()
    if solver == "multigrid":
        from .multigrid import solve_multigrid

        # the hierarchy is built from host arrays and moved to the device level by level
        p_out, g_out, it, res, nbad, stats = solve_multigrid(
            d, np.ascontiguousarray(p), np.ascontiguousarray(g), tol, max_iter, omega,
            device=cfg.arch != "cpu", fmg=cold)
        return _checked(p_out, g_out, it, res, nbad, stats.fine_sweep_equivalents, omega, solver, tol)
    nx, ny = p.shape
    arrays = (("p", p), ("g", g), ("kx", d.kx), ("ky", d.ky), ("hx", d.hx), ("hy", d.hy),
              ("sq", d.sq), ("s0", d.s0), ("fixed", d.fixed))
    if cfg.arch == "cpu":
        # kernels take C-contiguous numpy arrays in place on the CPU: no copies, and no
        # extra launches (each ti.ndarray.from_numpy is one)
        ws = {name: np.ascontiguousarray(arr) for name, arr in arrays}
    else:
        if _Workspace._cache and getattr(_Workspace, "_arch", None) != cfg:
            _Workspace.clear()
        _Workspace._arch = cfg
        ws = _Workspace.get(nx, ny)
        for name, arr in arrays:
            ws[name].from_numpy(np.ascontiguousarray(arr))
    common = (ws["p"], ws["g"], ws["kx"], ws["ky"], ws["hx"], ws["hy"], ws["sq"], ws["s0"],
              ws["fixed"], 1.0 / d.x.d, 1.0 / d.y.d, int(d.x.periodic), int(d.y.periodic), d.g_in,
              d.mode)

    serial = cfg.arch == "cpu" and nx * ny <= kernels.SERIAL_MAX_NODES
    if serial:
        it, r, nbad = kernels.reynolds_solve_serial(*common, omega, d.p_cav, tol * d.scale,
                                                    int(max_iter), kernels.CHECK_EVERY)
        it, res, nbad = int(it), r / d.scale, int(nbad)
        work = float(it)
    else:
        leftover = (d.x.periodic and nx % 2 == 1) or (d.y.periodic and ny % 2 == 1)

        def residual():
            r, nbad = kernels.reynolds_residual(*common, d.p_cav)
            return r / d.scale, int(nbad)

        it = 0
        res, nbad = residual()
        while res > tol and nbad == 0 and it < max_iter:
            for _ in range(kernels.CHECK_EVERY):
                kernels.reynolds_sweep(*common, omega, d.p_cav)
                if leftover:
                    kernels.reynolds_sweep_leftover(*common, omega, d.p_cav)
            it += kernels.CHECK_EVERY
            res, nbad = residual()
        work = float(it)
    p_out = ws["p"] if cfg.arch == "cpu" else ws["p"].to_numpy()
    g_out = ws["g"] if cfg.arch == "cpu" else ws["g"].to_numpy()
    return _checked(p_out, g_out, it, res, nbad, work, omega, solver, tol)


def _checked(p_out, g_out, it, res, nbad, work, omega, solver, tol):
    if nbad:
        bad = np.argwhere(~np.isfinite(p_out) | ~np.isfinite(g_out))
        where = tuple(int(b) for b in bad[0]) if bad.size else "?"
        raise ConvergenceError(
            f"Reynolds solve produced non-finite values at {nbad} node(s) (first at {where}) after "
            f"{it} {'V-cycles' if solver == 'multigrid' else 'sweeps'}; the {solver} iteration "
            f"diverged: lower omega (was {omega:.3f}) or check h and U for extreme values",
            iterations=it, residual=float("inf"), tol=tol)
    return p_out, g_out, it, res, work


def _sparse_operators(d: Discretisation, st: _Stencil):
    nx, ny = d.fixed.shape
    n = nx * ny
    k = np.arange(n).reshape(nx, ny)
    rows, cols_p, vals_p, cols_g, vals_g = [], [], [], [], []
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


def _solve_scipy(d: Discretisation, st: _Stencil, p, g, warm=False, max_passes=200):
    """Direct sparse solve (SuperLU) inside a primal-dual active-set loop."""
    Ap, Ag = _sparse_operators(d, st)
    free = (d.fixed == 0).ravel()
    p = p.ravel().copy()
    g = g.ravel().copy()
    bP = st.bP.ravel()
    rc = st.rc.ravel()
    pscale = max(float(np.abs(p[~free]).max()) if (~free).any() else 0.0, 1.0)
    full = free.copy()
    if d.mode == 2:
        full &= g >= 1.0             # a warm start (g0 < 1) brings its cavitated set
    elif d.mode == 1 and warm:
        full &= p > d.p_cav
    zero = np.zeros_like(free)       # JFO nodes held at g = 0 (no fluid, R(p_cav, 0) < 0)
    passes = 0
    for passes in range(1, max_passes + 1):
        cav = free & ~full
        solvable = cav & ~zero & (bP > 0.0) if d.mode == 2 else np.zeros_like(free)
        up = full
        ug = solvable
        p_known = np.where(up, 0.0, np.where(cav, d.p_cav, p))
        g_known = np.where(ug, 0.0, np.where(full, 1.0, np.where(zero, 0.0, g)))
        if d.mode != 2:
            g_known = np.where(free, 1.0, g)
        rows = up | ug
        rhs = -(Ap @ p_known + Ag @ g_known + rc)[rows]
        M = sp.hstack([Ap[:, up], Ag[:, ug]]).tocsr()[rows]
        try:
            z = spla.spsolve(M.tocsc(), rhs)
        except RuntimeError as exc:
            raise ConvergenceError(
                f"scipy backend: singular system ({exc}); the pressure level is undetermined "
                "(give a fixed pressure on an edge or node)", iterations=passes,
                residual=float("inf"), tol=0.0) from exc
        if not np.all(np.isfinite(z)):
            raise ConvergenceError(
                "scipy backend: singular system (non-finite solution); give a fixed pressure "
                "on an edge or node", iterations=passes, residual=float("inf"), tol=0.0)
        p = p_known.copy()
        g = g_known.copy()
        nu = int(up.sum())
        p[up] = z[:nu]
        g[ug] = z[nu:]
        if d.mode == 0:
            break
        eps = 1e-12 * pscale
        to_cav = full & (p < d.p_cav - eps)
        if d.mode == 1:
            R = Ap @ np.where(cav, d.p_cav, p) + Ag @ np.ones_like(g) + rc
            to_full = cav & (R > 1e-12 * d.scale)
            new_zero = np.zeros_like(free)
            leave_zero = np.zeros_like(free)
        else:
            to_full = solvable & (g > 1.0 + 1e-12)
            new_zero = solvable & (g < 0.0)
            g_try = np.where(zero, 0.0, g)
            R0 = Ap @ np.where(cav, d.p_cav, p) + Ag @ g_try + rc
            leave_zero = zero & (R0 > 1e-12 * d.scale)
        if not (to_cav.any() or to_full.any() or new_zero.any() or leave_zero.any()):
            break
        full = (full & ~to_cav) | to_full
        zero = ((zero & ~leave_zero) | new_zero) & ~full
    else:
        raise ConvergenceError(
            f"scipy backend: the cavitation active set did not settle in {max_passes} passes; "
            "try the taichi backend or a warm start (p0, g0)", iterations=max_passes,
            residual=float("inf"), tol=0.0)
    p = p.reshape(d.fixed.shape)
    g = g.reshape(d.fixed.shape)
    if d.mode == 2:
        g = np.where(d.fixed == 1, d.g_in, g)
    return p, g, passes


# --------------------------------------------------------------------------- public API

def solve_reynolds(h, dx, dy, *, mu, U, bc, cavitation="jfo", p_cav=0.0, g_in=1.0,
                   dt=None, h_old=None, g_old=None, flow_factors=None,
                   p0=None, g0=None, tol=1e-8, max_iter=200_000, backend="taichi",
                   fixed=None, p_fixed=0.0, omega=None, raise_on_failure=True, solver="auto"):
    """Solve the (average) Reynolds equation with cavitation on a uniform grid.

    Parameters
    ----------
    h : (nx, ny) array
        Film thickness [m] at the nodes, finite and > 0; node (i, j) at (i*dx, j*dy).
    dx, dy : float
        Grid spacing [m].
    mu : float or (nx, ny) array
        Dynamic viscosity [Pa s], > 0.
    U : (float, float)
        Velocity (Ux, Uy) [m/s] of the moving surface against the stationary one; the
        Couette flux is U h / 2.
    bc : dict
        Keys ``"x-", "x+", "y-", "y+"``; each ``"periodic"`` (both edges of the axis),
        ``"symmetry"`` (zero normal pressure gradient) or a number: a fixed pressure [Pa],
        fluid entering there with fill fraction ``g_in``.
    cavitation : {"jfo", "reynolds", "half-sommerfeld", "none"}
        Mass-conserving JFO (p-g complementarity), Swift-Stieber projection p >= p_cav,
        linear solve then clip below p_cav, or full Sommerfeld.
    p_cav : float
        Cavitation pressure [Pa].
    g_in : float
        Fill fraction [-] of fluid entering through an edge, in [0, 1].
    dt, h_old, g_old : float, array, array, optional
        Transient squeeze term by backward Euler, ``(g h - g_old h_old)/dt``; ``h_old`` is
        required with ``dt``, ``g_old`` defaults to 1.
    flow_factors : callable, optional
        A model from :mod:`taichi_lube.flow_factors` (h -> FlowFactors); None is smooth.
    p0, g0 : arrays, optional
        Warm start [Pa], [-].
    tol : float
        Relative residual to reach (see the module docstring).
    max_iter : int
        Most sweeps (taichi SOR) or V-cycles (taichi multigrid, at most
        ``MULTIGRID_MAX_CYCLES``).
    backend : {"taichi", "scipy"}
        Red-black SOR in Taichi kernels, or a direct sparse solve (SuperLU) in an
        active-set loop: the same discretisation, used as the independent reference.
    fixed : (nx, ny) bool array, optional
        Extra nodes held at ``p_fixed`` [Pa] (e.g. a feed groove or a relief with no film).
    omega : float, optional
        SOR factor in (0, 2); default: the optimum of the constant-coefficient problem for
        SOR, 1 (Gauss-Seidel smoothing) for multigrid.
    solver : {"auto", "sor", "multigrid"}
        Taichi backend: single-grid red-black SOR, or FAS multigrid with the same update as
        smoother (``multigrid.py``); "auto" takes multigrid from ``MULTIGRID_MIN_NODES``
        nodes and three levels up (a periodic axis needs an even node count, a bounded one an
        odd one to coarsen).
    raise_on_failure : bool
        If False, a solve that misses ``tol`` returns ``converged=False`` instead of
        raising :class:`~taichi_lube.errors.ConvergenceError`.

    Returns
    -------
    ReynoldsSolution
        Fields ``p``, ``g``, ``iterations``, ``residual``, ``converged``.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r}: expected one of {', '.join(BACKENDS)}")
    if solver not in SOLVERS:
        raise ValueError(f"solver={solver!r}: expected one of {', '.join(SOLVERS)}")
    tol = _positive_scalar("tol", tol)
    if isinstance(max_iter, bool) or not isinstance(max_iter, numbers.Integral) or max_iter < 1:
        raise ValueError(f"max_iter={max_iter!r}: expected a whole number >= 1")
    if omega is not None and not (isinstance(omega, numbers.Real) and 0.0 < omega < 2.0):
        raise ValueError(f"omega={omega!r}: expected a number in (0, 2)")
    h, shape, dx, dy, d, st, _ = _problem(h, dx, dy, mu, U, bc, cavitation, p_cav, g_in, dt, h_old,
                                          g_old, flow_factors, fixed, p_fixed)
    if cavitation in ("none", "half-sommerfeld") and not d.fixed.any():
        raise ValueError(
            f"bc: no fixed pressure anywhere (bc={bc}, no fixed nodes): with cavitation="
            f"{cavitation!r} the pressure level is undetermined; give a number on an edge")

    p = np.zeros(shape) if p0 is None else _as_float_array("p0", p0, shape).copy()
    g = np.ones(shape) if g0 is None else _as_float_array("g0", g0, shape).copy()
    if d.mode != 0:
        p = np.maximum(p, d.p_cav)
    if d.mode != 2:
        g[:] = 1.0
    g = np.clip(g, 0.0, 1.0)
    fx = d.fixed == 1
    p[fx] = d.p_fixed[fx]
    g[fx] = d.g_in

    if backend == "taichi":
        kind = _choose_solver(d, solver)
        if kind == "multigrid":
            w = 1.0 if omega is None else float(omega)
            n_it = min(int(max_iter), MULTIGRID_MAX_CYCLES)
        else:
            w = _omega_auto(d) if omega is None else float(omega)
            n_it = int(max_iter)
        p, g, it, res, work = _solve_taichi(d, p, g, tol, n_it, w, kind, cold=p0 is None)
    else:
        w, kind = float("nan"), "direct"
        p, g, it = _solve_scipy(d, st, p, g, warm=p0 is not None)
        res = float(residual_field(d, st, p, g).max() / d.scale)
        work = float("nan")
    if d.clip:
        p = np.maximum(p, d.p_cav)
    converged = bool(res <= tol)
    if not converged and raise_on_failure:
        raise ConvergenceError(
            f"Reynolds solve ({backend}, {kind}, cavitation={cavitation!r}, grid {shape[0]}x{shape[1]}) "
            f"did not converge: relative residual {res:.3e} > tol {tol:.1e} after {it} "
            f"{'V-cycles' if kind == 'multigrid' else 'iterations'}; try "
            f"{'solver=sor, ' if kind == 'multigrid' else ''}"
            f"a larger max_iter (was {max_iter}), a warm start (p0, g0), omega closer to 1, a tol "
            f"above the round-off floor (about 1e-16 * {max(shape)}^2 here), or "
            f"raise_on_failure=False to inspect the field",
            iterations=it, residual=res, tol=tol)
    return ReynoldsSolution(p=p, g=g, iterations=int(it), residual=float(res),
                            converged=converged, backend=backend, omega=w, solver=kind,
                            sweep_equivalents=work)


def _problem(h, dx, dy, mu, U, bc, cavitation, p_cav, g_in, dt, h_old, g_old, flow_factors, fixed,
             p_fixed):
    """Validate the problem's inputs (see solve_reynolds) and assemble it; the last item
    returned assembles the same problem at another film thickness (already validated)."""
    h = _as_float_array("h", h)
    if h.ndim != 2 or min(h.shape) < 1:
        raise ValueError(f"h: expected a 2-D array (nx, ny), got shape {h.shape}")
    if np.any(h <= 0.0):
        bad = np.argwhere(h <= 0.0)[0]
        raise ValueError(f"h: film thickness must be > 0, got {h[tuple(bad)]:g} m at index {tuple(int(b) for b in bad)}")
    shape = h.shape
    dx = _positive_scalar("dx", dx)
    dy = _positive_scalar("dy", dy)
    if np.ndim(mu) == 0:
        mu = _positive_scalar("mu", mu) if isinstance(mu, numbers.Real) else _positive_scalar("mu", float(mu))
    else:
        mu = _as_float_array("mu", mu, shape)
        if np.any(mu <= 0.0):
            raise ValueError(f"mu: viscosity must be > 0, got min {mu.min():g} Pa s")
    try:
        U = tuple(float(u) for u in U)
    except TypeError:
        raise ValueError(f"U={U!r}: expected a pair (Ux, Uy) of velocities [m/s]") from None
    if len(U) != 2 or not all(math.isfinite(u) for u in U):
        raise ValueError(f"U={U!r}: expected a pair (Ux, Uy) of finite velocities [m/s]")
    if cavitation not in CAVITATION_MODELS:
        raise ValueError(f"cavitation={cavitation!r}: expected one of {', '.join(CAVITATION_MODELS)}")
    if not (isinstance(p_cav, numbers.Real) and math.isfinite(p_cav)):
        raise ValueError(f"p_cav={p_cav!r}: expected a finite pressure [Pa]")
    if not (isinstance(g_in, numbers.Real) and 0.0 <= g_in <= 1.0):
        raise ValueError(f"g_in={g_in!r}: expected a fill fraction in [0, 1]")
    ax, ay = _parse_bc(bc, shape[0], shape[1], dx, dy)
    if dt is not None:
        dt = _positive_scalar("dt", dt)
        if h_old is None:
            raise ValueError("h_old: required with dt (film thickness [m] at the previous step)")
        h_old = _as_float_array("h_old", h_old, shape)
        if np.any(h_old <= 0.0):
            raise ValueError(f"h_old: film thickness must be > 0, got min {h_old.min():g} m")
        g_old = np.ones(shape) if g_old is None else _as_float_array("g_old", g_old, shape)
        if np.any((g_old < 0.0) | (g_old > 1.0)):
            raise ValueError("g_old: fill fraction must lie in [0, 1]")
    elif h_old is not None or g_old is not None:
        raise ValueError("h_old/g_old: given without dt; pass dt [s] for a transient solve")
    if fixed is not None:
        fixed = np.asarray(fixed)
        if fixed.shape != shape or fixed.dtype != bool:
            raise ValueError(f"fixed: expected a boolean array of shape {shape}, got {fixed.dtype} {fixed.shape}")
    p_fixed = _as_float_array("p_fixed", p_fixed)
    if p_fixed.ndim and p_fixed.shape != shape:
        raise ValueError(f"p_fixed: expected a number or an array of shape {shape}")
    ff = Smooth() if flow_factors is None else flow_factors
    if not callable(ff):
        raise ValueError(f"flow_factors={flow_factors!r}: expected None or a model from taichi_lube.flow_factors")

    def assemble(hh):
        return _assemble(hh, mu, U, ax, ay, cavitation, float(p_cav), float(g_in), dt, h_old,
                         g_old, ff, fixed, p_fixed)

    d, st = assemble(h)
    return h, shape, dx, dy, d, st, assemble


def _choose_solver(d: Discretisation, solver: str) -> str:
    from .multigrid import MIN_LEVELS, level_shapes

    levels = len(level_shapes(d.x, d.y))
    if solver == "multigrid":
        if levels < 2:
            raise ValueError(
                f"solver='multigrid': the grid {d.x.n}x{d.y.n} cannot be coarsened (a periodic "
                "axis needs an even node count >= 8, a bounded one an odd count >= 5); use "
                "solver='sor'")
        return "multigrid"
    if solver == "auto" and d.x.n * d.y.n >= MULTIGRID_MIN_NODES and levels >= MIN_LEVELS:
        return "multigrid"
    return "sor"


def _stencil_rows(st: _Stencil, shape):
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


def film_linearisation(sol: ReynoldsSolution, h, dx, dy, *, mu, U, bc, cavitation="jfo", p_cav=0.0,
                       g_in=1.0, dt=None, h_old=None, g_old=None, flow_factors=None, fixed=None,
                       p_fixed=0.0) -> FilmLinearisation:
    """The response of the discrete solution ``sol`` (of :func:`solve_reynolds` with these
    arguments) to the film thickness, linearised on its active set (the unknowns of the scipy
    path's last pass: p on full-film nodes, g on cavitated JFO nodes; nodes held at p_cav or
    fixed do not respond). dR/dh comes from coloured finite differences of the assembly, one
    per colour of ``_colouring``."""
    h, shape, dx, dy, d, st, assemble = _problem(h, dx, dy, mu, U, bc, cavitation, p_cav, g_in,
                                                 dt, h_old, g_old, flow_factors, fixed, p_fixed)
    p, g = np.asarray(sol.p, float), np.asarray(sol.g, float)
    n = h.size
    R0 = _balance(st, p, g).ravel()
    rows5 = _stencil_rows(st, shape)
    colour = _colouring(rows5, shape)
    eps = 1e-6 * h.ravel()
    rows, cols, vals = [], [], []
    for c in range(colour.max() + 1):
        on = colour == c
        hp = h + np.where(on, eps, 0.0).reshape(shape)
        stc = assemble(hp)[1]
        dR = _balance(stc, p, g).ravel() - R0
        rr = rows5[:, on]
        kk = np.broadcast_to(np.flatnonzero(on), rr.shape)
        keep = rr >= 0
        rows.append(rr[keep])
        cols.append(kk[keep])
        vals.append(dR[rr[keep]] / eps[kk[keep]])
    B = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    Ap, Ag = _sparse_operators(d, st)
    free = (d.fixed == 0).ravel()
    pf, gf = p.ravel(), g.ravel()
    if d.mode == 2:
        up = free & (gf >= 1.0)
        ug = free & ~up & (st.bP.ravel() > 0.0) & (gf > 0.0)
    elif d.mode == 1:
        up = free & (pf > d.p_cav)
        ug = np.zeros_like(free)
    else:
        up = free.copy()
        ug = np.zeros_like(free)
    rowset = up | ug
    M = sp.hstack([Ap[:, up], Ag[:, ug]]).tocsc()[rowset]
    resp = np.flatnonzero(up)
    if d.clip:
        resp = np.where(pf[resp] > d.p_cav, resp, -1)
    return FilmLinearisation(M.tocsc(), B[rowset].tocsr(), resp, n)


def film_sensitivity(sol: ReynoldsSolution, h, dx, dy, **problem) -> np.ndarray:
    """dp/dh [Pa/m], dense (n, n) with n = nx*ny in C order (see :func:`film_linearisation`)."""
    return film_linearisation(sol, h, dx, dy, **problem).dense()

"""Solvers of the film problem: :func:`solve` (a :class:`~.problem.FilmProblem` at a film
thickness) and the one-call convenience :func:`solve_reynolds`.

Units SI (m, s, Pa, Pa s); node (i, j) at (i dx, j dy); the discretisation, the residual and
its scale are those of ``discretisation.py``. ``tol`` applies to the relative residual: the
largest absolute residual of a free node [m/s] over the largest source term.

Backends:
- ``taichi``: red-black SOR (projected SOR, p-g Gauss-Seidel for JFO) in Taichi kernels
  (``kernels.py``), on a single grid or as the smoother of the FAS multigrid
  (``multigrid.py``), chosen by ``solver``;
- ``scipy``: the same discretisation solved by SuperLU inside a primal-dual active-set loop,
  the independent reference.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .. import runtime
from ..errors import ConvergenceError
from . import kernels
from . import tolerances as T
from .discretisation import MODE_JFO, MODE_LINEAR, Discretisation, Stencil, omega_auto, residual_field, sparse_operators
from .multigrid import level_shapes, solve_multigrid
from .inputs import as_float_array, film_thickness, positive_scalar
from .problem import CAVITATION_MODELS, FilmProblem, Transient  # noqa: F401

BACKENDS = ("taichi", "scipy")
SOLVERS = ("auto", "sor", "multigrid")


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
    h: np.ndarray | None = field(default=None, repr=False)           # the film solved [m]
    U: tuple = (0.0, 0.0)                                            # its velocity [m/s]
    transient: Transient | None = field(default=None, repr=False)     # its previous state


def solve(problem: FilmProblem, h, U, *, transient: Transient | None = None, p0=None, g0=None, tol=1e-8,
          max_iter=200_000, backend="taichi", solver="auto", omega=None,
          raise_on_failure=True) -> ReynoldsSolution:
    """Solve ``problem`` at the film ``h`` [m] with the sliding velocity ``U`` (Ux, Uy) [m/s];
    ``transient``: the previous state (``problem.transient(dt, h_old, g_old)``), None when
    steady; ``p0``, ``g0``: a warm start. The other arguments as in :func:`solve_reynolds`."""
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r}: expected one of {', '.join(BACKENDS)}")
    if solver not in SOLVERS:
        raise ValueError(f"solver={solver!r}: expected one of {', '.join(SOLVERS)}")
    tol = positive_scalar("tol", tol)
    if isinstance(max_iter, bool) or not isinstance(max_iter, numbers.Integral) or max_iter < 1:
        raise ValueError(f"max_iter={max_iter!r}: expected a whole number >= 1")
    if omega is not None and not (isinstance(omega, numbers.Real) and 0.0 < omega < 2.0):
        raise ValueError(f"omega={omega!r}: expected a number in (0, 2)")
    h = problem.thickness(h)
    U = problem.velocity(U)
    d, st = problem.discretise(h, U, transient)
    shape = problem.shape

    p = np.zeros(shape) if p0 is None else as_float_array("p0", p0, shape).copy()
    g = np.ones(shape) if g0 is None else as_float_array("g0", g0, shape).copy()
    if d.mode != MODE_LINEAR:
        p = np.maximum(p, d.p_cav)
    if d.mode != MODE_JFO:
        g[:] = 1.0
    g = np.clip(g, 0.0, 1.0)
    fx = d.fixed == 1
    p[fx] = d.p_fixed[fx]
    g[fx] = d.g_in

    if backend == "taichi":
        kind = _choose_solver(d, solver)
        if kind == "multigrid":
            w = 1.0 if omega is None else float(omega)
            n_it = min(int(max_iter), T.MULTIGRID_MAX_CYCLES)
        else:
            w = omega_auto(d) if omega is None else float(omega)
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
            f"Reynolds solve ({backend}, {kind}, cavitation={problem.cavitation!r}, grid {shape[0]}x{shape[1]}) "
            f"did not converge: relative residual {res:.3e} > tol {tol:.1e} after {it} "
            f"{'V-cycles' if kind == 'multigrid' else 'iterations'}; try "
            f"{'solver=sor, ' if kind == 'multigrid' else ''}"
            f"a larger max_iter (was {max_iter}), a warm start (p0, g0), omega closer to 1, a tol "
            f"above the round-off floor (about 1e-16 * {max(shape)}^2 here), or "
            f"raise_on_failure=False to inspect the field",
            iterations=it, residual=res, tol=tol)
    return ReynoldsSolution(p=p, g=g, iterations=int(it), residual=float(res),
                            converged=converged, backend=backend, omega=w, solver=kind,
                            sweep_equivalents=work, h=h, U=U, transient=transient)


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
    h = film_thickness("h", h)
    problem = FilmProblem.build(h.shape, dx, dy, mu=mu, bc=bc, cavitation=cavitation, p_cav=p_cav, g_in=g_in,
                                flow_factors=flow_factors, fixed=fixed, p_fixed=p_fixed)
    transient = None
    if dt is not None:
        transient = problem.transient(dt, h_old, g_old)
    elif h_old is not None or g_old is not None:
        raise ValueError("h_old/g_old: given without dt; pass dt [s] for a transient solve")
    return solve(problem, h, U, transient=transient, p0=p0, g0=g0, tol=tol, max_iter=max_iter,
                 backend=backend, solver=solver, omega=omega, raise_on_failure=raise_on_failure)


def _choose_solver(d: Discretisation, solver: str) -> str:
    levels = len(level_shapes(d.x, d.y))
    if solver == "multigrid":
        if levels < 2:
            raise ValueError(
                f"solver='multigrid': the grid {d.x.n}x{d.y.n} cannot be coarsened (a periodic "
                "axis needs an even node count >= 8, a bounded one an odd count >= 5); use "
                "solver='sor'")
        return "multigrid"
    if solver == "auto" and d.x.n * d.y.n >= T.MULTIGRID_MIN_NODES and levels >= T.MIN_LEVELS:
        return "multigrid"
    return "sor"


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
    cfg = runtime.ensure_init()
    if solver == "multigrid":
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

    serial = cfg.arch == "cpu" and nx * ny <= T.SERIAL_MAX_NODES
    if serial:
        it, r, nbad = kernels.reynolds_solve_serial(*common, omega, d.p_cav, tol * d.scale,
                                                    int(max_iter), T.CHECK_EVERY)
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
            for _ in range(T.CHECK_EVERY):
                kernels.reynolds_sweep(*common, omega, d.p_cav)
                if leftover:
                    kernels.reynolds_sweep_leftover(*common, omega, d.p_cav)
            it += T.CHECK_EVERY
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


def _solve_scipy(d: Discretisation, st: Stencil, p, g, warm=False):
    """Direct sparse solve (SuperLU) inside a primal-dual active-set loop."""
    Ap, Ag = sparse_operators(d, st)
    max_passes = T.ACTIVE_SET_PASSES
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
        eps = T.ACTIVE_SET_EPS * pscale
        to_cav = full & (p < d.p_cav - eps)
        if d.mode == 1:
            R = Ap @ np.where(cav, d.p_cav, p) + Ag @ np.ones_like(g) + rc
            to_full = cav & (R > T.ACTIVE_SET_EPS * d.scale)
            new_zero = np.zeros_like(free)
            leave_zero = np.zeros_like(free)
        else:
            to_full = solvable & (g > 1.0 + T.ACTIVE_SET_EPS)
            new_zero = solvable & (g < 0.0)
            g_try = np.where(zero, 0.0, g)
            R0 = Ap @ np.where(cav, d.p_cav, p) + Ag @ g_try + rc
            leave_zero = zero & (R0 > T.ACTIVE_SET_EPS * d.scale)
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

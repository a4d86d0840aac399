"""Solvers of the film problem: :func:`solve` (a :class:`~.problem.FilmProblem` at a film
thickness) and the one-call convenience :func:`solve_reynolds`.

Units SI (m, s, Pa, Pa s); node (i, j) at (i dx, j dy); the discretisation, the residual and
its scale are those of ``discretisation.py``. ``tol`` applies to the relative residual: the
largest absolute residual of a free node [m/s] over the largest source term.

Backends:
- ``taichi``: red-black SOR (projected SOR, p-g Gauss-Seidel for JFO) in Taichi kernels
  (``kernels.py``), on a single grid or as the smoother of the FAS multigrid
  (``multigrid.py``), chosen by ``solver``;
- ``scipy``: the same discretisation solved on the host with SuperLU: one direct solve for
  the linear models, the smoothing Newton of ``newton.py`` for the cavitation models; the
  independent reference. ``solver="auto"`` solves strips this way too, and finishes by the
  Newton where the Taichi iteration stagnates.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

from .. import runtime
from ..errors import ConvergenceError
from . import kernels
from . import tolerances as T
from .balance import MODE_JFO, MODE_LINEAR
from .discretisation import Discretisation, omega_auto, residual_field, sparse_operators
from .multigrid import level_shapes, solve_multigrid, stream_blocks
from .workspace import workspace_of
from .newton import solve_newton
from .inputs import as_float_array, film_thickness, positive_scalar
from .problem import FilmProblem, Transient, one_call

BACKENDS = ("taichi", "scipy")
SOLVERS = ("auto", "sor", "multigrid", "newton")


@dataclass(frozen=True)
class ReynoldsSolution:
    """Result of :func:`solve_reynolds`.

    p : (nx, ny) pressure [Pa]; g : (nx, ny) fill fraction [-] (1 in full film, g_in on
    fixed-pressure nodes); iterations : sweeps (taichi SOR), V-cycles (taichi multigrid) or
    active-set passes (scipy); residual : relative residual reached; converged : residual <=
    tol; solver : "sor", "multigrid", "newton" (the host path of a cavitation model), "direct"
    (one sparse solve of a linear model), or an iteration finished by the host path
    ("sor+newton"); sweep_equivalents : the work in sweeps of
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


@dataclass(frozen=True)
class Settings:
    """How :func:`solve` solves (checked): ``tol``, ``max_iter``, ``backend``, ``solver``,
    ``omega``, ``raise_on_failure`` as in :func:`solve_reynolds`."""

    tol: float = 1e-8
    max_iter: int = 200_000
    backend: str = "taichi"
    solver: str = "auto"
    omega: float | None = None
    raise_on_failure: bool = True

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ValueError(f"backend={self.backend!r}: expected one of {', '.join(BACKENDS)}")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver={self.solver!r}: expected one of {', '.join(SOLVERS)}")
        object.__setattr__(self, "tol", positive_scalar("tol", self.tol))
        m = self.max_iter
        if isinstance(m, bool) or not isinstance(m, numbers.Integral) or m < 1:
            raise ValueError(f"max_iter={m!r}: expected a whole number >= 1")
        w = self.omega
        if w is not None and not (isinstance(w, numbers.Real) and 0.0 < w < 2.0):
            raise ValueError(f"omega={w!r}: expected a number in (0, 2)")


def solve(problem: FilmProblem, h, U, *, transient: Transient | None = None, p0=None, g0=None, g_fixed=None,
          **settings) -> ReynoldsSolution:
    """Solve ``problem`` at the film ``h`` [m] with the sliding velocity ``U`` (Ux, Uy) [m/s];
    ``transient``: the previous state (``problem.transient(dt, h_old, g_old)``), None when
    steady; ``p0``, ``g0``: a warm start; ``g_fixed``: the fill fraction held on the fixed
    nodes, which the fluid entering from them carries (a number or an (nx, ny) field, its
    values on the fixed nodes read; None: the problem's ``g_in``), for example a starved
    inlet edge; ``settings``: those of :class:`Settings`."""
    cfg = Settings(**settings)
    h = problem.thickness(h)
    U = problem.velocity(U)
    d = problem.discretise(h, U, transient)
    if p0 is not None and problem.alpha:
        p0 = problem.reduced(as_float_array("p0", p0, problem.shape))      # the iteration runs in q
    p, g = _start(d, problem.shape, p0, g0, g_fixed)
    tol, cold = cfg.tol, p0 is None
    if cfg.backend == "taichi":
        p, g, it, res, work, w, kind = _taichi_path(problem, d, h, p, g, cfg, cold)
    else:
        w, kind = float("nan"), "direct"
        p, g, it, res, work = _solve_direct(d, p, g, tol, cold=cold)
    backend, max_iter, shape = cfg.backend, cfg.max_iter, problem.shape
    if d.clip:
        p = np.maximum(p, d.p_cav)
    p = problem.pressure(p)
    converged = bool(res <= tol)
    if not converged and cfg.raise_on_failure:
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


def _start(d: Discretisation, shape, p0, g0, g_fixed=None):
    """The start (p, g): the warm start or p = 0, g = 1, projected on the model's bounds, the
    fixed nodes at their pressure and fill (``g_fixed``, else g_in)."""
    p = np.zeros(shape) if p0 is None else as_float_array("p0", p0, shape).copy()
    g = np.ones(shape) if g0 is None else as_float_array("g0", g0, shape).copy()
    if d.mode != MODE_LINEAR:
        p = np.maximum(p, d.p_cav)
    if d.mode != MODE_JFO:
        g[:] = 1.0
    g = np.clip(g, 0.0, 1.0)
    fx = d.fixed == 1
    p[fx] = d.p_fixed[fx]
    if g_fixed is None:
        g[fx] = d.g_in
    else:
        gf = np.broadcast_to(as_float_array("g_fixed", g_fixed, shape if np.ndim(g_fixed) else ()), shape)
        if not ((gf[fx] >= 0.0) & (gf[fx] <= 1.0)).all():
            raise ValueError(f"g_fixed: expected fill fractions in [0, 1] on the fixed nodes, got "
                             f"{gf[fx].min():g} to {gf[fx].max():g}")
        g[fx] = gf[fx]
    return p, g


def _taichi_path(problem, d: Discretisation, h, p, g, cfg: Settings, cold):
    """The taichi backend: the solver ``_choose_solver`` picks, finished (``solver="auto"``) by
    the smoothing Newton where the iteration diverges or stagnates. Returns (p, g, iterations,
    residual, work, omega, solver)."""
    tol, solver, omega = cfg.tol, cfg.solver, cfg.omega
    kind = _choose_solver(d, solver, h, cold)
    if kind == "multigrid":
        w = 1.0 if omega is None else float(omega)
        n_it = min(int(cfg.max_iter), T.MULTIGRID_MAX_CYCLES)
    else:
        w = omega_auto(d) if omega is None else float(omega)
        n_it = int(cfg.max_iter)
    if kind == "newton":
        return (*_solve_direct(d, p, g, tol, cold=cold), w, "direct" if d.mode == MODE_LINEAR else "newton")
    start, diverged = (p.copy(), g.copy()), False
    try:
        p, g, it, res, work = _solve_taichi(d, p, g, tol, n_it, w, kind, cold=cold, stall=solver == "auto",
                                            workspaces=problem.workspaces)
    except ConvergenceError:
        if solver != "auto":
            raise
        # the iteration diverged: the host path from where the solve started
        (p, g), it, res, work, diverged = start, 0, np.inf, float("nan"), True
    if res > tol and solver == "auto":
        # the point-wise iteration stagnates (films with steps and pockets): finish by
        # the smoothing Newton, from where it got to
        p, g, it2, res, _ = _solve_direct(d, p, g, tol, cold=diverged and cold)
        it, kind = it + it2, f"{kind}+newton"
    return p, g, it, res, work, w, kind


def solve_reynolds(h, dx, dy, *, mu, U, bc, **options):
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
    bc : problem.Edges or dict
        ``Edges(x_lo, x_hi, y_lo, y_hi)`` of ``Periodic()`` (both edges of the axis),
        ``Symmetry()`` (zero normal pressure gradient) or ``Pressure(p)``: a fixed pressure [Pa],
        fluid entering there with fill fraction ``g_in``; or the dict with keys ``"x-", "x+",
        "y-", "y+"``, each ``"periodic"``, ``"symmetry"`` or a number.
    cavitation : {"jfo", "reynolds", "half-sommerfeld", "none"}
        Mass-conserving JFO (p-g complementarity), Swift-Stieber projection p >= p_cav,
        linear solve then clip below p_cav, or full Sommerfeld.
    p_cav : float
        Cavitation pressure [Pa].
    g_in : float
        Fill fraction [-] of fluid entering through an edge, in [0, 1].
    alpha : float
        Barus's pressure-viscosity coefficient [1/Pa], ``mu exp(alpha p)``; 0 (the default):
        none. Solved exactly by the reduced pressure (``FilmProblem.reduced``).
    dt, h_old, g_old : float, array, array, optional
        Transient squeeze term by backward Euler, ``(g h - g_old h_old)/dt``; ``h_old`` is
        required with ``dt``, ``g_old`` defaults to 1.
    h_older, g_older : arrays, optional
        The film a step before ``h_old`` (``g_older`` defaults to 1): the squeeze term is then
        BDF2, ``(3 g h - 4 g_old h_old + g_older h_older)/(2 dt)``, second order in ``dt``.
    flow_factors : callable, optional
        A model from :mod:`taichi_lube.film.flow_factors` (h -> FlowFactors); None is smooth.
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
        smoother (``multigrid.py``), on any node count; "auto" takes multigrid from
        ``MULTIGRID_MIN_NODES`` nodes and three levels up, solves strips on the host, a linear
        model from a cold start by one sparse direct solve from ``LINEAR_DIRECT_MIN_NODES`` up
        to multigrid's range, and finishes by the smoothing Newton where the iteration
        stagnates. "newton": the host path (``newton.py``; a linear model's direct solve)
        directly.
    raise_on_failure : bool
        If False, a solve that misses ``tol`` returns ``converged=False`` instead of
        raising :class:`~taichi_lube.errors.ConvergenceError`.

    Returns
    -------
    ReynoldsSolution
        Fields ``p``, ``g``, ``iterations``, ``residual``, ``converged``.

    A convenience over ``FilmProblem.build(...)`` and :func:`solve`, for one solve: an analysis
    of many solves builds the problem once (it owns the solver's arrays).
    """
    h = film_thickness("h", h)
    problem, transient, options = one_call(h, dx, dy, mu, bc, dict(options))
    return solve(problem, h, U, transient=transient, **options)


def _solve_direct(d: Discretisation, p, g, tol, cold):
    """The host path: one sparse direct solve of a linear model, the smoothing Newton of
    ``newton.py`` for a cavitation model. Returns (p, g, iterations, residual, work)."""
    if d.mode == MODE_LINEAR:
        p, g, it = _solve_linear(d, p, g)
        return p, g, it, float(residual_field(d, p, g).max() / d.scale), float("nan")
    p, g, it, res = solve_newton(d, d.stencil, p, g, tol, cold=cold)
    return p, g, it, res, float("nan")


def _step_ratio(h) -> float:
    """The largest ratio of neighbouring film thicknesses along either axis (1 where smooth)."""
    out = 1.0
    for r in ((h[1:] / h[:-1]) if h.shape[0] > 1 else None, (h[:, 1:] / h[:, :-1]) if h.shape[1] > 1 else None):
        if r is not None:
            out = max(out, float(r.max()), 1.0 / float(r.min()))
    return out


def _choose_solver(d: Discretisation, solver: str, h=None, cold=False) -> str:
    if solver == "newton":
        return "newton"
    n = d.x.n * d.y.n
    if solver == "auto" and d.mode == MODE_LINEAR and cold and T.LINEAR_DIRECT_MIN_NODES <= n < T.MULTIGRID_MIN_NODES:
        # a linear model from scratch: one sparse direct solve beats the iterations here
        return "newton"
    if solver == "auto" and min(d.x.n, d.y.n) <= T.STRIP_MAX_WIDTH:
        # a strip is a 1-D problem: a direct solve costs O(n), SOR O(n^2) sweeps
        return "newton"
    if (solver == "auto" and d.mode != MODE_LINEAR and h is not None and d.x.n * d.y.n <= T.DIRECT_MAX_NODES
            and _step_ratio(h) > T.STEP_RATIO):
        # a film with steps or pockets: the point-wise iterations stall there (SOR took 10^4 to
        # 10^5 sweeps or stopped short); the smoothing Newton settles in a few direct solves
        return "newton"
    levels = len(level_shapes(d.x, d.y))
    if solver == "multigrid":
        if levels < 2:
            raise ValueError(
                f"solver='multigrid': the grid {d.x.n}x{d.y.n} cannot be coarsened (an axis needs "
                "at least 5 nodes, a periodic one 8); use solver='sor'")
        return "multigrid"
    if solver == "auto" and d.x.n * d.y.n >= T.MULTIGRID_MIN_NODES and levels >= T.MIN_LEVELS:
        return "multigrid"
    return "sor"


def _solve_taichi(d: Discretisation, p, g, tol, max_iter, omega, solver="sor", cold=True, stall=False,
                  workspaces=None):
    """The Taichi iteration; with ``stall``, it stops early where it stagnates: the residual
    falls less than ``STALL_RATIO`` over ``STALL_SWEEPS`` sweeps (``STALL_CYCLES`` V-cycles).
    It runs on the workspace for this runtime in ``workspaces`` (the problem's; None: arrays
    for this solve alone)."""
    cfg = runtime.ensure_init()
    ws = workspace_of(workspaces, p.shape)
    if solver == "multigrid":
        # the hierarchy is built from host arrays and copied into the workspace's levels
        p_out, g_out, it, res, nbad, stats = solve_multigrid(d, p, g, tol, max_iter, omega, device=cfg.arch != "cpu",
                                                             fmg=cold, stall=stall, store=ws.levels)
        _check_finite(p_out, g_out, nbad, it, omega, solver, tol)
        return p_out, g_out, it, res, stats.fine_sweep_equivalents
    film = ws.load(d, p, g)
    nx, ny = p.shape
    edges = (int(d.x.periodic), int(d.y.periodic), d.mode)
    leftover = d.x.wraps_odd or d.y.wraps_odd
    if cfg.arch == "cpu" and nx * ny <= T.SERIAL_MAX_NODES:
        it, res, nbad = _serial(film, edges, d, tol, max_iter, omega, stall, ws.listed(),
                                ws.prepared(kernels.reynolds_solve_serial))
    else:
        it, res, nbad = _parallel(film, edges, d, tol, max_iter, omega, stall, leftover, cfg.arch == "cpu",
                                  ws.listed())
    p_out, g_out = ws.result()
    _check_finite(p_out, g_out, nbad, it, omega, solver, tol)
    return p_out, g_out, it, res, float(it)


def _serial(film, edges, d: Discretisation, tol, max_iter, omega, stall, listed, launch=None):
    """The whole solve in single-threaded launches: (sweeps, relative residual, non-finite count).
    ``listed``: the kernel's arrays for the nodes' terms (``Workspace.listed``); ``launch``:
    ``kernels.reynolds_solve_serial`` as the workspace's prepared launch (None: Taichi's own
    call)."""
    launch = launch or kernels.reynolds_solve_serial
    it, prev = 0, np.inf
    chunk = int(max_iter) if not stall else T.STALL_SWEEPS
    serial = kernels.Serial(T.CHECK_EVERY)
    while True:
        # a relaunch continues the same red-black sequence (chunks are whole checks)
        n, r, nbad, scale = launch(film, *edges, omega, 0.0, tol, T.GROSS_FLOOR, min(chunk, int(max_iter) - it),
                                   serial, *listed)
        it, res, nbad = it + int(n), r / scale, int(nbad)
        if res <= tol or nbad or it >= max_iter or res > T.STALL_RATIO * prev:
            return it, res, nbad
        prev = res


def _parallel(film, edges, d: Discretisation, tol, max_iter, omega, stall, leftover, cpu, listed):
    """Parallel sweeps, a residual check every ``CHECK_EVERY``: (sweeps, relative residual,
    non-finite count). On the CPU, up to ``LISTED_MAX_NODES``, the sweeps run on the nodes'
    terms laid out once (``kernels.list_terms``, into ``listed``, the workspace's arrays): the
    serial solve's iterates, on every core."""
    chunks = stream_blocks(d.x.n)
    sweeps = kernels.Sweeps(T.CHECK_EVERY, False, cpu)
    listed_ok = cpu and not leftover and d.x.n * d.y.n <= T.LISTED_MAX_NODES
    terms = (*listed, *kernels.list_terms(film, *edges[:2], *listed)) if listed_ok else None

    scale = float(kernels.residual_scale(film, *edges[:2], T.GROSS_FLOOR))

    def residual():
        r, nbad = kernels.reynolds_residual(film, *edges)
        return r / scale, int(nbad)

    it = 0
    res, nbad = residual()
    mark = res
    while res > tol and nbad == 0 and it < max_iter:
        if terms is not None:
            kernels.listed_smooth(film, edges[2], omega, *terms, T.CHECK_EVERY)
        elif leftover:
            for _ in range(T.CHECK_EVERY):
                kernels.reynolds_sweep(film, *edges, omega)
                kernels.reynolds_sweep_leftover(film, *edges, omega)
        else:
            # no residual field: the field argument (here p) is not written
            kernels.reynolds_smooth(film, *edges, omega, film.p, sweeps, chunks)
        it += T.CHECK_EVERY
        res, nbad = residual()
        if stall and it % T.STALL_SWEEPS == 0:
            if res > T.STALL_RATIO * mark:
                break
            mark = res
    return it, res, nbad


def _check_finite(p_out, g_out, nbad, it, omega, solver, tol):
    """Raise where the iteration left ``nbad`` non-finite nodes (it diverged), naming the first."""
    if nbad:
        bad = np.argwhere(~np.isfinite(p_out) | ~np.isfinite(g_out))
        where = tuple(int(b) for b in bad[0]) if bad.size else "?"
        raise ConvergenceError(
            f"Reynolds solve produced non-finite values at {nbad} node(s) (first at {where}) after "
            f"{it} {'V-cycles' if solver == 'multigrid' else 'sweeps'}; the {solver} iteration "
            f"diverged: lower omega (was {omega:.3f}) or check h and U for extreme values",
            iterations=it, residual=float("inf"), tol=tol)


def _solve_linear(d: Discretisation, p, g):
    """The linear models (full and half-Sommerfeld: g = 1): one sparse direct solve (SuperLU)."""
    st = d.stencil
    Ap, Ag = sparse_operators(d, st)
    free = (d.fixed == 0).ravel()
    p = p.ravel().copy()
    g = np.where(free, 1.0, g.ravel())
    rhs = -(Ap[:, ~free] @ p[~free] + Ag @ g + st.rc.ravel())[free]
    try:
        z = spla.spsolve(Ap[free][:, free].tocsc(), rhs)
    except RuntimeError as exc:
        raise ConvergenceError(
            f"scipy backend: singular system ({exc}); the pressure level is undetermined "
            "(give a fixed pressure on an edge or node)", iterations=1, residual=float("inf"), tol=0.0) from exc
    if not np.all(np.isfinite(z)):
        raise ConvergenceError(
            "scipy backend: singular system (non-finite solution); give a fixed pressure "
            "on an edge or node", iterations=1, residual=float("inf"), tol=0.0)
    p[free] = z
    return p.reshape(d.fixed.shape), g.reshape(d.fixed.shape), 1

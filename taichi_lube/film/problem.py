"""The film problem of one case: built and validated once, solved at many film thicknesses.

Units SI (m, s, Pa, Pa s); node (i, j) of an (nx, ny) grid at (i dx, j dy). A
:class:`FilmProblem` holds what stays fixed over an analysis (grid, edges, cavitation model,
flow-factor model, viscosity, cavitation pressure, fixed nodes); what changes per solve is the
film ``h`` [m], the sliding velocity ``U`` [m/s] and, for a transient solve, the previous state
(:class:`Transient`). ``solvers.solve(problem, h, U, ...)`` solves it;
``linearise.linearise(problem, solution)`` linearises it at a solution.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .balance import MODE_LINEAR, MODES
from .discretisation import FACE_THICKNESS, Axis, Discretisation, Nodes, assemble, fixed_nodes
from .inputs import grid_shape
from .flow_factors import Smooth
from .inputs import as_float_array, film_thickness, positive_scalar
from . import tolerances as T

CAVITATION_MODELS = tuple(MODES)
BC_KEYS = ("x-", "x+", "y-", "y+")


@dataclass(frozen=True)
class Transient:
    """The previous states of a transient solve, steps of ``dt`` [s] apart. The squeeze term is
    backward Euler, ``(g h - g_old h_old)/dt``, or with the state before that as well
    (``h_older``, ``g_older``) the second-order BDF2,
    ``(3 g h - 4 g_old h_old + g_older h_older)/(2 dt)``. Both are conservative: successive
    solves conserve the fluid volume (BDF2 the volume ``(3 m_n - m_n-1)/2``, docs/derivations.md
    section 2b)."""

    dt: float
    h_old: np.ndarray                   # film thickness at the previous step [m]
    g_old: np.ndarray                   # fill fraction at the previous step [-]
    h_older: np.ndarray | None = None   # the same, a step before that (BDF2), or None (Euler)
    g_older: np.ndarray | None = None

    @property
    def coefficients(self):
        """(c_now, c_old, c_older) [1/s]: the squeeze term is ``c_now g h - c_old g_old h_old -
        c_older g_older h_older``."""
        if self.h_older is None:
            return 1.0 / self.dt, 1.0 / self.dt, 0.0
        return 1.5 / self.dt, 2.0 / self.dt, -0.5 / self.dt


@dataclass(frozen=True)
class FilmProblem:
    """A validated film problem on an (nx, ny) grid (see :meth:`build`)."""

    shape: tuple
    dx: float
    dy: float
    x: Axis
    y: Axis
    mu: object                  # viscosity [Pa s]: float or (nx, ny) array
    cavitation: str
    p_cav: float                # cavitation pressure [Pa]
    g_in: float                 # fill fraction of fluid entering through an edge
    flow_factors: object        # callable h -> FlowFactors
    fixed: np.ndarray | None    # (nx, ny) bool: extra nodes held at p_fixed
    p_fixed: np.ndarray         # [Pa], a scalar or (nx, ny)
    alpha: float = 0.0          # Barus's pressure-viscosity coefficient [1/Pa]
    thinning: object = None     # None, or a callable (h, U) -> the shear thinning's factor on mu
    y_nodes: np.ndarray | None = None   # the nodes' positions along y [m] on a graded axis; None: j dy
    x_nodes: np.ndarray | None = None   # the same along x; None: i dx
    face_thickness: str = "mean"        # discretisation.FACE_THICKNESS
    workspaces: dict = field(default_factory=dict, repr=False, compare=False)
    """The kernels' arrays and argument packs, per Taichi runtime (``workspace.py``): owned here,
    so the solves of one problem reuse them and nothing is shared between problems."""

    @property
    def mode(self) -> int:
        return MODES[self.cavitation]

    @cached_property
    def nodes(self) -> Nodes:
        """The fixed nodes and their pressure, built at the first solve (they stay fixed)."""
        return fixed_nodes(self.shape, self.x, self.y, self.fixed, self.p_fixed)

    # Barus's law mu(p) = mu exp(alpha p), by the reduced pressure q = (1 - exp(-alpha p))/alpha:
    # (1/mu(p)) dp = (1/mu) dq, so the film in q is the one of the viscosity mu, solved as it is;
    # q >= q(p_cav) where p >= p_cav, so the cavitation conditions carry over. A problem with
    # alpha > 0 holds its edge, fixed and cavitation pressures as q; its solutions are in p.
    def reduced(self, p):
        """The reduced pressure q [Pa] of the pressure ``p`` [Pa] (p itself without Barus)."""
        if self.alpha == 0.0:
            return p
        return -np.expm1(-self.alpha * np.asarray(p, float)) / self.alpha

    def pressure(self, q):
        """The pressure [Pa] of the reduced pressure ``q``. At q = 1/alpha Barus's film needs an
        infinite pressure; beyond ``BARUS_CAP`` of it (a trial position too close for the film,
        which a Newton step then backs away from) the pressure is held at -ln(1 - cap)/alpha,
        about 21/alpha."""
        if self.alpha == 0.0:
            return q
        aq = np.minimum(self.alpha * np.asarray(q, float), T.BARUS_CAP)
        return -np.log1p(-aq) / self.alpha

    def viscosity(self, p, h=None, U=None):
        """The viscosity [Pa s] at the pressure ``p`` [Pa]: mu exp(alpha p) (mu itself without Barus),
        times the shear thinning's factor at the film ``h`` [m] sliding at ``U`` (m/s) where
        the problem has one (then both are needed)."""
        mu = self.mu if self.alpha == 0.0 else self.mu * np.exp(self.alpha * np.asarray(p, float))
        if self.thinning is None:
            return mu
        if h is None or U is None:
            raise ValueError("viscosity: a shear-thinning film's viscosity needs the film h and its velocity U")
        return mu * self.thinning(h, U)

    @cached_property
    def grading(self):
        """The scales of graded axes, ``((row_x, face_x), (row_y, face_y))``, None where both are
        uniform (an axis that is: ones). The balance of node (i, j) with its control volume
        w_i w_j and face spacings D_f is the uniform one's (spacings dx, dy; volumes dx, dx/2 at
        an edge, and so for y) with its row times ``row_x[i] row_y[j]`` (row = w/w0): the
        squeeze, and each axis's Couette flux, times the other axis's row scale; each axis's
        face conductances times ``face[f] = d/D_f`` of that axis and the other's row scale, the
        same in both rows a face joins. So the kernels, the multigrid's coarse levels and the
        host paths solve a graded film as they solve a uniform one."""
        if self.x_nodes is None and self.y_nodes is None:
            return None
        return tuple(_axis_scales(nodes, n, d) for nodes, n, d in
                     ((self.x_nodes, self.shape[0], self.dx), (self.y_nodes, self.shape[1], self.dy)))

    def conductance(self, h, U, mu=None):
        """h^3/(12 mu) [m^3/(Pa s)] of the film ``h`` sliding at ``U`` (the flow factors apart);
        ``mu`` the viscosity where it is not the nodes' (at the faces)."""
        mu = self.mu if mu is None else mu
        mu = mu if self.thinning is None else mu * self.thinning(h, U)
        return h ** 3 / (12.0 * mu)

    @classmethod
    def build(cls, shape, dx, dy, *, mu, bc, cavitation="jfo", p_cav=0.0, g_in=1.0, flow_factors=None,
              fixed=None, p_fixed=0.0, alpha=0.0, thinning=None, y_nodes=None, x_nodes=None,
              face_thickness="mean") -> "FilmProblem":
        """Check every input (a ValueError names the argument) and build the problem.

        ``bc``: :class:`Edges` of ``Periodic()`` (both edges of the axis), ``Symmetry()`` or
        ``Pressure(p)`` [Pa]; or the configuration's dict (keys ``"x-", "x+", "y-", "y+"``, each
        ``"periodic"``, ``"symmetry"`` or a number), converted here. ``cavitation``: ``"jfo"``, ``"reynolds"``,
        ``"half-sommerfeld"`` or ``"none"``. ``alpha`` [1/Pa]: Barus's pressure-viscosity
        coefficient, mu exp(alpha p) (0: none). ``thinning``: a shear thinning, a callable
        ``(h, U) -> factor`` on mu (``film.viscosity.CrossThinning``), None for a Newtonian oil.
        ``y_nodes`` [m]: the nodes' positions along y, increasing, for a graded axis (not
        periodic; ``dy`` is then its first spacing); None: evenly at ``dy``; ``x_nodes`` the
        same along x. ``face_thickness``: ``"mean"`` (a face's coefficients the mean of its
        nodes') or ``"interpolated"`` (those of the film thickness interpolated to the face:
        ``discretisation.FACE_THICKNESS``). The other arguments as in ``solve_reynolds``.
        """
        shape = grid_shape(shape)
        dx = positive_scalar("dx", dx)
        dy = positive_scalar("dy", dy)
        edges = Edges.of(bc)
        x_nodes, dx = _graded("x_nodes", x_nodes, shape[0], dx, edges.x_lo)
        y_nodes, dy = _graded("y_nodes", y_nodes, shape[1], dy, edges.y_lo)
        if np.ndim(mu) == 0:
            mu = positive_scalar("mu", mu) if isinstance(mu, numbers.Real) else positive_scalar("mu", float(mu))
        else:
            mu = as_float_array("mu", mu, shape)
            if np.any(mu <= 0.0):
                raise ValueError(f"mu: viscosity must be > 0, got min {mu.min():g} Pa s")
        if cavitation not in CAVITATION_MODELS:
            raise ValueError(f"cavitation={cavitation!r}: expected one of {', '.join(CAVITATION_MODELS)}")
        if not (isinstance(p_cav, numbers.Real) and math.isfinite(p_cav)):
            raise ValueError(f"p_cav={p_cav!r}: expected a finite pressure [Pa]")
        if not (isinstance(g_in, numbers.Real) and 0.0 <= g_in <= 1.0):
            raise ValueError(f"g_in={g_in!r}: expected a fill fraction in [0, 1]")
        ax, ay = Edges.of(bc).axes(shape[0], shape[1], dx, dy)
        if fixed is not None:
            fixed = np.asarray(fixed)
            if fixed.shape != shape or fixed.dtype != bool:
                raise ValueError(f"fixed: expected a boolean array of shape {shape}, got {fixed.dtype} {fixed.shape}")
        p_fixed = as_float_array("p_fixed", p_fixed)
        if p_fixed.ndim and p_fixed.shape != shape:
            raise ValueError(f"p_fixed: expected a number or an array of shape {shape}")
        ff = Smooth() if flow_factors is None else flow_factors
        if not callable(ff):
            raise ValueError(f"flow_factors={flow_factors!r}: expected None or a model from taichi_lube.flow_factors")
        pinned = (fixed is not None and fixed.any()) or any(v is not None for v in (ax.lo, ax.hi, ay.lo, ay.hi))
        if MODES[cavitation] == MODE_LINEAR and not pinned:
            raise ValueError(
                f"bc: no fixed pressure anywhere (bc={bc}, no fixed nodes): with cavitation="
                f"{cavitation!r} the pressure level is undetermined; give a number on an edge")
        if not (isinstance(alpha, numbers.Real) and math.isfinite(alpha) and alpha >= 0.0):
            raise ValueError(f"alpha={alpha!r}: expected a pressure-viscosity coefficient >= 0 [1/Pa]")
        if thinning is not None and not callable(thinning):
            raise ValueError(f"thinning={thinning!r}: expected None or a callable (h, U) -> factor on mu, "
                             "e.g. taichi_lube.film.viscosity.CrossThinning")
        if face_thickness not in FACE_THICKNESS:
            raise ValueError(f"face_thickness={face_thickness!r}: expected one of {', '.join(FACE_THICKNESS)}")
        out = cls(shape, dx, dy, ax, ay, mu, cavitation, float(p_cav), float(g_in), ff, fixed, p_fixed, float(alpha),
                  thinning, y_nodes, x_nodes, face_thickness)
        if alpha == 0.0:
            return out
        q = out.reduced
        ax, ay = (replace(a, lo=None if a.lo is None else float(q(a.lo)), hi=None if a.hi is None else float(q(a.hi)))
                  for a in (ax, ay))
        return replace(out, x=ax, y=ay, p_cav=float(q(p_cav)), p_fixed=q(p_fixed))

    def thickness(self, h, name="h"):
        """``h`` checked against the grid: finite, > 0, of this problem's shape."""
        h = film_thickness(name, h)
        if h.shape != self.shape:
            raise ValueError(f"{name}: expected shape {self.shape} (the problem's grid), got {h.shape}")
        return h

    def transient(self, dt, h_old, g_old=None, h_older=None, g_older=None) -> Transient:
        """A checked :class:`Transient` (fill fractions default to a full film); ``h_older``
        makes it BDF2."""
        dt = positive_scalar("dt", dt)
        if h_old is None:
            raise ValueError("h_old: required with dt (film thickness [m] at the previous step)")
        h_old, g_old = self._state("h_old", h_old, "g_old", g_old)
        if h_older is None:
            if g_older is not None:
                raise ValueError("g_older: given without h_older (the film two steps back, for BDF2)")
            return Transient(dt, h_old, g_old)
        return Transient(dt, h_old, g_old, *self._state("h_older", h_older, "g_older", g_older))

    def _state(self, h_name, h, g_name, g):
        h = as_float_array(h_name, h, self.shape)
        if np.any(h <= 0.0):
            raise ValueError(f"{h_name}: film thickness must be > 0, got min {h.min():g} m")
        g = np.ones(self.shape) if g is None else as_float_array(g_name, g, self.shape)
        if np.any((g < 0.0) | (g > 1.0)):
            raise ValueError(f"{g_name}: fill fraction must lie in [0, 1]")
        return h, g

    @staticmethod
    def velocity(U) -> tuple:
        """``U`` (Ux, Uy) [m/s] as a checked pair of floats."""
        try:
            U = tuple(float(u) for u in U)
        except TypeError:
            raise ValueError(f"U={U!r}: expected a pair (Ux, Uy) of velocities [m/s]") from None
        if len(U) != 2 or not all(math.isfinite(u) for u in U):
            raise ValueError(f"U={U!r}: expected a pair (Ux, Uy) of finite velocities [m/s]")
        return U

    def discretise(self, h, U, transient: Transient | None = None) -> Discretisation:
        """The coefficients at the film ``h`` (checked already); their stencil is
        ``.stencil``."""
        return assemble(self, h, U, transient)


@dataclass(frozen=True)
class Periodic:
    """The axis wraps: given on both of its edges."""


@dataclass(frozen=True)
class Symmetry:
    """Zero normal pressure gradient; fluid entering by Couette flow carries ``g_in``."""


@dataclass(frozen=True)
class Pressure:
    """A fixed pressure [Pa]; fluid entering there carries ``g_in``."""

    value: float


@dataclass(frozen=True)
class Edges:
    """The four edges' conditions (``Periodic()``, ``Symmetry()`` or ``Pressure(p)``), x- x+ y- y+."""

    x_lo: object
    x_hi: object
    y_lo: object
    y_hi: object

    @classmethod
    def of(cls, bc) -> "Edges":
        """``bc`` as Edges: Edges themselves, or the dict of the configuration and the one-call
        convenience (keys ``"x-", "x+", "y-", "y+"``; ``"periodic"``, ``"symmetry"`` or a number)."""
        if isinstance(bc, Edges):
            return bc
        if not isinstance(bc, dict):
            raise ValueError(f"bc: expected Edges or a dict with keys {BC_KEYS}, got {type(bc).__name__}")
        unknown = sorted(set(bc) - set(BC_KEYS))
        missing = [k for k in BC_KEYS if k not in bc]
        if unknown or missing:
            raise ValueError(f"bc: keys must be exactly {list(BC_KEYS)}; missing {missing}, unknown {unknown}")
        return cls(*(_edge(key, bc[key]) for key in BC_KEYS))

    def axes(self, nx, ny, dx, dy) -> tuple[Axis, Axis]:
        """The two axes of these edges on an (nx, ny) grid of spacing (dx, dy) [m]."""
        axes = []
        for ax, n, d, lo, hi in (("x", nx, dx, self.x_lo, self.x_hi), ("y", ny, dy, self.y_lo, self.y_hi)):
            lo, hi = _edge(ax + "-", lo), _edge(ax + "+", hi)
            if isinstance(lo, Periodic) != isinstance(hi, Periodic):
                raise ValueError(
                    f"bc: axis {ax} is periodic on one edge only ({ax}-={_name(lo)!r}, {ax}+={_name(hi)!r}); "
                    "periodic must be given on both edges of an axis"
                )
            fixed_lo = lo.value if isinstance(lo, Pressure) else None
            fixed_hi = hi.value if isinstance(hi, Pressure) else None
            if n == 1 and (fixed_lo is not None or fixed_hi is not None):
                raise ValueError(f"bc: axis {ax} has one node; its edges must be 'symmetry' or 'periodic'")
            axes.append(Axis(n, d, isinstance(lo, Periodic), fixed_lo, fixed_hi))
        return axes[0], axes[1]


def _name(e):
    """An edge as the configuration writes it."""
    return e.value if isinstance(e, Pressure) else type(e).__name__.lower()


def _edge(key, v):
    """One edge's condition, checked; the configuration's strings and numbers converted."""
    if isinstance(v, (Periodic, Symmetry)):
        return v
    if isinstance(v, Pressure):
        v = v.value
    elif isinstance(v, str):
        if v not in ("periodic", "symmetry"):
            raise ValueError(f"bc[{key!r}]={v!r}: expected 'periodic', 'symmetry' or a pressure [Pa]")
        return Periodic() if v == "periodic" else Symmetry()
    if isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(float(v)):
        return Pressure(float(v))
    raise ValueError(f"bc[{key!r}]={v!r}: expected 'periodic', 'symmetry' or a finite pressure [Pa]")


def parse_bc(bc, nx, ny, dx, dy) -> tuple[Axis, Axis]:
    """The two axes of ``bc`` (:class:`Edges` or the configuration's dict)."""
    return Edges.of(bc).axes(nx, ny, dx, dy)


def _graded(name, nodes, n, d, lo):
    """(nodes or None, the reference spacing): a graded axis's positions checked, its spacing
    the first cell's."""
    if nodes is None:
        return None, d
    nodes = as_float_array(name, nodes)
    if nodes.shape != (n,) or n < 2 or not (np.diff(nodes) > 0).all():
        raise ValueError(f"{name}: expected {n} increasing positions [m], one per node along {name[0]}")
    if isinstance(lo, Periodic):
        raise ValueError(f"{name}: a graded axis cannot be periodic; give {name[0]} edges that are not")
    return nodes, float(nodes[1] - nodes[0])


def _axis_scales(nodes, n, d):
    """(row (n,), face (n + 1,)) of one axis: w/w0 per node and d/D per inner face; ones on a
    uniform axis."""
    if nodes is None:
        return np.ones(n), np.ones(n + 1)
    from ..grid import trapezoid_weights

    w0 = np.full(n, d)
    w0[[0, -1]] *= 0.5
    face = np.ones(n + 1)
    face[1:-1] = d / np.diff(nodes)
    return trapezoid_weights(nodes) / w0, face


PROBLEM_OPTIONS = ("cavitation", "p_cav", "g_in", "flow_factors", "fixed", "p_fixed", "alpha", "thinning",
                   "y_nodes", "x_nodes", "face_thickness")
TRANSIENT_OPTIONS = ("dt", "h_old", "g_old", "h_older", "g_older")


def one_call(h, dx, dy, mu, bc, options: dict):
    """(problem, transient, the options left) of the one-call conveniences (``solve_reynolds``,
    ``film_linearisation``): the problem's and the transient state's keywords taken out of
    ``options``."""
    problem = FilmProblem.build(h.shape, dx, dy, mu=mu, bc=bc,
                                **{k: options.pop(k) for k in PROBLEM_OPTIONS if k in options})
    state = {k: options.pop(k) for k in TRANSIENT_OPTIONS if k in options}
    dt = state.pop("dt", None)
    if dt is not None:
        return problem, problem.transient(dt, *(state.get(k) for k in TRANSIENT_OPTIONS[1:])), options
    given = [k for k in TRANSIENT_OPTIONS[1:] if state.get(k) is not None]
    if given:
        raise ValueError(f"{'/'.join(given)}: given without dt; pass dt [s] for a transient solve")
    return problem, None, options

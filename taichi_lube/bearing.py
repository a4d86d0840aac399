"""A plain journal bearing on the general film API: load, attitude, friction, flow, and the
stiffness and damping a rotordynamic model takes.

The bearing (radius R, length L, radial clearance c) holds a journal turning at omega; the oil is
fed at ambient pressure (or ``supply_pressure``) along an axial line at the largest gap, across
the whole length, as Raimondi and Boyd's full bearing is, and leaves at the ends (p = 0). The
film is the JFO film of ``taichi_lube.film`` on the unrolled bearing, periodic around it: node
(i, j) at theta = 2 pi i/n_theta from the largest gap in the sense of rotation, and z = j L/(n_z - 1).

Fixed axes (X, Y) with theta from X; the journal's centre at (X, Y) gives
``h = c - X cos(theta) - Y sin(theta)``; at the eccentricity ratio eps it sits at (-eps c, 0), the
smallest gap at theta = pi. The stiffness and damping are the film force's derivatives,
``K = -dF/d(X, Y)`` and ``C = -dF/d(dX/dt, dY/dt)``, by central differences of the film solve
(a velocity enters as the squeeze ``dh/dt = -(dX/dt) cos(theta) - (dY/dt) sin(theta)``), and are
given in the load's frame (Lund's): x along the static load on the journal, y a quarter turn
ahead of it in the sense of rotation. ``ReferenceSolutions.short_bearing`` is the short-bearing
limit they approach; docs/api.md has the example.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from . import units
from .errors import ConvergenceError
from .film import Edges, FilmProblem, Periodic, Pressure, solve
from .grid import trapezoid_weights

STEP = 1e-4
"""The perturbation of the coefficients, in clearances (positions) and clearances per radian
(velocities): small enough that the film answers linearly (a cavitation front moves by a
fraction of a cell), large against the solve's tolerance."""

MIN_ECCENTRICITY = 1e-4
"""The smallest eccentricity ratio :meth:`JournalBearing.at` takes: below it the film's pressure
is within the solve's round-off of the centred journal's (none), and the load, linear in eps
there, is better scaled from this one."""

MAX_ECCENTRICITY = 0.99
"""The largest eccentricity ratio :meth:`JournalBearing.under` searches: the film's smallest gap
is then a hundredth of the clearance, which the default grid still resolves."""


@dataclass(frozen=True)
class BearingPoint:
    """One operating point of a :class:`JournalBearing` (SI; angles in degrees).

    ``flow``: the oil leaving the feed into the loaded film [m^3/s] (Raimondi and Boyd's Q);
    ``side_flow``: what leaves by the two ends (their Q_s); ``friction_force``: the film's
    shear on the journal, against its motion [N] (the cavitated film shears with its fill
    fraction). ``K`` [N/m] and ``C`` [N s/m]: 2x2, in the load's frame (module docstring), None
    when not asked for. ``p`` and ``g``: the film's pressure [Pa] and fill fraction on the
    (n_theta, n_z) grid, theta from the largest gap. ``friction_force_flooded``: the shear
    if the cavitated gap were full of oil, as Raimondi and Boyd take it (more than the JFO film's
    by 7 to 16% at eps 0.2 to 0.9, L/D = 1; docs/validation.md)."""

    eccentricity: float
    attitude_deg: float
    load: float
    sommerfeld: float
    p_max: float
    friction_force: float
    friction_force_flooded: float
    friction_coefficient: float
    power_loss: float
    flow: float
    side_flow: float
    K: np.ndarray | None = field(compare=False)
    C: np.ndarray | None = field(compare=False)
    p: np.ndarray = field(repr=False, compare=False)
    g: np.ndarray = field(repr=False, compare=False)
    bearing: "JournalBearing" = field(repr=False, compare=False)

    # Raimondi and Boyd's dimensionless groups
    @property
    def friction_variable(self) -> float:
        """(R/c) f."""
        return self.bearing.radius / self.bearing.clearance * self.friction_coefficient

    @property
    def flow_variable(self) -> float:
        """Q/(R c N L), N in rev/s."""
        b = self.bearing
        return self.flow / (b.radius * b.clearance * b.revolutions * b.length)

    @property
    def side_flow_ratio(self) -> float:
        """Q_s/Q."""
        return self.side_flow / self.flow

    @property
    def pressure_ratio(self) -> float:
        """The mean pressure W/(2 R L) over the peak."""
        return self.load / (2.0 * self.bearing.radius * self.bearing.length) / self.p_max

    # Lund's dimensionless coefficients
    @property
    def K_bar(self) -> np.ndarray:
        """K c/W."""
        return self.K * self.bearing.clearance / self.load

    @property
    def C_bar(self) -> np.ndarray:
        """C c omega/W."""
        return self.C * self.bearing.clearance * self.bearing.omega / self.load


@dataclass(frozen=True)
class JournalBearing:
    """A plain full journal bearing: ``radius``, ``length`` and radial ``clearance`` [m],
    ``viscosity`` [Pa s], the journal's ``speed`` [rpm]; each a number in that unit or a string
    with its unit (``"25 mm"``, ``"20 mPa s"``, ``"3000 rpm"``). ``supply_pressure`` [Pa] on the
    feed line at the largest gap (None: no feed line, the oil enters by the ends); ``grid``:
    (n_theta, n_z) nodes; ``cavitation`` as the film solver's; ``tol``: the film solves';
    ``face_thickness`` as ``FilmProblem.build``'s (``"interpolated"``: the film's faces at their
    own thickness, within 1% of the converged Sommerfeld number on 32 x 32 at eps = 0.8, where
    the nodes' mean is 4% off).

    >>> b = JournalBearing(radius="25 mm", length="25 mm", clearance="50 um",
    ...                    viscosity="20 mPa s", speed="3000 rpm")
    >>> point = b.under(2000.0)        # or b.at(0.6)
    >>> point.eccentricity, point.attitude_deg, point.friction_coefficient, point.K, point.C
    """

    radius: float
    length: float
    clearance: float
    viscosity: float
    speed: float
    supply_pressure: float | None = 0.0
    grid: tuple = (192, 49)
    cavitation: str = "jfo"
    tol: float = 1e-10
    face_thickness: str = "interpolated"

    def __post_init__(self):
        for name, dim in (("radius", "length"), ("length", "length"), ("clearance", "length"),
                          ("viscosity", "viscosity"), ("speed", "speed")):
            v = units.to_si(name, getattr(self, name), dim)
            if v <= 0.0:
                raise ValueError(f"{name}={getattr(self, name)!r}: expected a value > 0")
            object.__setattr__(self, name, v)
        if self.clearance >= self.radius:
            raise ValueError(f"clearance={self.clearance!r} m: expected less than the radius ({self.radius!r} m)")
        if self.supply_pressure is None and self.cavitation == "jfo":
            raise ValueError("supply_pressure=None: a JFO film needs the feed line (without it the steady "
                             "film's oil content is undetermined: any fully cavitated film is a solution); "
                             "give a pressure, or cavitation='reynolds'")
        if self.supply_pressure is not None:
            object.__setattr__(self, "supply_pressure", units.to_si("supply_pressure", self.supply_pressure,
                                                                    "pressure"))
            if self.supply_pressure < 0.0:
                raise ValueError(f"supply_pressure={self.supply_pressure!r} Pa: expected a gauge pressure >= 0 "
                                 "(ambient and the cavitation pressure are 0)")
        try:
            nt, nz = (int(n) for n in self.grid)
        except (TypeError, ValueError):
            raise ValueError(f"grid={self.grid!r}: expected (n_theta, n_z) node counts") from None
        if nt < 16 or nz < 5 or (nt, nz) != tuple(self.grid):
            raise ValueError(f"grid={self.grid!r}: expected whole node counts, n_theta >= 16 and n_z >= 5")
        object.__setattr__(self, "grid", (nt, nz))
        if not (isinstance(self.tol, float) and 0.0 < self.tol < 1.0):
            raise ValueError(f"tol={self.tol!r}: expected the film solves' relative residual, in (0, 1)")
        self.problem                        # the film's own checks (cavitation=...), now, not at the first solve

    # --- derived quantities -----------------------------------------------------------
    @property
    def omega(self) -> float:
        """The journal's angular speed [rad/s]."""
        return self.speed * 2.0 * math.pi / 60.0

    @property
    def revolutions(self) -> float:
        """The journal's speed N [rev/s], as the Sommerfeld number takes it."""
        return self.speed / 60.0

    @functools.cached_property
    def theta(self) -> np.ndarray:
        return 2.0 * math.pi * np.arange(self.grid[0]) / self.grid[0]

    @functools.cached_property
    def z(self) -> np.ndarray:
        return np.linspace(0.0, self.length, self.grid[1])

    @functools.cached_property
    def _area(self) -> np.ndarray:
        """Each node's share of the bearing's surface [m^2] (trapezoidal along z)."""
        return np.outer(np.full(self.grid[0], self.radius * 2.0 * math.pi / self.grid[0]), trapezoid_weights(self.z))

    @functools.cached_property
    def problem(self) -> FilmProblem:
        nt, nz = self.grid
        feed = None
        if self.supply_pressure is not None:
            feed = np.zeros((nt, nz), bool)
            feed[0, :] = True
        return FilmProblem.build((nt, nz), 2.0 * math.pi * self.radius / nt, self.length / (nz - 1),
                                 mu=self.viscosity, cavitation=self.cavitation,
                                 bc=Edges(x_lo=Periodic(), x_hi=Periodic(), y_lo=Pressure(0.0), y_hi=Pressure(0.0)),
                                 fixed=feed, p_fixed=0.0 if feed is None else self.supply_pressure,
                                 face_thickness=self.face_thickness)

    # --- the film at a journal position ----------------------------------------------------
    def gap(self, X, Y) -> np.ndarray:
        """The film thickness [m] on the grid with the journal's centre at (X, Y) [m]."""
        h = self.clearance - X * np.cos(self.theta) - Y * np.sin(self.theta)
        return np.repeat(h[:, None], self.grid[1], axis=1)

    def _solve(self, X, Y, Xdot=0.0, Ydot=0.0, start=None):
        h = self.gap(X, Y)
        U = (self.omega * self.radius, 0.0)
        transient = None
        if Xdot or Ydot:
            dt = 1.0 / self.omega
            hdot = self.gap(Xdot, Ydot) - self.clearance      # -(Xdot cos + Ydot sin)
            transient = self.problem.transient(dt, h - dt * hdot, start.g)
        kw = {} if start is None else dict(p0=start.p, g0=start.g)
        return solve(self.problem, h, U, transient=transient, tol=self.tol, **kw)

    def _force(self, sol) -> np.ndarray:
        """The film's force on the journal (F_X, F_Y) [N]."""
        a = sol.p * self._area
        return -np.array([float(np.sum(a * np.cos(self.theta)[:, None])),
                          float(np.sum(a * np.sin(self.theta)[:, None]))])

    def flows(self, sol):
        """(forward, back, side) [m^3/s] through the faces of the film's own finite-volume
        balance: out of the feed line into the loaded film (the face half a cell ahead of it),
        arriving at it from behind, and the net flow out by the ends, so that forward - back =
        side in a steady film (conservation over the free nodes)."""
        return self._flows(sol)[:3]

    def _flows(self, sol):
        d = self.problem.discretise(sol.h, sol.U)
        p, g = sol.p, sol.g
        dx, dz = self.problem.dx, self.problem.dy
        inner = slice(1, self.grid[1] - 1)

        def q_theta(f):                               # through x-face f (between nodes f-1 and f)
            up = (f - 1) % self.grid[0]
            return float(np.sum((d.hx[f] * g[up] - d.kx[f] * (p[f % self.grid[0]] - p[up]) / dx)[inner]) * dz)

        free = slice(0 if self.supply_pressure is None else 1, None)
        q_lo = -d.ky[:, 1] * (p[:, 1] - p[:, 0]) / dz          # into the film from the z = 0 end
        q_hi = -d.ky[:, -2] * (p[:, -1] - p[:, -2]) / dz       # out by the z = L end
        side = float(np.sum((q_hi - q_lo)[free]) * dx)
        forward, ahead = q_theta(1), q_theta(2)
        # the flow at the feed line itself, extrapolated from the first two faces (second order)
        return forward, q_theta(self.grid[0]), side, 1.5 * forward - 0.5 * ahead

    def _friction(self, sol, g):
        """The shear on the journal against its motion [N]: g mu U/h + (h/2) dp/dx."""
        U = self.omega * self.radius
        dx = self.problem.dx
        dpdx = (np.roll(sol.p, -1, axis=0) - np.roll(sol.p, 1, axis=0)) / (2.0 * dx)
        return float(np.sum((g * self.viscosity * U / sol.h + 0.5 * sol.h * dpdx) * self._area))

    def at(self, eccentricity, coefficients=True) -> BearingPoint:
        """The bearing at the eccentricity ratio ``eccentricity`` (0 <= eps < 1); with
        ``coefficients``, K and C too (eight more film solves)."""
        if isinstance(eccentricity, bool) or not isinstance(eccentricity, (int, float)) \
                or not MIN_ECCENTRICITY <= eccentricity <= MAX_ECCENTRICITY:
            raise ValueError(f"eccentricity={eccentricity!r}: expected a ratio in [{MIN_ECCENTRICITY:g}, "
                             f"{MAX_ECCENTRICITY:g}] (the load is linear in eps below it)")
        c, eps = self.clearance, float(eccentricity)
        base = self._solve(-eps * c, 0.0)
        F = self._force(base)
        W_ext = -F
        W = float(np.hypot(*W_ext))
        _, _, side, flow = self._flows(base)
        friction = self._friction(base, base.g)
        K = C = None
        if coefficients:
            K, C = self._coefficients(eps, base, W_ext / W)
        return BearingPoint(
            eccentricity=eps, attitude_deg=abs(math.degrees(math.atan2(W_ext[1], -W_ext[0]))), load=W,
            sommerfeld=(self.radius / c) ** 2 * self.viscosity * self.revolutions
            / (W / (2.0 * self.radius * self.length)),
            p_max=float(base.p.max()), friction_force=friction, friction_coefficient=friction / W,
            power_loss=friction * self.omega * self.radius, flow=flow,
            friction_force_flooded=self._friction(base, 1.0), side_flow=side, K=K, C=C,
            p=base.p, g=base.g, bearing=self)

    def _coefficients(self, eps, base, ex):
        c, d = self.clearance, STEP * self.clearance
        X0 = -eps * c
        J = np.empty((2, 4))
        for j in range(4):
            F = []
            for s in (1.0, -1.0):
                q = [X0, 0.0, 0.0, 0.0]
                q[j] += s * d * (1.0 if j < 2 else self.omega)
                F.append(self._force(self._solve(*q, start=base)))
            J[:, j] = (F[0] - F[1]) / (2.0 * d * (1.0 if j < 2 else self.omega))
        Q = np.column_stack([ex, [-ex[1], ex[0]]])
        return Q.T @ (-J[:, :2]) @ Q, Q.T @ (-J[:, 2:]) @ Q

    def under(self, load, coefficients=True) -> BearingPoint:
        """The bearing carrying ``load`` [N]: the eccentricity ratio found by Brent's method on the
        film's load, between ``MIN_ECCENTRICITY`` and ``MAX_ECCENTRICITY``."""
        from scipy.optimize import brentq

        if isinstance(load, bool) or not isinstance(load, (int, float)) or not math.isfinite(load) or load <= 0:
            raise ValueError(f"load={load!r}: expected a force > 0 [N]")
        low, top = (self.at(e, coefficients=False).load for e in (MIN_ECCENTRICITY, MAX_ECCENTRICITY))
        if load > top:
            raise ValueError(f"load={load!r} N: more than the film carries at eps = {MAX_ECCENTRICITY} "
                             f"({top:.4g} N); a smaller clearance, a longer bearing, a thicker oil or a "
                             "faster journal carries it")
        if load < low:
            raise ValueError(f"load={load!r} N: less than the film carries at eps = {MIN_ECCENTRICITY:g} "
                             f"({low:.4g} N): the journal runs centred; its eccentricity ratio is about "
                             f"{MIN_ECCENTRICITY * load / low:.3g}")
        try:
            eps = brentq(lambda e: self.at(e, coefficients=False).load - load, MIN_ECCENTRICITY, MAX_ECCENTRICITY,
                         xtol=1e-12, rtol=1e-10)
        except ConvergenceError as err:
            raise ConvergenceError(f"JournalBearing.under({load!r}): a film solve failed on the way: {err}; "
                                   "try a finer grid or a larger tol", iterations=err.iterations,
                                   residual=err.residual, tol=err.tol) from err
        return self.at(eps, coefficients=coefficients)

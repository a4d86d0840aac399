"""Residual models of the cycle: the film state at a trial piston position, rigid or elastic skirt.

A model answers ``evaluate(e, state, crank) -> Evaluation`` (the deformed film, its solution,
the contact pressure, the deformation) and ``loads(evaluation, crank) -> Loads``; the stepper
(``cycle.py``) turns these into the residual of the equations of motion. Units SI; ``e`` =
(e_t, e_b) [m]; fields on the skirt grid.

- :class:`RigidSkirt`: the film thickness of docs/model.md eq. 4, one transient film solve, the
  contact pressure of that film.
- :class:`ElasticSkirt`: the film, the contact and the deformation solved together
  (``solid/coupling.py``). It owns what makes that fast from one evaluation to the next: the
  deformation's predictor (in time at a step's first evaluation, then by the sensitivity
  d(d_s)/de from the last solved position), the sensitivity itself (finite differences during
  the Jacobian, secant updates between), the Anderson history and its preconditioner, and the
  warm start of the last evaluation.

The hooks the stepper calls (``begin_step``, ``opening``, ``recover``, ``trial_failed``,
``snapshot``/``restore``, ``probe_*``, ``end_step``) do nothing for the rigid skirt.
"""

from __future__ import annotations

import time

import numpy as np

from ..film import Transient, linearise, solve
from ..film.skirt import film_loads
from ..solid.contact import contact_loads
from ..solid.coupling import AndersonHistory, Loading, solve_elastic
from . import tolerances as T
from .state import Anchor, CoupledState, Crank, Evaluation, Loads, StepState


HALF_SOMMERFELD_HINT = ("the half-Sommerfeld film (clipped, not mass-conserving) can keep the elastic coupling "
                        "from settling; numerics.cavitation = 'jfo' or 'reynolds' converge where it does not")
"""The coupled solve's advice where it stalls on a half-Sommerfeld film (README, elasticity study)."""


def extrapolate(x1, x2, x3=None, order="quadratic"):
    """The next value in time from the last ones (x1 newest): quadratic with x3, else linear."""
    if order == "quadratic" and x3 is not None:
        return 3.0 * x1 - 3.0 * x2 + x3
    return 2.0 * x1 - x2


class RigidSkirt:
    """The rigid skirt's film (module docstring). Built once per analysis."""

    elastic = False

    def __init__(self, grid, problem, law, mu_p, piston, clearance, viscosity, dt, numerics):
        self.grid = grid
        self.problem = problem          # film.FilmProblem of the case
        self.law = law                  # solid.contact.Johnson
        self.mu_p = mu_p                # contact friction coefficient
        self.piston = piston
        self.c = clearance
        self.viscosity = viscosity
        self.dt = dt
        self.numerics = numerics
        self.solves = 0                 # film solves so far
        self.film_seconds = 0.0         # their wall time [s]

    # ---------------------------------------------------------------- the film
    def solve_film(self, h, state: StepState, v, p0, g0, tol):
        """One transient film solve at ``h`` [m], sliding at ``v`` [m/s], warm-started."""
        t0 = time.perf_counter()
        sol = solve(self.problem, h, (0.0, v), transient=self.transient(state), p0=p0, g0=g0,
                    tol=tol)
        self.film_seconds += time.perf_counter() - t0
        self.solves += 1
        return sol

    def transient(self, state: StepState) -> Transient:
        """The squeeze term's history: the last film, and under ``numerics.time_scheme =
        "bdf2"`` the one before it (once known: the first step from rest is Euler)."""
        if self.numerics.time_scheme == "bdf2" and state.h2 is not None:
            return Transient(self.dt, state.h, state.g, state.h2, state.g2)
        return Transient(self.dt, state.h, state.g)

    def evaluate(self, e, state: StepState, crank: Crank) -> Evaluation:
        h = self.grid.thickness(self.c, e[0], e[1])
        sol = self.solve_film(h, state, crank.v, state.p, state.g, self.numerics.reynolds_tol)
        P_c = self.law.pressure(np.where(self.grid.relief, np.inf, h))
        return Evaluation(h, sol, P_c, np.zeros_like(h), 0)

    def loads(self, ev: Evaluation, crank: Crank) -> Loads:
        pis = self.piston
        shear = getattr(self.problem.flow_factors, "shear", None)   # a user's model may have none: smooth
        film = film_loads(self.grid, ev.sol.p, ev.sol.g, ev.h, self.viscosity, crank.v, pis.a, pis.C_p,
                          None if shear is None else shear(ev.h))
        return Loads(film, self.contact_loads(ev.P_c, crank))

    def contact_loads(self, P_c, crank: Crank):
        """The loads of a contact pressure field ``P_c`` [Pa] (linear in it)."""
        return contact_loads(self.grid, P_c, crank.v, self.mu_p, self.piston.a, self.piston.C_p)

    # ---------------------------------------------------------------- the stepper's hooks
    def reset(self):
        """Forget the last evaluation (a run starts)."""

    def begin_step(self, state: StepState):
        """A step's first evaluation comes next."""

    def opening(self):
        """The gap opening [m] of the last evaluation (a trial position's admissibility)."""
        return 0.0

    def recover(self) -> bool:
        """After a failed first evaluation: True if a retry from the last position may succeed."""
        return False

    def trial_failed(self) -> bool:
        """After a failed line-search trial: True if a shorter step may succeed."""
        return False

    def snapshot(self):
        return None

    def restore(self, saved):
        """Go back to a ``snapshot`` (a rigid skirt keeps no state between evaluations)."""

    def probe_start(self):
        return None

    def probe_column(self, base, k, du):
        """After the Jacobian's k-th perturbed evaluation (the elastic skirt measures d(d_s)/de)."""

    def probe_end(self, base):
        """After the Jacobian's last perturbed evaluation."""

    def end_step(self, state: StepState):
        """(d_s, d_c) [m] to carry into the next step's state."""
        return state.d_s, state.d_c


class ElasticSkirt(RigidSkirt):
    """The elastic skirt's film (module docstring). ``elasticity``: solid.deformation.Elasticity."""

    elastic = True

    def __init__(self, *args, elasticity, **kw):
        super().__init__(*args, **kw)
        self.elasticity = elasticity
        self.loading = Loading(elasticity, self.numerics.deformation_load)
        self.history = AndersonHistory()
        self._warm: CoupledState | None = None      # the last evaluation's solution
        self._sens = None       # d(d_s)/de (n, 2): finite differences, then secant updates
        self._base: Anchor | None = None            # the last evaluated position
        self._step_start = False

    def reset(self):
        self._warm = self._sens = self._base = None

    def begin_step(self, state):
        self._step_start = True

    def opening(self):
        return 0.0 if self._warm is None else self._warm.d_s + self._warm.d_c

    def recover(self):
        # the predictor can ask the elastic film for a state it cannot reach; start over from
        # the last converged position
        self._warm = None
        self.history.clear()
        return True

    def trial_failed(self):
        # a trial the elastic film cannot settle is too far: shorten the step
        self.history.clear()
        return True

    def snapshot(self):
        return (self._warm, self._base, self._sens)

    def restore(self, saved):
        self._warm, self._base, self._sens = saved

    def probe_start(self):
        """Start the Jacobian's finite differences: each perturbed evaluation gives a column of
        d(d_s)/de (``probe_column``), measured from the position solved last."""
        base = self._base
        return (base, np.zeros((base.d_s.size, 2))) if base is not None else None

    def probe_column(self, probe, k, du):
        if probe is not None:
            base, sens = probe
            sens[:, k] = (self._base.d_s - base.d_s).ravel() / du
            self._base = base

    def probe_end(self, probe):
        if probe is not None:
            self._sens = probe[1]

    def end_step(self, state):
        return (self._warm.d_s, self._warm.d_c) if self._warm is not None else (state.d_s, state.d_c)

    def _predicted_deformation(self, e, state: StepState, d_s0, first=False):
        """The deformation d_s [m] to start the coupled solve at ``e`` from: at a step's
        ``first`` evaluation extrapolated in time, then moved with e by d(d_s)/de."""
        base = self._base
        order = self.numerics.predictor
        if state.d_s2 is not None and first:
            # a step's first evaluation: the deformation moves with time too (the film's speed
            # and squeeze), so extrapolate the last steps' in time, as the predictor does e
            d3, e3 = (state.d_s3, state.e3) if state.d_s3 is not None else (None, None)
            base = Anchor(extrapolate(state.e1, state.e2, e3, order), extrapolate(state.d_s, state.d_s2, d3, order))
        if self._sens is not None and base is not None:
            # the deformation follows the piston: predict it from the last solved position
            # with the sensitivity d(d_s)/de
            d_s0 = base.d_s + (self._sens @ (np.asarray(e) - base.e)).reshape(d_s0.shape)
        return d_s0

    def evaluate(self, e, state, crank):
        nu = self.numerics
        h0 = self.grid.thickness(self.c, e[0], e[1])
        warm = self._warm or CoupledState.of_step(state)
        first, self._step_start = self._step_start, False
        d_s0 = self._predicted_deformation(e, state, warm.d_s, first)
        last = warm             # each film solve starts from the one before

        def film(h):
            nonlocal last
            sol = self.solve_film(h, state, crank.v, last.p, last.g, T.ELASTIC_REYNOLDS_FACTOR * nu.reynolds_tol)
            last = sol
            return sol

        es = solve_elastic(h0, film, self.law, self.loading, d_s0, warm.P_c, ~self.grid.relief,
                           tol=nu.elastic_tol * self.c, relax=nu.elastic_relax, max_iter=nu.max_elastic,
                           history=self.history, where=f" at {crank.deg:g} deg",
                           sensitivity=(lambda h, sol: linearise(self.problem, sol)) if nu.preconditioner == "film"
                           else None, fallback=(warm.d_s, T.PREDICTION_FALLBACK * self.c) if first else None,
                           hint=HALF_SOMMERFELD_HINT if nu.cavitation == "half-sommerfeld" else "")
        self._warm = CoupledState(es.d_s, es.d_c, es.P_c, es.sol.p, es.sol.g)
        if first:
            # the change since the last step's evaluation is the step's motion in time as much
            # as the response to e: a secant over it would corrupt d(d_s)/de
            self._base = Anchor(np.array(e, float), es.d_s)
        else:
            self._secant_update(np.array(e, float), es.d_s)
        return Evaluation(es.h, es.sol, es.P_c, es.d_s + es.d_c, es.iterations)

    def _secant_update(self, e, d_s):
        """Broyden update of d(d_s)/de from the last two evaluations, so the prediction stays
        informed between the Jacobian's finite differences."""
        if self._base is not None:
            de = e - self._base.e
            if float(de @ de) > 0.0:
                sens = np.zeros((d_s.size, 2)) if self._sens is None else self._sens
                dd = (d_s - self._base.d_s).ravel()
                self._sens = sens + np.outer(dd - sens @ de, de) / float(de @ de)
        self._base = Anchor(e, d_s)

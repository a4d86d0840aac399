"""Residual models of the cycle: the film state at a trial piston position, rigid or elastic skirt.

A model answers ``evaluate(e, state, crank, memory) -> (Evaluation, memory)`` (the deformed
film, its solution, the contact pressure, the deformation; and what the next evaluation starts
from, a :class:`~.state.SkirtMemory` value) and ``loads(evaluation, crank) -> Loads``; the
stepper (``cycle.py``) turns these into the residual of the equations of motion and keeps the
memory it may go back to. Units SI; ``e`` = (e_t, e_b) [m]; fields on the skirt grid. Both are
built once per analysis from its :class:`~.setup.RunSetup`.

- :class:`RigidSkirt`: the film thickness of docs/model.md eq. 4, one transient film solve, the
  contact pressure of that film. Its memory is empty.
- :class:`ElasticSkirt`: the film, the contact and the deformation solved together
  (``solid/coupling.py``). Its memory holds what makes that fast from one evaluation to the
  next: the warm start of the last evaluation, the deformation's predictor (in time at a
  step's first evaluation, then by the sensitivity d(d_s)/de from the last solved position)
  and the sensitivity itself (finite differences during the stepper's Jacobian, secant
  updates between). The coupled solve's Anderson pairs and preconditioner are its workspace,
  ``history``, kept across solves and cleared where a solve fails.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..film import linearise, solve
from ..film.skirt import film_loads
from ..solid.contact import contact_loads
from ..solid.coupling import AndersonHistory, CoupledProblem, CoupledSettings, CoupledStart, Loading, solve_elastic
from . import tolerances as T
from .setup import RunSetup
from .state import Anchor, CoupledState, Crank, Evaluation, Loads, SkirtMemory, StepState


HALF_SOMMERFELD_HINT = ("the half-Sommerfeld film (clipped, not mass-conserving) can keep the elastic coupling "
                        "from settling; numerics.cavitation = 'jfo' or 'reynolds' converge where it does not")
"""The coupled solve's advice where it stalls on a half-Sommerfeld film (README, elasticity study)."""


def extrapolate(x1, x2, x3=None, order="quadratic"):
    """The next value in time from the last ones (x1 newest): quadratic with x3, else linear."""
    if order == "quadratic" and x3 is not None:
        return 3.0 * x1 - 3.0 * x2 + x3
    return 2.0 * x1 - x2


class RigidSkirt:
    """The rigid skirt's film (module docstring)."""

    elastic = False

    def __init__(self, setup: RunSetup):
        self.setup = setup
        self.grid = setup.grid
        self.problem = setup.problem        # film.FilmProblem of the case
        self.law = setup.law                # solid.contact.Johnson
        self.c = setup.clearance
        self.numerics = setup.case.numerics
        self.solves = 0                     # film solves so far (statistics)
        self.film_seconds = 0.0             # their wall time [s]

    # ---------------------------------------------------------------- the film
    def supply(self, deg):
        """The bore's oil layer [m] the film takes in at crank angle ``deg`` (None: flooded)."""
        lub, trace = self.setup.case.lubricant, self.setup.case.supply_trace
        if trace is not None:
            return float(np.interp(np.mod(deg, 720.0), trace[0], trace[1], period=720.0))
        return lub.supply_film

    def solve_film(self, h, state: StepState, crank: Crank, p0, g0, tol):
        """One transient film solve at ``h`` [m] at ``crank`` (sliding at its speed), warm-started.
        Under ``lubricant.supply_film`` (or ``supply_table``) the nodes held at ambient pressure
        (the edges and the relief, or with ``supply_edges = "top"`` the top edge alone) carry
        the bore's oil layer in: the fill min(1, layer/h) there."""
        t0 = time.perf_counter()
        layer = self.supply(crank.deg)
        fill = None
        if layer is not None:
            fill = np.minimum(1.0, layer / h)
            if self.setup.case.lubricant.supply_edges == "top":
                fill[:, 1:] = 1.0               # only the top edge (y = 0) takes in the layer
        sol = solve(self.problem, h, (0.0, crank.v), transient=self.setup.scheme.transient(state), p0=p0, g0=g0,
                    g_fixed=fill, tol=tol)
        self.film_seconds += time.perf_counter() - t0
        self.solves += 1
        return sol

    def evaluate(self, e, state: StepState, crank: Crank, memory: SkirtMemory) -> tuple[Evaluation, SkirtMemory]:
        h = self.grid.thickness(self.c, e[0], e[1])
        sol = self.solve_film(h, state, crank, state.p, state.g, self.numerics.reynolds_tol)
        P_c = self.law.pressure(np.where(self.grid.relief, np.inf, h))
        return Evaluation(h, sol, P_c, np.zeros_like(h), 0), memory

    def loads(self, ev: Evaluation, crank: Crank) -> Loads:
        return Loads(self.film_loads(ev.h, ev.sol, crank.v), self.contact_loads(ev.P_c, crank))

    def film_loads(self, h, sol, v):
        """The loads of a film solution ``sol`` at ``h`` [m], the piston sliding at ``v`` [m/s]
        (+ up): its pressure and its shear, at the film's own viscosity and shear factors."""
        pis = self.setup.piston
        shear = getattr(self.problem.flow_factors, "shear", None)   # a user's model may have none: smooth
        mu = self.problem.viscosity(sol.p, sol.h, sol.U)
        return film_loads(self.grid, sol.p, sol.g, h, mu, v, pis.a, pis.C_p, None if shear is None else shear(h))

    def contact_loads(self, P_c, crank: Crank):
        """The loads of a contact pressure field ``P_c`` [Pa] (linear in it)."""
        return contact_loads(self.grid, P_c, crank.v, self.setup.mu_p, self.setup.piston.a, self.setup.piston.C_p)

    # ---------------------------------------------------------------- the memory, as values
    def initial_memory(self) -> SkirtMemory:
        """The memory a run starts with: nothing evaluated yet."""
        return SkirtMemory()

    def recovered(self, memory: SkirtMemory) -> SkirtMemory | None:
        """After a failed first evaluation: the memory to retry from the last position with,
        or None where a retry cannot succeed."""
        return None

    def trial_failed(self) -> bool:
        """After a failed line-search trial: True if a shorter step may succeed."""
        return False



class ElasticSkirt(RigidSkirt):
    """The elastic skirt's film (module docstring); ``setup.elasticity`` is its
    solid.deformation.Elasticity."""

    elastic = True

    def __init__(self, setup: RunSetup):
        super().__init__(setup)
        self.elasticity = setup.elasticity
        self.loading = Loading(setup.elasticity, self.numerics.deformation_load)
        self.history = AndersonHistory()        # the coupled solve's workspace, kept across solves

    def recovered(self, memory):
        # the predictor can ask the elastic film for a state it cannot reach; start over from
        # the last converged position
        self.history.clear()
        return replace(memory, warm=None, first=False)

    def trial_failed(self):
        # a trial the elastic film cannot settle is too far: shorten the step
        self.history.clear()
        return True

    def predicted_deformation(self, e, state: StepState, d_s0, memory: SkirtMemory):
        """The deformation d_s [m] to start the coupled solve at ``e`` from: at a step's first
        evaluation (``memory.first``) extrapolated in time, then moved with e by d(d_s)/de."""
        base = memory.anchor
        order = self.numerics.predictor
        if state.d_s2 is not None and memory.first:
            # a step's first evaluation: the deformation moves with time too (the film's speed
            # and squeeze), so extrapolate the last steps' in time, as the predictor does e
            d3, e3 = (state.d_s3, state.e3) if state.d_s3 is not None else (None, None)
            base = Anchor(extrapolate(state.e1, state.e2, e3, order), extrapolate(state.d_s, state.d_s2, d3, order))
        if memory.sens is not None and base is not None:
            # the deformation follows the piston: predict it from the last solved position
            # with the sensitivity d(d_s)/de
            d_s0 = base.d_s + (memory.sens @ (np.asarray(e) - base.e)).reshape(d_s0.shape)
        return d_s0

    def evaluate(self, e, state, crank, memory):
        nu = self.numerics
        warm = memory.warm or CoupledState.of_step(state)
        first = memory.first
        last = warm             # each film solve starts from the one before

        def film(h):
            nonlocal last
            sol = self.solve_film(h, state, crank, last.p, last.g, T.ELASTIC_REYNOLDS_FACTOR * nu.reynolds_tol)
            last = sol
            return sol

        problem = CoupledProblem(self.grid.thickness(self.c, e[0], e[1]), film, self.law, self.loading,
                                 ~self.grid.relief, (lambda h, sol: linearise(self.problem, sol))
                                 if nu.preconditioner == "film" else None)
        start = CoupledStart(self.predicted_deformation(e, state, warm.d_s, memory), warm.P_c,
                             (warm.d_s, T.PREDICTION_FALLBACK * self.c) if first else None)
        settings = CoupledSettings(tol=nu.elastic_tol * self.c, relax=nu.elastic_relax, max_iter=nu.max_elastic,
                                   where=f" at {crank.deg:g} deg",
                                   hint=HALF_SOMMERFELD_HINT if nu.cavitation == "half-sommerfeld" else "")
        es = solve_elastic(problem, start, settings, self.history)
        x = np.array(e, float)
        if first:
            # the change since the last step's evaluation is the step's motion in time as much
            # as the response to e: a secant over it would corrupt d(d_s)/de
            sens = memory.sens
        else:
            sens = self._secant_update(memory, x, es.d_s)
        memory = SkirtMemory(warm=CoupledState(es.d_s, es.d_c, es.P_c, es.sol.p, es.sol.g), anchor=Anchor(x, es.d_s),
                             sens=sens)
        return Evaluation(es.h, es.sol, es.P_c, es.d_s + es.d_c, es.iterations), memory

    @staticmethod
    def _secant_update(memory: SkirtMemory, e, d_s):
        """d(d_s)/de Broyden-updated from the last evaluation to this one, so the prediction
        stays informed between the Jacobian's finite differences."""
        base, sens = memory.anchor, memory.sens
        if base is not None:
            de = e - base.e
            if float(de @ de) > 0.0:
                sens = np.zeros((d_s.size, 2)) if sens is None else sens
                dd = (d_s - base.d_s).ravel()
                sens = sens + np.outer(dd - sens @ de, de) / float(de @ de)
        return sens

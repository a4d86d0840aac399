"""The engine cycle: piston secondary motion and the skirt film, step by step, until periodic.

Lifecycle (``Simulation``, as pyro2's): initialise once per analysis (a
:class:`~.setup.RunSetup` from the case, the residual model of ``models.py``, the stepper), then
``run``: cycles of crank steps, each a Newton solve of the equations of motion in the time
scheme of :class:`~.setup.TimeScheme` (BDF2 by default, backward Euler as the option and as the
retake of a failed BDF2 step; docs/model.md s. 7), the motion and film carried across steps in
a ``StepState`` and the solver's warm start (the skirt model's memory, the Jacobian) beside
it, each step recorded by a ``CycleResult``, until e(720) and e(0) of a cycle agree to
``numerics.periodic_tol`` of the clearance. ``simulate(case)`` runs it and returns the
:class:`~taichi_lube.engine.results.CycleResult`.

The step (:class:`Stepper`) is Newton's method with a Broyden-updated Jacobian, carried over
from the last step (``numerics.jacobian = "carry"``) and measured afresh by forward
differences when a carried one stops paying, where the contact switches, or where the line
search had to cut the step; a backtracking line search keeps trial positions admissible.

Units SI; crank angles in degrees at the interface (0..720, firing TDC at 360).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import ConvergenceError
from ..film.skirt import PatchMean
from . import tolerances as T
from .models import ElasticSkirt, RigidSkirt, extrapolate
from .results import SERIES, CycleResult, RunInfo
from .setup import RunSetup
from .state import Crank, SkirtMemory, StepInfo, StepOutcome, StepState


class StepError(RuntimeError):
    """A crank-angle step whose Newton solve did not converge."""

    def __init__(self, message, crank_deg, residual):
        super().__init__(message)
        self.crank_deg = crank_deg
        self.residual = residual


@dataclass(frozen=True)
class Point:
    """The equations of motion evaluated at a trial position: the normalised residual ``R``,
    the evaluation and loads there, and the skirt model's memory after it."""

    R: np.ndarray
    ev: object
    loads: object
    memory: SkirtMemory


@dataclass(frozen=True)
class SolverWarm:
    """What a step hands the next besides the StepState: the skirt model's memory and the
    Jacobian of the equations of motion (None: measured afresh)."""

    memory: SkirtMemory
    J: np.ndarray | None = None


class Stepper:
    """One crank step: Newton on the normalised residual of the equations of motion
    (force / F_ref, moment / M_ref) over the trial eccentricities, the film from ``model``."""

    def __init__(self, setup: RunSetup, model):
        self.setup = setup
        self.model = model
        self.numerics = setup.case.numerics
        self.c = setup.clearance
        self.scheme = setup.scheme
        self.M = setup.piston.mass_matrix()
        self.fresh_jacobians = 0        # statistics

    def residual(self, e, state: StepState, crank: Crank, memory: SkirtMemory) -> Point:
        """The equations of motion at the trial position ``e``."""
        su = self.setup
        ev, memory = self.model.evaluate(e, state, crank, memory)
        loads = self.model.loads(ev, crank)
        fl, cl = loads.film, loads.contact
        e_ddot = self.scheme.acceleration(e, state)
        rhs = su.piston.applied(fl.F + cl.F, fl.M + cl.M, fl.F_f + cl.F_f, fl.M_f + cl.M_f, crank.F_G,
                                crank.z_ddot, crank.phi)
        r = self.M @ e_ddot - rhs
        return Point(np.array([r[0] / su.F_ref, r[1] / su.M_ref]), ev, loads, memory)

    def jacobian(self, x, at: Point, state, crank):
        """(J, memory): the forward-difference Jacobian of the normalised residual [1/m] at
        ``x`` (evaluated as ``at``), and the skirt model's memory after it. Where the memory has
        an anchor (the elastic skirt's last solved position), the same evaluations measure the
        deformation's sensitivity d(d_s)/de, a column each, from that anchor, which stays the
        predictions' base.

        The rigid skirt's contact part is differentiated analytically instead (Johnson's
        dP_c/dh at the nodes in contact, through the loads, which are linear in P_c), and the
        differences see its film alone. A corner node in contact carries a fraction of a
        nanometre of penetration, less than the difference step, with dP_c/dh ~ 1e15 Pa/m: its
        secant over the step errs by more than the film's whole stiffness, which the columns
        then lose to cancellation, and the Newton steps in the film's soft direction (a tilt
        about the contact node) become nanometres long and the line search cuts them to
        nothing."""
        self.fresh_jacobians += 1
        model, grid = self.model, self.setup.grid
        J = np.empty((2, 2))
        du = T.JACOBIAN_STEP * self.c
        R, ev, memory = at.R, at.ev, at.memory
        anchor, columns = memory.anchor, []
        analytic = not model.elastic and bool((ev.P_c > 0).any())
        if analytic:
            base = self.contact_part(ev.P_c, crank)
            dPdh = model.law.stiffness(ev.P_c)
        for k in range(2):
            xp = x.copy()
            xp[k] += du
            pt = self.residual(xp, state, crank, memory)
            Rp = pt.R
            if analytic:
                dh = grid.thickness(0.0, *np.eye(2)[k]) - grid.f      # dh/de_k
                Rp = Rp - (self.contact_part(pt.ev.P_c, crank) - base)
                J[:, k] = (Rp - R) / du + self.contact_part(dPdh * dh, crank)
            else:
                J[:, k] = (Rp - R) / du
            memory = pt.memory
            if anchor is not None:
                columns.append((memory.anchor.d_s - anchor.d_s).ravel() / du)
                memory = replace(memory, anchor=anchor)
        return J, memory if anchor is None else replace(memory, sens=np.column_stack(columns))

    def contact_part(self, P, crank):
        """The contact pressure field ``P`` [Pa]'s part of the normalised residual: linear in
        ``P`` (the contact loads are, and they enter the equations of motion linearly)."""
        cl = self.model.contact_loads(P, crank)
        F = cl.F + cl.F_f * np.tan(crank.phi)
        M = cl.M + cl.M_f
        return -np.array([F / self.setup.F_ref, M / self.setup.M_ref])

    def step(self, crank: Crank, state: StepState, warm: SolverWarm) -> StepOutcome:
        """Solve the step ending at ``crank`` from ``state`` and the last step's ``warm``."""
        nu, model = self.numerics, self.model
        solves0 = model.solves
        x = extrapolate(state.e1, state.e2, state.e3, nu.predictor)
        memory = replace(warm.memory, first=True)
        opening = memory.opening            # the last evaluation's deformation: what a trial sees

        def admissible(e):
            return float((self.setup.grid.thickness(self.c, e[0], e[1]) + opening).min()) > T.MIN_GAP * self.c

        if not admissible(x):
            x = state.e1.copy()
        try:
            pt = self.residual(x, state, crank, memory)
        except ConvergenceError:
            memory = model.recovered(memory)
            if memory is None:
                raise
            x = state.e1.copy()
            pt = self.residual(x, state, crank, memory)
        # the last step's Jacobian starts this one: the equations change little over a step,
        # and a fresh one costs two more film evaluations
        J, fresh = (warm.J if nu.jacobian == "carry" else None), False
        it = 0
        for it in range(1, nu.max_newton + 1):
            if np.max(np.abs(pt.R)) <= nu.newton_tol:
                break
            if J is None:
                J, memory = self.jacobian(x, pt, state, crank)
                pt, fresh = replace(pt, memory=memory), True
            try:
                dx = -np.linalg.solve(J, pt.R)
            except np.linalg.LinAlgError:
                if not fresh:
                    J = None
                    continue
                raise StepError(f"singular Jacobian of the equations of motion at {crank.deg:g} deg (the film and "
                                "contact give no stiffness against one motion there); try a smaller "
                                "numerics.crank_step or a tighter numerics.reynolds_tol", crank.deg,
                                float(np.max(np.abs(pt.R)))) from None
            trial = self._line_search(x, pt, dx, fresh, admissible, state, crank)
            if trial is None:
                # a carried Jacobian that does not pay: back to x (and the memory solved there),
                # where the fresh Jacobian's differences and predictions start
                J = None
                continue
            lam, xt, pt_t = trial
            s = xt - x
            if lam < 1.0 or (pt_t.ev.P_c > 0).sum() != (pt.ev.P_c > 0).sum():
                # the contact is stiff (dP/dh ~ 1e15 Pa/m): where it switches, or the step had
                # to be cut, a secant update cannot follow; take a fresh Jacobian
                J, fresh = None, False
            else:
                J = J + np.outer((pt_t.R - pt.R) - J @ s, s) / float(s @ s)      # Broyden update
            x, pt = xt, pt_t
        res = float(np.max(np.abs(pt.R)))
        if res > nu.newton_tol:
            raise StepError(
                f"the equations of motion did not converge at crank angle {crank.deg:g} deg: normalised "
                f"residual {res:.2e} > numerics.newton_tol={nu.newton_tol:g} after {it} Newton "
                "iterations; try a smaller numerics.crank_step, a larger numerics.max_newton, or a "
                "tighter numerics.reynolds_tol", crank.deg, res)
        return StepOutcome(x, pt.ev, pt.loads, StepInfo(crank, it, model.solves - solves0, res), pt.memory, J)

    def _line_search(self, x, at: Point, dx, fresh, admissible, state, crank):
        """Backtrack along ``dx`` from ``x`` (evaluated as ``at``) to sufficient decrease;
        return (lam, x, Point), or None where a carried Jacobian's full step fails to cut the
        residual by ``REUSE_DECREASE`` (it is then measured afresh). Each trial starts from the
        memory of the one before."""
        r0 = np.max(np.abs(at.R))
        memory = at.memory
        lam = 1.0
        while True:
            xt = x + lam * dx
            pt = None
            if admissible(xt):
                try:
                    pt = self.residual(xt, state, crank, memory)
                    memory = pt.memory
                except ConvergenceError:
                    if not self.model.trial_failed():
                        raise
            if not fresh and (pt is None or np.max(np.abs(pt.R)) > T.REUSE_DECREASE * r0):
                return None
            if pt is not None and (np.max(np.abs(pt.R)) < (1.0 - T.ARMIJO * lam) * r0 or lam < T.MIN_STEP):
                return lam, xt, pt
            lam *= 0.5
            if lam < T.GIVE_UP_STEP:
                raise StepError(f"line search failed at {crank.deg:g} deg: every trial closed the gap"
                                + (" or left the elastic film unsettled" if self.model.elastic else "")
                                + "; try a smaller numerics.crank_step, or more clearance or skirt drop where "
                                "the film closes", crank.deg, float(r0))


class Simulation:
    """``Simulation(case, build_progress=True)``: initialise once (the :class:`RunSetup`, the
    compliance matrices of an elastic case too, cached on disk; ``build_progress`` shows a
    bar), then ``run``."""

    def __init__(self, case, build_progress=True):
        from ..case import Case
        from ..preflight import check

        if not isinstance(case, Case):
            raise TypeError(f"case: expected a Case from taichi_lube.load_config(path or None, **overrides), got "
                            f"{type(case).__name__}")
        check(case)                     # refuse what cannot fit before allocating any of it
        self.case = case
        self.build_progress = build_progress
        self.setup = su = RunSetup.from_case(case, build_progress)
        self.model = ElasticSkirt(su) if su.elasticity is not None else RigidSkirt(su)
        self.stepper = Stepper(su, self.model)
        # the setup's parts a user reads most
        self.grid, self.piston, self.kin, self.elastic = su.grid, su.piston, su.kin, su.elasticity
        self.c, self.dt, self.step_deg, self.n_steps = su.clearance, su.dt, su.step_deg, su.n_steps
        # the imposed motion and gas load repeat every cycle: each step's, once per analysis
        self.cranks = tuple(su.crank(n * su.step_deg) for n in range(1, su.n_steps + 1))
        self.E, self.mu_p, self.rpm = su.E, su.mu_p, case.operating.rpm
        self.start = None           # the coarse-grid start of the last run (start_state)
        self.final_state = None     # the state after the last run's last step
        self.final_warm = None      # and the solver's warm start there (SolverWarm)
        self.result = None          # the CycleResult of the run in progress, or of the last run

    @property
    def solves(self) -> int:
        """Film solves so far."""
        return self.model.solves

    def crank(self, deg) -> Crank:
        """The imposed motion and gas load at ``deg``."""
        return self.setup.crank(deg)

    def step(self, deg, state: StepState, warm: SolverWarm | None = None) -> StepOutcome:
        """Solve the step ending at ``deg`` from ``state`` (and ``warm``: by default, nothing
        evaluated yet and a fresh Jacobian)."""
        return self.stepper.step(self.crank(deg), state, warm or SolverWarm(self.model.initial_memory()))

    def side_force(self, loads, crank: Crank) -> float:
        """Lateral force of the rod on the pin [N]."""
        return self.piston.side_force(crank.F_G, loads.film.F_f + loads.contact.F_f, crank.z_ddot, crank.phi)

    def run_info(self) -> RunInfo:
        return RunInfo(theta=self.grid.theta, y=self.grid.y, relief=self.grid.relief, crank_step_deg=self.step_deg,
                       rpm=self.rpm, dt=self.dt, mu_p=self.mu_p,
                       step_stroke=float(self.kin.s(np.radians(self.step_deg))),
                       contact_threshold=self.case.numerics.contact_threshold,
                       patch=PatchMean.on(self.grid, self.case.numerics.contact_patch),
                       compliance=None if self.elastic is None else self.elastic.info,
                       case=self.case.as_dict(), keep_fields=self.case.output.fields,
                       clearance=self.c, geometry=self.grid.geometry, start=self.start, piston=self.piston,
                       area=self.grid.area)

    # ---------------------------------------------------------------- the cycles
    def run(self, progress=None, observer=None) -> CycleResult:
        """Cycle until periodic. ``progress(cycle, n, steps)`` after each step; ``observer``: an
        object told of the run as it goes (a live view), with ``on_step(cycle, n, values,
        fields)`` after each converged step (``values``: the step's series, SI, and ``crank``
        [deg]; ``fields``: its p, g, P_c [Pa, 1, Pa] on the grid) and ``on_cycle(cycle,
        periodic_error, periodic)`` after each cycle; either may be absent."""
        with threadpool_limits(limits=T.BLAS_THREADS, user_api="blas"):
            return self._run(progress, observer)

    def _run(self, progress, observer=None) -> CycleResult:
        on_step = getattr(observer, "on_step", None)
        on_cycle = getattr(observer, "on_cycle", None)
        nu = self.case.numerics
        state, self.start = self.start_state()
        warm = SolverWarm(self.model.initial_memory())
        result = self.result = CycleResult(self.run_info(), SERIES)
        # (start, end - start) of the last cycle, for the periodic extrapolation; a cycle from rest
        # is the start-up transient, not the slow mode the secant is for, so it gives none
        from_rest = self.start is None or not self.start["converged"]
        secant = None
        plain = None                # the unextrapolated restart, while the cycle runs from an extrapolated one
        extrapolate = nu.periodic_method == "extrapolate"
        periodic_err = float("nan")
        for cycle in range(1, nu.max_cycles + 1):
            start = state
            while True:
                result.begin_cycle(cycle)
                state, warm, failure = self._cycle(cycle, start, warm, result, on_step, progress)
                if failure is None:
                    break
                if plain is None:
                    result.fail(failure)
                    return result
                # a cycle from an extrapolated start can meet a step the plain restart does not
                # (the shifted film and motion history): it is run again from the plain one,
                # and the extrapolation is not tried again in this run
                start, plain, extrapolate = plain, None, False
                warm = SolverWarm(self.model.initial_memory())
            periodic_err = float(np.max(np.abs(state.e1 - start.e1)) / self.c)
            result.end_cycle(periodic_err)
            if on_cycle is not None:
                on_cycle(cycle, periodic_err, periodic_err <= nu.periodic_tol)
            if periodic_err <= nu.periodic_tol:
                self.final_state, self.final_warm = state, warm
                result.finish(converged=True)
                return result
            r = state.e1 - start.e1
            moved = self._extrapolate(state, start.e1, r, secant) if extrapolate else state
            plain = state if moved is not state else None
            secant = None if from_rest else (start.e1, r)
            from_rest = False
            state = moved
        result.finish(converged=False, message=(
            f"not periodic after numerics.max_cycles={nu.max_cycles} cycles: |e(720) - e(0)| = "
            f"{periodic_err:.3g} of the clearance > numerics.periodic_tol={nu.periodic_tol:g}; "
            "raise max_cycles"))
        return result

    def _cycle(self, cycle, state, warm: SolverWarm, result, on_step, progress):
        """Run one cycle's steps from ``state`` and ``warm``, recording them: (the end state,
        its warm start, None), or (the state reached, its warm start, the failure's message)
        where a step fails."""
        scheme = self.setup.scheme
        for n in range(1, self.n_steps + 1):
            crank = self.cranks[n - 1]
            try:
                out = self.stepper.step(crank, state, warm)
                at = state
            except (StepError, ConvergenceError) as exc:
                # a BDF2 step that fails is taken again by backward Euler (TimeScheme.retake),
                # from the memory the step started with and a fresh Jacobian: the Euler step
                # damps what BDF2 carries (the elastic Reynolds-cavitation case at 432 deg,
                # before the coupled solve's retry with a fuller factor; the elastic
                # half-Sommerfeld one at 429 deg fails either way)
                at = scheme.retake(state)
                if at is None:
                    return state, warm, str(exc) + self._closure_hint(result)
                try:
                    out = self.stepper.step(crank, at, replace(warm, J=None))
                except (StepError, ConvergenceError):
                    return state, warm, str(exc) + self._closure_hint(result)
                out = replace(out, info=replace(out.info, euler=True))
            warm = SolverWarm(out.memory, out.J)
            result.record(out.e, scheme.velocity(out.e, at), scheme.acceleration(out.e, at), out.ev, out.loads, out.info,
                          self.side_force(out.loads, out.info.crank))
            if on_step is not None:
                on_step(cycle, n, result.last(), (out.ev.sol.p, out.ev.sol.g, out.ev.P_c))
            state = at.advance(out.e, out.ev.h, out.ev.sol.g, out.ev.sol.p, *out.memory.openings(at),
                               out.ev.P_c)
            if progress is not None:
                progress(cycle, n, self.n_steps)
        return state, warm, None

    def _closure_hint(self, result):
        """What a step's failure means when the film had already closed on the step before: a
        smooth skirt (Omega = 0) has no asperity contact, so nothing in the model can carry the
        load once the gap shuts, and the coupled solve or Newton fails on a film of nanometres.
        That is the skirt's geometry, not the solver (docs/validation.md, the calibrated
        baseline); '' otherwise."""
        if not result.crank or self.case.surface.waviness_amplitude > 0.0:
            return ""
        last = result.last()
        if last["h_min"] >= T.CLOSED_FILM * self.c:
            return ""
        return (f"; the film had closed to {last['h_min'] * 1e6:.3g} um at theta = "
                f"{np.degrees(last['h_min_theta']):.0f} deg, y = {last['h_min_y'] * 1e3:.1f} mm on the step "
                f"at {last['crank']:g} deg: a smooth skirt has no asperity contact to carry the load "
                "there; give the skirt more drop at that edge (skirt.profile) or a waviness amplitude "
                "(surface.waviness_amplitude)")

    def start_state(self):
        """``(state, start)``: where the cycles start (``numerics.start_grid``). From rest, with
        ``start`` None; or from the periodic cycle of a coarser grid (the same case on it, run to
        periodicity from rest: ``coarse_run``), interpolated onto this one
        (``interpolated_state``). A fine grid's cycle costs many coarse ones, and the coarse
        cycle's motion is close to the fine one's (37x21 against 73x41: h_min within 0.02%), so
        the fine cycles start near their periodic state. ``start`` reports the grid, its cycles
        and its time; a start grid that fails to become periodic leaves the run to start from
        rest."""
        from ..grid import parse_grid

        nu = self.case.numerics
        nt, ny = nu.grid_theta, nu.grid_axial        # in the half domain's counts on either domain
        rest = StepState.at_rest(self.grid.thickness(self.c, 0.0, 0.0))
        if nu.start_grid == "none" or (nu.start_grid == "auto" and nt * ny <= T.START_MAX_NODES):
            return rest, None
        grid = auto_start_grid(nt, ny) if nu.start_grid == "auto" else parse_grid(nu.start_grid)
        if grid == (nt, ny):
            return rest, None
        coarse, res, info = coarse_run(self.case, grid, self.build_progress)
        if not res.converged:
            return rest, info
        state = interpolated_state(coarse, self.grid, self.c)
        return (rest, dict(info, converged=False)) if state is None else (state, info)

    def _extrapolate(self, state: StepState, e_start, r, secant) -> StepState:
        """The next cycle's start, by a secant step on the cycle-to-cycle map ``F`` of the
        eccentricities at 0 deg (``numerics.periodic_method = "extrapolate"``).

        With ``r = F(x) - x`` at this cycle's start ``x_k`` and the last one's (``secant``), the scalar
        secant ``r(x_k) - r(x_{k-1}) = (rho - 1)(x_k - x_{k-1})`` gives the map's contraction
        ``rho`` (the slowest mode dominates after the first cycle), and the fixed point
        ``x_k + r(x_k)/(1 - rho)``: the plain restart ``F(x_k)`` moved on by ``rho/(1 - rho)
        r(x_k)``. The motion's history (e at n-1, n-2, n-3) and the film are moved with it,
        rigidly, so the velocities and the squeeze at the restart stay those of the cycle's
        end. ``rho`` outside [PERIODIC_MIN_RHO, PERIODIC_MAX_RHO] (not a contraction, or too slow
        to trust) restarts plainly. A negative ``rho`` is a mode that alternates from cycle to
        cycle: the step then lands between this cycle's start and end, and cannot overshoot.
        The next cycle's periodicity is measured from this start, as always."""
        if secant is None:
            return state
        x_prev, r_prev = secant
        dx = e_start - x_prev
        if float(dx @ dx) <= 0.0:
            return state
        rho = 1.0 + float((r - r_prev) @ dx) / float(dx @ dx)
        if not T.PERIODIC_MIN_RHO <= rho <= T.PERIODIC_MAX_RHO:
            return state
        shift = rho / (1.0 - rho) * r
        dh = self.grid.thickness(0.0, shift[0], shift[1]) - self.grid.f
        moved = replace(state, e1=state.e1 + shift, e2=state.e2 + shift,
                        e3=None if state.e3 is None else state.e3 + shift, h=state.h + dh,
                        h2=None if state.h2 is None else state.h2 + dh)
        return state if moved.h.min() <= 0.0 else moved


def coarse_run(case, grid, build_progress=True):
    """``(simulation, result, info)``: ``case`` on the coarser film ``grid`` (nt, ny), run to
    periodicity from rest (its own start grid "auto" recurses: a grid above
    ``START_MAX_NODES`` starts from its own coarser one). ``info`` reports its grid, cycles and
    time."""
    import time

    from ..grid import parse_grid

    nu, co = case.numerics, case.compliance
    if co.fe_grid not in ("auto", "film") and any(a > b for a, b in zip(parse_grid(co.fe_grid), grid)):
        co = replace(co, fe_grid="auto")    # an FE grid finer than the start grid's film: its own
    coarse_case = replace(case, numerics=replace(nu, grid_theta=grid[0], grid_axial=grid[1],
                                                 start_grid="auto" if nu.start_grid == "auto" else "none"),
                          compliance=co, output=replace(case.output, fields=False))
    t0 = time.perf_counter()
    coarse = Simulation(coarse_case, build_progress=build_progress)
    res = coarse.run()
    info = dict(grid=f"{grid[0]}x{grid[1]}", cycles=int(res.cycle), converged=bool(res.converged),
                seconds=time.perf_counter() - t0, start=coarse.start)
    return coarse, res, info


def interpolated_state(coarse: Simulation, grid, c) -> StepState | None:
    """The final state of the ``coarse`` run on the finer ``grid`` (clearance ``c`` [m]): the
    eccentricities as they are, the fields (skirt and barrel openings, fill fraction,
    pressures) bilinearly, the film rebuilt from them; None where that film would close."""
    from ..grid import tensor_interpolation

    cs = coarse.final_state
    shape = (grid.theta.size, grid.y.size)
    P = tensor_interpolation(coarse.grid.theta, coarse.grid.y, grid.theta, grid.y,
                             period=2.0 * np.pi if grid.full else None)

    def fine(a, lo=None, hi=None):
        if a is None:
            return None
        out = (P @ np.ravel(a)).reshape(shape)
        return np.clip(out, lo, hi) if lo is not None or hi is not None else out

    d_s, d_c = fine(cs.d_s), fine(cs.d_c)
    h = grid.thickness(c, cs.e1[0], cs.e1[1]) + d_s + d_c
    if h.min() <= 0.0:
        return None
    h2 = g2 = None
    if cs.h2 is not None:
        # the film a step earlier, for BDF2: its opening (film less the rigid gap) carried over
        h2 = grid.thickness(c, *cs.e2) + fine(cs.h2 - coarse.grid.thickness(c, *cs.e2))
        g2 = fine(cs.g2, 0.0, 1.0)
        if h2.min() <= 0.0:
            h2 = g2 = None
    return StepState(e1=cs.e1.copy(), e2=cs.e2.copy(), e3=None if cs.e3 is None else cs.e3.copy(), h=h,
                     g=fine(cs.g, 0.0, 1.0), p=fine(cs.p, 0.0), d_s=d_s, d_s2=fine(cs.d_s2), d_s3=fine(cs.d_s3),
                     d_c=d_c, P_c=np.where(grid.relief, 0.0, fine(cs.P_c, 0.0)), h2=h2, g2=g2)


def auto_start_grid(nt, ny):
    """The grid ``numerics.start_grid = "auto"`` starts an ``nt x ny`` grid from: every second
    node (``grid.coarsened``, 145x81 -> 73x41) where that grid is above
    ``START_MAX_NODES`` (it then starts from its own coarser one), else the finest subsampled
    grid within it (73x41 -> 37x21). Each level's periodic cycle is a few of the next level's
    cycles' work (N^1.2 a step) and starts it closer to its own than a jump of two levels
    would (145x81 from 37x21: 2 cycles on 145x81). A level with fewer than ``MIN_GRID`` nodes
    along an axis is none: the grid itself is returned (it starts from rest)."""
    from ..config import MIN_GRID
    from ..grid import coarsened

    half = (-(-(nt - 1) // 2) + 1, -(-(ny - 1) // 2) + 1)
    start = coarsened(nt, ny, half[0] * half[1] if half[0] * half[1] > T.START_MAX_NODES else T.START_MAX_NODES)
    # a level too coarse for a film grid: the grid starts from rest (returned as itself)
    return start if min(start) >= MIN_GRID else (nt, ny)


def simulate(case, progress=None, build_progress=True, observer=None) -> CycleResult:
    """Run the engine cycle of ``case`` (from :func:`taichi_lube.load_config`) until periodic
    (``progress``, ``observer``: see ``Simulation.run``)."""
    return Simulation(case, build_progress=build_progress).run(progress=progress, observer=observer)

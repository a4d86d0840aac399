"""The engine cycle: piston secondary motion and the skirt film, step by step, until periodic.

Lifecycle (``Simulation``, as pyro2's): initialise once per analysis (grid, piston, kinematics,
gas, the film problem, the residual model of ``models.py``), then ``run``: cycles of crank
steps, each a Newton solve of the equations of motion in one time scheme for the motion and
the film's squeeze (``numerics.time_scheme``: BDF2 by default, backward Euler as the option and
as the retake of a failed BDF2 step; docs/model.md s. 7), the JFO state g and h carried across
steps in a ``StepState``, recorded by a ``CycleResult``,
until e(720) and e(0) of a cycle agree to ``numerics.periodic_tol`` of the clearance.
``simulate(case)`` runs it and returns the :class:`~taichi_lube.engine.results.CycleResult`.

The step (:class:`Stepper`) is Newton's method with a Broyden-updated Jacobian, carried over
from the last step (``numerics.jacobian = "carry"``) and measured afresh by forward
differences when a carried one stops paying, where the contact switches, or where the line
search had to cut the step; a backtracking line search keeps trial positions admissible.

Units SI; crank angles in degrees at the interface (0..720, firing TDC at 360).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import ConvergenceError
from ..film import FilmProblem, flow_factors
from ..film.skirt import PatchMean, SkirtGrid
from ..solid import contact
from . import tolerances as T
from .dynamics import RigidPiston
from .gas import P_ATM, GasPressure
from .kinematics import CrankSlider
from .models import ElasticSkirt, RigidSkirt, extrapolate
from .results import SERIES, CycleResult, RunInfo
from .state import Crank, StepInfo, StepState


class StepError(RuntimeError):
    """A crank-angle step whose Newton solve did not converge."""

    def __init__(self, message, crank_deg, residual):
        super().__init__(message)
        self.crank_deg = crank_deg
        self.residual = residual


class Stepper:
    """One crank step: Newton on the normalised residual of the equations of motion
    (force / F_ref, moment / M_ref) over the trial eccentricities, the film from ``model``."""

    def __init__(self, model, piston: RigidPiston, numerics, clearance, dt, F_ref, M_ref):
        self.model = model
        self.piston = piston
        self.numerics = numerics
        self.c = clearance
        self.dt = dt
        self.F_ref, self.M_ref = F_ref, M_ref
        self.M = piston.mass_matrix()
        self.bdf2 = numerics.time_scheme == "bdf2"
        self.J = None                   # the last step's Jacobian (carried, Broyden-updated)
        self.fresh_jacobians = 0

    def residual(self, e, state: StepState, crank: Crank):
        """(normalised residual, evaluation, loads) at the trial position ``e``."""
        ev = self.model.evaluate(e, state, crank)
        loads = self.model.loads(ev, crank)
        fl, cl = loads.film, loads.contact
        e_ddot = self.acceleration(e, state)
        rhs = self.piston.applied(fl.F + cl.F, fl.M + cl.M, fl.F_f + cl.F_f, fl.M_f + cl.M_f, crank.F_G,
                                  crank.z_ddot, crank.phi)
        r = self.M @ e_ddot - rhs
        return np.array([r[0] / self.F_ref, r[1] / self.M_ref]), ev, loads

    def acceleration(self, e, state: StepState):
        """e'' [m/s^2] at the step's end ``e``: the second backward difference, or under
        ``time_scheme = "bdf2"`` (once three steps are known) the second-order one-sided
        ``(2 e - 5 e1 + 4 e2 - e3)/dt^2``, whose roots for e'' = 0 (1, 1, 1/2) keep it stable."""
        if self.bdf2 and state.e3 is not None:
            return (2.0 * e - 5.0 * state.e1 + 4.0 * state.e2 - state.e3) / self.dt ** 2
        return (e - 2.0 * state.e1 + state.e2) / self.dt ** 2

    def velocity(self, e, state: StepState):
        """e' [m/s] at the step's end, of the same order as the film's squeeze term."""
        if self.bdf2:
            return (3.0 * e - 4.0 * state.e1 + state.e2) / (2.0 * self.dt)
        return (e - state.e1) / self.dt

    def jacobian(self, x, R, state, crank, ev=None):
        """Forward-difference Jacobian of the normalised residual [1/m] at ``x`` (evaluated as
        ``ev``); the elastic model measures its deformation's sensitivity from the same
        evaluations.

        The rigid skirt's contact part is differentiated analytically instead (Johnson's
        dP_c/dh at the nodes in contact, through the loads, which are linear in P_c), and the
        differences see its film alone. A corner node in contact carries a fraction of a
        nanometre of penetration, less than the difference step, with dP_c/dh ~ 1e15 Pa/m: its
        secant over the step errs by more than the film's whole stiffness, which the columns
        then lose to cancellation, and the Newton steps in the film's soft direction (a tilt
        about the contact node) become nanometres long and the line search cuts them to
        nothing."""
        self.fresh_jacobians += 1
        J = np.empty((2, 2))
        du = T.JACOBIAN_STEP * self.c
        probe = self.model.probe_start()
        analytic = ev is not None and not self.model.elastic and bool((ev.P_c > 0).any())
        if analytic:
            base = self.contact_part(ev.P_c, crank)
            dPdh = self.model.law.stiffness(ev.P_c)
        for k in range(2):
            xp = x.copy()
            xp[k] += du
            Rp, evp, _ = self.residual(xp, state, crank)
            if analytic:
                dh = self.model.grid.thickness(0.0, *np.eye(2)[k]) - self.model.grid.f      # dh/de_k
                Rp = Rp - (self.contact_part(evp.P_c, crank) - base)
                J[:, k] = (Rp - R) / du + self.contact_part(dPdh * dh, crank)
            else:
                J[:, k] = (Rp - R) / du
            self.model.probe_column(probe, k, du)
        self.model.probe_end(probe)
        return J

    def contact_part(self, P, crank):
        """The contact pressure field ``P`` [Pa]'s part of the normalised residual: linear in
        ``P`` (the contact loads are, and they enter the equations of motion linearly)."""
        cl = self.model.contact_loads(P, crank)
        F = cl.F + cl.F_f * np.tan(crank.phi)
        M = cl.M + cl.M_f
        return -np.array([F / self.F_ref, M / self.M_ref])

    def step(self, crank: Crank, state: StepState):
        """Solve the step ending at ``crank``; return (e, evaluation, loads, StepInfo)."""
        nu, model = self.numerics, self.model
        deg = crank.deg
        solves0 = model.solves
        x = extrapolate(state.e1, state.e2, state.e3, nu.predictor)
        model.begin_step(state)
        opening = model.opening()       # the last evaluation's deformation: what a trial sees

        def admissible(e):
            return float((model.grid.thickness(self.c, e[0], e[1]) + opening).min()) > T.MIN_GAP * self.c

        if not admissible(x):
            x = state.e1.copy()
        try:
            R, ev, loads = self.residual(x, state, crank)
        except ConvergenceError:
            if not model.recover():
                raise
            x = state.e1.copy()
            R, ev, loads = self.residual(x, state, crank)
        # the last step's Jacobian starts this one: the equations change little over a step,
        # and a fresh one costs two more film evaluations
        J, fresh = (self.J if nu.jacobian == "carry" else None), False
        it = 0
        for it in range(1, nu.max_newton + 1):
            if np.max(np.abs(R)) <= nu.newton_tol:
                break
            if J is None:
                J, fresh = self.jacobian(x, R, state, crank, ev), True
            try:
                dx = -np.linalg.solve(J, R)
            except np.linalg.LinAlgError:
                if not fresh:
                    J = None
                    continue
                raise StepError(f"singular Jacobian of the equations of motion at {deg:g} deg", deg,
                                float(np.max(np.abs(R)))) from None
            at_x = model.snapshot()     # the model's state solved at x
            trial = self._line_search(x, R, dx, fresh, admissible, state, crank)
            if trial is None:
                # a carried Jacobian that does not pay: back to x, where the fresh Jacobian's
                # differences and predictions start
                J = None
                model.restore(at_x)
                continue
            lam, xt, Rt, evt, loadst = trial
            s = xt - x
            if lam < 1.0 or (evt.P_c > 0).sum() != (ev.P_c > 0).sum():
                # the contact is stiff (dP/dh ~ 1e15 Pa/m): where it switches, or the step had
                # to be cut, a secant update cannot follow; take a fresh Jacobian
                J, fresh = None, False
            else:
                J = J + np.outer((Rt - R) - J @ s, s) / float(s @ s)      # Broyden update
            x, R, ev, loads = xt, Rt, evt, loadst
        self.J = J
        res = float(np.max(np.abs(R)))
        if res > nu.newton_tol:
            raise StepError(
                f"the equations of motion did not converge at crank angle {deg:g} deg: normalised "
                f"residual {res:.2e} > numerics.newton_tol={nu.newton_tol:g} after {it} Newton "
                "iterations; try a smaller numerics.crank_step, a larger numerics.max_newton, or a "
                "tighter numerics.reynolds_tol", deg, res)
        return x, ev, loads, StepInfo(crank, it, model.solves - solves0, res)

    def _line_search(self, x, R, dx, fresh, admissible, state, crank):
        """Backtrack along ``dx`` to sufficient decrease; return (lam, x, R, evaluation, loads),
        or None where a carried Jacobian's full step fails to cut the residual by
        ``REUSE_DECREASE`` (it is then measured afresh)."""
        r0 = np.max(np.abs(R))
        lam = 1.0
        while True:
            xt = x + lam * dx
            Rt = None
            if admissible(xt):
                try:
                    Rt, evt, loadst = self.residual(xt, state, crank)
                except ConvergenceError:
                    if not self.model.trial_failed():
                        raise
            if not fresh and (Rt is None or np.max(np.abs(Rt)) > T.REUSE_DECREASE * r0):
                return None
            if Rt is not None and (np.max(np.abs(Rt)) < (1.0 - T.ARMIJO * lam) * r0 or lam < T.MIN_STEP):
                return lam, xt, Rt, evt, loadst
            lam *= 0.5
            if lam < T.GIVE_UP_STEP:
                raise StepError(f"line search failed at {crank.deg:g} deg: every trial closed the gap"
                                + (" or left the elastic film unsettled" if self.model.elastic else ""),
                                crank.deg, float(r0))


class Simulation:
    """``Simulation(case, build_progress=True)``: initialise once (the compliance matrices of an
    elastic case too, cached on disk; ``build_progress`` shows a bar), then ``run``."""

    def __init__(self, case, build_progress=True):
        from ..preflight import check

        self.build_progress = build_progress
        self.start = None           # the coarse-grid start of the last run (start_state)
        self.final_state = None     # the state after the last run's last step
        self.result = None          # the CycleResult of the run in progress, or of the last run
        check(case)                     # refuse what cannot fit before allocating any of it
        self.case = case
        nu = case.numerics
        self.grid = SkirtGrid.from_case(case)
        self.piston = RigidPiston.from_case(case)
        e = case.engine
        self.kin = CrankSlider(e.crank_radius, e.rod_length)
        self.gas = GasPressure.from_case(case)
        self.rpm = case.operating.rpm
        self.omega = case.operating.omega
        self.step_deg = nu.crank_step
        self.dt = self.step_deg / (6.0 * self.rpm)
        self.n_steps = int(round(720.0 / self.step_deg))
        self.c = case.skirt.clearance
        self.area = math.pi * e.bore ** 2 / 4.0
        deg = np.arange(0.0, 720.0, 1.0)
        F_ref = max(float(np.max(np.abs(self.gas(deg) - P_ATM))) * self.area, 1.0)
        surf, m = case.surface, case.materials
        amp = surf.waviness_amplitude
        ff = flow_factors.MODELS[surf.flow_factors]
        self.E = contact.composite_modulus(m.skirt_modulus, m.skirt_poisson, m.liner_modulus, m.liner_poisson)
        mu_c = case.friction.contact_mu
        self.mu_p = contact.ploughing_mu(amp, surf.waviness_wavelength) if mu_c == "ploughing" else mu_c
        problem = FilmProblem.build(self.grid.theta.shape + self.grid.y.shape, self.grid.dx, self.grid.dy,
                                    mu=case.lubricant.viscosity,
                                    bc={"x-": "symmetry", "x+": "symmetry", "y-": 0.0, "y+": 0.0},
                                    cavitation=nu.cavitation, fixed=self.grid.relief,
                                    flow_factors=None if amp == 0.0 or ff is flow_factors.Smooth else ff(amp))
        args = (self.grid, problem, contact.Johnson(amp, surf.waviness_wavelength, self.E), self.mu_p,
                self.piston, self.c, case.lubricant.viscosity, self.dt, nu)
        self.elastic = None
        if nu.elastic:
            from ..solid.deformation import Elasticity

            self.elastic = Elasticity.from_case(case, self.grid, progress=build_progress)
            self.model = ElasticSkirt(*args, elasticity=self.elastic)
        else:
            self.model = RigidSkirt(*args)
        self.stepper = Stepper(self.model, self.piston, nu, self.c, self.dt, F_ref, F_ref * self.grid.L)

    @property
    def solves(self) -> int:
        """Film solves so far."""
        return self.model.solves

    def crank(self, deg) -> Crank:
        """The imposed motion and gas load at ``deg``."""
        b = math.radians(deg)
        p_gas = float(self.gas(deg))
        return Crank(deg=deg, s=float(self.kin.s(b)), v=-float(self.kin.s_dot(b, self.omega)),
                     z_ddot=-float(self.kin.s_ddot(b, self.omega)), phi=float(self.kin.phi(b)),
                     p_gas=p_gas, F_G=-(p_gas - P_ATM) * self.area)

    def step(self, deg, state: StepState):
        """Solve the step ending at ``deg`` from ``state``; return (e, evaluation, loads, info)."""
        return self.stepper.step(self.crank(deg), state)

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
                       clearance=self.c, geometry=self.grid.geometry, start=self.start)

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
        self.model.reset()
        self.stepper.J = None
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
                state, failure = self._cycle(cycle, start, result, on_step, progress)
                if failure is None:
                    break
                if plain is None:
                    result.fail(failure)
                    return result
                # a cycle from an extrapolated start can meet a step the plain restart does not
                # (the shifted film and motion history): it is run again from the plain one,
                # and the extrapolation is not tried again in this run
                start, plain, extrapolate = plain, None, False
                self.model.reset()
                self.stepper.J = None
            periodic_err = float(np.max(np.abs(state.e1 - start.e1)) / self.c)
            result.end_cycle(periodic_err)
            if on_cycle is not None:
                on_cycle(cycle, periodic_err, periodic_err <= nu.periodic_tol)
            if periodic_err <= nu.periodic_tol:
                self.final_state = state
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


    def _cycle(self, cycle, state, result, on_step, progress):
        """Run one cycle's steps from ``state``, recording them: (the end state, None), or
        (the state reached, the failure's message) where a step fails."""
        for n in range(1, self.n_steps + 1):
            saved = self.model.snapshot()
            try:
                e, ev, loads, info = self.step(n * self.step_deg, state)
                at = state
            except (StepError, ConvergenceError) as exc:
                if not self.stepper.bdf2 or (state.h2 is None and state.e3 is None):
                    return state, str(exc)      # an Euler step already: nothing else to try
                # a BDF2 step that fails is taken again by backward Euler, from the same state
                # without its older history (the next step is BDF2 again): the Euler step damps
                # what BDF2 carries (the elastic Reynolds-cavitation case at 432 deg, before the
                # coupled solve's retry with a fuller factor; the elastic half-Sommerfeld one at
                # 429 deg fails either way)
                self.model.restore(saved)
                self.stepper.J = None
                at = replace(state, e3=None, h2=None, g2=None)
                try:
                    e, ev, loads, info = self.step(n * self.step_deg, at)
                except (StepError, ConvergenceError):
                    return state, str(exc)
                result.euler_steps.append(float(n * self.step_deg))
            result.record(e, self.stepper.velocity(e, at), ev, loads, info, self.side_force(loads, info.crank))
            if on_step is not None:
                on_step(cycle, n, result.last(), (ev.sol.p, ev.sol.g, ev.P_c))
            state = at.advance(e, ev.h, ev.sol.g, ev.sol.p, *self.model.end_step(at), ev.P_c)
            if progress is not None:
                progress(cycle, n, self.n_steps)
        return state, None

    def start_state(self):
        """``(state, start)``: where the cycles start (``numerics.start_grid``). From rest, with
        ``start`` None; or from the periodic cycle of a coarser grid (the same case on it, run to
        periodicity from rest), interpolated onto this one: the eccentricities as they are, the
        fields (skirt and barrel openings, fill fraction, pressures) bilinearly, the film
        rebuilt from them. A fine grid's cycle costs many coarse ones, and the coarse cycle's
        motion is close to the fine one's (37x21 against 73x41: h_min within 0.02%), so the
        fine cycles start near their periodic state. ``start`` reports the grid, its cycles and
        its time; a start grid that fails to become periodic leaves the run to start from rest."""
        import time

        from ..grid import parse_grid, tensor_interpolation

        nu = self.case.numerics
        nt, ny = self.grid.theta.size, self.grid.y.size
        rest = StepState.at_rest(self.grid.thickness(self.c, 0.0, 0.0))
        if nu.start_grid == "none" or (nu.start_grid == "auto" and nt * ny <= T.START_MAX_NODES):
            return rest, None
        nts, nys = auto_start_grid(nt, ny) if nu.start_grid == "auto" else parse_grid(nu.start_grid)
        if (nts, nys) == (nt, ny):
            return rest, None
        # "auto" recurses: a grid above START_MAX_NODES starts from its own coarser one
        co = self.case.compliance
        if co.fe_grid not in ("auto", "film") and any(a > b for a, b in zip(parse_grid(co.fe_grid), (nts, nys))):
            co = replace(co, fe_grid="auto")    # an FE grid finer than the start grid's film: its own
        case = replace(self.case, numerics=replace(nu, grid_theta=nts, grid_axial=nys,
                                                   start_grid="auto" if nu.start_grid == "auto" else "none"),
                       compliance=co, output=replace(self.case.output, fields=False))
        t0 = time.perf_counter()
        coarse = Simulation(case, build_progress=self.build_progress)
        res = coarse.run()
        info = dict(grid=f"{nts}x{nys}", cycles=int(res.cycle), converged=bool(res.converged),
                    seconds=time.perf_counter() - t0, start=coarse.start)
        if not res.converged:
            return rest, info
        cs = coarse.final_state
        P = tensor_interpolation(coarse.grid.theta, coarse.grid.y, self.grid.theta, self.grid.y)

        def fine(a, lo=None, hi=None):
            if a is None:
                return None
            out = (P @ np.ravel(a)).reshape(nt, ny)
            return np.clip(out, lo, hi) if lo is not None or hi is not None else out

        d_s, d_c = fine(cs.d_s), fine(cs.d_c)
        P_c = np.where(self.grid.relief, 0.0, fine(cs.P_c, 0.0))
        h = self.grid.thickness(self.c, cs.e1[0], cs.e1[1]) + d_s + d_c
        if h.min() <= 0.0:
            return rest, dict(info, converged=False)
        h2 = g2 = None
        if cs.h2 is not None:
            # the film a step earlier, for BDF2: its opening (film less the rigid gap) carried over
            h2 = self.grid.thickness(self.c, *cs.e2) + fine(cs.h2 - coarse.grid.thickness(self.c, *cs.e2))
            g2 = fine(cs.g2, 0.0, 1.0)
            if h2.min() <= 0.0:
                h2 = g2 = None
        state = StepState(cs.e1.copy(), cs.e2.copy(), None if cs.e3 is None else cs.e3.copy(), h,
                          fine(cs.g, 0.0, 1.0), fine(cs.p, 0.0), d_s, fine(cs.d_s2), fine(cs.d_s3), d_c, P_c,
                          h2, g2)
        return state, info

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


def auto_start_grid(nt, ny):
    """The grid ``numerics.start_grid = "auto"`` starts an ``nt x ny`` grid from: every second
    node (``film.skirt.coarsened``, 145x81 -> 73x41) where that grid is above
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

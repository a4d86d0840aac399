"""The engine cycle: piston secondary motion and the skirt film, step by step, until periodic.

Lifecycle (``Simulation``): build once per analysis (grid, piston, kinematics, gas), then
``step`` through crank angles, each step a Newton solve of the equations of motion with
backward differences (e'' = (e_n - 2 e_{n-1} + e_{n-2})/dt^2, squeeze by backward Euler in the
film solver, JFO state g, h carried across steps); cycles repeat until e(720) and e(0) of a
cycle agree to ``numerics.periodic_tol`` of the clearance. ``simulate(case)`` runs it and
returns a :class:`~taichi_lube.results.CycleResult`.

Units SI; crank angles in degrees at the interface (0..720, firing TDC at 360).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from . import contact, flow_factors
from .coupling import AndersonHistory, solve_elastic
from .dynamics import RigidPiston
from .errors import ConvergenceError
from .film import SkirtGrid, film_loads
from .kinematics import CrankSlider
from .loads import P_ATM, GasPressure
from .reynolds import film_linearisation, solve_reynolds
from .results import CycleResult

SERIES = ("e_t", "e_b", "e_t_dot", "e_b_dot", "h_min", "h_min_theta", "h_min_y", "p_max", "F_h",
          "M_h", "F_f", "M_f", "F_c", "M_c", "F_fc", "M_fc", "p_c_max", "contact_nodes", "F_side",
          "F_G", "p_gas", "s", "v", "d_max", "elastic_iters", "newton_iters", "solves", "residual")


# film solves inside the deformation fixed point run this much tighter than numerics.reynolds_tol:
# the fixed point's residual cannot fall below the noise the film solve leaves in p
ELASTIC_REYNOLDS_FACTOR = 0.001
# a Jacobian carried over from the last step is kept while its Newton steps cut the residual by
# at least this factor; otherwise it is measured afresh
REUSE_DECREASE = 0.5
# order of the extrapolation in time that starts each step (e, and the deformation): 3 is
# quadratic (about 17% fewer film solves than linear on the coarse rigid cycle), 2 linear
PREDICTOR = 3
# the coupling's preconditioner: "film" (the film's linearised response, reynolds.film_linearisation)
# or "local" (its local estimate, -3 p/h; the reference path of benchmarks/bench_elastic.py)
PRECONDITIONER = "film"
# BLAS threads while a cycle runs (threadpoolctl): see Simulation.run
BLAS_THREADS = 1


def _extrapolate(x1, x2, x3=None):
    """The next value in time from the last ones (x1 newest): quadratic with x3 (PREDICTOR 3),
    else linear."""
    if PREDICTOR == 3 and x3 is not None:
        return 3.0 * x1 - 3.0 * x2 + x3
    return 2.0 * x1 - x2


@dataclass(frozen=True)
class Loads:
    """Film and contact loads of one state, the contact pressure [Pa] and deformation [m]."""

    film: object
    contact: object
    P_c: np.ndarray
    d: np.ndarray               # d_s + d_c, gap opening (0 for a rigid skirt)
    elastic_iters: int = 0      # film solves of the deformation fixed point


class StepError(RuntimeError):
    """A crank-angle step whose Newton solve did not converge."""

    def __init__(self, message, crank_deg, residual):
        super().__init__(message)
        self.crank_deg = crank_deg
        self.residual = residual


@dataclass
class _State:
    """What a step needs from the last ones (per time step)."""

    e1: np.ndarray      # e at n-1
    e2: np.ndarray      # e at n-2
    h: np.ndarray       # film at n-1 (squeeze)
    g: np.ndarray       # fill fraction at n-1 (JFO mass)
    p: np.ndarray       # warm start
    d_s: np.ndarray     # skirt opening at n-1 [m] (elastic warm start)
    d_c: np.ndarray     # barrel opening at n-1 [m]
    P_c: np.ndarray     # contact pressure at n-1 [Pa] (warm start)


class Simulation:
    """``Simulation(case, build_progress=True)``: build once (the compliance matrices of an
    elastic case too, cached on disk; ``build_progress`` shows a bar), then ``run``."""

    def __init__(self, case, build_progress=True):
        self.case = case
        nu = case.numerics
        self.grid = SkirtGrid.from_case(case)
        self.piston = RigidPiston.from_case(case)
        e = case.engine
        self.kin = CrankSlider(e["crank_radius"], e["rod_length"])
        self.gas = GasPressure.from_case(case)
        self.rpm = case.operating["rpm"]
        self.omega = self.rpm * 2.0 * math.pi / 60.0
        self.step_deg = nu["crank_step"]
        self.dt = self.step_deg / (6.0 * self.rpm)
        self.n_steps = int(round(720.0 / self.step_deg))
        self.c = case.skirt["clearance"]
        self.mu = case.lubricant["viscosity"]
        self.area = math.pi * e["bore"] ** 2 / 4.0
        self.Minv = np.linalg.inv(self.piston.mass_matrix())
        deg = np.arange(0.0, 720.0, 1.0)
        self.F_ref = max(float(np.max(np.abs(self.gas(deg) - P_ATM))) * self.area, 1.0)
        self.M_ref = self.F_ref * self.grid.L
        self.bc = {"x-": "symmetry", "x+": "symmetry", "y-": 0.0, "y+": 0.0}
        amp = case.surface["waviness_amplitude"]
        model = flow_factors.MODELS[case.surface["flow_factors"]]
        self.flow_factors = None if amp == 0.0 or model is flow_factors.Smooth else model(amp)
        self.amplitude = amp
        self.wavelength = case.surface["waviness_wavelength"]
        m = case.materials
        self.E = contact.composite_modulus(m["skirt_modulus"], m["skirt_poisson"], m["liner_modulus"],
                                           m["liner_poisson"])
        mu_c = case.friction["contact_mu"]
        self.mu_p = contact.ploughing_mu(amp, self.wavelength) if mu_c == "ploughing" else mu_c
        self.law = contact.Johnson(amp, self.wavelength, self.E)
        self.solves = 0
        self.elastic = None
        if nu["elastic"]:
            from .deformation import Elasticity

            self.elastic = Elasticity.from_case(case, self.grid, progress=build_progress)
        self._warm = None       # (d_s, d_c, p, g) of the last elastic evaluation
        self._history = AndersonHistory()
        self._sens = None       # d(d_s)/de (n, 2) from the last Jacobian's differences
        self._base = None       # (e, d_s) of the last elastic evaluation
        self._J = None          # the last step's Jacobian of the equations of motion
        self._e3 = None         # e three steps back (run() sets it): the quadratic predictor
        self._d2 = None         # d_s two and three steps back (run() sets them): the
        self._d3 = None         # deformation's predictor
        self._step_start = False

    # ---------------------------------------------------------------- one film state
    def _film_args(self, state: _State, v_liner):
        """The film problem of a step (all but h): solve_reynolds' and film_linearisation's."""
        return dict(mu=self.mu, U=(0.0, v_liner), bc=self.bc, cavitation=self.case.numerics["cavitation"],
                    fixed=self.grid.relief, dt=self.dt, h_old=state.h, g_old=state.g,
                    flow_factors=self.flow_factors)

    def _solve_film(self, h, state: _State, v_liner, p0, g0, tol):
        """One transient film solve at the film ``h`` [m], warm-started from ``p0``, ``g0``."""
        sol = solve_reynolds(h, self.grid.dx, self.grid.dy, p0=p0, g0=g0, tol=tol,
                             **self._film_args(state, v_liner))
        self.solves += 1
        return sol

    def _film(self, e, state: _State, v_liner):
        h = self.grid.thickness(self.c, e[0], e[1])
        return h, self._solve_film(h, state, v_liner, state.p, state.g, self.case.numerics["reynolds_tol"])

    def _elastic_film(self, e, state, v_liner, deg):
        """The film, contact and deformation at ``e``, solved together (coupling.py)."""
        nu = self.case.numerics
        h0 = self.grid.thickness(self.c, e[0], e[1])
        warm = self._warm or (state.d_s, state.d_c, state.P_c, state.p, state.g)
        cur = {"p": warm[3], "g": warm[4]}
        d_s0 = warm[0]
        base = self._base
        if self._d2 is not None and self._step_start:
            # a step's first evaluation: the deformation moves with time too (the film's speed
            # and squeeze), so extrapolate the last steps' in time, as the predictor does e
            d3, e3 = (self._d3, self._e3) if self._d3 is not None else (None, None)
            base = (_extrapolate(state.e1, state.e2, e3), _extrapolate(state.d_s, self._d2, d3))
        if self._sens is not None and base is not None:
            # the deformation follows the piston: predict it from the last solved position
            # with the sensitivity d(d_s)/de (finite differences, then secant updates)
            d_s0 = base[1] + (self._sens @ (np.asarray(e) - base[0])).reshape(d_s0.shape)
        self._step_start = False

        def film(h):
            sol = self._solve_film(h, state, v_liner, cur["p"], cur["g"], ELASTIC_REYNOLDS_FACTOR * nu["reynolds_tol"])
            cur["p"], cur["g"] = sol.p, sol.g
            return sol

        def sensitivity(h, sol):
            return film_linearisation(sol, h, self.grid.dx, self.grid.dy, **self._film_args(state, v_liner))

        es = solve_elastic(h0, film, self.law, self.elastic, d_s0, warm[2], ~self.grid.relief,
                           tol=nu["elastic_tol"] * self.c,
                           relax=nu["elastic_relax"], max_iter=nu["max_elastic"], history=self._history,
                           where=f" at {deg:g} deg",
                           sensitivity=sensitivity if PRECONDITIONER == "film" else None)
        self._warm = (es.d_s, es.d_c, es.P_c, es.sol.p, es.sol.g)
        e = np.array(e, float)
        if self._base is not None:
            # secant (Broyden) update of d(d_s)/de from the last two evaluations, so the
            # prediction stays informed between the Jacobian's finite differences
            de = e - self._base[0]
            if float(de @ de) > 0.0:
                sens = np.zeros((es.d_s.size, 2)) if self._sens is None else self._sens
                dd = (es.d_s - self._base[1]).ravel()
                self._sens = sens + np.outer(dd - sens @ de, de) / float(de @ de)
        self._base = (e, es.d_s)
        return es

    def _residual(self, e, state, kin):
        pis = self.piston
        if self.elastic is None:
            h, sol = self._film(e, state, kin["v"])
            P_c = self.law.pressure(np.where(self.grid.relief, np.inf, h))
            d, n_el = np.zeros_like(h), 0
        else:
            es = self._elastic_film(e, state, kin["v"], kin["deg"])
            h, sol, P_c, d, n_el = es.h, es.sol, es.P_c, es.d_s + es.d_c, es.iterations
        film = film_loads(self.grid, sol.p, sol.g, h, self.mu, kin["v"], pis.a, pis.C_p)
        con = contact.contact_loads(self.grid, P_c, kin["v"], self.mu_p, pis.a, pis.C_p)
        e_ddot = (e - 2.0 * state.e1 + state.e2) / self.dt ** 2
        rhs = pis.applied(film.F + con.F, film.M + con.M, film.F_f + con.F_f, film.M_f + con.M_f,
                          kin["F_G"], kin["z_ddot"], kin["phi"])
        r = pis.mass_matrix() @ e_ddot - rhs
        return np.array([r[0] / self.F_ref, r[1] / self.M_ref]), h, sol, Loads(film, con, P_c, d, n_el)

    def kinematics(self, deg):
        b = math.radians(deg)
        p_gas = float(self.gas(deg))
        return dict(deg=deg, s=float(self.kin.s(b)), v=-float(self.kin.s_dot(b, self.omega)),
                    z_ddot=-float(self.kin.s_ddot(b, self.omega)), phi=float(self.kin.phi(b)),
                    p_gas=p_gas, F_G=-(p_gas - P_ATM) * self.area)

    def _jacobian(self, x, R, state, kin):
        """Forward-difference Jacobian of the normalised residual [1/m]."""
        J = np.empty((2, 2))
        du = 1e-5 * self.c
        base = self._base
        sens = np.zeros((base[1].size, 2)) if base is not None else None
        for k in range(2):
            xp = x.copy()
            xp[k] += du
            J[:, k] = (self._residual(xp, state, kin)[0] - R) / du
            if sens is not None:
                sens[:, k] = (self._base[1] - base[1]).ravel() / du
                self._base = base
        if sens is not None:
            self._sens = sens
        return J

    # ---------------------------------------------------------------- one step
    def step(self, deg, state: _State):
        """Solve the crank-angle step ending at ``deg``; return (e, h, sol, loads, info)."""
        nu = self.case.numerics
        kin = self.kinematics(deg)
        c = self.c
        x = _extrapolate(state.e1, state.e2, self._e3)     # predictor
        self._step_start = True
        solves0 = self.solves

        # the deformation of the last evaluation opens (or closes) the gap a trial position sees
        d = 0.0 if self._warm is None else self._warm[0] + self._warm[1]

        def admissible(e):
            return float((self.grid.thickness(c, e[0], e[1]) + d).min()) > 1e-3 * c

        if not admissible(x):
            x = state.e1.copy()
        try:
            R, h, sol, loads = self._residual(x, state, kin)
        except ConvergenceError:
            if self.elastic is None:
                raise
            # the predictor can ask the elastic film for a state it cannot reach; start over
            # from the last converged position
            self._warm = None
            self._history.clear()
            x = state.e1.copy()
            R, h, sol, loads = self._residual(x, state, kin)
        # the last step's Jacobian (Broyden-updated) starts this one: the equations change
        # little over a crank-angle step, and a fresh one costs two more film evaluations
        J, fresh = (self._J if nu["jacobian"] == "carry" else None), False
        it = 0
        for it in range(1, nu["max_newton"] + 1):
            if np.max(np.abs(R)) <= nu["newton_tol"]:
                break
            if J is None:
                J, fresh = self._jacobian(x, R, state, kin), True
            try:
                dx = -np.linalg.solve(J, R)
            except np.linalg.LinAlgError:
                if not fresh:
                    J = None
                    continue
                raise StepError(f"singular Jacobian of the equations of motion at {deg:g} deg", deg,
                                float(np.max(np.abs(R)))) from None
            lam = 1.0
            at_x = (self._warm, self._base, self._sens)   # the elastic state solved at x
            while True:
                xt = x + lam * dx
                Rt = None
                if admissible(xt):
                    try:
                        Rt, ht, solt, loadst = self._residual(xt, state, kin)
                    except ConvergenceError:
                        if self.elastic is None:
                            raise
                        # a trial the elastic film cannot settle is too far: shorten the step
                        self._history.clear()
                rejected = not fresh and (Rt is None
                                          or np.max(np.abs(Rt)) > REUSE_DECREASE * np.max(np.abs(R)))
                if rejected:
                    break           # a carried-over Jacobian that does not pay: measure a fresh one
                if Rt is not None and (np.max(np.abs(Rt)) < (1.0 - 1e-4 * lam) * np.max(np.abs(R))
                                       or lam < 1.0 / 64):
                    break
                lam *= 0.5
                if lam < 1.0 / 1024:
                    raise StepError(f"line search failed at {deg:g} deg: every trial closed the gap"
                                    + (" or left the elastic film unsettled" if self.elastic else ""),
                                    deg, float(np.max(np.abs(R))))
            if rejected:
                # back to x: the fresh Jacobian's differences and predictions start from there
                J = None
                self._warm, self._base, self._sens = at_x
                continue
            s = xt - x
            switched = (loadst.P_c > 0).sum() != (loads.P_c > 0).sum()
            if lam < 1.0 or switched:
                # the contact is stiff (dP/dh ~ 1e15 Pa/m): where it switches, or the step had
                # to be cut, a secant update cannot follow; take a fresh Jacobian
                J, fresh = None, False
            else:
                J = J + np.outer((Rt - R) - J @ s, s) / float(s @ s)      # Broyden update
            x, R, h, sol, loads = xt, Rt, ht, solt, loadst
        self._J = J
        res = float(np.max(np.abs(R)))
        if res > nu["newton_tol"]:
            raise StepError(
                f"the equations of motion did not converge at crank angle {deg:g} deg: normalised "
                f"residual {res:.2e} > numerics.newton_tol={nu['newton_tol']:g} after {it} Newton "
                "iterations; try a smaller numerics.crank_step, a larger numerics.max_newton, or a "
                "tighter numerics.reynolds_tol", deg, res)
        info = dict(kin=kin, newton_iters=it, solves=self.solves - solves0, residual=res)
        return x, h, sol, loads, info

    # ---------------------------------------------------------------- the cycles
    def run(self, progress=None) -> CycleResult:
        # the coupling's dense algebra is small (n ~ 800): threaded BLAS gains nothing on it and
        # its spinning threads slowed each elastic step 1.7-fold on 2 cores (README, performance)
        with threadpool_limits(limits=BLAS_THREADS, user_api="blas"):
            return self._run(progress)

    def _run(self, progress) -> CycleResult:
        nu = self.case.numerics
        nt, ny = self.grid.theta.size, self.grid.y.size
        zero = np.zeros(2)
        h0 = self.grid.thickness(self.c, 0.0, 0.0)
        z = np.zeros((nt, ny))
        state = _State(zero.copy(), zero.copy(), h0, np.ones((nt, ny)), z, z, z, z)
        self._warm = self._sens = self._base = self._J = self._e3 = self._d2 = self._d3 = None
        result = CycleResult(self, SERIES)
        e_start = zero.copy()
        periodic_err = float("nan")
        for cycle in range(1, nu["max_cycles"] + 1):
            result.begin_cycle(cycle)
            for n in range(1, self.n_steps + 1):
                deg = n * self.step_deg
                try:
                    e, h, sol, loads, info = self.step(deg, state)
                except (StepError, ConvergenceError) as exc:
                    result.fail(str(exc))
                    return result
                edot = (e - state.e1) / self.dt
                result.record(deg, e, edot, h, sol, loads, info)
                ds, dc = self._warm[:2] if self._warm is not None else (state.d_s, state.d_c)
                self._e3, self._d3, self._d2 = state.e2, self._d2, state.d_s
                state = _State(e, state.e1, h, sol.g, sol.p, ds, dc, loads.P_c)
                if progress is not None:
                    progress(cycle, n, self.n_steps)
            periodic_err = float(np.max(np.abs(state.e1 - e_start)) / self.c)
            result.end_cycle(periodic_err)
            if periodic_err <= nu["periodic_tol"]:
                result.finish(converged=True)
                return result
            e_start = state.e1.copy()
        result.finish(converged=False, message=(
            f"not periodic after numerics.max_cycles={nu['max_cycles']} cycles: |e(720) - e(0)| = "
            f"{periodic_err:.3g} of the clearance > numerics.periodic_tol={nu['periodic_tol']:g}; "
            "raise max_cycles"))
        return result


def simulate(case, progress=None, build_progress=True) -> CycleResult:
    """Run the engine cycle of ``case`` (from :func:`taichi_lube.load_config`) until periodic."""
    return Simulation(case, build_progress=build_progress).run(progress=progress)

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

from . import contact, flow_factors
from .dynamics import RigidPiston
from .errors import ConvergenceError
from .film import SkirtGrid, film_loads
from .kinematics import CrankSlider
from .loads import P_ATM, GasPressure
from .reynolds import solve_reynolds
from .results import CycleResult

SERIES = ("e_t", "e_b", "e_t_dot", "e_b_dot", "h_min", "h_min_theta", "h_min_y", "p_max", "F_h",
          "M_h", "F_f", "M_f", "F_c", "M_c", "F_fc", "M_fc", "p_c_max", "contact_nodes", "F_side",
          "F_G", "p_gas", "s", "v", "newton_iters", "solves", "residual")


@dataclass(frozen=True)
class Loads:
    """Film and contact loads of one state, and the contact pressure field [Pa]."""

    film: object
    contact: object
    P_c: np.ndarray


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


class Simulation:
    def __init__(self, case):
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
        self.solves = 0

    # ---------------------------------------------------------------- one film state
    def _film(self, e, state: _State, v_liner):
        h = self.grid.thickness(self.c, e[0], e[1])
        nu = self.case.numerics
        sol = solve_reynolds(h, self.grid.dx, self.grid.dy, mu=self.mu, U=(0.0, v_liner), bc=self.bc,
                             cavitation=nu["cavitation"], fixed=self.grid.relief, dt=self.dt,
                             h_old=state.h, g_old=state.g, p0=state.p, g0=state.g,
                             tol=nu["reynolds_tol"], flow_factors=self.flow_factors)
        self.solves += 1
        return h, sol

    def _residual(self, e, state, kin):
        h, sol = self._film(e, state, kin["v"])
        pis = self.piston
        film = film_loads(self.grid, sol.p, sol.g, h, self.mu, kin["v"], pis.a, pis.C_p)
        pc = contact.johnson_pressure(np.where(self.grid.relief, np.inf, h), self.amplitude,
                                      self.wavelength, self.E)
        con = contact.contact_loads(self.grid, pc.P, kin["v"], self.mu_p, pis.a, pis.C_p)
        e_ddot = (e - 2.0 * state.e1 + state.e2) / self.dt ** 2
        rhs = pis.applied(film.F + con.F, film.M + con.M, film.F_f + con.F_f, film.M_f + con.M_f,
                          kin["F_G"], kin["z_ddot"], kin["phi"])
        r = pis.mass_matrix() @ e_ddot - rhs
        return np.array([r[0] / self.F_ref, r[1] / self.M_ref]), h, sol, Loads(film, con, pc.P)

    def kinematics(self, deg):
        b = math.radians(deg)
        p_gas = float(self.gas(deg))
        return dict(s=float(self.kin.s(b)), v=-float(self.kin.s_dot(b, self.omega)),
                    z_ddot=-float(self.kin.s_ddot(b, self.omega)), phi=float(self.kin.phi(b)),
                    p_gas=p_gas, F_G=-(p_gas - P_ATM) * self.area)

    def _jacobian(self, x, R, state, kin):
        """Forward-difference Jacobian of the normalised residual [1/m]."""
        J = np.empty((2, 2))
        du = 1e-5 * self.c
        for k in range(2):
            xp = x.copy()
            xp[k] += du
            J[:, k] = (self._residual(xp, state, kin)[0] - R) / du
        return J

    # ---------------------------------------------------------------- one step
    def step(self, deg, state: _State):
        """Solve the crank-angle step ending at ``deg``; return (e, h, sol, loads, info)."""
        nu = self.case.numerics
        kin = self.kinematics(deg)
        c = self.c
        x = 2.0 * state.e1 - state.e2                      # predictor
        solves0 = self.solves

        def admissible(e):
            return float(self.grid.thickness(c, e[0], e[1]).min()) > 1e-3 * c

        if not admissible(x):
            x = state.e1.copy()
        R, h, sol, loads = self._residual(x, state, kin)
        J = None
        it = 0
        for it in range(1, nu["max_newton"] + 1):
            if np.max(np.abs(R)) <= nu["newton_tol"]:
                break
            if J is None:
                J = self._jacobian(x, R, state, kin)
            try:
                dx = -np.linalg.solve(J, R)
            except np.linalg.LinAlgError:
                raise StepError(f"singular Jacobian of the equations of motion at {deg:g} deg", deg,
                                float(np.max(np.abs(R)))) from None
            lam = 1.0
            while True:
                xt = x + lam * dx
                if admissible(xt):
                    Rt, ht, solt, loadst = self._residual(xt, state, kin)
                    if np.max(np.abs(Rt)) < (1.0 - 1e-4 * lam) * np.max(np.abs(R)) or lam < 1.0 / 64:
                        break
                lam *= 0.5
                if lam < 1.0 / 1024:
                    raise StepError(f"line search failed at {deg:g} deg: every trial closed the gap",
                                    deg, float(np.max(np.abs(R))))
            s = xt - x
            switched = (loadst.P_c > 0).sum() != (loads.P_c > 0).sum()
            if lam < 1.0 or switched:
                # the contact is stiff (dP/dh ~ 1e15 Pa/m): where it switches, or the step had
                # to be cut, a secant update cannot follow; take a fresh Jacobian
                J = None
            else:
                J = J + np.outer((Rt - R) - J @ s, s) / float(s @ s)      # Broyden update
            x, R, h, sol, loads = xt, Rt, ht, solt, loadst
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
        nu = self.case.numerics
        nt, ny = self.grid.theta.size, self.grid.y.size
        zero = np.zeros(2)
        h0 = self.grid.thickness(self.c, 0.0, 0.0)
        state = _State(zero.copy(), zero.copy(), h0, np.ones((nt, ny)), np.zeros((nt, ny)))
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
                state = _State(e, state.e1, h, sol.g, sol.p)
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


def simulate(case, progress=None) -> CycleResult:
    """Run the engine cycle of ``case`` (from :func:`taichi_lube.load_config`) until periodic."""
    return Simulation(case).run(progress=progress)

"""What a run fixes once, built from the case: the grid, the piston and its drive, the film
problem, the contact law, the elasticity (:class:`RunSetup`), and the time scheme
(:class:`TimeScheme`), the one place where the steps' time discretisation is written.

Units SI; crank angles in degrees at the interface (0..720, firing TDC at 360).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..film import FilmProblem, Transient, flow_factors
from ..film.problem import Edges, Periodic, Pressure, Symmetry
from ..film.skirt import SkirtGrid
from ..film.viscosity import film_thinning, film_viscosity
from ..solid import contact
from .dynamics import RigidPiston
from .gas import P_ATM, GasPressure
from .kinematics import CrankSlider
from .state import Crank, StepState


@dataclass(frozen=True)
class TimeScheme:
    """The time discretisation of a step (``numerics.time_scheme``; docs/model.md s. 7): BDF2
    by default, once the history it needs is known (the first steps from rest are backward
    Euler), and backward Euler as the option and as the retake of a failed BDF2 step. The
    motion's acceleration and velocity and the film's squeeze term (``transient``) are taken
    to the same order here."""

    dt: float               # crank step [s]
    bdf2: bool

    def acceleration(self, e, state: StepState):
        """e'' [m/s^2] at the step's end ``e``: the second backward difference, or under BDF2
        (once three steps are known) the second-order one-sided ``(2 e - 5 e1 + 4 e2 -
        e3)/dt^2``, whose roots for e'' = 0 (1, 1, 1/2) keep it stable."""
        if self.bdf2 and state.e3 is not None:
            return (2.0 * e - 5.0 * state.e1 + 4.0 * state.e2 - state.e3) / self.dt ** 2
        return (e - 2.0 * state.e1 + state.e2) / self.dt ** 2

    def velocity(self, e, state: StepState):
        """e' [m/s] at the step's end, of the same order as the film's squeeze term."""
        if self.bdf2:
            return (3.0 * e - 4.0 * state.e1 + state.e2) / (2.0 * self.dt)
        return (e - state.e1) / self.dt

    def transient(self, state: StepState) -> Transient:
        """The squeeze term's history: the last film, and under BDF2 the one before it (once
        known)."""
        if self.bdf2 and state.h2 is not None:
            return Transient(self.dt, state.h, state.g, state.h2, state.g2)
        return Transient(self.dt, state.h, state.g)

    def retake(self, state: StepState) -> StepState | None:
        """The state a failed BDF2 step is taken again from, by backward Euler: the same state
        without its older history (the next step is BDF2 again; Euler damps what BDF2 carries).
        None where the step was Euler already: nothing else to try."""
        if not self.bdf2 or (state.h2 is None and state.e3 is None):
            return None
        return replace(state, e3=None, h2=None, g2=None)


@dataclass(frozen=True)
class RunSetup:
    """Everything fixed for one analysis of a case: built once (``from_case``), read by the
    skirt model, the stepper and the recorder, never changed."""

    case: object                    # the validated Case
    grid: SkirtGrid
    piston: RigidPiston
    kin: CrankSlider
    gas: GasPressure
    problem: FilmProblem            # the skirt's film problem
    law: contact.Johnson            # the asperity contact
    E: float                        # composite modulus [Pa]
    mu_p: float                     # contact friction coefficient
    elasticity: object | None       # solid.deformation.Elasticity, None for a rigid skirt
    scheme: TimeScheme
    step_deg: float                 # crank step [deg]
    n_steps: int                    # steps per cycle
    clearance: float                # [m]
    area: float                     # crown area [m^2]
    F_ref: float                    # the residual's force scale [N]: the largest gas force
    M_ref: float                    # its moment scale [N m]: F_ref times the skirt length

    @classmethod
    def from_case(cls, case, build_progress=True) -> "RunSetup":
        """The setup of ``case`` (the compliance matrices of an elastic case too, cached on
        disk; ``build_progress`` shows a bar while they are built)."""
        nu, e, surf, m = case.numerics, case.engine, case.surface, case.materials
        grid = SkirtGrid.from_case(case)
        gas = GasPressure.from_case(case)
        area = math.pi * e.bore ** 2 / 4.0
        F_ref = max(float(np.max(np.abs(gas(np.arange(0.0, 720.0, 1.0)) - P_ATM))) * area, 1.0)
        amp = surf.waviness_amplitude
        E = contact.composite_modulus(m.skirt_modulus, m.skirt_poisson, m.liner_modulus, m.liner_poisson)
        mu_c = case.friction.contact_mu
        problem = FilmProblem.build(grid.theta.shape + grid.y.shape, grid.dx, grid.dy, mu=film_viscosity(case, grid),
                                    alpha=case.lubricant.pressure_viscosity, thinning=film_thinning(case),
                                    y_nodes=grid.y if grid.graded else None,
                                    x_nodes=grid.R * grid.theta if grid.graded_theta else None,
                                    bc=Edges(*(2 * (Periodic() if grid.full else Symmetry(),)), Pressure(0.0),
                                             Pressure(0.0)),
                                    cavitation=nu.cavitation, fixed=grid.held, face_thickness=nu.face_thickness,
                                    flow_factors=flow_factors.model_of(surf.flow_factors, amp, surf.roughness))
        elasticity = None
        if nu.elastic:
            from ..solid.deformation import Elasticity

            elasticity = Elasticity.from_case(case, grid, progress=build_progress)
        step_deg = nu.crank_step
        return cls(case=case, grid=grid, piston=RigidPiston.from_case(case),
                   kin=CrankSlider(e.crank_radius, e.rod_length), gas=gas, problem=problem,
                   law=contact.contact_law(surf.contact_law, amp, surf.waviness_wavelength, E, surf.roughness,
                                           surf.asperity_density, surf.asperity_radius), E=E,
                   mu_p=contact.ploughing_mu(amp, surf.waviness_wavelength) if mu_c == "ploughing" else mu_c,
                   elasticity=elasticity,
                   scheme=TimeScheme(dt=step_deg / (6.0 * case.operating.rpm), bdf2=nu.time_scheme == "bdf2"),
                   step_deg=step_deg, n_steps=int(round(720.0 / step_deg)), clearance=case.skirt.clearance,
                   area=area, F_ref=F_ref, M_ref=F_ref * grid.L)

    @property
    def dt(self) -> float:
        return self.scheme.dt

    def crank(self, deg) -> Crank:
        """The imposed motion and gas load at ``deg``."""
        b = math.radians(deg)
        omega = self.case.operating.omega
        p_gas = float(self.gas(deg))
        return Crank(deg=deg, s=float(self.kin.s(b)), v=-float(self.kin.s_dot(b, omega)),
                     z_ddot=-float(self.kin.s_ddot(b, omega)), phi=float(self.kin.phi(b)),
                     p_gas=p_gas, F_G=-(p_gas - P_ATM) * self.area)

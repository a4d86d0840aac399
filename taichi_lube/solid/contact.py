"""Wavy asperity contact (Johnson; paper eqs. 9-11, docs/model.md section 4) and ploughing friction.

Where the local film ``h`` [m] falls below the waviness amplitude ``Omega`` [m], the approach
``delta = (Omega - h)/Omega`` in (0, 1] carries a contact pressure ``P_c`` [Pa] solving

    u (-k1 ln(u lambda/(4 Omega)) + k2) = delta,   u = P_c/E,  k1 = 0.635, k2 = 1.0556

with ``E`` the composite modulus ``2/((1 - nu1^2)/E1 + (1 - nu2^2)/E2)`` [Pa] and ``lambda`` the
waviness wavelength [m]. The left side rises from 0 at u = 0 to its maximum ``k1 u_max`` at
``u_max = (4 Omega/lambda) exp((k2 - k1)/k1)``. This is the physical branch: it is solved there
by Newton-Raphson, kept inside a bisection bracket. An approach beyond ``k1 u_max`` (the
waves flattened completely) holds ``P_c`` at ``E u_max``, and ``saturated`` counts those nodes.

Ploughing (Bowden-Tabor): ``mu_p = 2 Omega/lambda`` by default (the paper's mean maximum), or a
measured coefficient (``friction.contact_mu``, e.g. from the tribometer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import tolerances as T

K1 = 0.635
K2 = 1.0556


def composite_modulus(E1, nu1, E2, nu2) -> float:
    """E = 2 / ((1 - nu1^2)/E1 + (1 - nu2^2)/E2) [Pa]."""
    return 2.0 / ((1.0 - nu1 ** 2) / E1 + (1.0 - nu2 ** 2) / E2)


def ploughing_mu(amplitude, wavelength) -> float:
    """Bowden-Tabor ploughing coefficient 2 Omega/lambda at the mean maximum."""
    return 2.0 * amplitude / wavelength


def eq10(u, delta, amplitude, wavelength):
    """Residual of eq. 10 for u = P_c/E."""
    u = np.asarray(u, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        val = u * (-K1 * np.log(u * wavelength / (4.0 * amplitude)) + K2)
    return np.where(u > 0, val, 0.0) - delta


def u_max(amplitude, wavelength) -> float:
    return 4.0 * amplitude / wavelength * math.exp((K2 - K1) / K1)


@dataclass(frozen=True)
class ContactPressure:
    P: np.ndarray          # [Pa], 0 where h >= Omega
    saturated: int         # nodes whose approach exceeded the model's range
    iterations: int


def johnson_pressure(h, amplitude, wavelength, E, tol=None, max_iter=None) -> ContactPressure:
    """Contact pressure field [Pa] for film thickness ``h`` [m] (any shape)."""
    tol = T.JOHNSON_TOL if tol is None else tol
    max_iter = T.JOHNSON_MAX_ITER if max_iter is None else max_iter
    h = np.asarray(h, float)
    P = np.zeros_like(h)
    if amplitude <= 0.0:
        return ContactPressure(P, 0, 0)
    delta = (amplitude - h) / amplitude
    on = delta > 0.0
    if not on.any():
        return ContactPressure(P, 0, 0)
    d = np.minimum(delta[on], 1.0)
    c = wavelength / (4.0 * amplitude)
    um = u_max(amplitude, wavelength)
    fmax = K1 * um
    sat = d >= fmax
    d_solve = np.where(sat, 0.5 * fmax, d)
    lo = np.zeros_like(d_solve)
    hi = np.full_like(d_solve, um)
    # start from the fixed point u = delta/(k2 - k1 ln(u c)) of small approaches
    u = np.clip(d_solve / K2, 1e-300, um)
    for _ in range(3):
        u = np.clip(d_solve / (K2 - K1 * np.log(u * c)), 1e-300, um)
    it = 0
    for it in range(1, max_iter + 1):
        f = u * (-K1 * np.log(u * c) + K2) - d_solve
        lo = np.where(f < 0, u, lo)
        hi = np.where(f > 0, u, hi)
        fp = -K1 * np.log(u * c) + K2 - K1
        step = np.where(fp > 0, f / np.where(fp > 0, fp, 1.0), np.inf)
        un = u - step
        bad = ~((un > lo) & (un < hi))
        un = np.where(bad, 0.5 * (lo + hi), un)       # bisect when Newton leaves the bracket
        done = np.abs(un - u) <= tol * un
        u = un
        if done.all():
            break
    u = np.where(sat, um, u)
    P[on] = E * u
    return ContactPressure(P, int(sat.sum()), it)


@dataclass(frozen=True)
class ContactLoads:
    """Loads of the asperity contact on the piston [N, N m] (frames as in film/skirt.py)."""

    F: float        # lateral, + toward anti-thrust
    M: float        # about the pin axis
    F_f: float      # axial friction, + up
    M_f: float      # moment of the friction about the pin axis
    N: float        # total normal contact load


def contact_loads(grid, P, v, mu_c, a, pin_offset) -> ContactLoads:
    """Normal and friction loads of a contact-pressure field ``P`` on the skirt grid.

    Friction opposes the piston's sliding: axial ``-sign(v) mu P dA`` with ``v`` the piston's
    upward speed (equal to the barrel's speed along +y in the piston frame); ``mu_c`` the
    contact friction coefficient.
    """
    A = 2.0 * grid.area * ~grid.relief
    cos = np.cos(grid.theta)[:, None]
    dN = A * P
    F = float(np.sum(dN * cos))
    M = float(np.sum(dN * cos * (grid.y - a)[None, :]))
    dFz = -np.sign(v) * mu_c * dN
    return ContactLoads(F, M, float(np.sum(dFz)), float(np.sum(dFz * (-grid.R * cos - pin_offset))),
                        float(np.sum(dN)))


@dataclass(frozen=True)
class Johnson:
    """Johnson's wavy-contact law of one surface: ``P_c(h)`` and its inverse ``delta(P_c)``."""

    amplitude: float        # Omega [m]
    wavelength: float       # lambda [m]
    E: float                # composite modulus [Pa]

    @property
    def P_max(self) -> float:
        """Pressure [Pa] at which the waves are flattened (the end of the physical branch)."""
        return self.E * u_max(self.amplitude, self.wavelength)

    def pressure(self, h):
        return johnson_pressure(h, self.amplitude, self.wavelength, self.E).P

    def approach(self, P):
        """(delta, d delta/dP [1/Pa]) at contact pressures ``P`` >= 0: the explicit side of eq. 10."""
        u = np.maximum(np.asarray(P, float), 1.0) / self.E     # 1 Pa floor: d delta/du ~ -ln u
        lg = np.log(u * self.wavelength / (4.0 * self.amplitude))
        delta = np.where(np.asarray(P) > 0, u * (K2 - K1 * lg), 0.0)
        return delta, (K2 - K1 - K1 * lg) / self.E

    def stiffness(self, P):
        """dP_c/dh [Pa/m] at contact pressures ``P``: ``-1/(Omega d delta/dP)``; 0 where there
        is no contact, and where the waves are flattened (``P`` held at ``P_max``)."""
        P = np.asarray(P, float)
        _, ddelta_dP = self.approach(P)
        on = (P > 0.0) & (P < (1.0 - 1e-9) * self.P_max) & (ddelta_dP > 0.0)
        return np.where(on, -1.0 / (self.amplitude * np.where(on, ddelta_dP, 1.0)), 0.0)

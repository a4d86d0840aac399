"""Loads on the piston over the cycle: cylinder gas pressure and axial inertia.

Crank angle ``deg`` in degrees, 0..720, 0 = TDC at the start of intake, firing TDC at 360.
Pressures are absolute [Pa]; the gas force on the crown is ``F_G = -(p - p_atm) A`` [N]
(axial, + up, so a pressurised cylinder pushes the piston down), with the crankcase at
``p_atm = 1 bar``.

Built-in gas model: a single-zone closed cycle from intake valve closing (IVC) to exhaust
valve opening (EVO),

    dp/dbeta = ((gamma - 1) dQ/dbeta - gamma p dV/dbeta) / V,

with heat release Q by a double Wiebe function (premixed + diffusion),
``W(x) = 1 - exp(-a x^(m+1))``, ``x = (beta - start)/duration``. Outside the closed cycle the
pressure relaxes from its EVO value to the intake pressure (blowdown, 15 deg time constant),
so the trace is periodic over 720 deg. No wall heat transfer: the heat release is the net one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import CrankSlider

P_ATM = 1.0e5
BLOWDOWN_DEG = 15.0


def wiebe(deg, start, duration, m, a):
    x = np.clip((np.asarray(deg, float) - start) / duration, 0.0, None)
    return 1.0 - np.exp(-a * x ** (m + 1.0))


@dataclass(frozen=True)
class GasPressure:
    """Cylinder pressure p(deg) [Pa], periodic over 720 deg, from a table."""

    deg: np.ndarray
    p: np.ndarray

    def __call__(self, deg):
        return np.interp(np.mod(deg, 720.0), self.deg, self.p, period=720.0)

    @classmethod
    def from_case(cls, case) -> "GasPressure":
        if case.gas_table is not None:
            return cls(*case.gas_table)
        return cls(*wiebe_trace(case))


def wiebe_trace(case, step_deg=0.1):
    """(deg, p) of the built-in single-zone double-Wiebe model on a fine grid."""
    e, c = case.engine, case.combustion
    ks = CrankSlider(e.crank_radius, e.rod_length)
    area = np.pi * e.bore ** 2 / 4.0
    vd = area * e.stroke
    vc = vd / (e.compression_ratio - 1.0)
    deg = np.arange(0.0, 720.0, step_deg)
    V = lambda d: vc + area * ks.s(np.radians(d))  # noqa: E731
    Q = lambda d: c.heat_release * (  # noqa: E731
        c.premixed_fraction * wiebe(d, c.start, c.premixed_duration, c.premixed_shape, c.wiebe_a)
        + (1 - c.premixed_fraction) * wiebe(d, c.start, c.diffusion_duration, c.diffusion_shape, c.wiebe_a))
    g = c.gamma

    def dp(d, p):
        h = 1e-3
        dV = (V(d + h) - V(d - h)) / (2 * h)
        dQ = (Q(d + h) - Q(d - h)) / (2 * h)
        return ((g - 1.0) * dQ - g * p * dV) / V(d)

    p_in = case.operating.intake_pressure
    closed = (deg >= c.ivc) & (deg <= c.evo)
    dc = deg[closed]
    pc = np.empty_like(dc)
    p = p_in
    pc[0] = p
    for k in range(1, len(dc)):      # classic RK4 at 0.1 deg
        d0, hstep = dc[k - 1], dc[k] - dc[k - 1]
        k1 = dp(d0, p)
        k2 = dp(d0 + hstep / 2, p + hstep / 2 * k1)
        k3 = dp(d0 + hstep / 2, p + hstep / 2 * k2)
        k4 = dp(d0 + hstep, p + hstep * k3)
        p = p + hstep / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        pc[k] = p
    out = np.full_like(deg, p_in)
    out[closed] = pc
    after = np.mod(deg - c.evo, 720.0)
    open_ = ~closed
    out[open_] = p_in + (pc[-1] - p_in) * np.exp(-after[open_] / BLOWDOWN_DEG)
    if not np.all(np.isfinite(out)) or out.min() <= 0.0:
        from ..config import ConfigError

        i = int(np.argmin(np.where(np.isfinite(out), out, -np.inf)))
        raise ConfigError(f"combustion: the Wiebe model gives an absolute gas pressure of {out[i] / 1e6:.3g} MPa at "
                          f"{deg[i]:g} deg; check combustion.heat_release, gamma and the engine geometry")
    return deg, out

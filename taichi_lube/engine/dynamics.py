"""Secondary motion of a rigid piston with its wrist pin (docs/model.md section 7).

Unknowns: e_t, e_b [m], the lateral displacements of the skirt's top and bottom edges (+ toward
the anti-thrust side). Depths below the skirt top: pin axis ``a``, piston CG ``b``; lateral
offsets from the piston axis (+ anti-thrust): pin ``C_p``, CG ``C_g``. Tilt psi = (e_b - e_t)/L.
The derivation (docs/cycle.md) takes Newton-Euler for piston and pin, a massless two-force
rod and moments about the pin axis (counter-clockwise in X-Z, + raises psi):

    [m (1 - b/L) + m_pin (1 - a/L)] e_t'' + [m b/L + m_pin a/L] e_b''
        = F_film + F_contact + (F_G + F_f - (m + m_pin) z'') tan(phi)
    [-I/L + m (b - a)(1 - b/L)] e_t'' + [I/L + m (b - a) b/L] e_b''
        = M_film + M_contact + M_f - C_p F_G - m (C_g - C_p) z''

(-1 times the second row is the corrected eq. 2 of docs/model.md, with its moments of opposite sign).
F_G [N] is the axial gas force (+ up, so negative when pressurised), z'' the piston's axial
acceleration (+ up), phi the rod angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RigidPiston:
    m: float
    m_pin: float
    I: float
    a: float
    b: float
    L: float
    C_p: float
    C_g: float

    @classmethod
    def from_case(cls, case) -> "RigidPiston":
        p = case.piston
        return cls(p.mass, p.pin_mass, p.inertia, p.a, p.b, case.skirt.length, p.pin_offset, p.cg_offset)

    def mass_matrix(self) -> np.ndarray:
        m, mp, I, a, b, L = self.m, self.m_pin, self.I, self.a, self.b, self.L
        return np.array([[m * (1 - b / L) + mp * (1 - a / L), m * b / L + mp * a / L],
                         [-I / L + m * (b - a) * (1 - b / L), I / L + m * (b - a) * b / L]])

    # the piston as a rigid body, for what NVH engineers read of its slap (docs/cycle.md): the
    # lateral position at depth z below the skirt top is e_t + (e_b - e_t) z / L
    def at_depth(self, e, z):
        """The lateral displacement (or its rate, or acceleration) at depth ``z`` [m] of the
        top and bottom values ``e`` (2,) or (2, n)."""
        e = np.asarray(e, float)
        return e[0] + (e[1] - e[0]) * z / self.L

    def tilt(self, e):
        """The tilt psi = (e_b - e_t)/L [rad] (or its rate, or acceleration) of ``e``."""
        e = np.asarray(e, float)
        return (e[1] - e[0]) / self.L

    def kinetic_energy(self, e_dot):
        """The kinetic energy [J] of the secondary motion at the rates ``e_dot`` [m/s]: the
        piston's translation at its CG and rotation about it (``I`` is about the CG: the
        moment equation carries its parallel-axis term), and the pin's translation. Its rate is
        x_pin' F + psi' M of the two equations' right-hand sides (``applied``), their rows
        being m x_cg'' + m_pin x_pin'' and I psi'' + m (b - a) x_cg''."""
        v_cg, v_pin, w = self.at_depth(e_dot, self.b), self.at_depth(e_dot, self.a), self.tilt(e_dot)
        return 0.5 * (self.m * v_cg ** 2 + self.I * w ** 2 + self.m_pin * v_pin ** 2)

    def side_force(self, F_G, F_f, z_ddot, phi) -> float:
        """Lateral force of the rod on the pin [N]."""
        return (F_G + F_f - (self.m + self.m_pin) * z_ddot) * np.tan(phi)

    def applied(self, F_film, M_film, F_f, M_f, F_G, z_ddot, phi):
        """Right-hand sides (force [N], moment [N m]) of the two equations."""
        F = F_film + self.side_force(F_G, F_f, z_ddot, phi)
        M = M_film + M_f - self.C_p * F_G - self.m * (self.C_g - self.C_p) * z_ddot
        return np.array([F, M])

"""Crank-slider kinematics (docs/model.md section 5, eq. 16), exact.

Crank angle ``beta`` [rad], 0 at TDC; ``omega`` [rad/s] constant; crank radius ``r`` and rod
length ``l`` [m], ``lam = r/l``. ``s`` is the piston's distance below TDC (down positive);
the piston's upward velocity is ``-ds/dt``. The rod angle ``phi`` has ``sin(phi) = lam sin(beta)``:
positive while the crank pin is on the +X (anti-thrust) side, in the first half-turn after
TDC, when the rod pushes the piston toward the thrust side (-X).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CrankSlider:
    r: float
    l: float

    @property
    def lam(self) -> float:
        return self.r / self.l

    def s(self, beta):
        b = np.asarray(beta, float)
        return self.r + self.l - self.r * np.cos(b) - self.l * np.sqrt(1.0 - (self.lam * np.sin(b)) ** 2)

    def s_dot(self, beta, omega):
        """ds/dt [m/s]."""
        b = np.asarray(beta, float)
        A = np.sqrt(1.0 - (self.lam * np.sin(b)) ** 2)
        return self.r * omega * (np.sin(b) + self.lam * np.sin(b) * np.cos(b) / A)

    def s_ddot(self, beta, omega):
        """d2s/dt2 [m/s^2]."""
        b = np.asarray(beta, float)
        lam = self.lam
        A2 = 1.0 - (lam * np.sin(b)) ** 2
        return self.r * omega ** 2 * (np.cos(b) + lam * (np.cos(2 * b) * A2 + lam ** 2 * np.sin(b) ** 2 * np.cos(b) ** 2) / A2 ** 1.5)

    def phi(self, beta):
        """Rod angle [rad]."""
        return np.arcsin(self.lam * np.sin(np.asarray(beta, float)))

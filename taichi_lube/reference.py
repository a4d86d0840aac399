"""Closed-form solutions of the Reynolds equation, used by the tests and the examples.

SI units. Conventions match :func:`taichi_lube.reynolds.solve_reynolds`: the moving
surface slides at ``U`` in +x; the Couette flux is ``U h/2``.

Inclined slider (infinitely wide), x in [0, B], ``X = x/B``, gap falling from ``h0 (1+K)`` at
the inlet to ``h0`` at the outlet, ``p = 0`` at both ends:
    p = 6 mu U B / h0^2 * K X (1 - X) / ((2 + K) (1 + K (1 - X))^2)

Journal bearing, ``h = c (1 + eps cos theta)``, ``x = R theta``:
- long bearing, full Sommerfeld: p = 6 mu U R / c^2 * eps sin(th) (2 + eps cos(th)) /
  ((2 + eps^2)(1 + eps cos(th))^2); per unit length the load is perpendicular to the line of
  centres (attitude 90 deg);
- short bearing (Ocvirk), length L, z in [-L/2, L/2], p = 0 at the ends:
  p = 3 mu U / (R c^2) * (L^2/4 - z^2) eps sin(th) / (1 + eps cos(th))^3, kept where > 0
  (half Sommerfeld, 0 < theta < pi).

Load components are ``W_cos = iint p cos(theta) R dtheta dz`` (along the line of centres, from
the minimum gap at theta = pi toward theta = 0) and ``W_sin = iint p sin(theta) R dtheta dz``.
"""

from __future__ import annotations

import math

import numpy as np


class ReferenceSolutions:
    """Namespace of closed forms (static methods)."""

    # --- inclined slider -------------------------------------------------------------
    @staticmethod
    def slider_pressure(X, *, K, mu, U, B, h0):
        X = np.asarray(X, dtype=float)
        return 6.0 * mu * U * B / h0 ** 2 * K * X * (1.0 - X) / ((2.0 + K) * (1.0 + K * (1.0 - X)) ** 2)

    @staticmethod
    def slider_gap(X, *, K, h0):
        return h0 * (1.0 + K * (1.0 - np.asarray(X, dtype=float)))

    @staticmethod
    def slider_load(*, K, mu, U, B, h0):
        """Load per unit width [N/m]."""
        return 6.0 * mu * U * B ** 2 / (h0 ** 2 * K ** 2) * (math.log1p(K) - 2.0 * K / (2.0 + K))

    @staticmethod
    def slider_peak(*, K, mu, U, B, h0):
        """(X of the peak, peak pressure [Pa])."""
        return (1.0 + K) / (2.0 + K), 6.0 * mu * U * B / h0 ** 2 * K / (4.0 * (1.0 + K) * (2.0 + K))

    # --- long journal, full Sommerfeld ------------------------------------------------
    @staticmethod
    def sommerfeld_pressure(theta, *, eps, mu, U, R, c):
        th = np.asarray(theta, dtype=float)
        return (6.0 * mu * U * R / c ** 2 * eps * np.sin(th) * (2.0 + eps * np.cos(th))
                / ((2.0 + eps ** 2) * (1.0 + eps * np.cos(th)) ** 2))

    @staticmethod
    def sommerfeld_load(*, eps, mu, U, R, c):
        """(W_cos, W_sin) per unit length [N/m]: (0, 12 pi mu U R^2 eps/(c^2 (2+eps^2) sqrt(1-eps^2)))."""
        return 0.0, 12.0 * math.pi * mu * U * R ** 2 * eps / (c ** 2 * (2.0 + eps ** 2) * math.sqrt(1.0 - eps ** 2))

    # --- short journal, Ocvirk, half Sommerfeld ----------------------------------------
    @staticmethod
    def ocvirk_pressure(theta, z, *, eps, mu, U, R, c, L):
        th = np.asarray(theta, dtype=float)
        z = np.asarray(z, dtype=float)
        p = 3.0 * mu * U / (R * c ** 2) * (L ** 2 / 4.0 - z ** 2) * eps * np.sin(th) / (1.0 + eps * np.cos(th)) ** 3
        return np.maximum(p, 0.0)

    @staticmethod
    def ocvirk_load(*, eps, mu, U, c, L):
        """(W_cos, W_sin) [N]: (-mu U L^3 eps^2/(c^2 (1-eps^2)^2), pi mu U L^3 eps/(4 c^2 (1-eps^2)^1.5))."""
        k = mu * U * L ** 3 / c ** 2
        return -k * eps ** 2 / (1.0 - eps ** 2) ** 2, k * math.pi * eps / (4.0 * (1.0 - eps ** 2) ** 1.5)

"""Wavy asperity contact (Johnson; paper eqs. 9-11, docs/model.md section 4) and ploughing friction.

Where the local film ``h`` [m] falls below the waviness amplitude ``Omega`` [m], the approach
``delta = (Omega - h)/Omega`` in (0, 1] carries a contact pressure ``P_c`` [Pa] solving

    u (-k1 ln(u/m) + k2) = delta,   u = P_c/E

The paper's law (eq. 10, ``surface.contact_law = "paper"``) has ``k1 = 0.635``, ``k2 = 1.0556``,
``m = 4 Omega/lambda`` and ``E`` the composite modulus ``2/((1 - nu1^2)/E1 + (1 - nu2^2)/E2)``
[Pa] with ``lambda`` the waviness wavelength [m]. Two readings share the form
(docs/model.md, "The contact law against its source"): "westergaard", the exact mean gap of a
sinusoid on a half-plane, ``delta = s (1 - ln s)`` with ``s = P_c/p*``, ``p* = pi E* Omega/lambda``
(``k1 = k2 = 1``, ``m = 1``, ``E = p*``); and "paper-lambda", eq. 10 with the approach normalised
by ``lambda`` instead of ``Omega`` (``k1, k2`` times ``lambda/Omega``), where ``k1`` is ``2/pi``.

The left side rises from 0 at u = 0 to its maximum ``k1 u_max`` at ``u_max = m exp((k2 - k1)/k1)``.
This is the physical branch: it is solved there by Newton-Raphson, kept inside a bisection
bracket. An approach beyond ``k1 u_max`` (the waves flattened completely) holds ``P_c`` at
``E u_max``, and ``saturated`` counts those nodes.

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
LAWS = ("paper", "paper-lambda", "westergaard", "greenwood-tripp")
"""The values of ``surface.contact_law``: see the module docstring."""


def composite_modulus(E1, nu1, E2, nu2) -> float:
    """E = 2 / ((1 - nu1^2)/E1 + (1 - nu2^2)/E2) [Pa] (twice Johnson's E*)."""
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


def u_max(amplitude, wavelength, k1=K1, k2=K2, m=None) -> float:
    """The end of the physical branch, ``m exp((k2 - k1)/k1)`` (``m`` defaults to eq. 10's 4 Omega/lambda)."""
    m = 4.0 * amplitude / wavelength if m is None else m
    return m * math.exp((k2 - k1) / k1)


@dataclass(frozen=True)
class ContactPressure:
    P: np.ndarray          # [Pa], 0 where h >= Omega
    saturated: int         # nodes whose approach exceeded the model's range
    iterations: int


def johnson_pressure(h, amplitude, wavelength, E, tol=None, max_iter=None, k1=K1, k2=K2, m=None) -> ContactPressure:
    """Contact pressure field [Pa] for film thickness ``h`` [m] (any shape); ``k1, k2, m`` as in
    the module docstring (eq. 10's by default)."""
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
    m = 4.0 * amplitude / wavelength if m is None else m
    c = 1.0 / m
    um = u_max(amplitude, wavelength, k1, k2, m)
    fmax = k1 * um
    sat = d >= fmax
    d_solve = np.where(sat, 0.5 * fmax, d)
    lo = np.zeros_like(d_solve)
    hi = np.full_like(d_solve, um)
    # start from the fixed point u = delta/(k2 - k1 ln(u c)) of small approaches
    u = np.clip(d_solve / k2, 1e-300, um)
    for _ in range(3):
        u = np.clip(d_solve / np.maximum(k2 - k1 * np.log(u * c), k1), 1e-300, um)
    it = 0
    for it in range(1, max_iter + 1):
        f = u * (-k1 * np.log(u * c) + k2) - d_solve
        lo = np.where(f < 0, u, lo)
        hi = np.where(f > 0, u, hi)
        fp = -k1 * np.log(u * c) + k2 - k1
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
    A = grid.mirror * grid.area
    cos = np.cos(grid.theta)[:, None]
    dN = A * P
    F = float(np.sum(dN * cos))
    M = float(np.sum(dN * cos * (grid.y - a)[None, :]))
    dFz = -np.sign(v) * mu_c * dN
    return ContactLoads(F, M, float(np.sum(dFz)), float(np.sum(dFz * (-grid.R * cos - pin_offset))),
                        float(np.sum(dN)))


@dataclass(frozen=True)
class Johnson:
    """A wavy-contact law of one surface, ``delta = u (k2 - k1 ln(u/m))``, ``u = P_c/E``: ``P_c(h)``
    and its inverse ``delta(P_c)``. ``Johnson(Omega, lambda, E)`` is eq. 10 as the paper writes
    it; ``Johnson.of(law, ...)`` builds the other readings (module docstring)."""

    amplitude: float        # Omega [m]
    wavelength: float       # lambda [m]
    E: float                # the pressure scale [Pa]: eq. 10's composite modulus
    k1: float = K1
    k2: float = K2
    m: float | None = None  # the log's reference u; None: eq. 10's 4 Omega/lambda

    @classmethod
    def of(cls, law, amplitude, wavelength, E) -> "Johnson":
        """The law ``law`` (one of LAWS) for composite modulus ``E`` (= 2 E*) [Pa]."""
        if law == "paper":
            return cls(amplitude, wavelength, E)
        if law == "paper-lambda":
            r = wavelength / amplitude if amplitude > 0 else 1.0
            return cls(amplitude, wavelength, E, K1 * r, K2 * r)
        if law == "westergaard":
            return cls(amplitude, wavelength, math.pi * 0.5 * E * amplitude / wavelength, 1.0, 1.0, 1.0)
        raise ValueError(f"contact law {law!r}: expected one of {', '.join(LAWS)}")

    @property
    def log_ref(self) -> float:
        return 4.0 * self.amplitude / self.wavelength if self.m is None else self.m

    @property
    def P_max(self) -> float:
        """Pressure [Pa] at which the waves are flattened: the end of the physical branch, or the
        pressure at h = 0 (delta = 1) where the branch reaches past it ("paper-lambda")."""
        um = u_max(self.amplitude, self.wavelength, self.k1, self.k2, self.log_ref)
        if self.k1 * um <= 1.0:
            return self.E * um
        return float(self.pressure(np.zeros(1))[0])

    def pressure(self, h):
        return johnson_pressure(h, self.amplitude, self.wavelength, self.E, k1=self.k1, k2=self.k2,
                                m=self.log_ref).P

    def approach(self, P):
        """(delta, d delta/dP [1/Pa]) at contact pressures ``P`` >= 0: the explicit side of the law."""
        u = np.maximum(np.asarray(P, float), 1.0) / self.E     # 1 Pa floor: d delta/du ~ -ln u
        lg = np.log(u / self.log_ref)
        delta = np.where(np.asarray(P) > 0, u * (self.k2 - self.k1 * lg), 0.0)
        return delta, (self.k2 - self.k1 - self.k1 * lg) / self.E

    def approach_integral(self, P):
        """``int_0^P delta dP'`` [Pa] (the contact potential's term, solid.coupling)."""
        u = np.asarray(P, float) / self.E
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(u > 0, 0.5 * u * u * (self.k2 - self.k1 * np.log(u / self.log_ref)) + 0.25 * self.k1 * u * u, 0.0)
        return self.E * w

    def stiffness(self, P):
        """dP_c/dh [Pa/m] at contact pressures ``P``: ``-1/(Omega d delta/dP)``; 0 where there
        is no contact, and where the waves are flattened (``P`` held at ``P_max``)."""
        P = np.asarray(P, float)
        _, ddelta_dP = self.approach(P)
        on = (P > 0.0) & (P < (1.0 - 1e-9) * self.P_max) & (ddelta_dP > 0.0)
        return np.where(on, -1.0 / (self.amplitude * np.where(on, ddelta_dP, 1.0)), 0.0)


# --------------------------------------------------------------------------- Greenwood-Tripp

def gt_integral(n, H):
    """Greenwood-Tripp's ``F_n(H) = (2 pi)^-1/2 int_H^inf (s - H)^n exp(-s^2/2) ds`` (Gaussian
    asperity heights, separation ``H`` in units of the combined roughness sigma).

    Closed form ``Gamma(n + 1) exp(-H^2/4) D_-(n+1)(H) / sqrt(2 pi)`` with ``D`` the parabolic
    cylinder function; below H = -20, where ``D`` overflows its range, the moment
    ``E[(X - H)^n]`` by Gauss-Hermite (the cut at X = H has probability below 1e-88 there)."""
    from scipy.special import gamma, pbdv

    H = np.asarray(H, float)
    out = np.empty_like(H)
    deep = H < -20.0
    Hs = H[~deep]
    out[~deep] = gamma(n + 1.0) * np.exp(-0.25 * Hs * Hs) * pbdv(-(n + 1.0), Hs)[0] / math.sqrt(2.0 * math.pi)
    if deep.any():
        x, w = np.polynomial.hermite_e.hermegauss(40)          # weight exp(-x^2/2)
        out[deep] = (np.clip(x[None, :] - H[deep][:, None], 0.0, None) ** n) @ w / math.sqrt(2.0 * math.pi)
    return out


GT_ONSET = 4.0
"""Crest separation h - Omega [sigma] beyond which Greenwood-Tripp's pressure is taken as 0:
F_5/2(4) = 2.35e-6, 3.8e-6 of F_5/2(0); the law subtracts its value there, so P_c is continuous."""


@dataclass(frozen=True)
class GreenwoodTripp:
    """Greenwood-Tripp asperity contact of the combined roughness, averaged over the waviness.

    The roughness (combined sigma, asperity density eta [1/m^2], summit radius beta [m]) rides
    on the wave ``h - Omega cos phi`` of the mean film ``h``; the contact pressure is the
    wave's mean of Greenwood and Tripp's

        P(H) = K E* F_5/2(H),   K = (16 sqrt 2 / 15) pi (eta beta sigma)^2 sqrt(sigma/beta)

    at the local separation ``H = (h - Omega cos phi)/sigma``, with ``E*`` the pairs' Hertz
    modulus ``1/((1 - nu1^2)/E1 + (1 - nu2^2)/E2)`` (half the case's composite E), less its
    value at the crest separation ``GT_ONSET`` sigma. The onset ``h_on = Omega + GT_ONSET sigma``
    plays the part of the waviness contact's Omega: ``amplitude`` is h_on, ``delta = (h_on - h)/h_on``.
    Smooth in h (no hand-over within a cell), and finite through h = Omega.
    """

    waviness: float         # Omega [m]
    sigma: float            # combined roughness [m]
    density: float          # eta [1/m^2]
    radius: float           # beta [m]
    E_star: float           # [Pa]
    n_table: int = 2001

    def __post_init__(self):
        from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

        s, om = self.sigma, self.waviness
        if not (s > 0 and self.density > 0 and self.radius > 0):
            raise ValueError(f"Greenwood-Tripp: sigma={s!r} m, density={self.density!r} 1/m^2 and "
                             f"radius={self.radius!r} m must be > 0")
        phi, wq = np.polynomial.legendre.leggauss(96)
        phi = 0.5 * np.pi * (phi + 1.0)                          # [0, pi]: the wave is even
        wq = 0.5 * wq
        lift = (om / s) * (1.0 - np.cos(phi))                    # crest -> local separation
        Hc = np.linspace(-om / s, GT_ONSET, self.n_table)        # h from 0 to the onset
        mean = lambda n: gt_integral(n, Hc[:, None] + lift[None, :]) @ wq   # noqa: E731
        G5, G3, G7 = mean(2.5), mean(1.5), mean(3.5)
        K = 16.0 * math.sqrt(2.0) / 15.0 * math.pi * (self.density * self.radius * s) ** 2 * math.sqrt(s / self.radius)
        scale = K * self.E_star
        P = scale * (G5 - G5[-1])
        dPdH = -2.5 * scale * G3                                  # F_5/2' = -(5/2) F_3/2
        # int_Hc^onset P dH, from int F_5/2 = -(2/7) F_7/2
        I = scale * ((2.0 / 7.0) * (G7 - G7[-1]) - G5[-1] * (GT_ONSET - Hc))
        object.__setattr__(self, "_forward", CubicHermiteSpline(Hc, P, dPdH))
        object.__setattr__(self, "_work", CubicHermiteSpline(Hc, I, -P))
        x = np.arcsinh(P[::-1] / scale)                           # increasing; linear near 0, log beyond
        object.__setattr__(self, "_inverse", PchipInterpolator(x, Hc[::-1]))
        object.__setattr__(self, "_scale", scale)
        object.__setattr__(self, "_Hmin", Hc[0])

    @property
    def amplitude(self) -> float:
        """The onset gap h_on [m] (the part Omega plays in the waviness law)."""
        return self.waviness + GT_ONSET * self.sigma

    @property
    def P_max(self) -> float:
        """Pressure [Pa] at h = 0 (delta = 1)."""
        return float(self._forward(self._Hmin))

    def _H(self, h):
        return np.clip((np.asarray(h, float) - self.waviness) / self.sigma, self._Hmin, GT_ONSET)

    def pressure(self, h):
        h = np.asarray(h, float)
        return np.where(h < self.amplitude, self._forward(self._H(h)), 0.0)

    def _separation(self, P):
        """Crest separation H [sigma] at pressures ``P``: the inverse table, then Newton on the
        forward spline (which ``pressure`` evaluates), so the two are inverses to round-off."""
        P = np.clip(np.asarray(P, float), 0.0, self.P_max)
        H = self._inverse(np.arcsinh(P / self._scale))
        for _ in range(3):
            d = self._forward(H, 1)
            H = np.clip(H - np.where(d < 0, (self._forward(H) - P) / np.where(d < 0, d, -1.0), 0.0),
                        self._Hmin, GT_ONSET)
        return H

    def approach(self, P):
        """(delta, d delta/dP [1/Pa]) at contact pressures ``P`` >= 0."""
        H = self._separation(P)
        h = self.waviness + self.sigma * H
        d = self._forward(H, 1)                                   # dP/dH < 0
        ddelta = np.where(d < 0, -1.0 / (self.amplitude * np.where(d < 0, d, -1.0) / self.sigma), 0.0)
        on = np.asarray(P) > 0
        return np.where(on, (self.amplitude - h) / self.amplitude, 0.0), ddelta

    def approach_integral(self, P):
        """``int_0^P delta dP'`` [Pa] = P delta(P) - (1/h_on) int_h^h_on P dh (by parts)."""
        P = np.asarray(P, float)
        delta, _ = self.approach(P)
        H = self._separation(P)
        return np.where(P > 0, P * delta - self.sigma * self._work(H) / self.amplitude, 0.0)

    def stiffness(self, P):
        """dP_c/dh [Pa/m] at contact pressures ``P`` (0 without contact and at h = 0)."""
        P = np.asarray(P, float)
        on = (P > 0.0) & (P < (1.0 - 1e-9) * self.P_max)
        return np.where(on, self._forward(self._separation(P), 1) / self.sigma, 0.0)


def contact_law(name, amplitude, wavelength, E, sigma=None, density=None, radius=None):
    """The contact law ``name`` (one of LAWS) of a surface: waviness ``amplitude`` and
    ``wavelength`` [m], composite modulus ``E`` [Pa] (2 E*), and for "greenwood-tripp" the
    roughness ``sigma`` [m], asperity ``density`` [1/m^2] and summit ``radius`` [m]."""
    if name == "greenwood-tripp":
        if None in (sigma, density, radius):
            raise ValueError("contact law 'greenwood-tripp' needs the roughness sigma, the asperity density "
                             "and the asperity radius (surface.roughness, asperity_density, asperity_radius)")
        return GreenwoodTripp(amplitude, sigma, density, radius, 0.5 * E)
    return Johnson.of(name, amplitude, wavelength, E)

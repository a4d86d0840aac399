"""Variable-incidence tribometer (paper section 3.1, docs/model.md section 8).

The plate is tilted until the piston starts to slide at ``alpha_s``: ``mu_s = tan(alpha_s)``.
Held at that angle, the piston slides with constant acceleration
``a = g (sin(alpha) - mu_d cos(alpha))``, so ``mu_d = tan(alpha) - a/(g cos(alpha))``, which is
eq. 20, ``mu_d = mu_s - (v^2 - v_0^2)/(2 g x cos(alpha_s))``, with ``g`` restored.

Here ``a`` comes from a least-squares fit of ``x(t) = x0 + v0 t + a t^2/2`` over all the
samples, not from a single pair of readings. The samples are either positions against time
(columns ``t`` [s], ``x`` [m]) or the light-slit sensor's gate timings (columns ``dx`` [m],
``dt`` [s]): consecutive segments of length dx crossed in dt, accumulated from the first gate.
Uncertainties: ``sigma_a`` from the fit's covariance (the residual scatter), and
``sigma_alpha`` (the angle reading, 0.5 deg by default), propagated to first order.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .csvfile import read_rows

G = 9.80665


@dataclass(frozen=True)
class TribometerResult:
    mu_s: float
    mu_s_std: float
    mu_d: float
    mu_d_std: float
    acceleration: float        # [m/s^2]
    acceleration_std: float
    v0: float                  # [m/s] at the first sample
    samples: int

    def as_dict(self):
        return asdict(self)


def _angle(alpha_deg):
    if isinstance(alpha_deg, bool) or not isinstance(alpha_deg, (int, float)) or not math.isfinite(alpha_deg):
        raise ValueError(f"angle={alpha_deg!r}: expected a number of degrees in (0, 90)")
    if not 0.0 < alpha_deg < 90.0:
        raise ValueError(f"angle={alpha_deg!r} deg: the breakaway angle must lie in (0, 90) deg")
    return math.radians(alpha_deg)


MAX_MAGNITUDE = 1e6
"""Largest |t| [s] and |x| [m] read: a bench run lasts seconds over centimetres; beyond this the
column is in the wrong unit (and the fit's squares would overflow)."""


def _angle_std(std_deg):
    if isinstance(std_deg, bool) or not isinstance(std_deg, (int, float)) or not math.isfinite(std_deg) \
            or not 0.0 <= std_deg < 90.0:
        raise ValueError(f"angle-std={std_deg!r}: expected the angle reading's uncertainty in [0, 90) deg")
    return math.radians(std_deg)


def reduce_run(t, x, alpha_deg, alpha_std_deg=0.5) -> TribometerResult:
    """Static and dynamic friction coefficients from positions ``x`` [m] at times ``t`` [s]."""
    a_s = _angle(alpha_deg)
    sal = _angle_std(alpha_std_deg)
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if t.shape != x.shape or t.ndim != 1:
        raise ValueError("t, x: expected two columns of the same length")
    if t.size < 4:
        raise ValueError(f"too few points: {t.size}; the acceleration fit needs at least 4 samples")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise ValueError(f"non-finite value in row {int(np.argmax(~(np.isfinite(t) & np.isfinite(x))))}")
    big = max(float(np.abs(t).max()), float(np.abs(x).max()))
    if big > MAX_MAGNITUDE:
        raise ValueError(f"|t| or |x| reaches {big:.3g}: expected seconds and metres of a bench run "
                         f"(at most {MAX_MAGNITUDE:g}); check the columns' units")
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(f"time must increase: t[{i + 1}]={t[i + 1]:g} s follows t[{i}]={t[i]:g} s")
    if np.ptp(x) <= 1e-9 * max(1.0, np.abs(x).max()):
        raise ValueError("the body did not move: all positions are equal")
    # the fit in scaled time (tau in [0, 1]) and position: well conditioned whatever the units
    T_, X_ = float(t[-1] - t[0]), float(np.ptp(x))
    tau, xi = (t - t[0]) / T_, (x - x[0]) / X_
    A = np.c_[np.ones_like(tau), tau, 0.5 * tau ** 2]
    coef, *_ = np.linalg.lstsq(A, xi, rcond=None)
    resid = xi - A @ coef
    dof = t.size - 3
    s2 = float(resid @ resid) / dof
    cov = s2 * np.linalg.inv(A.T @ A)
    a, sa = float(coef[2]) * X_ / T_ ** 2, float(math.sqrt(max(cov[2, 2], 0.0))) * X_ / T_ ** 2
    v0 = float(coef[1]) * X_ / T_
    if a <= 0:
        raise ValueError(f"the body did not accelerate down the plate (fitted a = {a:.3g} m/s^2): "
                         "check the sign of x and that the plate was held at the breakaway angle")
    if a >= G * math.sin(a_s):
        raise ValueError(f"the fitted acceleration {a:.3g} m/s^2 reaches g sin(angle) = {G * math.sin(a_s):.3g} m/s^2, "
                         f"faster than a frictionless slide at {alpha_deg:g} deg (mu_d would be < 0): check the "
                         "angle and the units of t and x")
    mu_s = math.tan(a_s)
    mu_s_std = sal / math.cos(a_s) ** 2
    mu_d = mu_s - a / (G * math.cos(a_s))
    dmu_dalpha = 1.0 / math.cos(a_s) ** 2 - a * math.sin(a_s) / (G * math.cos(a_s) ** 2)
    mu_d_std = math.hypot(sa / (G * math.cos(a_s)), dmu_dalpha * sal)
    return TribometerResult(mu_s, mu_s_std, mu_d, mu_d_std, a, sa, v0, int(t.size))


def reduce_gates(dx, dt, alpha_deg, alpha_std_deg=0.5) -> TribometerResult:
    """The same from gate timings: segments of length ``dx`` [m] crossed in ``dt`` [s]."""
    dx = np.asarray(dx, float)
    dt = np.asarray(dt, float)
    if np.any(dt <= 0):
        raise ValueError(f"dt: every gate time must be > 0 (row {int(np.argmax(dt <= 0))} is {dt[np.argmax(dt <= 0)]:g} s)")
    if np.any(dx < 0):
        raise ValueError("dx: segment lengths must be >= 0")
    t = np.r_[0.0, np.cumsum(dt)]
    x = np.r_[0.0, np.cumsum(dx)]
    return reduce_run(t, x, alpha_deg, alpha_std_deg)


def read_csv(path, alpha_deg, alpha_std_deg=0.5) -> TribometerResult:
    """Reduce a CSV with columns ``t, x`` or ``dx, dt`` (header row, SI units)."""
    rows = read_rows(path, str(path), "a CSV with columns t,x or dx,dt")
    if not rows:
        raise ValueError(f"{path}: empty file")
    header = [h.strip().lower() for h in rows[0]]
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:]], float)
    except ValueError:
        raise ValueError(f"{path}: every row after the header must hold numbers") from None
    if data.ndim != 2 or data.shape[0] == 0:
        raise ValueError(f"too few points: {data.shape[0] if data.ndim == 2 else 0} rows in {path}")
    cols = {name: data[:, i] for i, name in enumerate(header) if i < data.shape[1]}
    if {"t", "x"} <= set(cols):
        return reduce_run(cols["t"], cols["x"], alpha_deg, alpha_std_deg)
    if {"dx", "dt"} <= set(cols):
        return reduce_gates(cols["dx"], cols["dt"], alpha_deg, alpha_std_deg)
    raise ValueError(f"{path}: its header ({len(header)} column(s)) names neither pair: expected columns 't, x' "
                     "(positions) or 'dx, dt' (gate timings)")

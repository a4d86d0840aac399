"""The oil's viscosity over the skirt film, from the case: one constant (``lubricant.viscosity``)
or Vogel's law at the film's temperature (``viscosity_model = "vogel"``),

    mu(T) = a exp(b / (T - c)),

T the film's temperature at each height, the mean of the skirt's and the bore's (``[thermal]``,
values or tables over height: ``geometry.Geometry.film_temperature``). The film solver takes
the field as it takes a constant (``FilmProblem.build(mu=...)``).

Shear thinning (``lubricant.shear_thinning = "cross"``): a multigrade oil's polymer loses its
thickening at high shear rates, by Cross's law in the form engine-tribology codes use,

    mu_eff = mu [r + (1 - r)/(1 + (gamma/gamma_c)^m)],

``r`` the high-shear limit over the low-shear viscosity, ``gamma_c`` the critical shear rate,
``m`` the exponent, at the film's Couette shear rate ``gamma = |U|/h`` (the sliding speed over
the gap: the shear the skirt's film is dominated by; the Poiseuille part, at most a third of it
where the film carries load, is left out). The factor multiplies the viscosity where the film's
conductance and its shear stress take it (``FilmProblem.build(thinning=...)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import GeometryError


def vogel(T, a, b, c):
    """Vogel's viscosity [Pa s] at the temperature ``T`` (``c`` on the same scale, degC inside;
    ``b`` [K], ``a`` [Pa s])."""
    return a * np.exp(b / (np.asarray(T, float) - c))


def film_viscosity(case, grid):
    """The viscosity [Pa s] of ``case``'s film on the skirt ``grid``: a float (constant) or an
    (nt, ny) field (Vogel). Raises GeometryError where a temperature table reaches Vogel's c."""
    lub = case.lubricant
    if lub.viscosity_model == "constant":
        return lub.viscosity
    T = grid.geometry.film_temperature
    if T.min() <= lub.vogel_c:
        raise GeometryError(f"lubricant.vogel_c={lub.vogel_c:g} degC: the film's temperature reaches {T.min():g} degC "
                         "(the mean of the [thermal] skirt and bore temperatures), at or below it, where Vogel's "
                         "law diverges")
    return np.repeat(vogel(T, lub.vogel_a, lub.vogel_b, lub.vogel_c)[None, :], grid.theta.size, axis=0)


def cross_factor(shear_rate, ratio, critical, exponent):
    """Cross's factor on the viscosity at ``shear_rate`` [1/s] (module docstring): 1 at rest,
    ``ratio`` at infinite shear, halfway between at ``critical``."""
    x = (np.abs(np.asarray(shear_rate, float)) / critical) ** exponent
    return ratio + (1.0 - ratio) / (1.0 + x)


@dataclass(frozen=True)
class CrossThinning:
    """Cross's shear thinning at the Couette shear rate |U|/h: ``thinning(h, U)`` is the factor
    on the viscosity, an (nx, ny) field (``FilmProblem.build(thinning=...)``)."""

    ratio: float                # mu_inf/mu_0, in (0, 1]
    critical_shear_rate: float  # [1/s]
    exponent: float

    def __call__(self, h, U):
        return cross_factor(np.hypot(U[0], U[1]) / np.asarray(h, float), self.ratio, self.critical_shear_rate,
                            self.exponent)


def film_thinning(case):
    """The case's shear thinning (a ``CrossThinning``), or None for a Newtonian oil."""
    lub = case.lubricant
    if lub.shear_thinning == "none":
        return None
    return CrossThinning(lub.cross_ratio, lub.cross_shear_rate, lub.cross_exponent)

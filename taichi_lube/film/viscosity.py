"""The oil's viscosity over the skirt film, from the case: one constant (``lubricant.viscosity``)
or Vogel's law at the film's temperature (``viscosity_model = "vogel"``),

    mu(T) = a exp(b / (T - c)),

T the film's temperature at each height, the mean of the skirt's and the bore's (``[thermal]``,
values or tables over height: ``geometry.Geometry.film_temperature``). The film solver takes
the field as it takes a constant (``FilmProblem.build(mu=...)``).
"""

from __future__ import annotations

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

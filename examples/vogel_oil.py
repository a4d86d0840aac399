"""Vogel's law for a 15W-40, fitted through 15, 9 and 6 mPa s at 90, 110 and 130 degC (the
Walther fit of docs/inputs.md), and the temperature at which it gives the default case's fitted
6.46 mPa s. Draws the law (docs/img/vogel.png) and prints the case keys:

    python examples/vogel_oil.py [FIGURE.png]
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.optimize import brentq

from taichi_lube import load_config
from taichi_lube.film.viscosity import vogel

POINTS = ((90.0, 15e-3), (110.0, 9e-3), (130.0, 6e-3))      # (degC, Pa s)


def fit(points=POINTS):
    """(a [Pa s], b [K], c [degC]) of the Vogel law through three (T, mu) points."""
    (T1, m1), (T2, m2), (T3, m3) = points
    ratio = np.log(m1 / m2) / np.log(m2 / m3)

    def gap(c):
        return (1 / (T1 - c) - 1 / (T2 - c)) / (1 / (T2 - c) - 1 / (T3 - c)) - ratio

    c = brentq(gap, -273.0, min(T1, T2, T3) - 1e-6)
    b = np.log(m1 / m2) / (1 / (T1 - c) - 1 / (T2 - c))
    return m1 / np.exp(b / (T1 - c)), b, c


def main(figure=None):
    a, b, c = fit()
    mu_default = load_config().lubricant.viscosity
    T_default = c + b / np.log(mu_default / a)
    print(f'lubricant.viscosity_model = "vogel"\nlubricant.vogel_a = "{a * 1e3:.4f} mPa s"\n'
          f'lubricant.vogel_b = {b:.2f}\nlubricant.vogel_c = "{c:.2f} degC"')
    print(f"the default's {mu_default * 1e3:.2f} mPa s at {T_default:.1f} degC")
    if figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        T = np.linspace(40.0, 160.0, 200)
        fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
        ax.semilogy(T, vogel(T, a, b, c) * 1e3, label="Vogel's law")
        ax.semilogy(*zip(*[(t, m * 1e3) for t, m in POINTS]), "o", label="the points it is fitted through")
        ax.semilogy([T_default], [mu_default * 1e3], "s", label=f"the default case, {mu_default * 1e3:.2f} mPa s")
        ax.set_xlabel("film temperature [degC]")
        ax.set_ylabel("dynamic viscosity [mPa s]")
        ax.grid(alpha=0.3, which="both")
        ax.legend()
        ax.set_title("A 15W-40 by Vogel's law")
        fig.tight_layout()
        fig.savefig(figure)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

"""Observed order of accuracy of the Reynolds discretisation on grid refinement.

Two closed forms (taichi_lube.reference): the infinitely wide inclined slider (load) and
the long journal bearing in full Sommerfeld (load). The order is the slope of
log(error) against log(dx), fitted by least squares over all grids.

    python examples/convergence_study.py
"""

from __future__ import annotations

import numpy as np

from taichi_lube import solve_reynolds
from taichi_lube.reference import ReferenceSolutions as RS

SLIDER = dict(K=1.0, mu=0.01, U=1.0, B=0.01, h0=10e-6)
JOURNAL = dict(eps=0.5, mu=0.02, U=5.0, R=0.02, c=40e-6)


def fitted_order(dx, err):
    """Least-squares slope of log(err) vs log(dx)."""
    return float(np.polyfit(np.log(dx), np.log(err), 1)[0])


def slider_errors(cells=(16, 32, 64, 128), backend="taichi"):
    """Relative load error of the slider for each grid; nodes = cells + 1 along x."""
    s = SLIDER
    exact = RS.slider_load(**s)
    dxs, errs = [], []
    for n in cells:
        X = np.linspace(0.0, 1.0, n + 1)
        h = np.repeat(RS.slider_gap(X, K=s["K"], h0=s["h0"])[:, None], 2, axis=1)
        dx = s["B"] / n
        sol = solve_reynolds(h, dx, 1e-3, mu=s["mu"], U=(s["U"], 0.0), cavitation="none",
                             bc={"x-": 0.0, "x+": 0.0, "y-": "symmetry", "y+": "symmetry"},
                             tol=1e-10, backend=backend)
        load = np.trapezoid(sol.p[:, 0], dx=dx)
        dxs.append(dx)
        errs.append(abs(load - exact) / exact)
    return np.array(dxs), np.array(errs)


def journal_errors(cells=(24, 48, 96, 192), backend="taichi"):
    """Relative error of the Sommerfeld load per unit length, theta in [0, 2 pi]."""
    s = JOURNAL
    exact = RS.sommerfeld_load(**s)[1]
    dxs, errs = [], []
    for n in cells:
        th = np.linspace(0.0, 2.0 * np.pi, n + 1)
        h = np.repeat((s["c"] * (1.0 + s["eps"] * np.cos(th)))[:, None], 2, axis=1)
        dx = s["R"] * 2.0 * np.pi / n
        sol = solve_reynolds(h, dx, 1e-3, mu=s["mu"], U=(s["U"], 0.0), cavitation="none",
                             bc={"x-": 0.0, "x+": 0.0, "y-": "symmetry", "y+": "symmetry"},
                             tol=1e-10, backend=backend)
        # the closed rule over the period is spectrally exact for the smooth integrand,
        # so the error measured is the discretisation's
        load = np.sum(sol.p[:-1, 0] * np.sin(th[:-1])) * dx
        dxs.append(dx)
        errs.append(abs(load - exact) / exact)
    return np.array(dxs), np.array(errs)


if __name__ == "__main__":
    for name, fn in (("inclined slider", slider_errors), ("long journal (Sommerfeld)", journal_errors)):
        dx, err = fn()
        print(f"{name}: order {fitted_order(dx, err):.3f}")
        for d, e in zip(dx, err):
            print(f"  dx = {d:.3e} m   relative load error = {e:.3e}")

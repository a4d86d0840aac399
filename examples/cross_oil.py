"""Cross's shear thinning of a multigrade oil (``lubricant.shear_thinning = "cross"``): the law,
and the Couette shear rates |v|/h_min the default skirt's film runs at over the cycle, from a
run of the default case. Draws docs/img/cross.png and prints the two runs' energies:

    python examples/cross_oil.py [--coarse] [FIGURE.png]

The oil's constants are illustrative (a high-shear limit at 0.6 of the low-shear viscosity, half
of the loss at 2e5 1/s, m = 0.8), not a data sheet's.
"""

from __future__ import annotations

import sys

import numpy as np

from examples.presets import COARSE
from taichi_lube import load_config, simulate
from taichi_lube.film.viscosity import cross_factor

OIL = {"lubricant.shear_thinning": "cross", "lubricant.cross_ratio": 0.6, "lubricant.cross_shear_rate": "2e5 1/s",
       "lubricant.cross_exponent": 0.8}


def main(argv):
    over = dict(COARSE) if "--coarse" in argv else {}
    figure = next((a for a in argv if not a.startswith("--")), None)
    runs = {"Newtonian": simulate(load_config(**over)), "Cross": simulate(load_config(**over, **OIL))}
    print(f"{'':10s} {'h_min [um]':>10s} {'E_h [J]':>8s} {'E_c [J]':>8s} {'E_f [J]':>8s}")
    for name, r in runs.items():
        s = r.summary()
        print(f"{name:10s} {s['h_min_um']:10.3f} {s['E_h_J']:8.3f} {s['E_c_J']:8.4f} {s['E_f_J']:8.3f}")
    base = runs["Newtonian"]
    rate = np.abs(base.array("v")) / base.array("h_min")
    if figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), dpi=110, layout="constrained")
        g = np.logspace(3, 8, 300)
        a.semilogx(g, cross_factor(g, 0.6, 2e5, 0.8))
        a.axvspan(np.percentile(rate, 5), rate.max(), color="C1", alpha=0.2,
                  label="|v|/h_min over the cycle (5th percentile to the peak)")
        a.set_xlabel("shear rate [1/s]")
        a.set_ylabel("mu_eff / mu")
        a.set_title("Cross: r = 0.6, gamma_c = 2e5 1/s, m = 0.8")
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8)
        for name, r in runs.items():
            b.plot(np.asarray(r.crank), r.array("h_min") * 1e6, label=name)
        b.set_xlabel("crank angle [deg]")
        b.set_ylabel("minimum film [um]")
        b.set_title("The default case's minimum film")
        b.grid(alpha=0.3)
        b.legend()
        fig.savefig(figure)


if __name__ == "__main__":
    main(sys.argv[1:])

"""Geometry study (issue 18): the default case as drawn with a typical skirt ovality, and in a hot
bore distorted in orders 2 and 4, against the plain case (the paper's cylinder and polynomial
barrel).

    python examples/geometry_study.py [--coarse] [--out DIR]

Cases (all the default elastic mixed case, Omega = 12 um, 1000 rpm):
- ``plain``: as the paper, a round skirt in a round bore;
- ``oval``: ``skirt.ovality = 30 um`` (diametral, D_thrust - D_pin), a value of the order the
  industry draws for this size (illustrative, see the README);
- ``oval + hot bore``: also ``bore.distortion = examples/geometry/bore_hot.csv`` (order 2: 8 to
  4 um, order 4: 4 to 2 um, top to bottom). The case's clearance is taken as the running one, so
  no thermal growth is added.

Prints h_min, the contact range, P_c,max and the friction split per case; with ``--out``, each
case's results and its report figures (the skirt pressure maps) go to DIR/<case>/.
"""

from __future__ import annotations

import os
import sys

from taichi_lube import load_config, simulate

try:
    from . import presets
except ImportError:                 # run as a script
    import presets

HERE = os.path.dirname(os.path.abspath(__file__))
CASES = {
    "plain": {},
    "oval": {"skirt.ovality": "30 um"},
    "oval + hot bore": {"skirt.ovality": "30 um", "bore.distortion": os.path.join(HERE, "geometry", "bore_hot.csv")},
}


def run(out=None, **overrides):
    """[(name, summary)] per case of CASES, other settings from ``overrides``."""
    rows = []
    for name, over in CASES.items():
        res = simulate(load_config(**{**overrides, **over}), build_progress=False)
        if out:
            folder = os.path.join(out, name.replace(" + ", "-").replace(" ", "-"))
            nc = res.write(folder)["results.nc"]
            from viz.report import report

            report(nc, os.path.join(folder, "figures"), angles=(380.0, 400.0, 420.0))
        rows.append((name, res.summary()))
    return rows


def table(rows):
    lines = [f"{'case':18s} {'h_min [um]':>10s} {'at [deg]':>8s} {'P_c,max [MPa]':>13s} {'E_h [J]':>8s} "
             f"{'E_c [J]':>8s} {'E_c/E_f':>8s} {'converged':>9s}  contact [deg]"]
    for name, s in rows:
        lines.append(f"{name:18s} {s['h_min_um']:10.3f} {s['h_min_crank_deg']:8g} {s['p_c_max_MPa']:13.2f} "
                     f"{s['E_h_J']:8.2f} {s['E_c_J']:8.2f} {100 * s['E_c_over_E_f']:7.1f}% {str(s['converged']):>9s}  "
                     f"{s['contact_ranges_deg'] or 'none'}")
    return "\n".join(lines)


if __name__ == "__main__":
    over = presets.from_argv(sys.argv)
    out = sys.argv[sys.argv.index("--out") + 1] if "--out" in sys.argv else None
    print(table(run(out=out, **over)))

"""The paper's elasticity and cavitation studies at Omega = 12 um, 1000 rpm (Figs. 7-9):
elastic against rigid skirt, with and without cavitation, printed beside the paper's numbers:
the minimum film, where it occurs, and the contact ranges.

    python examples/elastic_study.py [--coarse]

The same case for all six runs (the default elastic case's geometry); only
numerics.elastic and numerics.cavitation change. "Without cavitation" is read two ways, both
without mass conservation: the half-Sommerfeld film (the linear solve, negative pressures
clipped), on which the elastic coupled solve does not settle (README), and the Reynolds
(Swift-Stieber) condition, p >= p_cav with no film reformation, on which it does. The
full-Sommerfeld film's suction of several MPa, which no oil sustains, pulls the elastic skirt
outward and is not run.
"""

from __future__ import annotations

import sys

from taichi_lube import load_config, simulate

try:
    from . import paper, presets
except ImportError:                 # run as a script
    import paper
    import presets

# (elastic, cavitation): the paper's minimum film [um], where [deg], contact range [deg]
# (Figs. 6-8, from examples/paper.py)
_NO_CAV = str(list(paper.NO_CAVITATION_12["contact"]))
PAPER = {(True, "jfo"): (paper.TABLE_1[1000][0], f"near {paper.TABLE_1[1000][1]}", str(list(paper.CONTACT_RANGES[12]))),
         (False, "jfo"): (paper.RIGID_12["h_min"], str(paper.RIGID_12["at"]), str(list(paper.RIGID_12["contact"]))),
         (True, "half-sommerfeld"): (None, "-", _NO_CAV),
         (False, "half-sommerfeld"): (None, "-", "-"),
         (True, "reynolds"): (None, "-", _NO_CAV),
         (False, "reynolds"): (None, "-", "-")}


def run(amplitude="12 um", **overrides):
    rows = []
    for elastic in (True, False):
        for cav in ("jfo", "half-sommerfeld", "reynolds"):
            s = simulate(load_config(**{**overrides, "surface.waviness_amplitude": amplitude,
                                        "numerics.elastic": elastic, "numerics.cavitation": cav}),
                         build_progress=False).summary()
            rows.append(((elastic, cav), s))
    return rows


def table(rows):
    out = [f"{'skirt':>8s} {'cavitation':>15s} {'h_min [um]':>11s} {'at [deg]':>9s} {'p_h,max':>8s} {'P_c,max':>8s} "
           f"{'F_c,max':>8s} {'E_h [J]':>8s} {'E_c [J]':>8s} {'contact [deg]':>34s} {'converged':>9s}"
           f"   | paper: h_min, at, contact"]
    nan = float("nan")
    for (elastic, cav), s in rows:
        p = PAPER[(elastic, cav)]
        out.append(f"{'elastic' if elastic else 'rigid':>8s} {cav:>15s} {s.get('h_min_um', nan):11.3f} "
                   f"{s.get('h_min_crank_deg', nan):9g} {s.get('p_h_max_MPa', nan):8.2f} {s.get('p_c_max_MPa', nan):8.2f} "
                   f"{s.get('F_c_max_N', nan):8.0f} {s.get('E_h_J', nan):8.2f} {s.get('E_c_J', nan):8.2f} "
                   f"{str(s.get('contact_ranges_deg')):>34s} "
                   f"{str(s['converged']):>9s}   | {p[0] if p[0] else '-'}, {p[1]}, {p[2]}")
    return "\n".join(out)


if __name__ == "__main__":
    over = presets.from_argv([a for a in sys.argv if a != "--rigid"])   # it runs both skirts
    print(table(run(**over)))

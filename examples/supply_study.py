"""The default case fed a thinner oil layer on the bore (``lubricant.supply_film``): flooded,
30, 15 and 8 um at every inlet, and 15 um at the top edge alone (``supply_edges = "top"``), on
19x11 at 4 deg (about 2 minutes). Prints the energies and draws the skirt's share in full film
and the peak contact pressure over the cycle (docs/img/supply.png):

    python examples/supply_study.py [FIGURE.png]
"""

from __future__ import annotations

import sys

from taichi_lube import load_config, simulate

SUPPLIES = ((None, "both"), ("30 um", "both"), ("15 um", "both"), ("8 um", "both"), ("15 um", "top"))
COARSE = {"numerics.grid_theta": 19, "numerics.grid_axial": 11, "numerics.crank_step": 4}


def main(figure=None):
    runs = {}
    print("| oil layer | h_min [um] | E_h [J] | E_c [J] | E_f [J] | film p_max [MPa] | P_c,max [MPa] |")
    print("|---|---|---|---|---|---|---|")
    for supply, edges in SUPPLIES:
        over = dict(COARSE) if supply is None else {**COARSE, "lubricant.supply_film": supply,
                                                     "lubricant.supply_edges": edges}
        label = "flooded" if supply is None else supply + (", top edge" if edges == "top" else "")
        res = runs[label] = simulate(load_config(**over), build_progress=False)
        s = res.summary()
        print(f"| {label} | {s['h_min_um']:.3f} | {s['E_h_J']:.3f} | {s['E_c_J']:.3f} | "
              f"{s['E_f_J']:.3f} | {s['p_h_max_MPa']:.2f} | {s['p_c_max_MPa']:.2f} |")
    if figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), dpi=110, sharex=True)
        for label, res in runs.items():
            a1.plot(res.crank, res.array("wetted"), label=label)
            a2.plot(res.crank, res.array("p_c_max") / 1e6, label=label)
        a1.set_ylabel("skirt area in full film [-]")
        a2.set_ylabel("contact P_c,max [MPa]")
        a2.set_xlabel("crank angle [deg]")
        a1.legend(title="oil layer on the bore", fontsize=8)
        for ax in (a1, a2):
            ax.grid(alpha=0.3)
        a1.set_title("The default case (19x11, 4 deg) fed a thinner oil layer")
        fig.tight_layout()
        fig.savefig(figure)
    return runs


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

"""A bore distorted asymmetrically, on the full circumference (``numerics.domain = "full"``).

The default case, and the same with a bore whose second Fourier order is turned 45 deg out of
the thrust plane (``b_2 sin 2 theta``, uniform over height: the half domain cannot hold it). Prints
the energies and the minimum film of both, and draws the film pressure over 0 to 360 deg at the
crank angle of the largest contact force (docs/img/asymmetric_bore.png):

    python examples/asymmetric_bore.py [--coarse] [--sin 5um] [FIGURE.png]
"""

from __future__ import annotations

import os
import sys
import tempfile

import numpy as np

from examples.presets import COARSE
from taichi_lube import load_config, simulate


def distortion_table(folder, sin_um):
    path = os.path.join(folder, "bore_sin2.csv")
    with open(path, "w") as f:
        f.write(f"height_mm,order,cos_um,sin_um\n0,2,0,{sin_um:g}\n70,2,0,{sin_um:g}\n")
    return path


def run(sin_um=5.0, coarse=False):
    over = dict(COARSE) if coarse else {}
    with tempfile.TemporaryDirectory() as tmp:
        cases = {"round bore": load_config(**over, **{"numerics.domain": "full"}),
                 f"bore + {sin_um:g} um sin 2 theta": load_config(**over, **{
                     "numerics.domain": "full", "bore.distortion": distortion_table(tmp, sin_um)})}
        return {name: simulate(case) for name, case in cases.items()}


def main(argv):
    coarse = "--coarse" in argv
    sin_um = 5.0
    if "--sin" in argv:
        sin_um = float(argv[argv.index("--sin") + 1].removesuffix("um"))
    rest = [a for i, a in enumerate(argv) if not a.startswith("--") and (i == 0 or argv[i - 1] != "--sin")]
    runs = run(sin_um, coarse)
    print(f"{'':28s} {'E_c [J]':>8s} {'E_f [J]':>8s} {'h_min [um]':>10s} {'P_c,max [MPa]':>14s}")
    for name, r in runs.items():
        s = r.summary()
        print(f"{name:28s} {s['E_c_J']:8.4f} {s['E_f_J']:8.3f} {s['h_min_um']:10.3f} {s['p_c_max_MPa']:14.3f}")
    if rest:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, len(runs), figsize=(11, 4), dpi=110, sharey=True, layout="constrained")
        ds = [r.to_dataset() for r in runs.values()]
        k = int(np.argmax(list(runs.values())[1].array("F_c")))
        crank = ds[1]["crank"].values[k]
        top = max(float((d["p"].values[k] + d["P_c"].values[k]).max()) for d in ds) / 1e6
        for ax, (name, d) in zip(axes, zip(runs, ds)):
            th, y = np.degrees(d["theta"].values), d["y"].values * 1e3
            th = np.where(th > 180.0, th - 360.0, th)           # the thrust side in the middle
            order = np.argsort(th)
            m = ax.pcolormesh(th[order], y, ((d["p"].values[k] + d["P_c"].values[k]) / 1e6)[order].T,
                              shading="auto", cmap="viridis", vmin=0.0, vmax=top)
            ax.set_title(f"{name}, {crank:.0f} deg")
            ax.set_xlabel("theta [deg] (0: thrust side; +/-90: the pin bosses)")
        axes[0].invert_yaxis()                                  # shared: once
        axes[0].set_ylabel("y [mm] from the skirt top")
        fig.colorbar(m, ax=list(axes), label="film + contact pressure [MPa]")
        fig.savefig(rest[0])


if __name__ == "__main__":
    main(sys.argv[1:])

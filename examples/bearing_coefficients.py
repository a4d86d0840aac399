"""A plain journal bearing by ``JournalBearing``: Raimondi and Boyd's full bearing at L/D = 1
(the Sommerfeld number and the friction variable over the eccentricity ratio), and the
stiffness and damping of a short one (L/D = 1/8) against the short bearing's closed forms.
Prints both tables and draws docs/img/bearing.png:

    python examples/bearing_coefficients.py [FIGURE.png]
"""

from __future__ import annotations

import sys

import numpy as np

from taichi_lube import JournalBearing
from taichi_lube.reference import ReferenceSolutions as RS

# Raimondi and Boyd (1958), L/D = 1: eps -> (S, (R/c) f), as tabulated (e.g. Shigley)
RAIMONDI_BOYD = {0.2: (0.631, 12.8), 0.4: (0.264, 5.79), 0.6: (0.121, 3.22), 0.8: (0.0446, 1.70),
                 0.9: (0.0188, 1.05)}
GEOMETRY = dict(radius="25 mm", clearance="50 um", viscosity="20 mPa s", speed="3000 rpm")


def full_bearing(eps=(0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)):
    """(eps, S, (R/c) f with a flooded cavity as Raimondi and Boyd take it, (R/c) f of the JFO film)."""
    b = JournalBearing(length="50 mm", **GEOMETRY)
    rows = []
    for e in eps:
        r = b.at(e, coefficients=False)
        rows.append((e, r.sommerfeld, r.friction_force_flooded * b.radius / b.clearance / r.load,
                     r.friction_variable))
    return np.array(rows)


def short_bearing(eps=(0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)):
    """(eps, K c/W, C c omega/W) of L/D = 1/8 (each 2x2, in the load's frame)."""
    b = JournalBearing(length=f"{50 / 8} mm", grid=(384, 33), **GEOMETRY)
    out = []
    for e in eps:
        r = b.at(e)
        out.append((e, r.K_bar, r.C_bar))
    return out


def main(figure=None):
    full = full_bearing()
    print("L/D = 1: eps, S, (R/c) f (flooded cavity), (R/c) f (JFO), Raimondi-Boyd S, (R/c) f")
    for e, S, f_fl, f_jfo in full:
        ref = RAIMONDI_BOYD.get(round(e, 2))
        tail = f"  {ref[0]:8.4f} {ref[1]:7.3f}" if ref else ""
        print(f"{e:4.2f} {S:8.4f} {f_fl:7.3f} {f_jfo:7.3f}{tail}")
    short = short_bearing()
    print("L/D = 1/8: eps, K c/W (xx xy yx yy), C c omega/W (xx xy yx yy); the closed forms below each")
    for e, K, C in short:
        Kb, Cb = RS.short_bearing_coefficients(e)
        print(f"{e:4.2f} " + " ".join(f"{v:7.3f}" for v in (*K.ravel(), *C.ravel())))
        print("     " + " ".join(f"{v:7.3f}" for v in (*Kb.ravel(), *Cb.ravel())))
    if figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
        a.semilogx(full[:, 1], full[:, 0], "-", label="eps (taichi-lube)")
        a.semilogx(*zip(*[(v[0], e) for e, v in RAIMONDI_BOYD.items()]), "o", label="eps (Raimondi-Boyd)")
        a.set_xlabel("Sommerfeld number S")
        a.set_ylabel("eccentricity ratio")
        a2 = a.twinx()
        a2.semilogx(full[:, 1], full[:, 2], "-", color="C2", label="(R/c) f, flooded cavity")
        a2.semilogx(full[:, 1], full[:, 3], "--", color="C2", label="(R/c) f, JFO film")
        a2.semilogx(*zip(*RAIMONDI_BOYD.values()), "s", color="C3", label="(R/c) f (Raimondi-Boyd)")
        a2.set_ylabel("friction variable (R/c) f")
        a.set_title("Full bearing, L/D = 1, fed at the largest gap")
        h1, l1 = a.get_legend_handles_labels()
        h2, l2 = a2.get_legend_handles_labels()
        a.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
        a.grid(alpha=0.3, which="both")
        e = np.linspace(0.15, 0.85, 100)
        closed = [RS.short_bearing_coefficients(v) for v in e]
        names = ("xx", "xy", "yx", "yy")
        for k, name in enumerate(names):
            i, j = divmod(k, 2)
            line, = b.plot(e, [K[i, j] for K, _ in closed], "-", lw=1, label=f"K{name} c/W")
            b.plot([s[0] for s in short], [s[1][i, j] for s in short], "o", color=line.get_color(), ms=4)
        for k, name in enumerate(("xx", "xy", "yy")):
            i, j = {"xx": (0, 0), "xy": (0, 1), "yy": (1, 1)}[name]
            line, = b.plot(e, [C[i, j] for _, C in closed], "--", lw=1, label=f"C{name} c omega/W")
            b.plot([s[0] for s in short], [s[2][i, j] for s in short], "s", color=line.get_color(), ms=4)
        b.set_ylim(-6, 12)
        b.set_xlabel("eccentricity ratio")
        b.set_ylabel("dimensionless coefficient")
        b.set_title("L/D = 1/8: film solve (markers), short bearing (lines)")
        b.legend(fontsize=8, ncol=2)
        b.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(figure)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

"""PNG figures of a cycle result, in the manner of the paper: ``report(result, out_dir)``.

Figures (file names are the keys of ``FIGURES``, plus one pressure map per chosen angle):
minimum film against crank angle (with the waviness amplitude), the eccentricities, the
lateral loads (film and contact), the friction forces, and maps of the total pressure over
(theta, y) at chosen crank angles. Other studies can draw their comparisons with
``curves(...)``.
"""

from __future__ import annotations

import os

import numpy as np

from .scene import load_result

FIGURES = ("h_min.png", "eccentricities.png", "loads.png", "friction.png")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path):
    """Lay out, write and close a figure; return its path."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def curves(path, x, ys, xlabel, ylabel, title=""):
    """One figure of several curves ``ys`` = {label: values} against ``x``, written to ``path``."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for label, v in ys.items():
        ax.plot(x, v, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    if len(ys) > 1:
        ax.legend()
    return save(fig, path)


def report(result, out_dir, angles=(360.0, 395.0, 450.0)):
    """Write the figures into ``out_dir``; return their paths."""
    res = load_result(result) if not hasattr(result, "ds") else result
    os.makedirs(out_dir, exist_ok=True)
    crank = res.crank
    om = res.summary["case"]["surface"]["waviness_amplitude"]
    paths = []
    h = {"h_min": res.series("h_min") * 1e6}
    if om > 0:
        h["waviness amplitude"] = np.full(crank.size, om * 1e6)
    paths.append(curves(os.path.join(out_dir, "h_min.png"), crank, h, "crank angle [deg]", "minimum film [um]",
                        "Minimum film thickness"))
    paths.append(curves(os.path.join(out_dir, "eccentricities.png"), crank,
                        {"e_t (top)": res.series("e_t") * 1e6, "e_b (bottom)": res.series("e_b") * 1e6},
                        "crank angle [deg]", "eccentricity [um] (negative: thrust side)", "Piston secondary motion"))
    paths.append(curves(os.path.join(out_dir, "loads.png"), crank,
                        {"film F_h": res.series("F_h") / 1e3, "contact F_c": res.series("F_c") / 1e3,
                         "side force": res.series("F_side") / 1e3},
                        "crank angle [deg]", "lateral force [kN]", "Lateral loads on the skirt"))
    paths.append(curves(os.path.join(out_dir, "friction.png"), crank,
                        {"hydrodynamic F_fh": res.series("F_f"), "contact F_fc": res.series("F_fc")},
                        "crank angle [deg]", "friction force [N]", "Skirt friction"))
    if res.has_fields():
        plt = _pyplot()
        theta, y = np.degrees(res.ds["theta"].values), res.ds["y"].values * 1e3
        ptot = res.total_pressure()
        for a in angles:
            i = int(np.argmin(np.abs(crank - a)))
            fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
            m = ax.pcolormesh(theta, y, ptot[i].T / 1e6, shading="auto", cmap="viridis")
            fig.colorbar(m, ax=ax, label="film + contact pressure [MPa]")
            ax.set_xlabel("theta [deg] (0: thrust side)")
            ax.set_ylabel("y [mm] from the skirt top")
            ax.invert_yaxis()
            ax.set_title(f"Skirt pressure at {crank[i]:g} deg")
            paths.append(save(fig, os.path.join(out_dir, f"pressure_{crank[i]:g}deg.png")))
    return paths

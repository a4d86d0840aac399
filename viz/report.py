"""PNG figures of a cycle result, in the manner of the paper: ``report(result, out_dir)``.

Figures (file names are the keys of ``FIGURES``, plus one pressure map per chosen angle):
minimum film against crank angle (with the waviness amplitude), the eccentricities, the
lateral loads (film and contact), the friction forces, and maps of the total pressure over
(theta, y) at chosen crank angles; ``slap.png`` (the pin's lateral speed and the kinetic energy
of the secondary motion, each change of side's impact marked) where the result has its series;
where the run has contact, ``MIXED_FIGURES`` too. Other studies can draw their comparisons with
``curves(...)``.
"""

from __future__ import annotations

import contextvars
import os

import numpy as np

from .scene import load_result

FIGURES = ("h_min.png", "eccentricities.png", "loads.png", "friction.png")
MIXED_FIGURES = ("contact.png", "energy.png")
"""Added where the run has asperity contact: the paper's figures for mixed lubrication (its
Figs. 11-14), the contact pressure and friction against crank angle with the contact ranges
shaded, and the split of the friction loss."""


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_NOTE = contextvars.ContextVar("note", default=None)
"""What every figure of the report in progress shows above it: its result's warning (not
converged, failed), None for a converged run."""


def save(fig, path):
    """Lay out, write and close a figure; return its path."""
    import matplotlib.pyplot as plt

    note = _NOTE.get()
    if note:
        fig.suptitle(note, color="#b00020", fontsize=9, wrap=True)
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
    token = _NOTE.set(res.warning)
    try:
        return _figures(res, out_dir, angles)
    finally:
        _NOTE.reset(token)


def _figures(res, out_dir, angles):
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
    if "E_kin" in res.ds and res.summary.get("slap") is not None:
        paths.append(slap_figure(res, out_dir))
    if float(np.max(res.series("p_c_max"))) > 0.0:
        paths += mixed_figures(res, out_dir)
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


def slap_figure(res, out_dir):
    """``slap.png``: the pin's lateral speed and the kinetic energy of the secondary motion
    against crank angle, each change of side's impact marked (the summary's ``slap``)."""
    plt = _pyplot()
    crank, events = res.crank, res.summary["slap"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), dpi=110, sharex=True)
    a1.plot(crank, res.series("v_pin") * 1e3, color="C0")
    a1.set_ylabel("pin lateral speed [mm/s]\n(+ toward anti-thrust)")
    a2.plot(crank, res.series("E_kin") * 1e3, color="C1")
    a2.set_ylabel("kinetic energy [mJ]")
    a2.set_xlabel("crank angle [deg]")
    for ev in events:
        for ax, v in ((a1, ev["v_impact_m_s"] * 1e3), (a2, ev["E_kin_J"] * 1e3)):
            ax.plot([ev["impact_crank_deg"]], [v], "v", color="C3")
        a2.annotate(f"to {ev['to']}\n{ev['E_kin_J'] * 1e3:.3g} mJ", (ev["impact_crank_deg"], ev["E_kin_J"] * 1e3),
                    textcoords="offset points", xytext=(4, 4), fontsize=8)
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    a1.set_title("Piston slap: impacts (triangles) at each change of side")
    return save(fig, os.path.join(out_dir, "slap.png"))


def mixed_figures(res, out_dir):
    """``MIXED_FIGURES`` of a result with contact; return their paths."""
    plt = _pyplot()
    crank, s = res.crank, res.summary
    ranges = s.get("contact_ranges_deg") or []
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), dpi=110, sharex=True)
    a1.plot(crank, res.series("p_c_max") / 1e6, color="C3", label="contact P_c,max")
    a1.plot(crank, res.series("p_max") / 1e6, color="C0", label="film p_max")
    a1.set_ylabel("pressure [MPa]")
    a2.plot(crank, res.series("F_fc"), color="C3", label="contact F_fc")
    a2.plot(crank, res.series("F_f"), color="C0", label="hydrodynamic F_fh")
    a2.set_ylabel("friction force [N]")
    a2.set_xlabel("crank angle [deg]")
    for ax in (a1, a2):
        for lo, hi in ranges:
            ax.axvspan(lo, hi, color="C3", alpha=0.12, lw=0)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    a1.set_title("Mixed lubrication: contact pressure and friction (shaded: contact ranges)")
    paths = [save(fig, os.path.join(out_dir, "contact.png"))]
    E = [s.get("E_h_J"), s.get("E_c_J")]
    if all(v is not None and np.isfinite(v) for v in E):
        fig, ax = plt.subplots(figsize=(5, 4), dpi=110)
        bars = ax.bar(["hydrodynamic E_h", "contact E_c"], E, color=["C0", "C3"])
        total = E[0] + E[1]
        for b, v in zip(bars, E):
            ax.annotate(f"{v:.3g} J ({100 * v / total:.1f}%)", (b.get_x() + b.get_width() / 2, v),
                        ha="center", va="bottom")
        ax.set_ylabel("friction loss per cycle [J]")
        ax.set_title(f"Energy split: E_f = {total:.3g} J")
        ax.set_ylim(0, 1.15 * max(E))
        paths.append(save(fig, os.path.join(out_dir, "energy.png")))
    return paths

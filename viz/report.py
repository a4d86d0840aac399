"""PNG figures of a cycle result, in the manner of the paper: ``report(result, out_dir)``.

Figures (file names are the keys of ``FIGURES``, plus one pressure map per chosen angle):
minimum film against crank angle (with the waviness amplitude), the eccentricities, the
lateral loads (film and contact), the friction forces, each crank-angle plot marked at TDC,
BDC and firing TDC; and maps of the film pressure and, beside it, the contact pressure over
(theta, y) at chosen crank angles, one colour scale per quantity over all the angles (written
into each PNG's text as ``film_pressure_max_MPa`` and ``contact_pressure_max_MPa``), the relief
and windows grey (no skirt); ``slap.png`` (the pin's lateral speed and the kinetic energy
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


def save(fig, path, text=None):
    """Lay out, write and close a figure; return its path. ``text``: {key: value} written into
    the PNG's text chunks (what the figure's scales are, for a reader)."""
    import matplotlib.pyplot as plt

    note = _NOTE.get()
    if note:
        fig.suptitle(note, color="#b00020", fontsize=9, wrap=True)
    fig.tight_layout()
    fig.savefig(path, metadata=text)
    plt.close(fig)
    return path


STROKES = ((0.0, "TDC"), (180.0, "BDC"), (360.0, "firing TDC"), (540.0, "BDC"), (720.0, "TDC"))
"""The dead centres a crank-angle axis is marked at (0 deg: TDC of intake)."""


def mark_strokes(ax):
    """Dotted lines and labels at the dead centres within the axis's crank range."""
    lo, hi = ax.get_xlim()
    for deg, name in STROKES:
        if lo <= deg <= hi:
            ax.axvline(deg, color="0.45", lw=0.8, ls=":", zorder=0)
            ax.annotate(name, (deg, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -10),
                        textcoords="offset points", fontsize=7, color="0.35")


def curves(path, x, ys, xlabel, ylabel, title=""):
    """One figure of several curves ``ys`` = {label: values} against ``x``, written to ``path``;
    a crank-angle axis (``xlabel`` starting "crank angle") gets the dead centres marked."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for label, v in ys.items():
        ax.plot(x, v, label=label)
    if xlabel.startswith("crank angle"):
        mark_strokes(ax)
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
        paths += pressure_maps(res, out_dir, angles)
    return paths


def map_steps(crank, angles):
    """The recorded step nearest each asked angle: [(asked, index)]."""
    return [(float(a), int(np.argmin(np.abs(crank - a)))) for a in angles]


def map_panel(fig, ax, theta_deg, y_mm, field, dry, top, cmap, what):
    """One map of ``field`` [Pa] over (theta, y) on ``ax``: 0 to ``top`` [Pa] on ``cmap`` with
    its colour bar in MPa, the nodes ``dry`` (no skirt) grey; theta across, y down the axis
    (the caller inverts a shared y axis once)."""
    import matplotlib.pyplot as plt

    cm = plt.get_cmap(cmap).copy()
    cm.set_bad("0.8")
    m = ax.pcolormesh(theta_deg, y_mm, np.ma.masked_where(dry, field / 1e6).T, shading="auto", cmap=cm,
                      vmin=0.0, vmax=max(top, 1.0) / 1e6)          # 1 Pa: a scale where none is
    fig.colorbar(m, ax=ax, label=f"{what} [MPa]")
    return m


def pressure_maps(res, out_dir, angles):
    """``pressure_<deg>deg.png`` per angle: the film pressure and the contact pressure over
    (theta, y), side by side, each on one colour scale over all the angles (0 to the largest
    over them), the nodes without film (relief, windows) grey. An angle between recorded steps
    takes the nearest, and its title says so."""
    plt = _pyplot()
    crank = res.crank
    theta, y = np.degrees(res.ds["theta"].values), res.ds["y"].values * 1e3
    dry = res.ds["relief"].values.astype(bool) if "relief" in res.ds else np.zeros((theta.size, y.size), bool)
    film, contact = res.ds["p"].values, res.ds["P_c"].values
    steps = map_steps(crank, angles)
    tops = [max(float(a[i].max()) for _, i in steps) for a in (film, contact)]
    paths = []
    for asked, i in steps:
        fig, axes = plt.subplots(1, 2, figsize=(10, 4), dpi=110, sharey=True)
        for ax, field, top, cmap, what in zip(axes, (film, contact), tops, ("viridis", "magma"),
                                              ("film pressure", "contact pressure")):
            map_panel(fig, ax, theta, y, field[i], dry, top, cmap, what)
            ax.set_xlabel("theta [deg] (0: thrust side; grey: no skirt)")
            near = "" if abs(crank[i] - asked) < 1e-9 else f"\n(the step nearest {asked:g} deg)"
            ax.set_title(f"{what} at {crank[i]:g} deg{near}", fontsize=10)
        axes[0].set_ylabel("y [mm] from the skirt top")
        axes[0].invert_yaxis()                              # shared: once
        # a run's warning (save) takes the figure's title; the scales' note stays below the maps
        fig.text(0.5, 0.005, f"one scale per quantity over {', '.join(f'{crank[j]:g}' for _, j in steps)} deg",
                 ha="center", va="bottom", fontsize=8, color="0.3")
        paths.append(save(fig, os.path.join(out_dir, f"pressure_{crank[i]:g}deg.png"),
                          text={"film_pressure_max_MPa": f"{tops[0] / 1e6:.6g}",
                                "contact_pressure_max_MPa": f"{tops[1] / 1e6:.6g}",
                                "crank_deg": f"{crank[i]:g}", "asked_deg": f"{asked:g}"}))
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
        mark_strokes(ax)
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
        mark_strokes(ax)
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

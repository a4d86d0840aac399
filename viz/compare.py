"""Two or more runs side by side in one report: ``compare([a.nc, b.nc], out_dir)``.

Figures:

- ``compare_series.png``: the minimum film, the eccentricities (e_t solid, e_b dashed), the
  contact force and the friction forces (film solid, contact dashed) of every run overlaid
  against crank angle, the dead centres marked;
- ``compare_energy.png``: each run's friction loss split into film (E_h) and contact (E_c);
- ``compare_maps_<deg>deg.png`` per crank angle: one row per run, its film pressure and its
  contact pressure side by side, every run's map of a quantity on one colour scale over all the
  runs and angles (written into the PNG's text as ``film_pressure_max_MPa`` and
  ``contact_pressure_max_MPa``), the relief grey. Each run draws its own grid; an angle between
  a run's steps takes its nearest step, which the row's title names.

Each run's label is its results folder's name unless ``labels`` are given.
"""

from __future__ import annotations

import os

import numpy as np

from .report import _pyplot, map_panel, map_steps, mark_strokes, save
from .scene import load_result


def _label(path):
    folder = os.path.basename(os.path.dirname(os.path.abspath(str(path))))
    return folder or os.path.basename(str(path))


def compare(results, out_dir, labels=None, angles=(360.0, 395.0, 450.0)):
    """Write the comparison figures of ``results`` (paths to results.nc, two or more) into
    ``out_dir``; return their paths."""
    results = list(results)
    if len(results) < 2:
        raise ValueError(f"compare: expected two or more results.nc, got {len(results)}")
    if labels is not None and len(labels) != len(results):
        raise ValueError(f"--labels: {len(labels)} label(s) for {len(results)} results; give one per result")
    runs = [load_result(r) for r in results]          # every one read and checked before anything is written
    labels = list(labels) if labels is not None else [_label(r) for r in results]
    if len(set(labels)) != len(labels):
        labels = [f"{k + 1}: {lab}" for k, lab in enumerate(labels)]
    os.makedirs(out_dir, exist_ok=True)
    paths = [series_figure(runs, labels, out_dir), energy_figure(runs, labels, out_dir)]
    if all(r.has_fields() for r in runs):
        paths += maps_figures(runs, labels, out_dir, angles)
    return paths


def series_figure(runs, labels, out_dir):
    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), dpi=110, sharex=True)
    for k, (res, lab) in enumerate(zip(runs, labels)):
        c, colour = res.crank, f"C{k % 10}"
        axes[0].plot(c, res.series("h_min") * 1e6, color=colour, label=lab)
        axes[1].plot(c, res.series("e_t") * 1e6, color=colour, label=f"{lab}: e_t")
        axes[1].plot(c, res.series("e_b") * 1e6, color=colour, ls="--", label=f"{lab}: e_b")
        axes[2].plot(c, res.series("F_c"), color=colour, label=lab)
        axes[3].plot(c, res.series("F_f"), color=colour, label=f"{lab}: film")
        axes[3].plot(c, res.series("F_fc"), color=colour, ls="--", label=f"{lab}: contact")
    for ax, ylabel in zip(axes, ("minimum film [um]", "eccentricity [um]\n(solid e_t, dashed e_b)",
                                 "contact force F_c [N]", "friction [N]\n(solid film, dashed contact)")):
        ax.set_ylabel(ylabel)
        mark_strokes(ax)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("crank angle [deg]")
    axes[0].set_title("Runs compared")
    return save(fig, os.path.join(out_dir, "compare_series.png"))


def energy_figure(runs, labels, out_dir):
    plt = _pyplot()
    E_h = np.array([float(r.summary.get("E_h_J") or 0.0) for r in runs])
    E_c = np.array([float(r.summary.get("E_c_J") or 0.0) for r in runs])
    fig, ax = plt.subplots(figsize=(max(5, 1.4 * len(runs) + 2), 4), dpi=110)
    x = np.arange(len(runs))
    ax.bar(x, E_h, color="C0", label="film E_h")
    ax.bar(x, E_c, bottom=E_h, color="C3", label="contact E_c")
    for k in range(len(runs)):
        total = E_h[k] + E_c[k]
        share = 100 * E_c[k] / total if total > 0 else 0.0
        ax.annotate(f"{total:.3g} J\n(contact {share:.1f}%)", (x[k], total), ha="center", va="bottom", fontsize=8)
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylabel("friction loss per cycle [J]")
    ax.set_ylim(0, 1.2 * max(float((E_h + E_c).max()), 1e-12))
    ax.legend(fontsize=8)
    ax.set_title("Energy split per run")
    return save(fig, os.path.join(out_dir, "compare_energy.png"))


def maps_figures(runs, labels, out_dir, angles):
    plt = _pyplot()
    steps = [map_steps(r.crank, angles) for r in runs]
    tops = [max(max(float(r.ds[name].values[i].max()) for _, i in st) for r, st in zip(runs, steps))
            for name in ("p", "P_c")]
    paths = []
    for j, asked in enumerate(float(a) for a in angles):
        fig, axes = plt.subplots(len(runs), 2, figsize=(10, 2.9 * len(runs) + 0.6), dpi=110, squeeze=False)
        for row, (res, lab, st) in enumerate(zip(runs, labels, steps)):
            i = st[j][1]
            theta, y = np.degrees(res.ds["theta"].values), res.ds["y"].values * 1e3
            dry = res.relief
            near = "" if abs(res.crank[i] - asked) < 1e-9 else f" (nearest step to {asked:g})"
            for ax, name, top, cmap, what in zip(axes[row], ("p", "P_c"), tops, ("viridis", "magma"),
                                                 ("film pressure", "contact pressure")):
                map_panel(fig, ax, theta, y, res.ds[name].values[i], dry, top, cmap, what)
                ax.invert_yaxis()
                ax.set_title(f"{lab}: {what} at {res.crank[i]:g} deg{near}", fontsize=9)
                ax.set_ylabel("y [mm] from the skirt top")
            if row == len(runs) - 1:
                for ax in axes[row]:
                    ax.set_xlabel("theta [deg] (0: thrust side; grey: no skirt)")
        fig.text(0.5, 0.005, "one scale per quantity over every run and "
                 f"{', '.join(f'{a:g}' for a in angles)} deg", ha="center", va="bottom", fontsize=8, color="0.3")
        paths.append(save(fig, os.path.join(out_dir, f"compare_maps_{asked:g}deg.png"),
                          text={"film_pressure_max_MPa": f"{tops[0] / 1e6:.6g}",
                                "contact_pressure_max_MPa": f"{tops[1] / 1e6:.6g}", "asked_deg": f"{asked:g}",
                                "runs": " | ".join(labels)}))
    return paths

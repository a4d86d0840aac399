"""Figures of a sweep: chosen metrics of ``DIR/summary.csv`` against each swept parameter
(``taichi-lube sweep-report DIR``). A parameter's value is plotted by its number (in the unit
it was written in); the other parameters label the curves."""

from __future__ import annotations

import csv
import os

import numpy as np

from .report import _pyplot, save

DEFAULT_METRICS = ("h_min_um", "E_f_J", "E_c_over_E_f", "p_c_max_MPa")


def _number(v):
    try:
        return float(str(v).split()[0])
    except (ValueError, IndexError):
        return np.nan


def sweep_report(out_dir, metrics=DEFAULT_METRICS, fig_dir=None):
    path = os.path.join(out_dir, "summary.csv")
    if not os.path.exists(path):
        raise ValueError(f"{out_dir!r}: no summary.csv; run `taichi-lube sweep` into it first")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path!r}: no finished case to plot")
    cols = list(rows[0])
    params = [c for c in cols if "." in c]                   # swept dotted keys
    missing = [m for m in metrics if m not in cols]
    if missing:
        raise ValueError(f"metric {missing[0]!r} is not in {path}; metrics there: "
                         f"{', '.join(c for c in cols if c != 'case' and c not in params)}")
    fig_dir = fig_dir or os.path.join(out_dir, "figures")
    os.makedirs(fig_dir, exist_ok=True)
    plt = _pyplot()
    written = []
    for p in params:
        others = [q for q in params if q != p]
        groups = {}
        for r in rows:
            groups.setdefault(tuple(r[q] for q in others), []).append(r)
        for m in metrics:
            fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
            for label, rs in groups.items():
                rs = sorted(rs, key=lambda r: _number(r[p]))
                ax.plot([_number(r[p]) for r in rs], [float(r[m] or "nan") for r in rs], "o-",
                        label=", ".join(f"{q}={v}" for q, v in zip(others, label)) or None)
            ax.set_xlabel(p)
            ax.set_ylabel(m)
            ax.grid(alpha=0.3)
            if others:
                ax.legend(fontsize=7)
            written.append(save(fig, os.path.join(fig_dir, f"{m}_vs_{p}.png")))
    return written

"""The compliance at the skirt's free lower edge, each grid on its own FE model.

At a small waviness amplitude the contact sits on the free lower edge's node row, a line load
there on every grid (docs/validation.md, "Contact that converges with the grid"). A line load on
the surface of a 3-D elastic body opens it without bound under the load (a logarithm of the
load's width), which would keep the contact's share moving with the grid. This script measures
what the built-in FE models do (they converge: at first order under the edge row's load, at
second under the band's, refining the axis alone; docs/validation.md): on each grid, with its own FE model (built or read from
the cache), the opening at theta = 0 under

- a line load: a force spread evenly along the edge row over theta 0 to ``--arc``;
- a band load: the same force as a uniform pressure over the same arc and the lowest ``--band`` of skirt,

for the skirt, the barrel and their sum (the contact's compliance with the default
``numerics.deformation_load = "total"``), with each opening's change from the grid before and
the observed order of the changes. The loads are consistent (trapezoid weights over the loaded
nodes): the arc and the band must fall on nodes of the coarsest grid.

    python examples/edge_compliance.py [--grids 19x11,37x21,73x41,145x81] [--arc 40] [--band 7mm]
                                       [--set key=value ...]

The 145x81 models take minutes to build and about 1 GB of cache each.
"""

from __future__ import annotations

import argparse
import math

try:
    from .arguments import case_overrides, grid_series
except ImportError:                 # run as a script
    from arguments import case_overrides, grid_series

import numpy as np


def edge_openings(grid, arc, band, overrides=()):
    """``{(load, body): opening [m/N]}`` at the edge node at theta = 0 on ``grid`` (nt, ny), for
    ``load`` "line" and "band" (module docstring; ``arc`` [rad], ``band`` [m]) and ``body``
    "skirt", "barrel" and "sum"."""
    from taichi_lube import load_config
    from taichi_lube.film.skirt import SkirtGrid
    from taichi_lube.grid import trapezoid_weights
    from taichi_lube.solid import compliance as cp
    from taichi_lube.solid.deformation import fe_models

    case = load_config(None, **{"numerics.grid_theta": grid[0], "numerics.grid_axial": grid[1],
                                "compliance.fe_grid": "film", **dict(overrides)})
    g = SkirtGrid.from_case(case)
    on_arc = g.theta <= arc * (1 + 1e-9)
    in_band = g.y >= g.L - band * (1 + 1e-9)
    for what, nodes, span in (("arc", g.theta[on_arc], arc), ("band", g.y[in_band], band)):
        if abs((nodes[-1] - nodes[0]) - span) > 1e-9 * max(span, 1e-12):
            raise SystemExit(f"edge_compliance: the {what} does not end on a node of {grid[0]}x{grid[1]}; "
                             "expected one that the coarsest grid's spacing divides")
    w_arc = g.R * trapezoid_weights(g.theta[on_arc])             # [m] along the arc
    line = np.zeros((g.theta.size, g.y.size))
    line[on_arc, -1] = w_arc / w_arc.sum()                       # 1 N along the edge row
    band_load = np.zeros_like(line)
    band_load[np.ix_(on_arc, in_band)] = np.outer(w_arc, trapezoid_weights(g.y[in_band]))
    band_load /= band_load.sum()                                 # 1 N, uniform pressure
    models, _ = fe_models(case, g)
    out = {}
    for body, part in (("skirt", "skirt"), ("barrel", "liner")):
        shell, th, y, loaded = models[part]
        C, _, _ = cp.cached_shell_compliance(shell, th, y, loaded=loaded, progress=None)
        for name, F in (("line", line), ("band", band_load)):
            out[name, body] = float(C[g.y.size - 1] @ F.ravel())     # row of node (0, ny - 1)
        del C
    for name in ("line", "band"):
        out[name, "sum"] = out[name, "skirt"] + out[name, "barrel"]
    return out


def table(grids, rows):
    """Markdown: each opening [um/kN] per grid, its change from the grid before and the
    observed order of successive changes."""
    keys = [(n, b) for n in ("line", "band") for b in ("skirt", "barrel", "sum")]
    out = ["| grid | " + " | ".join(f"{n}, {b} [um/kN] | change" for n, b in keys) + " |",
           "|---" * (1 + 2 * len(keys)) + "|"]
    for k, (g, r) in enumerate(zip(grids, rows)):
        cells = []
        for key in keys:
            ch = "-" if k == 0 else f"{100 * (r[key] - rows[k - 1][key]) / rows[-1][key]:+.2f}%"
            cells.append(f"{1e9 * r[key]:.4f} | {ch}")
        out.append(f"| {g[0]}x{g[1]} | " + " | ".join(cells) + " |")
    if len(rows) >= 3:
        cells = []
        for key in keys:
            d = [rows[k][key] - rows[k - 1][key] for k in range(1, len(rows))]
            cells += [", ".join(f"{math.log2(abs(a / b)):.2f}" if a * b > 0 else "-" for a, b in zip(d, d[1:])), ""]
        out.append("| observed order | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", default="19x11,37x21,73x41,145x81",
                    help="film grids, coarse to fine, each twice the cells of the last (default %(default)s; "
                         "three or more give the observed order)")
    ap.add_argument("--arc", type=float, default=40.0, help="the loads' arc from theta = 0 [deg] (default %(default)s)")
    ap.add_argument("--band", default="7mm", help="the band load's height above the lower edge, with its unit "
                    "(default %(default)s)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case override, as taichi-lube run --set (repeatable)")
    a = ap.parse_args(argv)
    from taichi_lube.units import to_si

    grids = grid_series(ap, a.grids, "19x11,37x21")
    try:
        band = to_si("--band", a.band, "length")
    except ValueError as err:
        ap.error(str(err))
    if not 0.0 < a.arc <= 180.0 or band <= 0.0:
        ap.error(f"--arc={a.arc!r}, --band={a.band!r}: expected an arc in (0, 180] deg and a band above 0")
    overrides = case_overrides(ap, a.set)
    print(f"Openings at the free lower edge, theta = 0, under 1 kN over theta 0 to {a.arc:g} deg "
          f"(line: on the edge row; band: the lowest {a.band})"
          + "".join(f", {k}={v}" for k, v in overrides) + "\n")
    print(table(grids, [edge_openings(g, math.radians(a.arc), band, overrides) for g in grids]))


if __name__ == "__main__":
    main()

"""The rigid skirt film's own grid error at one piston position.

At a small waviness amplitude the contact carries what the film leaves of the side force, under
1% of it, so the contact's grid error is the film load's grid error magnified about a hundred
times. This script measures the film's part alone: the default case's skirt made rigid, one
steady sliding film solve at the eccentricities given, on grids each twice the cells of the
last (37x21 to 289x161 by default), with each load's change from the grid before, its observed
order and its change as a share of the finest value.

    python examples/film_error.py [--e-top -14um] [--e-bottom -26um] [--speed -8]
                                  [--grids 37x21,73x41,145x81,289x161] [--set key=value ...]

The eccentricities are those of docs/model.md eq. 4 (+ toward the anti-thrust side); the
defaults put the least gap 2 um above the default waviness amplitude, the piston sliding down.
"""

from __future__ import annotations

import argparse
import math

try:
    from .arguments import case_overrides, grid_series
except ImportError:                 # run as a script
    from arguments import case_overrides, grid_series


def film_loads_on(grid, e_top, e_bottom, speed, overrides=()):
    """(least gap [m], lateral load F [N], moment M [N m], friction F_f [N], cavity share) of
    the default case's rigid skirt film on ``grid`` (nt, ny) at the eccentricities [m], sliding
    at ``speed`` [m/s] (+ up), steady, to tol 1e-10."""
    from taichi_lube import load_config
    from taichi_lube.engine.models import RigidSkirt
    from taichi_lube.engine.setup import RunSetup
    from taichi_lube.film import solve

    case = load_config(None, **{"numerics.grid_theta": grid[0], "numerics.grid_axial": grid[1],
                                "numerics.elastic": False, **dict(overrides)})
    setup = RunSetup.from_case(case, build_progress=False)
    h = setup.grid.thickness(setup.clearance, e_top, e_bottom)
    sol = solve(setup.problem, h, (0.0, speed), tol=1e-10)
    loads = RigidSkirt(setup).film_loads(h, sol, speed)         # what the cycle takes of a film
    return float(h.min()), loads.F, loads.M, loads.F_f, float((sol.g < 1.0).mean())


def table(grids, rows):
    """Markdown: each load per grid, its change from the grid before (% of the finest value)
    and, with three grids or more, the observed order of each pair of changes."""
    names = ("F [N]", "M [N m]", "F_f [N]")
    out = ["| grid | h_min [um] | cavity | " + " | ".join(f"{n} | change" for n in names) + " |",
           "|---" * (3 + 2 * len(names)) + "|"]
    for k, (g, r) in enumerate(zip(grids, rows)):
        cells = []
        for q in range(3):
            v = r[1 + q]
            ch = "-" if k == 0 else f"{100 * (v - rows[k - 1][1 + q]) / rows[-1][1 + q]:+.3f}%"
            cells.append(f"{v:.6g} | {ch}")
        out.append(f"| {g[0]}x{g[1]} | {1e6 * r[0]:.3f} | {r[4]:.3f} | " + " | ".join(cells) + " |")
    if len(rows) >= 3:
        orders = []
        for q in range(3):
            d = [rows[k][1 + q] - rows[k - 1][1 + q] for k in range(1, len(rows))]
            orders.append(", ".join(f"{math.log2(abs(a / b)):.2f}" if a * b > 0 else "-" for a, b in zip(d, d[1:])))
        cells = ["observed order", "", ""] + [c for o in orders for c in (o, "")]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--e-top", default="-14um", help="eccentricity of the skirt's top, with its unit "
                    "(+ toward the anti-thrust side; default %(default)s)")
    ap.add_argument("--e-bottom", default="-26um", help="eccentricity of the skirt's bottom (default %(default)s)")
    ap.add_argument("--speed", type=float, default=-8.0, help="piston speed [m/s], + up (default %(default)s)")
    ap.add_argument("--grids", default="37x21,73x41,145x81,289x161",
                    help="film grids, coarse to fine, each twice the cells of the last (default %(default)s; "
                         "three or more give the observed order)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case override, as taichi-lube run --set (repeatable)")
    a = ap.parse_args(argv)
    from taichi_lube.units import to_si

    grids = grid_series(ap, a.grids)
    try:
        e_top, e_bottom = to_si("--e-top", a.e_top, "length"), to_si("--e-bottom", a.e_bottom, "length")
    except ValueError as err:
        ap.error(str(err))
    overrides = case_overrides(ap, a.set)
    print(f"The default case's skirt, rigid, at e_top {a.e_top}, e_bottom {a.e_bottom}, sliding at {a.speed:g} m/s"
          + "".join(f", {k}={v}" for k, v in overrides) + ": one steady film solve a grid\n")
    print(table(grids, [film_loads_on(g, e_top, e_bottom, a.speed, overrides) for g in grids]))


if __name__ == "__main__":
    main()

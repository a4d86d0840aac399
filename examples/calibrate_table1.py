"""Fit the default case's unpublished inputs to the paper's Table 1, and nothing else.

The paper (Benbrik et al. 2025) gives its skirt profile's kind (a barrel, a fourth-degree
polynomial, a convergent-divergent gap), not its coefficients; nor the oil's viscosity at the
skirt. Those set the smooth skirt's minimum film, so they are fitted here on Table 1 (the
smooth elastic skirt, Omega = 0, at 600 to 2000 rpm), and every other result of the paper is
then a prediction (docs/validation.md, "The calibrated baseline").

The fitted inputs, within their plausible ranges (docs/inputs.md):

- ``top_drop``, ``bottom_drop`` [um]: the barrel's radial drop at the skirt's top and bottom
  edges. The profile is f(y) = A (y/L - c)^2 with its crown c where f' = 0; the case writes it
  as ``skirt.profile = [0, 0, A]`` about ``skirt.profile_center = c`` (a fourth-degree
  polynomial with its odd and quartic terms zero; the quartic's share is one of the
  sensitivities reported after the fit).
- ``viscosity`` [mPa s]: the oil's at the skirt; 15W-40 runs at 4 to 12 mPa s between 150 and
  100 C, and the skirt's temperature is not published.

The fit is a robust least-squares on the five minima's relative errors
(scipy.optimize.least_squares, bounded, soft_l1 at the 10 % target), on a coarse grid; its Jacobian's finite differences run as one batch of cases on the
Dask runner (``taichi_lube.sweep.CaseRunner``), so the cases of a step run in parallel and a
rerun reuses every finished case from ``OUT/cases``. The crank angle of each minimum is not
fitted (an arg-min jumps between the skirt's regions as the inputs move); it is checked against
the target (within 15 deg) at the end. Then the fit is confirmed on the default grid.

    python examples/calibrate_table1.py [--out calibration] [--grid 19x11] [--confirm 37x21]
                                        [--max-nfev 12] [--workers 2]

Writes ``OUT/fit.json``: the fitted inputs as case keys, the residuals on the fitting grid and
on the confirming one, and the sensitivity of each h_min to each input (um per unit).
"""

from __future__ import annotations

import argparse
import json
import math
import os

import numpy as np

try:
    from . import paper
except ImportError:                 # run as a script
    import paper

PAPER_TABLE_1 = paper.TABLE_1
TARGETS = dict(h_rel=0.10, angle_deg=15.0)
"""The issue's targets: h_min within 10 %, its crank angle within 15 deg."""

# name: (start, low, high, finite-difference step), in the units of the name
INPUTS = {"top_drop": (20.0, 5.0, 60.0, 1.0), "bottom_drop": (15.0, 5.0, 60.0, 1.0),
          "viscosity": (5.7, 4.0, 20.0, 0.3)}


def profile_keys(top_drop_um, bottom_drop_um):
    """The parabolic barrel with these end drops, as case keys (module docstring)."""
    rt, rb = math.sqrt(top_drop_um), math.sqrt(bottom_drop_um)
    crown = rt / (rt + rb)                  # fraction of L from the top where f' = 0
    return {"skirt.profile": ["0 um", "0 um", f"{top_drop_um / crown ** 2:.6g} um"],
            "skirt.profile_center": round(crown, 6)}


def case_keys(x):
    """The case keys of an input vector (the order of INPUTS)."""
    top, bottom, mu = (float(v) for v in x)
    return {**profile_keys(top, bottom), "lubricant.viscosity": f"{mu:.6g} mPa s"}


def cases(x, grid):
    """The overrides of the five Table 1 runs at inputs ``x`` on ``grid`` (nt, ny)."""
    base = {"surface.waviness_amplitude": "0 um", "output.fields": False,
            "numerics.grid_theta": grid[0], "numerics.grid_axial": grid[1], **case_keys(x)}
    return [{**base, "operating.rpm": rpm} for rpm in PAPER_TABLE_1]


def table_1(runner, x, grid):
    """[(rpm, h_min [um], crank [deg])] at inputs x."""
    return [(rpm, s["h_min_um"], s["h_min_crank_deg"])
            for rpm, s in zip(PAPER_TABLE_1, runner.summaries(cases(x, grid)))]


def residuals(rows):
    """Relative errors of the minima against the paper's."""
    return np.array([h / PAPER_TABLE_1[rpm][0] - 1.0 for rpm, h, _ in rows])


def angle_errors(rows):
    return np.array([deg - PAPER_TABLE_1[rpm][1] for rpm, _, deg in rows])


def fit(runner, grid, max_nfev, start):
    """The bounded least-squares fit; returns (scipy result, {x tuple: rows})."""
    from scipy.optimize import least_squares

    seen = {}
    raw = {}

    def rows_at(x):
        k = tuple(np.round(x, 9))
        if k not in seen:
            seen[k] = table_1(runner, x, grid)
        return seen[k]

    steps = np.array([v[3] for v in INPUTS.values()])

    def fun(x):
        r = residuals(rows_at(x))
        print("inputs", dict(zip(INPUTS, np.round(x, 3))), "relative errors", np.round(r, 3), flush=True)
        return r

    def jac(x, *_):
        # one batch: every perturbed input's five cases run together on the cluster
        xs = [x + steps[j] * np.eye(len(x))[j] for j in range(len(x))]
        batch = [o for xj in xs for o in cases(xj, grid)]
        summaries = runner.summaries(batch)
        r0 = residuals(rows_at(x))
        n = len(PAPER_TABLE_1)
        J = np.empty((n, len(x)))
        raw.clear()
        raw.update(x=x.copy(), J=J)         # least_squares' res.jac is scaled by the robust loss
        for j, xj in enumerate(xs):
            rows = [(rpm, s["h_min_um"], s["h_min_crank_deg"]) for rpm, s in zip(PAPER_TABLE_1, summaries[j * n:(j + 1) * n])]
            seen[tuple(np.round(xj, 9))] = rows
            J[:, j] = (residuals(rows) - r0) / steps[j]
        return J

    x0 = np.array(start, float)
    lo = np.array([v[1] for v in INPUTS.values()])
    hi = np.array([v[2] for v in INPUTS.values()])
    # soft_l1 at the target's scale: a speed the inputs cannot bring within 10 % weighs
    # linearly beyond it, and does not pull the others out of their targets
    res = least_squares(fun, x0, jac=jac, bounds=(lo, hi), x_scale=steps, max_nfev=max_nfev, xtol=1e-3, ftol=1e-3,
                        loss="soft_l1", f_scale=TARGETS["h_rel"])
    return res, seen, raw


def report(rows, label):
    lines = [f"{label}:", f"{'rpm':>6s} {'h_min [um]':>11s} {'paper':>7s} {'error':>7s} {'at [deg]':>9s} {'paper':>6s}"]
    for (rpm, h, deg), r, a in zip(rows, residuals(rows), angle_errors(rows)):
        ph, pdeg = PAPER_TABLE_1[rpm]
        lines.append(f"{rpm:6d} {h:11.3f} {ph:7.3f} {100 * r:6.1f}% {deg:9g} {pdeg:6d}  ({a:+.0f} deg)")
    return "\n".join(lines)


def within_targets(rows):
    return bool(np.all(np.abs(residuals(rows)) <= TARGETS["h_rel"])
                and np.all(np.abs(angle_errors(rows)) <= TARGETS["angle_deg"]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="calibration")
    ap.add_argument("--grid", default="19x11", help="the fitting grid")
    ap.add_argument("--confirm", default="37x21", help="the grid that confirms the fit ('' to skip)")
    ap.add_argument("--max-nfev", type=int, default=12)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--start", default="", help="the inputs to start from, comma-separated in the order "
                    f"{', '.join(INPUTS)} (default: {', '.join(str(v[0]) for v in INPUTS.values())})")
    args = ap.parse_args(argv)
    if args.start:
        try:
            start = [float(v) for v in args.start.split(",")]
            assert len(start) == len(INPUTS)
        except (ValueError, AssertionError):
            ap.error(f"--start {args.start!r}: expected {len(INPUTS)} numbers, {', '.join(INPUTS)}")
        for (name, (_, lo, hi, _)), v in zip(INPUTS.items(), start):
            if not lo <= v <= hi:
                ap.error(f"--start: {name}={v:g} outside its plausible range [{lo:g}, {hi:g}]")
    else:
        start = [v[0] for v in INPUTS.values()]
    from taichi_lube.grid import parse_grid
    from taichi_lube.sweep import CaseRunner

    grid = parse_grid(args.grid)
    with CaseRunner(args.out, workers=args.workers) as runner:
        res, seen, raw = fit(runner, grid, args.max_nfev, start)
        x = res.x
        rows = seen[tuple(np.round(x, 9))]
        print(report(rows, f"fit on {args.grid}"))
        # sensitivity of each h_min [um] to each input [its unit], from the last finite differences
        sens = {name: {str(rpm): float(raw["J"][i, j] * PAPER_TABLE_1[rpm][0]) for i, rpm in enumerate(PAPER_TABLE_1)}
                for j, name in enumerate(INPUTS)}
        out = dict(inputs=dict(zip(INPUTS, map(float, x))), case_keys=case_keys(x), grid=args.grid,
                   residuals=dict(zip(map(str, PAPER_TABLE_1), map(float, residuals(rows)))),
                   angle_errors_deg=dict(zip(map(str, PAPER_TABLE_1), map(float, angle_errors(rows)))),
                   rows=rows, within_targets=within_targets(rows), sensitivity_um_per_unit=sens,
                   sensitivity_at=dict(zip(INPUTS, map(float, raw['x']))),
                   optimiser=dict(status=int(res.status), message=res.message, nfev=int(res.nfev), cost=float(res.cost)))
        if args.confirm:
            rows_c = table_1(runner, x, parse_grid(args.confirm))
            print(report(rows_c, f"confirmed on {args.confirm}"))
            out.update(confirm_grid=args.confirm, confirm_rows=rows_c,
                       confirm_residuals=dict(zip(map(str, PAPER_TABLE_1), map(float, residuals(rows_c)))),
                       confirm_within_targets=within_targets(rows_c))
        with open(os.path.join(args.out, "fit.json"), "w") as f:
            json.dump(out, f, indent=2)
        print("fitted case keys:", json.dumps(case_keys(x)))


if __name__ == "__main__":
    main()

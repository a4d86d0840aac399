"""Grid and time-step independence of the mixed elastic cycle.

The default case (elastic, 1000 rpm) at the amplitudes given, on grids each with twice the
cells of the last in both directions (37x21, 73x41, 145x81 by default; 19x11 too), each on its
own FE model (``compliance.fe_grid = "film"``), for each contact law given
(``surface.contact_law``), and at three crank steps on 37x21 (2, 1 and 0.5 deg). Every run is
one ``taichi-lube run`` in a folder of its own under ``--out``; a folder that already holds a
summary is not run again, so the study can be stopped and resumed. The tables give each
quantity per grid, the change between the two finest, and Richardson's estimate where three
values give a clean order.

    python examples/grid_study.py [--out DIR] [--jobs 2] [--amplitudes 12,14,16] [--quick]
                                  [--grids 37x21,73x41,145x81] [--laws paper,westergaard]
                                  [--no-steps] [--windows 10] [--set KEY=VALUE ...]

``--set KEY=VALUE``: an override of every run (each setting in its own ``--out``, as the runs
are named by grid, step, amplitude and law only). ``--windows W``: E_c and the largest patch mean of P_c per W degrees of crank on each grid
too (where in the cycle they move).
``--quick``: the two coarse grids (19x11, 37x21) and the 2 and 1 deg steps only. ``--grids``:
the grid series to run and tabulate, coarse to fine (any film grids: 73x41,73x81,73x161 refines
the axis alone). A grid's first run builds its compliance matrices, then
cached (docs/performance.md: 73x41 in about 1.5 minutes, 145x81 in about 20, with the ``fe``
extra).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

try:
    from .arguments import case_overrides, grid_series
except ImportError:                 # run as a script
    from arguments import case_overrides, grid_series

GRIDS = ((19, 11), (37, 21), (73, 41), (145, 81))
SERIES = GRIDS[1:]              # the default series (--grids): 37x21, 73x41, 145x81
STEPS = (2.0, 1.0, 0.5)
MIDDLE = GRIDS[1]
QUANTITIES = (("h_min_um", "h_min [um]"), ("p_c_max_MPa", "P_c,max [MPa]"),
              ("p_c_patch_max_MPa", "P_c,patch [MPa]"), ("F_c_max_N", "F_c,max [N]"),
              ("E_c_J", "E_c [J]"), ("E_h_J", "E_h [J]"), ("E_f_J", "E_f [J]"), ("E_c_over_E_f", "E_c/E_f"))


def run_name(grid, step, amplitude, law="paper"):
    return f"g{grid[0]}x{grid[1]}_s{step:g}_o{amplitude:g}" + ("" if law == "paper" else f"_{law}")


def plan(amplitudes=(12, 14, 16), quick=False, grids=None, laws=("paper",), steps=True):
    """[(name, grid, step, amplitude, law)]: the grid series at 1 deg and the step series on
    the middle grid, per contact law, without repeats; ``grids`` restricts the grid series (the
    step series runs only if it includes the middle grid and ``steps``)."""
    grids = grids or (GRIDS[:2] if quick else SERIES)
    steps = (STEPS[:2] if quick else STEPS) if (MIDDLE in grids and steps) else ()
    out = {}
    for law in laws:
        for om in amplitudes:
            for g in grids:
                out[run_name(g, 1.0, om, law)] = (g, 1.0, om, law)
            for st in steps:
                out[run_name(MIDDLE, st, om, law)] = (MIDDLE, st, om, law)
    return [(k, *v) for k, v in out.items()]


def run_one(out_dir, name, grid, step, amplitude, law="paper", case=None, theta_grading=1.0, sets=()):
    """One ``taichi-lube run`` into ``out_dir/name``; returns its summary (None if it wrote none).
    ``theta_grading``: the circumferential grading of every grid (``numerics.theta_grading``);
    ``sets``: more ``KEY=VALUE`` overrides of every run."""
    folder = os.path.join(out_dir, name)
    summary = os.path.join(folder, "summary.json")
    if not os.path.exists(summary):
        cmd = [sys.executable, "-m", "taichi_lube.cli", "run", *([case] if case else []), "--quiet",
               "--amplitude", f"{amplitude:g}um", "--out", folder,
               "--set", f"numerics.grid_theta={grid[0]}", "--set", f"numerics.grid_axial={grid[1]}",
               "--set", f"numerics.crank_step={step:g}", "--set", "output.fields=false",
               # each grid on its own FE model (the point of the series), and the contact law
               "--set", "compliance.fe_grid=film", "--set", f"surface.contact_law={law}",
               "--set", f"numerics.theta_grading={theta_grading:g}", *(a for kv in sets for a in ("--set", kv))]
        with open(os.path.join(out_dir, name + ".log"), "w") as log:
            subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, check=False)
    return load(summary)


def load(path):
    """A run's summary; one written before the summary had the band's resolved share gets it
    from the run's series (series.csv beside it)."""
    if not os.path.exists(path):
        return None
    with open(path) as f:
        s = json.load(f)
    series = os.path.join(os.path.dirname(path), "series.csv")
    if "contact_band_resolved_share" not in s and os.path.exists(series):
        import numpy as np
        from taichi_lube.engine.analysis import resolved_share
        cols = np.genfromtxt(series, delimiter=",", names=True)
        if "contact_band_1" in cols.dtype.names:
            s["contact_band_resolved_share"] = resolved_share(
                {"F_c": cols["F_c_N"], "contact_band": cols["contact_band_1"]})
    return s


def richardson(coarse, middle, fine, ratio=2.0):
    """(observed order, extrapolated value) from three values on grids refined by ``ratio``;
    None where the order is not clean (changes not of one sign and shrinking)."""
    d1, d2 = middle - coarse, fine - middle
    if d1 == 0 or d2 == 0 or d1 * d2 < 0 or abs(d2) >= abs(d1):
        return None
    p = math.log(abs(d1 / d2)) / math.log(ratio)
    return p, fine + d2 / (ratio ** p - 1.0)


def _fmt(v):
    return "-" if v is None else f"{v:.5g}"


def _share(v):
    return "-" if v is None else f"{100 * v:.0f}%"


def table(series, label):
    """A markdown table of one series [(label, summary)] (coarse to fine)."""
    rows = [f"| {label} | " + " | ".join(h for _, h in QUANTITIES) + " | contact [deg] | band [nodes] | resolved | cycles |",
            "|---" * (len(QUANTITIES) + 5) + "|"]
    for lab, s in series:
        if s is None or not s.get("converged"):
            rows.append(f"| {lab} | " + " | ".join("-" for _ in QUANTITIES)
                        + (" | not run | - | - | - |" if s is None else f" | did not converge | - | - | {s['cycles']} |"))
            continue
        rows.append(f"| {lab} | " + " | ".join(_fmt(s[k]) for k, _ in QUANTITIES)
                    + f" | {s['contact_ranges_deg'] or 'none'} | {s.get('contact_band_min_nodes', '-')}"
                    + f" | {_share(s.get('contact_band_resolved_share'))} | {s['cycles']} |")
    ok = [s for _, s in series if s is not None and s.get("converged")]
    if len(ok) == len(series) and len(ok) >= 2:
        rows.append("| change, two finest | " + " | ".join(
            f"{100 * (ok[-1][k] - ok[-2][k]) / ok[-1][k]:.2g}%" if ok[-1][k] else "-" for k, _ in QUANTITIES)
            + " | | | | |")
    if len(ok) == len(series) == 3:
        rich = [richardson(*(s[k] for s in ok)) for k, _ in QUANTITIES]
        rows.append("| Richardson (order) | " + " | ".join(
            "-" if r is None else f"{r[1]:.4g} ({r[0]:.1f})" for r in rich) + " | | | | |")
    return "\n".join(rows)


def window_energies(out_dir, amplitude, law, grids, width=10.0):
    """(window starts [deg], E_c [J], the largest P_c,patch [Pa]), the last two per grid and
    window, shape (grids, windows): each run's E_c by ``analysis.energy_loss`` over the crank
    windows of ``width`` degrees (from its series.csv), so each row of E_c sums to the run's,
    and the patch mean's largest value in each window. None where a grid has no converged run."""
    import numpy as np
    from taichi_lube.engine.analysis import energy_loss

    series = []
    for a, b in grids:
        folder = os.path.join(out_dir, run_name((a, b), 1.0, amplitude, law))
        s = load(os.path.join(folder, "summary.json"))
        if s is None or not s.get("converged"):
            return None
        series.append((np.genfromtxt(os.path.join(folder, "series.csv"), delimiter=",", names=True),
                       s["crank_step_deg"] / (6.0 * s["rpm"])))
    lo = min(c["crank_deg"].min() for c, _ in series) // width * width
    hi = max(c["crank_deg"].max() for c, _ in series)
    edges = lo + width * np.arange(int((hi - lo) // width) + 1)     # each window holds a step
    E, P = (np.array([[f(c, dt, (c["crank_deg"] >= w) & (c["crank_deg"] < w + width)) for w in edges]
                      for c, dt in series])
            for f in (lambda c, dt, m: energy_loss(c["F_fc_N"][m], c["v_ms"][m], dt),
                      lambda c, dt, m: float(c["p_c_patch_Pa"][m].max(initial=0.0))))
    return edges, E, P


def windows(out_dir, amplitude, law, grids, width=10.0):
    """Markdown of ``window_energies``, E_c and the largest patch mean of P_c per window and
    grid with the change between the two finest: where in the cycle each moves with the grid,
    whether a converged total is the sum of converged parts or of changes that cancel, and
    which peak the cycle's largest patch mean is on each grid. Windows under 0.1% of E_c on
    every grid are left out."""
    got = window_energies(out_dir, amplitude, law, grids, width)
    if got is None:
        return "(windows: not every grid of the series has a converged run)"
    edges, E, P = got
    rows = ["| crank [deg] | " + " | ".join(f"E_c {a}x{b} [J]" for a, b in grids) + " | change, two finest | "
            + " | ".join(f"P_c,patch {a}x{b} [MPa]" for a, b in grids) + " | change, two finest |",
            "|---" * (2 * len(grids) + 3) + "|"]

    def change(v):
        return f"{100 * (v[-1] - v[-2]) / v[-1]:+.1f}%" if v[-1] else "-"

    for k, w in enumerate(edges):
        v, q = E[:, k], P[:, k]
        if v.max() < 1e-3 * E.sum(axis=1).max():
            continue
        rows.append(f"| {w:g}-{w + width:g} | " + " | ".join(f"{x:.4g}" for x in v) + f" | {change(v)} | "
                    + " | ".join(f"{x / 1e6:.4g}" for x in q) + f" | {change(q)} |")
    d = E[-1] - E[-2]
    rows.append(f"| moved, two finest | gained {d[d > 0].sum():.4g} J, lost {abs(d[d < 0].sum()):.4g} J, "
                f"net {d.sum():+.4g} J |" + " |" * (2 * len(grids) + 1))
    return "\n".join(rows)


def tables(out_dir, amplitudes=(12, 14, 16), quick=False, grids=None, laws=("paper",), steps=True):
    grids = grids or (GRIDS[:2] if quick else SERIES)
    steps = (STEPS[:2] if quick else STEPS) if steps else ()
    out = []
    for law in laws:
        for om in amplitudes:
            g = [(f"{a}x{b}", load(os.path.join(out_dir, run_name((a, b), 1.0, om, law), "summary.json")))
                 for a, b in grids]
            out += [f"{law} law, Omega = {om:g} um, grids at 1 deg", table(g, "grid"), ""]
            if steps:
                s = [(f"{st:g} deg", load(os.path.join(out_dir, run_name(MIDDLE, st, om, law), "summary.json")))
                     for st in steps]
                out += [f"{law} law, Omega = {om:g} um, crank steps on {MIDDLE[0]}x{MIDDLE[1]}", table(s, "step"), ""]
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="grid-study", help="folder of the runs, one subfolder each; a run that "
                    "has its summary there is not run again (default %(default)s)")
    ap.add_argument("--jobs", type=int, default=2, help="runs at once (default %(default)s)")
    ap.add_argument("--amplitudes", default="12,14,16", help="waviness amplitudes [um] (default %(default)s)")
    ap.add_argument("--quick", action="store_true", help="the two coarse grids (19x11, 37x21), 2 and 1 deg steps")
    ap.add_argument("--case", default=None, help="a case file (default: the built-in case)")
    ap.add_argument("--grids", default=None, help="the grid series, coarse to fine (default 37x21,73x41,145x81)")
    ap.add_argument("--laws", default="paper", help="contact laws, comma-separated (surface.contact_law)")
    ap.add_argument("--no-steps", action="store_true", help="the grid series only")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case override of every run (give each setting its own --out)")
    ap.add_argument("--windows", type=float, default=0.0,
                    help="also E_c and P_c,patch per crank window of this many degrees on each grid (0: not)")
    ap.add_argument("--theta-grading", type=float, default=1.0,
                    help="numerics.theta_grading of every run (1: uniform; give each grading its own --out)")
    a = ap.parse_args(argv)
    amps = tuple(float(x) for x in a.amplitudes.split(","))
    grids = None
    if a.grids:
        grids = tuple(grid_series(ap, a.grids, f"{','.join(f'{m}x{n}' for m, n in SERIES)}, coarse to fine, "
                                  "or one axis refined, 73x41,73x81,73x161"))
    case_overrides(ap, a.set)           # checked here: a bad one would fail every run into its log
    from taichi_lube.solid.contact import LAWS

    laws = tuple(a.laws.split(","))
    if any(law not in LAWS for law in laws):
        ap.error(f"--laws={a.laws!r}: expected some of {', '.join(LAWS)}")
    os.makedirs(a.out, exist_ok=True)
    todo = plan(amps, a.quick, grids, laws, not a.no_steps)
    # the finest runs first, so the two workers end together
    todo.sort(key=lambda r: -(r[1][0] * r[1][1] / r[2]))
    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        list(pool.map(lambda r: run_one(a.out, *r, case=a.case, theta_grading=a.theta_grading, sets=a.set), todo))
    print(tables(a.out, amps, a.quick, grids, laws, not a.no_steps))
    for law in laws if a.windows > 0 else ():
        for om in amps:
            print(f"\n{law} law, Omega = {om:g} um: E_c and P_c,patch per {a.windows:g} deg of crank\n")
            print(windows(a.out, om, law, grids or SERIES, a.windows))


if __name__ == "__main__":
    main()

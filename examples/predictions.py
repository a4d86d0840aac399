"""What the calibrated baseline predicts, side by side with the paper (docs/validation.md, "The
calibrated baseline").

The default case's unpublished inputs were fitted on the paper's Table 1 alone
(``examples/calibrate_table1.py``); everything here is run with them and nothing else changed:

- Figs. 6 and 10, Tables 2 and 3: Omega = 12, 14 and 16 um at 1000 rpm;
- Fig. 7: the rigid skirt at 12 um;
- Fig. 8: the elastic skirt at 12 um without cavitation (half-Sommerfeld, and Reynolds'
  non-conserving condition);
- the readings of the model that could make the paper's contact criterion hold (the wavy film,
  with eq. 6's factors, stiffens as h -> Omega and carries the load above it): eq. 6's factors,
  the exact sinusoidal ones, eq. 6 with the shear-flow term's sign as printed, and the bodies
  deformed as the paper prints eqs. 5a-5b. The default case's film has smooth factors: of these
  readings they alone reproduce Fig. 6's contact with the Table 1 fit.

    python examples/predictions.py [--out predictions] [--grid 37x21] [--workers 2] [--only NAME,...]

The cases run on the Dask runner (``taichi_lube.sweep.CaseRunner``) and are reused from
``OUT/cases`` on a rerun. Prints a markdown table and writes ``OUT/predictions.json``.
"""

from __future__ import annotations

import argparse
import json
import os

try:
    from . import paper
except ImportError:                 # run as a script
    import paper

# name: (overrides, what the paper shows for it)
RUNS = {
    "Omega 12": ({"surface.waviness_amplitude": "12 um"},
                 f"contact {paper.CONTACT_RANGES[12]} (Fig. 6; Fig. 8: {paper.CONTACT_RANGE_12_FIG8})"),
    "Omega 14": ({"surface.waviness_amplitude": "14 um"}, f"contact {paper.CONTACT_RANGES[14]} (Fig. 10)"),
    "Omega 16": ({"surface.waviness_amplitude": "16 um"}, f"contact {paper.CONTACT_RANGES[16]} (Fig. 10)"),
    "rigid 12": ({"surface.waviness_amplitude": "12 um", "numerics.elastic": False},
                  "h_min {h_min} at {at}, contact {contact} (Fig. 7)".format(**paper.RIGID_12)),
    "half-Sommerfeld 12": ({"surface.waviness_amplitude": "12 um", "numerics.cavitation": "half-sommerfeld"},
                            f"contact {paper.NO_CAVITATION_12['contact']} (Fig. 8)"),
    "Reynolds 12": ({"surface.waviness_amplitude": "12 um", "numerics.cavitation": "reynolds"},
                     f"contact {paper.NO_CAVITATION_12['contact']} (Fig. 8)"),
    "eq. 6 factors 12": ({"surface.waviness_amplitude": "12 um", "surface.flow_factors": "paper"},
                          f"contact {paper.CONTACT_RANGES[12]}"),
    "sinusoidal factors 12": ({"surface.waviness_amplitude": "12 um", "surface.flow_factors": "sinusoidal"},
                               f"contact {paper.CONTACT_RANGES[12]}"),
    "printed sign 12": ({"surface.waviness_amplitude": "12 um", "surface.flow_factors": "paper-printed-sign"},
                         f"contact {paper.CONTACT_RANGES[12]}"),
    "eq. 6 with the paper's deformation load 12": ({"surface.waviness_amplitude": "12 um", "surface.flow_factors": "paper",
                                             "numerics.deformation_load": "paper"},
                                            f"contact {paper.CONTACT_RANGES[12]}"),
    "the paper's deformation load 12": ({"surface.waviness_amplitude": "12 um",
                                                      "numerics.deformation_load": "paper"},
                                                     f"contact {paper.CONTACT_RANGES[12]}"),
}

COLUMNS = [("contact [deg]", lambda s: _ranges(s.get("contact_ranges_deg"))),
           ("h_min [um] at [deg]", lambda s: f"{s['h_min_um']:.2f} at {s['h_min_crank_deg']:g}"),
           ("P_c,max [MPa]", lambda s: f"{s.get('p_c_max_MPa', 0.0):.2f}"),
           ("p_h,max [MPa]", lambda s: f"{s['p_h_max_MPa']:.2f}"),
           ("e_b,min [um]", lambda s: f"{s['e_b_range_um'][0]:.1f}"),
           ("e_t,max [um]", lambda s: f"{s['e_t_range_um'][1]:.1f}"),
           ("F_c,max [N]", lambda s: f"{abs(s.get('F_c_max_N', 0.0)):.0f}"),
           ("E_c [J]", lambda s: f"{s.get('E_c_J', 0.0):.3f}"),
           ("E_h [J]", lambda s: f"{s['E_h_J']:.2f}"),
           ("E_c/E_f", lambda s: f"{100 * s.get('E_c_over_E_f', 0.0):.1f}%"),
           ("E_c, E_h eq. 17 [J]", lambda s: f"{s.get('E_c_eq17_J', 0.0):.3f}, {s.get('E_h_eq17_J', 0.0):.3f}")]


def _ranges(r):
    return ", ".join(f"{a:g}-{b:g}" for a, b in r) if r else "none"


def table(results):
    head = "| run | " + " | ".join(c for c, _ in COLUMNS) + " | paper |"
    lines = [head, "|" + "---|" * (len(COLUMNS) + 2)]
    for name, s in results.items():
        cells = (["failed: " + s["error"][:160]] + [""] * (len(COLUMNS) - 1) if s.get("failed")
                 else [f(s) for _, f in COLUMNS])
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {RUNS[name][1]} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="predictions")
    ap.add_argument("--grid", default="37x21")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", default="", help="comma-separated run names (default: all)")
    args = ap.parse_args(argv)
    from taichi_lube.grid import parse_grid
    from taichi_lube.sweep import CaseRunner

    nt, ny = parse_grid(args.grid)
    names = [n.strip() for n in args.only.split(",") if n.strip()] or list(RUNS)
    unknown = [n for n in names if n not in RUNS]
    if unknown:
        ap.error(f"--only {','.join(unknown)}: expected names among {', '.join(RUNS)}")
    batch = [{**RUNS[n][0], "numerics.grid_theta": nt, "numerics.grid_axial": ny, "output.fields": False}
             for n in names]
    with CaseRunner(args.out, workers=args.workers) as runner:
        results = dict(zip(names, runner.summaries(batch, strict=False)))
    print(table(results))
    with open(os.path.join(args.out, "predictions.json"), "w") as f:
        json.dump({n: dict(overrides=RUNS[n][0], paper=RUNS[n][1], summary=s) for n, s in results.items()}, f, indent=2)


if __name__ == "__main__":
    main()

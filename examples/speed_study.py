"""Speed study of the paper's Table 1: the no-contact minimum film per engine speed,
printed side by side with the paper's numbers.

The paper's inputs are partly undisclosed (clearance, profile, masses, oil, the measured gas
pressure), so the numbers differ; the trend - the minimum film rising with speed - is what
the model must reproduce.

    python examples/speed_study.py [--coarse] [--rigid] [--amplitude 12]

The default elastic case with a smooth skirt (Omega = 0: the no-contact film of Table 1) by
default; ``--amplitude 12`` runs the default's 12 um waviness instead (the contact and its
ranges per speed); ``--rigid`` the rigid calibration (``presets.RIGID``).
"""

from __future__ import annotations

import sys

from taichi_lube import load_config, simulate

try:
    from . import paper, presets
except ImportError:                 # run as a script
    import paper
    import presets

PAPER_TABLE_1 = paper.TABLE_1


def run(rpms=tuple(PAPER_TABLE_1), **overrides):
    """[(rpm, h_min_um, crank_deg, summary)] for each speed, other settings from overrides
    (a smooth skirt unless they set ``surface.waviness_amplitude``)."""
    rows = []
    for rpm in rpms:
        s = simulate(load_config(**{"surface.waviness_amplitude": 0.0, **overrides, "operating.rpm": rpm})).summary()
        rows.append((rpm, s["h_min_um"], s["h_min_crank_deg"], s))
    return rows


def table(rows):
    lines = [f"{'rpm':>6s} {'h_min [um]':>11s} {'at [deg]':>9s}   {'paper h_min':>11s} {'at':>5s}"
             f" {'P_c,max [MPa]':>13s} {'E_h [J]':>8s} {'E_c [J]':>8s} {'cycles':>6s} {'converged':>9s}  contact [deg]"]
    for rpm, h, deg, s in rows:
        ph, pdeg = PAPER_TABLE_1.get(rpm, (float("nan"), None))
        lines.append(f"{rpm:6g} {h:11.3f} {deg:9g}   {ph:11.3f} {pdeg if pdeg else '-':>5}"
                     f" {s['p_c_max_MPa']:13.2f} {s['E_h_J']:8.2f} {s['E_c_J']:8.2f} {s['cycles']:6d} "
                     f"{str(s['converged']):>9s}  {s['contact_ranges_deg'] or 'none'}")
    return "\n".join(lines)


if __name__ == "__main__":
    over = presets.from_argv(sys.argv)
    if "--amplitude" in sys.argv:
        over["surface.waviness_amplitude"] = f"{sys.argv[sys.argv.index('--amplitude') + 1]} um"
    print(table(run(**over)))

"""The paper's mixed-lubrication study at 1000 rpm (Tables 2 and 3): waviness amplitude
12, 14, 16 um, printed side by side with the paper's numbers; and the minimum-contact
amplitude of section 4.1 (contact occurs once Omega exceeds the no-contact minimum film).

    python examples/amplitude_study.py [--coarse] [--rigid] [--amplitudes 8,12,14,16,20]

The default elastic case by default (the README's Tables 2 and 3); ``--rigid`` runs the rigid
calibration (``presets.RIGID``).
"""

from __future__ import annotations

import sys

import numpy as np

from taichi_lube import load_config, simulate

try:
    from . import paper, presets
except ImportError:                 # run as a script
    import paper
    import presets

# Omega [um]: paper values (Fig. 10 and Tables 2 and 3, from examples/paper.py)
PAPER = {om: dict(range=list(paper.CONTACT_RANGES[om]), p_c=paper.TABLE_2[om]["p_c_max"],
                  p_h=paper.TABLE_2[om]["p_h_max"][0], e_b_min=paper.TABLE_2[om]["e_b_min"][0],
                  mu_p=paper.TABLE_2[om]["mu_p"], E_c=paper.TABLE_3[om]["E_c"], E_h=paper.TABLE_3[om]["E_h"],
                  ratio=100 * paper.TABLE_3[om]["E_c_over_E_f"])
         for om in (12, 14, 16)}


def minimum_contact_amplitude(rpm=1000, **overrides):
    """Smallest waviness amplitude [um] at which contact occurs: the no-contact h_min."""
    s = simulate(load_config(**{**overrides, "operating.rpm": rpm, "surface.waviness_amplitude": 0.0})).summary()
    return s["h_min_um"], s["h_min_crank_deg"]


def run(amplitudes_um=(12, 14, 16), **overrides):
    rows = []
    for om in amplitudes_um:
        res = simulate(load_config(**{**overrides, "surface.waviness_amplitude": f"{om} um"}))
        s = res.summary()
        crank = np.asarray(res.crank)
        e_b, e_t = res.array("e_b"), res.array("e_t")
        s["e_b_min_crank_deg"] = float(crank[int(np.argmin(e_b))])
        s["e_t_max_crank_deg"] = float(crank[int(np.argmax(e_t))])
        rows.append((om, s))
    return rows


def tables(rows):
    out = ["Table 2 (ours | paper)",
           f"{'Omega':>6s} {'h_min [um]':>14s} {'e_b,min [um]':>22s} {'e_t,max [um]':>16s} {'P_c,max [MPa]':>22s} {'P_h,max [MPa]':>22s} {'contact [deg]':>26s}"]
    for om, s in rows:
        p = PAPER.get(om, {})
        out.append(f"{om:6g} {s['h_min_um']:8.3f}@{s['h_min_crank_deg']:<4g} {s['e_b_range_um'][0]:8.2f}@{s['e_b_min_crank_deg']:<4g}| {p.get('e_b_min', float('nan')):7.2f} "
                   f"{s['e_t_range_um'][1]:8.2f}@{s['e_t_max_crank_deg']:<4g}  "
                   f"{s['p_c_max_MPa']:8.3f}@{s['p_c_max_crank_deg']:<4g}| {p.get('p_c', float('nan')):6.3f} "
                   f"{s['p_h_max_MPa']:8.3f}@{s['p_h_max_crank_deg']:<4g}| {p.get('p_h', float('nan')):6.3f} "
                   f"{str(s['contact_ranges_deg']):>16s} | {p.get('range', '-')}")
    out += ["", "Table 3 (ours | paper)",
            f"{'Omega':>6s} {'mu_p':>13s} {'E_c [J]':>16s} {'E_h [J]':>16s} {'E_f [J]':>8s} {'E_c/E_f [%]':>16s}"]
    for om, s in rows:
        p = PAPER.get(om, {})
        out.append(f"{om:6g} {s['mu_p']:6.3f}|{p.get('mu_p', float('nan')):6.3f} {s['E_c_J']:7.4f}|{p.get('E_c', float('nan')):7.4f} "
                   f"{s['E_h_J']:7.3f}|{p.get('E_h', float('nan')):7.4f} {s['E_f_J']:8.3f} "
                   f"{100 * s['E_c_over_E_f']:7.2f}|{p.get('ratio', float('nan')):6.1f}")
    return "\n".join(out)


if __name__ == "__main__":
    over = presets.from_argv(sys.argv)
    amps = (12, 14, 16)
    if "--amplitudes" in sys.argv:
        amps = tuple(float(a) for a in sys.argv[sys.argv.index("--amplitudes") + 1].split(","))
    h, deg = minimum_contact_amplitude(**over)
    print(f"minimum contact amplitude at 1000 rpm: Omega > {h:.3f} um (no-contact h_min at {deg:g} deg; "
          "paper 9.736 um)\n")
    print(tables(run(amps, **over)))

"""How fine a crank step the piston's slap needs: the coarse rigid case (19x11) at 2 to 0.0625
deg, each step's largest impact (its crank angle, the pin's lateral speed and the kinetic
energy) and the work-energy balance over its transit (``analysis.impact_balance``). The table
of docs/cycle.md, "Piston slap" (about 15 minutes):

    python examples/slap_step.py
"""

from __future__ import annotations

from taichi_lube import load_config
from taichi_lube.engine.analysis import impact_balance
from taichi_lube.engine.cycle import Simulation

try:
    from .presets import COARSE, RIGID
except ImportError:                 # run as a script
    from presets import COARSE, RIGID


def main():
    print("| crank step [deg] | impact [deg] | pin speed [mm/s] | E_kin [uJ] | gained [uJ] | work [uJ] | gap |")
    print("|---|---|---|---|---|---|---|")
    for step in (2.0, 1.0, 0.5, 0.25, 0.125, 0.0625):
        sim = Simulation(load_config(**{**COARSE, **RIGID, "numerics.crank_step": step}), build_progress=False)
        res = sim.run()
        ev = max(res.summary()["slap"], key=lambda e: e["E_kin_J"])
        b = impact_balance(res, sim.piston, sim.kin)
        print(f"| {step:g} | {ev['impact_crank_deg']:g} | {1e3 * ev['v_impact_m_s']:.2f} | {1e6 * b['E_kin_J']:.1f} | "
              f"{1e6 * b['gained_J']:.1f} | {1e6 * b['work_J']:.1f} | "
              f"{100 * (b['gained_J'] - b['work_J']) / b['work_J']:+.1f}% |")


if __name__ == "__main__":
    main()

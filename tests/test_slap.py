"""Piston slap as NVH engineers read it: the kinetic energy of the secondary motion, the
accelerations, and the impacts at each change of side (docs/cycle.md, "Piston slap")."""

import numpy as np
import pytest

from taichi_lube.engine.analysis import slap_events
from taichi_lube.engine.dynamics import RigidPiston

PISTON = RigidPiston(m=1.2, m_pin=0.35, I=2.1e-3, a=0.021, b=0.035, L=0.072, C_p=0.5e-3, C_g=0.2e-3)


def test_kinetic_energy_is_the_one_of_the_equations_of_motion():
    """The kinetic energy's rate along any motion is x_pin' F + psi' M of the two equations'
    rows M e'' (their right-hand sides' power): the energy written here and the mass matrix
    (derived apart, in docs/cycle.md) are of one rigid body. Pure translation gives the closed
    form (m + m_pin) v^2 / 2."""
    rng = np.random.default_rng(3)
    p = PISTON
    for _ in range(20):
        e_dot, e_ddot = rng.normal(size=2) * 1e-2, rng.normal(size=2) * 10.0
        eps = 1e-6
        rate = (p.kinetic_energy(e_dot + eps * e_ddot) - p.kinetic_energy(e_dot - eps * e_ddot)) / (2 * eps)
        rows = p.mass_matrix() @ e_ddot
        power = p.at_depth(e_dot, p.a) * rows[0] + p.tilt(e_dot) * rows[1]
        assert rate == pytest.approx(power, rel=1e-8, abs=1e-14)
    v = 3e-3
    assert p.kinetic_energy(np.array([v, v])) == pytest.approx(0.5 * (p.m + p.m_pin) * v ** 2, rel=1e-14)
    # a tilt about the CG alone moves the pin by (a - b) psi'
    w = 0.2
    e_dot = np.array([-p.b * w, (p.L - p.b) * w])
    assert p.at_depth(e_dot, p.b) == pytest.approx(0.0, abs=1e-15)
    assert p.kinetic_energy(e_dot) == pytest.approx(0.5 * p.I * w ** 2 + 0.5 * p.m_pin * ((p.a - p.b) * w) ** 2,
                                                     rel=1e-12)


def test_slap_events_of_a_known_motion():
    """A pin that crosses to anti-thrust at 90 deg and back to thrust at 450 deg (the sine of
    half the angle from 90 deg, on a 1 deg periodic series), its energy not symmetric about
    mid-transit: two events, on the right sides, each impact the transit's largest energy
    (each transit is the one run of its speed's sign), each travel the whole swing."""
    crank = np.arange(1.0, 721.0)
    phase = np.radians(crank - 90.0) / 2.0
    x = 10e-6 * np.sin(phase)
    v = np.gradient(x, crank)
    E = v ** 2 * (1.0 + 0.5 * np.cos(np.radians(crank)))         # not symmetric: the peak moves
    ev = slap_events(crank, x, v, E)
    assert [e["to"] for e in ev] == ["anti-thrust", "thrust"]
    assert [e["crank_deg"] for e in ev] == [91.0, 451.0]
    for e in ev:
        inside = np.sign(v) == (1 if e["to"] == "anti-thrust" else -1)
        j = int(np.flatnonzero(inside)[np.argmax(E[inside])])
        assert e["impact_crank_deg"] == crank[j] and e["E_kin_J"] == E[j] and e["v_impact_m_s"] == v[j]
        assert e["travel_um"] == pytest.approx(20.0, rel=1e-3)


def test_a_cycle_reports_its_slap(coarse_run):
    """The recorded series: the kinetic energy is the piston's at the recorded rates, the
    accelerations those of the eccentricities' time scheme, and the summary's largest values
    sit at their crank angles; each event's impact lies between its change of side and the
    side's next change."""
    sim, res = coarse_run
    s = res.summary()
    p, crank = sim.piston, np.asarray(res.crank)
    e_dot = np.array([res.array("e_t_dot"), res.array("e_b_dot")])
    assert np.allclose(res.array("E_kin"), p.kinetic_energy(e_dot), rtol=1e-12)
    assert np.allclose(res.array("v_pin"), p.at_depth(e_dot, p.a), rtol=1e-12)
    # the time scheme's acceleration, from the recorded positions (BDF2's one-sided difference
    # away from the cycle's first steps, which read the cycle before)
    e = np.array([res.array("e_t"), res.array("e_b")])
    dt = res.info.dt
    a = (2 * e[:, 3:] - 5 * e[:, 2:-1] + 4 * e[:, 1:-2] - e[:, :-3]) / dt ** 2
    assert np.allclose(res.array("a_cg")[3:], p.at_depth(a, p.b), rtol=1e-6, atol=1e-9 * np.abs(a).max())
    assert np.allclose(res.array("psi_ddot")[3:], p.tilt(a), rtol=1e-6, atol=1e-9 * np.abs(p.tilt(a)).max())
    i = int(np.argmax(res.array("E_kin")))
    assert s["E_kin_max_J"] == res.array("E_kin")[i] and s["E_kin_max_crank_deg"] == crank[i]
    assert s["slap"], "the piston changes side twice a cycle at least"
    sides = [ev["to"] for ev in s["slap"]]
    assert all(x != y for x, y in zip(sides, sides[1:] + sides[:1])), "sides alternate"
    assert max(ev["E_kin_J"] for ev in s["slap"]) <= s["E_kin_max_J"]


@pytest.mark.slow
def test_the_impact_energy_is_the_work_of_the_forces_once_the_step_resolves_it(shared_simulate):
    """The work-energy theorem over the slap's transit, from the recorded forces and rates: the
    kinetic energy the piston gains from leaving one side to its impact on the other equals the
    work of the lateral forces and moments (the equations' right-hand sides) over that time.
    The discrete motion meets it once the crank step resolves the impact, and the impact's
    energy then settles with the step. On this grid the piston bounces on the thrust side's
    film (three rebounds within 5 deg), which takes a fine step (docs/cycle.md: 15% short at 1
    deg, 8.7% at 0.25 deg, 3.4% at 0.125 deg, 1.5% at 0.0625 deg)."""
    from conftest import COARSE
    from taichi_lube import load_config
    from taichi_lube.engine.analysis import impact_balance
    from taichi_lube.engine.cycle import Simulation

    out = {}
    for step in (0.125, 0.0625):
        case = load_config(**{**COARSE, "numerics.crank_step": step})
        sim = Simulation(case, build_progress=False)
        out[step] = impact_balance(shared_simulate(case), sim.piston, sim.kin)
    gaps = {k: abs(b["gained_J"] - b["work_J"]) / b["work_J"] for k, b in out.items()}
    assert gaps[0.0625] < 0.03 and gaps[0.0625] < 0.5 * gaps[0.125], gaps
    assert out[0.0625]["E_kin_J"] == pytest.approx(out[0.125]["E_kin_J"], rel=0.03)

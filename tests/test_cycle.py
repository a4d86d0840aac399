"""The engine cycle on the default case at coarse settings: convergence, periodicity,
step-size sensitivity, physical sense, and the result files read back."""

import csv
import json

import numpy as np
import pytest

from conftest import COARSE, friction_work
from taichi_lube import load_config, simulate
from taichi_lube.engine.cycle import Simulation
from taichi_lube.engine.state import StepState


def test_default_cycle_converges_and_is_periodic(coarse_run):
    sim, res = coarse_run
    s = res.summary()
    assert s["converged"] and not s["failed"]
    assert 2 <= s["cycles"] <= sim.case.numerics.max_cycles
    assert s["periodicity_errors"][-1] <= sim.case.numerics.periodic_tol
    # run one more cycle from the final state: it must retrace the last one
    e = np.c_[res.array("e_t"), res.array("e_b")]
    z = np.zeros_like(res.fields["h"][-1])            # rigid: no deformation
    state = StepState(e1=e[-1], e2=e[-2], e3=e[-3], h=res.fields["h"][-1], g=res.fields["g"][-1],
                      p=res.fields["p"][-1], d_s=z, d_s2=None, d_s3=None, d_c=z, P_c=res.fields["P_c"][-1])
    again = []
    for n in range(1, sim.n_steps + 1):
        out = sim.step(n * sim.step_deg, state)
        again.append(out.e)
        state = state.advance(out.e, out.ev.h, out.ev.sol.g, out.ev.sol.p, z, z, out.ev.P_c)
    # the periodic orbit attracts: the new cycle, started from the last one's end, ends nearer the
    # last one's end than the last one's start was. (Within the cycle the difference is the start's
    # mismatch carried by a slowly contracting map, and the last cycle itself began from the
    # periodic extrapolation's start: neither is bounded by the tolerance step by step.)
    dev = np.abs(np.array(again) - e)
    assert dev[-1].max() < s["periodicity_errors"][-1] * sim.c


def test_secondary_motion_makes_physical_sense(coarse_run):
    sim, res = coarse_run
    crank = np.asarray(res.crank)
    e_t, e_b, h_min = res.array("e_t"), res.array("e_b"), res.array("h_min")
    # the rod's side force reverses at firing TDC, and the film carries it: lateral inertia
    # is small, so F_h balances F_side
    i_before, i_after = np.searchsorted(crank, 340), np.searchsorted(crank, 380)
    F_h, F_side = res.array("F_h"), res.array("F_side")
    assert F_side[i_before] > 0 > F_side[i_after]
    for i in (i_before, i_after):
        assert F_h[i] * F_side[i] < 0 and abs(F_h[i] + F_side[i]) < 0.05 * abs(F_side[i])
    # so the skirt top swings toward the anti-thrust side as the side force builds before
    # firing TDC and back after it reverses (piston slap), the film thinnest on the thrust side
    at = lambda d: int(np.searchsorted(crank, d))  # noqa: E731
    assert e_t[at(360)] > e_t[at(300)] + 0.5 * sim.c
    assert e_t[at(360)] > e_t[at(440)] + 0.5 * sim.c
    assert res.array("h_min_theta")[at(368)] == 0.0
    assert np.all(h_min > 0) and np.abs(np.r_[e_t, e_b]).max() < 2 * sim.c
    # friction opposes the sliding on every step where the piston moves
    F_f, v = res.array("F_f"), res.array("v")
    moving = np.abs(v) > 0.05 * np.abs(v).max()
    assert np.all(F_f[moving] * v[moving] < 0)


def test_energy_loss_is_the_integral_of_friction_power(coarse_run):
    sim, res = coarse_run
    s = res.summary()
    # independent quadrature of eq. 15 in the displacement, from the closed-form crank slider of
    # the case's r and l (conftest.friction_work), against the code's |F_f| |v| dt
    r, l = sim.case.engine.stroke / 2, sim.case.engine.rod_length
    E, low, high = friction_work(res.array("F_f"), res.crank, sim.step_deg, r, l)
    assert s["E_h_J"] == pytest.approx(E, rel=1e-3) and E > 0
    # independent bound: |F_f| <= max|F_f| over a sliding distance of 4 strokes
    assert E <= s["F_fh_max_N"] * 4 * r * 2 * 1.0001
    # the paper's eq. 17 as printed takes each step's displacement as s(d beta), not the stroke
    # the step covers: between the bounds that follow from that, and far below the energy
    # (s(d beta) ~ r (1 + r/l) d beta^2 / 2 a step, against 4 strokes a cycle)
    assert low * (1 - 1e-12) <= s["E_h_eq17_J"] <= high * (1 + 1e-12)
    assert s["E_h_eq17_J"] < 0.2 * s["E_h_J"]


def test_result_files_read_back(coarse_run, tmp_path):
    import xarray as xr

    from taichi_lube.engine.results import SERIES_VARIABLES

    sim, res = coarse_run
    paths = res.write(tmp_path)
    with xr.open_dataset(paths["results.nc"], engine="h5netcdf") as ds:
        assert ds.sizes == {"crank": sim.n_steps, "theta": 19, "y": 11}
        for name, (units, _) in SERIES_VARIABLES.items():     # every declared series, with its units
            assert np.array_equal(ds[name].values, res.array(name)) and ds[name].attrs["units"] == units
        assert np.array_equal(ds["p"].values[-1], res.fields["p"][-1])
        assert ds["h"].attrs["units"] == "m" and ds["crank"].values[-1] == 720.0
        assert json.loads(ds.attrs["summary"])["h_min_um"] == pytest.approx(res.summary()["h_min_um"])
    with open(paths["series.csv"]) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sim.n_steps
    assert float(rows[10]["h_min_m"]) == pytest.approx(res.array("h_min")[10], rel=1e-9)
    summary = json.loads(open(paths["summary.json"]).read())
    for key in ("h_min_um", "h_min_crank_deg", "e_t_range_um", "e_b_range_um", "p_h_max_MPa", "F_h_max_N",
                "E_h_J", "cycles", "converged", "case"):
        assert key in summary
    assert summary["case"]["operating"]["rpm"] == 1000.0
    assert not list(tmp_path.glob(".*"))       # no temporary files left


@pytest.mark.slow
def test_halving_the_crank_step_changes_h_min_little():
    # stated bound: halving the step from 1 to 0.5 deg changes h_min by less than 0.35 um
    # (4% of h_min), and by less than halving it from 2 to 1 deg does. Measured on this coarse
    # grid: 0.15 and 0.09 um under BDF2 (order 0.7: the piston slap near 368 deg is a switch),
    # 0.51 and 0.26 um under backward Euler
    h = {}
    for step in (2, 1, 0.5):
        r = simulate(load_config(**{**COARSE, "numerics.crank_step": step}))
        assert r.converged
        h[step] = r.summary()["h_min_um"]
    d21, d1h = abs(h[2] - h[1]), abs(h[1] - h[0.5])
    assert d1h < 0.35, h
    assert d1h < d21, h


def test_failed_step_keeps_what_was_computed(tmp_path):
    # an unreachable Newton tolerance makes the first step fail
    case = load_config(**{**COARSE, "numerics.newton_tol": 1e-15, "numerics.max_newton": 2})
    res = simulate(case)
    assert res.failed and not res.converged
    assert "crank angle 4 deg" in res.message and "numerics.crank_step" in res.message
    paths = res.write(tmp_path)
    assert json.load(open(paths["summary.json"]))["failed"] is True


@pytest.mark.slow
def test_speed_study_minimum_film_rises_with_speed(shared_simulate, monkeypatch):
    from examples import speed_study

    monkeypatch.setattr(speed_study, "simulate", shared_simulate)
    rows = speed_study.run((600, 1000, 2000), **COARSE)
    h = [r[1] for r in rows]
    assert all(r[3]["converged"] for r in rows)
    assert h[0] < h[1] < h[2], h
    assert "paper h_min" in speed_study.table(rows)


@pytest.mark.slow
def test_carried_jacobian_gives_the_fresh_jacobian_cycle_with_fewer_solves(coarse_run):
    # numerics.jacobian: "carry" (default) against finite differences at every step. Both
    # solve the same equations to newton_tol, so the motions agree to well below the
    # periodicity tolerance, and carrying saves most fresh Jacobians (two evaluations each;
    # at these 4 deg steps a carried one often stops paying, so the saving is modest here)
    sim, res = coarse_run
    assert sim.case.numerics.jacobian == "carry"
    fresh_sim = Simulation(load_config(**{**COARSE, "numerics.jacobian": "fresh"}))
    fresh = fresh_sim.run()
    assert fresh.summary()["cycles"] == res.summary()["cycles"]
    for key in ("e_t", "e_b"):
        assert np.abs(res.array(key) - fresh.array(key)).max() <= 1e-4 * sim.c
    assert res.summary()["h_min_um"] == pytest.approx(fresh.summary()["h_min_um"], abs=1e-3)
    # the run's own count (other tests step the shared simulation further)
    carried, fresh_n = res.array("solves").sum(), fresh.array("solves").sum()
    assert carried < 0.95 * fresh_n, (carried, fresh_n)   # 0.91 measured


def test_a_failed_bdf2_step_is_retaken_by_euler_and_reported(monkeypatch):
    # the step at 100 deg fails once under BDF2 (as the coupled solve can where a contact ends):
    # it is taken again by backward Euler from the same state, the run goes on, and the summary
    # names the step; every other step keeps BDF2, so the rest of the cycle barely moves
    from taichi_lube.engine.cycle import Simulation
    from taichi_lube.errors import ConvergenceError

    case = load_config(**{**COARSE, "numerics.max_cycles": 1})
    ref = simulate(case, build_progress=False)
    sim = Simulation(case, build_progress=False)
    real = sim.stepper.step
    failed = []

    def step(crank, state, warm):
        if crank.deg == 100 and state.h2 is not None and not failed:
            failed.append(crank.deg)
            raise ConvergenceError("injected failure", iterations=1, residual=1.0, tol=0.0)
        return real(crank, state, warm)

    monkeypatch.setattr(sim.stepper, "step", step)
    res = sim.run()
    assert failed == [100] and not res.failed, res.message
    assert res.summary()["euler_steps_deg"] == [100.0]
    e, e_ref = res.array("e_b"), ref.array("e_b")
    assert np.max(np.abs(e - e_ref)) < 0.01 * sim.c
    assert not np.array_equal(e, e_ref)              # the Euler step did change the history

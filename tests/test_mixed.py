"""Mixed lubrication over the cycle (coarse settings): no contact below the no-contact
minimum film, contact near firing TDC above it, energy split, friction direction."""

import numpy as np
import pytest

from conftest import COARSE, friction_work, johnson_approach
from examples import amplitude_study
from examples.presets import COARSE as COARSE_ELASTIC
from examples.presets import PRE_FIT
from taichi_lube import load_config, simulate
from taichi_lube.solid.contact import composite_modulus


@pytest.fixture(scope="module")
def study(shared_simulate):
    """The paper's mixed case at coarse settings, on the elastic default as it was before the
    Table 1 fit (``presets.PRE_FIT``: eq. 6's factors, the 10 um drop): its contact is long and
    heavy, which these tests of the contact solve need (the calibrated default's contact is
    lighter and is checked in test_baseline.py and on the default grid below). (The rigid
    calibration touches in the intake stroke too, at one corner node, once the time steps
    resolve it: under backward Euler's damping at 4 deg it did not.)"""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(amplitude_study, "simulate", shared_simulate)
        return dict(amplitude_study.run((12, 14, 16), **COARSE_ELASTIC, **PRE_FIT))


@pytest.mark.slow
def test_below_the_no_contact_film_the_contact_model_changes_nothing(coarse_run):
    _, dry = coarse_run
    h_free = dry.summary()["h_min_um"]
    om = 0.5 * h_free
    # with smooth flow factors the amplitude enters only through the contact model
    r = simulate(load_config(**{**COARSE, "surface.waviness_amplitude": f"{om} um", "surface.flow_factors": "smooth"}))
    s = r.summary()
    assert s["contact_ranges_deg"] == [] and s["E_c_J"] == 0.0 and np.all(r.array("F_c") == 0)
    for name in ("e_t", "e_b", "h_min", "F_h", "F_f"):
        assert np.array_equal(r.array(name), dry.array(name)), name


@pytest.mark.slow
def test_above_it_contact_appears_near_firing_tdc_and_pins_the_film(study, coarse_run):
    _, dry = coarse_run
    h_free = dry.summary()["h_min_um"]
    for om, s in study.items():
        assert om > h_free and s["converged"], s["message"]
        ranges = s["contact_ranges_deg"]
        # in the power stroke only, starting just after firing TDC
        assert ranges and all(360 <= a <= b <= 540 for a, b in ranges), ranges
        assert ranges[0][0] <= 400, ranges
        # one main contact period, which carries most of it (a short second one near 480 deg
        # is part of the converged solution: it shows at 0.25 deg under Euler as well)
        widths = [b - a + 4 for a, b in ranges]
        assert max(widths) >= 0.8 * sum(widths), ranges
        assert s["h_min_um"] == pytest.approx(om, rel=0.01)     # the contact holds h near Omega


@pytest.mark.slow
def test_contact_energy_grows_with_amplitude(study):
    E = [study[om]["E_c_J"] for om in (12, 14, 16)]
    assert 0 < E[0] < E[1] < E[2]
    # the contact's share of the friction grows with Omega (the paper's Table 3 trend). Not its
    # duration: on this coarse grid the periodic cycle's contact lasts 84, 80 and 84 deg (the
    # ordering 12 <= 14 <= 16 held only at the looser periodicity of before, 0.01)
    share = [study[om]["E_c_over_E_f"] for om in (12, 14, 16)]
    assert share[0] < share[1] < share[2]
    assert "Table 3" in amplitude_study.tables(sorted(study.items()))


@pytest.mark.slow
def test_a_long_coupled_solve_refreshes_its_preconditioner_and_saves_film_solves(study, monkeypatch):
    """A coupled solve keeps the preconditioner it inherits from the last solve; one whose
    mixing has run ``tolerances.REFRESH_AFTER`` film solves on it (the contact steps, where the
    film has moved on from that linearisation) builds it afresh at its iterate. On the coarse
    cycle at Omega = 16 um, run without the refresh: the same periodic cycle, to the coupling's
    tolerance, with more film solves a step (15.58 against 14.38 when measured)."""
    from taichi_lube.solid import tolerances as ST

    ref = study[16]
    monkeypatch.setattr(ST, "REFRESH_AFTER", 10 ** 9)
    s = simulate(load_config(**{**COARSE_ELASTIC, **PRE_FIT, "surface.waviness_amplitude": "16 um"}),
                 build_progress=False).summary()
    assert s["converged"] and ref["converged"], (s["message"], ref["message"])
    assert s["cycles"] == ref["cycles"] and s["contact_ranges_deg"] == ref["contact_ranges_deg"]
    for name in ("h_min_um", "E_c_J", "E_h_J", "F_c_max_N"):
        assert s[name] == pytest.approx(ref[name], rel=1e-3), name
    assert ref["solves_per_step"] < 0.95 * s["solves_per_step"]


def assert_contact_peak_is_the_law_at_the_minimum_film(case, s, gap_tol):
    """The largest contact pressure of the cycle is Johnson's law (eq. 10 as printed,
    ``conftest.johnson_approach``) at its smallest film: the pressure falls as the film opens,
    so both are at the same node and step. Two of the summary's numbers, found independently
    (a maximum over the contact pressures, a minimum over the film), tied by the law to
    ``gap_tol`` [m], the contact solve's tolerance on the film."""
    m, surf = case.materials, case.surface
    E = composite_modulus(m.skirt_modulus, m.skirt_poisson, m.liner_modulus, m.liner_poisson)
    om = surf.waviness_amplitude
    approach = johnson_approach(s["p_c_max_MPa"] * 1e6, E, om, surf.waviness_wavelength)
    assert abs(om * (1 - approach) - s["h_min_um"] * 1e-6) <= gap_tol, (s["p_c_max_MPa"], s["h_min_um"])


@pytest.mark.slow
def test_contact_friction_opposes_sliding_on_every_stroke():
    # the rigid calibration: contact at corner nodes, in the intake stroke too under BDF2, which
    # the Newton loop converges through with the contact's analytic Jacobian
    case = load_config(**{**COARSE, "surface.waviness_amplitude": "16 um"})
    r = simulate(case)
    assert r.converged, r.message
    v, F_fc, F_f = r.array("v"), r.array("F_fc"), r.array("F_f")
    assert np.all(F_fc * v <= 0)
    assert np.any(F_fc != 0)
    moving = np.abs(v) > 0.05 * np.abs(v).max()
    assert np.all((F_f + F_fc)[moving] * v[moving] < 0)
    s = r.summary()
    # the rigid skirt's contact pressure is the law's root at each node (to 1e-13 of u)
    assert_contact_peak_is_the_law_at_the_minimum_film(case, s, 1e-9 * (16e-6 - s["h_min_um"] * 1e-6))
    # both parts of the friction oppose the sliding, so the energy split adds up: E_f is the
    # work of the total friction force, and E_c/E_f the contact's share of it, here by
    # quadrature in the displacement against the code's in time (2e-4 apart at 4 deg steps)
    assert np.all(F_f * F_fc >= 0)
    slider = (r.crank, case.numerics.crank_step, case.engine.stroke / 2, case.engine.rod_length)
    total, low, high = friction_work(F_f + F_fc, *slider)
    contact = friction_work(F_fc, *slider)[0]
    assert s["E_f_J"] == pytest.approx(total, rel=1e-3)
    assert s["E_c_over_E_f"] == pytest.approx(contact / total, rel=1e-3)
    # the eq. 17 reading of the total friction within the bounds of its constant displacement
    assert low * (1 - 1e-12) <= s["E_f_eq17_J"] <= high * (1 + 1e-12)


def test_grid_study_richardson_recovers_a_known_order():
    from examples import grid_study

    for p in (1.0, 2.0):
        f = [3.0 + 0.7 * h ** p for h in (0.4, 0.2, 0.1)]
        order, limit = grid_study.richardson(*f)
        assert order == pytest.approx(p, rel=1e-12) and limit == pytest.approx(3.0, rel=1e-12)
    assert grid_study.richardson(1.0, 2.0, 1.5) is None        # oscillating: no clean order
    assert grid_study.richardson(1.0, 1.1, 1.3) is None        # diverging


def test_grid_study_windows_split_each_runs_contact_energy_by_crank_angle(tmp_path):
    """E_c per crank window from a run's series: a constant 2 N contact friction at 3 m/s over
    crank 370-389 deg at 1000 rpm (dt = 1/6000 s) is 10 x 6 N m/s x dt = 0.01 J in each of
    370-380 and 380-390, and a run sliding twice as fast gives twice that: the windows sum to
    each run's E_c and each is its closed form. The patch mean's window maximum is the
    series' largest value in the window."""
    import json

    from examples import grid_study

    crank = np.arange(360.0, 400.0)
    for (a, b), speed in (((37, 21), 3.0), ((73, 41), -6.0)):
        folder = tmp_path / grid_study.run_name((a, b), 1.0, 12)
        folder.mkdir()
        F = np.where((crank >= 370) & (crank < 390), 2.0, 0.0)
        patch = 1e6 * np.sin(np.radians(crank))         # its largest in 360-370 is at 369 deg
        np.savetxt(folder / "series.csv", np.column_stack([crank, F, np.full_like(crank, speed), patch]),
                   delimiter=",", header="crank_deg,F_fc_N,v_m/s,p_c_patch_Pa", comments="")
        (folder / "summary.json").write_text(json.dumps(
            {"converged": True, "crank_step_deg": 1.0, "rpm": 1000.0, "contact_band_resolved_share": 0.0}))
    edges, E, P = grid_study.window_energies(str(tmp_path), 12, "paper", ((37, 21), (73, 41)), width=10.0)
    assert list(edges) == [360.0, 370.0, 380.0, 390.0]
    assert E[0] == pytest.approx([0.0, 0.01, 0.01, 0.0], abs=1e-15)
    assert E[1] == pytest.approx([0.0, 0.02, 0.02, 0.0], abs=1e-15)
    assert P[0] == pytest.approx(1e6 * np.sin(np.radians([369.0, 379.0, 389.0, 399.0])), rel=1e-12)
    assert "gained 0.02 J, lost 0 J" in grid_study.windows(str(tmp_path), 12, "paper", ((37, 21), (73, 41)))


@pytest.fixture(scope="module")
def default_mixed():
    """The default case itself (elastic, Omega = 12 um, 37x21 grid) at 2 deg steps."""
    return simulate(load_config(**{"numerics.crank_step": 2}), build_progress=False)


@pytest.mark.slow
def test_default_case_touches_after_firing_tdc_on_the_default_grid(default_mixed):
    s = default_mixed.summary()
    assert s["converged"], s["message"]
    ranges = s["contact_ranges_deg"]
    # the power stroke (the main contact from 382 deg, a short second one at 484-492 deg)
    assert ranges and all(360 <= a <= b <= 540 for a, b in ranges) and ranges[0][0] <= 400, ranges
    assert s["h_min_um"] == pytest.approx(12.0, rel=0.03)        # the contact holds h near Omega
    assert 0 < s["E_c_over_E_f"] < 0.5
    # the elastic skirt spreads the contact: no rigid-corner point load (285 MPa on this grid)
    assert 1 < s["p_c_max_MPa"] < 20
    # the barrel contact meets the law at the deformed film to a tenth of the coupling's
    # tolerance (solid.tolerances.CONTACT_TOL_FACTOR); here to the whole of it
    case = load_config(**{"numerics.crank_step": 2})
    assert_contact_peak_is_the_law_at_the_minimum_film(case, s, case.numerics.elastic_tol * case.skirt.clearance)


@pytest.mark.slow
def test_the_patch_mean_contact_pressure_converges_where_the_nodal_peak_does_not(study):
    """The contact after firing TDC runs along the skirt's free lower edge, so its nodal peak
    grows as the edge row narrows (19x11 to 37x21); its mean over a 10 mm patch, which reads the
    load per length of edge, moves by a few percent (README, grid study; the case before the
    Table 1 fit, as ``study``)."""
    coarse = study[12]
    run = simulate(load_config(**{**PRE_FIT, "numerics.crank_step": 2}), build_progress=False)
    fine = run.summary()
    assert fine["contact_patch_mm"] == pytest.approx(10.0)
    assert fine["p_c_max_MPa"] > 1.3 * coarse["p_c_max_MPa"]
    assert fine["p_c_patch_max_MPa"] == pytest.approx(coarse["p_c_patch_max_MPa"], rel=0.1)
    for s in (coarse, fine):
        assert 0 < s["p_c_patch_max_MPa"] < s["p_c_max_MPa"]
    series = run.array("p_c_patch")
    assert np.all((series > 0) == (run.array("p_c_max") > 0))


def test_contact_ranges_follow_the_load_threshold():
    from taichi_lube.engine.analysis import contact_ranges, in_contact

    crank = np.arange(0.0, 20.0)
    F = np.zeros(20)
    F[3] = 0.5                          # one node grazing Omega: nil load
    F[8:14] = [5, 100, 400, 300, 60, 2]
    nodes = (F > 0).astype(int)
    assert contact_ranges(crank, in_contact(F, nodes, 0.0), 1.0) == [[3.0, 3.0], [8.0, 13.0]]
    assert contact_ranges(crank, in_contact(F, nodes, 0.01), 1.0) == [[8.0, 12.0]]
    assert contact_ranges(crank, in_contact(-F, nodes, 0.2), 1.0) == [[9.0, 11.0]]   # |F_c|
    assert contact_ranges(crank, in_contact(np.zeros(20), np.zeros(20), 0.01), 1.0) == []


def test_the_contact_band_counts_the_loaded_columns_only():
    from taichi_lube.engine.results import contact_band

    P = np.zeros((9, 11))
    assert contact_band(P) == 0
    P[2:7, -1] = 5e6                    # a line load along the free edge (last axial node)
    assert contact_band(P) == 1
    P[4, -4:] = 5e6                     # a band 4 nodes across in the middle column
    # the other columns (one node, 1/8 of the load each) still carry 10% or more
    assert contact_band(P) == 1
    P[[2, 3, 5, 6], -1] = 1e6           # now 1/24 each: below the share, left out
    assert contact_band(P) == 4
    assert contact_band(P, share=0.01) == 1


def test_the_resolved_share_weights_the_bands_by_the_contact_load():
    from taichi_lube.engine.analysis import RESOLVED_BAND, resolved_share

    F = np.array([0.0, -20.0, 50.0, 400.0, 300.0, 30.0, 0.0])
    band = np.array([0, 1, 2, 5, RESOLVED_BAND, 1, 0])
    assert resolved_share({"F_c": F, "contact_band": band}) == pytest.approx(700.0 / 800.0, rel=1e-15)
    assert resolved_share({"F_c": np.zeros(7), "contact_band": band}) is None
    assert resolved_share({"F_c": F}) is None          # a result recorded before the band

"""The elastic skirt and barrel in the cycle (coarse settings): the coupled solve is consistent
with the pressures it reports, the barrel contact meets its complementarity conditions, and the
elastic and rigid skirts differ as the paper reports."""

import dataclasses

import numpy as np
import pytest

from examples.presets import COARSE
from taichi_lube import load_config, simulate
from taichi_lube.solid.contact import Johnson, eq10
from taichi_lube.solid.coupling import barrel_contact
from taichi_lube.engine.cycle import Simulation

ELASTIC = {**COARSE, "numerics.elastic": True}


@pytest.fixture(scope="module")
def runs():
    el = Simulation(load_config(**ELASTIC), build_progress=False)
    r_el = el.run()
    r_rg = simulate(load_config(**{**ELASTIC, "numerics.elastic": False}), build_progress=False)
    return el, r_el, r_rg


@pytest.mark.slow
def test_elastic_cycle_converges_and_reports_its_compliance(runs):
    sim, r, _ = runs
    s = r.summary()
    assert s["converged"], s["message"]
    assert s["elastic"] and s["compliance"]["skirt"]["source"] == "builtin"
    assert s["periodicity_errors"][-1] <= sim.case.numerics.periodic_tol
    assert 1.0 < s["d_max_um"] < sim.c * 1e6                     # opens the gap, by less than c
    assert np.all(r.array("elastic_iters") >= 1)


@pytest.mark.slow
def test_reported_deformation_is_the_influence_sum_of_the_reported_pressure(runs):
    """Recompute d = (C_s + C_c) ((p + P_c) A) (numerics.deformation_load = "total": both bodies
    under both pressures) from the cached matrices, read independently, at every fifth step of
    the last cycle, and the film h = h_rigid(e) + d."""
    sim, r, _ = runs
    info = r.summary()["compliance"]
    with np.load(info["skirt"]["cache"]) as f:
        Cs = f["C"]
    with np.load(info["liner"]["cache"]) as f:
        Cc = f["C"]
    A = sim.grid.area.ravel()
    tol = sim.case.numerics.elastic_tol * sim.c
    e_t, e_b = r.array("e_t"), r.array("e_b")
    for k in range(0, len(r.crank), 5):
        p, Pc, d, h = (r.fields[n][k] for n in ("p", "P_c", "d", "h"))
        d_ref = ((Cs + Cc) @ ((p + Pc).ravel() * A)).reshape(p.shape)
        # d_s is the fixed point to tol; the film solve at the last iterate adds its own noise
        assert np.abs(d - d_ref).max() <= 10 * tol, r.crank[k]
        h_ref = sim.grid.thickness(sim.c, e_t[k], e_b[k]) + d_ref
        assert np.abs(h - h_ref).max() <= 10 * tol


@pytest.mark.slow
def test_elastic_and_rigid_skirts_differ_as_in_the_paper(runs):
    """Paper Fig. 7: the elastic skirt's minimum film comes early in the power stroke (near
    395 deg), the rigid one's late (550 deg). Both runs here are the same case but for
    numerics.elastic."""
    _, r_el, r_rg = runs
    se, sr = r_el.summary(), r_rg.summary()
    assert sr["converged"] and sr["d_max_um"] == 0.0
    assert 360 < se["h_min_crank_deg"] < sr["h_min_crank_deg"] < 540
    # the yielding skirt lets its lower end travel further toward the thrust side
    assert se["e_b_range_um"][0] < sr["e_b_range_um"][0]


def test_barrel_contact_meets_its_complementarity_conditions():
    sim = Simulation(load_config(**{**ELASTIC, "surface.waviness_amplitude": "12 um"}), build_progress=False)
    law = Johnson(12e-6, 250e-6, sim.E)
    g = sim.grid
    # a tilted skirt pressed into the bore: the lower thrust-side nodes would overlap Omega
    h1 = g.thickness(sim.c, -20e-6, -30e-6)
    mask = ~g.relief
    P, d_c = barrel_contact(h1, np.zeros_like(h1), law, sim.elastic, 1e-13, mask)
    h = h1 + d_c
    on = P > 0
    assert on.sum() >= 3 and not np.any(P[~mask])
    assert np.allclose(d_c.ravel(), sim.elastic.barrel.C @ (P.ravel() * sim.elastic.area), rtol=1e-12, atol=1e-18)
    # in contact: eq. 10 holds at the deformed film; out of it: the film is at or above Omega
    delta = (12e-6 - h[on]) / 12e-6
    assert np.all(np.abs(eq10(P[on] / sim.E, delta, 12e-6, 250e-6)) <= 1e-13 / 12e-6)   # the gap tolerance
    assert np.all(h[mask & ~on] >= 12e-6 * (1 - 1e-8))
    # the barrel yields: less pressure than the rigid barrel would carry at the same h1
    assert P.max() < law.pressure(np.where(mask, h1, np.inf)).max()


def test_contact_response_is_the_derivative_of_the_barrel_contact():
    """The preconditioner's dh/dx (coupling.contact_response, from the linearised contact
    conditions) against central finite differences of the barrel-contact solve itself."""
    from taichi_lube.solid.coupling import contact_response

    sim = Simulation(load_config(**{**ELASTIC, "surface.waviness_amplitude": "12 um"}), build_progress=False)
    law = Johnson(12e-6, 250e-6, sim.E)
    h1 = sim.grid.thickness(sim.c, -20e-6, -30e-6)
    mask = ~sim.grid.relief
    P, d_c = barrel_contact(h1, np.zeros_like(h1), law, sim.elastic, 1e-13, mask)
    a, Q = contact_response(P, law, sim.elastic)
    assert a.size >= 3
    rng = np.random.default_rng(0)
    dx = 1e-8 * rng.standard_normal(h1.size)
    dx[~mask.ravel()] = 0.0
    dh = []
    for sgn in (1, -1):
        x = h1 + sgn * dx.reshape(h1.shape)
        Ps, dcs = barrel_contact(x, P, law, sim.elastic, 1e-13, mask)
        assert np.array_equal(Ps > 0, P > 0)          # the same contact set: the response is linear there
        dh.append((x + dcs).ravel())
    fd = (dh[0] - dh[1]) / 2
    lin = dx - Q @ dx[a]
    assert np.max(np.abs(fd - lin)) <= 1e-3 * np.max(np.abs(dx))
    # the contact takes up most of the opening's change on its own nodes: it is stiffer than the barrel
    assert np.max(np.abs(lin[a])) < 0.5 * np.max(np.abs(dx[a]))


def test_coupled_solve_below_the_film_noise_floor_takes_precise_film_solves():
    """A film whose pressures carry an error proportional to its tolerance (random, fresh at
    every solve) puts a floor under the fixed point's residual, 5 x tol here. The coupled solve
    then reruns its rounds with precise film solves (a tenth of the error) and converges; a film
    that ignores ``precise`` keeps the floor, and the solve fails, naming its worst node."""
    from taichi_lube.film import solve
    from taichi_lube.solid import tolerances as ST
    from taichi_lube.solid.coupling import Loading, solve_elastic
    from taichi_lube.errors import ConvergenceError

    sim = Simulation(load_config(**{**ELASTIC, "surface.waviness_amplitude": "12 um"}), build_progress=False)
    loading = Loading(sim.elastic, "total")
    g = sim.grid
    h0 = g.thickness(sim.c, -5e-6, -10e-6)
    mask = ~g.relief
    A = sim.elastic.area
    rng = np.random.default_rng(1)
    p_ref = solve(sim.model.problem, h0, (0.0, 5.0), tol=1e-10).p
    unit = np.abs(loading.film((p_ref.max() * rng.uniform(-1, 1, h0.size)) * A)).max()
    tol = 1e-9
    eps = 5 * tol / unit

    def noisy(honours_precise):
        def film(h, precise=False):
            sol = solve(sim.model.problem, h, (0.0, 5.0), tol=1e-10)
            scale = eps * (ST.PRECISE_FILM_FACTOR if precise and honours_precise else 1.0)
            noise = scale * p_ref.max() * rng.uniform(-1, 1, h.shape) * (sol.p > 0)
            return dataclasses.replace(sol, p=sol.p + noise)
        return film

    law = Johnson(12e-6, 250e-6, sim.E)
    es = solve_elastic(h0, noisy(True), law, loading, np.zeros_like(h0), np.zeros_like(h0), mask, tol=tol)
    assert es.residual <= tol
    with pytest.raises(ConvergenceError, match=r"worst at film node \(\d+, \d+\)"):
        solve_elastic(h0, noisy(False), law, loading, np.zeros_like(h0), np.zeros_like(h0), mask, tol=tol)

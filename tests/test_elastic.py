"""The elastic skirt and barrel in the cycle (coarse settings): the coupled solve is consistent
with the pressures it reports, the barrel contact meets its complementarity conditions, and the
elastic and rigid skirts differ as the paper reports."""

import numpy as np
import pytest

from conftest import johnson_approach
from examples.presets import COARSE, PRE_FIT
from taichi_lube import load_config
from taichi_lube.solid.contact import Johnson
from taichi_lube.solid.coupling import barrel_contact
from taichi_lube.engine.cycle import Simulation
from taichi_lube.film.skirt import SkirtGrid

_GRID_FROM_CASE = SkirtGrid.from_case

ELASTIC = {**COARSE, "numerics.elastic": True}


@pytest.fixture(scope="module")
def runs(shared_simulate):
    """(the elastic case's Simulation, run: the prediction test steps on from its end; its
    result; the rigid one's), on the default case before the Table 1 fit (``presets.PRE_FIT``),
    whose longer contact the prediction and the Fig. 7 comparison were characterised on."""
    case = load_config(**ELASTIC, **PRE_FIT)
    el = Simulation(case, build_progress=False)
    r_el = shared_simulate(case, sim=el)
    return el, r_el, shared_simulate(load_config(**{**ELASTIC, **PRE_FIT, "numerics.elastic": False}))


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
def test_reported_deformation_is_reciprocal_in_the_reported_pressure(runs):
    """The reported openings and pressures of the last cycle, read without the compliance: the
    skirt and the barrel are linear elastic, so the work of one step's nodal loads
    F = (p + P_c) A (numerics.deformation_load = "total": both bodies under both pressures; A
    the trapezoid weights, written here) through another step's opening equals the converse,
    F_a . d_b = F_b . d_a (Maxwell-Betti), and each step's own work F . d is positive. An opening
    lagging its pressure, made of part of it, or of other weights, breaks the reciprocity. The
    film is the rigid skirt's, opened by d: a least-squares split of h - d - f into
    c + e(y) cos(theta) gives back the clearance and the step's eccentricities."""
    sim, r, _ = runs
    g = sim.grid
    w = lambda x: 0.5 * (np.r_[0.0, np.diff(x)] + np.r_[np.diff(x), 0.0])      # noqa: E731
    A = g.R * np.outer(w(g.theta), w(g.y))
    F = np.stack([((p + Pc) * A).ravel() for p, Pc in zip(r.fields["p"], r.fields["P_c"])])
    d = np.stack([x.ravel() for x in r.fields["d"]])
    tol = sim.case.numerics.elastic_tol * sim.c
    work = F @ d.T                                   # work[a, b] = F_a . d_b
    # d is the fixed point to tol (the film solve at the last iterate adds its own noise)
    bound = 10 * tol * (np.abs(F).sum(axis=1)[:, None] + np.abs(F).sum(axis=1)[None, :])
    assert np.all(np.abs(work - work.T) <= bound), np.max(np.abs(work - work.T) / bound)
    assert np.all(np.diag(work) > 10 * tol * np.abs(F).sum(axis=1))
    wet = ~g.relief
    Y, C = np.meshgrid(g.y / g.L, np.cos(g.theta))
    design = np.column_stack([np.ones(wet.sum()), (C * (1 - Y))[wet], (C * Y)[wet]])
    for k, (h, dk) in enumerate(zip(r.fields["h"], r.fields["d"])):
        c, e_t, e_b = np.linalg.lstsq(design, (h - dk - g.f)[wet], rcond=None)[0]
        assert c == pytest.approx(sim.c, abs=tol) and e_t == pytest.approx(r.array("e_t")[k], abs=tol)
        assert e_b == pytest.approx(r.array("e_b")[k], abs=tol)


@pytest.mark.slow
def test_elastic_and_rigid_skirts_differ_as_in_the_paper(runs):
    """Paper Fig. 7: the elastic skirt's minimum film comes early in the power stroke, near
    395 deg, the rigid one's later, at 550 deg, just past the power stroke's BDC (540), at the
    end of a contact the rigid skirt has there from 445 deg. This model reproduces the elastic
    skirt's (docs/validation.md: 395 deg on 37x21, the contact from 382) and the order, not the
    rigid skirt's 550: its rigid skirt never touches the barrel (the support and wall of the
    paper's skirt are not published; this one's let the elastic skirt's lower end, not the rigid
    one's, reach Omega), so its minimum film is the hydrodynamic one within the power stroke
    (450 deg on 37x21). Both runs here are the same case but for numerics.elastic."""
    _, r_el, r_rg = runs
    se, sr = r_el.summary(), r_rg.summary()
    assert sr["converged"] and sr["d_max_um"] == 0.0
    at = (se["h_min_crank_deg"], sr["h_min_crank_deg"], sr["contact_ranges_deg"])
    assert abs(se["h_min_crank_deg"] - 395) <= 12, at          # the paper's, within three steps
    assert se["h_min_crank_deg"] + 40 <= sr["h_min_crank_deg"] < 540, at
    assert se["contact_ranges_deg"] and sr["contact_ranges_deg"] == [], at
    # the yielding skirt lets its lower end travel further toward the thrust side
    assert se["e_b_range_um"][0] < sr["e_b_range_um"][0]


def pressed(sim, depth=6e-6, amplitude=12e-6):
    """The rigid film of a skirt tilted (e_b - e_t = -10 um) and pressed toward the thrust side
    until its closest wetted node overlaps Omega by ``depth``, whatever the case's profile."""
    h = sim.grid.thickness(sim.c, -20e-6, -30e-6)
    s = np.min(h[~sim.grid.relief]) - (amplitude - depth)       # cos(theta) = 1 on the thrust line
    return sim.grid.thickness(sim.c, -20e-6 - s, -30e-6 - s)


def test_barrel_contact_meets_its_complementarity_conditions():
    sim = Simulation(load_config(**{**ELASTIC, "surface.waviness_amplitude": "12 um"}), build_progress=False)
    law = Johnson(12e-6, 250e-6, sim.E)
    g = sim.grid
    # a tilted skirt pressed into the bore: the lower thrust-side nodes would overlap Omega
    h1 = pressed(sim)
    mask = ~g.relief
    P, d_c = barrel_contact(h1, np.zeros_like(h1), law, sim.elastic, 1e-13, mask)
    h = h1 + d_c
    on = P > 0
    assert on.sum() >= 3 and not np.any(P[~mask])
    assert np.allclose(d_c.ravel(), sim.elastic.barrel.C @ (P.ravel() * sim.elastic.area), rtol=1e-12, atol=1e-18)
    # in contact: eq. 10 as printed holds at the deformed film; out of it: the film is at or
    # above Omega
    delta = (12e-6 - h[on]) / 12e-6
    assert np.all(np.abs(johnson_approach(P[on], sim.E, 12e-6, 250e-6) - delta) <= 1e-13 / 12e-6)   # the gap tolerance
    assert np.all(h[mask & ~on] >= 12e-6 * (1 - 1e-8))
    # the barrel yields: less pressure than the rigid barrel would carry at the same h1
    assert P.max() < law.pressure(np.where(mask, h1, np.inf)).max()


def test_barrel_contact_closes_a_node_its_candidates_left_out():
    """The contact solve works on the nodes within the onset; a node outside them that the
    opening under the load would still close (a compliance with negative coupling: a shell
    bulging beside a load) must join, so that the complementarity conditions hold at every node."""
    from types import SimpleNamespace

    from taichi_lube.solid.deformation import InfluenceSum

    E = 2.0e11
    law = Johnson(12e-6, 250e-6, E)
    C = np.array([[2.0e-8, -1.5e-8, 0.0], [-1.5e-8, 2.0e-8, 0.0], [0.0, 0.0, 2.0e-8]])   # [m/N], SPD
    area = np.full(3, 1e-5)
    sums = InfluenceSum(C, "numpy")
    el = SimpleNamespace(skirt=sums, barrel=sums, area=area)
    h1 = 12e-6 + np.array([[-1.0e-6, 0.2e-6, 5.0e-6]])       # node 1 above the onset, unloaded
    tol = 1e-13
    P, d_c = barrel_contact(h1, np.zeros_like(h1), law, el, tol, np.ones_like(h1, bool))
    P = P.ravel()
    assert P[0] > 0 and P[1] > 0 and P[2] == 0            # node 1 was closed by node 0's load
    R = h1.ravel() - 12e-6 + C @ (area * P) + 12e-6 * johnson_approach(P, E, 12e-6, 250e-6)
    assert np.all(np.abs(R[P > 0]) <= tol) and np.all(R[P == 0] >= -tol)
    assert np.allclose(d_c.ravel(), C @ (area * P), rtol=1e-12, atol=0)


def test_contact_response_is_the_derivative_of_the_barrel_contact():
    """The preconditioner's dh/dx (coupling.contact_response, from the linearised contact
    conditions) against central finite differences of the barrel-contact solve itself."""
    from taichi_lube.solid.coupling import contact_response

    sim = Simulation(load_config(**{**ELASTIC, "surface.waviness_amplitude": "12 um"}), build_progress=False)
    law = Johnson(12e-6, 250e-6, sim.E)
    h1 = pressed(sim)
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


def _grid_of_the_captures(case):
    """The skirt grid the captures below were made on: the relief's p = 0 held from the first
    node inside it, each node outside keeping its whole cell. A capture is a state of that
    film; replayed on today's grid, whose edge nodes hold p = 0, it is another problem."""
    from dataclasses import replace

    from taichi_lube.grid import trapezoid_weights

    g = _GRID_FROM_CASE(case)
    deg, sk = np.degrees(g.theta), case.skirt
    inside = np.zeros(g.relief.shape, bool)
    for d in (deg, 360.0 - deg):
        inside[(d > sk.relief_start + 1e-9) & (d < sk.relief_end - 1e-9), :] = True
    cell = g.R * np.outer(trapezoid_weights(g.theta), trapezoid_weights(g.y))
    return replace(g, relief=inside, area=cell * ~inside, rim=None)


def _captured(name, **overrides):
    """A coupled solve captured from a run (``data/<name>.npz``: the rigid film, the start and
    warm starts, the film history, its tolerance; a fallback start where the run had one) on
    the case of ``overrides``: (sim, tol, coupled), ``coupled(start, fallback=None, noise=0.0,
    solver=solve_elastic, **kw)`` the solve from the deformation ``start`` with the capture's
    film history and warm starts. ``noise``: each film solve's pressure scaled by 1 + noise x
    a fresh standard normal per node (a film that cannot settle); ``kw``: more arguments of
    the solver."""
    import os
    from dataclasses import replace

    from taichi_lube.film import Transient, linearise, solve
    from taichi_lube.solid.coupling import CoupledProblem, CoupledSettings, CoupledStart, solve_elastic

    from unittest import mock

    D = np.load(os.path.join(os.path.dirname(__file__), "data", f"{name}.npz"))
    with mock.patch.object(SkirtGrid, "from_case", _grid_of_the_captures):
        sim = Simulation(load_config(**overrides), build_progress=False)
    m = sim.model
    older = (D["h_older"], D["g_older"]) if "h_older" in D else ()
    tr = Transient(float(D["dt"]) if "dt" in D else sim.dt, D["h_old"], D["g_old"], *older)
    tol = float(D["tol"])

    def coupled(start, fallback=None, noise=0.0, solver=solve_elastic, **kw):
        last = [D["p_last"], D["g_last"]]
        rng = np.random.default_rng(0)

        def film(h):
            sol = solve(m.problem, h, (0.0, float(D["v"])), transient=tr, p0=last[0], g0=last[1], tol=1e-10)
            last[:] = [sol.p, sol.g]
            return replace(sol, p=sol.p * (1.0 + noise * rng.standard_normal(sol.p.shape))) if noise else sol

        problem = CoupledProblem(D["h0"], film, m.law, m.loading, ~sim.grid.relief,
                                 lambda h, sol: linearise(m.problem, sol))
        settings = CoupledSettings(tol=tol, **{k: kw.pop(k) for k in ("max_iter", "hint", "rank_tol") if k in kw})
        return solver(problem, CoupledStart(start, D["P0"], fallback), settings, **kw)

    coupled.d_s0 = D["d_s0"]
    coupled.fallback = (D["fallback_d_s"], float(D["fallback_threshold"])) if "fallback_d_s" in D else None
    return sim, tol, coupled


@pytest.fixture(scope="module")
def stall():
    """The coupled solve captured at Omega = 16 um, 409 deg on the default grid
    (``data/stall_omega16_409deg.npz``, ``_captured``)."""
    return _captured("stall_omega16_409deg", **{"surface.waviness_amplitude": "16 um"})


@pytest.mark.slow
def test_coupled_solve_converges_where_the_contact_ends(stall):
    """A coupled solve captured where the old monotone descent stalled: the default case at
    Omega = 16 um, 409 deg, the contact ending (15 nodes), stalled at max |G(d) - d| = 4.4e-11 m
    against 3.5e-11 m after 200 film solves. The film solves are not the floor there (two warm
    starts give G within 2e-15 m); the Newton step makes the residual rise before it falls. The
    descent's uphill Newton steps converge it."""
    sim, tol, coupled = stall
    es = coupled(coupled.d_s0)
    m = sim.model
    assert es.residual <= tol and es.iterations < 100
    assert (es.P_c > 0).sum() >= 10
    # the fixed point it reports: G(d) = d to tol, recomputed from its own film pressure
    G = m.loading.film(es.sol.p.ravel() * sim.elastic.area).reshape(es.d_s.shape)
    assert np.abs(G - es.d_s).max() <= tol


@pytest.mark.slow
def test_deformation_prediction_follows_the_piston_not_the_clock(runs):
    """Within a step, the deformation of a trial position is predicted from the last evaluated
    one by the sensitivity d(d_s)/de. A step's first evaluation must not secant-update it against
    the last step's: that difference is the step's motion in time, and the update put the next
    trial's prediction 0.1 to 0.9 um off where Newton had moved the piston by nanometres, 5 to
    45 times the deformation's change. Here, from the periodic cycle's end, the step's first
    evaluation and then trials 35 nm away in five directions: each prediction errs by less than
    a third of the deformation's change. (The sensitivity is the cycle's secant estimate, 8 to
    27% off the response here depending on the direction: no tighter bound holds in every
    direction.)"""
    from taichi_lube.engine.models import extrapolate

    from dataclasses import replace

    sim, r, _ = runs
    m, state = sim.model, sim.final_state
    crank = sim.crank(sim.step_deg)
    e1 = extrapolate(state.e1, state.e2, state.e3, sim.case.numerics.predictor)
    # the memory the run ended with (its sensitivity measured over the cycle), at a step's start
    _, memory = m.evaluate(e1, state, crank, replace(sim.final_warm.memory, first=True))
    d1 = memory.warm.d_s.copy()
    ratios = []
    for direction in ([1.0, -0.5], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.5], [1.0, 1.0]):
        e2 = e1 + 1e-3 * sim.c * np.array(direction)
        predicted = m.predicted_deformation(e2, state, d1, memory)
        _, trial = m.evaluate(e2, state, crank, memory)
        change = np.abs(trial.warm.d_s - d1).max()
        assert change > 1e-10                   # the trial does move the deformation
        ratios.append(np.abs(predicted - trial.warm.d_s).max() / change)
    assert max(ratios) < 1.0 / 3.0, ratios


@pytest.mark.slow
def test_a_failed_coupled_solve_says_whether_more_solves_would_help(stall):
    """The report of a coupled solve that fails: cut off while still converging, it advises more
    film solves; on a film that cannot settle (its pressure with 1% random noise: a floor far
    above the tolerance) it says the iteration stalled, that more solves will not reach the
    tolerance, passes on the caller's hint, and reports the retry with a fuller factor too."""
    from taichi_lube.errors import ConvergenceError

    sim, tol, coupled = stall
    with pytest.raises(ConvergenceError, match="try a larger numerics.max_elastic") as cut:
        coupled(coupled.d_s0, max_iter=5)
    assert "stalled" not in str(cut.value)
    with pytest.raises(ConvergenceError, match="the iteration stalled") as stalled:
        coupled(coupled.d_s0, noise=0.01, max_iter=60, hint="a hint")
    msg = str(stalled.value)
    assert "will not reach it" in msg and "; a hint" in msg and "try a larger" not in msg
    assert "retried with the preconditioner at rank_tol" in msg      # both tries reported


def test_a_stalled_coupled_solve_is_retried_with_a_fuller_preconditioner(monkeypatch):
    """A step's first coupled solve captured where the contact ends on 19x11 at Omega = 12 um
    (416 deg of the 7th cycle, in a run whose path had drifted there, where it failed:
    ``data/contact_end_19x11_omega12_416deg.npz``, with the BDF2 history, warm starts and
    fallback the run had). With the preconditioner truncated at rank_tol 0.1 (the compliance's
    leading eigenpairs only) it stalls there, its residual held near 1e-5 m; solve_elastic then
    retries with the eigenpairs down to 1e-5, which keep the local response at the contact
    nodes, and converges. The answer is a fixed point, recomputed from its own film pressure,
    with the contact on a few nodes."""
    from taichi_lube.errors import ConvergenceError
    from taichi_lube.solid import coupling
    from taichi_lube.solid import tolerances as ST

    sim, tol, coupled = _captured("contact_end_19x11_omega12_416deg", **{
        "numerics.grid_theta": 19, "numerics.grid_axial": 11, "surface.waviness_amplitude": "12 um"})
    monkeypatch.setattr(ST, "PRECONDITIONER_RANK_TOL", 0.1)

    def run(solver, **kw):
        return coupled(coupled.d_s0, coupled.fallback, solver=solver, **kw)

    with pytest.raises(ConvergenceError, match="stalled") as low_rank:
        run(lambda problem, start, settings: coupling.CoupledSolver(
            problem, settings, ST.PRECONDITIONER_RANK_TOL, coupling.AndersonHistory()).solve(start))
    assert low_rank.value.residual > 1e3 * tol
    es = run(coupling.solve_elastic)
    assert es.residual <= tol and es.iterations > low_rank.value.iterations
    G = sim.model.loading.film(es.sol.p.ravel() * sim.elastic.area).reshape(es.d_s.shape)
    assert np.abs(G - es.d_s).max() <= tol
    assert 1 <= (es.P_c > 0).sum() <= 10


@pytest.mark.slow
def test_a_start_far_off_falls_back_to_the_last_deformation(stall):
    """A step's first coupled solve starts from the deformation extrapolated in time; where the
    contact ends that start can be clearances off (19x11, Omega = 12 um: 0.1 to 0.5 mm, and the
    solve failed). With the last deformation as its fallback, a start 2 clearances off converges
    to the same fixed point as the solve started at the fallback, at the cost of the one trial;
    so does a start that would close the gap, which without the fallback is refused."""
    from taichi_lube.errors import ConvergenceError

    sim, tol, coupled = stall
    ref = coupled(coupled.d_s0)
    far = coupled.d_s0 + 2.0 * sim.c
    es = coupled(far, fallback=(coupled.d_s0, sim.c))
    assert es.residual <= tol and ref.residual <= tol
    assert np.abs(es.d_s - ref.d_s).max() <= 10 * tol
    assert es.iterations <= ref.iterations + 3
    closing = coupled.d_s0 - 3.0 * sim.c
    with pytest.raises(ConvergenceError, match="closes the gap"):
        coupled(closing)
    es = coupled(closing, fallback=(coupled.d_s0, sim.c))
    assert es.residual <= tol and np.abs(es.d_s - ref.d_s).max() <= 10 * tol

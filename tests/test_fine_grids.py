"""Fine grids (issue 16): the FE compliance on its own grid, interpolated onto the film's; the
low-rank preconditioner; the coarse-grid start and the periodic extrapolation of the cycle."""

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from examples.presets import COARSE
from taichi_lube import load_config, simulate
from taichi_lube.config import ConfigError
from taichi_lube.grid import coarsened, tensor_interpolation
from taichi_lube.solid import compliance as cp
from taichi_lube.solid.deformation import InfluenceSum, InterpolatedSum, fe_grid

E, NU = 70e9, 0.33
SKIRT = cp.Shell(0.054, 0.06, 0.0, 0.07, E, NU, "outer", clamp_lo=True, boss_y=0.03, boss_radius=0.03)


def bilinear_matrix(src_t, src_y, dst_t, dst_y):
    """P by scipy's RegularGridInterpolator, one FE basis field at a time (an independent path)."""
    T, Y = np.meshgrid(dst_t, dst_y, indexing="ij")
    pts = np.column_stack([T.ravel(), Y.ravel()])
    cols = []
    for k in range(src_t.size * src_y.size):
        e = np.zeros(src_t.size * src_y.size)
        e[k] = 1.0
        cols.append(RegularGridInterpolator((src_t, src_y), e.reshape(src_t.size, src_y.size))(pts))
    return np.column_stack(cols)


def test_tensor_interpolation_is_bilinear_and_the_identity_on_its_own_grid():
    tc, yc = np.linspace(0, np.pi, 7), np.linspace(0, 0.07, 5)
    tf, yf = np.linspace(0, np.pi, 19), np.linspace(0, 0.07, 11)
    P = tensor_interpolation(tc, yc, tf, yf)
    assert np.allclose(P.toarray(), bilinear_matrix(tc, yc, tf, yf), atol=1e-14)
    assert np.allclose(P.sum(axis=1), 1.0)
    Tc, Yc = np.meshgrid(tc, yc, indexing="ij")
    Tf, Yf = np.meshgrid(tf, yf, indexing="ij")
    field = lambda t, y: 2.0 + 3.0 * t - 40.0 * y + 5.0 * t * y                # bilinear
    assert np.allclose(P @ field(Tc, Yc).ravel(), field(Tf, Yf).ravel(), rtol=1e-13)
    assert np.array_equal(tensor_interpolation(tf, yf, tf, yf).toarray(), np.eye(tf.size * yf.size))


def test_coarsened_grids_subsample_the_film_nodes():
    assert coarsened(145, 81, 2993) == (73, 41) and coarsened(145, 81, 777) == (37, 21)
    assert coarsened(37, 21, 2993) == (37, 21)
    nt, ny = coarsened(100, 37, 2993)
    assert nt * ny <= 2993 and (nt, ny) == (51, 19)


def test_interpolated_sum_is_p_c_pt():
    rng = np.random.default_rng(2)
    tc, yc, tf, yf = np.linspace(0, 1, 5), np.linspace(0, 1, 4), np.linspace(0, 1, 13), np.linspace(0, 1, 7)
    Q = rng.standard_normal((20, 20))
    Cc = Q @ Q.T + 20 * np.eye(20)
    loaded = np.ones(13 * 7, bool)
    loaded[[5, 40]] = False
    P = bilinear_matrix(tc, yc, tf, yf)
    C = P @ Cc @ P.T * loaded                                   # unloaded nodes: zero columns
    op = InterpolatedSum(tensor_interpolation(tc, yc, tf, yf), InfluenceSum(Cc, "numpy"), loaded)
    x = rng.standard_normal(13 * 7)
    assert np.allclose(op(x), C @ x, rtol=1e-12)
    rows, cols = np.array([0, 7, 50, 90]), np.array([3, 5, 60])
    assert np.allclose(op.submatrix(rows, cols), C[np.ix_(rows, cols)], rtol=1e-12)
    assert np.allclose(op.columns(cols), C[:, cols], rtol=1e-12)
    two = op.plus(InterpolatedSum(op.P, InfluenceSum(2 * Cc, "numpy"), loaded))
    assert isinstance(two, InterpolatedSum) and np.allclose(two(x), 3 * (C @ x), rtol=1e-12)
    # the spectrum at full rank reproduces every loaded column
    V, s = op.spectrum(1e-14)
    assert np.allclose((V * s) @ V[loaded].T, C[:, loaded], rtol=1e-10, atol=1e-12 * np.abs(C).max())
    # a dense operator beside it: summed term by term
    mixed = op.plus(InfluenceSum(C, "numpy"))
    assert np.allclose(mixed(x), 2 * (C @ x), rtol=1e-12)


def test_an_interpolated_compliance_lacks_the_local_give_at_the_free_edge():
    """What the interpolation leaves out is each film node's own response (the diagonal), and
    at the skirt's free edge, where the mixed contact sits, that decides the contact's share
    of the load (README, grid study: 73x41 on the 37x21 FE model gave a fifth of the contact
    energy of 73x41 on its own). Along the free edge the FE model on 7x4 and 13x7 nodes,
    interpolated onto 25x13, gives every node less self-compliance than the 25x13 FE model,
    and more of it on the finer FE grid."""
    tf, yf = np.linspace(0, np.pi, 25), np.linspace(0, 0.07, 13)
    own = np.diag(cp.shell_compliance(SKIRT, tf, yf)).reshape(25, 13)[:, -1]      # y = L: free edge
    ratios = []
    for nt, ny in ((7, 4), (13, 7)):
        tc, yc = np.linspace(0, np.pi, nt), np.linspace(0, 0.07, ny)
        op = InterpolatedSum(tensor_interpolation(tc, yc, tf, yf), InfluenceSum(cp.shell_compliance(SKIRT, tc, yc)))
        ratios.append(np.diag(op.dense()).reshape(25, 13)[:, -1] / own)
    assert np.all(ratios[0] < 1.0) and np.all(ratios[1] < 1.0), ratios
    assert np.all(ratios[1] > ratios[0]), ratios


def test_fe_compliance_on_a_coarser_grid_converges_to_the_film_grid_one():
    """The FE model on 7x4 and 13x7 nodes, interpolated onto a 25x13 film grid, against the FE
    model on the film grid itself: the opening under a smooth load converges with the FE grid
    (the error at least halves per halving of the FE spacing)."""
    tf, yf = np.linspace(0, np.pi, 25), np.linspace(0, 0.07, 13)
    C_ref = cp.shell_compliance(SKIRT, tf, yf)
    Tf, Yf = np.meshgrid(tf, yf, indexing="ij")
    load = np.exp(-((Tf - 0.5) ** 2 / 0.3 + (Yf - 0.055) ** 2 / 4e-4)).ravel()
    d_ref = C_ref @ load
    errs = []
    for nt, ny in ((7, 4), (13, 7)):
        tc, yc = np.linspace(0, np.pi, nt), np.linspace(0, 0.07, ny)
        op = InterpolatedSum(tensor_interpolation(tc, yc, tf, yf), InfluenceSum(cp.shell_compliance(SKIRT, tc, yc)))
        errs.append(np.abs(op(load) - d_ref).max() / np.abs(d_ref).max())
    assert errs[1] < 0.5 * errs[0], errs
    assert errs[1] < 0.1, errs


def test_fe_grid_and_start_grid_are_validated_and_chosen():
    fine = load_config(**{"numerics.grid_theta": 145, "numerics.grid_axial": 81})
    assert fe_grid(fine) == (73, 41)
    assert fe_grid(load_config()) == (37, 21)
    assert fe_grid(load_config(**{"compliance.fe_grid": "19x11"})) == (19, 11)
    for key, bad in (("compliance.fe_grid", "73x41"), ("compliance.fe_grid", "fine"), ("numerics.start_grid", "3x3"),
                     ("numerics.start_grid", "73x41")):
        with pytest.raises(ConfigError, match=key.split(".")[1]):
            load_config(**{key: bad})


@pytest.fixture(scope="module")
def interpolated_run():
    """The coarse elastic cycle (19x11, 4 deg) on the FE model of a 10x6 grid, interpolated."""
    from taichi_lube.engine.cycle import Simulation

    sim = Simulation(load_config(**{**COARSE, "compliance.fe_grid": "10x6"}), build_progress=False)
    return sim, sim.run()


@pytest.mark.slow
def test_cycle_on_an_interpolated_compliance_is_its_influence_sum(interpolated_run):
    """The reported deformation is (C_s + C_c) interpolated, applied to (p + P_c) A: recomputed
    from the FE grid's matrices with scipy's interpolation."""
    sim, r = interpolated_run
    s = r.summary()
    assert s["converged"], s["message"]
    assert s["compliance"]["skirt"]["fe_grid"] == "10x6" and s["compliance"]["skirt"]["method"].startswith("interp")
    g = sim.grid
    tc, yc = np.linspace(0, np.pi, 10), np.linspace(0, g.L, 6)
    P = bilinear_matrix(tc, yc, g.theta, g.y)
    Cfe = sum(np.load(s["compliance"][k]["cache"])["C"] for k in ("skirt", "liner"))
    # the FE nodes that gather no load from a loaded film node (inside the relief) were given
    # no column; every other one was
    fe_load = P.T @ (~g.relief).ravel().astype(float) > 0
    assert 0 < fe_load.sum() < fe_load.size
    assert np.all(Cfe[:, ~fe_load] == 0.0) and np.all(np.any(Cfe[:, fe_load] != 0.0, axis=0))
    C = P @ Cfe @ P.T * (~g.relief).ravel()
    f = r.fields
    for k in range(0, len(f["p"]), 9):
        d = C @ ((f["p"][k] + f["P_c"][k]).ravel() * g.area.ravel())
        assert np.abs(d - f["d"][k].ravel()).max() <= 1e-6 * sim.c + 1e-4 * np.abs(d).max()


@pytest.mark.slow
def test_coarse_start_reaches_the_same_periodic_cycle_closer_from_the_first_cycle(monkeypatch):
    """Elastic coarse case from rest against the same started by levels (``auto`` with the
    level threshold lowered so that 19x11 starts from 10x6, whose own level, 6x4, would be below
    the 5 nodes a film axis needs, so it starts from rest): every cycle on the fine grid ends
    at least 5 times closer to periodic than from rest, and at the same periodic solution to
    the periodicity tolerance.

    Under backward Euler: the start is what is tested, and Euler's damping settles this coarse
    mixed case in 4 cycles from rest, each cycle's error about 7 times the next one's. The 10x6
    start, whose film has 3 free angles a side, is worth a little less than a cycle here
    (errors 0.048, 0.0081, 0.0012 and 0.00016 of the clearance against 0.36, 0.046, 0.0063 and
    0.00088 from rest), so both counts are 4; on the grids the start is for, 73x41 from 37x21
    took 1 cycle under BDF2 (README). Under BDF2 this coarse case's errors fall by only about
    0.67 a cycle, a slow mode the comparison would measure instead of the start."""
    from taichi_lube.engine import tolerances as ET
    from taichi_lube.engine.cycle import auto_start_grid

    base = {**COARSE, "numerics.periodic_method": "plain", "numerics.time_scheme": "euler"}
    rest = simulate(load_config(**{**base, "numerics.start_grid": "none"}), build_progress=False).summary()
    monkeypatch.setattr(ET, "START_MAX_NODES", 59)
    assert auto_start_grid(19, 11) == (10, 6) and auto_start_grid(10, 6) == (10, 6)
    warm = simulate(load_config(**{**base, "numerics.start_grid": "auto"}), build_progress=False).summary()
    assert rest["converged"] and warm["converged"]
    assert warm["start"]["grid"] == "10x6" and warm["start"]["converged"]
    assert warm["start"]["start"] is None
    assert warm["cycles"] <= rest["cycles"]
    for w, r in zip(warm["periodicity_errors"], rest["periodicity_errors"]):
        assert w < 0.2 * r, (warm["periodicity_errors"], rest["periodicity_errors"])
    c = 35.0
    assert abs(warm["h_min_um"] - rest["h_min_um"]) < 0.01 * c
    for k in ("e_t_range_um", "e_b_range_um"):
        assert np.allclose(warm[k], rest[k], atol=0.02 * c), k
    assert warm["E_f_J"] == pytest.approx(rest["E_f_J"], rel=0.02)


@pytest.mark.slow
def test_periodic_extrapolation_shortens_a_slow_cycle(shared_simulate):
    """The rigid calibration converges slowly (periodicity errors falling by about 0.4 a cycle):
    the secant extrapolation reaches periodic_tol in fewer cycles, at the same periodic state."""
    from examples.presets import RIGID

    base = {**COARSE, **RIGID}
    plain = shared_simulate(load_config(**{**base, "numerics.periodic_method": "plain"})).summary()
    extra = shared_simulate(load_config(**{**base, "numerics.periodic_method": "extrapolate"})).summary()
    assert plain["converged"] and extra["converged"]
    assert extra["cycles"] < plain["cycles"], (extra["periodicity_errors"], plain["periodicity_errors"])
    c = 35.0
    assert abs(extra["h_min_um"] - plain["h_min_um"]) < 0.01 * c
    for k in ("e_t_range_um", "e_b_range_um"):
        assert np.allclose(extra[k], plain[k], atol=0.02 * c), k


@pytest.mark.slow
def test_a_cycle_that_fails_from_an_extrapolated_start_reruns_from_the_plain_one(monkeypatch, shared_simulate):
    """The first cycle run from an extrapolated start is made to fail at its first step: the run
    reruns that cycle from the plain restart (the last cycle's end), extrapolates no more, and
    reaches the plain run's periodic cycle, the failure not recorded as the run's."""
    from examples.presets import RIGID
    from taichi_lube.engine.cycle import Simulation

    base = {**COARSE, **RIGID}
    moved, runs = [], []
    extrapolate, cycle = Simulation._extrapolate, Simulation._cycle

    def recording(self, state, *args):
        out = extrapolate(self, state, *args)
        if out is not state:
            moved.append(out)
        return out

    def failing(self, n, state, warm, *args):
        runs.append(any(state is m for m in moved))
        if runs[-1] and runs.count(True) == 1:
            return state, warm, "injected failure at the first step"
        return cycle(self, n, state, warm, *args)

    monkeypatch.setattr(Simulation, "_extrapolate", recording)
    monkeypatch.setattr(Simulation, "_cycle", failing)
    r = simulate(load_config(**{**base, "numerics.periodic_method": "extrapolate"}), build_progress=False)
    s = r.summary()
    monkeypatch.undo()
    plain = shared_simulate(load_config(**{**base, "numerics.periodic_method": "plain"})).summary()
    assert len(moved) == 1 and runs.count(True) == 1, (len(moved), runs)
    k = runs.index(True)
    assert runs[k + 1] is False         # the same cycle again, from the plain restart
    assert s["converged"] and plain["converged"], s["message"]
    assert s["cycles"] == plain["cycles"]
    c = 35.0
    assert abs(s["h_min_um"] - plain["h_min_um"]) < 0.01 * c
    for key in ("e_t_range_um", "e_b_range_um"):
        assert np.allclose(s[key], plain[key], atol=0.01 * c), key


def test_auto_start_grid_goes_down_by_levels_to_the_default_size():
    """145x81 -> 73x41 -> 37x21 (within 777 nodes: from rest); grids that do not halve take
    every second node rounded up, and the last level is the finest subsampling within 777."""
    from taichi_lube.engine.cycle import auto_start_grid

    assert auto_start_grid(145, 81) == (73, 41) and auto_start_grid(73, 41) == (37, 21)
    assert auto_start_grid(289, 161) == (145, 81)
    assert auto_start_grid(100, 60) == (51, 31) and auto_start_grid(51, 31) == (26, 16)
    assert auto_start_grid(38, 21) == (20, 11)
    assert auto_start_grid(9, 7) == (9, 7)          # 5x4 is no film grid: from rest


@pytest.mark.parametrize("rho, moves", [(-0.6, True), (0.5, True), (0.9, False), (-1.5, False)])
def test_periodic_extrapolation_lands_on_the_fixed_point_of_a_linear_map(rho, moves):
    """For a linear cycle-to-cycle map F(x) = x* + rho (x - x*), the secant of two cycles gives
    the fixed point x* exactly, for a contraction that alternates (rho < 0: a mode that flips
    from cycle to cycle, as the elastic default's under BDF2) as for a monotone one; outside
    [PERIODIC_MIN_RHO, PERIODIC_MAX_RHO] the restart is the plain one."""
    from dataclasses import replace

    from examples.presets import RIGID
    from taichi_lube.engine.cycle import Simulation
    from taichi_lube.engine.state import StepState

    sim = Simulation(load_config(**{**COARSE, **RIGID}), build_progress=False)
    x_star = np.array([2e-6, -5e-6])

    def F(x):
        return x_star + rho * (x - x_star)

    x_prev = x_star + np.array([3e-6, 1e-6])
    x_k = F(x_prev)
    end = F(x_k)
    state = replace(StepState.at_rest(sim.grid.thickness(sim.c, *end)), e1=end, e2=end)
    moved = sim._extrapolate(state, x_k, end - x_k, (x_prev, x_k - x_prev))
    if moves:
        assert np.allclose(moved.e1, x_star, rtol=0, atol=1e-12 * sim.c)
        # the film moves with the piston, rigidly
        assert np.allclose(moved.h - state.h, sim.grid.thickness(0.0, *(x_star - end)) - sim.grid.f)
    else:
        assert moved is state

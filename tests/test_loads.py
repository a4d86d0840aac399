"""The skirt's film thickness and the loads on the piston against independent calculations:
the exact gap between a displaced, tilted cylinder and the bore; closed-form integrals of
pressure fields, converging at second order; and the friction energy of a concentric skirt,
E = mu iint dA/h int U^2 dt."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from conftest import COARSE
from taichi_lube import load_config
from taichi_lube.engine.cycle import Simulation
from taichi_lube.engine.setup import RunSetup
from taichi_lube.engine.analysis import energy_loss
from taichi_lube.engine.state import StepState
from taichi_lube.film import solve
from taichi_lube.film.skirt import SkirtGrid, film_loads
from taichi_lube.grid import trapezoid_weights
from taichi_lube.solid.contact import contact_loads


def test_thickness_is_the_gap_between_the_displaced_skirt_and_the_bore():
    """Skirt of radius R - c - f(y) whose axis sits at e(y) = e_t + (e_b - e_t) y/L along X (a
    skirt point at theta lies at X = -r cos(theta)): the radial gap to the bore, R - |P|, is
    eq. 4 up to the second-order term e^2 sin^2(theta)/(2R)."""
    case = load_config(**{"skirt.profile": ["2 um", "-3 um", "40 um"], "numerics.grid_theta": 25})
    grid = SkirtGrid.from_case(case)
    c, R = case.skirt.clearance, case.R
    e_t, e_b = -21e-6, 13e-6
    th, y = np.meshgrid(grid.theta, grid.y, indexing="ij")
    e = e_t + (e_b - e_t) * y / grid.L
    r = R - c - case.skirt.drop(y)
    X, Y = e - r * np.cos(th), r * np.sin(th)
    exact = R - np.hypot(X, Y)
    h = grid.thickness(c, e_t, e_b)
    bound = (np.abs(e) ** 2 / R).max()
    assert np.max(np.abs(h - exact)) < bound < 1e-8
    assert np.max(np.abs(h - exact)) > 0.01 * bound         # the bound is the size of the error


def _grid(nt, ny, relief=True):
    """The default skirt (R = 60 mm, L = 70 mm, relief 60-120 deg) on an nt x ny grid, or the
    same without a relief (trapezoid weights over the half circumference)."""
    g = SkirtGrid.from_case(load_config(**{"numerics.grid_theta": nt, "numerics.grid_axial": ny}))
    if relief:
        return g
    area = g.R * np.outer(trapezoid_weights(g.theta), trapezoid_weights(g.y))
    return SkirtGrid(g.theta, g.y, g.R, g.L, g.f, np.zeros_like(g.relief), area)


def _film_closed_forms(R, L, a, C_p, P0, h0, eps, mu, v):
    """p = P0 sin(pi y/(2L)) (1 + cos theta), h = h0 (1 + eps cos theta), full film, smooth:
    F, M of the pressure, F_f, M_f of tau = mu v/h - (h/2) dp/dy over [0, pi] x [0, L], doubled."""
    root = math.sqrt(1 - eps ** 2)
    I_p = 2 * L / math.pi                             # int sin(pi y/2L) dy
    I_py = 4 * L ** 2 / math.pi ** 2                  # int y sin(pi y/2L) dy
    F = 2 * R * P0 * I_p * (math.pi / 2)              # int (1 + cos) cos dtheta = pi/2
    M = 2 * R * P0 * (I_py - a * I_p) * (math.pi / 2)
    inv_h = math.pi / (h0 * root)                     # int dtheta/h
    inv_h_cos = math.pi / (h0 * eps) * (1 - 1 / root)  # int cos/h dtheta
    # int h dp/dy over y is h P0 (1 + cos); over theta: h0 P0 int (1 + eps cos)(1 + cos) = h0 P0 pi (1 + eps/2)
    h_dp = h0 * P0 * math.pi * (1 + eps / 2)
    h_dp_cos = h0 * P0 * math.pi / 2 * (1 + eps)      # int (1 + eps cos)(1 + cos) cos dtheta = pi/2 (1 + eps)
    tau = mu * v * L * inv_h - 0.5 * h_dp
    tau_cos = mu * v * L * inv_h_cos - 0.5 * h_dp_cos
    F_f = -2 * R * tau
    M_f = -2 * R * (-R * tau_cos - C_p * tau)
    return F, M, F_f, M_f


def test_film_loads_converge_to_closed_forms():
    R, L, a, C_p = 0.06, 0.07, 0.03, -1e-3        # the default skirt's R and L
    P0, h0, eps, mu, v = 2e6, 20e-6, 0.4, 0.01, 7.0
    exact = np.array(_film_closed_forms(R, L, a, C_p, P0, h0, eps, mu, v))
    errs = []
    for n in (1, 2, 4):
        grid = _grid(16 * n + 1, 10 * n + 1, relief=False)
        th, y = np.meshgrid(grid.theta, grid.y, indexing="ij")
        p = P0 * np.sin(np.pi * y / (2 * L)) * (1 + np.cos(th))
        h = h0 * (1 + eps * np.cos(th))
        fl = film_loads(grid, p, np.ones_like(p), h, mu, v, a, C_p)
        errs.append(np.abs(np.array([fl.F, fl.M, fl.F_f, fl.M_f]) - exact) / np.abs(exact))
    errs = np.array(errs)
    order = np.log2(errs[:-1, :2] / errs[1:, :2])
    assert np.all(order > 1.9), order                  # the pressure loads: the y-trapezoid
    assert errs[-1, :2].max() < 1e-3
    # the friction: the trapezoid sum of np.gradient telescopes to p(L) - p(0), and the theta
    # integrals of smooth even periodic functions are spectrally accurate: exact to rounding
    assert errs[:, 2:].max() < 1e-12


def test_film_loads_cavity_shears_its_fraction_and_relief_carries_nothing():
    grid = _grid(37, 21)
    h = np.full(grid.relief.shape, 30e-6)
    g = np.where(grid.y[None, :] > 0.5 * grid.L, 0.4, 1.0) * np.ones_like(h)
    mu, v = 0.01, -5.0
    fl = film_loads(grid, np.zeros_like(h), g, h, mu, v, 0.03, 0.0)
    # relief 60-120 deg: the skirt's [0, 60] and [120, 180] deg, the nodes on the edges
    # carrying their half cells outside the relief
    wet = 2 * grid.R * (2 * np.pi / 3)
    # the node at y = L/2 has g = 1, so g = 1 holds over [0, L/2 + dy/2]
    expected = -mu * v / 30e-6 * wet * ((0.5 * grid.L + 0.5 * grid.dy) + 0.4 * (0.5 * grid.L - 0.5 * grid.dy))
    assert fl.F_f == pytest.approx(expected, rel=1e-12)
    assert fl.F == 0.0 and fl.M == 0.0


def test_film_load_at_the_relief_edge_converges_at_second_order():
    """A steady film on the default skirt, eccentric toward the thrust side, whose pressure
    reaches the pin-boss relief at 60 deg: its load on 37 to 289 angles (the axial nodes kept,
    so that only the edge's treatment changes) converges at second order, the relief's p = 0
    held on the edge nodes, each carrying the half of its cell on the skirt. (Holding p = 0 only
    from the first node inside the relief, with whole cells on the film's side, gave the film a
    cell more than the skirt has: first order.)"""
    F = []
    for nt in (37, 73, 145, 289):
        case = load_config(**{"numerics.grid_theta": nt, "numerics.grid_axial": 21})
        s = RunSetup.from_case(case)
        h = s.grid.thickness(case.skirt.clearance, 12e-6, 8e-6)
        sol = solve(s.problem, h, (0.0, 8.0))
        F.append(film_loads(s.grid, sol.p, sol.g, h, 0.01, 8.0, s.piston.a, s.piston.C_p).F)
    assert np.all(s.grid.rim[np.isclose(np.degrees(s.grid.theta), 60.0)])     # the edge is a node
    d = np.abs(np.diff(F))
    order = np.log2(d[:-1] / d[1:])
    assert np.all(order > 1.8), (F, order)
    assert abs(F[-1]) > 500.0                          # a film that carries a load


def test_skirt_film_load_converges_at_second_order_with_both_axes_refined():
    """The default case's rigid skirt film (its profile, relief and JFO cavity, 2 um above the
    waviness amplitude at the least gap) on 37x21, 73x41 and 145x81: the lateral load and its
    moment converge at second order (examples/film_error.py, the film's part of the contact's
    grid error in docs/validation.md)."""
    from examples.film_error import film_loads_on

    rows = np.array([film_loads_on(g, -14e-6, -26e-6, -8.0) for g in ((37, 21), (73, 41), (145, 81))])
    assert rows[0, 0] - 12e-6 == pytest.approx(2e-6, abs=0.1e-6)      # the least gap
    d = np.diff(rows[:, 1:3], axis=0)
    order = np.log2(d[0] / d[1])
    assert np.all(order > 1.8), (rows, order)
    assert rows[-1, 1] > 1000.0                        # a film that carries a load


def test_contact_loads_closed_forms():
    R, L, a, C_p = 0.06, 0.07, 0.03, -1e-3
    P0, mu = 30e6, 0.1
    grid = _grid(129, 81, relief=False)
    th, y = np.meshgrid(grid.theta, grid.y, indexing="ij")
    P = P0 * np.sin(np.pi * y / L) * (1 + np.cos(th))
    I, Iy = 2 * L / np.pi, L ** 2 / np.pi        # int sin(pi y/L), int y sin(pi y/L) over [0, L]
    N = 2 * R * P0 * I * np.pi
    for v in (4.0, -4.0):
        cl = contact_loads(grid, P, v, mu, a, C_p)
        assert cl.N == pytest.approx(N, rel=2e-4)
        assert cl.F == pytest.approx(2 * R * P0 * I * np.pi / 2, rel=2e-4)
        assert cl.M == pytest.approx(2 * R * P0 * (Iy - a * I) * np.pi / 2, rel=2e-4)
        assert cl.F_f == pytest.approx(-np.sign(v) * mu * N, rel=2e-4)
        # lever -R cos(theta) - C_p: int (1 + cos)(-R cos - C_p) = -R pi/2 - C_p pi
        assert cl.M_f == pytest.approx(-np.sign(v) * mu * 2 * R * P0 * I * (-R * np.pi / 2 - C_p * np.pi), rel=2e-4)


def test_concentric_skirt_friction_energy_is_the_couette_closed_form():
    """A centred skirt with a straight profile: h = c everywhere, so the film carries no
    pressure and the friction is Couette, F_f = -mu v A_wet/c. Over the cycle
    E = mu (A_wet/c) int v^2 dt, with A_wet = 2 R L (pi - relief), the skirt's area outside the
    relief, and int v^2 dt from the crank-slider's exact velocity by quadrature."""
    case = load_config(**{**COARSE, "skirt.profile": ["0 um"], "numerics.crank_step": 2})
    sim = Simulation(case, build_progress=False)
    c, mu = case.skirt.clearance, case.lubricant.viscosity
    state = StepState.at_rest(sim.grid.thickness(c, 0.0, 0.0))
    F, v = [], []
    for deg in np.arange(0.0, 720.0, case.numerics.crank_step):
        cr = sim.crank(deg)
        ev, _ = sim.model.evaluate(np.zeros(2), state, cr, sim.model.initial_memory())
        F.append(sim.model.loads(ev, cr).film.F_f)
        v.append(cr.v)
    F, v = np.array(F), np.array(v)
    A_wet = 2 * case.R * case.skirt.length * (np.pi - np.radians(case.skirt.relief_end - case.skirt.relief_start))
    np.testing.assert_allclose(F, -mu * v * A_wet / c, rtol=1e-6, atol=1e-9)
    r, l, om = case.engine.stroke / 2, case.engine.rod_length, case.operating.omega

    def ds(b):
        return r * math.sin(b) + r * r * math.sin(b) * math.cos(b) / math.sqrt(l * l - (r * math.sin(b)) ** 2)

    int_v2 = om * quad(lambda b: ds(b) ** 2, 0, 4 * math.pi, limit=200)[0]
    E = energy_loss(F, v, sim.dt)
    assert E == pytest.approx(mu * A_wet / c * int_v2, rel=1e-6)


def test_window_means_integrate_the_piecewise_linear_field_exactly():
    """Against np.interp integrated on a fine sampling (an independent quadrature), on a
    non-uniform grid, inside it and across its ends with the field continued evenly."""
    from taichi_lube.grid import window_means

    rng = np.random.default_rng(3)
    nodes = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 9)]))
    f = rng.normal(size=nodes.size)
    centres = np.array([0.0, 0.03, 0.31, 0.5, 0.97, 1.0])
    width = 0.17
    rows = window_means(nodes, width, centres, even=True)
    for c, row in zip(centres, rows):
        x = np.linspace(c - width / 2, c + width / 2, 200001)
        folded = np.where(x < 0, -x, np.where(x > 1, 2 - x, x))
        fine = np.interp(folded, nodes, f)
        assert row @ f == pytest.approx(np.trapezoid(fine, x) / width, abs=1e-9)
    assert np.allclose(rows.sum(axis=1), 1.0)               # a constant's mean is itself


def test_patch_mean_of_an_edge_line_load_is_the_same_on_every_grid():
    """A line load q [N/m] along the free edge y = L: nodal P = q/(dy/2) on the edge row (its
    trapezoid half cell), so the nodal maximum doubles with each refinement; the patch mean is
    q/size on every grid (the edge row's interpolant integrates to q dy/2 * 2/dy). And a smooth
    field's patch mean converges at second order to its closed form."""
    from taichi_lube.film.skirt import PatchMean

    q, size = 2.0e4, 0.01
    means, peaks = [], []
    for nt, ny in ((19, 11), (37, 21), (73, 41)):
        g = _grid(nt, ny, relief=False)
        P = np.zeros((nt, ny))
        P[:, -1] = q / (0.5 * g.dy)
        means.append(PatchMean.on(g, size)(P))
        peaks.append(P.max())
    assert means == pytest.approx([q / size] * 3, rel=1e-12)
    assert peaks[2] == pytest.approx(4 * peaks[0])
    # P = cos(theta) (y/L)^2: largest over [-a, a] x [L - s, L], a = s/(2R)
    errors = []
    for nt, ny in ((19, 11), (37, 21), (73, 41)):
        g = _grid(nt, ny, relief=False)
        P = np.outer(np.cos(g.theta), (g.y / g.L) ** 2)
        a, u = size / (2 * g.R), size / g.L
        exact = math.sin(a) / a * (1 - (1 - u) ** 3) / (3 * u)
        errors.append(abs(PatchMean.on(g, size)(P) - exact))
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(order > 1.8), (errors, order)
    with pytest.raises(ValueError, match="patch size"):
        PatchMean.on(g, 0.2)

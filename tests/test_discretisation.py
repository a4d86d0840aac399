"""The mass balance (film/balance.py: one definition, the Taichi node functions) against
closed forms and conservation.

The host paths assemble from the stencil the kernels fill (``kernels.fill_stencil``); the sweeps
and the residual evaluate the same per-node functions on the fly. The checks: a linear pressure
on uniform conductances leaves no Poiseuille residual; a uniform film carries Couette flow
through without residual; the residuals of a bounded domain sum to the flux through its edges
and the squeeze (the fluxes between nodes cancel); the discrete slider converges to the analytic
one at second order; and the assembled stencil gives the residual the sweeps see.
"""

import numpy as np
import pytest

from taichi_lube import runtime
from taichi_lube.film import FilmProblem
from taichi_lube.film.discretisation import balance, residual_field

SYM = "symmetry"


@pytest.fixture(autouse=True)
def _taichi():
    runtime.ensure_init()


def test_linear_pressure_on_uniform_conductance_leaves_no_poiseuille_residual():
    nx, ny, dx, dy = 21, 8, 1e-3, 0.5e-3
    problem = FilmProblem.build((nx, ny), dx, dy, mu=0.01, cavitation="none",
                                bc={"x-": 2e5, "x+": 0.0, "y-": "periodic", "y+": "periodic"})
    h = np.full((nx, ny), 1e-5)
    d = problem.discretise(h, (0.0, 0.0))
    st = d.stencil
    p = np.outer(np.linspace(2e5, 0.0, nx), np.ones(ny))
    g = np.ones((nx, ny))
    R = balance(st, p, g)
    # one conductance's share of the flux through a cell: the scale the residual is zero against
    flux = h[0, 0] ** 3 / (12 * 0.01) * 2e5 / ((nx - 1) * dx) / dx
    assert np.abs(R[1:-1]).max() <= 1e-12 * flux
    assert np.abs(residual_field(d, p, g)).max() <= 1e-12 * flux     # the kernels agree (free nodes)
    # a parabola is not in the kernel of the operator: the check can fail
    assert np.abs(balance(st, p * np.linspace(0, 1, nx)[:, None], g)[1:-1]).min() > 1e-3 * flux


@pytest.mark.parametrize("U", [(2.0, 0.0), (-2.0, 1.5), (0.0, -3.0)])
def test_uniform_film_carries_couette_flow_without_residual(U):
    nx, ny = 12, 10
    problem = FilmProblem.build((nx, ny), 1e-3, 0.7e-3, mu=0.01, bc={e: "periodic" for e in ("x-", "x+", "y-", "y+")})
    h = np.full((nx, ny), 2e-5)
    d = problem.discretise(h, U)
    st = d.stencil
    p, g = np.zeros((nx, ny)), np.ones((nx, ny))
    couette = max(abs(U[0]) / 1e-3, abs(U[1]) / 0.7e-3) * 0.5 * h[0, 0]
    assert np.abs(balance(st, p, g)).max() <= 1e-13 * couette
    assert residual_field(d, p, g).max() <= 1e-13 * couette
    # a fill fraction that varies along the flow is transported: a residual where it changes
    if U[0]:
        g[nx // 2:, :] = 0.5
    else:
        g[:, ny // 2:] = 0.5
    assert np.abs(balance(st, p, g)).max() > 0.1 * couette


@pytest.mark.parametrize("transient", [False, True])
@pytest.mark.parametrize("U", [(3.0, 1.5), (-3.0, -1.5)])
def test_residuals_sum_to_the_flux_through_the_edges_and_the_squeeze(U, transient):
    """Sum over the control volumes of A_i R_i: the fluxes between nodes cancel pairwise, so what
    remains is the Couette flux through the bounded edges (g_in entering, the edge node's g
    leaving) and the squeeze term, whatever the film, pressure and fill fraction."""
    rng = np.random.default_rng(11)
    nx, ny, dx, dy, g_in = 15, 9, 1e-3, 0.6e-3, 0.8
    problem = FilmProblem.build((nx, ny), dx, dy, mu=0.01 * (1 + rng.random((nx, ny))), g_in=g_in,
                                bc={"x-": SYM, "x+": SYM, "y-": SYM, "y+": SYM})
    h = 1e-5 * (1 + 0.6 * rng.random((nx, ny)))
    tr = problem.transient(1e-4, h * (1 + 0.2 * rng.random((nx, ny))), rng.random((nx, ny))) if transient else None
    d = problem.discretise(h, U, tr)
    st = d.stencil
    p, g = 1e5 * rng.random((nx, ny)), rng.random((nx, ny))
    wx = np.full(nx, dx)
    wx[[0, -1]] /= 2
    wy = np.full(ny, dy)
    wy[[0, -1]] /= 2
    area = np.outer(wx, wy)
    total = float(np.sum(area * balance(st, p, g)))

    def through(hf_lo, hf_hi, g_lo, g_hi):
        """Net inflow per unit edge length [m^2/s] through the low and high edges."""
        inflow = np.where(hf_lo > 0, hf_lo * g_in, hf_lo * g_lo)
        outflow = np.where(hf_hi > 0, hf_hi * g_hi, hf_hi * g_in)
        return inflow - outflow

    edges = np.sum(wy * through(d.hx[0], d.hx[-1], g[0], g[-1])) + np.sum(wx * through(d.hy[:, 0], d.hy[:, -1],
                                                                                          g[:, 0], g[:, -1]))
    squeeze = float(np.sum(area * (d.s0 - d.sq * g)))
    gross = float(np.sum(area * (np.abs(st.aP * p) + np.abs(st.bP) + np.abs(st.rc))))
    assert abs(edges) > 1e-3 * gross                 # the edges carry flux: the sum is not trivially 0
    assert abs(total - (edges + squeeze)) <= 1e-12 * gross


def _slider(nx, solver):
    L, h0, h1, mu, U = 0.02, 3e-6, 1e-6, 0.01, 1.0
    x = np.linspace(0.0, L, nx)
    h = h0 - (h0 - h1) * x / L
    from taichi_lube import solve_reynolds

    s = solve_reynolds(h[:, None], L / (nx - 1), 1e-3, mu=mu, U=(U, 0.0), cavitation="none", tol=1e-10,
                       bc={"x-": 0.0, "x+": 0.0, "y-": SYM, "y+": SYM}, **solver)
    # d/dx(h^3/(12 mu) dp/dx) = U/2 dh/dx, p(0) = p(L) = 0: p' = 6 mu U (h - h*)/h^3, h* = 2 h0 h1/(h0 + h1)
    m = (h0 - h1) / L
    hs = 2 * h0 * h1 / (h0 + h1)
    F = lambda hh: 1 / hh - hs / (2 * hh ** 2)  # noqa: E731
    exact = 6 * mu * U / m * (F(h) - F(h0))
    return np.abs(s.p[:, 0] - exact).max() / exact.max()


@pytest.mark.parametrize("solver", [dict(backend="scipy"), dict(backend="taichi", solver="sor")])
def test_slider_converges_to_the_analytic_pressure_at_second_order(solver):
    e1, e2 = _slider(41, solver), _slider(81, solver)
    assert e2 < 1e-3
    assert 3.5 < e1 / e2 < 4.5


@pytest.mark.parametrize("bc", [{"x-": 1e5, "x+": 0.0, "y-": SYM, "y+": 2e4},
                                {"x-": "periodic", "x+": "periodic", "y-": 0.0, "y+": 0.0}])
def test_the_assembled_stencil_gives_the_sweeps_residual(bc):
    """The host paths' stencil (scattered by ``fill_stencil``) against the residual the sweeps
    evaluate (gathered by ``node_terms_ti``), under the linear model where the residual is |R|:
    the two layouts of the one definition, at random coefficients and both flow directions."""
    rng = np.random.default_rng(5)
    nx, ny = 17, 12
    fixed = np.zeros((nx, ny), bool)
    fixed[5:7, 4:6] = True
    problem = FilmProblem.build((nx, ny), 1e-3, 0.6e-3, mu=0.01 * (1 + rng.random((nx, ny))), bc=bc,
                                cavitation="none", fixed=fixed, p_fixed=5e4, g_in=0.8)
    h = 1e-5 * (1 + 0.5 * rng.random((nx, ny)))
    tr = problem.transient(1e-4, h * (1 + 0.1 * rng.random((nx, ny))), rng.random((nx, ny)))
    d = problem.discretise(h, (-3.0, 1.5), tr)
    st = d.stencil
    p, g = 1e5 * rng.random((nx, ny)), rng.random((nx, ny))
    R = np.where(d.fixed == 0, np.abs(balance(st, p, g)), 0.0)
    scale = np.abs(st.aP * p).max() + np.abs(st.bP).max() + np.abs(st.rc).max()
    assert np.abs(residual_field(d, p, g) - R).max() <= 1e-13 * scale
    assert (R > 1e-6 * scale).mean() > 0.5


def test_patir_cheng_factors_their_published_fits_are_consistent():
    """Patir and Cheng's isotropic fits: the two pieces of phi_s, published separately, meet at
    H = 5 (a check on their transcription); phi_f, the mean of h/h_local, against quadrature over
    their polynomial height density 35/(32 c) (1 - d^2/c^2)^3, c = 3 sigma; the smooth limits
    at large H; and no sealing: every factor stays positive down to contact."""
    from scipy.integrate import quad

    from taichi_lube.film.flow_factors import PC_H_MIN, PatirCheng

    pc = PatirCheng(0.5e-6)
    lo, hi = PatirCheng.phi_s(np.array([5.0 - 1e-12, 5.0 + 1e-12]))
    assert abs(lo - hi) < 2e-3 * hi
    for H in (3.2, 4.0, 6.0, 12.0, 40.0):
        c = 3.0
        want = quad(lambda d: 35 / (32 * c) * (1 - (d / c) ** 2) ** 3 * H / (H - d), -c, c, limit=200)[0]
        assert PatirCheng.phi_f(np.array([H]))[0] == pytest.approx(want, rel=1e-9)
    h = 0.5e-6 * np.array([0.1, PC_H_MIN, 1.0, 3.0, 10.0, 200.0])
    ff, sh = pc(h), pc.shear(h)
    assert np.all(ff.phi_y > 0.3) and np.all(ff.hc_y > 0) and np.all(ff.hc_y[:-1] < h[:-1])
    assert ff.phi_y[-1] == pytest.approx(1.0, abs=1e-12) and ff.hc_y[-1] == pytest.approx(h[-1], rel=1e-12)
    assert sh.phi_f[-1] == pytest.approx(1.0, abs=1e-4) and sh.phi_fp[-1] == pytest.approx(1.0, abs=1e-12)
    assert sh.phi_fs[-1] == pytest.approx(0.0, abs=1e-12)
    assert np.all(sh.phi_fp >= 0.0) and np.all(sh.phi_f >= 1.0) and np.all(sh.phi_fs >= 0.0)
    assert np.all(pc(np.array([-1e-7, 0.0])).hc_y == 0.0)   # no negative transport at or below contact
    assert ff.phi_y[0] == ff.phi_y[1]                      # held below the fits' range
    # the mean gap: the density's mean of max(H - x, 0), by quadrature; H where nothing touches
    for H in (-2.0, 0.0, 1.3, 2.9):
        want = quad(lambda x: (H - x) * 35 / 96 * (1 - x * x / 9) ** 3, -3.0, H)[0]
        assert PatirCheng.mean_gap(np.array([H]))[0] == pytest.approx(want, rel=1e-12, abs=1e-14)
    assert PatirCheng.mean_gap(np.array([3.0, 5.0])).tolist() == pytest.approx([3.0, 5.0], rel=1e-12)


@pytest.mark.parametrize("bc, U, steps, cancel", [
    ({"x-": 2e5, "x+": 0.0, "y-": SYM, "y+": 3e4}, (2.0, -1.0), 0, False),
    ({"x-": "periodic", "x+": "periodic", "y-": 0.0, "y+": 0.0}, (-3.0, 0.5), 1, False),
    ({"x-": SYM, "x+": 1e4, "y-": "periodic", "y+": "periodic"}, (0.0, 2.5), 2, False),
    # a film that barely moves: the net source cancels, and the gross terms' floor decides
    ({"x-": "periodic", "x+": "periodic", "y-": "periodic", "y+": "periodic"}, (0.0, 0.0), 1, True),
])
def test_the_serial_solve_finds_the_residual_scale_of_the_host_stencil(bc, U, steps, cancel):
    """``kernels.reynolds_solve_serial`` finds the residual's scale from the node terms in its
    launch (so the cycle's solves skip the host stencil), and ``kernels.residual_scale`` the
    same in a parallel loop for the parallel iterations; it must be the scale the host paths
    take from the assembled stencil (``Discretisation.scale``), edges, fixed nodes, g_in, the
    squeeze's older states and the gross floor included."""
    from taichi_lube.film import kernels
    from taichi_lube.film import tolerances as FT
    from taichi_lube.film.balance import film_pack
    from taichi_lube.film.solvers import _start

    rng = np.random.default_rng(5)
    nx, ny = 14, 9
    fixed = np.zeros((nx, ny), bool)
    fixed[nx // 2, ny // 3] = not cancel            # a held node is a source of its own
    problem = FilmProblem.build((nx, ny), 1e-3, 0.6e-3, mu=0.01, bc=bc, g_in=0.7, fixed=fixed, p_fixed=4e4)
    h = 1e-5 * (1 + 0.5 * rng.random((nx, ny)))
    tr = None
    if steps:
        older = dict(h_older=h * (1 + 1e-13), g_older=np.ones((nx, ny))) if steps == 2 else {}
        h_old = h if cancel else h * (1 + 0.1 * rng.random((nx, ny)))
        tr = problem.transient(1e-4, h_old, np.ones((nx, ny)) if cancel else rng.random((nx, ny)), **older)
    d = problem.discretise(h, U, tr)
    p, g = _start(d, (nx, ny), 1e5 * rng.random((nx, ny)), rng.random((nx, ny)))
    out = kernels.reynolds_solve_serial(film_pack(d, p, g), int(d.x.periodic), int(d.y.periodic), d.mode, 1.5,
                                        0.0, 1e-8, FT.GROSS_FLOOR, 0, kernels.Serial(8), np.zeros((nx * ny, 11)),
                                        np.zeros((nx * ny, 6), np.int32))
    assert out[0] == 0.0                            # no sweep: the scale of the start's problem
    assert abs(out[3] - d.scale) <= 1e-12 * d.scale
    # the parallel iterations' scale (SOR above the serial range, multigrid), its own launch
    par = kernels.residual_scale(film_pack(d, p, g), int(d.x.periodic), int(d.y.periodic), FT.GROSS_FLOOR)
    assert par == out[3]
    st = d.stencil
    floor = FT.GROSS_FLOOR * float((np.abs(st.bP) + np.abs(st.rc))[d.fixed == 0].max())
    assert (d.scale == floor) == cancel             # the floor decides exactly where the source cancels


def test_the_kernels_residual_scale_takes_the_held_fill_of_the_fixed_nodes():
    """With ``g_fixed`` (a starved inlet: the fixed nodes hold a fill other than g_in) the
    Taichi paths' scale is the balance's source state as the solve holds it: p = 0 and g = 1 on
    the free nodes, the fixed ones at their pressure and held fill, from the assembled stencil
    (``discretisation.balance``); ``Discretisation.scale``, which knows no solve's g_fixed,
    takes g_in there."""
    from taichi_lube.film import kernels
    from taichi_lube.film import tolerances as FT
    from taichi_lube.film.balance import film_pack
    from taichi_lube.film.discretisation import balance
    from taichi_lube.film.solvers import _start

    rng = np.random.default_rng(9)
    nx, ny = 16, 11
    problem = FilmProblem.build((nx, ny), 1e-3, 0.6e-3, mu=0.01, bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0})
    d = problem.discretise(1e-5 * (1 + 0.5 * rng.random((nx, ny))), (6.0, 0.0), None)
    p, g = _start(d, (nx, ny), None, None, 0.2)
    free = d.fixed == 0
    st = d.stencil
    net = np.abs(balance(st, np.where(free, 0.0, p), np.where(free, 1.0, g)))[free].max()
    ref = max(net, FT.GROSS_FLOOR * float((np.abs(st.bP) + np.abs(st.rc))[free].max()))
    par = kernels.residual_scale(film_pack(d, p, g), 0, 0, FT.GROSS_FLOOR)
    assert abs(par - ref) <= 1e-12 * ref
    assert abs(d.scale - ref) > 1e-3 * ref          # the inlet's held fill moves the source


def _faces_of(h, a, x=None):
    from taichi_lube.film.discretisation import face_thickness

    return face_thickness(h, a, x)


@pytest.mark.parametrize("graded", [False, True])
def test_the_interpolated_face_thickness_is_exact_for_a_parabola(graded):
    """``face_thickness`` at the midpoints between nodes: a parabola's own value there (its
    second divided differences agree, so the limiter takes them), on an even and on a graded
    axis; a bounded axis's edge faces are their nodes."""
    from taichi_lube.film.discretisation import Axis
    from taichi_lube.grid import graded_axis

    n = 17
    x = graded_axis(2e-3, n, 4.0) if graded else np.linspace(0.0, 2e-3, n)
    h = lambda s: 20e-6 - 8e-3 * s + 3.0 * s ** 2                    # noqa: E731
    a = Axis(n, float(x[1] - x[0]), False, None, None)
    hf = _faces_of(h(x)[:, None] * np.ones((1, 3)), a, x if graded else None)
    mid = 0.5 * (x[:-1] + x[1:])
    np.testing.assert_allclose(hf[1:-1, 1], h(mid), rtol=1e-12)
    assert hf[0, 0] == h(x[0]) and hf[-1, 0] == h(x[-1])


def test_the_interpolated_face_thickness_converges_at_third_order_on_a_periodic_film():
    """On a periodic film the error at the faces falls by at least 2^2.8 a halving (minmod's
    choice of one side's difference: third order), against 2^2 for the nodes' mean."""
    from taichi_lube.film.discretisation import Axis

    errs, mean_errs = [], []
    for n in (32, 64, 128):
        d = 1.0 / n
        x = d * np.arange(n)
        h = lambda s: 1.0 + 0.8 * np.cos(2 * np.pi * s)               # noqa: E731
        hf = _faces_of(h(x)[:, None], Axis(n, d, True, None, None))[:, 0]
        exact = h(d * (np.arange(n + 1) - 0.5))
        errs.append(np.abs(hf - exact).max())
        hn = h(x)
        mean_errs.append(np.abs(0.5 * (hn + np.roll(hn, 1)) - exact[:-1]).max())
    assert min(errs[0] / errs[1], errs[1] / errs[2]) > 2 ** 2.8, errs
    assert 2 ** 1.9 < mean_errs[1] / mean_errs[2] < 2 ** 2.1
    assert errs[0] < 0.2 * mean_errs[0]                 # 32 nodes a period: a tenth of the mean's error


def test_the_interpolated_face_thickness_does_not_overshoot_a_step():
    """At a step (a pocket's edge) the faces near it take the plain mean: no face thinner than
    the thinner of its nodes, none thicker than the thicker (a parabola through a step would
    be 1/16 of the step off)."""
    from taichi_lube.film.discretisation import Axis

    n = 20
    h = np.where(np.arange(n) < 10, 5e-6, 25e-6)[:, None]
    hf = _faces_of(h, Axis(n, 1e-4, False, None, None))[:, 0]
    lo, hi = np.minimum(h[:-1, 0], h[1:, 0]), np.maximum(h[:-1, 0], h[1:, 0])
    assert np.all(hf[1:-1] >= lo) and np.all(hf[1:-1] <= hi)
    assert hf[10] == pytest.approx(15e-6, rel=1e-14)


def test_face_thickness_bad_value_is_named():
    with pytest.raises(ValueError, match="face_thickness='exact'.*mean, interpolated"):
        FilmProblem.build((8, 8), 1e-3, 1e-3, mu=0.01, bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0},
                          face_thickness="exact")

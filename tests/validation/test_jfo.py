"""JFO (mass-conserving) cavitation: flux constancy, rupture and reformation against the
semi-analytic 1-D solution, exact volume balance over transient calls, complementarity."""

import numpy as np
import pytest

from taichi_lube import solve_reynolds
from taichi_lube.reference import ReferenceSolutions as RS

B, H0, MU, U = 0.02, 10e-6, 0.01, 2.0
LINE = {"x-": 0.0, "x+": 0.0, "y-": "symmetry", "y+": "symmetry"}


def two_lobe_gap(x):
    """Converging-diverging twice; the second lobe shallower, so the film re-forms inside
    its converging part (x/B about 0.649) rather than at the gap maximum."""
    X = x / B
    return H0 * (1.6 + (0.75 + 0.05 * np.sin(2 * np.pi * X)) * np.cos(4 * np.pi * X))


def assert_complementarity(sol, p_cav=0.0, rel=1e-9):
    p, g = sol.p, sol.g
    scale = max(np.abs(p).max(), 1.0)
    assert p.min() >= p_cav - rel * scale
    assert g.min() >= 0.0 and g.max() <= 1.0
    assert np.abs((p - p_cav) * (1.0 - g)).max() <= rel * scale


def face_flux_x(h, p, g, dx, mu, ux):
    """Mass flux per unit width [m^2/s] through each x-face, computed here from the fields."""
    k = h ** 3 / (12 * mu)
    kf = 0.5 * (k[1:] + k[:-1])
    hf = 0.5 * (h[1:] + h[:-1])
    g_up = g[:-1] if ux > 0 else g[1:]
    return ux / 2 * g_up * hf - kf * np.diff(p, axis=0) / dx


@pytest.fixture(scope="module")
def semi_analytic():
    xf = np.linspace(0, B, 200001)
    return RS.jfo_1d(xf, two_lobe_gap(xf), U=U)


@pytest.mark.parametrize("backend", ["taichi", "scipy"])
def test_1d_steady_flux_constant_through_film_and_cavity(backend, semi_analytic):
    q_ref, _ = semi_analytic
    n = 401
    x = np.linspace(0, B, n)
    h = two_lobe_gap(x)[:, None]
    sol = solve_reynolds(h, B / (n - 1), 1.0, mu=MU, U=(U, 0.0), bc=LINE, tol=1e-10, backend=backend)
    assert_complementarity(sol)
    q = face_flux_x(h[:, 0], sol.p[:, 0], sol.g[:, 0], B / (n - 1), MU, U)
    assert np.ptp(q) / q.mean() < 1e-7          # the same flux through every face
    assert (sol.g < 1).sum() > 0.3 * n          # a substantial cavity exists
    assert q.mean() == pytest.approx(q_ref, rel=2e-4)   # O(dx^2): 1.0e-4 measured here


def test_1d_rupture_and_reformation_where_the_semi_analytic_solution_puts_them(semi_analytic):
    q_ref, lobes = semi_analytic
    assert len(lobes) == 2
    (_, xr1), (xf2, xr2) = lobes
    errs = []
    for n in (201, 401, 801):
        x = np.linspace(0, B, n)
        dx = B / (n - 1)
        h = two_lobe_gap(x)[:, None]
        sol = solve_reynolds(h, dx, 1.0, mu=MU, U=(U, 0.0), bc=LINE, tol=1e-10)
        cav = np.flatnonzero(sol.g[:, 0] < 1.0)
        runs = np.split(cav, np.flatnonzero(np.diff(cav) > 1) + 1)
        assert len(runs) == 2
        first, second = runs
        assert abs(x[first[0]] - xr1) <= dx          # rupture of lobe 1
        assert abs(x[first[-1] + 1] - xf2) <= 2 * dx  # reformation inside lobe 2
        assert abs(x[second[0]] - xr2) <= dx         # rupture of lobe 2
        assert second[-1] == n - 2                   # cavitated up to the outlet
        # in the cavity g h is the flux: g = 2 q/(U h)
        i = first[len(first) // 2]
        assert sol.g[i, 0] * 0.5 * (h[i, 0] + h[i + 1, 0]) == pytest.approx(2 * q_ref / U, rel=1e-3)
        q = face_flux_x(h[:, 0], sol.p[:, 0], sol.g[:, 0], dx, MU, U)
        errs.append(abs(q.mean() / q_ref - 1))
    order = np.polyfit(np.log([200, 400, 800]), np.log(errs), 1)[0]
    assert order < -1.8                              # the flux converges at second order


def test_first_lobe_equals_swift_stieber():
    # before the first rupture the JFO and Reynolds (Swift-Stieber) models coincide
    n = 401
    x = np.linspace(0, B, n)
    h = two_lobe_gap(x)[:, None]
    kw = dict(mu=MU, U=(U, 0.0), bc=LINE, tol=1e-10)
    jfo = solve_reynolds(h, B / (n - 1), 1.0, cavitation="jfo", **kw)
    ss = solve_reynolds(h, B / (n - 1), 1.0, cavitation="reynolds", **kw)
    r = np.flatnonzero(jfo.g[:, 0] < 1)[0]
    assert np.abs(jfo.p[:r] - ss.p[:r]).max() < 1e-8 * jfo.p.max()
    # beyond it they differ: Swift-Stieber re-forms without conserving mass
    assert np.abs(jfo.p - ss.p).max() > 1e-2 * jfo.p.max()


@pytest.mark.parametrize("backend, scheme", [("taichi", "euler"), ("scipy", "euler"), ("taichi", "bdf2"),
                                             ("scipy", "bdf2")])
def test_transient_volume_changes_by_the_net_boundary_flux(backend, scheme):
    # a 2-D gap that converges-diverges along x, varies across y, and squeezes and opens
    nx, ny = 48, 9
    Lx, Ly = 0.02, 0.01
    dx, dy = Lx / (nx - 1), Ly / (ny - 1)
    x = np.linspace(0, Lx, nx)[:, None]
    y = np.linspace(0, Ly, ny)[None, :]
    wy = np.full(ny, dy)
    wy[[0, -1]] /= 2                                 # half cells on the symmetry edges
    bc = {"x-": 0.0, "x+": 0.0, "y-": "symmetry", "y+": "symmetry"}
    dt = 2e-4
    base = H0 * (1.4 + 0.6 * np.cos(2 * np.pi * x / Lx) + 0.1 * np.cos(np.pi * y / Ly))

    def gap(t):
        return base + 0.5 * H0 * np.sin(2 * np.pi * t / (20 * dt))

    h_old = gap(0.0)
    sol = solve_reynolds(h_old, dx, dy, mu=MU, U=(U, 0.0), bc=bc, tol=1e-11, backend=backend)
    g_old = sol.g
    free = np.s_[1:-1, :]

    def volume(h, g):
        return np.sum((g * h * dx * wy[None, :])[free])

    seen_cavity_change = []
    older = None            # (h, g) two steps back: BDF2 from the second step on
    for n in range(1, 21):
        h = gap(n * dt)
        hist = {} if scheme == "euler" or older is None else dict(h_older=older[0], g_older=older[1])
        sol = solve_reynolds(h, dx, dy, mu=MU, U=(U, 0.0), bc=bc, dt=dt, h_old=h_old, g_old=g_old,
                             p0=sol.p, g0=sol.g, tol=1e-11, backend=backend, **hist)
        assert_complementarity(sol)
        # the volume each scheme conserves: BDF2 balances (3 V_n - 4 V_n-1 + V_n-2)/2 against
        # the net flux of step n, i.e. (3 V_n - V_n-1)/2 changes by the flux times dt
        if hist:
            dV = 1.5 * volume(h, sol.g) - 2.0 * volume(h_old, g_old) + 0.5 * volume(*older)
        else:
            dV = volume(h, sol.g) - volume(h_old, g_old)
        q = face_flux_x(h, sol.p, sol.g, dx, MU, U) @ wy   # per face, integrated over y
        net_in = q[0] - q[-1]
        assert dV / dt == pytest.approx(net_in, rel=1e-6, abs=1e-9 * abs(q[0]))
        seen_cavity_change.append(int((sol.g < 1).sum()))
        older = (h_old, g_old)
        h_old, g_old = h, sol.g
    assert max(seen_cavity_change) > min(seen_cavity_change)   # the cavity grew and shrank


def test_complementarity_on_a_finite_journal_with_feed_groove():
    from examples import journal_bearing as jb

    for backend in ("taichi", "scipy"):
        r = jb.run(nx=96, ny=17, backend=backend)
        assert_complementarity(r["sol"])
        assert 0.2 < r["cavitated_fraction"] < 0.7
        th = np.arange(96) * 2 * np.pi / 96
        # rupture in the diverging half (theta > pi); past the groove, near the bearing
        # ends, the cavity's streamers may wrap round, but not into the converging quarter
        cav = r["sol"].g < 1
        assert not cav[(th > np.pi / 2) & (th < np.pi)].any()
        assert cav[th > np.pi].sum() > 0.9 * cav.sum()

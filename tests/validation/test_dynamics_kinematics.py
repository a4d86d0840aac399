"""Equations of motion against a direct planar rigid-body computation; kinematics against
finite differences of the stroke; the energy integral against analytic friction laws."""

import math

import numpy as np
import pytest
from scipy import integrate

from taichi_lube.engine.dynamics import RigidPiston
from taichi_lube.engine.kinematics import CrankSlider
from taichi_lube.engine.analysis import energy_loss, energy_loss_eq17


def direct_rigid_body(pis: RigidPiston, lateral_forces, axial_forces, F_G, z_ddot, phi):
    """Newton-Euler about the CG for the piston, a point-mass pin joined at the pin axis and
    a massless rod: unknowns (a_cgX, psi'', J_X, J_Z), joint force J on the piston.

    lateral_forces: [(F_X, depth y)], axial_forces: [(F_Z, lateral X from the piston axis)],
    both applied to the piston. Positions: piston axis X = 0, pin (C_p, -a), CG (C_g, -b) in
    (X, Z) with Z up from the skirt top. Returns (e_t'', e_b'').
    """
    m, mp, I = pis.m, pis.m_pin, pis.I
    P = np.array([pis.C_p, -pis.a])
    G = np.array([pis.C_g, -pis.b])
    cross = lambda r, f: r[0] * f[1] - r[1] * f[0]  # noqa: E731
    Fx = sum(f for f, _ in lateral_forces)
    Fz = F_G + sum(f for f, _ in axial_forces)
    Mg = sum(cross(np.array([0.0, -y]) - G, np.array([f, 0.0])) for f, y in lateral_forces)
    Mg += sum(cross(np.array([x, 0.0]) - G, np.array([0.0, f])) for f, x in axial_forces)
    Mg += cross(np.array([0.0, 0.0]) - G, np.array([0.0, F_G]))     # gas on the axis
    # pin: rod force along the rod, F_rX = -F_rZ tan(phi); m_pin a_pin = F_r - J
    # unknowns q = [a_cgX, psi'', J_X, J_Z, F_rZ]
    rP = P - G
    A = np.zeros((5, 5))
    rhs = np.zeros(5)
    # piston X: m a_cgX - J_X = Fx
    A[0, 0], A[0, 2], rhs[0] = m, -1.0, Fx
    # piston Z: m z'' - J_Z = Fz  (axial motion prescribed)
    A[1, 3], rhs[1] = -1.0, Fz - m * z_ddot
    # piston rotation about CG: I psi'' - cross(rP, J) = Mg
    A[2, 1], A[2, 2], A[2, 3], rhs[2] = I, rP[1], -rP[0], Mg
    # pin X: m_pin (a_cgX + psi'' * (-rP_Z)) = -F_rZ tan(phi) - J_X   (a_P = a_G + psi'' k x rP)
    A[3, 0], A[3, 1], A[3, 2], A[3, 4] = mp, -mp * rP[1], 1.0, math.tan(phi)
    # pin Z: m_pin z'' = F_rZ - J_Z
    A[4, 3], A[4, 4], rhs[4] = 1.0, -1.0, -mp * z_ddot
    a_cgX, psi_dd = np.linalg.solve(A, rhs)[:2]
    # a_X at depth y = a_cgX + psi'' (y - b); psi = (e_b - e_t)/L
    L = pis.L
    e_t_dd = a_cgX + psi_dd * (0.0 - pis.b)
    e_b_dd = a_cgX + psi_dd * (L - pis.b)
    return np.array([e_t_dd, e_b_dd])


@pytest.mark.parametrize("seed", range(6))
def test_equations_of_motion_match_a_direct_rigid_body_computation(seed):
    rng = np.random.default_rng(seed)
    pis = RigidPiston(m=rng.uniform(1, 3), m_pin=rng.uniform(0.3, 1), I=rng.uniform(2e-3, 1e-2),
                      a=rng.uniform(0.01, 0.04), b=rng.uniform(0.005, 0.05), L=0.07,
                      C_p=rng.uniform(-2e-3, 2e-3), C_g=rng.uniform(-1e-3, 1e-3))
    R = 0.06
    # film-like lateral loads at depths, friction at the skirt surface X = -R cos(theta)
    lat = [(rng.uniform(-500, 500), rng.uniform(0, pis.L)) for _ in range(3)]
    th = rng.uniform(0, np.pi, 3)
    ax = [(rng.uniform(-20, 20), -R * math.cos(t)) for t in th]
    F_G, z_dd, phi = rng.uniform(-5e4, 0), rng.uniform(-2e3, 2e3), rng.uniform(-0.28, 0.28)
    F_film = sum(f for f, _ in lat)
    M_film = sum(f * (y - pis.a) for f, y in lat)
    F_f = sum(f for f, _ in ax)
    M_f = sum(f * (x - pis.C_p) for f, x in ax)
    ours = np.linalg.solve(pis.mass_matrix(), pis.applied(F_film, M_film, F_f, M_f, F_G, z_dd, phi))
    ref = direct_rigid_body(pis, lat, ax, F_G, z_dd, phi)
    assert np.allclose(ours, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())


def test_kinematics_against_finite_differences():
    ks = CrankSlider(r=0.0625, l=0.225)
    omega = 1000 * 2 * np.pi / 60
    t = np.linspace(0, 4 * np.pi / omega, 20001)
    beta = omega * t
    s = ks.s(beta)
    ds = np.gradient(s, t, edge_order=2)
    d2s = np.gradient(ds, t, edge_order=2)
    assert np.abs(ds - ks.s_dot(beta, omega))[5:-5].max() < 1e-6 * np.abs(ds).max()
    assert np.abs(d2s - ks.s_ddot(beta, omega))[10:-10].max() < 1e-4 * np.abs(d2s).max()
    assert s.min() == pytest.approx(0.0, abs=1e-12) and s.max() == pytest.approx(2 * ks.r, rel=1e-9)
    assert np.allclose(np.sin(ks.phi(beta)), ks.r / ks.l * np.sin(beta))


def test_energy_integral_against_analytic_friction_laws():
    ks = CrankSlider(r=0.0625, l=0.225)
    omega = 1000 * 2 * np.pi / 60
    for step_deg in (1.0, 0.5):
        deg = np.arange(step_deg, 720 + step_deg / 2, step_deg)
        dt = np.radians(step_deg) / omega
        v = ks.s_dot(np.radians(deg), omega)
        # Coulomb friction of constant magnitude: energy = F0 x 4 strokes
        F0 = 25.0
        assert energy_loss(-F0 * np.sign(v), v, dt) == pytest.approx(F0 * 8 * ks.r, rel=2e-4)
        # viscous friction F = -k v: energy = k int v^2 dt
        k = 3.0
        exact = k * integrate.quad(lambda b: ks.s_dot(b, omega) ** 2 / omega, 0, 4 * np.pi, limit=200)[0]
        assert energy_loss(-k * v, v, dt) == pytest.approx(exact, rel=1e-10)


def test_the_papers_eq17_reading_grows_with_the_step_while_eq15_converges():
    """Eq. 17 as printed, sum |F| s(delta beta), is N steps of s(delta beta) ~ r (1 + r/l)
    delta beta^2 / 2: proportional to the step, so not an energy (docs/model.md section 5).
    The same Coulomb friction at 0.5, 1 and 2 deg: eq. 15 stays at F0 x 4 strokes, eq. 17 follows
    its closed form 720/delta beta x F0 x s(delta beta) and doubles with each doubling of the step."""
    ks = CrankSlider(r=0.0625, l=0.225)
    omega = 1000 * 2 * np.pi / 60
    F0 = 25.0
    eq15, eq17 = [], []
    for step_deg in (0.5, 1.0, 2.0):
        deg = np.arange(step_deg, 720 + step_deg / 2, step_deg)
        v = ks.s_dot(np.radians(deg), omega)
        F = -F0 * np.sign(v)
        eq15.append(energy_loss(F, v, np.radians(step_deg) / omega))
        s_step = float(ks.s(np.radians(step_deg)))
        eq17.append(energy_loss_eq17(F, s_step))
        assert eq17[-1] == pytest.approx(720 / step_deg * F0 * s_step, rel=1e-12)
        assert s_step == pytest.approx(ks.r * (1 + ks.r / ks.l) * np.radians(step_deg) ** 2 / 2, rel=2e-3)
    assert eq15 == pytest.approx([F0 * 8 * ks.r] * 3, rel=1e-3)
    assert eq17[1] / eq17[0] == pytest.approx(2.0, rel=2e-3) and eq17[2] / eq17[1] == pytest.approx(2.0, rel=2e-3)

"""The journal-bearing helper (taichi_lube.bearing) against independent results: Raimondi and
Boyd's published full bearing at L/D = 1, the short bearing's published stiffness and damping
as L/D falls, Petroff's friction, the film's own mass balance, and the equilibrium locus."""

import math

import numpy as np
import pytest

from taichi_lube import JournalBearing
from taichi_lube.reference import ReferenceSolutions as RS

GEOMETRY = dict(radius=0.025, clearance=50e-6, viscosity=0.02, speed=3000.0)

# Raimondi and Boyd (1958), full journal bearing, L/D = 1, oil fed at the largest gap, Swift-Stieber
# rupture: eps: (S, attitude [deg], (R/c) f, Q/(R c N L), Q_s/Q, P/p_max), as tabulated (e.g.
# Shigley's Mechanical Engineering Design, the chapter on journal bearings).
RAIMONDI_BOYD = {0.2: (0.631, 74.02, 12.8, 3.59, 0.280, 0.529),
                 0.4: (0.264, 63.10, 5.79, 3.99, 0.497, 0.484),
                 0.6: (0.121, 50.58, 3.22, 4.33, 0.680, 0.415),
                 0.8: (0.0446, 36.24, 1.70, 4.62, 0.842, 0.313),
                 0.9: (0.0188, 26.45, 1.05, 4.74, 0.919, 0.247)}


@pytest.fixture(scope="module")
def square():
    return JournalBearing(length=0.05, **GEOMETRY)


def test_the_short_bearing_oracle_is_the_published_one():
    # the quadrature of the pi film's pressure (ReferenceSolutions.short_bearing) against the
    # published closed forms of its coefficients, and Ocvirk's load
    for eps in (0.1, 0.3, 0.5, 0.8, 0.95):
        W, att, K, C = RS.short_bearing(eps, mu=0.02, omega=300.0, R=0.025, c=50e-6, L=0.01)
        Kb, Cb = RS.short_bearing_coefficients(eps)
        np.testing.assert_allclose(K * 50e-6 / W, Kb, rtol=0, atol=1e-12 * np.abs(Kb).max())
        np.testing.assert_allclose(C * 50e-6 * 300.0 / W, Cb, rtol=0, atol=1e-12 * np.abs(Cb).max())
        wc, ws = RS.ocvirk_load(eps=eps, mu=0.02, U=300.0 * 0.025, c=50e-6, L=0.01)
        assert W == pytest.approx(math.hypot(wc, ws), rel=1e-12)
        assert att == pytest.approx(math.degrees(math.atan2(ws, -wc)), abs=1e-9)


@pytest.mark.parametrize("eps", [0.2, 0.4, 0.6, 0.8, 0.9])
def test_raimondi_boyd_full_bearing(square, eps):
    S, att, fv, qv, qs, pr = RAIMONDI_BOYD[eps]
    r = square.at(eps, coefficients=False)
    # the table's 3 to 4 digits; P/p_max and S at 0.4 differ by 2.1% and 1.3% on every grid to 384x97
    assert r.sommerfeld == pytest.approx(S, rel=0.02)
    assert r.attitude_deg == pytest.approx(att, rel=0.01)
    assert r.side_flow_ratio == pytest.approx(qs, rel=0.01)
    assert r.pressure_ratio == pytest.approx(pr, rel=0.025)
    # Raimondi and Boyd shear a full gap in the cavitated zone too; the JFO film shears its
    # fill fraction, and so loses less
    assert r.friction_force_flooded * square.radius / square.clearance / r.load == pytest.approx(fv, rel=0.015)
    assert r.friction_variable < 0.95 * fv
    # the flow is first order in the grid (the JFO rupture's upwinding): 2.1 to 2.7% low on 192x49
    assert r.flow_variable == pytest.approx(qv, rel=0.03)


def test_the_flow_converges_to_raimondi_boyd_at_first_order():
    qv = RAIMONDI_BOYD[0.6][3]
    err = [abs(JournalBearing(length=0.05, grid=g, **GEOMETRY).at(0.6, coefficients=False).flow_variable / qv - 1)
           for g in ((96, 25), (192, 49))]
    assert 1.6 < err[0] / err[1] < 2.4, err


def test_petroff_at_small_eccentricity(square):
    # a centred journal: (R/c) f = 2 pi^2 S, to O(eps^2) with the full gap's shear
    r = square.at(0.01, coefficients=False)
    assert r.friction_force_flooded * square.radius / square.clearance / r.load == pytest.approx(
        2 * math.pi ** 2 * r.sommerfeld, rel=1e-3)
    assert r.power_loss == pytest.approx(r.friction_force * square.omega * square.radius, rel=1e-12)


def test_the_flows_balance(square):
    # out of the feed = back into it + out by the ends, over the film's own faces
    sol = square._solve(-0.6 * square.clearance, 0.0)
    forward, back, side = square.flows(sol)
    assert side > 0.0 and back > 0.0
    assert forward - back == pytest.approx(side, rel=1e-9)


@pytest.mark.parametrize("eps", [0.3, 0.6])
def test_coefficients_approach_the_short_bearing_as_it_shortens(eps):
    err = {}
    for ld in (1 / 8, 1 / 16):
        b = JournalBearing(length=2 * 0.025 * ld, grid=(384, 33), **GEOMETRY)
        r = b.at(eps)
        W, att, _, _ = RS.short_bearing(eps, mu=b.viscosity, omega=b.omega, R=b.radius, c=b.clearance, L=b.length)
        Kb, Cb = RS.short_bearing_coefficients(eps)
        err[ld] = (abs(r.load / W - 1), np.abs(r.K_bar - Kb).max() / np.abs(Kb).max(),
                   np.abs(r.C_bar - Cb).max() / np.abs(Cb).max())
    for e8, e16 in zip(err[1 / 8], err[1 / 16]):
        assert e16 < 0.01 and e16 < 0.5 * e8, err     # (L/D)^2 with the grid's error beneath


@pytest.mark.parametrize("eps", [0.3, 0.7])
def test_stiffness_carries_the_load_along_the_equilibrium_locus(eps):
    # as the load grows along its own line, the journal moves by dq with K dq = dW x_load: K is
    # the derivative of the load the solver computes, in the frame the docs state. A bearing
    # without a feed line (Swift-Stieber) is the same in every direction, as the identity needs.
    b = JournalBearing(length=0.05, supply_pressure=None, cavitation="reynolds", grid=(96, 25), **GEOMETRY)
    d = 1e-4
    up, down, r = b.at(eps + d, coefficients=False), b.at(eps - d, coefficients=False), b.at(eps)
    phi = math.radians(r.attitude_deg)
    dphi = math.radians(up.attitude_deg - down.attitude_deg) / (2 * d)
    dq = b.clearance * np.array([math.cos(phi) - eps * math.sin(phi) * dphi,
                                 math.sin(phi) + eps * math.cos(phi) * dphi])
    dW = (up.load - down.load) / (2 * d)
    np.testing.assert_allclose(r.K @ dq / dW, [1.0, 0.0], atol=5e-3)


def test_under_finds_the_eccentricity_of_a_load(square):
    target = square.at(0.6, coefficients=False)
    found = square.under(target.load, coefficients=False)
    assert found.eccentricity == pytest.approx(0.6, abs=1e-8)
    assert found.attitude_deg == pytest.approx(target.attitude_deg, abs=1e-6)


def test_units_and_bad_inputs():
    b = JournalBearing(radius="25 mm", length="50 mm", clearance="50 um", viscosity="20 mPa s", speed="3000 rpm")
    assert (b.radius, b.length, b.clearance, b.viscosity, b.speed) == pytest.approx((0.025, 0.05, 50e-6, 0.02, 3000))
    with pytest.raises(ValueError, match="clearance"):
        JournalBearing(length=0.05, **{**GEOMETRY, "clearance": -1e-6})
    with pytest.raises(ValueError, match="speed.*unit"):
        JournalBearing(length=0.05, **{**GEOMETRY, "speed": "3000 m"})
    with pytest.raises(ValueError, match="grid"):
        JournalBearing(length=0.05, grid=(8, 3), **GEOMETRY)
    with pytest.raises(ValueError, match="supply_pressure=None"):
        JournalBearing(length=0.05, supply_pressure=None, **GEOMETRY)
    with pytest.raises(ValueError, match="cavitation='jf'"):
        JournalBearing(length=0.05, cavitation="jf", **GEOMETRY)
    with pytest.raises(ValueError, match="supply_pressure=-100000.0 Pa"):
        JournalBearing(length=0.05, supply_pressure="-1 bar", **GEOMETRY)
    with pytest.raises(ValueError, match="eccentricity=1.2"):
        b.at(1.2)
    with pytest.raises(ValueError, match="load=1000000000.0 N: more than"):
        b.under(1e9)
    with pytest.raises(ValueError, match="load=-5"):
        b.under(-5)


def test_the_interpolated_faces_reach_the_converged_sommerfeld_number_within_one_percent_on_32x32():
    """eps = 0.8, half-Sommerfeld, L/D = 1: both face rules converge at second order to the same
    Sommerfeld number (Richardson's, from 128 and 256 a side: 0.0528); the interpolated faces
    carry a sixth of the nodes' mean's error, within 1% on 32 x 32 where the mean is 4.1% off."""
    geo = dict(GEOMETRY, length=0.05, cavitation="half-sommerfeld")
    S = {face: [JournalBearing(grid=(n, n), face_thickness=face, **geo).at(0.8, coefficients=False).sommerfeld
                for n in (32, 64, 128, 256)] for face in ("mean", "interpolated")}
    limits = {}
    for face, s in S.items():
        order = math.log2((s[1] - s[2]) / (s[2] - s[3]))
        assert 1.8 < order < 2.2, (face, order)
        limits[face] = s[3] + (s[3] - s[2]) / (2 ** order - 1)
    assert limits["interpolated"] == pytest.approx(limits["mean"], rel=2e-4)
    ref = limits["interpolated"]
    assert abs(S["interpolated"][0] / ref - 1) < 0.01
    assert abs(S["mean"][0] / ref - 1) > 0.03

"""The full circumference (``numerics.domain = "full"``): a symmetric case gives the half
domain's answer (the film, the contact and the compliance), the bore's sine terms make the gap
their closed form says, and a mirrored bore gives the mirrored run."""

import math

import numpy as np
import pytest

from examples.presets import COARSE, RIGID
from taichi_lube import ConfigError, load_config
from taichi_lube.film.skirt import PatchMean, SkirtGrid
from taichi_lube.grid import window_means

FULL = {"numerics.domain": "full"}


def _distortion(tmp_path, sin_um, cos_um=0.0, order=2, name="bore.csv"):
    path = tmp_path / name
    path.write_text(f"height_mm,order,cos_um,sin_um\n0,{order},{cos_um},{sin_um}\n70,{order},{cos_um},{sin_um}\n")
    return str(path)


def _numbers(summary):
    return {k: v for k, v in summary.items() if isinstance(v, float) and math.isfinite(v)}


def test_a_symmetric_rigid_case_is_the_same_on_both_domains(shared_simulate):
    half = shared_simulate(load_config(**COARSE, **RIGID))
    full = shared_simulate(load_config(**COARSE, **RIGID, **FULL))
    assert full.info.theta.size == 2 * (half.info.theta.size - 1)
    for k in ("e_t", "e_b", "F_h", "M_h", "F_f", "h_min", "p_max"):
        np.testing.assert_allclose(full.array(k), half.array(k), rtol=1e-9, atol=1e-9 * np.abs(half.array(k)).max())
    sh, sf = _numbers(half.summary()), _numbers(full.summary())
    for k, v in sh.items():
        assert sf[k] == pytest.approx(v, rel=1e-8, abs=1e-12), k


def test_the_full_shell_compliance_is_the_half_models_folded():
    # the half model's column j answers a load at node j and its mirror image (on the plane, its
    # half hat carries the newton): C_half[i, j] = C_full[i, j] + C_full[i, j'] (2 C_full[i, j])
    from taichi_lube.solid import compliance as cp
    from taichi_lube.solid.deformation import case_shells

    ch, cf = load_config(**COARSE), load_config(**COARSE, **FULL)
    gh, gf = SkirtGrid.from_case(ch), SkirtGrid.from_case(cf)
    nt, ny, ntf = gh.theta.size, gh.y.size, gf.theta.size
    mirror = (ntf - np.arange(nt)) % ntf
    for part in ("skirt", "liner"):
        Ch = cp.shell_compliance(case_shells(ch, gh)[part], gh.theta, gh.y, loaded=~gh.relief)
        Cf = cp.shell_compliance(case_shells(cf, gf)[part], gf.theta, gf.y, loaded=~gf.relief)
        Cf = Cf.reshape(ntf, ny, ntf, ny)[:nt, :, :, :]
        folded = Cf[:, :, :nt, :] + Cf[:, :, mirror, :]
        folded[:, :, [0, nt - 1], :] = 2.0 * Cf[:, :, [0, nt - 1], :]
        np.testing.assert_allclose(folded.reshape(Ch.shape), Ch, rtol=0, atol=1e-11 * np.abs(Ch).max())


@pytest.mark.slow
def test_the_elastic_default_is_the_same_on_both_domains(shared_simulate):
    # iterated to tolerances 1e-9 (each domain's own iteration path): the answers agree to them
    tight = {**COARSE, "numerics.reynolds_tol": 1e-10, "numerics.elastic_tol": 1e-9, "numerics.newton_tol": 1e-9}
    half = shared_simulate(load_config(**tight))
    full = shared_simulate(load_config(**tight, **FULL))
    assert half.summary()["E_c_J"] > 0.05                   # the contact is in it
    for k in ("E_c_J", "E_h_J", "E_f_J", "h_min_um"):
        assert full.summary()[k] == pytest.approx(half.summary()[k], rel=1e-6), k
    for k in ("e_t", "e_b", "F_h"):
        np.testing.assert_allclose(full.array(k), half.array(k), rtol=0, atol=1e-7 * np.abs(half.array(k)).max())


def test_the_bores_sine_terms_make_their_closed_form_gap(tmp_path):
    base = SkirtGrid.from_case(load_config(**COARSE, **FULL))
    grid = SkirtGrid.from_case(load_config(**COARSE, **FULL, **{
        "bore.distortion": _distortion(tmp_path, sin_um=6.0, cos_um=-2.0, order=3)}))
    expected = 6e-6 * np.sin(3 * grid.theta) - 2e-6 * np.cos(3 * grid.theta)
    np.testing.assert_allclose(grid.f - base.f, np.repeat(expected[:, None], grid.y.size, axis=1), atol=1e-15)
    h = grid.thickness(30e-6, 5e-6, -3e-6)
    e = 5e-6 + (-8e-6) * grid.y / grid.L
    np.testing.assert_allclose(h, 30e-6 + np.outer(np.cos(grid.theta), e) + base.f
                               + expected[:, None], atol=1e-15)


def test_a_mirrored_bore_gives_the_mirrored_run(tmp_path, shared_simulate):
    # the thrust-plane motion cannot tell a bore from its mirror image (sin k theta -> -sin k theta)
    runs = [shared_simulate(load_config(**COARSE, **RIGID, **FULL, **{
        "bore.distortion": _distortion(tmp_path, sin_um=s, name=f"bore{s:+g}.csv")})) for s in (4.0, -4.0)]
    plain = shared_simulate(load_config(**COARSE, **RIGID))
    for k in ("e_t", "e_b", "F_h"):
        np.testing.assert_allclose(runs[0].array(k), runs[1].array(k), rtol=0,
                                   atol=1e-8 * np.abs(runs[0].array(k)).max())
    # and the asymmetry is felt: the film's peak pressure moves off the mirror-symmetric run's
    assert np.abs(runs[0].array("p_max") / plain.array("p_max") - 1).max() > 0.01


def test_one_sided_windows_and_both_pin_bosses():
    g = SkirtGrid.from_case(load_config(**COARSE, **FULL, **{
        "skirt.windows_asymmetric": [["200 deg", "230 deg", "20 mm", "50 mm"]]}))
    deg = np.degrees(g.theta)
    col = lambda d: int(np.argmin(np.abs(deg - d)))
    j = int(np.argmin(np.abs(g.y - 0.035)))
    assert g.relief[col(210), j] and not g.relief[col(150), j]          # one side only
    assert g.relief[col(90), j] and g.relief[col(270), j]                 # both pin bosses
    assert not g.relief[col(0), j] and not g.relief[col(180), j]
    # the skirt's area: the circumference less both bosses' relief (60 deg each) and the window
    skirt = g.R * (math.radians(240.0) * g.L - math.radians(30.0) * 30e-3)
    assert g.mirror == 1.0 and g.area.sum() == pytest.approx(skirt, rel=1e-12)


def test_the_periodic_patch_mean_is_the_even_one_of_a_symmetric_field():
    half, full = SkirtGrid.from_case(load_config(**COARSE)), SkirtGrid.from_case(load_config(**COARSE, **FULL))
    rng = np.random.default_rng(3)
    f = rng.random((half.theta.size, half.y.size))
    f_full = np.concatenate([f, f[-2:0:-1]])                  # its mirror image on the other side
    for size in (0.004, 0.02):
        assert PatchMean.on(full, size)(f_full) == pytest.approx(PatchMean.on(half, size)(f), rel=1e-12)
    # a window across the seam at 2 pi reads both ends of the nodes
    s = np.linspace(0.0, 1.0, 10, endpoint=False)
    rows = window_means(s, 0.2, np.array([0.0]), period=1.0)
    np.testing.assert_allclose(rows[0], [0.5, 0.25] + [0.0] * 7 + [0.25], atol=1e-15)


def test_what_the_half_domain_refuses(tmp_path):
    with pytest.raises(ConfigError, match="skirt.windows_asymmetric.*numerics.domain"):
        load_config(**COARSE, **{"skirt.windows_asymmetric": [["200 deg", "230 deg", "20 mm", "50 mm"]]})
    with pytest.raises(ConfigError, match="sin terms.*numerics.domain"):
        load_config(**COARSE, **{"bore.distortion": _distortion(tmp_path, sin_um=3.0)})
    with pytest.raises(ConfigError, match="windows\\[0\\].*180 deg"):
        load_config(**COARSE, **FULL, **{"skirt.windows": [["200 deg", "230 deg", "20 mm", "50 mm"]]})
    with pytest.raises(ConfigError, match="numerics.domain=.*expected one of half, full"):
        load_config(**COARSE, **{"numerics.domain": "quarter"})


def test_an_fe_grid_interpolates_across_the_seam():
    from taichi_lube.grid import tensor_interpolation

    grid = SkirtGrid.from_case(load_config(**{"numerics.grid_theta": 37, "numerics.grid_axial": 21}, **FULL))
    theta_fe = np.arange(36) * (np.pi / 18)          # a 19x11 FE grid's nodes, full
    y_fe = np.linspace(0.0, grid.L, 11)
    P = tensor_interpolation(theta_fe, y_fe, grid.theta, grid.y, period=2 * np.pi)
    # exact for a field linear in y, and, in theta, for the piecewise-linear periodic one
    f_theta = np.sin(theta_fe) + 0.3 * np.cos(2 * theta_fe)
    f = np.outer(f_theta, 1.0 + y_fe / grid.L)
    closed = np.append(theta_fe, 2 * np.pi), np.append(f_theta, f_theta[0])
    expected = np.outer(np.interp(grid.theta, *closed), 1.0 + grid.y / grid.L)
    np.testing.assert_allclose((P @ f.ravel()).reshape(expected.shape), expected, atol=1e-14)
    assert grid.theta[-1] > theta_fe[-1]              # film nodes lie beyond the last FE column

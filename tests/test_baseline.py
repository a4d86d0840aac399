"""The smooth skirt's baseline (the paper's Table 1): why a skirt with too little drop at its
free edge fails, and the calibrated default's minima."""

import numpy as np
import pytest

from examples.presets import DROP_10UM
from taichi_lube import load_config, simulate
from taichi_lube.engine.cycle import Simulation


def test_a_smooth_skirt_whose_corner_closes_fails_naming_the_closure_not_the_solver():
    """The 10 um drop at 600 rpm, smooth (Omega = 0): the skirt's lower end is pushed past the
    clearance and its bottom corner is held off the bore only by the skirt's own deflection under
    the film pressure above it; as the side load falls the skirt springs back and the film at the
    free edge, where p = 0 carries nothing, shuts. Nothing in a smooth model can carry a load
    there, so the run stops and says so; nothing it reports is NaN."""
    case = load_config(**{**DROP_10UM, "surface.waviness_amplitude": "0 um", "operating.rpm": 600,
                          "numerics.grid_theta": 19, "numerics.grid_axial": 11, "output.fields": False})
    res = simulate(case, build_progress=False)
    assert res.failed and not res.converged
    assert "the film had closed to" in res.message and "skirt.profile" in res.message
    assert "surface.waviness_amplitude" in res.message
    last = res.last()
    grid = Simulation(case, build_progress=False).grid
    c = case.skirt.clearance
    assert last["h_min"] < 0.02 * c and last["h_min_y"] == pytest.approx(case.skirt.length)
    # the rigid skirt's gap at that corner, c + e_b cos(0) + f(L), is shut: only the skirt's
    # deflection holds the film open there, and it is the deflection that relaxes
    assert c + last["e_b"] + grid.f[0, -1] < 0.0
    assert all(np.isfinite(v) for v in last.values())


# The calibrated default on its own grid (37x21, 1 deg): rpm -> (h_min [um], crank [deg]) as the
# fit's confirming run gave them (docs/validation.md, the calibrated baseline)
FITTED = {600: (5.888, 393), 800: (7.506, 396), 1000: (9.441, 398), 1500: (15.025, 395), 2000: (19.046, 457)}


@pytest.mark.slow
@pytest.mark.parametrize("rpm", sorted(FITTED))
def test_the_calibrated_default_reproduces_table_1_where_the_fit_reached_it(rpm):
    """A regression of the fit, labelled as such: the profile and viscosity were fitted on these
    minima, so agreement pins the fit, not the model. Every speed converges; 600 to 1500 rpm are
    within the fit's targets (h_min within 10 % of the paper's, its angle within 15 deg), 2000
    rpm is where the docs show the targets are out of reach, and all five stay at the fit's
    values."""
    from examples import paper

    s = simulate(load_config(**{"surface.waviness_amplitude": "0 um", "operating.rpm": rpm,
                                "output.fields": False}), build_progress=False).summary()
    assert s["converged"] and not s["failed"]
    h, deg = FITTED[rpm]
    assert s["h_min_um"] == pytest.approx(h, rel=5e-3) and abs(s["h_min_crank_deg"] - deg) <= 2
    h_paper, deg_paper = paper.TABLE_1[rpm]
    if rpm <= 1500:
        assert abs(s["h_min_um"] / h_paper - 1) <= 0.10 and abs(s["h_min_crank_deg"] - deg_paper) <= 15
    else:
        assert s["h_min_um"] > 1.10 * h_paper       # out of reach of the fitted inputs (docs)


@pytest.mark.slow
@pytest.mark.parametrize("cavitation", ["half-sommerfeld", "reynolds"])
def test_the_elastic_default_converges_without_mass_conserving_cavitation(cavitation):
    """The paper's Fig. 8 runs the elastic skirt without cavitation; before the fit both films
    failed on the elastic default (at 429 and 432 deg)."""
    s = simulate(load_config(**{"numerics.cavitation": cavitation, "output.fields": False}),
                 build_progress=False).summary()
    assert s["converged"] and not s["failed"] and np.isfinite(s["E_h_J"])

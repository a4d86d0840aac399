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

"""Regression checks: each pins a definition or a previous result where nothing independent
exists to compare with. Validation against published or analytic references is in
tests/validation/; behaviour and agreement between independent paths in the other files."""

import pytest

from conftest import COARSE
from taichi_lube import load_config
from taichi_lube.engine.cycle import Simulation


@pytest.mark.parametrize("om", [12, 14, 16])
def test_ploughing_coefficient_is_the_papers_definition(om):
    # regression: mu_p = 2 Omega/lambda at the paper's mean maximum (docs/model.md s. 5), the case's
    # lambda = 250 um; a measured friction.contact_mu replaces it
    sim = Simulation(load_config(**{**COARSE, "surface.waviness_amplitude": f"{om} um"}), build_progress=False)
    assert sim.mu_p == pytest.approx(2 * om / 250, rel=1e-12)
    sim = Simulation(load_config(**{**COARSE, "surface.waviness_amplitude": f"{om} um", "friction.contact_mu": 0.07}),
                     build_progress=False)
    assert sim.mu_p == 0.07

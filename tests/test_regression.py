"""Regression checks: each pins a definition or a previous result where nothing independent
exists to compare with. Validation against published or analytic references is in
tests/validation/; behaviour and agreement between independent paths in the other files."""

from conftest import COARSE
from taichi_lube import load_config
from taichi_lube.engine.cycle import Simulation


def test_a_measured_contact_coefficient_replaces_the_ploughing_one():
    # regression: friction.contact_mu set to a number is the contact's friction coefficient as
    # given (docs/model.md s. 5; a measured one, section 8), whatever the waviness; the ploughing
    # default is checked against the waviness's geometry in test_contact.py
    sim = Simulation(load_config(**{**COARSE, "surface.waviness_amplitude": "12 um", "friction.contact_mu": 0.07}),
                     build_progress=False)
    assert sim.mu_p == 0.07

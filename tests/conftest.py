import os
import sys

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)  # so tests can import examples/ (examples are tested code)

import pytest

COARSE = {"numerics.crank_step": 4, "numerics.grid_theta": 19, "numerics.grid_axial": 11}


@pytest.fixture(scope="session")
def coarse_run():
    """One converged default cycle at coarse settings, shared by the cycle tests."""
    from taichi_lube import load_config
    from taichi_lube.cycle import Simulation

    sim = Simulation(load_config(**COARSE))
    return sim, sim.run()

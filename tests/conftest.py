import os
import sys

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)  # so tests can import examples/ (examples are tested code)

import pytest

from examples.presets import COARSE as _COARSE, RIGID  # noqa: E402

# the cycle tests run the rigid calibration at coarse settings; test_elastic.py the elastic case
COARSE = {**_COARSE, **RIGID}


@pytest.fixture(scope="session")
def coarse_run():
    """One converged default cycle at coarse settings, shared by the cycle tests."""
    from taichi_lube import load_config
    from taichi_lube.engine.cycle import Simulation

    sim = Simulation(load_config(**COARSE))
    return sim, sim.run()

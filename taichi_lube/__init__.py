"""taichi-lube: piston-skirt mixed lubrication with Taichi kernels.

SI units everywhere (m, s, Pa, N, J, kg). See README.md and docs/ for the model.
"""

from .bearing import BearingPoint, JournalBearing
from .case import Case
from .config import ConfigError, load_config
from .engine.cycle import simulate
from .errors import ConvergenceError
from .film import ReynoldsSolution, solve_reynolds

__version__ = "0.1.0"

__all__ = ["BearingPoint", "Case", "ConfigError", "ConvergenceError", "JournalBearing", "ReynoldsSolution", "load_config", "simulate",
           "solve_reynolds", "__version__"]

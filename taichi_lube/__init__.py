"""taichi-lube: piston-skirt mixed lubrication with Taichi kernels.

SI units everywhere (m, s, Pa, N, J, kg). See README.md and docs/ for the model.
"""

from .errors import ConvergenceError
from .reynolds import ReynoldsSolution, solve_reynolds

__version__ = "0.1.0"

__all__ = ["ConvergenceError", "ReynoldsSolution", "solve_reynolds", "__version__"]

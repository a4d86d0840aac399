"""The lubricant film: the average Reynolds equation with cavitation on the skirt.

- ``problem``: :class:`FilmProblem` (built and validated once), its edges (:class:`Edges` of
  :class:`Periodic`, :class:`Symmetry`, :class:`Pressure`) and :class:`Transient`;
- ``balance``: the finite-volume balance, defined once by Taichi node functions;
  ``discretisation``: the host side (face averages, edges) and the stencil laid out from them; ``workspace``: the single-grid solver's arrays, which the
  problem owns;
- ``solvers``: :func:`solve` (single-grid SOR, multigrid, or the scipy reference) and
  :func:`solve_reynolds`; ``multigrid``: the FAS hierarchy; ``kernels``: the Taichi kernels;
- ``linearise``: the solution's response to the film thickness;
- ``flow_factors``: the waviness flow factors; ``skirt``: the skirt's grid, film thickness and
  the film's loads on the piston; ``tolerances``: the solvers' settings, with their reasons.
"""

from .linearise import FilmLinearisation, film_linearisation, linearise
from .problem import Edges, FilmProblem, Periodic, Pressure, Symmetry, Transient
from .solvers import ReynoldsSolution, solve, solve_reynolds

__all__ = ["Edges", "FilmLinearisation", "FilmProblem", "Periodic", "Pressure", "ReynoldsSolution", "Symmetry",
           "Transient", "film_linearisation", "linearise", "solve", "solve_reynolds"]

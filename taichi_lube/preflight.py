"""What a case will cost, checked before anything is computed: memory [bytes] and time [s].

``estimate(case)`` is a model fitted to this project's measurements (README, performance; 2
cores): the stored fields of a cycle, the film solver's work arrays, the dense compliances and
the coupling's factorisations, and the finite-element build of a built-in compliance that is
not in the cache yet.
``check(case)`` refuses a case whose estimate exceeds the memory this machine has free, with a
message that gives the estimate. The numbers are estimates to the factor of two, meant to stop
what cannot fit (a 10^6 x 10^3 grid), not to plan a cluster.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from .config import ConfigError

FIELDS_PER_STEP = 5 * 3
"""Stored fields a step (p, g, h, P_c, d), times 3: the lists, the stacked array, the file's copy."""
FILM_WORK = 80
"""The film solver's arrays per node (coefficients, multigrid levels, linearisation)."""
DENSE_ELASTIC = 5
"""Dense N_fe x N_fe float64 arrays of an elastic run (N_fe the FE grid's nodes,
``solid.deformation.fe_grid``): C_s, C_c, their sum, the spectrum's eigendecomposition and its copy."""
FE_BUILD = {
    # solver: (peak memory [bytes], build [s]) at FE_PEAK_NODES, and their growth exponents
    "cholmod": (2.6e9, 90.0, 1.11, 1.9),    # 73x41: 89 s, 2.59 GB; 145x81: 1,200 s, 11.8 GB
    "superlu": (3.2e9, 480.0, 1.5, 2.2),    # 73x41: 462-490 s, 3.16-3.25 GB
}
"""The FE compliance build of skirt and barrel (docs/performance.md, "Elasticity"), by the
solver ``solid.compliance`` takes (CHOLMOD where scikit-sparse is installed): memory grows as the
factor (a shell's fill, about N^1.1 with CHOLMOD's nested dissection), time as the factor times
the columns (N back-substitutions)."""
FE_PEAK_NODES = 2993


def fe_mesh_nodes(nt, ny, L, layers, extension):
    """Vertices of the two FE shells (skirt and barrel) on an nt x ny surface grid: ``layers``
    elements through each wall, the barrel ``extension`` [m] beyond each skirt edge at the film
    spacing (``solid.compliance.fe_mesh``). The build grows with these, not with the surface."""
    dy = L / max(ny - 1, 1)
    ext = int(math.ceil(extension / dy - 1e-9)) if extension > 0 else 0
    return (layers + 1) * nt * (ny + (ny + 2 * ext))


def _fe_scale(case, nt_fe, ny_fe):
    """The FE build's size relative to the calibration's (73x41 on the default case's 70 mm
    skirt, with the default layers and barrel extension): surface nodes, layers and extension."""
    import dataclasses

    from .case import Compliance

    ref = {f.name: f.metadata["spec"].default for f in dataclasses.fields(Compliance)}
    co = case.compliance
    return (fe_mesh_nodes(nt_fe, ny_fe, case.skirt.length, co.layers, co.liner_extension)
            / fe_mesh_nodes(73, 41, 70e-3, ref["layers"], ref["liner_extension"]))


STEP_SECONDS = {"rigid": 3.7e-3, "elastic": 17e-3}
"""Time per crank step at 777 nodes (docs/performance.md, the engine cycle: the default case's
4 cycles in 43 to 48 s), growing as N^STEP_EXPONENT."""
STEP_EXPONENT = 1.2
CYCLES = 4
"""Cycles a run takes to become periodic (the default case's)."""
BASE_BYTES = 400e6
"""The interpreter, Taichi and the libraries."""


@dataclass(frozen=True)
class Estimate:
    nodes: int
    memory: float            # [bytes]
    seconds: float           # [s], a run to the periodic cycle
    fe_build: bool           # the estimate includes an FE compliance build

    def describe(self) -> str:
        return (f"about {self.memory / 1e9:.2g} GB and {_duration(self.seconds)} for {self.nodes} film nodes"
                + (" (with the FE compliance build)" if self.fe_build else ""))


def _duration(s):
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.3g} h"


def estimate(case) -> Estimate:
    nu = case.numerics
    n = int(nu.grid_theta) * int(nu.grid_axial)
    if nu.domain == "full":
        n = 2 * (int(nu.grid_theta) - 1) * int(nu.grid_axial)
    steps = int(round(720.0 / nu.crank_step))
    mem = BASE_BYTES + FILM_WORK * 8.0 * n
    if case.output.fields:
        mem += FIELDS_PER_STEP * 8.0 * n * steps
    fe = False
    if nu.elastic:
        from .solid.deformation import fe_grid

        co = case.compliance
        nt_fe, ny_fe = fe_grid(case)
        if nu.domain == "full":             # the full shell: the same spacing over twice the arc
            nt_fe = 2 * (nt_fe - 1) + 1
        n_fe = nt_fe * ny_fe
        # an imported matrix is mapped onto the film grid as a dense one
        n_dense = n if "builtin" not in (co.skirt, co.liner) or any(
            s not in ("builtin", "rigid") for s in (co.skirt, co.liner)) else n_fe
        mem += DENSE_ELASTIC * 8.0 * n_dense * n_dense + 8.0 * n * n_fe      # and the spectrum on the film grid
        if "builtin" in (co.skirt, co.liner) and (n > CACHE_CHECK_MAX_NODES or _builds(case)):
            fe = True
            peak, build, e_mem, e_time = FE_BUILD[fe_solver()]
            r = _fe_scale(case, nt_fe, ny_fe)
            mem = max(mem, BASE_BYTES + peak * r ** e_mem)
            fe_seconds = build * r ** e_time
    per_step = STEP_SECONDS["elastic" if nu.elastic else "rigid"] * (n / 777.0) ** STEP_EXPONENT
    return Estimate(n, mem, per_step * steps * CYCLES + (fe_seconds if fe else 0.0), fe)


CACHE_CHECK_MAX_NODES = 200_000
"""Above this many film nodes the estimate counts the FE build without looking in the cache:
finding the cache file lays out the skirt grid, which a check of a grid that cannot fit must
not allocate (a 4097 x 4097 grid is 17 million nodes), and such a grid has no cached model."""


def _builds(case) -> bool:
    """Whether the run would build an FE compliance: none of the case's is in the cache (a
    cached one is read in seconds). A case whose skirt grid cannot be laid out is left to the
    run's own message, and counted as a build."""
    from .film.skirt import SkirtGrid
    from .geometry import GeometryError
    from .solid.deformation import builds_compliance

    try:
        return builds_compliance(case, SkirtGrid.from_case(case))
    except GeometryError:
        return True


def fe_solver() -> str:
    """The solver an FE compliance build will use: "cholmod" where scikit-sparse imports."""
    try:
        import sksparse.cholmod  # noqa: F401
    except ImportError:
        return "superlu"
    return "cholmod"


def available_memory() -> float:
    """Memory free for a new process [bytes]: MemAvailable, or the physical memory."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def check(case) -> Estimate:
    """Refuse (ConfigError) a case whose memory estimate exceeds the free memory; return the estimate."""
    est = estimate(case)
    free = available_memory()
    if est.memory > free:
        nu, co = case.numerics, case.compliance
        fe = ""
        if est.fe_build:
            from .solid.deformation import fe_grid

            nt_fe, ny_fe = fe_grid(case)
            if _fe_scale(case, nt_fe, ny_fe) > 1.5 * nt_fe * ny_fe / FE_PEAK_NODES:
                # the walls' layers or the barrel's extension, not the grid, make the FE model large
                fe = (f" (the FE model of compliance.layers={co.layers} and liner_extension="
                      f"{co.liner_extension * 1e3:g} mm makes most of it: fewer layers or a shorter extension)")
        raise ConfigError(f"numerics.grid_theta x grid_axial = {nu.grid_theta}x{nu.grid_axial}: needs "
                          f"{est.describe()}, more than the {free / 1e9:.3g} GB free here{fe}; use a coarser grid"
                          + (", output.fields = false" if case.output.fields else "")
                          + (" or an exported compliance" if est.fe_build else ""))
    return est

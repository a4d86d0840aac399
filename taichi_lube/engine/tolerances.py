"""The stepper's settings, each with the reason for its value (read at call time).

The user-facing tolerances (``numerics.newton_tol``, ``elastic_tol``, ...) live in the case; these
are the fixed choices of the method. The measurements that chose them are in docs/tuning.md.
"""

ELASTIC_REYNOLDS_FACTOR = 0.001
"""Film solves inside the deformation fixed point run this much tighter than
``numerics.reynolds_tol``: the fixed point's residual cannot fall below the noise the film
solve leaves in p, and a looser film solve leaves it stalled short of its tolerance."""
PREDICTION_FALLBACK = 1.0
"""A step's first coupled solve whose start, the deformation extrapolated in time, would close
the gap or leaves a residual above this share of the clearance tries the last step's
deformation too, and starts from the better: where the contact ends, the extrapolation can be
clearances off and the solve fails. A smaller share tries it at many more steps and costs film
solves: a start with the lower residual is not always the nearer."""
REUSE_DECREASE = 0.5
"""A Jacobian carried over from the last step is kept while its Newton steps cut the residual
by at least this factor; otherwise it is measured afresh."""
JACOBIAN_STEP = 1e-5
"""Forward-difference step of the Newton Jacobian, relative to the clearance: above the film
forces' noise at numerics.reynolds_tol, well inside their linear range."""
MIN_GAP = 1e-3
"""A trial position is admissible while the film stays above this fraction of the clearance."""
ARMIJO = 1e-4
"""Sufficient decrease of the line search: max |R| must fall by this fraction of the step."""
MIN_STEP = 1.0 / 64
"""The line search accepts a step this short even without sufficient decrease."""
GIVE_UP_STEP = 1.0 / 1024
"""A line search that has to cut the step below this fails the crank step."""
BLAS_THREADS = 1
"""BLAS threads while a cycle runs (threadpoolctl): the coupling's dense algebra is small
(n ~ 800), and OpenBLAS's spinning threads slowed each elastic step (tuned on 2 cores)."""
PERIODIC_MAX_RHO = 0.75
"""The periodic extrapolation trusts a cycle-to-cycle contraction up to this (a step of at most
rho/(1 - rho) = 3 times the last cycle's change); slower maps restart plainly."""
PERIODIC_MIN_RHO = -1.0
"""... and down to this: a mode alternating from cycle to cycle, which plain restarts settle
slowly, is damped by a step of rho/(1 - rho) in [-0.5, 0) of the last change, back between the
cycle's start and end."""
START_MAX_NODES = 777
"""``numerics.start_grid = "auto"``: grids above this (the default 37x21) start from the periodic
cycle of a subsampled grid within it."""

CLOSED_FILM = 0.02
"""A smooth skirt's film below this fraction of the clearance (0.7 um at 35 um, about a finished
skirt's roughness) has closed: a step that fails after it is reported as the film's closure."""

"""The film solvers' tolerances and numerical settings, each with the reason for its value.

Everything here is read at call time (``from . import tolerances as T; T.NAME``), so a test or a
benchmark may change a setting for one run. The measurements that chose them are in
docs/tuning.md.
"""

# --------------------------------------------------------------------------- the residual
GROSS_FLOOR = 1e-6
"""Least residual scale, relative to the gross accumulation and transport terms: the net
source can be a cancellation (a film that barely moves, h/dt - h_old/dt), whose round-off a
residual relative to it could never get below (``discretisation.assemble``)."""

# --------------------------------------------------------------------------- single-grid SOR
OMEGA_MAX_CAVITATION = 1.95
"""Cap of the SOR factor under a cavitation model: on fine grids the linear optimum, close to 2,
stalls the cavitating iteration; this cap gives up a little of the linear rate and converges."""
SERIAL_MAX_NODES = 70000
"""Grids up to this many nodes are solved in one single-threaded launch: a launch costs more than
a sweep of a small grid, and on the 2 cores it was tuned on, the parallel red-black sweep was
no faster."""
PARALLEL_MIN_NODES = 16384
"""Smallest grid whose red-black sweeps are split over the threads (a multigrid level or a
parallel SOR solve), and whose host-path kernels (the stencil, the residual field) run on them:
below it, waking the threads costs more than the sweep (on a loaded machine, more than the
stencil's whole launch at 19x11)."""
BLOCKS_PER_THREAD = 8
"""Row blocks a thread of a streamed sweep (``kernels._streamed``) on more than one thread.
Taichi's CPU loop hands its tasks to whichever thread is free: with one block a thread, a
worker that wakes late can find its block taken and the sweep runs on one core: at 512x513
one block a thread gained 1.15 to 2.02x from the second core over four runs, eight a thread
1.76 to 2.00x (docs/tuning.md). The iterates do not depend on the blocks."""
DOWNSTREAM_LINES = 16
"""Lines across the flow in a block of the multigrid's downstream sweep
(``kernels.reynolds_sweep_downstream``): the even blocks run in parallel, then the odd ones, so
no two threads touch neighbouring lines at once and the iterates are the same on any number of
threads. A block has lines enough to share the cache lines it reads with its neighbours."""
LISTED_MAX_NODES = 131072
"""Largest grid whose parallel sweeps (SOR above ``SERIAL_MAX_NODES``, multigrid's finest level)
run on the nodes' listed terms (``kernels.listed_smooth``, 160 bytes a node): at 256x257 they
beat the streamed sweep (84 bytes a node, the terms formed at each update) on 1 and 2 threads;
at 512x513, where they outgrow the cache, the streamed sweep's 2 blocks were faster
(docs/performance.md, the smoother)."""
CHECK_EVERY = 8
"""Sweeps between convergence checks (a check costs about one sweep)."""

# --------------------------------------------------------------------------- multigrid
MULTIGRID_MIN_NODES = 32768
"""``solver="auto"`` takes multigrid from this many nodes (and MIN_LEVELS levels) up, SOR below:
at the crossover of the two in ``benchmarks/bench_reynolds.py``."""
MULTIGRID_MAX_CYCLES = 500
"""Most V-cycles of one solve: far above what a converging solve takes, so only a stalled or
diverging one reaches it."""
MIN_LEVELS = 3
"""Grids with fewer levels than this are left to single-grid SOR by ``solver="auto"``."""
COARSEST_NODES = 64
"""A level with at most this many nodes is solved by SOR in one launch."""
ANISOTROPY = 1.5
"""Cells more than this much longer one way than the other coarsen the finer-spaced axis alone
(a point smoother leaves the weakly coupled direction rough)."""
NU_PRE = 2
NU_POST = 3
"""Smoothing sweeps before and after each coarse-grid correction: V(2,3). The third sweep after
the correction keeps the journal's V-cycles (a reformation upstream of its feed groove, which
the truncated cycles leave to the smoother) at 14 and 15 at 512 and 1024 a side, against 17 and
20 for V(2,2), for the same work in sweeps (157 against 155 fine-sweep equivalents at 512, 168
against 181 at 1024); the cosine film takes 5 cycles instead of 6 for 4% more."""
LINE_SPREAD = 100.0
"""Where the ratio of a node's x to y conductances (each over its spacing squared) varies over
the film's free nodes by more than this factor, the multigrid smooths by lines (``lines.py``):
a uniform anisotropy (a grid's aspect) is semi-coarsening's, a local one (the waviness factor
phi_y falling to 0 where h nears Omega) leaves a point smoother's V-cycles growing with the
grid (80, 141 and 273 at 65, 129 and 257 a side on the skirt's film; 8, 6 and 8 by lines). On
an isotropic film lines cost more than they save (the journal: 12 against 14 V-cycles at 256
a side, in twice the time)."""
OD_ROUGHNESS = 4.0
"""Where neighbouring face conductances differ more than this factor on a level (a step or a
pocket in the film), its corrections are interpolated by the fine operator
(operator-dependent, after Alcouffe, Brandt, Dendy and Painter): bilinear interpolation across
a 1000-fold jump stalled or diverged; on smooth films bilinear is as good and cheaper."""
FMG_CYCLES = 1
"""V-cycles on each coarser level of the full-multigrid start."""

# --------------------------------------------------------------------------- stagnation (solver="auto")
STALL_SWEEPS = 2000
"""SOR sweeps between stagnation checks under solver="auto" (the engine cycle's warm solves take
a few hundred)."""
STALL_CYCLES = 10
"""V-cycles between stagnation checks (about as many as a converging solve takes in all)."""
STALL_RATIO = 0.1
"""The iteration stagnates where the residual falls by less than this factor between checks;
``auto`` then finishes by the smoothing Newton (``newton.py``) from where it got to."""
STEP_RATIO = 1.5
"""A film whose thickness changes by more than this factor between neighbouring nodes has a step
or a pocket: ``auto`` solves it by the smoothing Newton where the grid allows a direct solve.
The engine cycle's converged skirt films stay below it; only a few trial films inside the
elastic coupling exceed it and are solved so."""
LINEAR_DIRECT_MIN_NODES = 2048
"""From this many nodes up to ``MULTIGRID_MIN_NODES``, ``auto`` solves a linear model (full or
half-Sommerfeld, g = 1) from a cold start by one sparse direct solve: on a 64x64 cosine film 16
against 23 ms for SOR, on 128x128 77 against 171 ms (multigrid 121 ms); below it SOR's one
launch is faster (32x32: 2.9 against 4.2 ms), above it multigrid (256x256: 0.24 against 0.40 s).
A warm start stays on the iteration, which then needs few sweeps."""
DIRECT_MAX_NODES = 100_000
"""The largest grid ``auto`` gives to the direct (host) path for a film with steps: its sparse
factorisation grows as N^1.5, and beyond this a step takes too long."""
STRIP_MAX_WIDTH = 3
"""A grid this narrow in one direction is a strip (a 1-D problem): ``auto`` solves it on the host
(the direct solve costs O(n); SOR needs O(n^2) sweeps)."""

# --------------------------------------------------------------------------- smoothing Newton
NEWTON_ACTIVE_SET_STEPS = 300
"""Exact Newton steps without a line search tried before the continuation (a primal-dual
active-set method): a few from a good start, more where the cavity boundary has far to go, as
it moves about a node a step; it stops earlier where it cycles."""
NEWTON_TOL_FACTOR = 0.1
"""The Newton solve stops where every node's balance is below this share of the solve's
tolerance (the kernels' residual, measured after, then meets it with room to spare)."""
NEWTON_MU0 = 0.1
"""First smoothing of max(u, 0), relative to the largest |u| of the start: smooth enough that
Newton's first steps see the whole film, not one node's kink."""
NEWTON_MU_FACTOR = 0.1
"""The smoothing shrinks by this factor after each continuation stage."""
NEWTON_MU_END = 1e-10
"""Below this (relative) smoothing the continuation ends with exact active-set steps."""
NEWTON_STEPS_PER_MU = 8
"""Newton steps at most per continuation stage (the path is followed loosely)."""
NEWTON_MAX_ITER = 50
"""Most exact (mu = 0) Newton steps at the end."""
NEWTON_DRY_PASSES = 5
"""Solves at most while nodes are found running dry (each pass holds the new ones at g = 0)."""
NEWTON_ARMIJO = 1e-4
"""Sufficient decrease of the line search on |E/aP|^2."""
NEWTON_MIN_STEP = 1e-10
"""A line search below this step has stalled."""

# --------------------------------------------------------------------------- linearisation
LINEARISATION_STEP = 1e-6
"""Relative step in h of the flow factors' one-sided differences in the film's linearisation
(``linearise.thickness_jacobian``): they are smooth in h, so the truncation error is about
1e-6, above round-off (1e-10)."""

# --------------------------------------------------------------------------- Barus viscosity
BARUS_CAP = 1.0 - 1e-9
"""The largest alpha q of a film with Barus's viscosity turned back into a pressure
(``FilmProblem.pressure``): q = 1/alpha is the film's infinite pressure, which a trial position
too close for the film reaches; held there, its pressure (about 21/alpha) pushes the Newton
step back instead of failing it."""


SETTLED_FLIPS = 0.0
"""A JFO multigrid's free boundary counts as settled, and its V-cycles turn truncated
(``multigrid._keeps_model``), once a cycle moves at most this share of the nodes between full
film and cavity."""
TRUNCATED_RATE = 0.2
"""A truncated JFO V-cycle that reduces the residual by less than this (and less than the last
cycle that kept the model) turns the solve back to FAS proper: where the cavity's fill fraction
feeds a full film downstream (a reformation), the truncated coarse problems hold the cavity
and leave that coupling to the smoother (a journal with a feed groove: 0.6 to 0.8 a cycle)."""

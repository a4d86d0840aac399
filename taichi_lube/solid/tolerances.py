"""The solid bodies' tolerances and numerical settings, each with the reason for its value
(read at call time, ``T.NAME``); the measurements that chose them are in docs/tuning.md."""

# --------------------------------------------------------------------------- Johnson's contact law
JOHNSON_TOL = 1e-13
"""Relative step at which the per-node Newton-Raphson of eq. 10 stops: round-off level of u."""
JOHNSON_MAX_ITER = 60
"""Most Newton/bisection iterations per node (bisection alone halves the bracket 60 times)."""

# --------------------------------------------------------------------------- the barrel contact
CONTACT_TOL_FACTOR = 0.1
"""The barrel-contact solve runs to this fraction of the coupling's tolerance, so that its
error stays below the skirt-film fixed point's."""
CONTACT_MAX_ITER = 100
"""Most projected Newton iterations of the barrel contact (it converges in a few)."""
ARMIJO = 1e-4
"""Sufficient decrease of the projected Newton's Armijo search."""
MIN_STEP = 1e-10
"""The Armijo search accepts a step this short (the minimum is then reached to round-off)."""

# --------------------------------------------------------------------------- the skirt-film fixed point
STIFFNESS_EXPONENT = 3.0
"""The local preconditioner's film stiffness: p ~ h^-3 near a node (squeeze)."""
PRECONDITIONER_RANK_TOL = 1e-3
"""The coupling's Newton preconditioner in its low-rank form keeps the compliance's eigenpairs
above this share of the largest (``coupling.Preconditioner``): no dense matrix of the grid's size
squared, and about the exact form's film solves in less time; a larger share costs film solves."""
RETRY_RANK_TOL = 1e-5
"""A coupled solve that fails with the low-rank preconditioner is tried again with one keeping
the compliance's eigenpairs down to this share of the largest: the truncation drops the local
response at the contact nodes, on which a solve where the contact starts or ends can turn."""
REBUILD_AFTER = 6
"""Film solves of one coupled solve beyond which its preconditioner is built afresh for the next:
the film has moved on from the one it was linearised at. Fewer, and the builds cost more than
the film solves they save; more, and the solves run on a stale linearisation."""
REFRESH_AFTER = 8
"""Film solves of the Anderson mixing after which, still unconverged, a coupled solve builds its
preconditioner afresh at its current iterate (and drops its secant pairs, measured with the old
one): on the inherited one a contact step's solve converges only linearly. Fewer, and the builds
multiply; more, and the solve runs longer on the stale one. The gain is the cycle's, not every
solve's."""
STALL_WINDOW = 20
"""A coupled solve that fails after at least twice this many film solves is judged stalled or
not from the two halves of its film solves (``coupling._why_unsettled``)."""
STALL_GAIN = 0.1
"""... stalled where the second half's best residual is no better than this share of the
first half's: more film solves would not reach the tolerance, so the error says so rather than
asking for a larger ``numerics.max_elastic``."""
ANDERSON_MEMORY = 5
"""Secant pairs kept by the Anderson mixing."""
RESTART_GROWTH = 10.0
"""A residual this many times the best so far restarts the mixing from the best iterate."""
STAGNATION = 12
"""Film solves of the Anderson mixing without a new best residual before the coupled solve turns
to its monotone descent (the mixing cycles at a kink of the map)."""
DESCENT_MIN_STEP = 1.0 / 1024
"""Shortest step of the monotone descent's halving before it tries the next direction."""
NEWTON_MIN_STEP = 1.0 / 8
"""Shortest step of the descent's Newton directions (a Newton step that fails at 1/8 points the
wrong way: the next direction is tried)."""
NONMONOTONE = 3
"""Newton steps the descent may take in a row without a decrease (the best of its trials) before
the round ends."""
ROUNDS = 4
"""Rounds of mixing then descent a coupled solve may take, each from the best iterate so far."""
ONSET_SHARE = 0.05
"""The descent's second Newton direction leaves out of the contact response the nodes
below this share of the largest contact pressure (the piece of the map where they have left)."""


"""The solid bodies' tolerances and numerical settings, each with the reason for its value
(read at call time, ``T.NAME``)."""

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
above this share of the largest (``coupling.Preconditioner``). On the default case (37x21, 4
cycles) it takes 12.05 film solves a step against the exact form's 11.99, in 29.3 ms against
32.2 ms; at 1e-2, 13.4 solves. It needs no dense matrix of the grid's size squared."""
RETRY_RANK_TOL = 1e-5
"""A coupled solve that fails with the low-rank preconditioner is tried again with one keeping
the compliance's eigenpairs down to this share of the largest (19x11: 154 of 209 against 108
at 1e-3). Where the contact ends on 19x11 at Omega = 12 um (416 deg of the 7th cycle), in a run
with the film's linearisation taken from the balance's terms (the same matrix to 1e-9), the
solve at 1e-3 held its residual near 1e-5 m for 200 film solves and the run failed; at 3e-4
and below, and in the exact form, it converged (128 solves), and with this retry the run
converges (8 cycles). The captured solve (``tests/data/contact_end_19x11_omega12_416deg.npz``)
converges at 1e-3 in 22 solves with the coloured linearisation of before, at 0.1 it stalls, and
its retry converges in 55."""
REBUILD_AFTER = 6
"""Film solves of one coupled solve beyond which its preconditioner is built afresh for the next:
the film has moved on from the one it was linearised at. With the film's linearisation taken
from the balance's terms (1.5 ms instead of 5), 6 pays: on the default case, one periodic cycle,
10.43 film solves a step against 11.27 at 8 and 11.03 at 7, and 5 to 6% less time a step in
units of the cycle's own film solve (alternate runs); at 5, more builds than solves saved."""
REFRESH_AFTER = 8
"""Film solves of the Anderson mixing after which, still unconverged, a coupled solve builds its
preconditioner afresh at its current iterate (and drops its secant pairs, measured with the old
one). A solve inherits the last solve's preconditioner; in the contact steps the first coupled
solve then ran up to 63 film solves on it, converging linearly. On the default case, one periodic
cycle from its periodic state: 9.85 film solves a step against 10.53 without (571 builds against
436; the contact steps 17.7 against 22.0), the same E_c to 1e-4; at 10, 10.14; at 6, 10.23, one
solve running to max_elastic and retried; at 4, 9.08 with 1054 builds. On 19x11 at 4 deg, 14 and
16 um: 15.58 and 14.38 against 17.33 and 15.58. The gain is the cycle's: started with a stale
preconditioner, some captured solves take more film solves with the refresh than without."""
STALL_WINDOW = 20
"""A coupled solve that fails after at least twice this many film solves is judged stalled or
not from the two halves of its film solves (``coupling._why_unsettled``)."""
STALL_GAIN = 0.1
"""... stalled where the second half's best residual is no better than this share of the
first half's: more film solves would not reach the tolerance (the elastic half-Sommerfeld
default at 429 deg: 5e5 tolerances after 200 solves, its trials' contact from 0 to 59 nodes;
where the contact ends on 19x11 at Omega = 12 um, in some runs: residuals held near 1e-5 m)."""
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


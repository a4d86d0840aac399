"""The film's Taichi kernels, driven by thin Python in ``solvers.py`` and ``multigrid.py``.

Reynolds / cavitation: the terms of the balance are ``balance.py``'s Taichi node functions, inlined
here; this module holds the sweeps, the residuals, the stencil the host paths assemble from and
the multigrid transfers.

A kernel takes the discretisation as one ``discretisation.Film`` argument pack (float64,
C-ordered arrays; ``fixed`` int32), the edges (``px``, ``py``: 1 periodic) and the cavitation
``mode``, compiled in where the sweeps are hot; ``p`` and ``g`` are updated in place.
"""

from typing import NamedTuple

from .. import runtime  # noqa: F401  (sets Taichi's environment before the import below)
from .balance import (F64_1D, F64_2D, F64_3D, I32_1D, I32_2D, INFLOW, MODE_JFO, MODE_LINEAR,
                             OUTFLOW, SOURCE, STATE, ZERO, Film, axis_neighbours_ti, couette_face_ti,
                             node_cell_ti)
from .balance import local_solution_ti as _local_solution
from .balance import node_terms_ti as _node_terms

import taichi as ti  # noqa: E402


class Serial(NamedTuple):
    """How ``reynolds_solve_serial`` runs (compiled in): a residual check every ``check_every``
    sweeps."""

    check_every: int


class Sweeps(NamedTuple):
    """What one ``reynolds_smooth`` launch does (compiled in): ``n`` sweeps, then the signed
    residual field if ``residual``; ``stream``: the streamed sweep (CPU), else a parallel loop
    per colour (GPU)."""

    n: int
    residual: bool
    stream: bool


@ti.func
def _update(F: ti.template(), i, j, px, py, mode, omega):
    R0, aP, bP = _node_terms(F, i, j, px, py, True, STATE)
    _relax(F, i, j, R0, aP, bP, mode, omega)


@ti.func
def _relax(F: ti.template(), i, j, R0, aP, bP, mode, omega):
    """Node (i, j) moved toward its local solution from its terms (R0, aP, bP) (``_relaxed``)."""
    p_new, g_new = _relaxed(R0, aP, bP, F.p[i, j], F.g[i, j], mode, omega, F.p_cav)
    F.p[i, j] = p_new
    if mode != MODE_LINEAR:
        F.g[i, j] = g_new


@ti.func
def _relaxed(R0, aP, bP, p_old, g_old, mode, omega, p_cav):
    """A node's (p, g) moved from (p_old, g_old) toward its local solution from its terms (R0,
    aP, bP): over-relaxed in the full film, set where it cavitates or is held at p_cav."""
    p_loc, g_loc = _local_solution(R0, aP, bP, p_old, g_old, mode, p_cav)
    p_new = p_old + omega * (p_loc - p_old)
    g_new = g_old
    if mode != MODE_LINEAR:
        if g_loc < 1.0 or p_loc <= p_cav:
            # cavitated (JFO) or held at p_cav (projection): no over-relaxation of the switch
            p_new = p_loc
            g_new = g_loc
        else:
            p_new = ti.max(p_new, p_cav)
            g_new = 1.0
    return p_new, g_new


@ti.func
def _red_black(F: ti.template(), mx, my, px, py, mode, omega):
    """One red-black sweep of the first mx x my nodes, each colour a parallel loop (inlined at
    a kernel's top level)."""
    for colour in ti.static(range(2)):
        for i, jj in ti.ndrange(mx, (my + 1) // 2):
            j = 2 * jj + (i + colour) % 2
            if j < my and F.fixed[i, j] == 0:
                _update(F, i, j, px, py, mode, omega)


_RUN = 32
"""Nodes of one colour the streamed sweep relaxes into local buffers before it stores them
(``_interior_run``). Taichi does not tell LLVM that the arrays do not overlap the kernel's argument
buffer, so after every store to p or g a loop reloads each array's address and stride from it;
with the run's stores kept in the function's own memory until the run ends, they are loaded once
a run. A colour's nodes do not read each other (red-black), so the iterates are the same."""


@ti.func
def _row(F: ti.template(), i, colour, px, py, mode, omega):
    """The nodes of one colour ((i + j) % 2 == colour) of row i, in order along j (serial):
    off the edges in runs (``_interior_run``), the edge nodes one at a time."""
    nx = F.p.shape[0]
    ny = F.p.shape[1]
    j0 = (i + colour) % 2
    if 0 < i < nx - 1 and ny > 2:
        if j0 == 0 and F.fixed[i, 0] == 0:
            _update(F, i, 0, px, py, mode, omega)
        j1 = 2 if j0 == 0 else 1                # the colour's first node off the edge
        n = (ny - j1) // 2                       # its nodes in 1 .. ny - 2
        for c in range((n + _RUN - 1) // _RUN):
            _interior_run(F, i, j1 + 2 * c * _RUN, ti.min(_RUN, n - c * _RUN), px, py, mode, omega)
        if j1 + 2 * n == ny - 1 and F.fixed[i, ny - 1] == 0:
            _update(F, i, ny - 1, px, py, mode, omega)
    else:
        for jj in range((ny - j0 + 1) // 2):
            j = j0 + 2 * jj
            if F.fixed[i, j] == 0:
                _update(F, i, j, px, py, mode, omega)


@ti.func
def _interior_run(F: ti.template(), i, j_first, m, px, py, mode, omega):
    """``m`` (at most ``_RUN``) nodes of one colour of row i off the edges, from j_first every
    other node: their terms formed knowing every neighbour is one step away, and chosen rather
    than branched on where the node is fixed, so the loop has no loads behind branches."""
    bp = ti.Vector([0.0] * _RUN)
    bg = ti.Vector([0.0] * _RUN)
    for t in range(m):
        j = j_first + 2 * t
        p_old = F.p[i, j]
        g_old = F.g[i, j]
        R0, aP, bP = _node_terms(F, i, j, px, py, True, STATE, True)
        p_new, g_new = _relaxed(R0, aP, bP, p_old, g_old, mode, omega, F.p_cav)
        free = F.fixed[i, j] == 0
        bp[t] = ti.select(free, p_new, p_old)
        bg[t] = ti.select(free, g_new, g_old)
    for t in range(m):
        F.p[i, j_first + 2 * t] = bp[t]
        if mode != MODE_LINEAR:
            F.g[i, j_first + 2 * t] = bg[t]


_TASK = 512
"""Iterations of a Taichi CPU parallel range-for that one thread takes at a time."""


@ti.func
def _rows_of(c, n_chunk, nx):
    return c * nx // n_chunk, (c + 1) * nx // n_chunk


@ti.func
def _streamed(F: ti.template(), n_chunk, px, py, mode, omega):
    """One red-black sweep streamed through memory once, the rows cut into ``n_chunk`` blocks
    (at most one a row) run in parallel (inlined at a kernel's top level).

    A block of rows [a, b) marches: red row i, then black row i - 1, while row i - 1's data is
    still in cache, so each array is read from memory once per sweep instead of once per
    colour. The black rows at a block's ends need the red rows of the blocks beside it, so
    they wait for a second pass. Every red node still sees only old black values and every
    black node only new red ones: the iterates of the two-pass sweep, bit for bit (with the
    runtime's IEEE arithmetic: under fast math each inlined copy may sum in its own order).
    Needs a consistent colouring (no periodic axis with an odd node count).
    """
    nx = F.p.shape[0]
    # Taichi's CPU range-for hands each thread at least 512 iterations (block_dim is for
    # GPUs), so a loop over a few blocks would run on one thread: one block per 512 iterations.
    for q in range(n_chunk * _TASK):
        if q % _TASK != 0:
            continue
        a, b = _rows_of(q // _TASK, n_chunk, nx)
        for i in range(a, b):
            _row(F, i, 0, px, py, mode, omega)
            if i - 1 > a:
                _row(F, i - 1, 1, px, py, mode, omega)
    for q in range(2 * n_chunk * _TASK):
        if q % _TASK != 0:
            continue
        k = q // _TASK
        a, b = _rows_of(k // 2, n_chunk, nx)
        i = a if k % 2 == 0 else b - 1
        if k % 2 == 0 or b - 1 > a:
            _row(F, i, 1, px, py, mode, omega)


@ti.kernel
def reynolds_sweep(F: Film, px: ti.template(), py: ti.template(), mode: ti.template(), omega: ti.f64):
    """One parallel red-black sweep.

    On a periodic axis with an odd node count the last column (row) would meet its own
    colour across the wrap: it is left out here and updated by ``reynolds_sweep_leftover``.
    """
    nx = F.p.shape[0]
    ny = F.p.shape[1]
    mx = nx - 1 if (px == 1 and nx % 2 == 1) else nx
    my = ny - 1 if (py == 1 and ny % 2 == 1) else ny
    _red_black(F, mx, my, px, py, mode, omega)


@ti.kernel
def reynolds_sweep_leftover(F: Film, px: ti.template(), py: ti.template(), mode: ti.template(), omega: ti.f64):
    """Serial update of the last column/row that ``reynolds_sweep`` leaves out."""
    nx = F.p.shape[0]
    ny = F.p.shape[1]
    odd_x = px == 1 and nx % 2 == 1
    odd_y = py == 1 and ny % 2 == 1
    ti.loop_config(serialize=True)
    for k in range(nx + ny):
        i = nx - 1
        j = k
        ok = odd_x and k < ny
        if k >= ny:
            i = k - ny
            j = ny - 1
            ok = odd_y and i < (nx - 1 if odd_x else nx)
        if ok and F.fixed[i, j] == 0:
            _update(F, i, j, px, py, mode, omega)


@ti.kernel
def reynolds_sweep_downstream(F: Film, px: ti.template(), py: ti.template(), mode: ti.template(), omega: ti.f64,
                              axis: ti.template(), forward: ti.i32, lines: ti.i32, task: ti.template()):
    """One Gauss-Seidel sweep in the order of the Couette flow, each line across the flow
    marched downstream along ``axis`` (0: x, 1: y; ``forward``: toward +). The fill fraction of
    a cavitated zone is carried by the flow alone, so one such sweep carries it the zone's
    whole length, where a red-black sweep moves it two nodes. The lines go in blocks of
    ``lines`` (``_downstream_block``), one block each ``task`` iterations of the parallel loop
    (``multigrid._downstream_lines``: on the CPU ``DOWNSTREAM_LINES`` and ``_TASK``, on a GPU one
    and one): the even blocks in parallel, then the odd ones, so no two threads touch
    neighbouring lines at once (lines run side by side read each other mid-update, and the
    iterates changed with the thread count); on a periodic line axis with an odd number of
    blocks the last one, which borders block 0, runs after both."""
    n_line = F.p.shape[1] if ti.static(axis == 0) else F.p.shape[0]
    blocks = (n_line + lines - 1) // lines
    lone = 0
    if ti.static((py if axis == 0 else px) == 1):
        if blocks > 1 and blocks % 2 == 1:
            lone = 1
    # Taichi's CPU range-for gives a thread at least _TASK iterations: one block each _TASK
    for colour in ti.static(range(2)):
        for q in range((blocks - lone - colour + 1) // 2 * task):
            if q % task == 0:
                _downstream_block(F, px, py, mode, omega, axis, forward, lines, 2 * (q // task) + colour)
    for _once in range(lone):
        _downstream_block(F, px, py, mode, omega, axis, forward, lines, blocks - 1)


@ti.func
def _downstream_block(F: ti.template(), px, py, mode, omega, axis: ti.template(), forward, lines, b):
    """Block ``b`` of ``reynolds_sweep_downstream``: its lines in turn, each marched downstream."""
    n_line = F.p.shape[1] if ti.static(axis == 0) else F.p.shape[0]
    n_march = F.p.shape[0] if ti.static(axis == 0) else F.p.shape[1]
    for line in range(b * lines, ti.min((b + 1) * lines, n_line)):
        for s in range(n_march):
            k = s if forward == 1 else n_march - 1 - s
            i = k if ti.static(axis == 0) else line
            j = line if ti.static(axis == 0) else k
            if F.fixed[i, j] == 0:
                _update(F, i, j, px, py, mode, omega)


@ti.func
def _residual_at(F: ti.template(), i, j, px, py, mode):
    """|residual| [m/s] of free node (i, j): aP (p_loc - p) + bP (g_loc - g), which equals
    R(p, g) where the local complementarity solution is interior and measures the violation
    otherwise (|R| itself under the linear model)."""
    R0, aP, bP = _node_terms(F, i, j, px, py, True, STATE)
    return _residual_of(F, i, j, R0, aP, bP, mode)


@ti.func
def _residual_of(F: ti.template(), i, j, R0, aP, bP, mode):
    """``_residual_at`` from the node's terms (R0, aP, bP)."""
    r = 0.0
    if mode == MODE_LINEAR:
        r = ti.abs(R0 - aP * F.p[i, j] - bP * F.g[i, j])
    else:
        p_loc, g_loc = _local_solution(R0, aP, bP, F.p[i, j], F.g[i, j], mode, F.p_cav)
        r = ti.abs(aP * (p_loc - F.p[i, j]) + bP * (g_loc - F.g[i, j]))
    return r


@ti.func
def _residual_max(F: ti.template(), px, py, mode):
    """(max |residual| [m/s], non-finite count) over free nodes (``_residual_at``).
    Parallel where inlined at a kernel's top level, serial inside a loop."""
    rmax = 0.0
    nbad = 0.0
    for i, j in ti.ndrange(F.p.shape[0], F.p.shape[1]):
        if F.fixed[i, j] == 0:
            r = _residual_at(F, i, j, px, py, mode)
            if r == r and r < 1e300:
                ti.atomic_max(rmax, r)
            else:
                nbad += 1.0
    return rmax, nbad


@ti.kernel
def reynolds_residual(F: Film, px: ti.template(), py: ti.template(), mode: ti.template()) -> ti.types.vector(2, ti.f64):
    """Parallel residual: (max |residual| [m/s], count of non-finite nodes)."""
    rmax, nbad = _residual_max(F, px, py, mode)
    return ti.Vector([rmax, nbad])


@ti.kernel
def residual_magnitude(F: Film, px: ti.i32, py: ti.i32, mode: ti.i32, r: F64_2D, serial: ti.template()):
    """|residual| [m/s] at each free node, 0 on fixed ones (``_residual_at``): the host paths'
    residual, the kernels' definition (``serial`` as in ``fill_stencil``)."""
    ti.loop_config(serialize=serial)
    for i, j in ti.ndrange(F.p.shape[0], F.p.shape[1]):
        v = 0.0
        if F.fixed[i, j] == 0:
            v = _residual_at(F, i, j, px, py, mode)
        r[i, j] = v


@ti.func
def _scale(F: ti.template(), px, py, gross_floor):
    """The residual's scale [m/s] (``discretisation.Discretisation.scale``, the same terms read
    in place of its stencil): the largest |R| of a free node in the source state (p = 0, g = 1
    on the free nodes), floored at ``gross_floor`` times the largest gross term |bP| + |rc|;
    1e-300 where both vanish. Serial where inlined in a loop."""
    net = 0.0
    gross = 0.0
    for i, j in ti.ndrange(F.p.shape[0], F.p.shape[1]):
        if F.fixed[i, j] == 0:
            R0, aP, bP = _node_terms(F, i, j, px, py, True, SOURCE)
            rc, _a, _b = _node_terms(F, i, j, px, py, True, ZERO)
            ti.atomic_max(net, ti.abs(R0 - bP))
            ti.atomic_max(gross, ti.abs(bP) + ti.abs(rc))
    scale = ti.max(net, gross_floor * gross)
    if not scale > 0.0:
        scale = 1e-300
    return scale


@ti.kernel
def residual_scale(F: Film, px: ti.template(), py: ti.template(), gross_floor: ti.f64) -> ti.f64:
    """The residual's scale [m/s] (``_scale``) in a parallel loop: the parallel iterations'
    stopping test, without the host stencil ``Discretisation.scale`` assembles (at 1024x1024
    a tenth of a second on one thread)."""
    return _scale(F, px, py, gross_floor)


@ti.kernel
def reynolds_solve_serial(F: Film, px: ti.template(), py: ti.template(), mode: ti.template(), omega: ti.f64,
                          tol_abs: ti.f64, tol_rel: ti.f64, gross_floor: ti.f64, max_sweeps: ti.i32,
                          serial: ti.template(), S: F64_2D, nb: I32_2D) -> ti.types.vector(4, ti.f64):
    """A whole solve in one launch, single-threaded: for small grids, where launch costs
    dominate. On axes of even length (or bounded), the same red-black order (and so the same
    iterates) as ``reynolds_sweep``; on a periodic axis of odd length nodes of one colour meet
    across the wrap and go in their listed order. It sweeps the node terms of the host
    stencil (``_stencil_terms``), laid out once per launch for the free nodes alone, red then
    black, in ``S`` (nx ny, 11) with each node's neighbours (ie, iw, jn, js) and itself (i, j) in
    ``nb`` (nx ny, 6): a sweep then reads each node's terms instead of
    forming them from its faces (neighbours, Couette carriers, products) at every update, and
    skips the fixed nodes. The edges (``px``, ``py``) and the cavitation model (``mode``) are
    compiled in. It stops where max |residual| [m/s] <= ``tol_abs`` or, with ``tol_rel`` > 0,
    ``tol_rel`` times the residual's scale, which it then finds itself (``_scale``: the engine
    cycle's solves need no host stencil to be assembled for it), or after ``max_sweeps``
    (checked every ``serial.check_every``); scalars, not a struct, which would cost a tenth of a
    19x11 solve to build and pass.

    Returns (sweeps done, max |residual| [m/s], non-finite count, the scale [m/s], 1 without
    ``tol_rel``).
    """
    scale = 1.0
    tol = tol_abs
    if tol_rel > 0.0:
        scale = _scale(F, px, py, gross_floor)
        tol = ti.max(tol_abs, tol_rel * scale)
    n_red = 0
    n = 0
    ti.loop_config(serialize=True)
    for _once in range(1):
        n_red, n = _lay_out(F, px, py, S, nb)
    it = 0
    rmax = 1e300
    nbad = 0.0
    first = 1
    while first == 1 or (rmax > tol and nbad == 0.0 and it < max_sweeps):
        if first == 0:
            for _s in range(serial.check_every):
                for k in range(n):
                    R0, aP, bP = _listed_terms(F, S, nb, k)
                    _relax(F, nb[k, 4], nb[k, 5], R0, aP, bP, mode, omega)
            it += serial.check_every
        first = 0
        rmax = 0.0
        nbad = 0.0
        for k in range(n):
            R0, aP, bP = _listed_terms(F, S, nb, k)
            r = _residual_of(F, nb[k, 4], nb[k, 5], R0, aP, bP, mode)
            if r == r and r < 1e300:
                rmax = ti.max(rmax, r)
            else:
                nbad += 1.0
    return ti.Vector([ti.cast(it, ti.f64), rmax, nbad, scale])


@ti.func
def _lay_out(F: ti.template(), px, py, S: ti.template(), nb: ti.template()):
    """The free nodes' terms (``_stencil_terms``) into S and their neighbours (ie, iw, jn, js)
    and selves (i, j) into nb, red then black, row by row (serial: inline it inside a loop);
    returns (red nodes, all nodes) listed."""
    nx = F.p.shape[0]
    ny = F.p.shape[1]
    n = 0
    n_red = 0
    for colour in range(2):
        if colour == 1:
            n_red = n
        for i in range(nx):
            for jj in range((ny + 1) // 2):
                j = 2 * jj + (i + colour) % 2
                if j < ny and F.fixed[i, j] == 0:
                    iw, ie, js, jn, inv_wx, inv_wy = node_cell_ti(F, i, j, px, py)
                    v = _stencil_terms(F.kx[i, j], F.kx[i + 1, j], F.ky[i, j], F.ky[i, j + 1], F.hx[i + 1, j],
                                       F.hx[i, j], F.hy[i, j + 1], F.hy[i, j], F.sq[i, j], F.s0[i, j], inv_wx, inv_wy,
                                       F.inv_dx, F.inv_dy, px == 1 or i < nx - 1, px == 1 or i > 0,
                                       py == 1 or j < ny - 1, py == 1 or j > 0, F.g_in)
                    for q in ti.static(range(11)):
                        S[n, q] = v[q]
                    nb[n, 0] = ie
                    nb[n, 1] = iw
                    nb[n, 2] = jn
                    nb[n, 3] = js
                    nb[n, 4] = i
                    nb[n, 5] = j
                    n += 1
    return n_red, n


@ti.func
def _listed_terms(F: ti.template(), S: ti.template(), nb: ti.template(), k):
    """(R0, aP, bP) of the k-th listed node of ``reynolds_solve_serial`` from its stencil: the host
    balance's R0 = sum aX p_X - sum cX g_X + rc (``discretisation.balance``)."""
    ie = nb[k, 0]
    iw = nb[k, 1]
    jn = nb[k, 2]
    js = nb[k, 3]
    i = nb[k, 4]
    j = nb[k, 5]
    R0 = (S[k, 0] * F.p[ie, j] + S[k, 1] * F.p[iw, j] + S[k, 2] * F.p[i, jn] + S[k, 3] * F.p[i, js]
          - S[k, 5] * F.g[ie, j] - S[k, 6] * F.g[iw, j] - S[k, 7] * F.g[i, jn] - S[k, 8] * F.g[i, js] + S[k, 10])
    return R0, S[k, 4], S[k, 9]


@ti.kernel
def list_terms(F: Film, px: ti.template(), py: ti.template(), S: F64_2D, nb: I32_2D) -> ti.types.vector(2, ti.i32):
    """The free nodes' terms as ``reynolds_solve_serial`` lays them out (``_lay_out``), once per
    solve, for ``listed_smooth``: returns (red nodes, all nodes) listed."""
    n_red = 0
    n = 0
    ti.loop_config(serialize=True)
    for _once in range(1):
        n_red, n = _lay_out(F, px, py, S, nb)
    return ti.Vector([n_red, n])


@ti.kernel
def listed_smooth(F: Film, mode: ti.template(), omega: ti.f64, S: F64_2D, nb: I32_2D, n_red: ti.i32, n: ti.i32,
                  sweeps: ti.template()):
    """``sweeps`` red-black sweeps on the terms ``list_terms`` laid out, each colour a parallel
    loop over its listed nodes: the iterates of ``reynolds_solve_serial`` bit for bit (the same
    terms in the same red-black order), at its cost per update on every core. For grids whose
    periodic axes have even node counts (a consistent colouring)."""
    for _s in ti.static(range(sweeps)):
        for k in range(n_red):
            R0, aP, bP = _listed_terms(F, S, nb, k)
            _relax(F, nb[k, 4], nb[k, 5], R0, aP, bP, mode, omega)
        for k in range(n_red, n):
            R0, aP, bP = _listed_terms(F, S, nb, k)
            _relax(F, nb[k, 4], nb[k, 5], R0, aP, bP, mode, omega)


# --------------------------------------------------------------------------- multigrid
# Grid transfers of the FAS multigrid (multigrid.py). A coarse node (I, J) sits on the fine
# node (I*(1+cx), J*(1+cy)); cx, cy = 1 where that axis is coarsened, 0 where it is kept.
# Off a non-periodic edge the transfers mirror (the edge is a symmetry line or fixed, where
# the values do not matter); a periodic axis wraps.


@ti.func
def _wrap(i, n, periodic):
    k = i
    if periodic == 1:
        k = (i + n) % n
    else:
        if k < 0:
            k = -k
        if k >= n:
            k = 2 * (n - 1) - k
    return k


@ti.func
def _coarse_pair(i, nc, periodic, c):
    """The coarse nodes either side of fine node i (the same one twice on a coarse node)."""
    i0 = i
    i1 = i
    if c == 1:
        i0 = i // 2
        i1 = i0 + i % 2
        if periodic == 1:
            i1 = i1 % nc
    return i0, i1


@ti.kernel
def reynolds_residual_field(F: Film, px: ti.template(), py: ti.template(), mode: ti.template(), r: F64_2D):
    """Signed residual [m/s] at each free node (0 on fixed ones): aP (p_loc - p) + bP (g_loc - g),
    the balance R(p, g) wherever the node's local complementarity solution is interior."""
    for i, j in ti.ndrange(F.p.shape[0], F.p.shape[1]):
        r[i, j] = _signed_residual(F, i, j, px, py, mode)


@ti.func
def _signed_residual(F: ti.template(), i, j, px, py, mode):
    v = 0.0
    if F.fixed[i, j] == 0:
        R0, aP, bP = _node_terms(F, i, j, px, py, True, STATE)
        p_loc, g_loc = _local_solution(R0, aP, bP, F.p[i, j], F.g[i, j], mode, F.p_cav)
        v = aP * (p_loc - F.p[i, j]) + bP * (g_loc - F.g[i, j])
    return v


@ti.kernel
def reynolds_smooth(F: Film, px: ti.template(), py: ti.template(), mode: ti.template(), omega: ti.f64,
                    r: F64_2D, sweeps: ti.template(), n_chunk: ti.i32):
    """``sweeps.n`` red-black sweeps in one launch (launches cost more than a coarse level's
    sweep), then, if ``sweeps.residual``, the signed residual field into r. For grids whose
    periodic axes have even node counts (every multigrid level that is smoothed this way).
    ``sweeps.stream``: the streamed sweep in ``n_chunk`` blocks of rows (CPU); else a parallel
    loop per colour (GPU)."""
    nx = F.p.shape[0]
    ny = F.p.shape[1]
    for _s in ti.static(range(sweeps.n)):
        if ti.static(sweeps.stream):
            _streamed(F, n_chunk, px, py, mode, omega)
        else:
            _red_black(F, nx, ny, px, py, mode, omega)
    if ti.static(sweeps.residual):
        for i, j in ti.ndrange(nx, ny):
            r[i, j] = _signed_residual(F, i, j, px, py, mode)


@ti.func
def _blocked(p: ti.template(), g: ti.template(), fm: ti.template(), i, j, mode, p_cav):
    """A fine node the coarse correction leaves alone: fixed (or frozen, ``fm``), or at the
    cavitation limit (not full film) under a cavitation model."""
    out = fm[i, j] != 0
    if mode != MODE_LINEAR and (g[i, j] < 1.0 or p[i, j] <= p_cav):
        out = True
    return out


@ti.func
def _inject(C: ti.template(), fine: ti.template(), I, J, i0, j0, mode):
    """Coarse node (I, J) from fine node (i0, j0): p and g (and their copies), and whether the
    coarse problem holds it (fixed there, or its fine node blocked)."""
    C.p[I, J] = fine.pf[i0, j0]
    fine.pc0[I, J] = fine.pf[i0, j0]
    C.g[I, J] = fine.gf[i0, j0]
    fine.gc0[I, J] = fine.gf[i0, j0]
    held = C.fixed[I, J]
    if _blocked(fine.pf, fine.gf, fine.fm, i0, j0, mode, C.p_cav):
        held = 1
    fine.mask[I, J] = held


Restriction = ti.types.argpack(r=F64_2D, pf=F64_2D, gf=F64_2D, fm=I32_2D, pc0=F64_2D, gc0=F64_2D, mask=I32_2D,
                               s0c=F64_2D)
"""The fine level's side of a restriction (beside the coarse level's ``Film``): its residual
field r, its p and g, the nodes it holds (fm); and the coarse arrays the restriction writes
(the copies pc0, gc0 of the injected state, the coarse mask and FAS source s0c)."""


@ti.func
def _restricted_source(C: ti.template(), fine: ti.template(), I, J, s, px, py):
    """The FAS source of coarse node (I, J): the restricted fine residual ``s`` less the coarse
    balance at the injected state, without a source."""
    R0, aP, bP = _node_terms(C, I, J, px, py, False, STATE)
    return s - (R0 - aP * C.p[I, J] - bP * C.g[I, J])


@ti.kernel
def fas_restrict(C: Film, fine: Restriction, mode: ti.i32, px: ti.i32, py: ti.i32, cx: ti.i32, cy: ti.i32):
    """One launch from a fine level to the next coarser one ``C`` (its ``Film`` of the cycle's
    finest role: own fixed nodes):

    mask <- the coarse nodes held (fixed, or with a blocked fine node among the fine nodes
    they stand for: see ``_blocked``; the coarse problem is linear on the rest);
    pc, gc (and the copy pc0) <- injection of p, g; then on the coarse nodes not held the
    FAS source s0c <- FW(r) - Rc(pc, gc), with Rc the coarse balance without a source and FW
    full weighting of the fine residual r.
    """
    nxf, nyf = fine.pf.shape[0], fine.pf.shape[1]
    for I, J in ti.ndrange(C.p.shape[0], C.p.shape[1]):
        _inject(C, fine, I, J, I * (1 + cx), J * (1 + cy), mode)
    for I, J in ti.ndrange(C.p.shape[0], C.p.shape[1]):
        v = 0.0
        if fine.mask[I, J] == 0:
            i0 = I * (1 + cx)
            j0 = J * (1 + cy)
            acc = 0.0
            for a in ti.static(range(-1, 2)):
                for b in ti.static(range(-1, 2)):
                    wa = 1.0 if a == 0 else 0.0
                    wb = 1.0 if b == 0 else 0.0
                    if cx == 1:
                        wa = 0.5 if a == 0 else 0.25
                    if cy == 1:
                        wb = 0.5 if b == 0 else 0.25
                    if wa * wb > 0.0:
                        acc += wa * wb * fine.r[_wrap(i0 + a, nxf, px), _wrap(j0 + b, nyf, py)]
            v = _restricted_source(C, fine, I, J, acc, px, py)
        fine.s0c[I, J] = v


@ti.func
def _share(a, b):
    """a/(a + b), or 1/2 where both vanish."""
    out = 0.5
    if a + b > 0.0:
        out = a / (a + b)
    return out


@ti.func
def _along_x(q: ti.template(), q0: ti.template(), kx: ti.template(), i, j, J, px, cx):
    """The change q - q0 at fine (i, j) on the coarse row J: between two coarse columns, weighted
    by the fine node's x-face conductances (flux continuity: operator-dependent interpolation)."""
    I0, I1 = _coarse_pair(i, q.shape[0], px, cx)
    a = _share(kx[i, j], kx[i + 1, j])
    if I0 == I1:
        a = 1.0
    return a * (q[I0, J] - q0[I0, J]) + (1.0 - a) * (q[I1, J] - q0[I1, J])


@ti.func
def _along_y(q: ti.template(), q0: ti.template(), ky: ti.template(), i, j, I, py, cy):
    J0, J1 = _coarse_pair(j, q.shape[1], py, cy)
    a = _share(ky[i, j], ky[i, j + 1])
    if J0 == J1:
        a = 1.0
    return a * (q[I, J0] - q0[I, J0]) + (1.0 - a) * (q[I, J1] - q0[I, J1])


@ti.func
def _od_change(q: ti.template(), q0: ti.template(), kx: ti.template(), ky: ti.template(), i, j, px, py,
               cx, cy):
    """The coarse change q - q0 interpolated to fine node (i, j) by the fine operator's face
    conductances (Alcouffe-Brandt-Dendy-Painter): exact for a node between two coarse ones in
    a 1-D flux balance, so coefficients that jump across a face do not spoil the correction;
    a node between four coarse ones takes its four neighbours' values weighted the same way."""
    nx, ny = kx.shape[0] - 1, ky.shape[1] - 1
    on_x = cx == 0 or i % 2 == 0
    on_y = cy == 0 or j % 2 == 0
    v = 0.0
    if on_y:
        v = _along_x(q, q0, kx, i, j, j // (1 + cy), px, cx)
    elif on_x:
        v = _along_y(q, q0, ky, i, j, i // (1 + cx), py, cy)
    else:
        I0, I1 = _coarse_pair(i, q.shape[0], px, cx)
        J0, J1 = _coarse_pair(j, q.shape[1], py, cy)
        iw, ie = (i - 1 + nx) % nx, (i + 1) % nx
        js, jn = (j - 1 + ny) % ny, (j + 1) % ny
        kw, ke, ks, kn = kx[i, j], kx[i + 1, j], ky[i, j], ky[i, j + 1]
        s = kw + ke + ks + kn
        v = 0.25 * (_along_y(q, q0, ky, iw, j, I0, py, cy) + _along_y(q, q0, ky, ie, j, I1, py, cy)
                    + _along_x(q, q0, kx, i, js, J0, px, cx) + _along_x(q, q0, kx, i, jn, J1, px, cx))
        if s > 0.0:
            v = (kw * _along_y(q, q0, ky, iw, j, I0, py, cy) + ke * _along_y(q, q0, ky, ie, j, I1, py, cy)
                 + ks * _along_x(q, q0, kx, i, js, J0, px, cx) + kn * _along_x(q, q0, kx, i, jn, J1, px, cx)) / s
    return v


@ti.kernel
def fas_correct(p: F64_2D, g: F64_2D, pc: F64_2D, gc: F64_2D, pc0: F64_2D, gc0: F64_2D,
                fm: I32_2D, px: ti.i32, py: ti.i32, cx: ti.i32, cy: ti.i32, mode: ti.i32,
                p_cav: ti.f64, coarse_mode: ti.i32, kx: F64_2D, ky: F64_2D, od: ti.i32):
    """Add the coarse correction to the fine nodes that are not blocked (``_blocked``, under
    ``mode``): p where the film is full, interpolated by the fine operator (``_od_change``,
    ``kx``, ``ky`` the fine level's conductances) where ``od``, else bilinearly; g where it is cavitated, when the coarse
    problem is JFO itself (``coarse_mode``), bilinearly; projected on p >= p_cav, 0 <= g <= 1."""
    ncx, ncy = pc.shape[0], pc.shape[1]
    for i, j in ti.ndrange(p.shape[0], p.shape[1]):
        I0, I1 = _coarse_pair(i, ncx, px, cx)
        J0, J1 = _coarse_pair(j, ncy, py, cy)
        if not _blocked(p, g, fm, i, j, mode, p_cav):
            ep = 0.0
            if od == 1:
                ep = _od_change(pc, pc0, kx, ky, i, j, px, py, cx, cy)
            else:
                ep = 0.25 * (pc[I0, J0] - pc0[I0, J0] + pc[I1, J0] - pc0[I1, J0]
                             + pc[I0, J1] - pc0[I0, J1] + pc[I1, J1] - pc0[I1, J1])
            v = p[i, j] + ep
            if mode != MODE_LINEAR:
                v = ti.max(v, p_cav)
            p[i, j] = v
        elif coarse_mode == MODE_JFO and fm[i, j] == 0 and g[i, j] < 1.0:
            eg = 0.25 * (gc[I0, J0] - gc0[I0, J0] + gc[I1, J0] - gc0[I1, J0]
                         + gc[I0, J1] - gc0[I0, J1] + gc[I1, J1] - gc0[I1, J1])
            g[i, j] = ti.min(ti.max(g[i, j] + eg, 0.0), 1.0)


@ti.kernel
def fmg_interpolate(p: F64_2D, g: F64_2D, pc: F64_2D, gc: F64_2D, fixed: I32_2D, px: ti.i32,
                    py: ti.i32, cx: ti.i32, cy: ti.i32, mode: ti.i32, p_cav: ti.f64):
    """Start a finer level from the coarser one's solution: bilinear p and g on free nodes,
    projected (p >= p_cav, 0 <= g <= 1, g = 1 where the film is full)."""
    ncx, ncy = pc.shape[0], pc.shape[1]
    for i, j in ti.ndrange(p.shape[0], p.shape[1]):
        if fixed[i, j] == 0:
            I0, I1 = _coarse_pair(i, ncx, px, cx)
            J0, J1 = _coarse_pair(j, ncy, py, cy)
            _fmg_set(p, g, i, j, 0.25 * (pc[I0, J0] + pc[I1, J0] + pc[I0, J1] + pc[I1, J1]),
                     0.25 * (gc[I0, J0] + gc[I1, J0] + gc[I0, J1] + gc[I1, J1]), mode, p_cav)


@ti.func
def _fmg_set(p: ti.template(), g: ti.template(), i, j, v, w, mode, p_cav):
    """Set a fine node from the interpolated coarse solution (v, w), projected: p >= p_cav,
    0 <= g <= 1, g = 1 where the film is full."""
    if mode != MODE_LINEAR:
        v = ti.max(v, p_cav)
    if mode != MODE_JFO or v > p_cav:
        w = 1.0
    p[i, j] = v
    g[i, j] = ti.min(ti.max(w, 0.0), 1.0)


# Transfers between levels that do not nest (an axis whose node count does not halve): per axis,
# the fine node each coarse node is injected from (jx), each fine node's coarse neighbours and
# interpolation weight (lo, hi, w), and up to four restriction weights per coarse node
# (multigrid.AxisMap); a tensor product of the two axes' maps.


Maps = ti.types.argpack(jx=I32_1D, jy=I32_1D, rxi=I32_2D, rxw=F64_2D, ryi=I32_2D, ryw=F64_2D, xlo=I32_1D,
                       xhi=I32_1D, xw=F64_1D, ylo=I32_1D, yhi=I32_1D, yw=F64_1D)
"""The transfers of two levels that do not nest, per axis (``multigrid.AxisMap``): injection
nodes (jx, jy), restriction nodes and weights (rxi, rxw; ryi, ryw), interpolation neighbours
and weights (xlo, xhi, xw; ylo, yhi, yw)."""


@ti.kernel
def fas_restrict_mapped(C: Film, fine: Restriction, maps: Maps, mode: ti.i32, px: ti.i32, py: ti.i32):
    """``fas_restrict`` through the axes' maps: injection from the nodes (jx, jy), the residual
    restricted by the maps' weights."""
    for I, J in ti.ndrange(C.p.shape[0], C.p.shape[1]):
        _inject(C, fine, I, J, maps.jx[I], maps.jy[J], mode)
    for I, J in ti.ndrange(C.p.shape[0], C.p.shape[1]):
        v = 0.0
        if fine.mask[I, J] == 0:
            acc = 0.0
            for a in ti.static(range(4)):
                for b in ti.static(range(4)):
                    w = maps.rxw[I, a] * maps.ryw[J, b]
                    if w > 0.0:
                        acc += w * fine.r[maps.rxi[I, a], maps.ryi[J, b]]
            v = _restricted_source(C, fine, I, J, acc, px, py)
        fine.s0c[I, J] = v


@ti.func
def _bilinear(q: ti.template(), q0: ti.template(), I0, I1, J0, J1, wx, wy):
    """The change q - q0 of a coarse field, interpolated at the fine node."""
    return ((1.0 - wx) * (1.0 - wy) * (q[I0, J0] - q0[I0, J0]) + wx * (1.0 - wy) * (q[I1, J0] - q0[I1, J0])
            + (1.0 - wx) * wy * (q[I0, J1] - q0[I0, J1]) + wx * wy * (q[I1, J1] - q0[I1, J1]))


@ti.kernel
def fas_correct_mapped(p: F64_2D, g: F64_2D, pc: F64_2D, gc: F64_2D, pc0: F64_2D, gc0: F64_2D, fm: I32_2D,
                       maps: Maps, mode: ti.i32, p_cav: ti.f64, coarse_mode: ti.i32):
    """``fas_correct`` through the axes' maps (linear interpolation of the correction)."""
    for i, j in ti.ndrange(p.shape[0], p.shape[1]):
        I0, I1, wx = maps.xlo[i], maps.xhi[i], maps.xw[i]
        J0, J1, wy = maps.ylo[j], maps.yhi[j], maps.yw[j]
        if not _blocked(p, g, fm, i, j, mode, p_cav):
            v = p[i, j] + _bilinear(pc, pc0, I0, I1, J0, J1, wx, wy)
            if mode != MODE_LINEAR:
                v = ti.max(v, p_cav)
            p[i, j] = v
        elif coarse_mode == MODE_JFO and fm[i, j] == 0 and g[i, j] < 1.0:
            g[i, j] = ti.min(ti.max(g[i, j] + _bilinear(gc, gc0, I0, I1, J0, J1, wx, wy), 0.0), 1.0)


@ti.kernel
def fmg_interpolate_mapped(p: F64_2D, g: F64_2D, pc: F64_2D, gc: F64_2D, fixed: I32_2D, maps: Maps, mode: ti.i32,
                           p_cav: ti.f64):
    """``fmg_interpolate`` through the axes' maps."""
    for i, j in ti.ndrange(p.shape[0], p.shape[1]):
        if fixed[i, j] == 0:
            I0, I1, wx = maps.xlo[i], maps.xhi[i], maps.xw[i]
            J0, J1, wy = maps.ylo[j], maps.yhi[j], maps.yw[j]
            v = ((1.0 - wx) * (1.0 - wy) * pc[I0, J0] + wx * (1.0 - wy) * pc[I1, J0]
                 + (1.0 - wx) * wy * pc[I0, J1] + wx * wy * pc[I1, J1])
            w = ((1.0 - wx) * (1.0 - wy) * gc[I0, J0] + wx * (1.0 - wy) * gc[I1, J0]
                 + (1.0 - wx) * wy * gc[I0, J1] + wx * wy * gc[I1, J1])
            _fmg_set(p, g, i, j, v, w, mode, p_cav)


# --------------------------------------------------------------------------- the host paths' stencil
# The direct solver, the Newton path and the linearisation assemble the balance from the same
# per-node functions the sweeps use: these kernels lay them out as arrays.

STENCIL_TERMS = ("aE", "aW", "aN", "aS", "aP", "cE", "cW", "cN", "cS", "bP", "rc")
"""The stencil's planes of ``fill_stencil``'s array, in order (``discretisation.Stencil``'s fields)."""
STENCIL_INPUTS = ("kx", "hx", "ky", "hy", "sq", "s0")
"""The coefficients' planes of ``fill_stencil``'s array, before the stencil's."""
_KX, _HX, _KY, _HY, _SQ, _S0 = range(6)
_AE, _AW, _AN, _AS, _AP, _CE, _CW, _CN, _CS, _BP, _RC = range(6, 17)


@ti.func
def _stencil_terms(kw, ke, ks, kn, he, hw, hn, hs, sq, s0, inv_wx, inv_wy, inv_dx, inv_dy, in_e, in_w, in_n, in_s,
                   g_in):
    """One node's stencil, in ``STENCIL_TERMS``' order (aE, aW, aN, aS, aP, cE, cW, cN, cS, bP,
    rc), from its faces' conductances k and Couette coefficients h (E, W: the high and low x
    faces; N, S: y), its control-volume widths (``node_cell_ti``) and whether each face has a
    neighbour (``in_``): aX = inv_w/d k, aP their sum as ``node_terms_ti`` forms it, and each
    face's Couette term (``couette_face_ti``), f times the carried g: the node's own (bP -= f),
    the neighbour's (its c = -f) or g_in (rc += f g_in)."""
    sx = inv_wx * inv_dx
    sy = inv_wy * inv_dy
    bP = sq
    rc = s0
    c = ti.Vector([0.0, 0.0, 0.0, 0.0])
    h = (he, hw, hn, hs)
    inner = (in_e, in_w, in_n, in_s)
    for q in ti.static(range(4)):
        kind, f = couette_face_ti(h[q], q % 2 == 0, inner[q], inv_wx if q < 2 else inv_wy)
        if kind == OUTFLOW:
            bP -= f
        elif kind == INFLOW:
            c[q] = -f
        else:
            rc += f * g_in
    return ti.Vector([sx * ke, sx * kw, sy * kn, sy * ks, sx * (ke + kw) + sy * (kn + ks), c[0], c[1], c[2], c[3],
                      bP, rc])


@ti.kernel
def fill_stencil(A: F64_3D, nb: I32_2D, px: ti.i32, py: ti.i32, inv_dx: ti.f64, inv_dy: ti.f64, g_in: ti.f64,
                 serial: ti.template()):
    """Every node's terms of the balance (``_stencil_terms``: the sweeps' definition, as
    ``node_cell_ti`` and ``node_terms_ti`` form it): the coefficients aX of the neighbours' p, aP,
    the Couette coefficients cX of the neighbours' g, bP and rc (module docstring of
    ``discretisation.py``); the neighbours iw, ie, js, jn into the rows of nb. ``A`` (17, nx+1,
    ny+1) holds the coefficients (``STENCIL_INPUTS``, each in its own shape from the corner) and
    receives the stencil (``STENCIL_TERMS``, (nx, ny) each): one array rather than seventeen,
    since a launch costs about 20 us per array and this one is made at every solve. ``serial``:
    one thread (a small grid, where waking the threads costs more than the loop;
    ``workspace.Workspace.serial``)."""
    nx, ny = A.shape[1] - 1, A.shape[2] - 1
    ti.loop_config(serialize=serial)
    for i, j in ti.ndrange(nx, ny):
        nb_w, nb_e, inv_wx = axis_neighbours_ti(i, nx, px, inv_dx)
        nb_s, nb_n, inv_wy = axis_neighbours_ti(j, ny, py, inv_dy)
        if j == 0:
            nb[0, i] = nb_w
            nb[1, i] = nb_e
        if i == 0:
            nb[2, j] = nb_s
            nb[3, j] = nb_n
        v = _stencil_terms(A[_KX, i, j], A[_KX, i + 1, j], A[_KY, i, j], A[_KY, i, j + 1], A[_HX, i + 1, j],
                           A[_HX, i, j], A[_HY, i, j + 1], A[_HY, i, j], A[_SQ, i, j], A[_S0, i, j], inv_wx, inv_wy,
                           inv_dx, inv_dy, px == 1 or i < nx - 1, px == 1 or i > 0, py == 1 or j < ny - 1,
                           py == 1 or j > 0, g_in)
        for q in ti.static(range(11)):
            A[_AE + q, i, j] = v[q]


@ti.func
def _carried(F: ti.template(), kind, own, nb):
    """The fill fraction a face carries: the node's own, the neighbour's, or g_in."""
    v = F.g_in
    if kind == OUTFLOW:
        v = own
    elif kind == INFLOW:
        v = nb
    return v


@ti.kernel
def face_sensitivities(F: Film, px: ti.i32, py: ti.i32, dk: F64_3D, dh: F64_3D, serial: ti.template()):
    """dR/d(face coefficient) of every node at (p, g), faces in the order W, E, S, N: R is
    linear in the face conductances k (aX = inv_w/d k) and Couette coefficients h (f = -+inv_w
    h times the carried g, ``couette_face_ti``), so dR/dk = inv_w/d (p_X - p) and
    dR/dh = (f/h) g_carried, with the carriers of the solution's flow (``serial`` as in
    ``fill_stencil``)."""
    nx, ny = F.p.shape[0], F.p.shape[1]
    ti.loop_config(serialize=serial)
    for i, j in ti.ndrange(nx, ny):
        iw, ie, js, jn, inv_wx, inv_wy = node_cell_ti(F, i, j, px, py)
        sx = inv_wx * F.inv_dx
        sy = inv_wy * F.inv_dy
        pp, gg = F.p[i, j], F.g[i, j]
        dk[i, j, 0] = sx * (F.p[iw, j] - pp)
        dk[i, j, 1] = sx * (F.p[ie, j] - pp)
        dk[i, j, 2] = sy * (F.p[i, js] - pp)
        dk[i, j, 3] = sy * (F.p[i, jn] - pp)
        kind, _f = couette_face_ti(F.hx[i, j], False, px == 1 or i > 0, inv_wx)
        dh[i, j, 0] = inv_wx * _carried(F, kind, gg, F.g[iw, j])
        kind, _f = couette_face_ti(F.hx[i + 1, j], True, px == 1 or i < nx - 1, inv_wx)
        dh[i, j, 1] = -inv_wx * _carried(F, kind, gg, F.g[ie, j])
        kind, _f = couette_face_ti(F.hy[i, j], False, py == 1 or j > 0, inv_wy)
        dh[i, j, 2] = inv_wy * _carried(F, kind, gg, F.g[i, js])
        kind, _f = couette_face_ti(F.hy[i, j + 1], True, py == 1 or j < ny - 1, inv_wy)
        dh[i, j, 3] = -inv_wy * _carried(F, kind, gg, F.g[i, jn])

"""The film's Taichi kernels, driven by thin Python in ``solvers.py`` and ``multigrid.py``.

Reynolds / cavitation: the terms of the balance are ``discretisation.py``'s Taichi forms, inlined
here; this module holds the sweeps, the residuals and the multigrid transfers.

Arrays (float64, C-ordered; ``fixed`` int32), their layout and the balance ``R0 - aP p - bP g``
are those of ``discretisation.py``; ``p`` and ``g`` are updated in place.
"""


from .. import runtime  # noqa: F401  (sets Taichi's environment before the import below)
from .discretisation import MODE_JFO, MODE_LINEAR
from .discretisation import local_solution_ti as _local_solution
from .discretisation import node_terms_ti as _node_terms

import taichi as ti  # noqa: E402

F64_1D = ti.types.ndarray(dtype=ti.f64, ndim=1)
F64_2D = ti.types.ndarray(dtype=ti.f64, ndim=2)
I32_1D = ti.types.ndarray(dtype=ti.i32, ndim=1)
I32_2D = ti.types.ndarray(dtype=ti.i32, ndim=2)


@ti.func
def _update(i, j, p: ti.template(), g: ti.template(), kx: ti.template(), ky: ti.template(),
            hx: ti.template(), hy: ti.template(), sq: ti.template(), s0: ti.template(),
            inv_dx, inv_dy, px, py, g_in, mode, omega, p_cav):
    R0, aP, bP = _node_terms(i, j, p, g, kx, ky, hx, hy, sq, s0, inv_dx, inv_dy, px, py, g_in)
    p_loc, g_loc = _local_solution(R0, aP, bP, p[i, j], g[i, j], mode, p_cav)
    if mode == MODE_LINEAR:
        p[i, j] = p[i, j] + omega * (p_loc - p[i, j])
    elif g_loc < 1.0 or p_loc <= p_cav:
        # cavitated (JFO) or held at p_cav (projection): no over-relaxation of the switch
        p[i, j] = p_loc
        g[i, j] = g_loc
    else:
        p[i, j] = ti.max(p[i, j] + omega * (p_loc - p[i, j]), p_cav)
        g[i, j] = 1.0


@ti.func
def _red_black(mx, my, p: ti.template(), g: ti.template(), kx: ti.template(), ky: ti.template(),
               hx: ti.template(), hy: ti.template(), sq: ti.template(), s0: ti.template(),
               fixed: ti.template(), inv_dx, inv_dy, px, py, g_in, mode, omega, p_cav):
    """One red-black sweep of the first mx x my nodes, each colour a parallel loop (inlined at
    a kernel's top level)."""
    for colour in ti.static(range(2)):
        for i, jj in ti.ndrange(mx, (my + 1) // 2):
            j = 2 * jj + (i + colour) % 2
            if j < my and fixed[i, j] == 0:
                _update(i, j, p, g, kx, ky, hx, hy, sq, s0, inv_dx, inv_dy, px, py, g_in,
                        mode, omega, p_cav)


@ti.func
def _row(i, colour, p: ti.template(), g: ti.template(), kx: ti.template(), ky: ti.template(),
         hx: ti.template(), hy: ti.template(), sq: ti.template(), s0: ti.template(),
         fixed: ti.template(), inv_dx, inv_dy, px, py, g_in, mode, omega, p_cav):
    """The nodes of one colour ((i + j) % 2 == colour) of row i, in order along j (serial)."""
    ny = p.shape[1]
    j0 = (i + colour) % 2
    for jj in range((ny - j0 + 1) // 2):
        j = j0 + 2 * jj
        if fixed[i, j] == 0:
            _update(i, j, p, g, kx, ky, hx, hy, sq, s0, inv_dx, inv_dy, px, py, g_in,
                    mode, omega, p_cav)


_TASK = 512
"""Iterations of a Taichi CPU parallel range-for that one thread takes at a time."""


@ti.func
def _rows_of(c, n_chunk, nx):
    return c * nx // n_chunk, (c + 1) * nx // n_chunk


@ti.func
def _streamed(n_chunk, p: ti.template(), g: ti.template(), kx: ti.template(), ky: ti.template(),
              hx: ti.template(), hy: ti.template(), sq: ti.template(), s0: ti.template(),
              fixed: ti.template(), inv_dx, inv_dy, px, py, g_in, mode, omega, p_cav):
    """One red-black sweep streamed through memory once, the rows cut into ``n_chunk`` blocks
    run in parallel (inlined at a kernel's top level).

    A block of rows [a, b) marches: red row i, then black row i - 1, while row i - 1's data is
    still in cache, so each array is read from memory once per sweep instead of once per
    colour. The black rows at a block's ends need the red rows of the blocks beside it, so
    they wait for a second pass. Every red node still sees only old black values and every
    black node only new red ones: the iterates of the two-pass sweep, bit for bit. Needs a
    consistent colouring (no periodic axis with an odd node count).
    """
    nx = p.shape[0]
    # Taichi's CPU range-for hands each thread at least 512 iterations (block_dim is for
    # GPUs), so a loop over a few blocks would run on one thread: one block per 512 iterations.
    for q in range(n_chunk * _TASK):
        if q % _TASK != 0:
            continue
        a, b = _rows_of(q // _TASK, n_chunk, nx)
        for i in range(a, b):
            _row(i, 0, p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy, px, py, g_in,
                 mode, omega, p_cav)
            if i - 1 > a:
                _row(i - 1, 1, p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy, px, py,
                     g_in, mode, omega, p_cav)
    for q in range(2 * n_chunk * _TASK):
        if q % _TASK != 0:
            continue
        k = q // _TASK
        a, b = _rows_of(k // 2, n_chunk, nx)
        i = a if k % 2 == 0 else b - 1
        if k % 2 == 0 or b - 1 > a:
            _row(i, 1, p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy, px, py, g_in,
                 mode, omega, p_cav)


@ti.kernel
def reynolds_sweep(p: F64_2D, g: F64_2D, kx: F64_2D, ky: F64_2D, hx: F64_2D, hy: F64_2D,
                   sq: F64_2D, s0: F64_2D, fixed: I32_2D, inv_dx: ti.f64, inv_dy: ti.f64,
                   px: ti.template(), py: ti.template(), g_in: ti.f64, mode: ti.template(), omega: ti.f64,
                   p_cav: ti.f64):
    """One parallel red-black sweep.

    On a periodic axis with an odd node count the last column (row) would meet its own
    colour across the wrap: it is left out here and updated by ``reynolds_sweep_leftover``.
    """
    nx = p.shape[0]
    ny = p.shape[1]
    mx = nx - 1 if (px == 1 and nx % 2 == 1) else nx
    my = ny - 1 if (py == 1 and ny % 2 == 1) else ny
    _red_black(mx, my, p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy, px, py, g_in, mode,
               omega, p_cav)


@ti.kernel
def reynolds_sweep_leftover(p: F64_2D, g: F64_2D, kx: F64_2D, ky: F64_2D, hx: F64_2D,
                            hy: F64_2D, sq: F64_2D, s0: F64_2D, fixed: I32_2D, inv_dx: ti.f64,
                            inv_dy: ti.f64, px: ti.template(), py: ti.template(), g_in: ti.f64,
                            mode: ti.template(), omega: ti.f64, p_cav: ti.f64):
    """Serial update of the last column/row that ``reynolds_sweep`` leaves out."""
    nx = p.shape[0]
    ny = p.shape[1]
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
        if ok and fixed[i, j] == 0:
            _update(i, j, p, g, kx, ky, hx, hy, sq, s0, inv_dx, inv_dy, px, py, g_in,
                    mode, omega, p_cav)


@ti.kernel
def reynolds_sweep_downstream(p: F64_2D, g: F64_2D, kx: F64_2D, ky: F64_2D, hx: F64_2D,
                              hy: F64_2D, sq: F64_2D, s0: F64_2D, fixed: I32_2D, inv_dx: ti.f64,
                              inv_dy: ti.f64, px: ti.template(), py: ti.template(), g_in: ti.f64,
                              mode: ti.template(), omega: ti.f64, p_cav: ti.f64, axis: ti.i32,
                              forward: ti.i32):
    """One Gauss-Seidel sweep in the order of the Couette flow: lines across the flow in
    parallel, each marched downstream along ``axis`` (0: x, 1: y; ``forward``: toward +).
    The fill fraction of a cavitated zone is carried by the flow alone, so one such sweep
    carries it the zone's whole length, where a red-black sweep moves it two nodes."""
    nx = p.shape[0]
    ny = p.shape[1]
    n_line = ny if axis == 0 else nx
    n_march = nx if axis == 0 else ny
    for line in range(n_line):
        for s in range(n_march):
            k = s if forward == 1 else n_march - 1 - s
            i = k if axis == 0 else line
            j = line if axis == 0 else k
            if fixed[i, j] == 0:
                _update(i, j, p, g, kx, ky, hx, hy, sq, s0, inv_dx, inv_dy, px, py, g_in,
                        mode, omega, p_cav)


@ti.func
def _residual_max(p: ti.template(), g: ti.template(), kx: ti.template(), ky: ti.template(),
                  hx: ti.template(), hy: ti.template(), sq: ti.template(), s0: ti.template(),
                  fixed: ti.template(), inv_dx, inv_dy, px, py, g_in, mode, p_cav):
    """(max |residual| [m/s], non-finite count) over free nodes.

    The residual of a node is aP (p_loc - p) + bP (g_loc - g), which equals R(p, g) where
    the local complementarity solution is interior and measures the violation otherwise.
    Parallel where inlined at a kernel's top level, serial inside a loop.
    """
    rmax = 0.0
    nbad = 0.0
    for i, j in ti.ndrange(p.shape[0], p.shape[1]):
        if fixed[i, j] == 0:
            R0, aP, bP = _node_terms(i, j, p, g, kx, ky, hx, hy, sq, s0, inv_dx, inv_dy,
                                     px, py, g_in)
            r = 0.0
            if mode == MODE_LINEAR:
                r = ti.abs(R0 - aP * p[i, j] - bP * g[i, j])
            else:
                p_loc, g_loc = _local_solution(R0, aP, bP, p[i, j], g[i, j], mode, p_cav)
                r = ti.abs(aP * (p_loc - p[i, j]) + bP * (g_loc - g[i, j]))
            if r == r and r < 1e300:
                ti.atomic_max(rmax, r)
            else:
                nbad += 1.0
    return rmax, nbad


@ti.kernel
def reynolds_residual(p: F64_2D, g: F64_2D, kx: F64_2D, ky: F64_2D, hx: F64_2D, hy: F64_2D,
                      sq: F64_2D, s0: F64_2D, fixed: I32_2D, inv_dx: ti.f64, inv_dy: ti.f64,
                      px: ti.template(), py: ti.template(), g_in: ti.f64, mode: ti.template(),
                      p_cav: ti.f64) -> ti.types.vector(2, ti.f64):
    """Parallel residual: (max |residual| [m/s], count of non-finite nodes)."""
    rmax, nbad = _residual_max(p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy, px, py,
                               g_in, mode, p_cav)
    return ti.Vector([rmax, nbad])


@ti.kernel
def reynolds_solve_serial(p: F64_2D, g: F64_2D, kx: F64_2D, ky: F64_2D, hx: F64_2D,
                          hy: F64_2D, sq: F64_2D, s0: F64_2D, fixed: I32_2D, inv_dx: ti.f64,
                          inv_dy: ti.f64, px: ti.template(), py: ti.template(), g_in: ti.f64,
                          mode: ti.template(), omega: ti.f64, p_cav: ti.f64, tol_abs: ti.f64,
                          max_sweeps: ti.i32, check_every: ti.i32,
                          streamed: ti.template()) -> ti.types.vector(3, ti.f64):
    """A whole solve in one launch, single-threaded: for small grids, where launch costs
    dominate. The same red-black order (and so the same iterates) as ``reynolds_sweep``.
    The edges (``px``, ``py``) and the cavitation model (``mode``) are compiled in (one kernel
    per combination), which takes their branches out of the node update: 13 to 60% more node
    updates per second on this CPU.

    Returns (sweeps done, max |residual| [m/s], non-finite count).
    """
    nx = p.shape[0]
    ny = p.shape[1]
    it = 0
    rmax = 1e300
    nbad = 0.0
    first = 1
    while first == 1 or (rmax > tol_abs and nbad == 0.0 and it < max_sweeps):
        if first == 0:
            for _s in range(check_every):
                if ti.static(streamed):
                    _streamed(1, p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy, px, py,
                              g_in, mode, omega, p_cav)
                else:
                    for colour in range(2):
                        for i in range(nx):
                            for jj in range((ny + 1) // 2):
                                j = 2 * jj + (i + colour) % 2
                                if j < ny and fixed[i, j] == 0:
                                    _update(i, j, p, g, kx, ky, hx, hy, sq, s0, inv_dx, inv_dy,
                                            px, py, g_in, mode, omega, p_cav)
            it += check_every
        first = 0
        rmax, nbad = _residual_max(p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy, px,
                                   py, g_in, mode, p_cav)
    return ti.Vector([ti.cast(it, ti.f64), rmax, nbad])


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
def reynolds_residual_field(p: F64_2D, g: F64_2D, kx: F64_2D, ky: F64_2D, hx: F64_2D, hy: F64_2D,
                            sq: F64_2D, s0: F64_2D, fixed: I32_2D, inv_dx: ti.f64, inv_dy: ti.f64,
                            px: ti.template(), py: ti.template(), g_in: ti.f64, mode: ti.template(), p_cav: ti.f64,
                            r: F64_2D):
    """Signed residual [m/s] at each free node (0 on fixed ones): aP (p_loc - p) + bP (g_loc - g),
    the balance R(p, g) wherever the node's local complementarity solution is interior."""
    for i, j in ti.ndrange(p.shape[0], p.shape[1]):
        r[i, j] = _signed_residual(i, j, p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy, px,
                                   py, g_in, mode, p_cav)


@ti.func
def _signed_residual(i, j, p: ti.template(), g: ti.template(), kx: ti.template(), ky: ti.template(),
                     hx: ti.template(), hy: ti.template(), sq: ti.template(), s0: ti.template(),
                     fixed: ti.template(), inv_dx, inv_dy, px, py, g_in, mode, p_cav):
    v = 0.0
    if fixed[i, j] == 0:
        R0, aP, bP = _node_terms(i, j, p, g, kx, ky, hx, hy, sq, s0, inv_dx, inv_dy, px, py, g_in)
        p_loc, g_loc = _local_solution(R0, aP, bP, p[i, j], g[i, j], mode, p_cav)
        v = aP * (p_loc - p[i, j]) + bP * (g_loc - g[i, j])
    return v


@ti.kernel
def reynolds_smooth(p: F64_2D, g: F64_2D, kx: F64_2D, ky: F64_2D, hx: F64_2D, hy: F64_2D,
                    sq: F64_2D, s0: F64_2D, fixed: I32_2D, inv_dx: ti.f64, inv_dy: ti.f64,
                    px: ti.template(), py: ti.template(), g_in: ti.f64, mode: ti.template(), omega: ti.f64,
                    p_cav: ti.f64, r: F64_2D, n: ti.template(), residual: ti.template(),
                    n_chunk: ti.i32, stream: ti.template()):
    """``n`` red-black sweeps in one launch (launches cost more than a coarse level's sweep),
    then, if ``residual``, the signed residual field into r. For grids whose periodic axes have
    even node counts (every multigrid level that is smoothed this way). ``stream``: the
    streamed sweep in ``n_chunk`` blocks of rows (CPU); else a parallel loop per colour (GPU)."""
    nx = p.shape[0]
    ny = p.shape[1]
    for _s in ti.static(range(n)):
        if ti.static(stream):
            _streamed(n_chunk, p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy, px, py, g_in,
                      mode, omega, p_cav)
        else:
            _red_black(nx, ny, p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy, px, py,
                       g_in, mode, omega, p_cav)
    if ti.static(residual):
        for i, j in ti.ndrange(nx, ny):
            r[i, j] = _signed_residual(i, j, p, g, kx, ky, hx, hy, sq, s0, fixed, inv_dx, inv_dy,
                                       px, py, g_in, mode, p_cav)


@ti.func
def _blocked(p: ti.template(), g: ti.template(), fm: ti.template(), i, j, mode, p_cav):
    """A fine node the coarse correction leaves alone: fixed (or frozen, ``fm``), or at the
    cavitation limit (not full film) under a cavitation model."""
    out = fm[i, j] != 0
    if mode != MODE_LINEAR and (g[i, j] < 1.0 or p[i, j] <= p_cav):
        out = True
    return out


@ti.func
def _inject(p: ti.template(), g: ti.template(), fm: ti.template(), fixed: ti.template(), pc: ti.template(),
            gc: ti.template(), pc0: ti.template(), gc0: ti.template(), mask: ti.template(), I, J, i0, j0, mode,
            p_cav):
    """Coarse node (I, J) from fine node (i0, j0): p and g (and their copies), and whether the
    coarse problem holds it (fixed there, or its fine node blocked)."""
    pc[I, J] = p[i0, j0]
    pc0[I, J] = p[i0, j0]
    gc[I, J] = g[i0, j0]
    gc0[I, J] = g[i0, j0]
    held = fixed[I, J]
    if _blocked(p, g, fm, i0, j0, mode, p_cav):
        held = 1
    mask[I, J] = held


@ti.kernel
def fas_restrict(r: F64_2D, p: F64_2D, g: F64_2D, fm: I32_2D, mode: ti.i32, p_cav: ti.f64,
                 pc: F64_2D, gc: F64_2D, pc0: F64_2D, gc0: F64_2D, kx: F64_2D, ky: F64_2D, hx: F64_2D,
                 hy: F64_2D, sq: F64_2D, zero: F64_2D, fixed: I32_2D, mask: I32_2D, s0c: F64_2D,
                 inv_dx: ti.f64, inv_dy: ti.f64, px: ti.i32, py: ti.i32, cx: ti.i32, cy: ti.i32,
                 g_in: ti.f64):
    """One launch from a fine level to the next coarser one (coefficients ``kx``... coarse):

    mask <- the coarse nodes held (fixed, or with a blocked fine node among the fine nodes
    they stand for: see ``_blocked``; the coarse problem is linear on the rest);
    pc, gc (and the copy pc0) <- injection of p, g; then on the coarse nodes not held the
    FAS source s0c <- FW(r) - Rc(pc, gc), with Rc the coarse balance without a source
    (``zero``) and FW full weighting of the fine residual r.
    """
    nxf, nyf = p.shape[0], p.shape[1]
    for I, J in ti.ndrange(pc.shape[0], pc.shape[1]):
        _inject(p, g, fm, fixed, pc, gc, pc0, gc0, mask, I, J, I * (1 + cx), J * (1 + cy), mode, p_cav)
    for I, J in ti.ndrange(pc.shape[0], pc.shape[1]):
        v = 0.0
        if mask[I, J] == 0:
            R0, aP, bP = _node_terms(I, J, pc, gc, kx, ky, hx, hy, sq, zero, inv_dx, inv_dy, px,
                                     py, g_in)
            i0 = I * (1 + cx)
            j0 = J * (1 + cy)
            s = 0.0
            for a in ti.static(range(-1, 2)):
                for b in ti.static(range(-1, 2)):
                    wa = 1.0 if a == 0 else 0.0
                    wb = 1.0 if b == 0 else 0.0
                    if cx == 1:
                        wa = 0.5 if a == 0 else 0.25
                    if cy == 1:
                        wb = 0.5 if b == 0 else 0.25
                    if wa * wb > 0.0:
                        s += wa * wb * r[_wrap(i0 + a, nxf, px), _wrap(j0 + b, nyf, py)]
            v = s - (R0 - aP * pc[I, J] - bP * gc[I, J])
        s0c[I, J] = v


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


@ti.kernel
def fas_restrict_mapped(r: F64_2D, p: F64_2D, g: F64_2D, fm: I32_2D, mode: ti.i32, p_cav: ti.f64,
                        pc: F64_2D, gc: F64_2D, pc0: F64_2D, gc0: F64_2D, kx: F64_2D, ky: F64_2D, hx: F64_2D,
                        hy: F64_2D, sq: F64_2D, zero: F64_2D, fixed: I32_2D, mask: I32_2D, s0c: F64_2D,
                        inv_dx: ti.f64, inv_dy: ti.f64, px: ti.i32, py: ti.i32, g_in: ti.f64,
                        jx: I32_1D, jy: I32_1D, rxi: I32_2D, rxw: F64_2D, ryi: I32_2D, ryw: F64_2D):
    """``fas_restrict`` through the axes' maps: injection from the nodes (jx, jy), the residual
    restricted by the maps' weights."""
    for I, J in ti.ndrange(pc.shape[0], pc.shape[1]):
        _inject(p, g, fm, fixed, pc, gc, pc0, gc0, mask, I, J, jx[I], jy[J], mode, p_cav)
    for I, J in ti.ndrange(pc.shape[0], pc.shape[1]):
        v = 0.0
        if mask[I, J] == 0:
            R0, aP, bP = _node_terms(I, J, pc, gc, kx, ky, hx, hy, sq, zero, inv_dx, inv_dy, px,
                                     py, g_in)
            s = 0.0
            for a in ti.static(range(4)):
                for b in ti.static(range(4)):
                    w = rxw[I, a] * ryw[J, b]
                    if w > 0.0:
                        s += w * r[rxi[I, a], ryi[J, b]]
            v = s - (R0 - aP * pc[I, J] - bP * gc[I, J])
        s0c[I, J] = v


@ti.func
def _bilinear(q: ti.template(), q0: ti.template(), I0, I1, J0, J1, wx, wy):
    """The change q - q0 of a coarse field, interpolated at the fine node."""
    return ((1.0 - wx) * (1.0 - wy) * (q[I0, J0] - q0[I0, J0]) + wx * (1.0 - wy) * (q[I1, J0] - q0[I1, J0])
            + (1.0 - wx) * wy * (q[I0, J1] - q0[I0, J1]) + wx * wy * (q[I1, J1] - q0[I1, J1]))


@ti.kernel
def fas_correct_mapped(p: F64_2D, g: F64_2D, pc: F64_2D, gc: F64_2D, pc0: F64_2D, gc0: F64_2D,
                       fm: I32_2D, mode: ti.i32, p_cav: ti.f64, coarse_mode: ti.i32, xlo: I32_1D, xhi: I32_1D,
                       xw: F64_1D, ylo: I32_1D, yhi: I32_1D, yw: F64_1D):
    """``fas_correct`` through the axes' maps (linear interpolation of the correction)."""
    for i, j in ti.ndrange(p.shape[0], p.shape[1]):
        I0, I1, wx = xlo[i], xhi[i], xw[i]
        J0, J1, wy = ylo[j], yhi[j], yw[j]
        if not _blocked(p, g, fm, i, j, mode, p_cav):
            v = p[i, j] + _bilinear(pc, pc0, I0, I1, J0, J1, wx, wy)
            if mode != MODE_LINEAR:
                v = ti.max(v, p_cav)
            p[i, j] = v
        elif coarse_mode == MODE_JFO and fm[i, j] == 0 and g[i, j] < 1.0:
            g[i, j] = ti.min(ti.max(g[i, j] + _bilinear(gc, gc0, I0, I1, J0, J1, wx, wy), 0.0), 1.0)


@ti.kernel
def fmg_interpolate_mapped(p: F64_2D, g: F64_2D, pc: F64_2D, gc: F64_2D, fixed: I32_2D, mode: ti.i32,
                           p_cav: ti.f64, xlo: I32_1D, xhi: I32_1D, xw: F64_1D, ylo: I32_1D, yhi: I32_1D,
                           yw: F64_1D):
    """``fmg_interpolate`` through the axes' maps."""
    for i, j in ti.ndrange(p.shape[0], p.shape[1]):
        if fixed[i, j] == 0:
            I0, I1, wx = xlo[i], xhi[i], xw[i]
            J0, J1, wy = ylo[j], yhi[j], yw[j]
            v = ((1.0 - wx) * (1.0 - wy) * pc[I0, J0] + wx * (1.0 - wy) * pc[I1, J0]
                 + (1.0 - wx) * wy * pc[I0, J1] + wx * wy * pc[I1, J1])
            w = ((1.0 - wx) * (1.0 - wy) * gc[I0, J0] + wx * (1.0 - wy) * gc[I1, J0]
                 + (1.0 - wx) * wy * gc[I0, J1] + wx * wy * gc[I1, J1])
            _fmg_set(p, g, i, j, v, w, mode, p_cav)


@ti.kernel
def node_terms_field(p: F64_2D, g: F64_2D, kx: F64_2D, ky: F64_2D, hx: F64_2D, hy: F64_2D, sq: F64_2D,
                     s0: F64_2D, inv_dx: ti.f64, inv_dy: ti.f64, px: ti.i32, py: ti.i32, g_in: ti.f64,
                     R0: F64_2D, aP: F64_2D, bP: F64_2D):
    """(R0, aP, bP) of every node from ``discretisation.node_terms_ti``: the Taichi form of the
    balance, laid out for comparison with the numpy form (``tests/test_discretisation.py``)."""
    for i, j in ti.ndrange(p.shape[0], p.shape[1]):
        r, a, b = _node_terms(i, j, p, g, kx, ky, hx, hy, sq, s0, inv_dx, inv_dy, px, py, g_in)
        R0[i, j] = r
        aP[i, j] = a
        bP[i, j] = b

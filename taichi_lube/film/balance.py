"""The finite-volume mass balance of the film, defined once: the Taichi node functions.

Units SI (m, s, Pa, Pa s). Node (i, j) of an (nx, ny) array sits at x = i dx, y = j dy; on a
periodic axis the last node is one step short of the period. Coefficient arrays:

- ``kx`` (nx+1, ny): x-face conductance phi_x h^3/(12 mu) [m^3/(Pa s)]; face f lies between
  nodes f-1 and f (face 0 and face nx are the domain's edges, equal on a periodic axis);
- ``hx`` (nx+1, ny): x-face Couette coefficient Ux/2 * h_c [m^2/s];
- ``ky``, ``hy`` (nx, ny+1): the same for y;
- ``sq`` (nx, ny): c_now h [m/s] (0 when steady); ``s0`` (nx, ny): the older states' part
  c_old g_old h_old + c_older g_older h_older [m/s] (``problem.Transient.coefficients``);
- ``fixed`` (nx, ny) int32: 1 where the pressure is prescribed (Dirichlet edges, masks).

Mass balance at a free node, per unit area [m/s] (docs/derivations.md; docs/model.md eq. 3a):

    R(p_P, g_P) = R0 - aP p_P - bP g_P = 0,
    R0 = sum_X aX p_X - sum_X cX g_X + rc      (X the neighbours E, W, N, S)

- face conductance: arithmetic mean of the two nodes' phi h^3/(12 mu), or (``face_thickness =
  "interpolated"``) phi h^3/(12 mu) at the face's own film thickness (``discretisation.face_thickness``);
- Couette flux through a face: U/2 * (mean hc of the two nodes, or hc at the face's thickness) * g
  taken upwind of the face
  (upwinding acts on g only, so full-film solutions keep second order); an edge that is not
  periodic has a half-wide control volume, and fluid entering through it carries ``g_in``;
- squeeze by backward Euler, (g h - g_old h_old)/dt, or BDF2,
  (3 g h - 4 g_old h_old + g_older h_older)/(2 dt): bP g - s0 either way.

The local problem of one node with its neighbours frozen (``local_solution``), under
``mode`` 0 linear (full Sommerfeld), 1 Swift-Stieber projection (p >= p_cav, g = 1) or 2 JFO
p-g complementarity (Elrod-Adams/Ausas), defines the residual aP (p_loc - p) + bP (g_loc - g):
R itself where the local solution is interior, the violation otherwise.

The Taichi functions (``axis_neighbours_ti``, ``couette_face_ti``, ``couette_axis_ti``,
``node_terms_ti``, ``local_solution_ti``) are the definition: the sweeps of ``kernels.py`` inline
them, and ``kernels.fill_stencil``, ``kernels.residual_magnitude`` and
``kernels.face_sensitivities`` lay them out for the host paths (``stencil``, ``residual_field``,
``sparse_operators``, ``linearise.thickness_jacobian``). On the host only the face averaging
(``faces``) and the edges and fixed nodes are built. ``tests/test_discretisation.py`` checks the
balance against closed forms and conservation.
"""

# no "from __future__ import annotations": Taichi reads the ti.func annotations at definition
from .. import runtime  # noqa: F401  (sets Taichi's environment before the import below)

import taichi as ti  # noqa: E402

MODE_LINEAR = 0
MODE_PROJECTED = 1
MODE_JFO = 2
MODES = {"jfo": MODE_JFO, "reynolds": MODE_PROJECTED, "half-sommerfeld": MODE_LINEAR, "none": MODE_LINEAR}
"""The kernels' local problem of each cavitation model (half-Sommerfeld: linear, clipped after)."""


F64_1D = ti.types.ndarray(dtype=ti.f64, ndim=1)
F64_2D = ti.types.ndarray(dtype=ti.f64, ndim=2)
F64_3D = ti.types.ndarray(dtype=ti.f64, ndim=3)
I32_1D = ti.types.ndarray(dtype=ti.i32, ndim=1)
I32_2D = ti.types.ndarray(dtype=ti.i32, ndim=2)

Film = ti.types.argpack(p=F64_2D, g=F64_2D, kx=F64_2D, ky=F64_2D, hx=F64_2D, hy=F64_2D, sq=F64_2D,
                        s0=F64_2D, fixed=I32_2D, inv_dx=ti.f64, inv_dy=ti.f64, g_in=ti.f64, p_cav=ti.f64)
"""One discretisation's arrays as one kernel argument (a Taichi argument pack; the layout of the
module docstring; ``fixed`` the nodes the kernels leave alone, ``s0`` the source they see).
Building one costs 0.4 to 0.8 ms, as much as a whole solve of a small grid, so the solvers build
theirs once per problem, on the persistent arrays of its workspace (``workspace.py``), and copy
each solve's coefficients in. Taichi 1.7 cannot take two packs with the same member names in
one kernel: a kernel takes one ``Film``, other arrays beside it."""

def film_pack(d, p, g, s0=None, fixed=None):
    """``d`` (a ``discretisation.Discretisation``) as the kernels' ``Film`` argument pack, on the state arrays ``p``, ``g`` (updated in
    place); ``s0``, ``fixed``: another source or mask than ``d``'s (the multigrid's levels)."""
    runtime.ensure_init()
    return Film(p=p, g=g, kx=d.kx, ky=d.ky, hx=d.hx, hy=d.hy, sq=d.sq, s0=d.s0 if s0 is None else s0,
                fixed=d.fixed if fixed is None else fixed, inv_dx=1.0 / d.x.d, inv_dy=1.0 / d.y.d,
                g_in=d.g_in, p_cav=d.p_cav)



OUTFLOW = 0
INFLOW = 1
EDGE = 2
"""What carries the Couette flux through a face of a node: the node's own g (the flow leaves),
the upwind neighbour's g (it enters), or ``g_in`` (it enters through a bounded edge)."""


@ti.func
def axis_neighbours_ti(i, n, periodic, inv_d):
    """(low neighbour, high neighbour, inverse control-volume width) along one axis.

    Off a non-periodic edge the neighbour is the node itself and the cell is half wide; an
    axis of one node contributes nothing.
    """
    lo = i - 1
    hi = i + 1
    inv_w = inv_d
    if periodic == 1:
        if lo < 0:
            lo = n - 1
        if hi >= n:
            hi = 0
    else:
        if lo < 0:
            lo = i
            inv_w = 2.0 * inv_d
        if hi >= n:
            hi = i
            inv_w = 2.0 * inv_d
    if n == 1:
        inv_w = 0.0
    return lo, hi, inv_w


@ti.func
def couette_face_ti(h, hi_face: ti.template(), inner, inv_w):
    """(carrier, f) of one face of a node: the Couette coefficient ``h`` = U/2 hc of the face
    (> 0: flow toward +) enters R as ``f`` times the carried g (``OUTFLOW``: the node's own,
    ``INFLOW``: the neighbour's across the face, ``EDGE``: g_in), f = -inv_w h on the high face
    (flux out), +inv_w h on the low one (flux in). ``inner``: the face has a neighbour (not a
    bounded edge)."""
    toward = h > 0.0
    f = inv_w * h
    if ti.static(hi_face):
        toward = not toward
        f = -f
    kind = OUTFLOW
    if toward:
        kind = EDGE
        if inner:
            kind = INFLOW
    return kind, f


@ti.func
def couette_axis_ti(F: ti.template(), i, j, axis: ti.template(), lo, hi, inv_w, periodic, at: ti.template(),
                    interior: ti.template() = False):
    """Couette terms of one axis of node (i, j): (part of R0, part of bP), the faces' carriers
    by ``couette_face_ti``; ``lo``/``hi`` the neighbours along ``axis``. The neighbour's g is read
    only where it carries the flux, except off the edges (``interior``), where the loop is kept
    free of loads behind branches (``kernels._interior_run``)."""
    k = i if ti.static(axis == 0) else j
    n = F.p.shape[axis]
    h_lo = F.hx[i, j] if ti.static(axis == 0) else F.hy[i, j]
    h_hi = F.hx[i + 1, j] if ti.static(axis == 0) else F.hy[i, j + 1]
    kind, f = couette_face_ti(h_hi, True, ti.static(interior) or periodic == 1 or k < n - 1, inv_w)
    dR_hi, dB_hi = _face_terms_ti(F, kind, f, i, j, axis, hi, at, interior)
    kind, f = couette_face_ti(h_lo, False, ti.static(interior) or periodic == 1 or k > 0, inv_w)
    dR_lo, dB_lo = _face_terms_ti(F, kind, f, i, j, axis, lo, at, interior)
    return dR_hi + dR_lo, dB_hi + dB_lo


@ti.func
def _face_terms_ti(F: ti.template(), kind, f, i, j, axis: ti.template(), nb, at: ti.template(),
                   interior: ti.template() = False):
    """One face's (part of R0, part of bP) from its ``kind`` and signed coefficient ``f``
    (``couette_face_ti``): the node's own g where the flow leaves (into bP), else the g it
    carries in, the neighbour ``nb``'s along ``axis`` (read only then, or always with
    ``interior``; in the state ``at``, ``node_terms_ti``) or ``g_in``."""
    dR = 0.0
    dB = 0.0
    if ti.static(interior):
        # every face has a neighbour: read its g either way and choose (no branch)
        g_nb = _at(F.g, F.fixed, nb, j, at, 1.0) if ti.static(axis == 0) else _at(F.g, F.fixed, i, nb, at, 1.0)
        out = kind == OUTFLOW
        dB = ti.select(out, -f, 0.0)
        dR = ti.select(out, 0.0, f * g_nb)
    elif kind == OUTFLOW:
        dB = -f
    else:
        g_up = F.g_in
        if kind == INFLOW:
            g_up = _at(F.g, F.fixed, nb, j, at, 1.0) if ti.static(axis == 0) else _at(F.g, F.fixed, i, nb, at, 1.0)
        dR = f * g_up
    return dR, dB


STATE = 0
SOURCE = 1
ZERO = 2
"""The states ``node_terms_ti`` reads the neighbours in (compiled in): the current p, g; the
residual scale's source state, p = 0 and g = 1 on the free nodes, the fixed ones as they are
(the solvers' start holds them at their pressure and fill, ``g_fixed`` or g_in, and no sweep
moves them); and
p = g = 0, where R0 is the balance's constant part rc."""


@ti.func
def _at(a: ti.template(), fixed: ti.template(), i, j, at: ti.template(), free: ti.template()):
    """The value of the state field ``a`` (p or g) at node (i, j) in the state ``at``; ``free``:
    its value on a free node in the source state (p 0, g 1)."""
    v = 0.0
    if ti.static(at == STATE):
        v = a[i, j]
    elif ti.static(at == SOURCE):
        v = free
        if fixed[i, j] != 0:
            v = a[i, j]
    return v


@ti.func
def node_cell_ti(F: ti.template(), i, j, px, py, interior: ti.template() = False):
    """(iw, ie, js, jn, inv_wx, inv_wy) of node (i, j): its neighbours and control-volume widths;
    ``interior``: the node is known to be off every edge (its neighbours one step away)."""
    iw, ie, js, jn, inv_wx, inv_wy = i - 1, i + 1, j - 1, j + 1, F.inv_dx, F.inv_dy
    if ti.static(not interior):
        iw, ie, inv_wx = axis_neighbours_ti(i, F.p.shape[0], px, F.inv_dx)
        js, jn, inv_wy = axis_neighbours_ti(j, F.p.shape[1], py, F.inv_dy)
    return iw, ie, js, jn, inv_wx, inv_wy


@ti.func
def node_terms_ti(F: ti.template(), i, j, px, py, source: ti.template(), at: ti.template(),
                  interior: ti.template() = False):
    """(R0, aP, bP) of node (i, j) from the neighbour values of the state ``at`` (``STATE``: the
    current p, g; ``SOURCE``, ``ZERO``: see ``STATE``): the pressure conductances aX = k_face
    inv_w / d, aP their sum, the Couette terms (``couette_axis_ti``) and the squeeze (bP +=
    c_now h, R0 += the older states' part; ``source`` False: without ``s0``). ``interior`` (compiled
    in): the node is off every edge, so its neighbours are one step away and every face has one
    (the same terms, without the edge tests, the upwind g chosen rather than branched on)."""
    iw, ie, js, jn, inv_wx, inv_wy = node_cell_ti(F, i, j, px, py, interior)
    kw = F.kx[i, j]
    ke = F.kx[i + 1, j]
    ks = F.ky[i, j]
    kn = F.ky[i, j + 1]
    sx = inv_wx * F.inv_dx
    sy = inv_wy * F.inv_dy
    aP = sx * (ke + kw) + sy * (kn + ks)
    R0 = (sx * (ke * _at(F.p, F.fixed, ie, j, at, 0.0) + kw * _at(F.p, F.fixed, iw, j, at, 0.0))
          + sy * (kn * _at(F.p, F.fixed, i, jn, at, 0.0) + ks * _at(F.p, F.fixed, i, js, at, 0.0)))
    if ti.static(source):
        R0 += F.s0[i, j]
    bP = F.sq[i, j]
    # Couette fluxes F = H * g_upwind through each face; R gets -(F_out - F_in).
    dR, dB = couette_axis_ti(F, i, j, 0, iw, ie, inv_wx, px, at, interior)
    R0 += dR
    bP += dB
    dR, dB = couette_axis_ti(F, i, j, 1, js, jn, inv_wy, py, at, interior)
    R0 += dR
    bP += dB
    return R0, aP, bP


@ti.func
def local_solution_ti(R0, aP, bP, p_old, g_old, mode, p_cav):
    """Unrelaxed solution (p, g) of the node's own balance with its neighbours frozen."""
    p_ff = (R0 - bP) / aP          # full film, g = 1
    p_loc = p_ff
    g_loc = 1.0
    if mode == MODE_PROJECTED:
        p_loc = ti.max(p_ff, p_cav)
    elif mode == MODE_JFO:
        if p_ff < p_cav:
            p_loc = p_cav
            g_loc = g_old
            if bP > 0.0:
                g_loc = ti.min(ti.max((R0 - aP * p_cav) / bP, 0.0), 1.0)
    return p_loc, g_loc

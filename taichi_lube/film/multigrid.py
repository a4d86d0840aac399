"""FAS multigrid for the Reynolds/cavitation problem of ``discretisation.py``: :func:`solve_multigrid`.

Units and layout as in ``discretisation.py`` (SI; node (i, j) at (i dx, j dy);
x-faces (nx+1, ny), y-faces (nx, ny+1)).

Method: the full approximation scheme (Brandt), with the single-grid solver's projected
red-black Gauss-Seidel update as the smoother, in the manner of Brandt & Cryer's projected
multigrid for complementarity problems and Venner & Lubrecht's multilevel lubrication
solvers; where the film's anisotropy varies over its nodes (``line_smoothed``: the waviness
factor phi_y falling to 0), alternating zebra line relaxation instead (``lines.py``). On each coarser level the same discretisation is built from the fine one's
coefficients (face conductances in series: harmonic means; Couette coefficients and node
terms by injection), and the coarse problem carries the FAS source

    s0_c = FW(r_f) - R_c(I p_f, I g_f)     (R_c: the coarse balance with no source)

so the coarse solution is the injected fine one exactly when the fine residual vanishes.

- JFO: while the free boundary moves, the coarse problems keep the cavitation model, so the
  coarse grids move it too; the correction acts on p where the fine film is full and on g where
  it is cavitated (``kernels.fas_correct``). Once a V-cycle leaves every node on its side
  (``_keeps_model``), the cycles are truncated: the coarse problems are linear on the full-film
  nodes, with the cavity held, and their conductances beside a held node scaled so that their
  Dirichlet boundary lies where the fine one's does (``_place_boundaries``, Shortley-Weller).
  Then they converge at the linear film's rate, 0.03 a cycle, on any grid; the coarse
  problems' own free boundaries sat up to a coarse cell off the fine one's, which cost more
  cycles on every level added (a cosine film with 45% cavity: 9, 17 and 35 V-cycles at 256,
  512 and 1024 a side; 5, 8 and 9 now). Where the cavity feeds a full film downstream (a
  reformation), holding it leaves the coupling to the smoother, and a truncated cycle slower
  than ``TRUNCATED_RATE`` turns the solve back to the model's own coarse problems. After each
  V-cycle one Gauss-Seidel sweep in the order of the Couette flow
  (``kernels.reynolds_sweep_downstream``) carries the fill fraction across a cavitated zone,
  which red-black sweeps move two nodes at a time.
- Projected (Swift-Stieber): always truncated, the boundaries placed (with the obstacle on the
  coarse grids the FAS cycles alternated between two states).
- Linear (full and half-Sommerfeld): plain FAS, the same as the correction scheme.
- Fixed nodes (a feed groove, a relief) are held on every level, their boundaries placed once
  per solve (``hierarchy``): a fixed region whose edge falls between coarse nodes otherwise
  stalls the cycles (rate 0.61 at 513 a side with the edge one node off the coarse nodes).

A cold start begins by full multigrid (FMG): the coarsest level solved, then each finer one
started from the coarser one's solution, with one V-cycle there. A warm start takes its free
boundary as settled, and its first V-cycle is truncated.

Coarsening: a periodic axis with an even node count, a bounded axis with an odd one
(n = 2^k + 1 keeps coarsening); the axis with the finer spacing is coarsened first
(semi-coarsening while the cells are more than 1.5 times longer one way than the other),
since a point smoother leaves the weakly coupled direction rough.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from .. import runtime
from . import kernels
from . import lines
from . import tolerances as T
from .balance import MODE_LINEAR
from .discretisation import Axis, omega_for
from .workspace import put

@dataclass(frozen=True)
class Level:
    """One grid of the hierarchy: coefficients and state (``INPUTS``, built at every solve) and
    work arrays (written before they are read)."""

    kx: np.ndarray
    ky: np.ndarray
    hx: np.ndarray
    hy: np.ndarray
    sq: np.ndarray
    s0: np.ndarray          # the source the kernels see: src on the finest level of a cycle, FAS below
    src: np.ndarray         # this level's own source g_old h_old/dt (injected), for FMG
    fixed: np.ndarray
    p: np.ndarray
    g: np.ndarray
    r: np.ndarray           # residual field [m/s]
    p0: np.ndarray          # the injected state, to form the correction
    g0: np.ndarray
    mask: np.ndarray        # int32: nodes held in the coarse (linear) problem of this cycle
    x: Axis
    y: Axis
    cx: int = 0             # 1 if the next coarser level halves this axis
    cy: int = 0
    maps: tuple | None = None   # (AxisMap x, AxisMap y) to the next level where one is not nested
    od: int = 0             # 1: interpolate corrections by the operator (rough coefficients)
    kx0: np.ndarray | None = None   # a coarse level's conductances before ``_placed`` (host arrays)
    ky0: np.ndarray | None = None
    packs: dict = field(default_factory=dict, repr=False, compare=False)
    """The kernels' argument packs of this level, built on first use (``_film``) and kept with
    the level's arrays (``solve_multigrid``'s ``store``)."""


INPUTS = ("kx", "ky", "hx", "hy", "sq", "src", "fixed", "p", "g")
"""The arrays of a level that a solve sets; the others are work arrays."""
HOST = ("kx0", "ky0")
"""A solve's arrays that stay on the host where the levels are on a device (read by numpy)."""


@dataclass(frozen=True)
class AxisMap:
    """Transfers between a fine axis of n nodes and its coarse axis of nc (uniform both): the
    fine node each coarse node is injected from; each fine node's coarse neighbours (lo, hi)
    and the weight w of hi in the linear interpolation; the restriction's fine nodes and
    weights (4 at most per coarse node, weight 0 where unused), P^T scaled by the control
    volumes and normalised, so a constant restricts to itself."""

    inject: np.ndarray      # (nc,) int32
    lo: np.ndarray          # (n,) int32
    hi: np.ndarray          # (n,) int32
    w: np.ndarray           # (n,) float64
    r_idx: np.ndarray       # (nc, 4) int32
    r_w: np.ndarray         # (nc, 4) float64


def _axis_map(a: Axis, c: Axis, coarsened: bool) -> AxisMap:
    n, nc = a.n, c.n
    if not coarsened:
        i = np.arange(n, dtype=np.int32)
        r_idx = np.zeros((n, 4), np.int32)
        r_idx[:, 0] = i
        r_w = np.zeros((n, 4))
        r_w[:, 0] = 1.0
        return AxisMap(i, i, i, np.zeros(n), r_idx, r_w)
    x = np.arange(n) * a.d
    X = np.arange(nc) * c.d
    t = x / c.d
    t = np.where(np.abs(t - np.rint(t)) < 1e-9, np.rint(t), t)     # nodes that coincide, exactly
    if a.periodic:
        lo = np.floor(t).astype(np.int64) % nc
        w = t - np.floor(t)
        hi = (lo + 1) % nc
        inject = np.rint(X / a.d).astype(np.int64) % n
        vol = np.full(n, a.d)
    else:
        t = np.minimum(t, nc - 1)
        lo = np.minimum(np.floor(t).astype(np.int64), nc - 2)
        w = t - lo
        hi = lo + 1
        inject = np.rint(X / a.d).astype(np.int64)
        vol = np.full(n, a.d)
        vol[[0, -1]] *= 0.5
    # restriction: R[I, i] = P[i, I] vol_i / sum_j P[j, I] vol_j, from P's 2n entries (no dense
    # matrix, no loop over coarse nodes: the hierarchy is built at every solve)
    I = np.concatenate([lo, hi])
    i = np.concatenate([np.arange(n), np.arange(n)])
    v = np.concatenate([(1.0 - w) * vol, w * vol])
    keep = v > 0.0
    I, i, v = I[keep], i[keep], v[keep]
    v = v / np.bincount(I, weights=v, minlength=nc)[I]
    keep = v > 1e-12
    I, i, v = I[keep], i[keep], v[keep]
    order = np.lexsort((i, I))
    I, i, v = I[order], i[order], v[order]
    rank = np.arange(I.size) - np.searchsorted(I, I, side="left")
    assert rank.max() < 4, (n, nc)
    r_idx = np.zeros((nc, 4), np.int32)
    r_w = np.zeros((nc, 4))
    r_idx[I, rank] = i
    r_w[I, rank] = v
    return AxisMap(inject.astype(np.int32), lo.astype(np.int32), hi.astype(np.int32), w, r_idx, r_w)


def _overlaps(a: Axis, c: Axis):
    """(nc+1, n+1) lengths [m] of fine face intervals within coarse face intervals (face f of an
    axis spans its nodes f-1 and f; a periodic axis's face 0 is its face n)."""
    f = np.arange(a.n + 1)
    F = np.arange(c.n + 1)
    a0, a1 = (f - 1) * a.d, f * a.d
    b0, b1 = (F - 1) * c.d, F * c.d
    O = np.zeros((c.n + 1, a.n + 1))
    shifts = (-a.n * a.d, 0.0, a.n * a.d) if a.periodic else (0.0,)
    for sh in shifts:
        O += np.clip(np.minimum(b1[:, None], a1[None, :] + sh) - np.maximum(b0[:, None], a0[None, :] + sh), 0.0, None)
    if a.periodic:
        O[:, -1] = 0.0                      # fine face n is face 0, counted there
    else:
        O[:, [0, -1]] = 0.0                 # the edge faces of a bounded axis map to themselves
        O[0, 0] = O[-1, -1] = a.d
    return O


def _coarsen_faces_general(k, axis, a: Axis, c: Axis, harmonic):
    """Faces along ``axis`` of a coarse axis that is not nested: conductances in series
    (D / sum(overlap / k)), Couette coefficients overlap-weighted."""
    O = _overlaps(a, c)
    k = np.moveaxis(k, axis, 0)
    if harmonic:
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(k > 0.0, 1.0 / k, np.inf)
            res = np.tensordot(O, np.where(np.isfinite(inv), inv, 0.0), axes=(1, 0))
            blocked = np.tensordot(O, (~np.isfinite(inv)).astype(float), axes=(1, 0)) > 0.0
            out = np.where(blocked | (res <= 0.0), 0.0, O.sum(axis=1).reshape((-1,) + (1,) * (k.ndim - 1)) / res)
    else:
        out = np.tensordot(O, k, axes=(1, 0)) / O.sum(axis=1).reshape((-1,) + (1,) * (k.ndim - 1))
    return np.moveaxis(out, 0, axis)


def _coarsenable(a) -> bool:
    return a.n >= (8 if a.periodic else 5)


def _nested(a) -> bool:
    """Whether halving the axis keeps every other fine node (the original transfers apply)."""
    return a.n % 2 == 0 if a.periodic else a.n % 2 == 1


def _choose(ax, ay):
    """(cx, cy) for the next level: finer spacing first, both when nearly isotropic."""
    okx, oky = _coarsenable(ax), _coarsenable(ay)
    if ax.n == 1 or ay.n == 1:
        return int(okx and ax.n > 1), int(oky and ay.n > 1)
    if ax.d > T.ANISOTROPY * ay.d:
        cx, cy = 0, 1
    elif ay.d > T.ANISOTROPY * ax.d:
        cx, cy = 1, 0
    else:
        cx, cy = 1, 1
    cx, cy = cx and okx, cy and oky
    if not (cx or cy):
        cx, cy = okx, oky
    return int(cx), int(cy)


def _coarse_axis(a):
    """The coarse axis: every other node where that nests; otherwise a uniform axis over the same
    period or between the same edges, of a count that nests from there on."""
    if _nested(a):
        n = a.n // 2 if a.periodic else (a.n + 1) // 2
        return Axis(n, 2.0 * a.d, a.periodic, a.lo, a.hi)
    # the next count from which every coarser level nests: 2^k round a periodic axis, 2^k + 1
    # along a bounded one, the first not below half the nodes (so a coarse cell spans less
    # than two fine ones, and the transfers reach at most four fine nodes)
    k = 1
    if a.periodic:
        while 2 ** k < (a.n + 1) // 2:
            k += 1
        return Axis(2 ** k, a.n * a.d / 2 ** k, True, a.lo, a.hi)
    while 2 ** k + 1 < a.n // 2 + 1:
        k += 1
    n = 2 ** k + 1
    return Axis(n, (a.n - 1) * a.d / (n - 1), False, a.lo, a.hi)


def _level(coefficients, src, fixed, p, g, axes, unplaced=(None, None)):
    """A level of the coefficients (kx, ky, hx, hy, sq), source, fixed mask and state p, g on
    the axes (ax, ay), its work arrays zero; ``unplaced``: a coarse level's (kx0, ky0)."""
    z = lambda: np.zeros(p.shape)  # noqa: E731
    return Level(*coefficients, z(), np.ascontiguousarray(src), fixed, p, g, z(), z(), z(), fixed.copy(), *axes,
                 kx0=unplaced[0], ky0=unplaced[1])


def _plan(ax, ay, coarsest=T.COARSEST_NODES):
    """The coarsening steps from the axes (ax, ay): (cx, cy, coarse ax, coarse ay) each."""
    while ax.n * ay.n > coarsest:
        cx, cy = _choose(ax, ay)
        if not (cx or cy):
            return
        ax = _coarse_axis(ax) if cx else ax
        ay = _coarse_axis(ay) if cy else ay
        yield cx, cy, ax, ay


def _across(a, axis, m: AxisMap):
    """Average ``a`` across ``axis`` onto the coarse nodes with the restriction's weights
    (conductances side by side add: an arithmetic mean across, as the series mean along). The
    taps no coarse node uses are left out (x + 0 y is x): a nested halving uses three of the
    four, an axis not coarsened one, and on the finest levels of a semi-coarsened film that is
    half of the passes over its largest arrays."""
    a = np.moveaxis(a, axis, 0)
    taps = [b for b in range(4) if m.r_w[:, b].any()]
    out = sum(m.r_w[:, b].reshape((-1,) + (1,) * (a.ndim - 1)) * a[m.r_idx[:, b]] for b in taps)
    return np.ascontiguousarray(np.moveaxis(out, 0, axis))


def _coarsen_general(L: Level, C_x: Axis, C_y: Axis, mx: AxisMap, my: AxisMap, cx, cy):
    """The coarse coefficients: face conductances in series along their direction and side by
    side across it, Couette coefficients and node terms averaged (``_across``)."""
    kx, hx, ky, hy = L.kx, L.hx, L.ky, L.hy
    if cx:
        kx = _coarsen_faces_general(kx, 0, L.x, C_x, True)
        hx = _coarsen_faces_general(hx, 0, L.x, C_x, False)
    if cy:
        ky = _coarsen_faces_general(ky, 1, L.y, C_y, True)
        hy = _coarsen_faces_general(hy, 1, L.y, C_y, False)
    kx, hx = _across(kx, 1, my), _across(hx, 1, my)
    ky, hy = _across(ky, 0, mx), _across(hy, 0, mx)
    sq = _across(_across(L.sq, 0, mx), 1, my)
    src = _across(_across(L.src, 0, mx), 1, my)
    fixed = np.ascontiguousarray(L.fixed[np.ix_(mx.inject, my.inject)])
    return kx, ky, hx, hy, sq, fixed, src, np.ix_(mx.inject, my.inject)


def _roughness(L: Level) -> float:
    """The largest ratio of neighbouring face conductances along either axis."""
    out = 1.0
    for k, axis in ((L.kx, 0), (L.ky, 1)):
        a = np.moveaxis(k, axis, 0)[1:-1]
        if a.shape[0] > 1:
            lo, hi = np.minimum(a[1:], a[:-1]), np.maximum(a[1:], a[:-1])
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.where(lo > 0.0, hi / lo, np.where(hi > 0.0, np.inf, 1.0))
            out = max(out, float(r.max()))
    return out


def _fixed_runs(fixed, periodic):
    """Per node of the finest grid along axis 0 of ``fixed``: the index of the nearest fixed
    node at or after it (``after``; past the end where none) and at or
    before it (``before``; below 0 where none), a periodic axis unrolled over two periods."""
    n = fixed.shape[0]
    f = np.concatenate([fixed, fixed]) if periodic else fixed
    idx = np.arange(f.shape[0])[:, None]
    big = f.shape[0] + n
    after = np.where(f, idx, big)
    after = np.minimum.accumulate(after[::-1], axis=0)[::-1]
    before = np.where(f, idx, -big)
    before = np.maximum.accumulate(before, axis=0)
    return after, before


def _boundary_scales(fixed0, a0: Axis, b0: Axis, fixed_c, ac: Axis, bc: Axis, runs):
    """Shortley-Weller factors on the coarse faces along axis 0 (the fine grid's axis a0,
    rows along b0): a face between a free coarse node and a held one carries ``H/delta``, delta
    the distance from the free node to the first fixed node of the finest grid between them,
    so the coarse problem's Dirichlet boundary sits where the fine one's does. Without it the
    boundary of a fixed region that does not fall on coarse nodes moves by up to half a coarse
    cell on each level, and the V-cycle's rate degrades with every level added. Returns the
    factors (nc+1, mc) (1 elsewhere)."""
    nc, mc = fixed_c.shape
    H, h = ac.d, a0.d
    after, before = runs
    out = np.ones((nc + 1, mc))
    rows = np.clip(np.rint(np.arange(mc) * bc.d / b0.d).astype(np.int64), 0, fixed0.shape[1] - 1)
    I = np.arange(nc)
    nxt = (I + 1) % nc if ac.periodic else np.minimum(I + 1, nc - 1)
    held, held_next = fixed_c != 0, fixed_c[nxt] != 0
    last = nc if ac.periodic else nc - 1             # the faces between nodes: 1..nc-1 (or 0..nc)
    for free_side in (0, 1):                         # 0: node I free, I+1 held; 1: the reverse
        m = (~held & held_next) if free_side == 0 else (held & ~held_next)
        m[last:] = False
        ii, jj = np.nonzero(m)
        if ii.size == 0:
            continue
        x_lo = ii * H                                # node I's position; node I+1 at x_lo + H
        if free_side == 0:
            start = np.floor(x_lo / h + 1e-9).astype(np.int64) + 1
            first = after[np.minimum(start, after.shape[0] - 1), rows[jj]]
            delta = first * h - x_lo
        else:
            x_hi = x_lo + H
            stop = np.ceil(x_hi / h - 1e-9).astype(np.int64) - 1
            if ac.periodic:
                stop = stop + fixed0.shape[0]        # the unrolled second period
                x_hi = x_hi + fixed0.shape[0] * h
            lastf = before[np.clip(stop, 0, before.shape[0] - 1), rows[jj]]
            delta = x_hi - lastf * h
        ok = (delta > 0.0) & (delta < H * (1.0 - 1e-9))
        out[ii[ok] + 1, jj[ok]] = H / delta[ok]     # the face between nodes I and I + 1
    if ac.periodic:
        out[0] = out[nc]
    return out


def _runs(blocked, d):
    """``_fixed_runs`` of the finest grid's ``blocked`` nodes along x and along y."""
    return _fixed_runs(blocked, d.x.periodic), _fixed_runs(blocked.T, d.y.periodic)


def _placed(kx0, ky0, blocked0, held, ax: Axis, ay: Axis, d, runs):
    """A coarse level's conductances (kx0, ky0) with its Dirichlet boundaries placed where
    the finest grid's ``blocked0`` ones are (``_boundary_scales``); ``held``: the level's held
    nodes."""
    kx = kx0 * _boundary_scales(blocked0, d.x, d.y, held, ax, ay, runs[0])
    ky = ky0 * _boundary_scales(blocked0.T, d.y, d.x, held.T, ay, ax, runs[1]).T
    return kx, ky


def _fixed_of(L: Level) -> np.ndarray:
    """L's fixed mask on the host."""
    return L.fixed if isinstance(L.fixed, np.ndarray) else L.fixed.to_numpy()


def _blocked_set(L: Level, d) -> np.ndarray:
    """The nodes of L that a truncated coarse problem holds (``kernels._blocked``): fixed, and
    under a cavitation model those not in full film; on the host."""
    fixed = _fixed_of(L) != 0
    if d.mode == MODE_LINEAR:
        return fixed
    p, g = (L.p, L.g) if isinstance(L.p, np.ndarray) else (L.p.to_numpy(), L.g.to_numpy())
    return fixed | (g < 1.0) | (p <= d.p_cav)


@dataclass
class Placement:
    """The blocked set (finest level, bool) the coarse levels' Dirichlet boundaries are placed
    for, within one solve: a V-cycle whose smoothing left the same set skips the placement,
    which passes over the finest grid and every coarse level's faces on one thread; once the
    free boundary settles, most cycles leave the set as it was."""

    mask: np.ndarray


def _place_boundaries(levels, d, placement: Placement | None, blocked=None):
    """The truncated coarse problems' Dirichlet boundaries placed where the finest level's
    blocked set ends (its fixed nodes and those not in full film, as ``kernels._blocked`` holds
    them, after the cycle's first smoothing): each coarse level's held nodes are that set
    injected, level by level, as the restriction's masks are, and its conductances are its
    unplaced ones (``kx0``, ``ky0``) scaled by ``_placed``. A free boundary that does not fall
    on coarse nodes otherwise moves by up to half a coarse cell on each level, and the V-cycle
    count grows with the grid (5 V-cycles from 257x257 to 1025x1025 with this, 9 to 35
    without, on a cosine film with 45% cavity). Nothing is done where ``placement`` holds the
    same set already; it is updated otherwise (None: placed regardless)."""
    blocked = (_blocked_set(levels[0], d) if blocked is None else blocked) != 0
    if placement is not None:
        if np.array_equal(blocked, placement.mask):
            return
        placement.mask = blocked
    runs = _runs(blocked, d) if blocked.any() else None
    held = blocked
    for k in range(1, len(levels)):
        F, C = levels[k - 1], levels[k]
        if F.maps is None:
            held = held[::2 if F.cx else 1, ::2 if F.cy else 1]
        else:
            mx, my = F.maps
            ix, iy = (m.inject if isinstance(m.inject, np.ndarray) else m.inject.to_numpy() for m in (mx, my))
            held = held[np.ix_(ix, iy)]
        kx, ky = (C.kx0, C.ky0) if runs is None else _placed(C.kx0, C.ky0, blocked, held, C.x, C.y, d, runs)
        put(C.kx, kx)
        put(C.ky, ky)


def hierarchy(d, p, g, coarsest=T.COARSEST_NODES):
    """The levels, finest first, for the Discretisation ``d`` and the state arrays p, g."""
    levels = [_level((d.kx, d.ky, d.hx, d.hy, d.sq), d.s0, d.fixed, p, g, (d.x, d.y))]
    fixed0 = d.fixed != 0
    runs = _runs(fixed0, d) if fixed0.any() else None
    for cx, cy, ax, ay in _plan(d.x, d.y, coarsest):
        L = levels[-1]
        maps = (_axis_map(L.x, ax, cx), _axis_map(L.y, ay, cy))
        nested = (not cx or _nested(L.x)) and (not cy or _nested(L.y))
        # nested levels keep the original (index-arithmetic) transfer kernels
        levels[-1] = Level(**{**L.__dict__, "cx": cx, "cy": cy, "maps": None if nested else maps,
                              "od": int(_roughness(L) > T.OD_ROUGHNESS)})
        kx, ky, hx, hy, sq, fixed, src, s = _coarsen_general(L, ax, ay, *maps, cx, cy)
        kx0, ky0 = kx, ky
        if runs is not None:
            kx, ky = _placed(kx0, ky0, fixed0, fixed, ax, ay, d, runs)
        levels.append(_level((kx, ky, hx, hy, sq), src, fixed, np.ascontiguousarray(L.p[s]),
                             np.ascontiguousarray(L.g[s]), (ax, ay), (kx0, ky0)))
    return levels


def level_shapes(ax, ay, coarsest=T.COARSEST_NODES) -> list:
    """The (nx, ny) of the levels :func:`hierarchy` builds on the axes (ax, ay), finest first."""
    return list(_level_shapes(ax, ay, coarsest))


@functools.lru_cache(maxsize=256)
def _level_shapes(ax, ay, coarsest):
    # every solve asks (the solver's choice): the plan of a problem's axes, once
    return ((ax.n, ay.n),) + tuple((cax.n, cay.n) for _, _, cax, cay in _plan(ax, ay, coarsest))


def _keeps_model(d, moving: bool) -> bool:
    """Whether a V-cycle's coarse problems keep the cavitation model (FAS proper) or are
    linear on the current full-film set (truncated multigrid). JFO keeps it while its free
    boundary moves (``moving``: nodes changed between full film and cavity over the last
    cycle), so the coarse grids move it too; once it has settled the cycles are truncated, with
    the boundaries placed (``_place_boundaries``), and converge at the linear film's rate (the
    coarse problems' own free boundaries sit up to a coarse cell off the fine one's, and slowed
    the cycles with every level). The projected model is always truncated (its FAS cycles
    alternated between two states)."""
    return d.mode == 2 and moving


def _held(L: Level, d, top, keep=True):
    """(mask, mode) of level L's problem: its own on the cycle's finest level (top); below it
    the coarse problem: the model kept (``keep``, ``_keeps_model``) or truncated."""
    return (L.fixed, d.mode) if top or keep else (L.mask, 0)


def _film(L: Level, d, top=True, keep=True):
    """Level L's ``Film`` pack: its own source and fixed nodes on the cycle's finest level
    (``top``), below it the FAS source and the nodes of ``_held``; built once per level."""
    key = True if top else ("coarse", keep)
    pack = L.packs.get(key)
    if pack is None:
        mask, _ = _held(L, d, top, keep)
        pack = L.packs[key] = kernels.Film(p=L.p, g=L.g, kx=L.kx, ky=L.ky, hx=L.hx, hy=L.hy, sq=L.sq,
                                           s0=L.src if top else L.s0, fixed=mask, inv_dx=1.0 / L.x.d,
                                           inv_dy=1.0 / L.y.d, g_in=d.g_in, p_cav=d.p_cav)
    return pack


def _edges(L: Level, d, top=True, keep=True):
    """The kernels' (px, py, mode) for level L (see ``_held``)."""
    return int(L.x.periodic), int(L.y.periodic), _held(L, d, top, keep)[1]


def _restriction(L: Level, C: Level, d, top, keep):
    """The fine side of the restriction from L to C (``kernels.Restriction``), built once."""
    key = ("restriction", top, keep)
    pack = L.packs.get(key)
    if pack is None:
        pack = L.packs[key] = kernels.Restriction(r=L.r, pf=L.p, gf=L.g, fm=_held(L, d, top, keep)[0], pc0=C.p0,
                                                  gc0=C.g0, mask=C.mask, s0c=C.s0)
    return pack


def _maps(L: Level):
    """The transfers to the next level where it does not nest (``kernels.Maps``), built once."""
    pack = L.packs.get("maps")
    if pack is None:
        mx, my = L.maps
        pack = L.packs["maps"] = kernels.Maps(jx=mx.inject, jy=my.inject, rxi=mx.r_idx, rxw=mx.r_w, ryi=my.r_idx,
                                              ryw=my.r_w, xlo=mx.lo, xhi=mx.hi, xw=mx.w, ylo=my.lo, yhi=my.hi,
                                              yw=my.w)
    return pack


def stream_blocks(rows: int) -> int:
    """Row blocks of a streamed sweep over ``rows`` rows on the CPU's threads:
    ``BLOCKS_PER_THREAD`` a thread, each of two rows or more (one block on one thread)."""
    threads = runtime.cpu_threads()
    return 1 if threads == 1 else max(1, min(T.BLOCKS_PER_THREAD * threads, rows // 2))


def _blocks(nodes, rows):
    """(row blocks, streamed?) of a red-black sweep: on the CPU ``stream_blocks``, or one
    below ``PARALLEL_MIN_NODES`` (waking the threads costs more than such a sweep)."""
    if runtime.ensure_init().arch != "cpu":
        return 1, False
    return (stream_blocks(rows) if nodes >= T.PARALLEL_MIN_NODES else 1), True


def _downstream_lines() -> tuple:
    """(lines a block, loop iterations a block) of the downstream sweep: on the CPU
    ``DOWNSTREAM_LINES`` and ``kernels._TASK`` (a thread's share of a parallel loop); on a GPU
    one and one, so its lines all run side by side, a colour at a time, neighbours in one warp."""
    return (T.DOWNSTREAM_LINES, kernels._TASK) if runtime.ensure_init().arch == "cpu" else (1, 1)


def _smooth(L: Level, d, n, omega, top=True, residual=False, keep=True):
    """n sweeps, then (``residual``) the signed residual into L.r: one launch where the
    periodic axes have even node counts. On a level with line scratch (``_line_smoothed``) the
    n sweeps are n/2 alternating zebra line sweeps (``lines.alternating``: x-lines then y-lines,
    each as much work as about two point sweeps)."""
    film, edges = _film(L, d, top, keep), _edges(L, d, top, keep)
    scratch = L.packs.get("lines")
    terms = L.packs.get("top_terms") if top else None
    if scratch is not None or terms is not None:
        if scratch is not None:
            lines.alternating(film, *edges, L.x.n, L.y.n, scratch, sweeps=max(1, n // 2))
        else:
            kernels.listed_smooth(film, edges[2], omega, *terms, n)
        if residual:
            kernels.reynolds_residual_field(film, *edges, L.r)
        return
    if not (L.x.wraps_odd or L.y.wraps_odd):
        chunks, stream = _blocks(L.x.n * L.y.n, L.x.n)
        kernels.reynolds_smooth(film, *edges, omega, L.r, kernels.Sweeps(n, residual, stream), chunks)
        return
    for _ in range(n):
        kernels.reynolds_sweep(film, *edges, omega)
        kernels.reynolds_sweep_leftover(film, *edges, omega)
    if residual:
        kernels.reynolds_residual_field(film, *edges, L.r)


def line_smoothed(d) -> bool:
    """Whether the film ``d`` is smoothed by lines: its nodes' anisotropy, the ratio of the x to
    the y conductances over the spacings squared, varies over the free nodes by more than
    ``LINE_SPREAD`` (a face that carries no flow counts as infinitely anisotropic)."""
    ax = (d.kx[:-1, :] + d.kx[1:, :]) / d.x.d ** 2
    ay = (d.ky[:, :-1] + d.ky[:, 1:]) / d.y.d ** 2
    free = d.fixed == 0
    if d.x.n < 3 or d.y.n < 3 or not free.any():
        return False
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = (ax / ay)[free]
    ratio = ratio[~np.isnan(ratio)]
    if ratio.size == 0:
        return False
    lo, hi = float(ratio.min()), float(ratio.max())
    return not (lo > 0.0 and hi < np.inf and hi <= T.LINE_SPREAD * lo)


def _line_smoothed(levels, on: bool, device: bool):
    """Give each level its line sweeps' scratch (``lines.scratch``), or take it away."""
    import taichi as ti

    for L in levels:
        if not on:
            L.packs.pop("lines", None)
        elif "lines" not in L.packs:
            a = lines.scratch(L.x.n, L.y.n)
            if device:
                t = ti.ndarray(ti.f64, shape=a.shape)
                t.from_numpy(a)
                a = t
            L.packs["lines"] = a


def _coarsest(L: Level, d, tol_abs, counts, k, top=True, keep=True):
    w = omega_for(L.x, L.y, _held(L, d, top, keep)[1])
    it, _, _, _ = kernels.reynolds_solve_serial(_film(L, d, top, keep), *_edges(L, d, top, keep), w, tol_abs, 0.0, 0.0,
                                                4 * max(L.x.n, L.y.n) + 40, kernels.Serial(T.CHECK_EVERY), *_listed(L))
    counts[k] += int(it)


def _lay_out_top(L: Level, d, device: bool):
    """The finest level's node terms for ``kernels.listed_smooth``, laid out at each solve (its
    coefficients stay through one), where its point smoother runs in parallel on the CPU
    (``PARALLEL_MIN_NODES`` to ``LISTED_MAX_NODES``, a consistent colouring); elsewhere none,
    and ``_smooth`` keeps the streamed sweep."""
    L.packs.pop("top_terms", None)
    if device or "lines" in L.packs or L.x.wraps_odd or L.y.wraps_odd or not T.PARALLEL_MIN_NODES <= L.x.n * L.y.n <= T.LISTED_MAX_NODES:
        return
    S, nb = _listed(L)
    n_red, n = kernels.list_terms(_film(L, d), int(L.x.periodic), int(L.y.periodic), S, nb)
    L.packs["top_terms"] = (S, nb, int(n_red), int(n))


def _listed(L: Level):
    """The serial solve's arrays for the level's nodes' terms (``kernels.reynolds_solve_serial``),
    made once and kept with the level's packs: the coarsest level is solved at every V-cycle."""
    got = L.packs.get("listed")
    if got is None:
        n = L.x.n * L.y.n
        got = L.packs["listed"] = (np.zeros((n, 11)), np.zeros((n, 6), np.int32))
    return got


def _vcycle(levels, k, top, d, omega, coarse_tol, counts, flow, keep=True, placement=None):
    """One V(NU_PRE, NU_POST) cycle from level ``k``. Level ``top`` (the cycle's finest) is
    smoothed on its own problem, cavitation and all; the levels below it carry the coarse
    problems: the model kept (``keep``) or truncated, with the boundaries placed
    (``_keeps_model``). Under JFO the cycle ends with one sweep downstream along ``flow``
    (``flow_direction``), which carries the fill fraction across cavitated zones."""
    L = levels[k]
    is_top = k == top
    if k == len(levels) - 1:
        _coarsest(L, d, coarse_tol, counts, k, is_top, keep)
        return
    _smooth(L, d, T.NU_PRE, omega, is_top, residual=True, keep=keep)
    if k == 0 and top == 0 and not keep and d.mode != MODE_LINEAR:
        _place_boundaries(levels, d, placement)     # the free boundary as this smoothing left it
    C = levels[k + 1]
    fm, mode = _held(L, d, is_top, keep)
    # the nodes the coarse problem holds: the fixed ones, and under a truncated coarse problem
    # those whose fine node is not in full film
    block_mode = 0 if keep else mode
    px, py = int(C.x.periodic), int(C.y.periodic)
    if L.maps is None:
        kernels.fas_restrict(_film(C, d, False, keep), _restriction(L, C, d, is_top, keep), block_mode, px, py,
                             L.cx, L.cy)
    else:
        kernels.fas_restrict_mapped(_film(C, d, False, keep), _restriction(L, C, d, is_top, keep), _maps(L),
                                    block_mode, px, py)
    _vcycle(levels, k + 1, top, d, omega, coarse_tol, counts, flow, keep, placement)
    coarse_mode = _held(C, d, False, keep)[1]
    if L.maps is None:
        kernels.fas_correct(L.p, L.g, C.p, C.g, C.p0, C.g0, fm, int(L.x.periodic), int(L.y.periodic),
                            L.cx, L.cy, mode, d.p_cav, coarse_mode, L.kx, L.ky, L.od)
    else:
        kernels.fas_correct_mapped(L.p, L.g, C.p, C.g, C.p0, C.g0, fm, _maps(L), mode, d.p_cav, coarse_mode)
    _smooth(L, d, T.NU_POST, omega, is_top, keep=keep)
    counts[k] += T.NU_PRE + T.NU_POST
    if is_top and d.mode == 2:
        kernels.reynolds_sweep_downstream(_film(L, d), *_edges(L, d), 1.0, *flow, *_downstream_lines())
        counts[k] += 1


def flow_direction(d):
    """(axis, forward) of the dominant Couette flow of ``d`` (from its face coefficients)."""
    ux, uy = float(np.sum(d.hx)), float(np.sum(d.hy))
    return (0, int(ux >= 0.0)) if abs(ux) >= abs(uy) else (1, int(uy >= 0.0))


def _fmg(levels, d, omega, counts, flow, cycles=T.FMG_CYCLES):
    """Full multigrid start: solve the coarsest level, then interpolate up, ``cycles``
    V-cycles on each level, so the finest level starts with its free boundary nearly in place."""
    K = len(levels) - 1
    C = levels[K]
    _coarsest(C, d, 0.0, counts, K)
    for k in range(K - 1, -1, -1):
        L, C = levels[k], levels[k + 1]
        if L.maps is None:
            kernels.fmg_interpolate(L.p, L.g, C.p, C.g, L.fixed, int(L.x.periodic), int(L.y.periodic),
                                    L.cx, L.cy, d.mode, d.p_cav)
        else:
            kernels.fmg_interpolate_mapped(L.p, L.g, C.p, C.g, L.fixed, _maps(L), d.mode, d.p_cav)
        for _ in range(cycles if k > 0 else 0):
            _vcycle(levels, k, k, d, omega, 0.0, counts, flow, _keeps_model(d, True))


@dataclass(frozen=True)
class MultigridStats:
    """Work of one multigrid solve: V-cycles, and sweeps done on each level (finest first)."""

    cycles: int
    sweeps: tuple
    shapes: tuple

    @property
    def fine_sweep_equivalents(self) -> float:
        """Sweeps of all levels, weighted by their node counts relative to the finest."""
        n0 = self.shapes[0][0] * self.shapes[0][1]
        return float(sum(s * a * b / n0 for s, (a, b) in zip(self.sweeps, self.shapes)))


def _kept(L: Level, device: bool) -> Level:
    """L on arrays of its own, Taichi ndarrays where ``device``: the level that is kept between
    solves, with its packs."""
    import taichi as ti

    def own(a):
        if not device:
            return a.copy()
        out = ti.ndarray(ti.i32 if a.dtype == np.int32 else ti.f64, shape=a.shape)
        out.from_numpy(np.ascontiguousarray(a))
        return out

    out = {k: (own(v) if isinstance(v, np.ndarray) and k not in HOST else v) for k, v in L.__dict__.items()}
    for k in HOST:
        if out[k] is not None:
            out[k] = out[k].copy()
    out["packs"] = {}
    if L.maps is not None:
        out["maps"] = tuple(AxisMap(**{k: own(v) for k, v in m.__dict__.items()}) for m in L.maps)
    return Level(**out)


def _reload(K: Level, L: Level) -> Level:
    """The kept level K with this solve's coefficients and state from L (copied in place, so
    K's packs see them); its transfers (the axes') stay."""
    for name in INPUTS:
        put(getattr(K, name), getattr(L, name))
    for name in HOST:
        if getattr(K, name) is not None:
            np.copyto(getattr(K, name), getattr(L, name))
    return K if K.od == L.od else Level(**{**K.__dict__, "od": L.od})


def solve_multigrid(d, p, g, tol, max_cycles, omega=1.0, device=False, fmg=True, stall=False, store=None):
    """V(NU_PRE, NU_POST) cycles until the relative residual of the finest level is <= ``tol``.

    ``p``, ``g``: the start (not changed); ``device``: the levels in Taichi ndarrays (GPU
    arches); ``fmg``: start by full multigrid from the coarsest level (for a cold start; a warm
    start passes False); ``stall``: stop where the residual falls less than ``STALL_RATIO`` over
    ``STALL_CYCLES`` cycles; ``store``: a dict (the problem's workspace's) that keeps the levels,
    their arrays and argument packs, from one solve to the next, per ``device``.
    Returns (p, g, cycles, residual, non-finite count, MultigridStats): p, g new arrays.
    """
    runtime.ensure_init()
    built = hierarchy(d, p, g)
    shapes = tuple(L.p.shape for L in built)
    kept = None if store is None else store.get(device)
    if kept is None or tuple(K.p.shape for K in kept) != shapes:
        kept = [_kept(L, device) for L in built]
        if store is not None:
            store[device] = kept
        levels = kept
    else:
        levels = [_reload(K, L) for K, L in zip(kept, built)]
    _line_smoothed(levels, line_smoothed(d), device)
    counts = [0] * len(levels)
    fine = levels[0]
    _lay_out_top(fine, d, device)

    def residual():
        r, nbad = kernels.reynolds_residual(_film(fine, d), *_edges(fine, d))
        return float(r), int(nbad)

    scale = float(kernels.residual_scale(_film(fine, d), *_edges(fine, d)[:2], T.GROSS_FLOOR))

    flow = flow_direction(d)
    if fmg:
        _fmg(levels, d, omega, counts, flow)
    r_abs, nbad = residual()
    cycles = 0
    history = [r_abs]
    blocked = _blocked_set(fine, d)
    placement = Placement(_fixed_of(fine) != 0)     # as the hierarchy placed them
    # a warm start's free boundary is where the last solve left it: truncated from the first cycle
    moving, placed, kept_rate, truncate = fmg, False, 1.0, True
    while r_abs > tol * scale and nbad == 0 and cycles < max_cycles:
        keep = _keeps_model(d, moving or not truncate)
        if keep and placed:                     # back to the coarse problems' own boundaries
            _place_boundaries(levels, d, placement, _fixed_of(fine))
        placed = not keep and d.mode != MODE_LINEAR
        r_before = r_abs
        _vcycle(levels, 0, 0, d, omega, 0.01 * r_abs, counts, flow, keep, placement)
        cycles += 1
        r_abs, nbad = residual()
        rate = r_abs / r_before if r_before > 0.0 else 0.0
        if d.mode == 2:
            now = _blocked_set(fine, d)
            moving, blocked = int(np.count_nonzero(now != blocked)) > T.SETTLED_FLIPS * now.size, now
            if keep:
                kept_rate = rate
            elif rate > max(kept_rate, T.TRUNCATED_RATE):
                # the cavity feeds the full film (a reformation): the truncated coarse problems,
                # which hold it, leave that coupling to the smoother; FAS proper for the rest
                truncate = False
        history.append(r_abs)
        if stall and cycles >= T.STALL_CYCLES and r_abs > T.STALL_RATIO * history[-1 - T.STALL_CYCLES]:
            break       # stagnating: the caller finishes by another method
    stats = MultigridStats(cycles, tuple(counts), shapes)
    p_out, g_out = (fine.p.to_numpy(), fine.g.to_numpy()) if device else (fine.p.copy(), fine.g.copy())
    return p_out, g_out, cycles, r_abs / scale, nbad, stats


def describe(ax, ay) -> str:
    """The level shapes on the axes (ax, ay), e.g. '512x513 > 512x257 > ...'."""
    return " > ".join(f"{a}x{b}" for a, b in level_shapes(ax, ay))

"""Grid utilities shared by the film, the solid bodies and the engine; no physics in them.

- ``coarsened``: the subsampled grid of a film grid within a node budget (the FE grid, the
  coarse-grid start);
- ``tensor_interpolation``: bilinear interpolation between two tensor grids in ``(theta, y)``
  (an FE grid's openings onto the film, a coarse start's fields onto the fine grid);
- ``parse_grid``: ``"NTxNY"`` to ``(NT, NY)``;
- ``window_means``: exact means of a piecewise-linear nodal field over windows of a fixed width
  (the contact's patch mean, ``film.skirt.PatchMean``);
- ``trapezoid_weights``: the integration weights of a grid's nodes, evenly spaced or graded;
- ``graded_axis``, ``graded_arc``: nodes along the skirt refined toward its free lower edge
  (``numerics.axial_grading``), angles refined toward the thrust line (``numerics.theta_grading``).

Here so that ``film`` and ``solid`` import neither each other (docs/architecture.md).
"""

from __future__ import annotations

import numpy as np


def coarsened(nt, ny, max_nodes):
    """The grid ``((nt - 1)/k + 1, (ny - 1)/k + 1)`` (each rounded up) for the smallest whole
    ``k >= 1`` within ``max_nodes`` nodes: every k-th film node where k divides both ``nt - 1``
    and ``ny - 1`` (145x81 -> 73x41 -> 37x21), the same spans in any case."""
    nt, ny = int(nt), int(ny)
    k = 1
    while (-(-(nt - 1) // k) + 1) * (-(-(ny - 1) // k) + 1) > max_nodes and k < max(nt, ny):
        k += 1
    return -(-(nt - 1) // k) + 1, -(-(ny - 1) // k) + 1


def tensor_interpolation(theta_fe, y_fe, theta, y, period=None):
    """Sparse ``P`` (nt * ny, nt_fe * ny_fe) of bilinear interpolation from the FE tensor grid to
    the film's (C order over (theta, y) on both): exact for fields bilinear in theta and y, and
    the identity where the grids coincide. ``period`` [rad]: theta is periodic (the full
    circumference), so nodes past the last source column interpolate toward the first."""
    import scipy.sparse as sp

    if period is not None:
        ny_fe = np.size(y_fe)
        n_fe = np.size(theta_fe) * ny_fe
        P = tensor_interpolation(np.append(theta_fe, theta_fe[0] + period), y_fe, theta, y).tocsc()
        seam = sp.hstack([P[:, n_fe:], sp.csc_matrix((P.shape[0], n_fe - ny_fe))])
        return (P[:, :n_fe] + seam).tocsr()

    def linear(src, dst):
        k = np.clip(np.searchsorted(src, dst, side="right") - 1, 0, src.size - 2)
        w = np.clip((dst - src[k]) / (src[k + 1] - src[k]), 0.0, 1.0)
        rows = np.repeat(np.arange(dst.size), 2)
        M = sp.csr_matrix((np.column_stack([1.0 - w, w]).ravel(), (rows, np.column_stack([k, k + 1]).ravel())),
                          shape=(dst.size, src.size))
        M.eliminate_zeros()
        return M

    return sp.kron(linear(np.asarray(theta_fe, float), np.asarray(theta, float)),
                   linear(np.asarray(y_fe, float), np.asarray(y, float)), format="csr")


def parse_grid(text):
    """``"NTxNY"`` -> ``(NT, NY)`` (validated by the case loader)."""
    a, b = (int(v) for v in str(text).lower().split("x"))
    return a, b


def _primitive(nodes, x):
    """(len(x), len(nodes)): row r, applied to nodal values, is the integral from ``nodes[0]`` to
    ``x[r]`` (within the nodes) of their piecewise-linear interpolant."""
    n, h = nodes.size, np.diff(nodes)
    cell = np.zeros((n - 1, n))
    cell[np.arange(n - 1), np.arange(n - 1)] = 0.5 * h
    cell[np.arange(n - 1), np.arange(1, n)] += 0.5 * h
    whole = np.vstack([np.zeros(n), np.cumsum(cell, axis=0)])      # up to each node
    k = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, n - 2)
    t = np.clip(x - nodes[k], 0.0, h[k])
    rows = whole[k].copy()
    r = np.arange(x.size)
    rows[r, k] += t - 0.5 * t * t / h[k]
    rows[r, k + 1] += 0.5 * t * t / h[k]
    return rows


def window_means(nodes, width, centres, even=False, period=None):
    """(len(centres), len(nodes)): row c, applied to nodal values, is the mean over
    [c - width/2, c + width/2] of their piecewise-linear interpolant, exactly. ``even``: the
    field is continued evenly past both ends (a symmetry plane there; the window no wider than
    the nodes' span); ``period``: the nodes cover one period [nodes[0], nodes[0] + period) of a
    periodic field (the window narrower than a period); else the window must lie within the nodes."""
    if period is not None:
        n = nodes.size
        ext = np.concatenate([nodes - period, nodes, nodes + period])
        rows = window_means(ext, width, centres)
        return rows.reshape(len(centres), 3, n).sum(axis=1)
    lo, hi = nodes[0], nodes[-1]
    a, b = centres - 0.5 * width, centres + 0.5 * width
    if not even:
        return (_primitive(nodes, b) - _primitive(nodes, a)) / width
    F = _primitive(nodes, np.concatenate([np.minimum(b, hi), np.maximum(a, lo), np.minimum(2 * lo - a, hi),
                                          np.maximum(2 * hi - b, lo), [hi]]))
    (Fb, Fa, Flo, Fhi), whole = np.split(F[:-1], 4), F[-1]
    # the parts past the ends, folded back: int_a^lo f(2 lo - t) dt = int_lo^(2 lo - a) f, and
    # int_hi^b f(2 hi - t) dt = int_(2 hi - b)^hi f (the primitive is 0 at lo)
    rows = Fb - Fa + (a < lo)[:, None] * Flo + (b > hi)[:, None] * (whole - Fhi)
    return rows / width


def trapezoid_weights(nodes):
    """The trapezoid rule's weights on ``nodes`` (increasing): half of each neighbouring cell,
    a half cell at each end. On evenly spaced nodes the spacing itself (bit for bit what a
    uniform grid always had), on graded ones from their cells."""
    nodes = np.asarray(nodes, float)
    d = np.diff(nodes)
    if np.allclose(d, d[0], rtol=1e-12, atol=0.0):
        w = np.full(nodes.size, d[0])
    else:
        w = np.empty(nodes.size)
        w[1:-1] = 0.5 * (d[1:] + d[:-1])
        w[[0, -1]] = d[0], d[-1]
    w[[0, -1]] *= 0.5
    return w


def graded_arc(n, ratio):
    """``n`` angles on [0, pi], refined toward 0 (the thrust line, where the contact sits): the
    spacing ``ratio`` times finer there than at pi, ``theta/pi = sinh(b s)/sinh(b)`` at uniform s
    with ``cosh(b) = ratio`` (``graded_axis`` mirrored); ``ratio`` 1: uniform. They nest too."""
    if ratio == 1.0:
        return np.linspace(0.0, np.pi, n)
    t = np.pi * (1.0 - graded_axis(1.0, n, ratio)[::-1])
    t[0], t[-1] = 0.0, np.pi
    return t


def graded_axis(length, n, ratio):
    """``n`` nodes on [0, length], refined toward ``length`` (the skirt's free lower edge): the
    spacing ``ratio`` times finer there than at 0, varying smoothly between,
    ``y/length = 1 - sinh(b (1 - s))/sinh(b)`` at uniform s with ``cosh(b) = ratio`` (the first
    cell over the last is about ``ratio``: 3.8 for 4 on 21 nodes); ``ratio`` 1: uniform (``linspace``). Every other node of ``2 n - 1`` nodes of the same ratio is this
    axis, so the graded grids nest as the uniform ones do."""
    if ratio == 1.0:
        return np.linspace(0.0, length, n)
    b = np.arccosh(ratio)
    s = np.linspace(0.0, 1.0, n)
    y = length * (1.0 - np.sinh(b * (1.0 - s)) / np.sinh(b))
    y[0], y[-1] = 0.0, length
    return y

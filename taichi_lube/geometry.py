"""The shapes of the skirt and the bore, hot or cold: what adds to the clearance in the film
thickness (docs/model.md eq. 4, generalised)

    h(theta, y) = c + e(y) cos(theta) + s(theta, y) + b(theta, y) + g_b(y) - g_s(y)

with ``theta`` [rad] from the major-thrust side, ``y`` [m] from the skirt top, all terms [m],
each + where it opens the gap:

- ``s``: the skirt's radial drop from its nominal radius R: the axial profile (the paper's
  polynomial ``skirt.profile``, or a drawn table ``skirt.profile_table`` interpolated by PCHIP,
  which keeps the table's shape: no overshoot between points) plus the ovality, the usual
  diametral coefficient ``skirt.ovality`` = D_thrust - D_pin as (ovality/4)(1 - cos 2 theta),
  plus a table over (theta, y) (``skirt.ovality_table``, bilinear);
- ``b``: the bore's outward radial deviation, ``sum_k a_k(y) cos(k theta) + b_k(y) sin(k theta)``
  over Fourier orders 0 to 12 (``bore.distortion``, a table over height per order, PCHIP in
  height). The half domain keeps the thrust-plane symmetry, so the sine terms need the full one
  (``numerics.domain = "full"``);
- ``g_b - g_s``: thermal growth, bore minus skirt, ``g = alpha r (T(y) - T_ref)`` with the bore's
  radius R + c and the skirt's R; temperatures uniform or tables over height (PCHIP).

Windows and cut-outs (``skirt.windows``, rectangles in (theta, y), on both sides of the thrust
plane; ``skirt.windows_asymmetric`` on one side, theta to 360 deg, full domain) carry no film, as
the pin-boss relief does: ``dry_regions`` lists them all, ``dry_area`` cuts each node's cell at
their edges (the part of the cell on the skirt is what the node carries). On the full domain an ovality table over 0 to 180 deg is mirrored, one
over 0 to 360 deg taken as it is. Table files: a header row naming each column with its unit (``height_mm``,
``drop_um``), one number per cell; errors name the key and the file.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .csvfile import read_rows
from .units import UNITS

MAX_ORDER = 12
"""Highest Fourier order of the bore distortion (what FE bore-distortion exports give)."""


MAX_SHAPE = 1e-3
"""The largest drop, distortion or thermal growth accepted [m]: skirt profiles drop tens of
micrometres, and 1 mm is 30 times a usual clearance."""


class GeometryError(ValueError):
    """A geometry table or setting that cannot be used; the message names the key and the file."""


@dataclass(frozen=True)
class Geometry:
    """The shape terms on a film grid ``theta`` (nt,) x ``y`` (ny,) (module docstring)."""

    skirt_drop: np.ndarray       # s (nt, ny) [m]
    bore_deviation: np.ndarray   # b (nt, ny) [m]
    skirt_growth: np.ndarray     # g_s (ny,) [m]
    bore_growth: np.ndarray      # g_b (ny,) [m]
    skirt_temperature: np.ndarray | None = None     # (ny,) [degC]
    bore_temperature: np.ndarray | None = None      # (ny,) [degC]

    @property
    def film_temperature(self) -> np.ndarray:
        """The film's temperature over height [degC] (ny,): the mean of the skirt's and the
        bore's, the walls it lies between: one temperature across the gap."""
        return 0.5 * (self.skirt_temperature + self.bore_temperature)

    @property
    def gap(self) -> np.ndarray:
        """s + b + g_b - g_s (nt, ny) [m]: all that adds to c + e cos(theta)."""
        return self.skirt_drop + self.bore_deviation + (self.bore_growth - self.skirt_growth)[None, :]

    def hot_clearance(self, c) -> np.ndarray:
        """The running radial clearance over height [m]: c + g_b - g_s."""
        return c + self.bore_growth - self.skirt_growth


def from_case(case, theta, y) -> Geometry:
    theta, y = np.asarray(theta, float), np.asarray(y, float)
    sk, th = case.skirt, case.thermal
    nt, ny = theta.size, y.size
    if sk.profile_table is not None:
        h, d = read_columns(sk.profile_table, "skirt.profile_table", [("height", "length"), ("drop", "length")])
        axial = pchip(h, d, y, "skirt.profile_table", sk.profile_table, sk.length)
    else:
        axial = sk.drop(y)
    drop = np.repeat(axial[None, :], nt, axis=0) + (sk.ovality / 4.0) * (1.0 - np.cos(2.0 * theta))[:, None]
    if sk.ovality_table is not None:
        drop = drop + ovality_table(sk.ovality_table, theta, y, sk.length)
    bore = np.zeros((nt, ny))
    full = case.numerics.domain == "full"
    if case.bore.distortion is not None:
        bore = distortion(case.bore.distortion, theta, y, sk.length, full)
    T_s = _temperature(th.skirt_temperature_table, th.skirt_temperature, th, y, "skirt", sk.length)
    T_b = _temperature(th.bore_temperature_table, th.bore_temperature, th, y, "bore", sk.length)
    R = case.R
    g_s = th.skirt_expansion * R * (T_s - th.reference_temperature)
    g_b = th.bore_expansion * (R + sk.clearance) * (T_b - th.reference_temperature)
    for what, keys, a in (("the skirt's drop", "skirt.profile, profile_table, ovality, ovality_table", drop),
                          ("the bore's distortion", "bore.distortion", bore),
                          ("the thermal growth", "[thermal]", np.concatenate([g_s, g_b]))):
        if not np.abs(a).max() <= MAX_SHAPE:
            raise GeometryError(f"{keys}: {what} reaches {np.abs(a).max() * 1e3:.3g} mm, beyond the "
                                f"{MAX_SHAPE * 1e3:g} mm a skirt's shape or a bore's can mean; expected drops of "
                                "micrometres to tens of micrometres")
    return Geometry(drop, bore, g_s, g_b, T_s, T_b)


# --------------------------------------------------------------------------- regions without film

def dry_regions(case, mirrors=True) -> list:
    """The skirt's regions without film as named rectangles ``(name, theta_1, theta_2, y_1,
    y_2)`` [deg, m] over theta in [0, 360): the pin-boss relief at both bosses, each window and
    (``mirrors``) its mirror image about the thrust plane, each one-sided window as it is."""
    sk, L = case.skirt, case.skirt.length
    mirrored = [("skirt.relief_start/relief_end", sk.relief_start, sk.relief_end, 0.0, L)]
    mirrored += [(f"skirt.windows[{i}]", *w) for i, w in enumerate(sk.windows)]
    out = []
    for name, t1, t2, y1, y2 in mirrored:
        out += [(name, t1, t2, y1, y2)] + ([(name, 360.0 - t2, 360.0 - t1, y1, y2)] if mirrors else [])
    out += [(f"skirt.windows_asymmetric[{i}]", *w) for i, w in enumerate(sk.windows_asymmetric)]
    return out


def cell_edges(nodes, lo=None, hi=None):
    """The edges of the nodes' cells (n + 1,): midway between nodes, and ``lo``/``hi`` at the
    ends (the ends of the span: a half cell there, as the trapezoid rule has it); ``None``: half
    a spacing beyond the end node (a periodic axis, whose end cells are whole)."""
    nodes = np.asarray(nodes, float)
    mid = 0.5 * (nodes[1:] + nodes[:-1])
    first = nodes[0] - 0.5 * (nodes[1] - nodes[0]) if lo is None else lo
    last = nodes[-1] + 0.5 * (nodes[-1] - nodes[-2]) if hi is None else hi
    return np.concatenate([[first], mid, [last]])


def dry_area(theta_edges, y_edges, regions):
    """(nt, ny): the area of each cell ``[theta_edges[i], theta_edges[i+1]] x [y_edges[j],
    y_edges[j+1]]`` [rad m] inside the union of ``regions`` (as ``dry_regions``, angles in deg,
    also taken 360 deg either way, for cells past 0 or 360): exact, an overlap counted once.
    The plane is cut at every cell edge and every region edge; each piece lies wholly inside or
    outside each region and each cell, so summing the dry pieces per cell is exact."""
    te, ye = np.asarray(theta_edges, float), np.asarray(y_edges, float)
    rects = [(np.radians(t1) + s, np.radians(t2) + s, y1, y2) for _, t1, t2, y1, y2 in regions
             for s in (-2 * np.pi, 0.0, 2 * np.pi)]
    rects = [r for r in rects if r[1] > te[0] and r[0] < te[-1] and r[3] > ye[0] and r[2] < ye[-1]]
    out = np.zeros((te.size - 1, ye.size - 1))
    if not rects:
        return out
    tc = np.unique(np.clip(np.concatenate([te, [v for r in rects for v in r[:2]]]), te[0], te[-1]))
    yc = np.unique(np.clip(np.concatenate([ye, [v for r in rects for v in r[2:]]]), ye[0], ye[-1]))
    tm, ym = 0.5 * (tc[1:] + tc[:-1]), 0.5 * (yc[1:] + yc[:-1])
    dry = np.zeros((tm.size, ym.size), bool)
    for t1, t2, y1, y2 in rects:
        dry |= ((tm > t1) & (tm < t2))[:, None] & ((ym > y1) & (ym < y2))[None, :]
    piece = np.outer(np.diff(tc), np.diff(yc)) * dry
    # the cell each piece lies in, by its left end (a sliver's midpoint can round onto the last edge)
    it = np.searchsorted(te, tc[:-1], side="right") - 1
    jy = np.searchsorted(ye, yc[:-1], side="right") - 1
    np.add.at(out, (it[:, None], jy[None, :]), piece)
    return out


def edges_between_nodes(regions, theta_deg, y, full=False):
    """The region edges that fall between two nodes of the grid [(region name, edge, value
    with its unit)]: there the film's p = 0 edge sits up to half a cell from the region's edge,
    an error of first order in the grid, where an edge on a node gives second order (docs/model.md
    s. 1). Angle edges are compared over the domain's span (0-180 deg or 0-360 deg); give the
    regions without their mirror images (``dry_regions(case, mirrors=False)``): on the
    symmetric nodes an image's edge is on a node where the original's is."""
    theta_deg, y = np.asarray(theta_deg, float), np.asarray(y, float)
    top = 360.0 if full else 180.0
    out = []
    for name, t1, t2, y1, y2 in regions:
        for what, v, nodes, unit in (("theta_1", t1, theta_deg, "deg"), ("theta_2", t2, theta_deg, "deg"),
                                      ("y_1", y1, y, "m"), ("y_2", y2, y, "m")):
            if unit == "deg":
                if not 0.0 < v < top:
                    continue        # a region's edge on the domain's end
                tol = 1e-9
            else:
                if not y[0] < v < y[-1]:
                    continue        # the skirt's own edge
                tol = 1e-9 * (y[-1] - y[0])
            if np.min(np.abs(nodes - v)) > tol:
                out.append((name, what, f"{v:g} deg" if unit == "deg" else f"{v * 1e3:g} mm"))
    return out


# --------------------------------------------------------------------------- tables

def read_columns(path, key, columns, optional=()):
    """Read the CSV ``path`` whose header names ``columns`` [(name, dimension or None)] in that
    order: ``name_<unit>`` for a dimension, ``name`` alone for None. ``optional``: further
    (name, dimension) columns that may follow (None where absent). Returns SI arrays, one per
    column. Errors are GeometryErrors naming ``key`` and the file."""
    where = f"{key}={str(path)!r}"
    expected = ", ".join(n if d is None else f"{n}_<unit>" for n, d in columns)
    rows = read_rows(path, where, f"a CSV table '{expected}'", GeometryError)
    if not rows:
        raise GeometryError(f"{where}: empty; expected a header '{expected}' and rows")
    header = [h.strip() for h in rows[0]]
    spec = list(columns) + [c for k, c in enumerate(optional) if len(header) > len(columns) + k]
    if len(header) < len(columns):
        raise GeometryError(f"{where}: its header has {len(header)} column(s): expected '{expected}'")
    scales = []
    for i, (name, dim) in enumerate(spec):
        h = header[i]
        base, _, unit = h.partition("_")
        if base.lower() != name or (dim is None) != (unit == ""):
            want = name if dim is None else f"{name}_<unit>"
            raise GeometryError(f"{where}: column {i + 1} is not {want!r} ({expected})")
        if dim is None:
            scales.append((1.0, 0.0))
            continue
        if unit not in UNITS or UNITS[unit][0] != dim:
            raise GeometryError(f"{where}: column {i + 1} ({name}) has no {dim} unit; expected "
                                f"{name}_<unit> with one of {', '.join(u for u, v in UNITS.items() if v[0] == dim)}")
        scales.append((UNITS[unit][1], -273.15 if unit == "K" else 0.0))
    n = len(spec)
    try:
        data = np.array([[float(v) for v in r[:n]] for r in rows[1:]], float)
    except ValueError:
        raise GeometryError(f"{where}: every row needs {n} numbers ({expected})") from None
    if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] < n:
        raise GeometryError(f"{where}: {max(len(rows) - 1, 0)} row(s) of {n} numbers; at least 2 rows are needed")
    bad = ~np.isfinite(data).all(axis=1)
    if bad.any():
        raise GeometryError(f"{where}: NaN or infinite value in row {int(np.argmax(bad)) + 2}")
    out = [data[:, i] * f + off for i, (f, off) in enumerate(scales)]
    for (name, dim), col in zip(spec, out):
        if dim == "temperature" and (col < -273.15).any():
            raise GeometryError(f"{where}: column {name} goes below absolute zero in row {int(np.argmax(col < -273.15)) + 2}")
    return out + [None] * (len(columns) + len(optional) - n)


def _heights(h, key, path, L):
    where = f"{key}={str(path)!r}"
    if np.any(np.diff(h) <= 0):
        i = int(np.argmax(np.diff(h) <= 0))
        raise GeometryError(f"{where}: heights must increase; {h[i + 1] * 1e3:g} mm follows {h[i] * 1e3:g} mm")
    if h[0] > 1e-9 * L or h[-1] < L * (1 - 1e-9):
        raise GeometryError(f"{where}: heights {h[0] * 1e3:g} to {h[-1] * 1e3:g} mm must cover the skirt, 0 to "
                            f"{L * 1e3:g} mm")


def pchip(h, v, y, key, path, L):
    """``v(h)`` at ``y`` [m] by PCHIP (linear between two points): shape-preserving, and exact at
    the table's points."""
    from scipy.interpolate import PchipInterpolator

    _heights(h, key, path, L)
    if h.size == 2:
        return np.interp(y, h, v)
    return PchipInterpolator(h, v)(np.clip(y, h[0], h[-1]))


def ovality_table(path, theta, y, L):
    from scipy.interpolate import RegularGridInterpolator

    key = "skirt.ovality_table"
    t, h, d = read_columns(path, key, [("theta", "angle"), ("height", "length"), ("drop", "length")])
    ts, hs = np.unique(t), np.unique(h)
    where = f"{key}={str(path)!r}"
    if ts.size < 2 or hs.size < 2 or ts.size * hs.size != t.size:
        raise GeometryError(f"{where}: expected a full grid of theta x height ({ts.size} x {hs.size} values, "
                            f"{t.size} rows)")
    grid = np.full((ts.size, hs.size), np.nan)
    grid[np.searchsorted(ts, t), np.searchsorted(hs, h)] = d
    if np.isnan(grid).any():
        raise GeometryError(f"{where}: a theta x height pair appears twice; expected each once")
    if ts[0] > 1e-9 or ts[-1] < 180.0 - 1e-9 or ts[-1] > 360.0 + 1e-9:
        raise GeometryError(f"{where}: theta {ts[0]:g} to {ts[-1]:g} deg must cover 0 to 180 deg (mirrored about "
                            "the thrust plane) or 0 to 360 deg")
    _heights(hs, key, path, L)
    f = RegularGridInterpolator((np.radians(ts), hs), grid)
    theta = np.asarray(theta, float)
    if ts[-1] < 360.0 - 1e-9:
        theta = np.minimum(theta, 2.0 * np.pi - theta)       # the half table, mirrored
    TH, Y = np.meshgrid(np.clip(theta, np.radians(ts[0]), np.radians(ts[-1])), np.clip(y, hs[0], hs[-1]),
                        indexing="ij")
    return f(np.column_stack([TH.ravel(), Y.ravel()])).reshape(TH.shape)


def distortion(path, theta, y, L, full=False):
    """``sum_k a_k(y) cos(k theta) + b_k(y) sin(k theta)`` [m] from the bore-distortion table
    (module docstring); the sine terms only on the ``full`` domain."""
    key = "bore.distortion"
    where = f"{key}={str(path)!r}"
    h, order, a, b = read_columns(path, key, [("height", "length"), ("order", None), ("cos", "length")],
                                  optional=[("sin", "length")])
    if np.any(order != np.round(order)) or order.min() < 0 or order.max() > MAX_ORDER:
        bad = order[(order != np.round(order)) | (order < 0) | (order > MAX_ORDER)][0]
        raise GeometryError(f"{where}: order {bad:g}: expected whole orders 0 to {MAX_ORDER}")
    if b is not None and np.any(b != 0) and not full:
        raise GeometryError(f"{where}: sin terms are not zero: the half-domain film keeps the thrust-plane "
                            "symmetry, so the bore's deviation must be even in theta (cos terms only); set "
                            "numerics.domain = \"full\" for an asymmetric bore")
    out = np.zeros((theta.size, y.size))
    for k in np.unique(order).astype(int):
        sel = order == k
        out += np.cos(k * theta)[:, None] * pchip(h[sel], a[sel], y, key, path, L)[None, :]
        if b is not None and np.any(b[sel] != 0):
            out += np.sin(k * theta)[:, None] * pchip(h[sel], b[sel], y, key, path, L)[None, :]
    return out


def _temperature(table, value, th, y, part, L):
    if table is not None:
        key = f"thermal.{part}_temperature_table"
        h, T = read_columns(table, key, [("height", "length"), ("temperature", "temperature")])
        return pchip(h, T, y, key, table, L)
    return np.full(y.size, th.reference_temperature if value is None else value)

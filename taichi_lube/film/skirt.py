"""The skirt film: grid, film thickness, the loads the film puts on the piston, and the
largest mean of a field over a patch of fixed size (``PatchMean``, grid-independent).

Grid: ``theta`` over the half circumference [0, pi] (rad; 0 = major-thrust side), ``y`` [m]
along the skirt from its top edge (0) to its bottom edge (L); arrays are (n_theta, n_y) with
x = R theta as the solver's first axis. Loads are twice the half-domain integrals (symmetry
about the thrust plane), with trapezoid weights. On the full domain (``numerics.domain =
"full"``) ``theta`` covers [0, 2 pi) at the same spacing, periodic, and the loads are its
integrals once (their components along the pin axis are the pin's to carry, not the model's).

Regions without film (the pin-boss relief, windows; ``geometry.dry_regions``): each node
carries the part of its cell that lies on the skirt (``SkirtGrid.area``, cut exactly at the
regions' edges). A node whose cell lies wholly in a region has no film (``relief``); a node
whose cell reaches into one (``rim``) holds p = 0, the region's pressure, and carries contact
and shear on its part of the cell. Where a region's edge falls on a node (the default relief on
the default grids), that node holds p = 0 on the edge itself and the loads converge at second
order; an edge between nodes puts p = 0 up to half a cell off, first order, which ``taichi-lube
check`` points out. (Holding p = 0 only from the first node inside the region instead gives the
film up to a cell more than the skirt has: the film's load a few per cent too large on 37
angles, and the contact, the difference between the side force and the film's load, a quarter
to two thirds too small.)

Frames (docs/cycle.md): lateral X + toward the anti-thrust side, axial Z + up, moments
counter-clockwise in the X-Z plane about the pin axis (+ raises the tilt (e_b - e_t)/L).
A skirt point at theta sits at X = -R cos(theta); the film pushes it by p cos(theta) dA in +X.
In the piston frame the cylinder barrel slides along +y (downward) at the piston's upward speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import geometry
from ..grid import graded_arc, graded_axis, trapezoid_weights, window_means


@dataclass(frozen=True)
class SkirtGrid:
    """Built once per analysis."""

    theta: np.ndarray      # (nt,) rad
    y: np.ndarray          # (ny,) m
    R: float
    L: float
    f: np.ndarray          # (nt, ny) shape terms [m]: skirt drop, bore deviation, thermal growth (geometry.py)
    relief: np.ndarray     # (nt, ny) bool: the node's cell lies wholly in the relief or a window: no film
    area: np.ndarray       # (nt, ny) the part of each node's trapezoid cell on the skirt [m^2]
    geometry: object = None  # the geometry.Geometry that f is made of
    full: bool = False     # theta over the full circumference, periodic (else the half, mirrored)
    rim: np.ndarray | None = None   # (nt, ny) bool: the cell reaches into a region: p = 0 held there

    @property
    def held(self) -> np.ndarray:
        """The nodes where the film's p = 0 is held (the film problem's ``fixed``): the regions'
        nodes and their rims."""
        return self.relief if self.rim is None else self.relief | self.rim

    @property
    def mirror(self) -> float:
        """What the domain's integrals count for the whole skirt: 2 on the half domain, 1 on the full."""
        return 1.0 if self.full else 2.0

    @property
    def dx(self) -> float:
        return self.R * (self.theta[1] - self.theta[0])

    @property
    def dy(self) -> float:
        """The axial spacing [m]; on a graded axis the first cell's (the film problem's reference)."""
        return self.y[1] - self.y[0]

    @property
    def graded(self) -> bool:
        """Whether the axial nodes are not evenly spaced (``numerics.axial_grading`` above 1)."""
        return not np.allclose(np.diff(self.y), self.y[1] - self.y[0], rtol=1e-12, atol=0.0)

    @property
    def graded_theta(self) -> bool:
        """Whether the angles are not evenly spaced (``numerics.theta_grading`` above 1)."""
        return not np.allclose(np.diff(self.theta), self.theta[1] - self.theta[0], rtol=1e-12, atol=0.0)

    @classmethod
    def from_case(cls, case) -> "SkirtGrid":
        nt, ny = case.numerics.grid_theta, case.numerics.grid_axial
        sk = case.skirt
        full = case.numerics.domain == "full"
        theta = graded_arc(nt, case.numerics.theta_grading)
        if full:            # the same nodes and their mirror images, 2 (nt - 1) of them, periodic
            theta = np.arange(2 * (nt - 1)) * (np.pi / (nt - 1))
            nt = theta.size
        y = graded_axis(sk.length, ny, case.numerics.axial_grading)
        geo = geometry.from_case(case, theta, y)
        # a periodic arc has no ends: every node its whole cell
        wt = np.full(nt, theta[1] - theta[0]) if full else trapezoid_weights(theta)
        cell = case.R * np.outer(wt, trapezoid_weights(y))
        te = geometry.cell_edges(theta, None, None) if full else geometry.cell_edges(theta, 0.0, np.pi)
        dry = case.R * geometry.dry_area(te, geometry.cell_edges(y, 0.0, sk.length), geometry.dry_regions(case))
        tiny = 1e-9 * cell
        relief, rim = dry >= cell - tiny, dry > tiny
        rim &= ~relief
        area = np.where(relief, 0.0, np.where(rim, cell - dry, cell))
        free = int((~(relief | rim)).sum())
        if free < 3 * ny:
            raise geometry.GeometryError(
                f"skirt.relief_start/relief_end and skirt.windows: leave {free} of {relief.size} film nodes "
                "on the skirt; expected a skirt that carries a film (less relief, smaller windows)")
        return cls(theta, y, case.R, sk.length, geo.gap, relief, area, geo, full, rim)

    def thickness(self, c, e_t, e_b):
        """h(theta, y) [m] = c + (e_t + (e_b - e_t) y/L) cos(theta) + f(theta, y) (docs/model.md eq. 4,
        with the shape terms of ``taichi_lube.geometry``)."""
        e = e_t + (e_b - e_t) * self.y / self.L
        return c + np.outer(np.cos(self.theta), e) + self.f


@dataclass(frozen=True)
class PatchMean:
    """The largest mean of a nodal field over a square patch of side ``size`` [m] on the skirt
    (arc length R theta by axial length y), over the patch's positions: centres every
    ``PATCH_CENTRES`` over the half circumference (the field even about theta = 0 and pi, the
    thrust plane) and along the skirt with the patch within 0 <= y <= L. The field is read as its
    bilinear interpolant, so the measure does not depend on the grid but through the field. A
    load carried along the free edge has a nodal maximum that grows as the edge row narrows with
    the grid; its patch mean converges (README, grid study). Built once per analysis."""

    size: float
    along_theta: np.ndarray     # (centres, nt): the means over arc-length windows
    along_y: np.ndarray         # (centres, ny): the means over axial windows

    @classmethod
    def on(cls, grid: SkirtGrid, size: float) -> "PatchMean":
        if not 0.0 < size <= grid.L:
            raise ValueError(f"patch size {size!r} m: expected 0 < size <= the skirt length {grid.L:g} m")
        s = grid.R * grid.theta
        nt_c, ny_c = PATCH_CENTRES
        if grid.full:
            along = window_means(s, size, np.linspace(0.0, 2.0 * np.pi * grid.R, 2 * nt_c - 2, endpoint=False),
                                 period=2.0 * np.pi * grid.R)
        else:
            along = window_means(s, size, np.linspace(s[0], s[-1], nt_c), even=True)
        return cls(size, along,
                   window_means(grid.y, size, np.linspace(grid.y[0] + 0.5 * size, grid.y[-1] - 0.5 * size, ny_c)))

    def __call__(self, field) -> float:
        """The largest patch mean of ``field`` (nt, ny), in its units."""
        return float(np.max(self.along_theta @ field @ self.along_y.T))


PATCH_CENTRES = (361, 141)
"""Patch centres over the half circumference and along the skirt: 0.5 deg and L/140 apart, fine
against a patch of millimetres, and the same on every grid."""


@dataclass(frozen=True)
class FilmLoads:
    """Loads of the film on the piston [N, N m]."""

    F: float        # lateral force, + toward anti-thrust
    M: float        # moment about the pin axis
    F_f: float      # axial friction force, + up
    M_f: float      # moment of the friction force about the pin axis


def film_loads(grid: SkirtGrid, p, g, h, viscosity, v, a, pin_offset, shear=None) -> FilmLoads:
    """Pressure and shear loads of one film state.

    ``v`` [m/s]: the barrel's velocity along +y in the piston frame (the piston's upward
    speed). ``shear``: the waviness model's :class:`~taichi_lube.film.flow_factors.ShearFactors`
    at ``h`` (None: smooth). The axial traction on the piston along +y is the momentum balance
    of the film column, the liner's shear stress (eq. 14) minus ``h dp/dy``:

        tau = g (mu v/h)(phi_f + phi_fs) - (h/2)(2 - phi_fp) dp/dy

    which is the wall shear ``g mu v/h - (h/2) dp/dy`` of a smooth skirt, and on a wavy skirt
    includes the pressure on the ridges' flanks. A cavity shears only its fraction g of the gap.
    """
    A = grid.mirror * grid.area
    cos = np.cos(grid.theta)[:, None]
    lever = (grid.y - a)[None, :]
    F = float(np.sum(A * p * cos))
    M = float(np.sum(A * p * cos * lever))
    dpdy = np.gradient(p, grid.y if grid.graded else grid.dy, axis=1)
    if shear is None:
        couette, poiseuille = 1.0, 1.0
    else:
        couette, poiseuille = shear.phi_f + shear.phi_fs, 2.0 - shear.phi_fp
    tau = g * viscosity * v / h * couette - 0.5 * h * poiseuille * dpdy
    Fz = -A * tau                                   # on the piston, axial, + up
    F_f = float(np.sum(Fz))
    M_f = float(np.sum(Fz * (-grid.R * cos - pin_offset)))
    return FilmLoads(F, M, F_f, M_f)

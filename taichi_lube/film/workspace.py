"""The arrays the film's kernels run on, owned by the problem that solves.

Building a Taichi argument pack costs 0.4 to 0.8 ms in Taichi 1.7.4, as much as a whole solve
on the engine cycle's grids, so a :class:`Workspace` builds its packs once, on arrays that live
as long as it does, and each solve copies its coefficients into them: a pack refers to its
arrays' memory, so an in-place copy is seen by the next launch, and what a kernel writes
lands in the array. A ``FilmProblem`` keeps one workspace per Taichi runtime (its grid is
fixed; ``workspace_of``); nothing is shared between problems. It holds

- the single-grid solve's state and coefficients (``load``, ``result``): numpy arrays the
  kernels take in place on the CPU, Taichi ndarrays on a GPU (one copy in, one out per solve);
- the host paths' arrays, numpy on any arch: the ``Film`` of the residual field and the
  linearisation (``host_film``), and ``fill_stencil``'s one array, coefficients in and
  stencil out (``fill_stencil``);
- the multigrid levels with their packs (``levels``, kept by ``multigrid.solve_multigrid``).

Whatever leaves the workspace is copied out, since the next solve overwrites it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import runtime
from . import tolerances as T
from .balance import film_pack

_COEFFICIENTS = ("kx", "ky", "hx", "hy", "sq", "s0", "fixed")


def _arrays(shape, device: bool) -> dict:
    import taichi as ti

    nx, ny = shape
    shapes = dict(p=(nx, ny), g=(nx, ny), kx=(nx + 1, ny), ky=(nx, ny + 1), hx=(nx + 1, ny), hy=(nx, ny + 1),
                  sq=(nx, ny), s0=(nx, ny), fixed=(nx, ny))
    if device:
        return {k: ti.ndarray(ti.i32 if k == "fixed" else ti.f64, shape=s) for k, s in shapes.items()}
    return {k: np.zeros(s, np.int32 if k == "fixed" else np.float64) for k, s in shapes.items()}


def put(dst, src):
    """Copy the host array ``src`` into ``dst`` in place: a numpy array or a Taichi ndarray."""
    if isinstance(dst, np.ndarray):
        np.copyto(dst, src)
    else:
        dst.from_numpy(np.ascontiguousarray(src))


class Workspace:
    """The kernels' arrays and argument packs of one grid shape and one Taichi runtime."""

    def __init__(self, shape, device: bool):
        nx, ny = shape
        self.device = device
        self.serial = not device and nx * ny < T.PARALLEL_MIN_NODES
        """Whether the host paths' kernels run on one thread (the ``serial`` of ``fill_stencil``)."""
        self.arrays = _arrays(shape, device)
        self.host = _arrays(shape, False)
        self.stencil = np.zeros((17, nx + 1, ny + 1))
        """``kernels.fill_stencil``'s array: the coefficients in, the stencil out."""
        self.neighbours = np.zeros((4, max(nx, ny)), np.int32)
        """Its iw, ie (the first nx) and js, jn (the first ny)."""
        self.levels = {}
        """The multigrid levels, per ``device`` flag (``multigrid.solve_multigrid``)."""
        self._packs = {}
        self._launches = {}
        self._listed = None

    def listed(self):
        """The arrays for the free nodes' terms and neighbours of the CPU's SOR paths
        (``kernels.reynolds_solve_serial``, ``kernels.list_terms``), made on first use: host
        arrays, as those paths run on the CPU alone."""
        if self._listed is None:
            n = self.host["p"].size
            self._listed = (np.zeros((n, 11)), np.zeros((n, 6), np.int32))
        return self._listed

    def prepared(self, kernel):
        """``kernel`` as a :class:`~taichi_lube.runtime.PreparedLaunch` of this workspace:
        launched on its arrays and packs, it skips Taichi's per-call argument handling."""
        got = self._launches.get(kernel)
        if got is None:
            got = self._launches[kernel] = runtime.PreparedLaunch(kernel)
        return got

    def _film(self, which: str, d):
        """The ``Film`` pack on the arrays ``which`` ("arrays" or "host"), built once for d's
        scalars (the problem's: a pack keeps the scalars it was built with)."""
        scalars = (d.x.d, d.y.d, d.g_in, d.p_cav)
        got = self._packs.get(which)
        if got is None or got[0] != scalars:
            a = getattr(self, which)
            view = replace(d, **{k: a[k] for k in _COEFFICIENTS})
            got = self._packs[which] = (scalars, film_pack(view, a["p"], a["g"]))
        return got[1]

    def load(self, d, p, g):
        """Copy the discretisation and the start (p, g) in; returns the solve's ``Film`` pack."""
        for k in _COEFFICIENTS:
            put(self.arrays[k], getattr(d, k))
        put(self.arrays["p"], p)
        put(self.arrays["g"], g)
        return self._film("arrays", d)

    def result(self):
        """(p, g) of the last solve, as new host arrays."""
        p, g = self.arrays["p"], self.arrays["g"]
        if self.device:
            return p.to_numpy(), g.to_numpy()
        return p.copy(), g.copy()

    def host_film(self, d, p, g):
        """The host paths' ``Film`` pack, holding d's coefficients and the state (p, g)."""
        a = self.host
        for k in _COEFFICIENTS:
            np.copyto(a[k], getattr(d, k))
        np.copyto(a["p"], p)
        np.copyto(a["g"], g)
        return self._film("host", d)

    def fill_stencil(self, d):
        """``kernels.fill_stencil`` on d's coefficients: (the stencil's planes (11, nx, ny), the
        neighbours (4, max(nx, ny))), new arrays."""
        from . import kernels

        A = self.stencil
        for k, name in enumerate(kernels.STENCIL_INPUTS):
            v = getattr(d, name)
            A[k, :v.shape[0], :v.shape[1]] = v
        kernels.fill_stencil(A, self.neighbours, int(d.x.periodic), int(d.y.periodic), 1.0 / d.x.d, 1.0 / d.y.d,
                             d.g_in, self.serial)
        nx, ny = d.fixed.shape
        return A[len(kernels.STENCIL_INPUTS):, :nx, :ny].copy(), self.neighbours.copy()


def workspace_of(cache: dict | None, shape) -> Workspace:
    """The workspace in ``cache`` (a problem's; None: one for this call alone) for the Taichi
    runtime in force and this ``shape`` (a workspace's arrays have one); one of an earlier runtime is dropped, its arrays and packs belonging to a
    Taichi program that is gone."""
    gen = runtime.generation()
    if cache is None:
        return Workspace(shape, gen[0].arch != "cpu")
    key = (gen, tuple(shape))
    ws = cache.get(key)
    if ws is None:
        for k in [k for k in cache if k[0] != gen]:
            del cache[k]
        ws = cache[key] = Workspace(shape, gen[0].arch != "cpu")
    return ws

"""The arrays a single-grid Taichi solve runs on, owned by the problem that solves.

A ``FilmProblem`` keeps one :class:`Workspace` per runtime configuration (its grid is fixed), so
the many solves of an analysis reuse one set of arrays and one kernel argument pack (building a
pack costs about two kernel launches; the cycle's solves are a few launches each). On the CPU the
arrays are numpy arrays the kernels take in place; on a GPU, Taichi ndarrays (one copy in, one
copy out per solve). A Taichi runtime restarted with other settings invalidates both, so the
key is the ``runtime.RuntimeConfig``, passed by the solver.
"""

from __future__ import annotations

import numpy as np

from .discretisation import Discretisation, film_pack

_NAMES = ("p", "g", "kx", "ky", "hx", "hy", "sq", "s0", "fixed")


class Workspace:
    """Device arrays (or, on the CPU, host arrays) of one grid shape and one runtime."""

    def __init__(self, shape, device: bool):
        import taichi as ti

        nx, ny = shape
        shapes = dict(p=(nx, ny), g=(nx, ny), kx=(nx + 1, ny), ky=(nx, ny + 1), hx=(nx + 1, ny),
                      hy=(nx, ny + 1), sq=(nx, ny), s0=(nx, ny), fixed=(nx, ny))
        self.device = device
        self.arrays = {}
        for name, s in shapes.items():
            dtype = np.int32 if name == "fixed" else np.float64
            self.arrays[name] = (ti.ndarray(ti.i32 if name == "fixed" else ti.f64, shape=s) if device
                                 else np.zeros(s, dtype))
        self._pack = None
        self._scalars = None

    def load(self, d: Discretisation, p, g):
        """Copy the discretisation and the start (p, g) in; returns the kernels' ``Film`` pack."""
        values = dict(p=p, g=g, kx=d.kx, ky=d.ky, hx=d.hx, hy=d.hy, sq=d.sq, s0=d.s0, fixed=d.fixed)
        for name in _NAMES:
            if self.device:
                self.arrays[name].from_numpy(np.ascontiguousarray(values[name]))
            else:
                np.copyto(self.arrays[name], values[name])
        scalars = (d.x.d, d.y.d, d.g_in, d.p_cav)
        if self._pack is None or scalars != self._scalars:
            a = self.arrays
            view = Discretisation(a["kx"], a["ky"], a["hx"], a["hy"], a["sq"], a["s0"], a["fixed"], d.p_fixed, d.x,
                                  d.y, d.g_in, d.mode, d.p_cav, d.clip, d.scale)
            self._pack, self._scalars = film_pack(view, a["p"], a["g"]), scalars
        return self._pack

    def result(self):
        """(p, g) of the last solve, as new host arrays (the workspace is reused)."""
        p, g = self.arrays["p"], self.arrays["g"]
        if self.device:
            return p.to_numpy(), g.to_numpy()
        return p.copy(), g.copy()


def workspace_of(cache: dict, shape, config) -> Workspace:
    """The workspace in ``cache`` (a problem's) for ``config`` (a ``runtime.RuntimeConfig``);
    one of another runtime is dropped, its arrays belonging to a Taichi program that is gone."""
    ws = cache.get(config)
    if ws is None:
        cache.clear()
        ws = cache[config] = Workspace(shape, config.arch != "cpu")
    return ws

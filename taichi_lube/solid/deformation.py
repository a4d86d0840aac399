"""Elastic deformation of the skirt and the cylinder by influence sums (docs/model.md section 6).

Vectors are film-grid fields flattened in C order over ``(theta, y)``; forces are nodal,
``F = p * A`` [N] with ``A`` the half-domain area weights; displacements [m] open the gap
where positive:

    d_s = C_s (p_h A)      skirt, under the film pressure
    d_c = C_c (P_c A)      cylinder barrel, under the contact pressure

``InfluenceSum`` is the operator ``x -> C x``, by one of three methods (measured in
``benchmarks/bench_elastic.py``): ``numpy`` (BLAS), ``taichi`` (a dense kernel, one thread per
row) or ``lowrank`` (a truncated SVD, rank chosen so the spectral error
``sigma_{r+1}/sigma_1`` is at most ``lowrank_tol``; the error is reported). ``Elasticity``
holds both operators of a case and builds or imports the matrices.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..grid import graded_arc, graded_axis, tensor_interpolation

METHODS = ("auto", "numpy", "taichi", "lowrank")
AUTO_LOWRANK_NODES = 2000
"""``method = "auto"`` on a CPU truncates matrices of at least this many nodes (``lowrank`` at
``lowrank_tol``; its error is reported); smaller ones are summed densely by BLAS."""


class InfluenceSum:
    """``y = C x`` for a dense compliance ``C`` (n, n) [m/N]."""

    def __init__(self, C, method="auto", lowrank_tol=1e-3):
        C = np.ascontiguousarray(C, dtype=np.float64)
        if C.ndim != 2 or C.shape[0] != C.shape[1]:
            raise ValueError(f"C: expected a square matrix, got shape {C.shape}")
        if method not in METHODS:
            raise ValueError(f"method={method!r}: expected one of {', '.join(METHODS)}")
        if method == "auto":
            # BLAS beat the dense kernel on the CPU (README, performance); a GPU arch runs it.
            # Large matrices are truncated: the sum is bound by memory bandwidth, and at 1e-3 a
            # 2993-node compliance keeps rank 380, and its sum takes 0.9 ms against about 5
            from .. import runtime

            method = "taichi" if runtime.ensure_init().arch != "cpu" else (
                "lowrank" if C.shape[0] >= AUTO_LOWRANK_NODES else "numpy")
        if method == "lowrank" and not 0.0 < lowrank_tol < 1.0:
            raise ValueError(f"lowrank_tol={lowrank_tol!r}: expected a number in (0, 1)")
        self.C = C
        self.method = method
        self.lowrank_tol = lowrank_tol
        self._lowrank = None        # (US, Vt, rank, error), truncated on first use

    def _truncated(self):
        """The truncated SVD of a ``lowrank`` sum (built on first use: summed operators built
        from parts never truncate the parts)."""
        if self._lowrank is None:
            U, S, Vt = np.linalg.svd(self.C)
            if S[0] == 0.0:
                r = 1
            else:
                rel = S / S[0]
                r = int(np.searchsorted(-rel, -self.lowrank_tol, side="right"))  # sigma_r/sigma_1 > tol
                r = max(1, min(r, S.size))
            err = float(S[r] / S[0]) if r < S.size and S[0] > 0 else 0.0
            self._lowrank = (np.ascontiguousarray(U[:, :r] * S[:r]), np.ascontiguousarray(Vt[:r]), r, err)
        return self._lowrank

    @property
    def rank(self) -> int:
        return self._truncated()[2] if self.method == "lowrank" else self.C.shape[0]

    @property
    def error(self) -> float:
        """The spectral error sigma_{r+1}/sigma_1 of the truncation (0 when not truncated)."""
        return self._truncated()[3] if self.method == "lowrank" else 0.0

    @property
    def n(self) -> int:
        return self.C.shape[0]

    @property
    def nbytes(self) -> int:
        """Bytes held: the matrix (kept for blocks and the spectrum) and any truncated factors."""
        lr = self._lowrank
        return self.C.nbytes + (0 if lr is None else lr[0].nbytes + lr[1].nbytes)

    def __call__(self, x):
        x = np.ascontiguousarray(x, dtype=np.float64).ravel()
        if self.method == "numpy":
            return self.C @ x
        if self.method == "lowrank":
            US, Vt = self._truncated()[:2]
            return US @ (Vt @ x)
        return self._taichi(x)

    def submatrix(self, rows, cols):
        """``C[rows][:, cols]`` (flat node indices; a slice for all)."""
        return self.C[rows][:, cols] if isinstance(rows, slice) else self.C[np.ix_(rows, cols)]

    def columns(self, cols):
        """``C[:, cols]`` (n, len(cols))."""
        return self.C[:, cols]

    def dense(self):
        return self.C

    def plus(self, other):
        """The operator of ``C + other.C``, by this one's method: one matvec (bound by memory
        bandwidth, so summing the matrices once halves its cost), one truncation of the sum."""
        if not isinstance(other, InfluenceSum) or other.method != self.method:
            return SumOfSums(self, other)
        return InfluenceSum(self.C + other.C, self.method, self.lowrank_tol)

    def spectrum(self, tol):
        """A low-rank factor ``(V (n, r), s (r,))`` with ``C[:, j] ~ V diag(s) V[j]`` for every
        loaded node j (a non-zero column): the eigenpairs of the loaded block with
        ``s >= tol * s_max``, extended to every row by ``V = C[:, loaded] V_l / s`` (the rows of
        unloaded nodes still move)."""
        loaded = np.flatnonzero(np.any(self.C != 0.0, axis=0))
        s, Vl = np.linalg.eigh(0.5 * (self.submatrix(loaded, loaded) + self.submatrix(loaded, loaded).T))
        keep = s >= tol * s[-1]
        s, Vl = s[keep], Vl[:, keep]
        return np.ascontiguousarray(self.C[:, loaded] @ Vl / s), s

    def factors(self, tol):
        """``(None, V, s)``: :meth:`spectrum` in the form of :meth:`InterpolatedSum.factors`."""
        return (None, *self.spectrum(tol))

    def _taichi(self, x):
        from .. import runtime
        from . import kernels

        cfg = runtime.ensure_init()
        if cfg.arch == "cpu":
            y = np.empty(self.C.shape[0])
            kernels.dense_matvec(self.C, x, y)
            return y
        import taichi as ti

        # the device copy of C is kept with the runtime that made it: a restart frees it
        dev = getattr(self, "_dev", None)
        if dev is None or dev[0] != runtime.generation():
            C = ti.ndarray(ti.f64, shape=self.C.shape)
            C.from_numpy(self.C)
            dev = self._dev = (runtime.generation(), C, ti.ndarray(ti.f64, shape=(self.C.shape[1],)),
                               ti.ndarray(ti.f64, shape=(self.C.shape[0],)))
        _, C, xd, yd = dev
        xd.from_numpy(x)
        kernels.dense_matvec(C, xd, yd)
        return yd.to_numpy()


class InterpolatedSum:
    """``y = P (C_fe (P^T x))``: the compliance of an FE model on its own grid, coarser than the
    film's. ``P`` (n, n_fe), sparse, interpolates the FE grid's openings onto the film nodes, and
    its transpose gathers the film's nodal forces onto the FE nodes (virtual work, as for an
    imported matrix). ``core`` is the FE grid's dense :class:`InfluenceSum`; ``loaded`` (n,) the
    film nodes that carry a load (the pin-boss relief does not).

    Memory and work are O(n_fe^2 + n), independent of the film grid; there is no truncation: this
    is the FE model's compliance exactly, at the FE model's own resolution (its error against a
    finer FE grid is measured in the README).
    """

    def __init__(self, P, core: InfluenceSum, loaded=None):
        import scipy.sparse as sp

        self.P = sp.csr_matrix(P)
        self.PT = self.P.T.tocsr()
        self.core = core
        n = self.P.shape[0]
        self.loaded = np.ones(n) if loaded is None else np.asarray(loaded, float).ravel()
        self.method = f"interpolated:{core.method}"

    rank = property(lambda self: self.core.rank)
    error = property(lambda self: self.core.error)     # read lazily: a lowrank core truncates on first use

    @property
    def n(self) -> int:
        return self.P.shape[0]

    @property
    def nbytes(self) -> int:
        return self.core.nbytes + self.P.data.nbytes + self.P.indices.nbytes + self.PT.data.nbytes

    def __call__(self, x):
        x = np.ascontiguousarray(x, dtype=np.float64).ravel()
        return self.P @ self.core(self.PT @ (x * self.loaded))

    def _gather(self, cols):
        """``P^T`` restricted to ``cols``, loads masked: (n_fe, len(cols)) dense."""
        return (self.P[cols].multiply(self.loaded[cols][:, None])).T.toarray()

    def submatrix(self, rows, cols):
        Pr = self.P if isinstance(rows, slice) else self.P[rows]
        return np.asarray(Pr @ (self.core.dense() @ self._gather(cols)))

    def columns(self, cols):
        return self.submatrix(slice(None), cols)

    def dense(self):
        return self.columns(np.arange(self.n))

    def plus(self, other):
        if isinstance(other, InterpolatedSum) and other.P.shape == self.P.shape and (
                other.P is self.P or (other.P != self.P).nnz == 0):
            return InterpolatedSum(self.P, self.core.plus(other.core), self.loaded)
        return SumOfSums(self, other)

    def spectrum(self, tol):
        """As :meth:`InfluenceSum.spectrum`: the FE grid's eigenpairs, interpolated."""
        V, s = self.core.spectrum(tol)
        return np.asarray(self.P @ V), s

    def factors(self, tol):
        """``(P, V, s)``: the spectrum as the FE grid's factor and its interpolation,
        C ~ (P V) diag(s) (P V)^T, without forming the film grid's (n, r) factor."""
        return (self.P, *self.core.spectrum(tol))


class SumOfSums:
    """``a + b`` of two influence sums on the same film grid that cannot be merged into one
    matrix (an FE compliance on its own grid and an imported one on the film grid)."""

    def __init__(self, a, b):
        self.a, self.b = a, b
        self.method = f"{a.method}+{b.method}"

    rank = property(lambda self: self.a.rank + self.b.rank)
    error = property(lambda self: max(self.a.error, self.b.error))

    n = property(lambda self: self.a.n)
    nbytes = property(lambda self: self.a.nbytes + self.b.nbytes)

    def __call__(self, x):
        return self.a(x) + self.b(x)

    def submatrix(self, rows, cols):
        return self.a.submatrix(rows, cols) + self.b.submatrix(rows, cols)

    def columns(self, cols):
        return self.submatrix(slice(None), cols)

    def dense(self):
        return self.a.dense() + self.b.dense()

    def plus(self, other):
        return SumOfSums(self, other)

    def spectrum(self, tol):
        """The two factors side by side: C ~ [V_a V_b] diag(s_a, s_b) [V_a V_b]^T."""
        (Va, sa), (Vb, sb) = self.a.spectrum(tol), self.b.spectrum(tol)
        return np.hstack([Va, Vb]), np.concatenate([sa, sb])

    def factors(self, tol):
        return (None, *self.spectrum(tol))


FE_MAX_NODES = 2993
"""``compliance.fe_grid = "auto"``: the largest FE grid (73x41) built directly on the film grid;
finer film grids take the coarsest subsampling of their nodes within it (README, performance:
its build time and memory, and its error against the film grid's own)."""


def fe_grid(case):
    """``(nt_fe, ny_fe)``, the FE model's surface grid for ``compliance.fe_grid``: "film" (the film
    grid), "auto" (``grid.coarsened`` to FE_MAX_NODES: the film grid where it fits) or "NTxNY"."""
    from ..grid import coarsened, parse_grid

    nu, spec = case.numerics, case.compliance.fe_grid
    if spec == "film":
        return int(nu.grid_theta), int(nu.grid_axial)
    if spec == "auto":
        return coarsened(nu.grid_theta, nu.grid_axial, FE_MAX_NODES)
    return parse_grid(spec)


def case_shells(case, grid):
    """The FE shells of a case's skirt and barrel, ``{"skirt": Shell, "liner": Shell}``."""
    from . import compliance as cp

    co, m = case.compliance, case.materials
    R, L = grid.R, grid.L
    return {
        "skirt": cp.Shell(R - co.skirt_thickness, R, 0.0, L, m.skirt_modulus, m.skirt_poisson, "outer",
                          clamp_lo=True, boss_y=case.piston.a, boss_radius=co.boss_radius, layers=co.layers,
                          full=grid.full),
        "liner": cp.Shell(R, R + co.liner_thickness, -co.liner_extension, L + co.liner_extension,
                          m.liner_modulus, m.liner_poisson, "inner", clamp_lo=True, clamp_hi=True,
                          layers=co.layers, full=grid.full),
    }


@dataclass(frozen=True)
class Elasticity:
    """The two influence sums of a case (built once per analysis)."""

    skirt: InfluenceSum | InterpolatedSum
    barrel: InfluenceSum | InterpolatedSum | None   # None: rigid barrel (case keys: compliance.liner...)
    area: np.ndarray                    # (n,) [m^2], the domain's area weights (SkirtGrid.area)
    info: dict                          # where the matrices came from, build times, ranks

    @classmethod
    def from_case(cls, case, grid, progress=True) -> "Elasticity":
        from . import compliance as cp

        co = case.compliance
        loaded = ~grid.relief
        info = {}
        mats = {}
        models, P = fe_models(case, grid)
        for part in ("skirt", "liner"):
            src = getattr(co, part)
            t0 = time.perf_counter()
            if src == "rigid":
                mats[part] = None
                info[part] = dict(source="rigid")
                continue
            if src == "builtin":
                shell, theta_fe, y_fe, fe_loaded = models[part]
                spec = f"{theta_fe.size}x{y_fe.size}"
                bar = _progress_bar(f"compliance: {part} FE model {spec}", progress)
                C, path, cached = cp.cached_shell_compliance(shell, theta_fe, y_fe, loaded=fe_loaded, progress=bar)
                if P is not None:
                    C = (P, C)
                if hasattr(bar, "close"):
                    bar.close()
                info[part] = dict(source="builtin", cache=path, cached=cached, fe_grid=spec)
            else:
                C = imported(case, grid, part)
                info[part] = dict(source=src)
            info[part]["seconds"] = time.perf_counter() - t0
            mats[part] = C
        def operator(C):
            if C is None:
                return None
            if isinstance(C, tuple):
                return InterpolatedSum(C[0], InfluenceSum(C[1], co.method, co.lowrank_tol), loaded)
            return InfluenceSum(C, co.method, co.lowrank_tol)

        ops = {k: operator(C) for k, C in mats.items()}
        for k, op in ops.items():
            if op is not None:
                info[k].update(method=op.method)
        if ops["skirt"] is None:
            raise ValueError("compliance.skirt='rigid': an elastic case needs a skirt compliance; "
                             "set numerics.elastic = false for a rigid skirt")
        return cls(ops["skirt"], ops["liner"], grid.area.ravel().copy(), info)


def fe_models(case, grid):
    """``({part: (shell, theta, y, loaded)}, P)``: the arguments each built-in compliance of the
    case is built or read from the cache with (``compliance.cached_shell_compliance``; parts
    "skirt" and "liner" where ``compliance.<part>`` is "builtin"), and the interpolation ``P``
    from the FE grid to the film grid (None where they are the same grid)."""
    co = case.compliance
    loaded = ~grid.relief
    shells = case_shells(case, grid)
    nt_fe, ny_fe = fe_grid(case)
    theta_fe = graded_arc(nt_fe, case.numerics.theta_grading)
    y_fe = graded_axis(grid.L, ny_fe, case.numerics.axial_grading)
    if grid.full:                       # the same nodes and their mirror images, periodic
        theta_fe = np.arange(2 * (nt_fe - 1)) * (np.pi / (nt_fe - 1))
    nt_fe = theta_fe.size
    P = None
    if (nt_fe, ny_fe) == (grid.theta.size, grid.y.size):
        theta_fe, y_fe, fe_loaded = grid.theta, grid.y, loaded
    else:
        P = tensor_interpolation(theta_fe, y_fe, grid.theta, grid.y, period=2.0 * np.pi if grid.full else None)
        # an FE node carries the share P^T spreads to it of the loaded film nodes' forces; those
        # inside the pin-boss relief get none and need no column (a third of the back-
        # substitutions of the default skirt). On a subsampled FE grid this is the FE grid's own
        # film mask, so the same cache file serves that grid as a film grid (the start's middle
        # level)
        fe_loaded = (P.T @ loaded.ravel().astype(float) > 0.0).reshape(nt_fe, ny_fe)
    return ({part: (shells[part], theta_fe, y_fe, fe_loaded) for part in ("skirt", "liner")
             if getattr(co, part) == "builtin"}, P)


def builds_compliance(case, grid) -> bool:
    """Whether ``Elasticity.from_case`` would build an FE compliance (one not in the cache)."""
    from . import compliance as cp

    return any(cp.cached_file(*m) is None for m in fe_models(case, grid)[0].values())


def imported(case, grid, part):
    """The exported compliance of ``part`` ("skirt" or "liner") mapped onto ``grid`` and checked
    (``compliance.import_compliance``); None where the case builds or omits it."""
    from . import compliance as cp

    co = case.compliance
    src = getattr(co, part)
    if src in ("builtin", "rigid"):
        return None
    return cp.import_compliance(src, grid.theta, grid.y, grid.R, grid.L, nodes=getattr(co, f"{part}_nodes"),
                                key=f"compliance.{part}")


class _Bar:
    """A tqdm bar driven by (done, total) callbacks."""

    def __init__(self, desc):
        from tqdm import tqdm

        self._bar = tqdm(total=None, desc=desc, unit="load", leave=False)

    def __call__(self, done, total):
        if self._bar.total != total:
            self._bar.total = total
        self._bar.n = done
        self._bar.refresh()

    def close(self):
        self._bar.close()


def _progress_bar(desc, progress):
    import sys

    if progress is True and sys.stderr.isatty():        # a bar only where someone watches
        return _Bar(desc)
    if callable(progress):
        return progress
    return None

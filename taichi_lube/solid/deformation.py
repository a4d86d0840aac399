"""Elastic deformation of the skirt and the cylinder by influence sums (MODEL.md section 6).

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

METHODS = ("auto", "numpy", "taichi", "lowrank")


class InfluenceSum:
    """``y = C x`` for a dense compliance ``C`` (n, n) [m/N]."""

    def __init__(self, C, method="auto", lowrank_tol=1e-3):
        C = np.ascontiguousarray(C, dtype=np.float64)
        if C.ndim != 2 or C.shape[0] != C.shape[1]:
            raise ValueError(f"C: expected a square matrix, got shape {C.shape}")
        if method not in METHODS:
            raise ValueError(f"method={method!r}: expected one of {', '.join(METHODS)}")
        if method == "auto":
            # BLAS beat the dense kernel on the CPU (README, performance); a GPU arch runs it
            from .. import runtime

            method = "taichi" if runtime.ensure_init().arch != "cpu" else "numpy"
        self.C = C
        self.method = method
        self.rank = C.shape[0]
        self.error = 0.0
        if method == "lowrank":
            if not 0.0 < lowrank_tol < 1.0:
                raise ValueError(f"lowrank_tol={lowrank_tol!r}: expected a number in (0, 1)")
            U, S, Vt = np.linalg.svd(C)
            if S[0] == 0.0:
                r = 1
            else:
                rel = S / S[0]
                r = int(np.searchsorted(-rel, -lowrank_tol, side="right"))  # sigma_r/sigma_1 > tol
                r = max(1, min(r, S.size))
            self.rank = r
            self.error = float(S[r] / S[0]) if r < S.size and S[0] > 0 else 0.0
            self._US = np.ascontiguousarray(U[:, :r] * S[:r])
            self._Vt = np.ascontiguousarray(Vt[:r])
        elif method == "taichi":
            self._y = np.zeros(C.shape[0])

    def __call__(self, x):
        x = np.ascontiguousarray(x, dtype=np.float64).ravel()
        if self.method == "numpy":
            return self.C @ x
        if self.method == "lowrank":
            return self._US @ (self._Vt @ x)
        return self._taichi(x)

    def _taichi(self, x):
        from .. import runtime
        from . import kernels

        cfg = runtime.ensure_init()
        if cfg.arch == "cpu":
            y = np.empty(self.C.shape[0])
            kernels.dense_matvec(self.C, x, y)
            return y
        import taichi as ti

        if not hasattr(self, "_dev"):
            self._dev = ti.ndarray(ti.f64, shape=self.C.shape)
            self._dev.from_numpy(self.C)
            self._xd = ti.ndarray(ti.f64, shape=(self.C.shape[1],))
            self._yd = ti.ndarray(ti.f64, shape=(self.C.shape[0],))
        self._xd.from_numpy(x)
        kernels.dense_matvec(self._dev, self._xd, self._yd)
        return self._yd.to_numpy()


@dataclass(frozen=True)
class Elasticity:
    """The two influence sums of a case (built once per analysis)."""

    skirt: InfluenceSum
    barrel: InfluenceSum | None         # None: rigid barrel (case keys: compliance.liner...)
    area: np.ndarray                    # (n,) [m^2], the half-domain area weights
    info: dict                          # where the matrices came from, build times, ranks

    @classmethod
    def from_case(cls, case, grid, progress=True) -> "Elasticity":
        from . import compliance as cp

        co, m = case.compliance, case.materials
        loaded = ~grid.relief
        info = {}
        mats = {}
        R, L = grid.R, grid.L
        shells = {
            "skirt": cp.Shell(R - co.skirt_thickness, R, 0.0, L, m.skirt_modulus, m.skirt_poisson, "outer",
                              clamp_lo=True, boss_y=case.piston.a, boss_radius=co.boss_radius,
                              layers=co.layers),
            "liner": cp.Shell(R, R + co.liner_thickness, -co.liner_extension, L + co.liner_extension,
                              m.liner_modulus, m.liner_poisson, "inner", clamp_lo=True, clamp_hi=True,
                              layers=co.layers),
        }
        for part in ("skirt", "liner"):
            src = getattr(co, part)
            t0 = time.perf_counter()
            if src == "rigid":
                mats[part] = None
                info[part] = dict(source="rigid")
                continue
            if src == "builtin":
                bar = _progress_bar(f"compliance: {part} FE model", progress)
                C, path, cached = cp.cached_shell_compliance(shells[part], grid.theta, grid.y, loaded=loaded,
                                                             progress=bar)
                if hasattr(bar, "close"):
                    bar.close()
                info[part] = dict(source="builtin", cache=path, cached=cached)
            else:
                C = imported(case, grid, part)
                info[part] = dict(source=src)
            info[part]["seconds"] = time.perf_counter() - t0
            mats[part] = C
        ops = {k: None if C is None else InfluenceSum(C, co.method, co.lowrank_tol) for k, C in mats.items()}
        for k, op in ops.items():
            if op is not None:
                info[k].update(method=op.method, rank=op.rank, lowrank_error=op.error)
        if ops["skirt"] is None:
            raise ValueError("compliance.skirt='rigid': an elastic case needs a skirt compliance; "
                             "set numerics.elastic = false for a rigid skirt")
        return cls(ops["skirt"], ops["liner"], grid.area.ravel().copy(), info)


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
    if progress is True:
        return _Bar(desc)
    if callable(progress):
        return progress
    return None

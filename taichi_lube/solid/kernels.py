"""The solid bodies' Taichi kernels: the influence sums of ``deformation.py``.

y_i = sum_j C_ij x_j, C (n, n) [m/N], x (n,) nodal forces [N], y (n,) gap opening [m].
"""

from .. import runtime  # noqa: F401  (sets Taichi's environment before the import below)

import taichi as ti  # noqa: E402

F64_1D = ti.types.ndarray(dtype=ti.f64, ndim=1)
F64_2D = ti.types.ndarray(dtype=ti.f64, ndim=2)


@ti.kernel
def dense_matvec(C: F64_2D, x: F64_1D, y: F64_1D):
    """One thread per row; the row's sum runs in order (deterministic)."""
    n, m = C.shape[0], C.shape[1]
    for i in range(n):
        s = 0.0
        for j in range(m):
            s += C[i, j] * x[j]
        y[i] = s

"""The Taichi red-black kernels and the scipy direct/active-set path agree on random
smooth gaps, for every cavitation model and every boundary type, steady and transient."""

import zlib

import numpy as np
import pytest

from taichi_lube import solve_reynolds
from taichi_lube.film import tolerances

MODELS = ["jfo", "reynolds", "half-sommerfeld", "none"]
BCS = {
    "x-periodic": {"x-": "periodic", "x+": "periodic", "y-": 1e4, "y+": 0.0},
    "mixed-symmetry": {"x-": 0.0, "x+": "symmetry", "y-": "symmetry", "y+": 5e3},
    "y-periodic": {"x-": 2e4, "x+": 0.0, "y-": "periodic", "y+": "periodic"},
    "all-fixed": {"x-": 0.0, "x+": 1e4, "y-": 0.0, "y+": 3e3},
}


def random_gap(rng, nx, ny, c=20e-6):
    x = np.linspace(0, 2 * np.pi, nx, endpoint=False)[:, None]
    y = np.linspace(0, 2 * np.pi, ny, endpoint=False)[None, :]
    h = np.ones((nx, ny))
    for kx in range(0, 3):
        for ky in range(0, 3):
            if kx == ky == 0:
                continue
            a = rng.uniform(-0.25, 0.25)
            h += a * np.cos(kx * x + ky * y + rng.uniform(0, 2 * np.pi))
    h = 1 + 0.7 * (h - 1) / np.abs(h - 1).max()     # gap between 0.3 c and 1.7 c
    return c * h


def _compare(h, dx, dy, solver="sor", **kw):
    a = solve_reynolds(h, dx, dy, backend="taichi", tol=1e-11, solver=solver, **kw)
    b = solve_reynolds(h, dx, dy, backend="scipy", **kw)
    scale = np.abs(b.p).max()
    assert np.abs(a.p - b.p).max() <= 1e-7 * scale
    assert np.abs(a.g - b.g).max() <= 1e-6
    assert b.residual < 1e-11
    return a, b


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("bcname", list(BCS))
def test_backends_agree_steady(model, bcname):
    rng = np.random.default_rng(zlib.crc32(f"{model} {bcname}".encode()))   # hash() varies per run
    nx, ny = 37, 24    # odd periodic x exercises the wrap of the red-black colouring
    h = random_gap(rng, nx, ny)
    U = (rng.uniform(1, 5), rng.uniform(-2, 2))
    a, b = _compare(h, 1e-3, 0.7e-3, mu=0.02, U=U, bc=BCS[bcname], cavitation=model,
                    p_cav=-2e3 if bcname == "all-fixed" else 0.0)
    if model == "jfo":
        assert (b.g < 1).any(), "the random gap should cavitate"


@pytest.mark.parametrize("model", ["jfo", "reynolds"])
def test_backends_agree_transient_with_flow_factors(model):
    from taichi_lube.film.flow_factors import PaperWaviness

    rng = np.random.default_rng(7)
    nx, ny = 30, 22
    h = random_gap(rng, nx, ny)
    h_old = h * (1 + 0.05 * random_gap(rng, nx, ny) / 20e-6)
    g_old = np.clip(1 - 0.5 * rng.random((nx, ny)), 0, 1)
    _compare(h, 1e-3, 1e-3, mu=0.02 * (1 + 0.2 * rng.random((nx, ny))), U=(0.0, 3.0),
             bc=BCS["x-periodic"], cavitation=model, dt=1e-4, h_old=h_old, g_old=g_old,
             flow_factors=PaperWaviness(6e-6))


@pytest.mark.parametrize("model", MODELS)
def test_backends_agree_on_the_parallel_kernel_path(model, monkeypatch):
    # the parallel red-black sweeps (grids above SERIAL_MAX_NODES), with the serial leftover
    # column of an odd periodic axis (193 nodes round the journal)
    from examples import journal_bearing as jb

    monkeypatch.setattr(tolerances, "SERIAL_MAX_NODES", 0)
    nx, ny = 193, 49
    _, h, dx, dy, kw, _ = jb.setup(nx, ny)
    a, b = _compare(h, dx, dy, cavitation=model, **kw)
    if model == "jfo":
        assert (b.g < 1).mean() > 0.2

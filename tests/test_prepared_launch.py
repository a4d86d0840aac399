"""runtime.PreparedLaunch: a kernel launched again on a recorded launch context gives what
Taichi's own call gives, bit for bit, with the scalars of each call; and it goes back to
Taichi's path, recording afresh, whenever the arrays, packs or templates change, after a
restart of the runtime, and for an array Taichi would copy."""

import numpy as np
import pytest
import taichi as ti

from taichi_lube import runtime
from taichi_lube.film import FilmProblem, kernels, solve
from taichi_lube.film import tolerances as T
from taichi_lube.film.balance import film_pack


def _film(nx=21, ny=11, seed=5, cavitation="jfo"):
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, 2 * np.pi, nx)[:, None]
    h = 2e-5 * (1 + 0.6 * np.cos(x)) * (1 + 0.05 * rng.random((nx, ny)))
    problem = FilmProblem.build((nx, ny), 1e-3, 0.8e-3, mu=0.02, cavitation=cavitation,
                                bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 2e4})
    return problem.discretise(h, (5.0, 0.0), None)


def _listed(d):
    """The serial solve's arrays for the nodes' terms."""
    n = d.fixed.size
    return np.zeros((n, 11)), np.zeros((n, 6), np.int32)


def _run(call, d, sequence):
    """The kernel's results over a sequence of (omega, tol_rel, max_sweeps) on one pack, from
    p = 0, g = 1, and the state it leaves."""
    p, g = np.zeros(d.fixed.shape), np.ones(d.fixed.shape)
    pack, listed = film_pack(d, p, g), _listed(d)
    edges = (int(d.x.periodic), int(d.y.periodic), d.mode)
    out = [tuple(float(v) for v in call(pack, *edges, w, 0.0, tol, T.GROSS_FLOOR, n,
                                        kernels.Serial(T.CHECK_EVERY), *listed))
           for w, tol, n in sequence]
    return out, p.copy(), g.copy()


SEQUENCE = [(1.7, 1e-10, 4), (1.7, 1e-10, 12), (1.5, 1e-6, 40), (1.8, 1e-12, 3000), (1.8, 1e-12, 0)]


@pytest.mark.parametrize("cavitation", ["jfo", "none"])
def test_same_results_bit_for_bit(cavitation):
    d = _film(cavitation=cavitation)
    want = _run(kernels.reynolds_solve_serial, d, SEQUENCE)
    prepared = runtime.PreparedLaunch(kernels.reynolds_solve_serial)
    got = _run(prepared, d, SEQUENCE)
    assert got[0] == want[0]                    # sweeps, residual, non-finite count, scale
    assert np.array_equal(got[1], want[1]) and np.array_equal(got[2], want[2])
    assert want[0][3][1] <= 1e-12 * want[0][3][3]       # it did converge on the way
    assert prepared._record is not None         # and the later calls took the recorded context


def test_new_arrays_or_templates_are_recorded_afresh():
    prepared = runtime.PreparedLaunch(kernels.reynolds_solve_serial)
    for d in (_film(seed=1), _film(nx=17, ny=9, seed=2), _film(seed=1)):   # new packs each time
        got, want = _run(prepared, d, SEQUENCE), _run(kernels.reynolds_solve_serial, d, SEQUENCE)
        assert got[0] == want[0] and np.array_equal(got[1], want[1])
    # a template argument that differs (the check interval) is another kernel instance
    d = _film(seed=1)
    p, g = np.zeros(d.fixed.shape), np.ones(d.fixed.shape)
    pack, edges, listed = film_pack(d, p, g), (0, 0, d.mode), _listed(d)
    a = prepared(pack, *edges, 1.7, 0.0, 1e-14, T.GROSS_FLOOR, 9, kernels.Serial(8), *listed)
    b = prepared(pack, *edges, 1.7, 0.0, 1e-14, T.GROSS_FLOOR, 9, kernels.Serial(3), *listed)
    assert (a[0], b[0]) == (16.0, 9.0)          # 9 sweeps asked: whole checks of 8, and of 3


@ti.kernel
def _scaled_sum(a: ti.f64, x: ti.types.ndarray(dtype=ti.f64, ndim=2)) -> ti.f64:
    s = 0.0
    ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            x[i, j] *= a
            s += x[i, j] * (i + 1) / (j + 2)
    return s


def test_restart_and_copied_arrays_take_taichis_path():
    runtime.ensure_init()
    prepared = runtime.PreparedLaunch(_scaled_sum)
    x, y = np.arange(12.0).reshape(3, 4), np.arange(12.0).reshape(3, 4)
    for a in (1.5, 0.5, 2.0):
        assert prepared(a, x) == _scaled_sum(a, y) and np.array_equal(x, y)
    rec = prepared._record
    assert rec is not None
    cache = runtime.current().cache_dir
    runtime.configure(cache_dir=cache, threads=1)           # a restart: the context is stale
    try:
        assert prepared(3.0, x) == _scaled_sum(3.0, y) and np.array_equal(x, y)
        assert prepared._record is not rec
        # Taichi copies a Fortran-ordered array in and out of each launch: never recorded
        xf, yf = np.asfortranarray(x), np.asfortranarray(y)
        assert prepared(0.25, xf) == _scaled_sum(0.25, yf) and np.array_equal(xf, yf)
        assert prepared._record is None
        assert prepared(2.0, xf) == _scaled_sum(2.0, yf) and np.array_equal(xf, yf)
    finally:
        runtime.configure(cache_dir=cache, threads=None)


def test_the_solve_uses_it_and_agrees_with_a_fresh_problem():
    """Two problems built alike, one solved many times on its workspace (the prepared launch),
    the other once per thickness on a new problem each time (a fresh workspace: Taichi's own
    first call): the same pressures bit for bit."""
    rng = np.random.default_rng(8)
    nx, ny = 25, 13
    x = np.linspace(0.0, 2 * np.pi, nx)[:, None]
    build = dict(shape=(nx, ny), dx=1e-3, dy=0.8e-3, mu=0.02, bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0})
    kept = FilmProblem.build(**build)
    for k in range(6):
        h = 2e-5 * (1 + 0.5 * np.cos(x + 0.3 * k)) * (1 + 0.02 * rng.random((nx, ny)))
        a = solve(kept, h, (4.0, 0.0), solver="sor")
        b = solve(FilmProblem.build(**build), h, (4.0, 0.0), solver="sor")
        assert a.iterations == b.iterations and np.array_equal(a.p, b.p) and np.array_equal(a.g, b.g)
    ws = next(iter(kept.workspaces.values()))
    assert ws.prepared(kernels.reynolds_solve_serial)._record is not None


_Pack = ti.types.argpack(a=ti.types.ndarray(dtype=ti.f64, ndim=1), s=ti.f64)


@ti.kernel
def _pack_sum(pk: _Pack) -> ti.f64:
    t = 0.0
    for i in range(pk.a.shape[0]):
        t += pk.a[i] * pk.s
    return t


def test_what_an_earlier_runtime_made_leaves_the_new_runtime_alone():
    """Packs and a solved problem (its workspace's packs and recorded launches) made, the
    runtime restarted (runtime.configure), new packs made, the old objects dropped and more
    packs made: each new pack still gives its own sum, and a new problem the old one's answer.
    (Taichi alone frees an old object's memory through the new program, or after its own is
    gone: the new pack that took its address goes with it, and a kernel reads a later pack's
    scalar, or the process crashes.)"""
    import gc

    x = np.ones(10)
    runtime.ensure_init()
    old = [_Pack(a=x, s=float(i)) for i in range(50)]
    assert _pack_sum(old[3]) == 30.0
    build = dict(shape=(21, 11), dx=1e-3, dy=0.8e-3, mu=0.02, bc={"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 2e4})
    kept = FilmProblem.build(**build)
    h = 2e-5 * (1 + 0.6 * np.cos(np.linspace(0.0, 2 * np.pi, 21)))[:, None] * np.ones((1, 11))
    before = solve(kept, h, (5.0, 0.0), solver="sor")
    solve(kept, h, (5.0, 0.0), solver="sor")                # the prepared launch recorded and used
    cache, gen = runtime.current().cache_dir, runtime.generation()
    runtime.configure(cache_dir=cache, threads=1 if runtime.current().threads != 1 else 2)
    try:
        assert runtime.generation() != gen                  # it did restart
        new = [_Pack(a=x, s=float(i)) for i in range(50)]
        del old, kept
        gc.collect()
        later = [_Pack(a=x, s=1000.0 + i) for i in range(200)]
        assert [_pack_sum(p) for p in new] == [10.0 * i for i in range(50)]
        assert _pack_sum(later[7]) == 10070.0
        again = solve(FilmProblem.build(**build), h, (5.0, 0.0), solver="sor")
        assert np.array_equal(again.p, before.p)
    finally:
        runtime.configure(cache_dir=cache, threads=None)


def test_the_device_copy_of_a_compliance_follows_a_restart():
    """The dense influence sum's device path (a GPU arch's: the CPU arch takes the host arrays)
    keeps its copy of C in Taichi ndarrays. After a restart those belong to a freed program: the
    sum must make new ones, and still give C x."""
    from dataclasses import replace
    from unittest import mock

    from taichi_lube.solid.deformation import InfluenceSum

    rng = np.random.default_rng(3)
    C = rng.random((40, 40))
    x = rng.random(40)
    s = InfluenceSum(C, "taichi")
    runtime.ensure_init()
    real = runtime.ensure_init
    as_device = lambda: replace(real(), arch="device")      # noqa: E731  the device path on the CPU
    cache = runtime.current().cache_dir
    with mock.patch.object(runtime, "ensure_init", as_device):
        assert np.allclose(s(x), C @ x, rtol=1e-13, atol=0)
        gen = runtime.generation()
    runtime.configure(cache_dir=cache, threads=1 if runtime.current().threads != 1 else 2)
    try:
        assert runtime.generation() != gen
        with mock.patch.object(runtime, "ensure_init", as_device):
            y = rng.random(40)
            assert np.allclose(s(y), C @ y, rtol=1e-13, atol=0)
    finally:
        runtime.configure(cache_dir=cache, threads=None)

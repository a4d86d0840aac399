"""The streamed red-black sweep (kernels._streamed: rows in blocks run in parallel, each block
marching red row i then black row i - 1) gives the iterates of the two-pass sweep (a parallel
loop per colour) bit for bit, for any number of blocks: both orders update every red node from
old black values and every black node from new red ones, with the same arithmetic (the nodes
off the edges in runs, ``kernels._interior_run``, in IEEE order: no fast math)."""

import numpy as np
import pytest

from conftest import host_jfo_update
from taichi_lube import runtime
from taichi_lube.film import FilmProblem, kernels
from taichi_lube.film.balance import film_pack

BCS = {
    "bounded": {"x-": 1e5, "x+": 0.0, "y-": "symmetry", "y+": 2e4},
    "periodic-x": {"x-": "periodic", "x+": "periodic", "y-": 0.0, "y+": 0.0},
    "periodic-both": {"x-": "periodic", "x+": "periodic", "y-": "periodic", "y+": "periodic"},
}


def _case(bc, cavitation, nx, ny, seed=3):
    rng = np.random.default_rng(seed)
    h = 1e-5 * (1 + 0.8 * rng.random((nx, ny)))
    fixed = np.zeros((nx, ny), bool)
    fixed[nx // 3, ny // 2] = True
    problem = FilmProblem.build((nx, ny), 1e-3, 0.6e-3, mu=0.01, bc=BCS[bc], cavitation=cavitation,
                                fixed=fixed, p_fixed=5e4)
    d = problem.discretise(h, (3.0, -1.5), None)
    p = 1e5 * rng.random((nx, ny))
    p[rng.random((nx, ny)) < 0.3] = 0.0          # a cavitated scatter, so the switch is exercised
    g = np.where(p == 0.0, rng.random((nx, ny)), 1.0)
    return d, p, g


def _args(d, p, g):
    return (film_pack(d, p, g), int(d.x.periodic), int(d.y.periodic), d.mode)


def _two_pass(bc, cavitation, nx, ny, sweeps):
    """A case (sizes evened where a periodic axis needs a consistent colouring), its start and
    the two-pass sweep's iterates after ``sweeps`` sweeps, which must have moved it."""
    if bc == "periodic-both" and ny % 2:
        ny += 1
    if bc != "bounded" and nx % 2:
        nx += 1
    d, p0, g0 = _case(bc, cavitation, nx, ny)
    ref_p, ref_g = p0.copy(), g0.copy()
    for _ in range(sweeps):
        kernels.reynolds_sweep(*_args(d, ref_p, ref_g), 1.7)
    assert not np.array_equal(ref_p, p0)
    return d, p0, g0, ref_p, ref_g


@pytest.fixture(autouse=True)
def _taichi():
    if runtime.ensure_init().arch != "cpu":
        pytest.skip("the streamed sweep is the CPU smoother")


@pytest.mark.parametrize("cavitation", ["jfo", "reynolds", "none"])
@pytest.mark.parametrize("bc", list(BCS))
@pytest.mark.parametrize("nx, ny", [(18, 12), (7, 9), (40, 5), (9, 151), (8, 3), (7, 4), (6, 3), (3, 40)])
def test_streamed_sweep_gives_the_two_pass_iterates(bc, cavitation, nx, ny):
    """(9, 151): rows of more than two runs of ``kernels._RUN`` nodes a colour, the last one short;
    (8, 3), (7, 4), (6, 3): a colour with one node or none off the edges in a row; (3, 40): one
    row off the edges between two edge rows. Up to one block a row (the kernel's bound)."""
    d, p0, g0, ref_p, ref_g = _two_pass(bc, cavitation, nx, ny, 5)
    nx = d.fixed.shape[0]
    for chunks in sorted({c for c in (1, 2, 3, nx // 2, nx) if 1 <= c <= nx}):
        p, g = p0.copy(), g0.copy()
        for _ in range(5):
            kernels.reynolds_smooth(*_args(d, p, g), 1.7, p, kernels.Sweeps(1, False, True), chunks)
        np.testing.assert_array_equal(p, ref_p, err_msg=f"{chunks} blocks")
        np.testing.assert_array_equal(g, ref_g, err_msg=f"{chunks} blocks")


@pytest.mark.parametrize("chunks", [1, 2, 5])
def test_smoother_streamed_and_two_pass_agree(chunks):
    d, p0, g0 = _case("periodic-x", "jfo", 24, 17)
    out = []
    for stream in (False, True):
        p, g, r = p0.copy(), g0.copy(), np.zeros_like(p0)
        kernels.reynolds_smooth(*_args(d, p, g), 1.6, r, kernels.Sweeps(2, True, stream), chunks)
        out.append((p, g, r))
    for a, b in zip(*out):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("cavitation", ["jfo", "reynolds", "none"])
@pytest.mark.parametrize("bc", list(BCS))
@pytest.mark.parametrize("nx, ny", [(18, 12), (7, 9), (40, 5)])
def test_serial_solve_on_its_listed_terms_gives_the_two_pass_iterates(bc, cavitation, nx, ny):
    """``reynolds_solve_serial`` sweeps the free nodes from their terms laid out once per launch
    (the host stencil's form of the balance, ``_stencil_terms``), the parallel sweeps form them
    from the faces at each update: the same iterates to round-off, and the same residual."""
    d, p0, g0, ref_p, ref_g = _two_pass(bc, cavitation, nx, ny, 6)
    p, g = p0.copy(), g0.copy()
    n = d.fixed.size
    listed = np.full((n, 11), np.nan), np.full((n, 6), -1, np.int32)
    out = kernels.reynolds_solve_serial(*_args(d, p, g), 1.7, 0.0, 0.0, 0.0, 6, kernels.Serial(3), *listed)
    assert out[0] == 6.0
    scale = np.abs(ref_p).max()
    np.testing.assert_allclose(p, ref_p, rtol=0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(g, ref_g, rtol=0.0, atol=1e-12)
    r = kernels.reynolds_residual(*_args(d, ref_p, ref_g))
    assert abs(out[1] - r[0]) <= 1e-9 * r[0]
    assert (listed[1][:, 4] >= 0).sum() == (d.fixed == 0).sum()      # every free node listed, once


@pytest.mark.parametrize("bc, nx, ny", [("periodic-x", 41, 12), ("bounded", 41, 12), ("periodic-both", 20, 13)])
def test_serial_solve_relaxes_in_its_listed_order(bc, nx, ny):
    """The serial solve relaxes the red nodes row by row, then the black ones, one at a time:
    on a periodic axis of odd length nodes of one colour meet across the wrap, and the later
    one reads the earlier one's new value. Against a host Gauss-Seidel in that order
    (``conftest.host_jfo_update``), 3 sweeps, omega = 1."""
    d, p0, g0 = _case(bc, "jfo", nx, ny)
    free = d.fixed == 0
    order = [(i, j) for colour in (0, 1) for i in range(nx) for j in range(ny) if (i + j) % 2 == colour and free[i, j]]
    ref_p, ref_g = p0.copy(), g0.copy()
    for _ in range(3):
        for i, j in order:
            host_jfo_update(d, d.stencil, ref_p, ref_g, i, j)
    p, g = p0.copy(), g0.copy()
    n = nx * ny
    out = kernels.reynolds_solve_serial(*_args(d, p, g), 1.0, 0.0, 0.0, 0.0, 3, kernels.Serial(3),
                                        np.zeros((n, 11)), np.zeros((n, 6), np.int32))
    assert out[0] == 3.0
    assert not np.allclose(ref_p, p0)
    scale = np.abs(ref_p).max()
    assert np.abs(p - ref_p).max() <= 1e-11 * scale and np.abs(g - ref_g).max() <= 1e-11


@pytest.mark.parametrize("cavitation", ["jfo", "reynolds"])
@pytest.mark.parametrize("bc", list(BCS))
@pytest.mark.parametrize("nx, ny", [(18, 12), (7, 9), (40, 5)])
def test_listed_sweep_gives_the_serial_solves_iterates(bc, cavitation, nx, ny):
    """The parallel sweep on the listed terms (kernels.list_terms, listed_smooth) against the
    single-threaded solve on its own listed terms (reynolds_solve_serial), the same number of
    sweeps, bit for bit; and within rounding of the sweep that forms the terms from the faces."""
    d, p0, g0, ref_p, ref_g = _two_pass(bc, cavitation, nx, ny, 8)
    nx, ny = d.fixed.shape
    p, g = p0.copy(), g0.copy()
    n = nx * ny
    n_done, *_ = kernels.reynolds_solve_serial(*_args(d, p, g), 1.7, 0.0, 0.0, 1e-300, 8, kernels.Serial(8),
                                               np.zeros((n, 11)), np.zeros((n, 6), np.int32))
    assert int(n_done) == 8
    S, nb = np.zeros((n, 11)), np.zeros((n, 6), np.int32)
    lp, lg = p0.copy(), g0.copy()
    n_red, n_free = kernels.list_terms(film_pack(d, lp, lg), int(d.x.periodic), int(d.y.periodic), S, nb)
    assert n_free == (d.fixed == 0).sum() and n_red == ((d.fixed == 0) & (np.indices((nx, ny)).sum(0) % 2 == 0)).sum()
    for sweeps in (3, 5):                       # two launches: the iterates carry on
        kernels.listed_smooth(film_pack(d, lp, lg), d.mode, 1.7, S, nb, n_red, n_free, sweeps)
    np.testing.assert_array_equal(lp, p)
    np.testing.assert_array_equal(lg, g)
    scale = np.abs(ref_p).max()
    assert np.abs(lp - ref_p).max() <= 1e-9 * scale
    assert not np.array_equal(lp, p0)


@pytest.mark.parametrize("cavitation", ["jfo", "reynolds"])
def test_parallel_sor_gives_the_serial_solve(cavitation):
    """SOR above ``SERIAL_MAX_NODES`` (here lowered to 0) sweeps the listed terms in parallel:
    the serial solve's answer, bit for bit, in the same number of sweeps."""
    from unittest import mock

    from taichi_lube.film import solve
    from taichi_lube.film import tolerances as T

    problem = FilmProblem.build((24, 17), 1e-3, 0.6e-3, mu=0.01, bc=BCS["periodic-x"], cavitation=cavitation)
    h = 1e-5 * (1 + 0.5 * np.cos(np.linspace(0, 2 * np.pi, 24, endpoint=False)))[:, None] * np.ones((1, 17))
    serial = solve(problem, h, (3.0, 0.0), tol=1e-9, solver="sor")
    with mock.patch.object(T, "SERIAL_MAX_NODES", 0):
        parallel = solve(FilmProblem.build((24, 17), 1e-3, 0.6e-3, mu=0.01, bc=BCS["periodic-x"],
                                           cavitation=cavitation), h, (3.0, 0.0), tol=1e-9, solver="sor")
    assert serial.iterations == parallel.iterations > 8
    np.testing.assert_array_equal(parallel.p, serial.p)
    np.testing.assert_array_equal(parallel.g, serial.g)

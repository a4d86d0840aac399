"""The finite-element compliance: Lame's thick cylinder, reciprocity, positive definiteness,
imported matrices (round trip in every format, interpolation) and the cache."""

import os

import numpy as np
import pytest

from taichi_lube.solid import compliance as cp
from taichi_lube.reference import ReferenceSolutions

E, NU = 70e9, 0.33


def lame_model(n_theta, layers, a=0.05, b=0.06, Lz=0.01):
    """A quarter ring (theta in [0, 90] deg) in plane strain, external pressure on r = b."""
    th = np.linspace(0.0, np.pi / 2, n_theta)
    model = cp.ShellModel(cp.Shell(a, b, 0.0, Lz, E, NU, "outer", layers=layers), th, np.linspace(0.0, Lz, 3))
    ib, m, tol = model.basis, model.mesh, 1e-9
    model.fixed = np.unique(np.concatenate([
        ib.get_dofs(facets=m.facets_satisfying(lambda x: np.abs(x[1]) < tol)).all(["u^2"]),
        ib.get_dofs(facets=m.facets_satisfying(lambda x: np.abs(x[0]) < tol)).all(["u^1"]),
        ib.get_dofs(facets=m.facets_satisfying(lambda x: (np.abs(x[2]) < tol) | (np.abs(x[2] - Lz) < tol))).all(["u^3"]),
    ]))
    return model


def test_thick_cylinder_under_external_pressure_converges_to_lame():
    p0, a, b = 1e6, 0.05, 0.06
    exact = ReferenceSolutions.lame_radial_displacement(b, a, b, p_in=0.0, p_out=p0, E=E, nu=NU)
    assert exact < 0                                   # external pressure closes the ring
    errs, hs = [], []
    for n_theta, layers in ((5, 1), (9, 2), (17, 4)):
        model = lame_model(n_theta, layers)
        u_r = model.normal_displacement(model.solve_pressure(np.full(model.film_vertex.size, p0)))
        errs.append(np.max(np.abs(u_r / exact - 1)))
        hs.append(1.0 / (n_theta - 1))
        # axisymmetric: the same radial displacement all round
        assert np.ptp(u_r) < 0.05 * abs(exact)
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert errs[-1] < 2e-3, errs
    assert order > 1.7, (errs, order)


TH = np.linspace(0.0, np.pi, 13)
Y = np.linspace(0.0, 0.07, 8)
SKIRT = cp.Shell(0.054, 0.06, 0.0, 0.07, E, NU, "outer", clamp_lo=True, boss_y=0.03, boss_radius=0.03)


@pytest.fixture(scope="module")
def skirt_C():
    return cp.shell_compliance(SKIRT, TH, Y)


def test_blocked_cholmod_build_equals_the_column_by_column_superlu_build():
    """The fast build (CHOLMOD, loads in dense blocks) against the reference path written out:
    SuperLU, one load at a time, C_ik = -(B^T K^-1 B)_ik / (a_i a_k), on the skirt and the
    barrel (both ends held), to 1e-10 of the largest entry."""
    import scipy.sparse.linalg as spl

    barrel = cp.Shell(0.06, 0.068, -0.02, 0.09, 110e9, 0.28, "inner", clamp_lo=True, clamp_hi=True)
    for shell in (SKIRT, barrel):
        model = cp.ShellModel(shell, TH, Y)
        free = np.setdiff1d(np.arange(model.basis.N), model.fixed)
        lu = spl.splu(model.K[free][:, free].tocsc())
        B = model.load.toarray()
        n = B.shape[1]
        ref = np.zeros((n, n))
        for k in range(n):
            u = np.zeros(model.basis.N)
            u[free] = lu.solve(-B[free, k])
            ref[:, k] = -(B.T @ u) / model.hat_area / model.hat_area[k]
        fast = cp.shell_compliance(shell, TH, Y, block=7, solver="cholmod")
        assert np.abs(fast - ref).max() <= 1e-10 * np.abs(ref).max()
        assert np.array_equal(cp.shell_compliance(shell, TH, Y, solver="superlu") != 0, ref != 0)


def test_stiffness_assembled_in_chunks_equals_one_pass(monkeypatch):
    """The chunked assembly (memory, ASSEMBLY_CHUNK tetrahedra a pass) against scikit-fem's
    single pass of the same form."""
    from skfem import asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    monkeypatch.setattr(cp, "ASSEMBLY_CHUNK", 50)
    model = cp.ShellModel(SKIRT, TH, Y)
    assert model.mesh.nelements > 4 * 50                 # several chunks
    one = asm(linear_elasticity(*lame_parameters(E, NU)), model.basis)
    assert abs(model.K - one).max() <= 1e-12 * abs(one).max()


def test_compliance_is_reciprocal_and_positive_definite(skirt_C):
    C = skirt_C
    assert np.abs(C - C.T).max() <= 1e-9 * np.abs(C).max()           # Maxwell-Betti
    # positive semi-definite to round-off; definite away from the supports (the crown joint at
    # y = 0 and the pin boss hold most of their nodes' load hats)
    assert np.linalg.eigvalsh(C).min() > -1e-12 * np.abs(C).max()
    THg, Yg = np.meshgrid(TH, Y, indexing="ij")
    held = (Yg.ravel() == 0) | ((0.057 * (THg.ravel() - np.pi / 2)) ** 2 + (Yg.ravel() - 0.03) ** 2 < 0.03 ** 2)
    free = ~held
    assert np.linalg.eigvalsh(C[np.ix_(free, free)]).min() > 0
    assert np.all(np.diag(C)[free] > 0)                               # a load opens the gap under it


def test_compliance_equals_the_work_of_independent_fe_solves(skirt_C):
    """(p1 A) . C (p2 A) is the work of load 1 on the displacement of load 2 (Betti), solved
    here directly for each pressure field by the FE model, not through the matrix."""
    model = cp.ShellModel(SKIRT, TH, Y)
    rng = np.random.default_rng(1)
    p1, p2 = rng.uniform(0, 1e6, (2, TH.size * Y.size))
    u1, u2 = model.solve_pressure(p1), model.solve_pressure(p2)
    W12 = -(model.load @ p1) @ u2
    W21 = -(model.load @ p2) @ u1
    a = model.hat_area
    assert W12 == pytest.approx(W21, rel=1e-9)
    assert (p1 * a) @ skirt_C @ (p2 * a) == pytest.approx(W12, rel=1e-9)
    # the gap opening the film sees under a load is the hat-weighted mean displacement
    assert np.allclose(skirt_C @ (p1 * a), -model.mean_normal_displacement(u1), rtol=1e-9,
                       atol=1e-12 * np.abs(u1).max())


@pytest.mark.parametrize("ext", [".npz", ".mtx", ".csv"])
def test_imported_matrix_round_trips(skirt_C, tmp_path, ext):
    THg, Yg = np.meshgrid(TH, Y, indexing="ij")
    path, nodes = tmp_path / f"C{ext}", tmp_path / "nodes.csv"
    cp.write_matrix(path, skirt_C, THg.ravel(), Yg.ravel(), nodes=None if ext == ".npz" else nodes)
    C = cp.import_compliance(path, TH, Y, 0.06, 0.07, nodes=None if ext == ".npz" else nodes)
    assert np.allclose(C, skirt_C, rtol=1e-12, atol=1e-12 * np.abs(skirt_C).max())


def test_interpolation_onto_another_grid_is_exact_for_a_linear_field():
    rng = np.random.default_rng(2)
    # scattered source nodes covering the skirt (its corners and edges included)
    th_s = np.r_[0, np.pi, 0, np.pi, rng.uniform(0, np.pi, 60), np.zeros(5), np.full(5, np.pi)]
    y_s = np.r_[0, 0, 0.07, 0.07, rng.uniform(0, 0.07, 60), np.linspace(0, 0.07, 5), np.linspace(0, 0.07, 5)]
    th_d, y_d = np.meshgrid(np.linspace(0, np.pi, 37), np.linspace(0, 0.07, 21), indexing="ij")
    P = cp.interpolation_matrix(th_s, y_s, th_d.ravel(), y_d.ravel(), 0.06, 0.07)
    f = lambda th, y: 3e-6 + 2e-6 * th - 5e-4 * y      # noqa: E731
    assert np.allclose(P @ f(th_s, y_s), f(th_d.ravel(), y_d.ravel()), rtol=0, atol=1e-18)
    assert np.allclose(np.asarray(P.sum(axis=1)).ravel(), 1.0)


def test_imported_matrix_errors(skirt_C, tmp_path):
    THg, Yg = np.meshgrid(TH, Y, indexing="ij")
    np.savez(tmp_path / "short.npz", C=skirt_C, theta=THg.ravel()[:-1], y=Yg.ravel()[:-1])
    with pytest.raises(ValueError, match="104 matrix rows but 103 theta"):
        cp.read_matrix(tmp_path / "short.npz")
    cp.write_matrix(tmp_path / "C.mtx", skirt_C, THg.ravel(), Yg.ravel(), nodes=tmp_path / "n.csv")
    with pytest.raises(ValueError, match="carries no node coordinates; give compliance_nodes"):
        cp.read_matrix(tmp_path / "C.mtx")
    np.savez(tmp_path / "wide.npz", C=skirt_C, theta=THg.ravel() * 1.2, y=Yg.ravel())
    with pytest.raises(ValueError, match="lies outside the skirt"):
        cp.import_compliance(tmp_path / "wide.npz", TH, Y, 0.06, 0.07)
    half = THg.ravel() <= np.pi / 2 + 1e-9
    np.savez(tmp_path / "half.npz", C=skirt_C[np.ix_(half, half)], theta=THg.ravel()[half], y=Yg.ravel()[half])
    with pytest.raises(ValueError, match="outside the matrix's nodes"):
        cp.import_compliance(tmp_path / "half.npz", TH, Y, 0.06, 0.07)
    with pytest.raises(ValueError, match="expected a .npz, .mtx, .csv file"):
        cp.read_matrix(tmp_path / "C.txt")


def test_cache_returns_the_same_matrix_and_leaves_no_partial_file(tmp_path):
    shell = cp.Shell(0.054, 0.06, 0.0, 0.07, E, NU, "outer", clamp_lo=True)
    th, y = np.linspace(0, np.pi, 7), np.linspace(0, 0.07, 5)
    C1, path, cached1 = cp.cached_shell_compliance(shell, th, y, folder=tmp_path)
    C2, path2, cached2 = cp.cached_shell_compliance(shell, th, y, folder=tmp_path)
    assert (cached1, cached2) == (False, True) and path == path2 and np.array_equal(C1, C2)
    assert sorted(os.listdir(tmp_path)) == [os.path.basename(path)]
    # a different model is a different key
    _, path3, cached3 = cp.cached_shell_compliance(cp.Shell(0.055, 0.06, 0.0, 0.07, E, NU, "outer", clamp_lo=True),
                                                    th, y, folder=tmp_path)
    assert path3 != path and not cached3


def test_influence_sum_methods_agree(skirt_C):
    from taichi_lube.solid.deformation import InfluenceSum

    x = np.random.default_rng(3).uniform(0, 10, skirt_C.shape[0])
    ref = skirt_C @ x
    assert np.allclose(InfluenceSum(skirt_C, "taichi")(x), ref, rtol=1e-12, atol=0)
    lr = InfluenceSum(skirt_C, "lowrank", lowrank_tol=1e-2)
    assert lr.rank < skirt_C.shape[0] and lr.error <= 1e-2
    s = np.linalg.svd(skirt_C, compute_uv=False)
    assert lr.error == pytest.approx(s[lr.rank] / s[0])
    # the spectral error bounds the error of any product
    assert np.linalg.norm(lr(x) - ref) <= lr.error * s[0] * np.linalg.norm(x) * (1 + 1e-9)


def test_a_loaded_mask_is_served_from_the_all_nodes_matrix_as_its_own_build_would_be(tmp_path):
    """The film-grid matrix of a case with a relief (a loaded mask) is taken from the cached
    all-nodes matrix of the same FE model (the FE grid of a finer film grid): it equals a build
    of its own, the relief's columns zero, and costs no new file."""
    shell = cp.Shell(0.054, 0.06, 0.0, 0.07, E, NU, "outer", clamp_lo=True, boss_y=0.03, boss_radius=0.03)
    th, y = np.linspace(0, np.pi, 9), np.linspace(0, 0.07, 5)
    loaded = np.ones((9, 5), bool)
    loaded[3:6, :] = False
    full, _, _ = cp.cached_shell_compliance(shell, th, y, folder=tmp_path)
    C, path, cached = cp.cached_shell_compliance(shell, th, y, loaded=loaded, folder=tmp_path)
    own = cp.shell_compliance(shell, th, y, loaded=loaded)
    assert cached and len(os.listdir(tmp_path)) == 1
    assert np.abs(C - own).max() <= 1e-12 * np.abs(own).max()
    assert np.all(C[:, ~loaded.ravel()] == 0.0) and np.abs(full[:, ~loaded.ravel()]).max() > 0.0


def test_the_estimate_counts_the_fe_build_only_until_the_compliance_is_cached(tmp_path, monkeypatch):
    """``taichi-lube check``'s estimate includes the FE build of a case whose compliances are not
    in the cache, and leaves it out once ``Elasticity.from_case`` has built them there (and
    ``cached_file`` names what the build wrote): the same case, a shorter estimate."""
    from taichi_lube import load_config
    from taichi_lube.film.skirt import SkirtGrid
    from taichi_lube.preflight import estimate
    from taichi_lube.solid.deformation import Elasticity, builds_compliance, fe_models

    monkeypatch.setenv("TAICHI_LUBE_CACHE", str(tmp_path))
    case = load_config(**{"numerics.grid_theta": 19, "numerics.grid_axial": 11})
    grid = SkirtGrid.from_case(case)
    before = estimate(case)
    assert before.fe_build and builds_compliance(case, grid) and "FE compliance build" in before.describe()
    el = Elasticity.from_case(case, grid, progress=False)
    assert sorted(cp.cached_file(*m) for m in fe_models(case, grid)[0].values()) == sorted(
        el.info[part]["cache"] for part in ("skirt", "liner"))
    after = estimate(case)
    assert not after.fe_build and not builds_compliance(case, grid)
    assert after.seconds < before.seconds and "FE compliance build" not in after.describe()


@pytest.mark.slow
def test_edge_opening_converges_at_second_order_under_a_band_load_and_first_under_one_row():
    """The skirt and barrel's opening at the free lower edge, each grid on its own FE model, the
    axis refined alone (37x11, 37x21, 37x41): under a pressure on a fixed band the changes fall
    at second order; under a load on the edge row alone (the contact's at a small waviness
    amplitude), whose width is the row's half cell, they fall at first order, and the opening
    grows as the row narrows (docs/validation.md, "The compliance under the edge row's load":
    the contact's energy at 12 um does not follow this row's first order, the angles move it)."""
    from examples.edge_compliance import edge_openings

    rows = [edge_openings(g, np.radians(40.0), 7e-3) for g in ((37, 11), (37, 21), (37, 41))]
    for load, lo, hi in (("band", 1.6, 2.4), ("line", 0.6, 1.2)):
        v = [r[load, "sum"] for r in rows]
        d1, d2 = v[1] - v[0], v[2] - v[1]
        assert d1 > 0 and d2 > 0                      # softer as the grid is refined
        assert lo < np.log2(d1 / d2) < hi, (load, v)
    # the one-row load opens the edge more than the same force spread over the band
    assert all(r["line", "sum"] > 1.1 * r["band", "sum"] for r in rows)

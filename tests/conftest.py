import importlib.util
import os
import sys

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
# the tests' own ``python -m taichi_lube.cli`` and ``python -c`` subprocesses must not put their
# working folder (the checkout) first on sys.path either (Python >= 3.11)
os.environ["PYTHONSAFEPATH"] = "1"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _load_examples():
    """Make ``examples/`` (tested code, not shipped) importable without putting the checkout
    on ``sys.path``: with the checkout there, ``import taichi_lube`` would find the source tree
    and the tests would never see what the wheel installs."""
    if "examples" in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(
        "examples", os.path.join(ROOT, "examples", "__init__.py"),
        submodule_search_locations=[os.path.join(ROOT, "examples")])
    module = importlib.util.module_from_spec(spec)
    sys.modules["examples"] = module
    spec.loader.exec_module(module)


_load_examples()

import numpy as np
import pytest

from examples.presets import COARSE as _COARSE, RIGID  # noqa: E402

# the cycle tests run the rigid calibration at coarse settings; test_elastic.py the elastic case
COARSE = {**_COARSE, **RIGID}


def johnson_approach(P, E, amplitude, wavelength):
    """The approach ``delta = (Omega - h)/Omega`` that Johnson's law, the paper's eq. 10 as
    docs/model.md prints it with its constants k_1 = 0.635 and k_2 = 1.0556, gives a contact
    pressure ``P`` [Pa]: ``(P/E) [-k_1 ln((P/E) lambda/(4 Omega)) + k_2]``, 0 where P = 0. An
    explicit evaluation written here, to check the code's roots of the law against."""
    u = np.asarray(P, float) / E
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(u > 0, u * (-0.635 * np.log(u * wavelength / (4 * amplitude)) + 1.0556), 0.0)


def host_jfo_update(d, st, p, g, i, j):
    """Node (i, j) of the arrays p, g set in place to the local JFO solution of its balance
    with its neighbours as they are (omega = 1), from the host stencil ``st`` of the
    discretisation ``d``: R0 = sum aX p_X - sum cX g_X + rc; the full film p = (R0 - bP)/aP,
    or, where that is below p_cav, p_cav with g = (R0 - aP p_cav)/bP clipped to [0, 1]. Written
    here, to check the sweeps' orders against one node at a time."""
    R0 = (st.aE[i, j] * p[st.ie[i], j] + st.aW[i, j] * p[st.iw[i], j]
          + st.aN[i, j] * p[i, st.jn[j]] + st.aS[i, j] * p[i, st.js[j]]
          - st.cE[i, j] * g[st.ie[i], j] - st.cW[i, j] * g[st.iw[i], j]
          - st.cN[i, j] * g[i, st.jn[j]] - st.cS[i, j] * g[i, st.js[j]] + st.rc[i, j])
    aP, bP = st.aP[i, j], st.bP[i, j]
    p_ff = (R0 - bP) / aP
    if p_ff < d.p_cav:
        p[i, j] = d.p_cav
        if bP > 0.0:
            g[i, j] = min(max((R0 - aP * d.p_cav) / bP, 0.0), 1.0)
    else:
        p[i, j], g[i, j] = p_ff, 1.0


def stroke(beta, r, l):
    """The piston's distance below TDC [m] at crank angle ``beta`` [rad], crank radius ``r`` and
    rod length ``l`` [m]: the crank slider's closed form, written here."""
    return r * (1 - np.cos(beta)) + l - np.sqrt(l ** 2 - (r * np.sin(beta)) ** 2)


def friction_work(F, crank_deg, step_deg, r, l):
    """``(work, low, high)`` of a periodic friction force series ``F`` [N] at the crank angles
    ``crank_deg``: the work of eq. 15, int |F| |ds|, by quadrature in the displacement (|F| times
    the stroke each step covers between its half-angles, ``stroke``), not in time as the code
    does (the two differ by (d beta)^2/24 of it, 2e-4 at 4 deg steps); and the bounds that the
    paper's eq. 17 reading, sum |F| s(d beta), must lie within whatever the forces: the work
    times s(d beta) over the longest step's travel below, n s(d beta) max |F| above."""
    b, db = np.radians(np.asarray(crank_deg, float)), np.radians(step_deg)
    travel = np.abs(stroke(b + db / 2, r, l) - stroke(b - db / 2, r, l))
    F = np.abs(np.asarray(F, float))
    work = float(np.sum(F * travel))
    s_db = float(stroke(db, r, l))
    return work, work * s_db / travel.max(), F.size * s_db * F.max()


@pytest.fixture(scope="session")
def shared_simulate(tmp_path_factory):
    """``simulate(case)`` whose CycleResult is computed once per test session, shared by every
    test (and every xdist worker) that runs the same case: the coarse cycles recur across files
    (the elastic default at 19x11 in five of them), and each costs one to two minutes. Keyed by
    ``sweep.case_key`` (the validated case, the files it reads, the code). Only for runs with no
    patched module state: a monkeypatched tolerance does not show in the key."""
    import fcntl
    import pickle

    from taichi_lube import simulate
    from taichi_lube.sweep import case_key

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent                  # the workers' common folder for this session
    root = root / "shared-runs"
    root.mkdir(exist_ok=True)

    def run(case, sim=None, build_progress=False):
        """The result of ``case``; with ``sim`` (its Simulation, for a test that steps on from
        the run's end) that simulation is run in any case. ``build_progress`` is ignored."""
        path = root / f"{case_key(case)}.pkl"
        with open(path.with_suffix(".lock"), "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)        # a worker wanting the same case waits
            if not path.exists():
                res = sim.run() if sim is not None else simulate(case, build_progress=False)
                part = path.with_suffix(".part")
                with open(part, "wb") as f:
                    pickle.dump(res, f)
                os.replace(part, path)
                return res
            if sim is None:
                with open(path, "rb") as f:
                    return pickle.load(f)
        return sim.run()        # cached by another test, but this one needs the stepped simulation

    return run


@pytest.fixture(scope="session")
def coarse_run(shared_simulate):
    """One converged default cycle at coarse settings, shared by the cycle tests: (a Simulation
    of the case, not stepped, and its result)."""
    from taichi_lube import load_config
    from taichi_lube.engine.cycle import Simulation

    case = load_config(**COARSE)
    return Simulation(case, build_progress=False), shared_simulate(case)


def pytest_addoption(parser):
    parser.addoption("--full", action="store_true", default=False,
                     help="also run the long studies (tests marked slow); with -m slow, only them")


# the files whose tests take longest (their shared cycles, the browser, the multigrid
# hierarchies' kernels) go first, so that under xdist's loadfile no long file starts last and
# leaves one core idle at the end
_LONG_FILES = ("test_viz.py", "test_multigrid.py", "test_reliability.py", "test_discontinuous_films.py",
               "test_backends.py", "test_multigrid_any_grid.py", "test_cycle.py", "test_mixed.py",
               "test_fine_grids.py", "test_elastic.py", "test_geometry.py")


def pytest_collection_modifyitems(config, items):
    """The default run leaves out the tests marked ``slow`` (deselected, and counted so);
    ``--full`` keeps them. The long files run first (the order within a file is kept)."""
    rank = {name: k for k, name in enumerate(_LONG_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
    if config.getoption("--full"):
        return
    slow = [item for item in items if item.get_closest_marker("slow")]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [item for item in items if not item.get_closest_marker("slow")]

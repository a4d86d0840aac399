"""Fixed runs for a refactoring that must leave the behaviour unchanged: record them before and
after, then compare.

    python benchmarks/fixed_runs.py record before.npz [--only film,rigid,...]
    python benchmarks/fixed_runs.py compare before.npz after.npz

The runs (each a fixed case, so the two recordings solve the same problems):

- ``film``: the film benchmark set: the journal bearing of ``taichi_lube.demo`` (JFO) on
  64x65 by the default solver, SOR, multigrid and the host path; a 100x100 square by the
  default solver; a pocket and a step strip (host path, finished by Newton); the skirt film of
  the default case at a tilted position (transient, waviness flow factors) and its
  linearisation dR/dh; the film loads there;
- ``rigid``: the rigid coarse cycle (``examples/presets`` COARSE + RIGID);
- ``elastic``: the elastic smooth skirt, coarse (19x11, 4 deg);
- ``contact``: the elastic default case with contact (Omega = 12 um) on its default grid;
- ``mixed``: the default case on 73x41, two cycles from rest.

``compare`` compares the runs both recordings hold and prints, for every array, whether it is the same to the last bit, else its largest
difference relative to the array's largest magnitude, and exits 1 where one exceeds
``--rtol`` (default 0: bit for bit).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time

import numpy as np

RUNS = ("film", "rigid", "elastic", "contact", "mixed")


def _presets():
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples", "presets.py")
    spec = importlib.util.spec_from_file_location("presets", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _case(over):
    from taichi_lube import load_config

    return load_config(None, **over)


def _cycle(out, name, over):
    from taichi_lube.engine.cycle import Simulation

    sim = Simulation(_case(over), build_progress=False)
    res = sim.run()
    out[f"{name}/crank"] = np.asarray(res.crank)
    for k in res.names:
        out[f"{name}/{k}"] = res.array(k)
    out[f"{name}/cycle_errors"] = np.asarray(res.cycle_errors)
    out[f"{name}/converged"] = np.asarray(res.converged)
    s = res.summary()
    for k in ("E_h_J", "E_c_J", "h_min_um"):
        if k in s:
            out[f"{name}/{k}"] = np.asarray(s[k])
    st = sim.final_state
    if st is not None:
        for f in ("e1", "h", "g", "p", "d_s", "d_c", "P_c"):
            out[f"{name}/state_{f}"] = np.asarray(getattr(st, f))


def record_film(out):
    from taichi_lube import solve_reynolds
    from taichi_lube.demo import setup

    _, h, dx, dy, kw, _ = setup(64, 65)
    for solver, backend in (("auto", "taichi"), ("sor", "taichi"), ("multigrid", "taichi"), ("auto", "scipy")):
        s = solve_reynolds(h, dx, dy, tol=1e-8, backend=backend, solver=solver, **kw)
        out[f"film/journal_{solver}_{backend}/p"] = s.p
        out[f"film/journal_{solver}_{backend}/g"] = s.g
        out[f"film/journal_{solver}_{backend}/iterations"] = np.asarray(s.iterations)
    _, h, dx, dy, kw, _ = setup(100, 100)
    kw["bc"] = {"x-": 0.0, "x+": 0.0, "y-": 0.0, "y+": 0.0}
    s = solve_reynolds(h, dx, dy, tol=1e-8, **kw)
    out["film/square/p"], out["film/square/g"] = s.p, s.g
    n = 400
    x = np.linspace(0.0, 1.0, n)
    for kind, h in (("pocket", np.where((x > 0.3) & (x < 0.5), 3e-6, 1e-6) + 0.5e-6 * (1 - x)),
                    ("step", np.where(x < 0.6, 2e-6, 1e-6))):
        s = solve_reynolds(h[:, None], 0.02 / (n - 1), 1e-3, mu=0.01, U=(1.0, 0.0),
                           bc={"x-": 0.0, "x+": 0.0, "y-": "symmetry", "y+": "symmetry"}, tol=1e-8)
        out[f"film/{kind}/p"], out[f"film/{kind}/g"] = s.p, s.g
    record_skirt_film(out)


def record_skirt_film(out):
    from taichi_lube.engine.cycle import Simulation
    from taichi_lube.engine.state import StepState
    from taichi_lube.film import linearise

    presets = _presets()
    sim = Simulation(_case({**presets.COARSE, "numerics.elastic": False}), build_progress=False)
    c = sim.c
    state = StepState.at_rest(sim.grid.thickness(c, 0.0, 0.0))
    crank = sim.crank(380.0)
    ev, _ = sim.model.evaluate(np.array([0.6 * c, -0.7 * c]), state, crank, sim.model.initial_memory())
    out["film/skirt/p"], out["film/skirt/g"], out["film/skirt/P_c"] = ev.sol.p, ev.sol.g, ev.P_c
    lin = linearise(sim.model.problem, ev.sol)
    out["film/skirt/lin_M"] = lin.M.toarray()
    out["film/skirt/lin_B"] = np.asarray(lin.B.toarray() if hasattr(lin.B, "toarray") else lin.B)
    fl = sim.model.loads(ev, crank).film
    out["film/skirt/loads"] = np.array([fl.F, fl.M, fl.F_f, fl.M_f])


def record(path, only):
    os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
    presets = _presets()
    out = {}
    runs = dict(
        film=lambda: record_film(out),
        rigid=lambda: _cycle(out, "rigid", {**presets.COARSE, **presets.RIGID}),
        elastic=lambda: _cycle(out, "elastic", {**presets.COARSE, "surface.waviness_amplitude": "0 um"}),
        contact=lambda: _cycle(out, "contact", {}),
        mixed=lambda: _cycle(out, "mixed", {"numerics.grid_theta": 73, "numerics.grid_axial": 41,
                                            "numerics.start_grid": "none", "numerics.max_cycles": 2}),
    )
    for name in only:
        t = time.perf_counter()
        runs[name]()
        print(f"{name}: {time.perf_counter() - t:.1f} s", flush=True)
        np.savez(path, **out)       # after each run: a long recording keeps what it has


def compare(a_path, b_path, rtol):
    a, b = np.load(a_path), np.load(b_path)
    runs = sorted({k.split("/")[0] for k in a.files} & {k.split("/")[0] for k in b.files})
    print(f"runs in both recordings: {', '.join(runs)}")
    worst = 0.0
    for k in sorted(k for k in set(a.files) | set(b.files) if k.split("/")[0] in runs):
        if k not in a.files or k not in b.files:
            print(f"{k}: only in {'the first' if k in a.files else 'the second'}")
            worst = np.inf
            continue
        x, y = a[k], b[k]
        if x.shape != y.shape:
            print(f"{k}: shapes {x.shape} and {y.shape}")
            worst = np.inf
            continue
        if np.array_equal(x, y, equal_nan=True):
            continue
        scale = float(np.max(np.abs(x))) or 1.0
        rel = float(np.max(np.abs(x.astype(float) - y.astype(float)))) / scale
        worst = max(worst, rel)
        print(f"{k}: differs, max |a - b| / max |a| = {rel:.3e}")
    print(f"largest relative difference: {worst:.3e} ({'bit for bit' if worst == 0 else 'not bit for bit'})")
    return 0 if worst <= rtol else 1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("path")
    r.add_argument("--only", default=",".join(RUNS))
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    c.add_argument("--rtol", type=float, default=0.0)
    args = ap.parse_args(argv)
    if args.cmd == "record":
        only = [s for s in args.only.split(",") if s]
        bad = [s for s in only if s not in RUNS]
        if bad:
            ap.error(f"--only: unknown run(s) {', '.join(bad)}; expected some of {', '.join(RUNS)}")
        record(args.path, only)
        return 0
    return compare(args.a, args.b, args.rtol)


if __name__ == "__main__":
    sys.exit(main())

"""Issue 37's point 6, for a machine with a GPU: the film solve, the influence sum and the
cycle's steps on a GPU arch against the CPU, each side in a fresh process on the same inputs.

- the film solve (``solver="auto"``) of the three films of ``bench_reynolds.py --films`` (the
  cosine film under JFO, the skirt's film at the paper's waviness, the journal with its feed
  groove) on n x n nodes (the journal n x (n + 1)), for the comparison to tol 1e-11 or the
  round-off floor (2e-16 n^2, 2e-10 at 1024), then timed to tol 1e-8 from a cold start;
- the dense influence sum ``C x`` of a 2993-node compliance (``InfluenceSum``: BLAS on the CPU
  side, the Taichi kernel a GPU arch runs on the other; a random symmetric positive definite
  ``C``, seeded);
- the first steps of the default case's rigid cycle on 145x81 from rest, timed each.

The answers are compared to 1e-10 relative (largest difference over the largest value; the
cycle's eccentricities to 1e-8, being the end of nonlinear solves to their own tolerances).
Exit status 1 where one differs by more, 2 where the arch cannot start.

    python benchmarks/bench_device.py [--arch cuda] [--n 1024] [--steps 5]

``--arch cpu`` runs both sides on the CPU: a dry run of the script on a machine without a GPU.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

FILM_TOL = 1e-10
CYCLE_TOL = 1e-8


class _Stop(Exception):
    pass


class _StepClock:
    """A run's observer: the wall time at each step's end; stops the run after ``steps``."""

    def __init__(self, steps):
        self.steps, self.t, self.e = steps, [time.perf_counter()], None

    def on_step(self, cycle, n, values, fields):
        self.t.append(time.perf_counter())
        self.e = [float(values["e_t"]), float(values["e_b"])]
        if n >= self.steps:
            raise _Stop


def child(out, n, steps, kernel):
    """One side's answers (``out``.npz) and times (printed as JSON), on ``TAICHI_LUBE_ARCH``;
    ``kernel``: the influence sum by its Taichi kernel (a GPU arch's path), else by BLAS."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import bench_reynolds as B
    from taichi_lube import load_config, runtime
    from taichi_lube.engine.cycle import Simulation
    from taichi_lube.film import solve
    from taichi_lube.solid.deformation import InfluenceSum

    cfg = runtime.ensure_init()
    arrays, times = {}, {"arch": cfg.arch}
    for name, make in (("cosine", B._cosine), ("skirt", B._skirt), ("journal", B._journal)):
        pb, h, U = make(n)
        arrays[name] = solve(pb, h, U, tol=max(1e-11, 2e-16 * n * n)).p      # near the round-off floor
        t0 = time.perf_counter()
        sol = solve(pb, h, U, tol=1e-8)
        times[name] = (time.perf_counter() - t0, sol.solver, sol.iterations)
    rng = np.random.default_rng(0)
    A = rng.standard_normal((2993, 2993)) / 2993
    C, x = A @ A.T + np.eye(2993) * 1e-3, rng.standard_normal(2993)
    S = InfluenceSum(C, method="taichi" if kernel else "numpy")     # both exact: no truncation
    arrays["influence"] = S(x)
    t0 = time.perf_counter()
    for _ in range(20):
        S(x)
    times["influence"] = ((time.perf_counter() - t0) / 20, S.method, 20)
    case = load_config(**{"numerics.grid_theta": 145, "numerics.grid_axial": 81, "numerics.elastic": False,
                          "numerics.start_grid": "none"})
    clock = _StepClock(steps)
    try:
        Simulation(case, build_progress=False).run(observer=clock)
    except _Stop:
        pass
    arrays["e"] = np.array(clock.e)
    times["steps"] = list(np.diff(clock.t))
    np.savez(out, **arrays)
    print(json.dumps(times))


def side(arch, n, steps, folder, kernel):
    out = os.path.join(folder, f"{arch}-{int(kernel)}.npz")
    env = dict(os.environ, TAICHI_LUBE_ARCH=arch, TI_SKIP_VERSION_CHECK="ON")
    r = subprocess.run([sys.executable, __file__, "--child", out, "--n", str(n), "--steps", str(steps),
                        *(["--kernel"] if kernel else [])], capture_output=True, text=True, env=env)
    if r.returncode != 0:
        sys.stderr.write(r.stdout[-2000:] + r.stderr[-4000:])
        raise SystemExit(f"bench_device: the {arch} side failed (exit {r.returncode}); see above")
    return np.load(out), json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", default="cuda", help="the GPU arch to compare with the CPU (cpu: a dry run)")
    ap.add_argument("--n", type=int, default=1024, help="nodes a side of the film solves")
    ap.add_argument("--steps", type=int, default=5, help="cycle steps on 145x81")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--kernel", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        return child(a.child, a.n, a.steps, a.kernel)
    with tempfile.TemporaryDirectory() as folder:
        (ref, t_ref), (dev, t_dev) = side("cpu", a.n, a.steps, folder, False), side(a.arch, a.n, a.steps, folder, True)
        print(f"| work | cpu | {t_dev['arch']} | max difference (relative) |")
        print("|---|---|---|---|")
        bad = False
        for k in ("cosine", "skirt", "journal", "influence"):
            d = float(np.abs(dev[k] - ref[k]).max() / np.abs(ref[k]).max())
            bad |= d > FILM_TOL
            (tc, mc, ic), (tg, mg, ig) = t_ref[k], t_dev[k]
            what = f"film solve {k}, {a.n} a side" if k != "influence" else "influence sum, 2993 nodes"
            print(f"| {what} | {1e3 * tc:.2f} ms ({mc}, {ic}) | {1e3 * tg:.2f} ms ({mg}, {ig}) | {d:.1e} |")
        d = float(np.abs(dev["e"] - ref["e"]).max() / np.abs(ref["e"]).max())
        bad |= d > CYCLE_TOL
        print(f"| rigid cycle step 145x81 (median of steps 2 to {a.steps}) | "
              f"{1e3 * np.median(t_ref['steps'][1:]):.1f} ms | {1e3 * np.median(t_dev['steps'][1:]):.1f} ms | "
              f"{d:.1e} (e_t, e_b) |")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

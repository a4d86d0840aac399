"""A finite journal bearing with an axial feed groove and JFO cavitation: the film solver's
demo, ``taichi-lube demo`` (also examples/journal_bearing.py).

The film ruptures in the diverging half and reforms ahead of the groove; the demo solves
with both backends and reports the load, the attitude angle and the cavitated area.

    python -m taichi_lube.demo
"""

from __future__ import annotations

import time

import numpy as np

from taichi_lube import solve_reynolds

CASE = dict(R=0.025, c=50e-6, L=0.025, eps=0.6, mu=0.02, U=10.0, p_feed=1e5)


def setup(nx=128, ny=33, **over):
    c = {**CASE, **over}
    th = np.arange(nx) * 2.0 * np.pi / nx
    h = np.repeat((c["c"] * (1.0 + c["eps"] * np.cos(th)))[:, None], ny, axis=1)
    groove = np.zeros((nx, ny), bool)
    groove[: max(1, nx // 64), ny // 4: ny - ny // 4] = True   # at the largest gap
    dx = 2.0 * np.pi * c["R"] / nx
    dy = c["L"] / (ny - 1)
    kw = dict(mu=c["mu"], U=(c["U"], 0.0), fixed=groove, p_fixed=c["p_feed"],
              bc={"x-": "periodic", "x+": "periodic", "y-": 0.0, "y+": 0.0})
    return th, h, dx, dy, kw, c


def run(nx=128, ny=33, cavitation="jfo", backend="taichi", **over):
    th, h, dx, dy, kw, c = setup(nx, ny, **over)
    t0 = time.perf_counter()
    sol = solve_reynolds(h, dx, dy, cavitation=cavitation, backend=backend, **kw)
    wall = time.perf_counter() - t0
    wz = np.full(ny, dy)
    wz[[0, -1]] *= 0.5
    area = np.outer(np.full(nx, dx), wz)
    w_cos = float(np.sum(sol.p * np.cos(th)[:, None] * area))
    w_sin = float(np.sum(sol.p * np.sin(th)[:, None] * area))
    return dict(sol=sol, wall_s=wall, load_N=float(np.hypot(w_cos, w_sin)),
                attitude_deg=float(np.degrees(np.arctan2(w_sin, -w_cos))),
                p_max_MPa=float(sol.p.max() / 1e6),
                cavitated_fraction=float((sol.g < 1.0).mean()))


def main(nx=128, ny=33, out=print):
    out(f"taichi-lube film solver demo: journal bearing R={CASE['R']*1e3:g} mm, L={CASE['L']*1e3:g} mm, "
        f"c={CASE['c']*1e6:g} um, eps={CASE['eps']}, U={CASE['U']} m/s, feed groove at "
        f"{CASE['p_feed']/1e5:g} bar, JFO cavitation, grid {nx}x{ny}")
    out(f"{'backend':8s} {'load [N]':>10s} {'attitude':>9s} {'p_max [MPa]':>12s} {'cavitated':>10s} "
        f"{'iters':>6s} {'time [s]':>9s}")
    rows = {}
    run(nx, ny)  # start Taichi and load its kernels outside the timing
    for backend in ("taichi", "scipy"):
        r = run(nx, ny, backend=backend)
        rows[backend] = r
        out(f"{backend:8s} {r['load_N']:10.2f} {r['attitude_deg']:8.2f}d {r['p_max_MPa']:12.4f} "
            f"{r['cavitated_fraction']:10.3f} {r['sol'].iterations:6d} {r['wall_s']:9.3f}")
    dp = np.abs(rows["taichi"]["sol"].p - rows["scipy"]["sol"].p).max() / rows["scipy"]["sol"].p.max()
    out(f"max |p_taichi - p_scipy| / p_max = {dp:.2e}")
    return rows


if __name__ == "__main__":
    main()

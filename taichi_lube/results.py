"""Results of a cycle simulation: series over crank angle, fields of the last cycle, summary.

``CycleResult.to_dataset()`` gives an xarray Dataset (SI units in each variable's ``units``
attribute; coordinates ``crank`` [deg], ``theta`` [rad], ``y`` [m]). ``write(dir)`` writes
``results.nc`` (netCDF4 via h5netcdf), ``series.csv`` and ``summary.json``, each atomically
(temporary file, then rename), so a folder never holds half a result.
"""

from __future__ import annotations

import csv
import json
import os
import tempfile

import numpy as np

UNITS = {"e_t": "m", "e_b": "m", "e_t_dot": "m/s", "e_b_dot": "m/s", "h_min": "m", "h_min_theta": "rad",
         "h_min_y": "m", "p_max": "Pa", "F_h": "N", "M_h": "N m", "F_f": "N", "M_f": "N m",
         "F_c": "N", "M_c": "N m", "F_fc": "N", "M_fc": "N m", "p_c_max": "Pa", "contact_nodes": "1", "F_side": "N",
         "F_G": "N", "p_gas": "Pa", "s": "m", "v": "m/s", "d_max": "m", "elastic_iters": "1", "newton_iters": "1", "solves": "1", "residual": "1"}


def contact_ranges(crank, on, step):
    """[[start, end], ...] crank-angle intervals [deg] in which any node is in contact."""
    out = []
    start = None
    for d, c in zip(crank, on):
        if c and start is None:
            start = d
        if not c and start is not None:
            out.append([float(start), float(d - step)])
            start = None
    if start is not None:
        out.append([float(start), float(crank[-1])])
    return out


def energy_loss(force, velocity, dt):
    """Energy dissipated over a periodic series [J]: sum |F| |v| dt (periodic rectangle rule)."""
    return float(np.sum(np.abs(force) * np.abs(velocity)) * dt)


class CycleResult:
    def __init__(self, sim, names):
        self.sim = sim
        self.names = names
        self.cycle = 0
        self.cycle_errors: list[float] = []
        self.converged = False
        self.failed = False
        self.message = ""
        self.keep_fields = sim.case.output["fields"]
        self._reset()

    def _reset(self):
        self.crank: list[float] = []
        self.series = {k: [] for k in self.names}
        self.fields = {"p": [], "g": [], "h": [], "P_c": [], "d": []}

    # lifecycle, driven by Simulation.run
    def begin_cycle(self, cycle):
        self.cycle = cycle
        self._reset()

    def record(self, deg, e, edot, h, sol, loads, info):
        g = self.sim.grid
        wet = ~g.relief
        hw = np.where(wet, h, np.inf)
        k = np.unravel_index(int(np.argmin(hw)), h.shape)
        kin = info["kin"]
        fl, cl = loads.film, loads.contact
        vals = dict(e_t=e[0], e_b=e[1], e_t_dot=edot[0], e_b_dot=edot[1], h_min=hw[k],
                    h_min_theta=g.theta[k[0]], h_min_y=g.y[k[1]], p_max=float(sol.p.max()), F_h=fl.F,
                    M_h=fl.M, F_f=fl.F_f, M_f=fl.M_f, F_c=cl.F, M_c=cl.M, F_fc=cl.F_f, M_fc=cl.M_f,
                    p_c_max=float(loads.P_c.max()), contact_nodes=int((loads.P_c > 0).sum()),
                    F_side=self.sim.piston.side_force(kin["F_G"], fl.F_f + cl.F_f, kin["z_ddot"], kin["phi"]),
                    F_G=kin["F_G"], p_gas=kin["p_gas"], s=kin["s"], v=kin["v"],
                    d_max=float(np.max(np.where(wet, loads.d, -np.inf))), elastic_iters=loads.elastic_iters,
                    newton_iters=info["newton_iters"], solves=info["solves"], residual=info["residual"])
        self.crank.append(deg)
        for name in self.names:
            self.series[name].append(float(vals[name]))
        if self.keep_fields:
            self.fields["p"].append(sol.p.copy())
            self.fields["g"].append(sol.g.copy())
            self.fields["h"].append(h.copy())
            self.fields["P_c"].append(loads.P_c.copy())
            self.fields["d"].append(loads.d.copy())

    def end_cycle(self, periodic_err):
        self.cycle_errors.append(periodic_err)

    def fail(self, message):
        self.failed = True
        self.converged = False
        self.message = message

    def finish(self, converged, message=""):
        self.converged = converged
        self.message = message

    # what a user reads
    def array(self, name):
        return np.asarray(self.series[name])

    def summary(self) -> dict:
        s = {k: self.array(k) for k in self.names}
        crank = np.asarray(self.crank)
        out = dict(converged=bool(self.converged), failed=bool(self.failed), message=self.message,
                   cycles=int(self.cycle), periodicity_errors=[float(x) for x in self.cycle_errors],
                   steps=int(len(crank)), crank_step_deg=float(self.sim.step_deg), rpm=float(self.sim.rpm))
        if len(crank):
            i = int(np.argmin(s["h_min"]))
            out.update(
                h_min_um=float(s["h_min"][i] * 1e6), h_min_crank_deg=float(crank[i]),
                h_min_theta_deg=float(np.degrees(s["h_min_theta"][i])), h_min_y_mm=float(s["h_min_y"][i] * 1e3),
                e_t_range_um=[float(s["e_t"].min() * 1e6), float(s["e_t"].max() * 1e6)],
                e_b_range_um=[float(s["e_b"].min() * 1e6), float(s["e_b"].max() * 1e6)],
                p_h_max_MPa=float(s["p_max"].max() / 1e6),
                p_h_max_crank_deg=float(crank[int(np.argmax(s["p_max"]))]),
                F_h_max_N=float(s["F_h"][int(np.argmax(np.abs(s["F_h"])))]),
                F_h_max_crank_deg=float(crank[int(np.argmax(np.abs(s["F_h"])))]),
                F_fh_max_N=float(np.max(np.abs(s["F_f"]))),
                E_h_J=energy_loss(s["F_f"], s["v"], self.sim.dt) if self.converged else float("nan"),
                p_c_max_MPa=float(s["p_c_max"].max() / 1e6),
                p_c_max_crank_deg=float(crank[int(np.argmax(s["p_c_max"]))]),
                F_c_max_N=float(s["F_c"][int(np.argmax(np.abs(s["F_c"])))]),
                F_fc_max_N=float(np.max(np.abs(s["F_fc"]))),
                mu_p=float(self.sim.mu_p),
                E_c_J=energy_loss(s["F_fc"], s["v"], self.sim.dt) if self.converged else float("nan"),
                contact_ranges_deg=contact_ranges(crank, s["contact_nodes"] > 0, self.sim.step_deg),
                solves_per_step=float(np.mean(s["solves"])), newton_per_step=float(np.mean(s["newton_iters"])),
                d_max_um=float(s["d_max"].max() * 1e6))
        el = self.sim.elastic
        out["elastic"] = el is not None
        if el is not None:
            out["compliance"] = el.info
        if "E_h_J" in out:
            out["E_f_J"] = out["E_h_J"] + out["E_c_J"]
            out["E_c_over_E_f"] = out["E_c_J"] / out["E_f_J"] if out["E_f_J"] > 0 else float("nan")
        out["case"] = self.sim.case.as_dict()
        return out

    def to_dataset(self):
        import xarray as xr

        crank = np.asarray(self.crank)
        data = {k: ("crank", self.array(k), {"units": UNITS[k]}) for k in self.names}
        coords = {"crank": ("crank", crank, {"units": "deg"}),
                  "theta": ("theta", self.sim.grid.theta, {"units": "rad"}),
                  "y": ("y", self.sim.grid.y, {"units": "m"})}
        if self.keep_fields and self.fields["p"]:
            for name, units in (("p", "Pa"), ("g", "1"), ("h", "m"), ("P_c", "Pa"), ("d", "m")):
                data[name] = (("crank", "theta", "y"), np.stack(self.fields[name]), {"units": units})
        attrs = {"summary": json.dumps(self.summary()), "converged": int(self.converged)}
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def write(self, out_dir) -> dict:
        """Write results.nc, series.csv and summary.json into ``out_dir``; return their paths."""
        os.makedirs(out_dir, exist_ok=True)
        paths = {}
        ds = self.to_dataset()
        paths["results.nc"] = _atomic(out_dir, "results.nc", lambda p: ds.to_netcdf(p, engine="h5netcdf"))

        def write_csv(p):
            with open(p, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(["crank_deg"] + [f"{k}_{UNITS[k].replace(' ', '')}" for k in self.names])
                for i, d in enumerate(self.crank):
                    w.writerow([f"{d:.6g}"] + [f"{self.series[k][i]:.10g}" for k in self.names])

        paths["series.csv"] = _atomic(out_dir, "series.csv", write_csv)
        summary = self.summary()

        def write_json(p):
            with open(p, "w") as f:
                json.dump(summary, f, indent=2, allow_nan=True)

        paths["summary.json"] = _atomic(out_dir, "summary.json", write_json)
        return paths


def _atomic(out_dir, name, writer):
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=out_dir)
    os.close(fd)
    try:
        writer(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)      # mkstemp makes 0600; results are ordinary files
        final = os.path.join(out_dir, name)
        os.replace(tmp, final)
        return final
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise

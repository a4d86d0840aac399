"""The cycle streamed to Rerun while it computes: ``LiveStream(sim, address)`` is a
``Simulation.run`` observer (``taichi-lube run --rerun [ADDRESS]``).

It sends the blueprint of the saved recordings (``viz.rerun_rec``) and then one row per
converged crank step, of every cycle: the piston's pose, the skirt's colours, the maps and the
series, on the timelines ``step`` (all steps of the run, the default here), ``crank_angle``
(degrees within the cycle; later cycles overlay earlier ones) and ``cycle``. After each cycle
it logs the periodicity error (``series/convergence/periodicity_error``) and a line in ``log``;
the converged cycle is marked there. ``address``: a viewer's gRPC address
(``rerun+http://127.0.0.1:9876/proxy``); None spawns the native viewer (``spawn_viewer``).

The colour scales are fixed before the run (``p_scale``, ``pc_scale``), since the run's
largest pressures are not known yet.
"""

from __future__ import annotations

import numpy as np

from .rerun_rec import SERIES, Scene, blueprint, series_styles
from .scene import EXAGGERATION

P_SCALE = 3e6
"""Top of the film-pressure colour scale [Pa] (the default case peaks near 2.3 MPa)."""
PC_SCALE = 10e6
"""Top of the contact-pressure colour scale [Pa]."""


def spawn_viewer(wait=2.0):
    """Start the native Rerun viewer (its gRPC server on 127.0.0.1, a free port) and return its
    address; a RuntimeError, one line, where it cannot start (no display)."""
    import socket

    from .rerun_rec import start_viewer

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    try:
        start_viewer(["--bind", "127.0.0.1", "--port", str(port)], wait)
    except RuntimeError as exc:
        raise RuntimeError(f"{exc}; on a machine without a display give a viewer's address, --rerun "
                           "rerun+http://HOST:9876/proxy, or record to a file with --rrd") from None
    return f"rerun+http://127.0.0.1:{port}/proxy"


class LiveStream:
    def __init__(self, sim, address=None, exaggeration=EXAGGERATION, p_scale=P_SCALE, pc_scale=PC_SCALE):
        import rerun as rr

        self.rr = rr
        rec = rr.RecordingStream("taichi-lube")
        rec.connect_grpc(address or spawn_viewer())
        self.rec = rec
        self.step = 0
        info = sim.run_info()
        geo = info.geometry
        skirt = -(geo.skirt_drop + geo.skirt_growth[None, :]) if geo is not None else None
        bore = geo.bore_deviation + geo.bore_growth[None, :] if geo is not None else None
        rec.send_blueprint(blueprint("step", exaggeration, p_scale, pc_scale, True, live=True))
        series_styles(rec)
        self.mdeg = abs(sim.step_deg - round(sim.step_deg)) > 1e-12
        rec.log("summary", rr.TextDocument(f"{sim.case.source} at {sim.rpm:g} rpm, streaming live: the summary "
                                           "follows in the log when the run ends"), static=True)
        self.scene = Scene(rec, info.theta, info.y, sim.case.R, sim.case.skirt.length, sim.c, skirt, bore,
                           exaggeration, p_scale, pc_scale, relief=np.asarray(sim.grid.relief, bool))

    def on_step(self, cycle, n, values, fields):
        rr, rec = self.rr, self.rec
        rec.set_time("step", sequence=self.step)
        rec.set_time("cycle", sequence=int(cycle))
        if self.mdeg:
            rec.set_time("crank_angle_mdeg", sequence=int(round(values["crank"] * 1e3)))
        else:
            rec.set_time("crank_angle", sequence=int(round(values["crank"])))
        self.step += 1
        for name, (entity, k) in SERIES.items():
            rec.log(entity, rr.Scalars(float(values[name]) * k))
        self.scene.frame(values["e_t"], values["e_b"], tuple(np.asarray(f) for f in fields))

    def on_cycle(self, cycle, error, periodic):
        rr, rec = self.rr, self.rec
        rec.log("series/convergence/periodicity_error", rr.Scalars(float(error)))
        rec.log("log", rr.TextLog(f"cycle {cycle}: periodicity error {error:.3g} of the clearance"
                                  + (" - periodic: this is the converged cycle" if periodic else ""),
                                  level="INFO" if periodic else "DEBUG"))

    def close(self, summary=None):
        if summary is not None:
            import json

            rr = self.rr
            self.rec.log("log", rr.TextLog(("converged: " if summary.get("converged") else "not converged: ")
                                           + json.dumps({k: v for k, v in summary.items() if k != "case"},
                                                        default=str)))
        self.rec.flush()
        self.rec.disconnect()

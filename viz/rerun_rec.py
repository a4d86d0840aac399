"""Rerun recordings (rerun-sdk 0.41) of a cycle result: ``record(result, "cycle.rrd")``.

Entities (lengths in mm, the motion exaggerated; see ``viz/scene.py``):

- ``world/bore``: the bore, line strips (static);
- ``world/piston``: the piston's transform per step (lateral shift and tilt, exaggerated);
  ``world/piston/skirt``: the full skirt surface, vertex colours = total pressure (film +
  contact) on viridis from 0 to ``scale_MPa`` (the cycle's largest film pressure; white above);
  ``world/piston/contact``: the skirt nodes in contact, red points, per step;
- ``maps/pressure``, ``maps/contact`` and ``maps/fill``: the film pressure, the contact
  pressure and the fill fraction over (theta, y) as images, theta down the rows;
- ``series/<panel>/<name>``: motion (e_t, e_b, h_min [um]), loads (F_h, F_c, F_side [N]),
  friction (F_fh, F_fc [N]), pressure (p_max, p_c_max [MPa]), one row per step of the last
  cycle, sent as columns;
- a blueprint (``blueprint``): the layout the viewer opens with;
- ``summary``: the run's summary.json as a text document (static).

Timelines: ``step`` (0, 1, ...) and ``crank_angle`` (the crank angle in degrees, a sequence of
integers when every step is a whole degree, else of millidegrees: ``crank_angle_mdeg``).
"""

from __future__ import annotations

import json

import numpy as np

from .scene import EXAGGERATION, bore_rings, colour_scale, load_result, mirror, piston_pose, pressure_scale, skirt_mesh

# series name in the result -> (entity, factor to the unit in the entity name), by panel
SERIES = {"e_t": ("series/motion/e_t_um", 1e6), "e_b": ("series/motion/e_b_um", 1e6),
          "h_min": ("series/motion/h_min_um", 1e6),
          "F_h": ("series/loads/F_h_N", 1.0), "F_c": ("series/loads/F_c_N", 1.0), "F_side": ("series/loads/F_side_N", 1.0),
          "F_f": ("series/friction/F_fh_N", 1.0), "F_fc": ("series/friction/F_fc_N", 1.0),
          "p_max": ("series/pressure/p_max_MPa", 1e-6), "p_c_max": ("series/pressure/p_c_max_MPa", 1e-6)}
PANELS = {"motion": "motion [um]: e_t, e_b (negative: thrust side), h_min",
          "loads": "lateral loads [N]: film F_h, contact F_c, side force",
          "friction": "friction [N]: hydrodynamic F_fh, contact F_fc",
          "pressure": "peak pressures [MPa]: film p_max, contact P_c,max"}


def blueprint(timeline, exaggeration, p_scale, pc_scale, fields=True, live=False):
    """The layout sent with every recording: the 3-D piston large, the unrolled skirt maps with
    their scales in their titles, the series in four panels, the summary; the crank angle the
    timeline. ``p_scale``, ``pc_scale`` [Pa]: the tops of the film and contact colour maps."""
    import rerun.blueprint as rrb

    left = [rrb.Spatial3DView(origin="world", name=f"piston and bore: motion and shapes x{exaggeration:g}, "
                                                   "colour: film + contact pressure, red: contact")]
    if fields:
        left.append(rrb.Horizontal(
            rrb.Spatial2DView(origin="maps/pressure", name=f"film pressure, viridis 0 to {p_scale / 1e6:.3g} MPa "
                                                           "(rows: theta from the thrust side, columns: y)"),
            rrb.Spatial2DView(origin="maps/contact", name=f"contact pressure, magma 0 to {pc_scale / 1e6:.3g} MPa"),
            rrb.Spatial2DView(origin="maps/fill", name="fill fraction, black 0 to white 1")))
    right = [rrb.TimeSeriesView(origin=f"series/{k}", name=v) for k, v in PANELS.items()]
    if live:            # the run as it goes: convergence per cycle, and its log
        right.append(rrb.TimeSeriesView(origin="series/convergence", name="periodicity error per cycle [of c]"))
        right.append(rrb.TextLogView(origin="log", name="run log"))
    right.append(rrb.TextDocumentView(origin="summary", name="summary"))
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(*left, row_shares=[3, 1] if fields else None),
                                        rrb.Vertical(*right), column_shares=[3, 2]),
                         rrb.TimePanel(timeline=timeline, state="expanded"), collapse_panels=True)


def _timelines(crank):
    """(step indices, (crank timeline name, its integer values))."""
    steps = np.arange(crank.size)
    if np.allclose(crank, np.round(crank)):
        return steps, ("crank_angle", np.round(crank).astype(np.int64))
    return steps, ("crank_angle_mdeg", np.round(crank * 1e3).astype(np.int64))


def record(result, path, exaggeration=EXAGGERATION, spawn=False):
    """Write ``result`` (a path to results.nc, or a ``viz.scene.Result``) to the .rrd ``path``."""

    res = load_result(result) if isinstance(result, (str, bytes)) or hasattr(result, "__fspath__") else result
    import os
    import tempfile

    folder = os.path.dirname(os.path.abspath(str(path)))
    fd, tmp = tempfile.mkstemp(prefix=".rrd.", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        _write(res, tmp, exaggeration)
        os.replace(tmp, str(path))
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    if spawn:
        spawn_viewer(path)
    return str(path)


def _write(res, path, exaggeration):
    import rerun as rr

    rec = rr.RecordingStream("taichi-lube")
    rec.save(str(path))
    crank = res.crank
    steps, (tl_name, tl_vals) = _timelines(crank)
    summary = dict(res.summary)
    head = f"{res.warning}\n\n" if res.warning else ""
    rec.log("summary", rr.TextDocument(head + json.dumps({k: v for k, v in summary.items() if k != "case"}, indent=2)
                                       + f"\n\nexaggeration of the motion: {exaggeration:g}x",
                                       media_type=rr.MediaType.TEXT), static=True)
    if res.warning:
        rec.log("warning", rr.TextLog(res.warning, level=rr.TextLogLevel.WARN), static=True)
    theta, y = res.ds["theta"].values, res.ds["y"].values
    idx = [rr.TimeColumn("step", sequence=steps), rr.TimeColumn(tl_name, sequence=tl_vals)]
    for name, (entity, k) in SERIES.items():
        rec.send_columns(entity, indexes=idx, columns=rr.Scalars.columns(scalars=res.series(name) * k))
    e_t, e_b = res.series("e_t"), res.series("e_b")
    vmax = pressure_scale(res) if res.has_fields() else 1.0
    pcmax = max(float(res.ds["P_c"].values.max()), 1.0) if res.has_fields() else 1.0
    rec.send_blueprint(blueprint(tl_name, exaggeration, vmax, pcmax, res.has_fields()))
    scene = Scene(rec, theta, y, res.R, res.L, res.c, res.shape("skirt_shape"), res.shape("bore_shape"),
                  exaggeration, vmax, pcmax)
    fields = (res.ds["p"].values, res.ds["g"].values, res.ds["P_c"].values) if res.has_fields() else None
    for i in range(crank.size):
        rec.set_time("step", sequence=int(steps[i]))
        rec.set_time(tl_name, sequence=int(tl_vals[i]))
        scene.frame(e_t[i], e_b[i], None if fields is None else tuple(f[i] for f in fields))
    rec.flush()
    rec.disconnect()


class Scene:
    """The 3-D scene and the maps of one recording stream: the bore and the skirt's mesh are
    logged once (static), then ``frame`` logs one step at the stream's current time. Shared by
    the saved recording (``record``) and the live stream (``viz.rerun_live``)."""

    def __init__(self, rec, theta, y, R, L, c, skirt_shape, bore_shape, exaggeration, p_scale, pc_scale):
        import rerun as rr
        from matplotlib import colormaps

        self.rec, self.theta, self.L, self.k = rec, theta, L, exaggeration
        self.p_scale, self.pc_scale = p_scale, pc_scale
        self.magma = colormaps["magma"]
        rec.log("world/bore", rr.LineStrips3D(bore_rings(R, L, c, shape=(theta, y, bore_shape), exaggeration=exaggeration),
                                              colors=[[160, 160, 160]]), static=True)
        self.V, F = skirt_mesh(theta, y, R, skirt_shape, exaggeration)
        rec.log("world/piston/skirt", rr.Mesh3D(vertex_positions=self.V, triangle_indices=F), static=True)
        rec.log("maps/scale", rr.TextDocument(f"colour: total pressure (film + contact), viridis from 0 to "
                                              f"{p_scale / 1e6:.3f} MPa; white above; contact pressure: magma from 0 "
                                              f"to {pc_scale / 1e6:.3f} MPa"), static=True)

    def frame(self, e_t, e_b, fields):
        """One step: the piston's pose (eccentricities [m]) and, with ``fields`` = (p, g, P_c)
        (theta, y) [Pa, 1, Pa], the skirt's colours, the maps and the contact nodes."""
        import rerun as rr

        rec = self.rec
        tr, tilt = piston_pose(e_t, e_b, self.L, self.k)
        rec.log("world/piston", rr.Transform3D(translation=tr, rotation_axis_angle=rr.RotationAxisAngle(
            axis=[0.0, 1.0, 0.0], angle=rr.Angle(rad=float(tilt)))))
        if fields is None:
            return
        p, g, Pc = fields
        cols = colour_scale(mirror(self.theta, (p + Pc)[None])[0], self.p_scale).reshape(-1, 3)
        rec.log("world/piston/skirt", rr.Mesh3D.from_fields(vertex_colors=(cols * 255).astype(np.uint8)))
        rec.log("maps/pressure", rr.Image((colour_scale(p, self.p_scale) * 255).astype(np.uint8)))
        rec.log("maps/contact", rr.Image((self.magma(np.clip(Pc / self.pc_scale, 0, 1))[..., :3] * 255).astype(np.uint8)))
        rec.log("maps/fill", rr.Image((np.clip(g, 0, 1) * 255).astype(np.uint8), color_model="L"))
        on = mirror(self.theta, Pc[None])[0].ravel() > 0
        rec.log("world/piston/contact", rr.Points3D(self.V[on], colors=[[230, 30, 30]], radii=1.2))


def rerun_executable():
    """The native ``rerun`` binary that rerun-sdk ships (``rerun_cli/rerun``). Not the ``rerun``
    script on PATH: that is a Python wrapper around it, and stopping the wrapper leaves the
    binary serving."""
    import os
    import shutil

    try:
        import rerun_cli

        exe = os.path.join(os.path.dirname(rerun_cli.__file__), "rerun")
        if os.path.exists(exe):
            return exe
    except ImportError:
        pass
    exe = shutil.which("rerun")
    if exe is None:
        raise RuntimeError("no `rerun` executable (it comes with rerun-sdk): cannot serve the web viewer")
    return exe


def serve_web(path, host="127.0.0.1", web_port=None, grpc_port=None):
    """Serve Rerun's web viewer with the recording ``path``, by the ``rerun`` executable bound to
    ``host`` (default: this machine only; Rerun's own default is every interface). Returns
    (process, url to open)."""
    import socket
    import subprocess
    from urllib.parse import quote

    exe = rerun_executable()

    def free():
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
            s.bind((host, 0))
            return s.getsockname()[1]

    web, grpc = web_port or free(), grpc_port or free()
    from .process import die_with_parent

    proc = subprocess.Popen([exe, str(path), "--serve-web", "--bind", host, "--port", str(grpc),
                             "--web-viewer-port", str(web)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True, preexec_fn=die_with_parent())
    shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
    shown = f"[{shown}]" if ":" in shown else shown
    return proc, f"http://{shown}:{web}/?url={quote(f'rerun+http://{shown}:{grpc}/proxy', safe='')}"


def spawn_viewer(path):
    """Open ``path`` in the Rerun viewer (the ``rerun`` executable), if one is installed."""
    import shutil
    import subprocess

    exe = shutil.which("rerun")
    if exe is None:
        print(f"taichi-lube: no Rerun viewer on PATH; open {path} with `rerun {path}`")
        return None
    return subprocess.Popen([exe, str(path)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

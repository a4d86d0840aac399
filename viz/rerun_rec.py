"""Rerun recordings (rerun-sdk 0.41) of a cycle result: ``record(result, "cycle.rrd")``.

Entities (lengths in mm, the motion exaggerated; see ``viz/scene.py``):

- ``world/bore``: the bore, line strips (static);
- ``world/piston``: the piston's transform per step (lateral shift and tilt, exaggerated);
  ``world/piston/skirt``: the full skirt surface with the relief as a hole, vertex colours =
  the film pressure on viridis from 0 to the cycle's largest film pressure, the nodes in
  contact in the contact colour (``scene.CONTACT_RGB``); ``world/piston/contact``: those nodes
  as points, per step;
- ``maps/pressure``, ``maps/contact`` and ``maps/fill``: the film pressure, the contact
  pressure and the fill fraction as images oriented as the report's maps (columns: theta from
  the thrust side, rows: height from the skirt's top down), each with its colour bar
  (``<map>/colourbar``, static, drawn below the map);
- ``series/<panel>/<name>``: motion (e_t, e_b, h_min [um]), loads (F_h, F_c, F_side [N]),
  friction (F_fh, F_fc [N]), pressure (p_max, p_c_max [MPa]), one row per step of the last
  cycle, sent as columns;
- a blueprint (``blueprint``): the layout the viewer opens with;
- ``summary``: the run's main results as a Markdown table (static).

Timelines: ``step`` (0, 1, ...) and ``crank_angle`` (the crank angle in degrees, a sequence of
integers when every step is a whole degree, else of millidegrees: ``crank_angle_mdeg``). The
saved recording's crank angle runs over the 720 degrees that end at the cycle's peak film
pressure (the steps after it taken 720 degrees earlier, the cycle being periodic): Rerun opens
a recording at the end of its timeline, so it opens there, at the frame the Meshcat page
opens on.
"""

from __future__ import annotations

import numpy as np

from .scene import (CONTACT_RGB, EXAGGERATION, ORIENTATION, bore_rings, colour_scale, load_result, mirror,
                    orientation_arrows, piston_pose, pressure_scale, skirt_colours, skirt_mesh)

# series name in the result -> (entity, factor to the unit in the entity name), by panel
SERIES = {"e_t": ("series/motion/e_t_um", 1e6), "e_b": ("series/motion/e_b_um", 1e6),
          "h_min": ("series/motion/h_min_um", 1e6),
          "F_h": ("series/loads/F_h_N", 1.0), "F_c": ("series/loads/F_c_N", 1.0), "F_side": ("series/loads/F_side_N", 1.0),
          "F_f": ("series/friction/F_fh_N", 1.0), "F_fc": ("series/friction/F_fc_N", 1.0),
          "p_max": ("series/pressure/p_max_MPa", 1e-6), "p_c_max": ("series/pressure/p_c_max_MPa", 1e-6)}
PANELS = {"motion": "[um] e_t blue, e_b orange, h_min green",
          "loads": "[N] film F_h blue, contact F_c orange, side green",
          "friction": "friction [N] film blue, contact orange",
          "pressure": "[MPa] film p_max blue, contact P_c,max orange"}
LINE_COLOURS = ([31, 119, 180], [255, 127, 14], [44, 160, 44])
"""The series' colours in each panel, in the order of ``SERIES`` (the titles name them; the
panels show no legend, which covered the curves)."""


def blueprint(timeline, exaggeration, p_scale, pc_scale, fields=True, live=False, ranges=None):
    """The layout sent with every recording: the 3-D piston large, the unrolled skirt maps with
    their colour bars, the series in four panels, the summary; the crank angle the timeline.
    ``p_scale``, ``pc_scale`` [Pa]: the tops of the film and contact colour maps; ``ranges``:
    {panel: (low, high)} of each series panel's values (a saved recording's; its axis is set
    to it, padded, where Rerun's own fit labelled a single tick)."""
    import rerun.blueprint as rrb

    left = [rrb.Spatial3DView(origin="world", name=f"piston and bore: motion and shapes x{exaggeration:g}; "
                                                   "colour: film pressure, pink: contact")]
    if fields:
        left.append(rrb.Horizontal(
            rrb.Spatial2DView(origin="maps/pressure", name="film p [MPa]"),
            rrb.Spatial2DView(origin="maps/contact", name="contact P_c [MPa]"),
            rrb.Spatial2DView(origin="maps/fill", name="fill")))

    def axis(k):
        if not ranges or k not in ranges:
            return None
        lo, hi = ranges[k]
        pad = 0.08 * (hi - lo) if hi > lo else 1.0
        return rrb.ScalarAxis(range=(float(lo - pad), float(hi + pad)))

    series = [rrb.TimeSeriesView(origin=f"series/{k}", name=v, plot_legend=rrb.PlotLegend(visible=False),
                                 axis_y=axis(k)) for k, v in PANELS.items()]
    # four panels in a 2 x 2 grid: stacked in one column they were too short for their ticks
    right = [rrb.Grid(*series, grid_columns=2)]
    if live:            # the run as it goes: convergence per cycle, and its log
        right.append(rrb.Horizontal(rrb.TimeSeriesView(origin="series/convergence",
                                                       name="periodicity error per cycle [of c]"),
                                    rrb.TextLogView(origin="log", name="run log")))
    right.append(rrb.TextDocumentView(origin="summary", name="summary"))
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(*left, row_shares=[3, 1] if fields else None),
                                        rrb.Vertical(*right, row_shares=[3] + [1] * (len(right) - 1)),
                                        column_shares=[4, 5]),
                         rrb.TimePanel(timeline=timeline, state="collapsed"), collapse_panels=True)


def _timelines(crank, peak=None):
    """(step indices, (crank timeline name, its integer values)); with ``peak`` (a step), the
    steps after it taken a cycle (720 deg) earlier, so that the timeline ends at the peak."""
    steps = np.arange(crank.size)
    crank = np.asarray(crank, float)
    if peak is not None:
        crank = np.where(steps > peak, crank - 720.0, crank)
    if np.allclose(crank, np.round(crank)):
        return steps, ("crank_angle", np.round(crank).astype(np.int64))
    return steps, ("crank_angle_mdeg", np.round(crank * 1e3).astype(np.int64))


SUMMARY_ROWS = (("h_min_um", "h_min", "um"), ("h_min_crank_deg", "h_min at", "deg"),
                ("p_h_max_MPa", "film p_max", "MPa"), ("p_c_max_MPa", "contact P_c,max", "MPa"),
                ("F_c_max_N", "contact F_c,max", "N"), ("E_h_J", "film friction loss E_h", "J"),
                ("E_c_J", "contact friction loss E_c", "J"), ("E_f_J", "total friction loss E_f", "J"),
                ("E_c_over_E_f", "contact share E_c/E_f", ""), ("cycles", "cycles run", ""),
                ("rpm", "engine speed", "rpm"))


def summary_table(summary, warning=None, exaggeration=None):
    """The run's main results as a Markdown table (what the summary view shows)."""
    rows = ["| result | value | unit |", "|---|---|---|"]
    for key, label, unit in SUMMARY_ROWS:
        v = summary.get(key)
        if v is None:
            continue
        rows.append(f"| {label} | {v:.4g} | {unit} |" if isinstance(v, float) else f"| {label} | {v} | {unit} |")
    ranges = summary.get("contact_ranges_deg")
    if ranges:
        rows.append("| contact | " + ", ".join(f"{a:g} to {b:g}" for a, b in ranges) + " | deg |")
    head = f"**{warning}**\n\n" if warning else ""
    tail = f"\n\nMotion and shapes drawn x{exaggeration:g}." if exaggeration else ""
    return head + "\n".join(rows) + tail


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
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)        # as any file the user writes, not mkstemp's 0600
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
    steps, (tl_name, tl_vals) = _timelines(crank, int(np.argmax(res.series("p_max"))))
    rec.log("summary", rr.TextDocument(summary_table(res.summary, res.warning, exaggeration),
                                       media_type=rr.MediaType.MARKDOWN), static=True)
    if res.warning:
        rec.log("warning", rr.TextLog(res.warning, level=rr.TextLogLevel.WARN), static=True)
    theta, y = res.ds["theta"].values, res.ds["y"].values
    idx = [rr.TimeColumn("step", sequence=steps), rr.TimeColumn(tl_name, sequence=tl_vals)]
    for name, (entity, k) in SERIES.items():
        rec.send_columns(entity, indexes=idx, columns=rr.Scalars.columns(scalars=res.series(name) * k))
    series_styles(rec)
    e_t, e_b = res.series("e_t"), res.series("e_b")
    vmax = pressure_scale(res) if res.has_fields() else 1.0
    pcmax = max(float(res.ds["P_c"].values.max()), 1.0) if res.has_fields() else 1.0
    ranges = {}
    for name, (entity, k) in SERIES.items():
        v = res.series(name) * k
        lo, hi = ranges.get(entity.split("/")[1], (np.inf, -np.inf))
        ranges[entity.split("/")[1]] = (min(lo, float(v.min())), max(hi, float(v.max())))
    rec.send_blueprint(blueprint(tl_name, exaggeration, vmax, pcmax, res.has_fields(), ranges=ranges))
    scene = Scene(rec, theta, y, res.R, res.L, res.c, res.shape("skirt_shape"), res.shape("bore_shape"),
                  exaggeration, vmax, pcmax, relief=res.relief)
    fields = (res.ds["p"].values, res.ds["g"].values, res.ds["P_c"].values) if res.has_fields() else None
    for i in range(crank.size):
        rec.set_time("step", sequence=int(steps[i]))
        rec.set_time(tl_name, sequence=int(tl_vals[i]))
        scene.frame(e_t[i], e_b[i], None if fields is None else tuple(f[i] for f in fields))
    rec.flush()
    rec.disconnect()


def orientation(rec, R):
    """Arrows with labels (static, mm) from the bore's axis above the skirt: to the thrust side
    (-X), the anti-thrust side (+X), along the pin axis (Y) and up, as on the Meshcat page."""
    import rerun as rr

    arrows = orientation_arrows(R)
    labels = [label for label, _, _ in ORIENTATION]
    rec.log("world/orientation", rr.Arrows3D(origins=[arrows[k][0] * 1e3 for k in labels],
                                             vectors=[(arrows[k][1] - arrows[k][0]) * 1e3 for k in labels],
                                             labels=labels, colors=[[(c >> 16) & 255, (c >> 8) & 255, c & 255]
                                                                    for _, _, c in ORIENTATION],
                                             show_labels=True), static=True)


def series_styles(rec):
    """Each series' name and colour (static): the panels' titles say which colour is which."""
    import rerun as rr

    count = {}
    for name, (entity, _) in SERIES.items():
        panel = entity.split("/")[1]
        k = count[panel] = count.get(panel, -1) + 1
        rec.log(entity, rr.SeriesLines(colors=[LINE_COLOURS[k]], names=[entity.split("/")[-1]], widths=[2.0]),
                static=True)


def colour_bar(cmap, top, label, width=360, height=84):
    """An RGB image of a horizontal colour bar with ticks from 0 to ``top`` and its ``label``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width / 100, height / 100), dpi=100)
    ax = fig.add_axes([0.04, 0.62, 0.92, 0.22])
    ax.imshow(np.linspace(0, 1, 256)[None], cmap=cmap, aspect="auto", extent=[0, top, 0, 1])
    ax.set_yticks([])
    ax.tick_params(labelsize=8, pad=1)
    ax.set_xlabel(label, fontsize=8, labelpad=1)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


class Scene:
    """The 3-D scene and the maps of one recording stream: the bore and the skirt's mesh are
    logged once (static), then ``frame`` logs one step at the stream's current time. Shared by
    the saved recording (``record``) and the live stream (``viz.rerun_live``)."""

    def __init__(self, rec, theta, y, R, L, c, skirt_shape, bore_shape, exaggeration, p_scale, pc_scale, relief=None):
        import rerun as rr
        from matplotlib import colormaps

        self.rec, self.theta, self.L, self.k = rec, theta, L, exaggeration
        self.p_scale, self.pc_scale = p_scale, pc_scale
        self.magma, self.cividis = colormaps["magma"], colormaps["cividis"]
        rec.log("world/bore", rr.LineStrips3D(bore_rings(R, L, c, shape=(theta, y, bore_shape), exaggeration=exaggeration),
                                              colors=[[160, 160, 160]]), static=True)
        self.V, F = skirt_mesh(theta, y, R, skirt_shape, exaggeration, hole=relief)
        self.dry = None if relief is None else np.asarray(relief, bool).T        # the maps' (y, theta)
        rec.log("world/piston/skirt", rr.Mesh3D(vertex_positions=self.V, triangle_indices=F), static=True)
        orientation(rec, R)
        # each map's colour bar below it, scaled to the map's width (a map is one pixel a node)
        nt, ny = len(theta), len(y)
        for entity, cmap, top, label in (("maps/pressure", "viridis", p_scale / 1e6, "film pressure [MPa]"),
                                         ("maps/contact", "magma", pc_scale / 1e6, "contact pressure [MPa]"),
                                         ("maps/fill", "cividis", 1.0, "fill fraction (1: full film)")):
            bar = colour_bar(cmap, top, f"{label}\nleft: theta = 0, the thrust side; top: the skirt's top")
            s = nt / bar.shape[1]
            rec.log(f"{entity}/colourbar", rr.Transform3D(translation=[0.0, ny + 0.5, 0.0], scale=s), static=True)
            rec.log(f"{entity}/colourbar", rr.Image(bar), static=True)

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
        cols = skirt_colours(*(mirror(self.theta, f[None])[0] for f in (p, Pc)), self.p_scale).reshape(-1, 3)
        rec.log("world/piston/skirt", rr.Mesh3D.from_fields(vertex_colors=(cols * 255).astype(np.uint8)))
        # the maps as the report draws them: theta across (from the thrust side), height down,
        # the nodes without skirt (relief, windows) grey
        for entity, rgb in (("maps/pressure", colour_scale(p.T, self.p_scale)),
                            ("maps/contact", self.magma(np.clip(Pc.T / self.pc_scale, 0, 1))[..., :3]),
                            ("maps/fill", self.cividis(np.clip(g.T, 0, 1))[..., :3])):
            if self.dry is not None:
                rgb = np.where(self.dry[..., None], 0.6, rgb)
            rec.log(entity, rr.Image((rgb * 255).astype(np.uint8)))
        on = mirror(self.theta, Pc[None])[0].ravel() > 0
        rec.log("world/piston/contact", rr.Points3D(self.V[on], colors=[[int(255 * v) for v in CONTACT_RGB]], radii=1.2))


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
        raise RuntimeError("no `rerun` executable (it comes with rerun-sdk, the viz extra): no viewer can start")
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
    # WebGL: Rerun's WebGPU renderer fails in software-rendered browsers (headless Chromium);
    # an empty examples manifest: offline, the viewer would keep fetching its online list
    return proc, (f"http://{shown}:{web}/?url={quote(f'rerun+http://{shown}:{grpc}/proxy', safe='')}"
                  f"&renderer=webgl&manifest_url={quote(EMPTY_MANIFEST, safe='')}")


EMPTY_MANIFEST = "data:application/json,[]"


def start_viewer(args, wait=2.0):
    """Start the native Rerun viewer (``rerun_executable``) with ``args``, in a session of its
    own so that it outlives the command; a RuntimeError with Rerun's own reason, one line,
    where it exits within ``wait`` s (no display). Its stderr goes to a file, not a pipe that
    a viewer left running would fill."""
    import re
    import subprocess
    import tempfile
    import time

    log = tempfile.TemporaryFile()
    proc = subprocess.Popen([rerun_executable(), *args], stdout=subprocess.DEVNULL, stderr=log,
                            start_new_session=True)
    t0 = time.monotonic()
    while time.monotonic() - t0 < wait:
        if proc.poll() is not None:
            log.seek(0)
            err = [ln for ln in log.read().decode("utf-8", "replace").splitlines() if "rror" in ln]
            # Rerun's line names the Rust source it failed in: the reason is what follows
            why = re.sub(r" at \S+\.rs:\d+", "", err[-1].strip()) if err else ""
            raise RuntimeError("the Rerun viewer could not start" + (f" ({why})" if why else ""))
        time.sleep(0.1)
    log.close()
    return proc


def spawn_viewer(path):
    """Open ``path`` in the native Rerun viewer. Where it cannot start (no display) the
    recording stays written and a one-line warning says how to open it elsewhere."""
    import sys

    try:
        return start_viewer([str(path)])
    except (RuntimeError, OSError) as exc:
        print(f"taichi-lube: warning: {exc}; the recording is in {path}: open it with `rerun {path}` where "
              "there is a display", file=sys.stderr)
        return None
"""Meshcat scene of a cycle result: the bore, the piston moving (exaggerated, see
``viz/scene.py``) and the skirt's total pressure frame by frame.

Meshcat animates transforms and properties, not vertex colours, so each frame is its own
coloured mesh (on a skirt coarsened to at most ``max_theta`` x ``max_y`` nodes, and at most
``max_frames`` frames of the last cycle), and the animation keys each frame's ``visible``.

- ``serve(result, host)``: a live viewer (``viz.meshcat_server``, bound to ``host``, by default
  127.0.0.1 only); returns it and its URL.
- ``write_html(result, path)``: a self-contained page (three.js and the scene inlined as data
  URLs): it works offline.
"""

from __future__ import annotations

import numpy as np

from .scene import EXAGGERATION, bore_rings, colour_scale, full_domain, load_result, mirror, piston_pose, pressure_scale, skirt_mesh


def _frames(n, max_frames, p_max=None):
    """The steps drawn as frames, evenly over the cycle; with ``p_max`` (per step), rotated to
    open at the frame of the cycle's peak film pressure (at 0 deg the skirt is nearly unloaded)."""
    frames = np.unique(np.linspace(0, n - 1, min(n, max_frames)).round().astype(int))
    if p_max is not None:
        frames = np.roll(frames, -int(np.argmax(np.asarray(p_max)[frames])))
    return frames


def build_scene(vis, result, exaggeration=EXAGGERATION, max_frames=72, max_theta=19, max_y=11, fps=24):
    """Fill ``vis`` (a meshcat Visualizer) with the scene and its animation; return the frames."""
    import meshcat.animation as ma
    import meshcat.geometry as mg
    import meshcat.transformations as mt

    res = load_result(result) if not hasattr(result, "ds") else result
    theta, y = res.ds["theta"].values, res.ds["y"].values
    if full_domain(theta):          # the same spacing over twice the arc, periodic
        ti = np.unique(np.linspace(0, theta.size, min(theta.size, 2 * max_theta - 2), endpoint=False).round()
                       .astype(int))
    else:
        ti = np.unique(np.linspace(0, theta.size - 1, min(theta.size, max_theta)).round().astype(int))
    yi = np.unique(np.linspace(0, y.size - 1, min(y.size, max_y)).round().astype(int))
    V, F = skirt_mesh(theta[ti], y[yi], res.R, res.shape("skirt_shape")[np.ix_(ti, yi)], exaggeration)
    V, F = V / 1e3, F.astype(np.uint32)          # meshcat works in metres
    vis.delete()
    # the skirt's centre at the origin, where the camera's orbit turns
    root = vis["cycle"]
    root.set_transform(mt.translation_matrix([0.0, 0.0, res.L / 2]))
    for k, strip in enumerate(bore_rings(res.R, res.L, res.c, shape=(theta, y, res.shape("bore_shape")),
                                         exaggeration=exaggeration)):
        root["bore"][f"line{k}"].set_object(mg.Line(mg.PointsGeometry((strip / 1e3).T), mg.LineBasicMaterial(color=0x666666)))
    frames = _frames(res.crank.size, max_frames, res.series("p_max"))
    ptot = res.total_pressure()[:, ti][:, :, yi] if res.has_fields() else None
    vmax = pressure_scale(res) if res.has_fields() else 1.0
    for n, i in enumerate(frames):
        if ptot is not None:
            col = colour_scale(mirror(theta[ti], ptot[i][None])[0], vmax).reshape(-1, 3)
        else:
            col = np.full((V.shape[0], 3), 0.7)
        # unlit: the colours are the legend's, not shaded darker
        root["piston"][f"frame{n:03d}"].set_object(mg.TriangularMeshGeometry(V, F, color=col),
                                                    mg.MeshBasicMaterial(vertexColors=True))
        root["piston"][f"frame{n:03d}"].set_property("visible", n == 0)
    anim = ma.Animation(default_framerate=fps)
    e_t, e_b = res.series("e_t"), res.series("e_b")
    for n, i in enumerate(frames):
        tr, tilt = piston_pose(e_t[i], e_b[i], res.L, exaggeration)
        with anim.at_frame(vis, n) as f:
            f["cycle"]["piston"].set_transform(mt.translation_matrix(tr / 1e3) @ mt.rotation_matrix(tilt, [0, 1, 0]))
            # a boolean track holds its value between keys: each frame's mesh is keyed
            # visible at its own frame and hidden at its neighbours'
            for m in range(max(0, n - 1), min(frames.size, n + 2)):
                f["cycle"]["piston"][f"frame{m:03d}"].set_property("visible", "boolean", m == n)
    vis.set_animation(anim, play=True, repetitions=0)
    # the default camera frames a metre-sized scene: frame the skirt (R about 0.06 m), from the
    # thrust side and above
    r = 2.6 * res.R
    vis["/Cameras/default/rotated/<object>"].set_property("position", [-0.75 * r, 0.45 * r, 0.5 * r])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    return frames


VIRIDIS_STOPS = 9


def overlay(res, frames, exaggeration, fps=24):
    """HTML of the static page's legend and readout: the colour scale with its units, the
    exaggeration, and the crank angle, h_min and contact state of the frame on screen (a script
    reads meshcat's animation clock). ``#frame=N`` in the page's address opens it paused at
    frame N."""
    import html as _html
    import json as _json

    from matplotlib import colormaps

    vmax = pressure_scale(res) if res.has_fields() else 1.0
    cm = colormaps["viridis"]
    stops = ", ".join(f"rgb({int(255 * c[0])},{int(255 * c[1])},{int(255 * c[2])}) {100 * k / (VIRIDIS_STOPS - 1):.0f}%"
                      for k, c in enumerate(cm(np.linspace(0, 1, VIRIDIS_STOPS))))
    crank = res.crank[frames]
    data = {"fps": fps, "crank": [round(float(v), 6) for v in crank],
            "h_min_um": [round(float(v) * 1e6, 6) for v in res.series("h_min")[frames]],
            "p_max_MPa": [round(float(v) / 1e6, 6) for v in res.series("p_max")[frames]],
            "contact_nodes": [int(v) for v in res.series("contact_nodes")[frames]],
            "p_c_max_MPa": [round(float(v) / 1e6, 6) for v in res.series("p_c_max")[frames]]}
    style = ("position:absolute;left:12px;background:rgba(255,255,255,0.88);font:14px sans-serif;"
             "padding:8px 10px;border-radius:4px;color:#111;z-index:10")
    warning = ""
    if res.warning:
        warning = (f'<div id="tl-warning" style="{style};top:96px;color:#b00020;font-weight:bold;max-width:480px">'
                   f"{_html.escape(res.warning)}</div>")
    return warning + f"""
<div id="tl-legend" style="{style};bottom:12px;width:260px">
  <div>skirt colour: film + contact pressure</div>
  <div style="height:14px;margin:4px 0;background:linear-gradient(to right, {stops})"></div>
  <div style="display:flex;justify-content:space-between"><span>0</span><span id="tl-vmax">{vmax / 1e6:.3g} MPa</span></div>
  <div>white: above {vmax / 1e6:.3g} MPa (the contact)</div>
  <div id="tl-exaggeration">motion and shapes drawn x{exaggeration:g}</div>
</div>
<div id="tl-readout" data-frame="0" style="{style};top:12px;font-size:16px"></div>
<script>
(function () {{
  var D = {_json.dumps(data)};
  var el = document.getElementById("tl-readout");
  function show(n) {{
    n = Math.max(0, Math.min(D.crank.length - 1, n));
    el.dataset.frame = n;
    var c = D.contact_nodes[n] > 0 ? "contact: " + D.contact_nodes[n] + " nodes, P_c,max " + D.p_c_max_MPa[n].toFixed(2) + " MPa"
                                   : "no contact";
    el.innerHTML = "crank angle <b>" + D.crank[n].toFixed(1) + " deg</b><br>h_min " + D.h_min_um[n].toFixed(2) +
                   " um, film p_max " + D.p_max_MPa[n].toFixed(2) + " MPa<br>" + c;
  }}
  var m = /frame=(\\d+)/.exec(location.hash);
  var fixed = m ? parseInt(m[1], 10) : null;
  function tick() {{
    if (typeof viewer === "undefined" || !viewer.animator) {{ show(0); return; }}
    if (fixed === -1) return;             // paused where the address asked
    if (fixed !== null) {{
      if (viewer.animator.duration > 0) {{
        viewer.animator.pause();
        viewer.animator.seek(fixed / D.fps);
        viewer.animator.display_progress(fixed / D.fps);
        show(fixed);
        fixed = -1;
      }}
      return;
    }}
    show(Math.floor(viewer.animator.time * D.fps + 1e-6));
  }}
  show(0);
  setInterval(tick, 40);
}})();
</script>
<!-- {_html.escape(str(res.summary.get("case", {}).get("source", "")))} -->
"""


def start_server(host="127.0.0.1", port=None, timeout=30.0, overlay=None):
    """Start ``viz.meshcat_server`` bound to ``host`` (``overlay``: HTML inserted into its page);
    return (process, zmq_url, web_url)."""
    import os
    import subprocess
    import sys
    import time

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    cmd = [sys.executable, "-u", "-m", "viz.meshcat_server", "--host", host] + ([] if port is None else ["--port", str(port)])
    if overlay is not None:
        import tempfile

        fd, path = tempfile.mkstemp(prefix="taichi-lube-overlay.", suffix=".html")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(overlay)
        cmd += ["--overlay", path]
    from .process import die_with_parent

    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, start_new_session=True,
                                preexec_fn=die_with_parent())
        urls, t0 = {}, time.monotonic()
        while len(urls) < 2:
            line = proc.stdout.readline().decode("utf-8", "replace").strip()
            if not line and proc.poll() is not None:
                err = proc.stderr.read().decode("utf-8", "replace").strip().splitlines()
                raise RuntimeError(f"the meshcat server on {host} did not start: {err[-1] if err else 'exited'}")
            if "=" in line:
                k, v = line.split("=", 1)
                urls[k] = v
            if time.monotonic() - t0 > timeout:
                proc.kill()
                raise RuntimeError(f"the meshcat server on {host} did not start within {timeout:g} s")
    finally:
        if overlay is not None and os.path.exists(path):
            os.remove(path)             # read by the server before it printed its address; gone either way
    return proc, urls["zmq_url"], urls["web_url"]


def serve(result, host="127.0.0.1", port=None, **kw):
    """Start a meshcat server bound to ``host`` (default: this machine only), build the scene;
    return (visualizer, url). The result is read and checked before the server starts."""
    import contextlib
    import io

    import meshcat

    res = load_result(result) if not hasattr(result, "ds") else result
    frames = _frames(res.crank.size, kw.get("max_frames", 72), res.series("p_max"))
    proc, zmq_url, web_url = start_server(host, port, overlay=overlay(res, frames, kw.get("exaggeration", EXAGGERATION),
                                                                      kw.get("fps", 24)))
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            vis = meshcat.Visualizer(zmq_url=zmq_url)
        vis.window.server_proc = proc
        build_scene(vis, res, **kw)
    except BaseException:
        proc.kill()
        raise
    return vis, web_url


def write_html(result, path, **kw):
    """Write a self-contained HTML page of the scene (no network requests) to ``path``."""
    import os
    import tempfile

    import contextlib
    import io

    import meshcat

    res = load_result(result) if not hasattr(result, "ds") else result     # checked before anything is written
    proc, zmq_url, _ = start_server("127.0.0.1")         # a page needs the server; this machine only
    try:
        with contextlib.redirect_stdout(io.StringIO()):      # meshcat prints its URL
            vis = meshcat.Visualizer(zmq_url=zmq_url)
    except BaseException:
        proc.kill()
        raise
    vis.window.server_proc = proc
    try:
        frames = build_scene(vis, res, **kw)
        html = vis.static_html()
        extra = overlay(res, frames, kw.get("exaggeration", EXAGGERATION))
        i = html.rfind("</body>")
        html = html[:i] + extra + html[i:]
    finally:
        _stop(vis)
    import glob

    folder = os.path.dirname(os.path.abspath(path))
    base = os.path.basename(path)
    for stale in glob.glob(os.path.join(glob.escape(folder), f".{glob.escape(base)}.*.html.tmp")):
        os.remove(stale)                # left by an interrupted write of the same page
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{base}.", suffix=".html.tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(html)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return len(frames)


def _stop(vis):
    """Stop the meshcat server subprocess behind ``vis``."""
    win = getattr(vis, "window", None)
    sock = getattr(win, "zmq_socket", None)
    if sock is not None:
        # unsent requests would hold the process at exit once the server is gone (zmq's
        # default linger is forever)
        sock.close(linger=0)
    proc = getattr(win, "server_proc", None)
    if proc is not None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except Exception:  # noqa: BLE001
            proc.kill()

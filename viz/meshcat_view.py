"""Meshcat scene of a cycle result: the bore, the piston moving (exaggerated, see
``viz/scene.py``), the skirt's film pressure and contact frame by frame, and what orients it:
arrows and labels for the thrust and anti-thrust sides, the pin axis and up, and the crown,
pin and rod drawn simply (not to scale) so that the tilt reads.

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

from .scene import (CONTACT_RGB, EXAGGERATION, ORIENTATION, bore_rings, full_domain, load_result, mirror,
                    orientation_arrows, piston_pose, pressure_scale, skirt_colours, skirt_mesh)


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
    V, F = skirt_mesh(theta[ti], y[yi], res.R, res.shape("skirt_shape")[np.ix_(ti, yi)], exaggeration,
                      hole=res.relief[np.ix_(ti, yi)])
    V, F = V / 1e3, F.astype(np.uint32)          # meshcat works in metres
    vis.delete()
    # the skirt's centre at the origin, where the camera's orbit turns
    root = vis["cycle"]
    root.set_transform(mt.translation_matrix([0.0, 0.0, res.L / 2]))
    for k, strip in enumerate(bore_rings(res.R, res.L, res.c, shape=(theta, y, res.shape("bore_shape")),
                                         exaggeration=exaggeration)):
        root["bore"][f"line{k}"].set_object(mg.Line(mg.PointsGeometry((strip / 1e3).T), mg.LineBasicMaterial(color=0x666666)))
    frames = _frames(res.crank.size, max_frames, res.series("p_max"))
    fields = (res.ds["p"].values[:, ti][:, :, yi], res.ds["P_c"].values[:, ti][:, :, yi]) if res.has_fields() else None
    vmax = pressure_scale(res) if res.has_fields() else 1.0
    _orientation(root, res, mg, mt)
    body = _piston_body(root["piston"]["body"], res, mg, mt)
    for n, i in enumerate(frames):
        if fields is not None:
            p, Pc = (mirror(theta[ti], f[i][None])[0] for f in fields)
            col = skirt_colours(p, Pc, vmax).reshape(-1, 3)
        else:
            col = np.full((V.shape[0], 3), 0.7)
        # unlit: the colours are the legend's, not shaded darker
        root["piston"][f"frame{n:03d}"].set_object(mg.TriangularMeshGeometry(V, F, color=col),
                                                    mg.MeshBasicMaterial(vertexColors=True))
        root["piston"][f"frame{n:03d}"].set_property("visible", n == 0)
    anim = ma.Animation(default_framerate=fps)
    e_t, e_b = res.series("e_t"), res.series("e_b")
    rod = rod_angle(res)
    for n, i in enumerate(frames):
        tr, tilt = piston_pose(e_t[i], e_b[i], res.L, exaggeration)
        with anim.at_frame(vis, n) as f:
            f["cycle"]["piston"].set_transform(mt.translation_matrix(tr / 1e3) @ mt.rotation_matrix(tilt, [0, 1, 0]))
            f["cycle"]["piston"]["body"]["rod"].set_transform(body["pin"] @ mt.rotation_matrix(-rod[i], [0, 1, 0]))
            # a boolean track holds its value between keys: each frame's mesh is keyed
            # visible at its own frame and hidden at its neighbours'
            for m in range(max(0, n - 1), min(frames.size, n + 2)):
                f["cycle"]["piston"][f"frame{m:03d}"].set_property("visible", "boolean", m == n)
    vis.set_animation(anim, play=True, repetitions=0)
    # the default camera frames a metre-sized scene: frame the skirt (R about 0.06 m) from the
    # pin side (-Y), a little above and toward the thrust side, so that the thrust side is on the
    # left, the lateral motion and the tilt across the screen, and the pin shows through the
    # relief (the camera's frame is three.js's, Y up: meshcat's (x, y, z) is (x, -z, y) there)
    r = 2.6 * res.R
    vis["/Cameras/default/rotated/<object>"].set_property("position", [-0.3 * r, 0.35 * r, 0.95 * r])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    return frames


def rod_angle(res):
    """The rod's angle phi [rad] at each step, sin(phi) = (r / l) sin(crank): positive while the
    crank pin is on the anti-thrust side (+X), as in ``taichi_lube.engine.kinematics``."""
    eng = res.summary["case"]["engine"]
    return np.arcsin(eng["crank_radius"] / eng["rod_length"] * np.sin(np.radians(res.crank)))


def _grey(mg, opacity=0.45):
    return mg.MeshLambertMaterial(color=0x9a9a9a, opacity=opacity, transparent=True)


def _piston_body(node, res, mg, mt):
    """The crown, the pin and a stub of the rod under ``node`` (the piston's frame, metres),
    drawn simply (ASSUMED proportions, not the case's): the crown and ring belt a disc of the
    skirt's radius above its top, the pin along Y at ``piston.a`` below the top (and the pin
    offset along X), the rod hanging from the pin. Returns {"pin": the pin's transform}."""
    R = res.R
    a = res.summary["case"]["piston"]["a"]
    off = res.summary["case"]["piston"].get("pin_offset", 0.0)
    up = mt.rotation_matrix(np.pi / 2, [1, 0, 0])       # meshcat's cylinders lie along Y
    # opaque, a little inside the skirt: a translucent crown tinted the skirt's top edge pink,
    # the contact's colour
    node["crown"].set_object(mg.Cylinder(0.4 * R, 0.97 * R), mg.MeshLambertMaterial(color=0xb8b8b8))
    node["crown"].set_transform(mt.translation_matrix([0.0, 0.0, 0.2 * R]) @ up)
    pin = mt.translation_matrix([off, 0.0, -a])
    node["pin"].set_object(mg.Cylinder(1.7 * R, 0.22 * R), _grey(mg, 0.8))
    node["pin"].set_transform(pin)
    node["rod"]["bar"].set_object(mg.Box([0.3 * R, 0.25 * R, 2.0 * R]), _grey(mg, 0.8))
    node["rod"]["bar"].set_transform(mt.translation_matrix([0.0, 0.0, -1.0 * R]))
    node["rod"].set_transform(pin)
    return {"pin": pin}


def _text_png(text, colour):
    """A PNG of ``text`` in ``colour`` (0xRRGGBB) on a transparent ground, and its aspect."""
    import io

    import matplotlib.image as mpimg
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(0.16 * len(text) + 0.4, 0.5), dpi=100)
    fig.patch.set_alpha(0.0)
    fig.text(0.5, 0.5, text, ha="center", va="center", fontsize=22, color=f"#{colour:06x}", weight="bold")
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    buf = io.BytesIO()
    mpimg.imsave(buf, np.ascontiguousarray(rgba), format="png")
    return buf.getvalue(), rgba.shape[1] / rgba.shape[0]


def _orientation(root, res, mg, mt):
    """Arrows from the bore's axis above the skirt to the thrust side (-X), the anti-thrust
    side (+X), along the pin axis (Y) and up (+Z), each with its label: a text texture on a
    thin plate whose face toward the camera's side (-Y) alone is drawn (from behind, three.js
    shows a texture mirrored)."""
    R = res.R
    arrows = orientation_arrows(R)
    for label, _, colour in ORIENTATION:
        start, end = arrows[label]
        key = label.replace(" ", "-")
        seg = np.array([start, end]).T
        root["orientation"][key]["arrow"].set_object(mg.Line(mg.PointsGeometry(seg), mg.LineBasicMaterial(color=colour,
                                                                                                          linewidth=3)))
        root["orientation"][key]["tip"].set_object(mg.Sphere(0.025 * R), mg.MeshBasicMaterial(color=colour))
        root["orientation"][key]["tip"].set_transform(mt.translation_matrix(end))
        png, aspect = _text_png(label, colour)
        h = 0.13 * R
        plate = mg.Box([aspect * h, 1e-4, h])
        tex = mg.ImageTexture(mg.PngImage(png))
        root["orientation"][key]["label"].set_object(plate, mg.MeshBasicMaterial(map=tex, transparent=True, side=0))
        root["orientation"][key]["label"].set_transform(mt.translation_matrix(end + np.array([0.0, 0.0, 0.1 * R])))


VIRIDIS_STOPS = 9


def overlay(res, frames, exaggeration, fps=24):
    """HTML of the static page's legend, orientation key, readout and crank-angle control: the
    colour scale with its units, the contact's colour, the exaggeration, what the arrows and
    grey shapes are; the crank angle, h_min and contact state of the frame on screen (a script
    reads meshcat's animation clock); a slider in crank degrees that pauses the animation at
    the frame it is moved to. ``#frame=N`` in the page's address opens it paused at frame N."""
    import html as _html
    import json as _json

    from matplotlib import colormaps

    vmax = pressure_scale(res) if res.has_fields() else 1.0
    cm = colormaps["viridis"]
    stops = ", ".join(f"rgb({int(255 * c[0])},{int(255 * c[1])},{int(255 * c[2])}) {100 * k / (VIRIDIS_STOPS - 1):.0f}%"
                      for k, c in enumerate(cm(np.linspace(0, 1, VIRIDIS_STOPS))))
    ticks = "".join(f"<span>{vmax / 1e6 * k / 4:.3g}</span>" for k in range(5))
    contact = "rgb({},{},{})".format(*(int(255 * v) for v in CONTACT_RGB))
    crank = res.crank[frames]
    data = {"fps": fps, "crank": [round(float(v), 6) for v in crank],
            "h_min_um": [round(float(v) * 1e6, 6) for v in res.series("h_min")[frames]],
            "p_max_MPa": [round(float(v) / 1e6, 6) for v in res.series("p_max")[frames]],
            "contact_nodes": [int(v) for v in res.series("contact_nodes")[frames]],
            "p_c_max_MPa": [round(float(v) / 1e6, 6) for v in res.series("p_c_max")[frames]]}
    style = ("position:absolute;background:rgba(255,255,255,0.88);font:14px sans-serif;"
             "padding:8px 10px;border-radius:4px;color:#111;z-index:10")
    warning = ""
    if res.warning:
        warning = (f'<div id="tl-warning" style="{style};left:12px;top:96px;color:#b00020;font-weight:bold;'
                   f'max-width:480px">{_html.escape(res.warning)}</div>')
    keys = "".join(f'<div class="tl-orient" data-mark="{label}"><span style="color:#{colour:06x};font-weight:bold">'
                   f'&#9632; {label}</span>: {_html.escape(text)}</div>' for label, text, colour in ORIENTATION)
    return warning + f"""
<div id="tl-legend" style="{style};left:12px;bottom:12px;width:300px">
  <div>skirt colour: film pressure [MPa]</div>
  <div style="height:14px;margin:4px 0;background:linear-gradient(to right, {stops})"></div>
  <div style="display:flex;justify-content:space-between">{ticks}</div>
  <div>the scale's top: <span id="tl-vmax">{vmax / 1e6:.3g} MPa</span>, the cycle's largest film pressure</div>
  <div><span style="color:{contact};font-weight:bold">&#9632; asperity contact</span> (P_c &gt; 0)</div>
  <div id="tl-exaggeration">motion and shapes drawn x{exaggeration:g}</div>
</div>
<div id="tl-orientation" style="{style};right:12px;top:40px;width:300px">
  {keys}
  <div>grey: crown, pin and rod, drawn simply (not to scale); grey lines: the bore, rings 10 mm
  beyond the skirt's ends and its shape at the skirt's top, middle and bottom</div>
</div>
<div id="tl-readout" data-frame="0" style="{style};left:12px;top:12px;font-size:16px"></div>
<div id="tl-control" style="{style};left:50%;transform:translateX(-50%);bottom:12px;width:360px">
  <label for="tl-crank">crank angle <b id="tl-crank-label"></b></label>
  <input id="tl-crank" type="range" data-unit="deg" min="0" max="{len(frames) - 1}" step="1" value="0"
         style="width:100%">
</div>
<script>
(function () {{
  var D = {_json.dumps(data)};
  var el = document.getElementById("tl-readout");
  var slider = document.getElementById("tl-crank");
  var label = document.getElementById("tl-crank-label");
  function show(n) {{
    n = Math.max(0, Math.min(D.crank.length - 1, n));
    el.dataset.frame = n;
    var c = D.contact_nodes[n] > 0 ? "contact: " + D.contact_nodes[n] + " nodes, P_c,max " + D.p_c_max_MPa[n].toFixed(2) + " MPa"
                                   : "no contact";
    el.innerHTML = "crank angle <b>" + D.crank[n].toFixed(1) + " deg</b><br>h_min " + D.h_min_um[n].toFixed(2) +
                   " um, film p_max " + D.p_max_MPa[n].toFixed(2) + " MPa<br>" + c;
    slider.value = n;
    label.textContent = D.crank[n].toFixed(1) + " deg";
  }}
  function seek(n) {{
    if (typeof viewer === "undefined" || !viewer.animator || !(viewer.animator.duration > 0)) return false;
    viewer.animator.pause();
    viewer.animator.seek(n / D.fps);
    viewer.animator.display_progress(n / D.fps);
    show(n);
    return true;
  }}
  var m = /frame=(\\d+)/.exec(location.hash);
  var fixed = m ? parseInt(m[1], 10) : null;
  slider.addEventListener("input", function () {{ fixed = parseInt(slider.value, 10); if (seek(fixed)) fixed = -1; }});
  function tick() {{
    if (typeof viewer === "undefined" || !viewer.animator) {{ show(fixed > 0 ? fixed : 0); return; }}
    if (fixed === -1) return;             // paused where the address or the slider asked
    if (fixed !== null) {{
      if (seek(fixed)) fixed = -1;
      return;
    }}
    show(Math.floor(viewer.animator.time * D.fps + 1e-6));
  }}
  show(fixed !== null ? fixed : 0);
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

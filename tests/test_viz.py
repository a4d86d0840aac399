"""Visual output read back with the tools that wrote it: the Rerun recording with rerun's own
reader, the static Meshcat page in a real headless Chromium, the live viewer over HTTP, and
the report's PNGs."""

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

import numpy as np
import pytest

from conftest import COARSE
from taichi_lube import load_config

ENV = {**os.environ, "TI_SKIP_VERSION_CHECK": "ON"}


@pytest.fixture(scope="module")
def result_nc(tmp_path_factory, shared_simulate):
    out = tmp_path_factory.mktemp("res")
    # the rigid calibration with contact, periodic to 0.05 of the clearance: the views need a
    # whole cycle with contact in it, not the tight periodicity (5 cycles instead of 12)
    r = shared_simulate(load_config(**{**COARSE, "surface.waviness_amplitude": "12 um",
                                       "numerics.periodic_tol": 0.05}))
    assert r.converged
    return r, r.write(str(out))["results.nc"]


def test_rrd_reads_back_with_rerun_and_equals_the_result(result_nc, tmp_path):
    from rerun.chunk import RrdReader

    from viz.rerun_rec import SERIES, record

    r, nc = result_nc
    path = record(nc, tmp_path / "cycle.rrd")
    store = RrdReader(path).stream().collect()
    rows, values, static = {}, {}, set()
    for ch in store.stream():
        e = str(ch.entity_path)
        if ch.is_static:
            static.add(e)
            continue
        rows[e] = rows.get(e, 0) + ch.num_rows
        b = ch.to_record_batch()
        if "Scalars:scalars" in b.schema.names:
            steps = np.asarray(b.column("step").to_pylist())
            vals = np.array([v[0] for v in b.column("Scalars:scalars").to_pylist()])
            values.setdefault(e, {}).update(zip(steps.tolist(), vals.tolist()))
    n = len(r.crank)
    for name, (entity, k) in SERIES.items():
        assert rows["/" + entity] == n, entity            # one row per step of the last cycle
        got = np.array([values["/" + entity][i] for i in range(n)])
        assert np.allclose(got, r.array(name) * k, rtol=1e-12, atol=0), entity
    for e in ("/world/piston", "/world/piston/skirt", "/maps/pressure", "/maps/fill"):
        assert rows[e] == n, e
    assert {"/world/bore", "/summary", "/world/piston/skirt", "/maps/pressure/colourbar", "/world/orientation"} <= static


@pytest.mark.slow
def test_run_records_while_it_runs(tmp_path):
    rrd = tmp_path / "run.rrd"
    args = ["run", "--set", "numerics.crank_step=4", "--set", "numerics.grid_theta=19", "--set",
            "numerics.grid_axial=11", "--set", "numerics.elastic=false", "--out", str(tmp_path / "out"),
            "--quiet", "--rrd", str(rrd)]
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", *args], capture_output=True, text=True, env=ENV,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    from rerun.chunk import RrdReader

    ents = {str(ch.entity_path) for ch in RrdReader(str(rrd)).stream().collect().stream()}
    assert "/series/motion/h_min_um" in ents and "/world/piston/skirt" in ents


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _screenshot(html, png):
    subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
                    "--no-first-run", f"--user-data-dir={tempfile.mkdtemp()}", "--window-size=800,600",
                    "--virtual-time-budget=10000", f"--screenshot={png}", f"file://{html}"],
                   capture_output=True, timeout=120, check=True)
    import matplotlib.image as mpimg

    return mpimg.imread(png)[..., :3]


def _empty_scene_shot(tmp_path):
    """A screenshot of an empty meshcat scene (its gradient and grid), the baseline a drawn scene
    must differ from."""
    import contextlib
    import io

    import meshcat

    with contextlib.redirect_stdout(io.StringIO()):
        vis = meshcat.Visualizer()
    empty = tmp_path / "empty.html"
    empty.write_text(vis.static_html())
    vis.window.server_proc.terminate()
    return _screenshot(empty, tmp_path / "empty.png")


def _check_orientation_and_body(commands, anim, r, nc):
    """Issue 40's orientation in the page's scene: a labelled mark (a text texture) for the
    thrust and anti-thrust sides, the pin axis and up; the crown, pin and rod; the rod turned
    at each frame by the rod angle of the crank slider's kinematics; the relief a hole."""
    from taichi_lube.engine.kinematics import CrankSlider
    from viz.meshcat_view import _frames
    from viz.scene import load_result

    by_path = {c["path"]: c for c in commands if c.get("type") == "set_object"}
    for mark in ("thrust", "anti-thrust", "pin-axis", "up"):
        label = by_path[f"/meshcat/cycle/orientation/{mark}/label"]["object"]
        assert label["images"][0]["url"].startswith("data:image/png;base64,")
        assert f"/meshcat/cycle/orientation/{mark}/arrow" in by_path
    assert {"/meshcat/cycle/piston/body/crown", "/meshcat/cycle/piston/body/pin",
            "/meshcat/cycle/piston/body/rod/bar"} <= set(by_path)
    res = load_result(nc)
    eng = res.summary["case"]["engine"]
    frames = _frames(res.crank.size, 24, res.series("p_max"))
    phi = CrankSlider(eng["crank_radius"], eng["rod_length"]).phi(np.radians(res.crank[frames]))
    (rod,) = [t for t in anim["animations"] if t["path"].endswith("/piston/body/rod")]
    (quat,) = [t["keys"] for t in rod["clip"]["tracks"] if t["name"] == ".quaternion"]
    got = {k["time"]: k["value"] for k in quat}
    for n in range(frames.size):        # a turn by -phi about +Y: (0, -sin(phi/2), 0, cos(phi/2))
        assert np.allclose(got[n], [0.0, -np.sin(phi[n] / 2), 0.0, np.cos(phi[n] / 2)], atol=1e-7), n
    # the pin-boss relief (60 to 120 deg) is a hole: no triangle has every vertex inside it
    geo = by_path["/meshcat/cycle/piston/frame000"]["object"]["geometries"][0]["data"]
    V = np.frombuffer(geo["attributes"]["position"]["array"].data, np.float32).reshape(-1, 3)
    F = np.frombuffer(geo["index"]["array"].data, np.uint32).reshape(-1, 3)
    theta = np.degrees(np.abs(np.arctan2(V[:, 1], -V[:, 0])))
    inside = (theta > 61.0) & (theta < 119.0)
    assert inside.any() and not inside[F].all(axis=1).any()
    assert inside[F].any(axis=1).any()          # while the relief's edges keep their skirt
    n_y = np.unique(V[:, 2].round(9)).size
    assert F.shape[0] < 2 * (V.shape[0] // n_y) * (n_y - 1)     # fewer than the closed ring's


def test_static_html_has_the_frames_and_no_external_request(result_nc, tmp_path):
    from viz.meshcat_view import write_html

    r, nc = result_nc
    html = tmp_path / "cycle.html"
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "view", nc, "--html", str(html), "--frames", "24"],
                       capture_output=True, text=True, env=ENV, timeout=300)
    assert p.returncode == 0, p.stderr
    text = html.read_text()
    import base64
    import re

    import umsgpack

    # the scene is a list of meshcat commands, each fetched from an inline data: URL
    fetched = re.findall(r'fetch\("([^"]*)"\)', text)
    assert fetched and all(u.startswith("data:") for u in fetched)
    commands = [umsgpack.unpackb(base64.b64decode(u.split(",", 1)[1])) for u in fetched]
    meshes = {c["path"] for c in commands if c.get("type") == "set_object"}
    assert {f"/meshcat/cycle/piston/frame{k:03d}" for k in range(24)} <= meshes
    anim = [c for c in commands if c.get("type") == "set_animation"]
    assert anim and len(anim[0]["animations"]) >= 24
    _check_orientation_and_body(commands, anim[0], r, nc)
    # every script and resource is inline: no src/href to a network address
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)
    if CHROMIUM is None:
        pytest.skip("Debian's chromium is not installed (.ci/run installs it): the page was not rendered")
    shot = _screenshot(html, tmp_path / "cycle.png")
    base = _empty_scene_shot(tmp_path)
    assert shot.std() > 0.01                            # not blank
    changed = np.abs(shot - base).max(axis=-1) > 0.1
    assert changed.mean() > 0.01, changed.mean()        # the skirt and bore are drawn over the empty scene


def test_live_viewer_serves_on_localhost_and_stops_cleanly(result_nc):
    _, nc = result_nc
    p = subprocess.Popen([sys.executable, "-u", "-m", "taichi_lube.cli", "view", nc, "--frames", "8"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        line = ""
        t0 = time.time()
        while "serving the cycle at" not in line and time.time() - t0 < 120:
            line = p.stdout.readline()
            assert line or p.poll() is None, p.stderr.read()
        url = line.split(" at ")[1].split()[0]
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as resp:
            page = resp.read()
            assert resp.status == 200 and b"<html" in page[:2000].lower()
        # the live page carries the static page's legend and readout too
        assert b'id="tl-legend"' in page and b'id="tl-readout"' in page and b"viewer.connect()" in page
    finally:
        p.send_signal(signal.SIGINT)
        rc = p.wait(timeout=30)
    assert rc == 0
    with pytest.raises(OSError):                       # the server went with it
        urllib.request.urlopen(url, timeout=5)


def test_report_writes_every_figure_as_a_valid_png(result_nc, tmp_path):
    import matplotlib.image as mpimg

    from viz.report import FIGURES, MIXED_FIGURES

    r, nc = result_nc
    out = tmp_path / "fig"
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "report", nc, "--out", str(out), "--angles", "360", "400"],
                       capture_output=True, text=True, env=ENV, timeout=300)
    assert p.returncode == 0, p.stderr
    listed = [os.path.basename(x) for x in p.stdout.split()]
    assert set(FIGURES) <= set(listed) and sum(x.startswith("pressure_") for x in listed) == 2
    # the run has contact (Omega = 12 um): the mixed-lubrication figures are drawn too
    assert r.array("p_c_max").max() > 0 and set(MIXED_FIGURES) <= set(listed)
    for name in listed:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
        img = mpimg.imread(out / name)
        assert img.ndim == 3 and img.shape[0] > 200 and img[..., :3].std() > 0.01


def test_report_maps_share_one_scale_per_quantity_and_grey_the_relief(result_nc, tmp_path):
    """The pressure maps at several angles: each PNG's text gives its colour scales, the same in
    all of them and equal to the largest film and contact pressures over those angles in
    results.nc (read back with xarray); an angle between steps takes the nearest and says so;
    results.nc holds the relief the maps grey (no skirt)."""
    import xarray as xr
    from PIL import Image

    from viz.report import pressure_maps

    r, nc = result_nc
    ds = xr.open_dataset(nc)
    crank = ds["crank"].values
    step = float(crank[1] - crank[0])
    peak = float(crank[int(np.argmax(ds["P_c"].values.max(axis=(1, 2))))])
    asked = [360.0, peak + 0.3 * step, 450.0]            # the contact's peak, between two steps
    from viz.scene import load_result

    paths = pressure_maps(load_result(nc), str(tmp_path), asked)
    idx = [int(np.argmin(np.abs(crank - a))) for a in asked]
    texts = [Image.open(p).text for p in paths]
    for key, var in (("film_pressure_max_MPa", "p"), ("contact_pressure_max_MPa", "P_c")):
        top = max(float(ds[var].values[i].max()) for i in idx) / 1e6
        assert top > 0, var
        assert {t[key] for t in texts} == {f"{top:.6g}"}, key
    assert [t["crank_deg"] for t in texts] == [f"{crank[i]:g}" for i in idx]
    assert texts[1]["asked_deg"] == f"{asked[1]:g}" and texts[1]["crank_deg"] != texts[1]["asked_deg"]
    relief = ds["relief"].values.astype(bool)
    assert relief.any() and not relief.all()
    ds.close()


def test_compare_puts_runs_on_one_scale_and_refuses_what_it_cannot_compare(result_nc, shared_simulate, tmp_path):
    """`taichi-lube compare` of two runs (the coarse case at 12 um and at 16 um): a series
    figure, the energy split and, per angle, the runs' maps whose PNG text gives one colour
    scale per quantity, equal to the largest film and contact pressures over both runs at the
    angles' nearest steps (read back from results.nc with xarray); one result alone, or a label
    count that does not match, is refused with a message naming the argument, exit 2."""
    import xarray as xr
    from PIL import Image

    _, nc12 = result_nc
    r16 = shared_simulate(load_config(**{**COARSE, "surface.waviness_amplitude": "16 um", "numerics.periodic_tol": 0.05}))
    assert r16.converged
    nc16 = r16.write(str(tmp_path / "o16"))["results.nc"]
    out = tmp_path / "cmp"
    angles = [300.0, float(r16.crank[int(np.argmax(r16.array("p_c_max")))])]        # the contact's peak
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "compare", nc12, nc16, "--out", str(out),
                        "--labels", "12 um", "16 um", "--angles", *map(str, angles)],
                       capture_output=True, text=True, env=ENV, timeout=300)
    assert p.returncode == 0, p.stderr
    names = sorted(os.listdir(out))
    assert names == sorted(["compare_series.png", "compare_energy.png"] + [f"compare_maps_{a:g}deg.png" for a in angles])
    tops = {"p": 0.0, "P_c": 0.0}
    for nc in (nc12, nc16):
        with xr.open_dataset(nc) as ds:
            crank = ds["crank"].values
            for a in angles:
                i = int(np.argmin(np.abs(crank - a)))
                for v in tops:
                    tops[v] = max(tops[v], float(ds[v].values[i].max()))
    assert tops["P_c"] > 0
    for a in angles:
        text = Image.open(out / f"compare_maps_{a:g}deg.png").text
        assert text["film_pressure_max_MPa"] == f"{tops['p'] / 1e6:.6g}"
        assert text["contact_pressure_max_MPa"] == f"{tops['P_c'] / 1e6:.6g}"
        assert text["runs"] == "12 um | 16 um"
    for args, what in (([nc12], "two or more"), ([nc12, nc16, "--labels", "a"], "--labels")):
        p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "compare", *args, "--out", str(tmp_path / "x")],
                           capture_output=True, text=True, env=ENV, timeout=120)
        assert p.returncode != 0 and what in p.stderr, p.stderr
        assert not (tmp_path / "x").exists()            # nothing written


def test_export_reads_back_in_meshio_with_the_results_fields(result_nc, tmp_path):
    """``taichi-lube export``: the XDMF time series read back with meshio (what ParaView's
    reader reads): one time per recorded crank angle, the skirt and bore surfaces over the full
    circumference, and the fields of results.nc (read with xarray) mirrored onto them to 1e-6."""
    import meshio
    import xarray as xr

    r, nc = result_nc
    out = tmp_path / "pv" / "cycle.xdmf"
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "export", nc, "--out", str(out)],
                       capture_output=True, text=True, env=ENV, timeout=300)
    assert p.returncode == 0, p.stderr
    assert sorted(os.listdir(out.parent)) == ["cycle.h5", "cycle.xdmf"]      # no staging left
    ds = xr.open_dataset(nc)
    theta, y, crank = ds["theta"].values, ds["y"].values, ds["crank"].values
    nt_full = 2 * (theta.size - 1)
    with meshio.xdmf.TimeSeriesReader(str(out)) as rd:
        points, cells = rd.read_points_cells()
        assert rd.num_steps == crank.size
        assert points.shape == (2 * nt_full * y.size, 3) and cells[0].type == "quad"
        radius = np.hypot(points[:, 0], points[:, 1])
        R = float(np.median(radius[: nt_full * y.size]))
        assert np.all(radius[nt_full * y.size:] > radius[: nt_full * y.size])      # the bore outside
        for k in (0, crank.size // 2, crank.size - 1):
            t, pd, _ = rd.read_data(k)
            assert t == pytest.approx(crank[k])
            for name, var in (("film_pressure", "p"), ("contact_pressure", "P_c"), ("film_thickness", "h"),
                              ("fill_fraction", "g")):
                f = ds[var].values[k]
                full = np.concatenate([f, f[-2:0:-1]]).ravel()        # theta, then its mirror image
                np.testing.assert_allclose(pd[name], np.concatenate([full, full]), rtol=1e-6,
                                           atol=1e-6 * max(np.abs(f).max(), 1e-30))
        relief = ds["relief"].values
        assert pd["no_film"][: nt_full * y.size].sum() == 2 * relief[1:-1].sum() + relief[[0, -1]].sum()
    assert 0.9 * R < float(np.median(radius)) < 1.1 * R
    ds.close()
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "export", nc, "--out", str(tmp_path / "x.vtu")],
                       capture_output=True, text=True, env=ENV, timeout=300)
    assert p.returncode != 0 and ".xdmf" in p.stderr


PVPYTHON = shutil.which("pvpython")

PV_READ = """
import json, sys
import numpy as np
from paraview.simple import Xdmf3ReaderT
from paraview import servermanager as sm
from vtk.numpy_interface import dataset_adapter as dsa
r = Xdmf3ReaderT(FileName=[sys.argv[1]])
r.UpdatePipelineInformation()
times = list(r.TimestepValues)
out = {"times": times, "steps": {}}
for k in map(int, sys.argv[2:]):
    r.UpdatePipeline(times[k])
    d = dsa.WrapDataObject(sm.Fetch(r))
    out["class"] = d.VTKObject.GetClassName()
    out["steps"][k] = {name: np.asarray(d.PointData[name]).tolist() for name in d.PointData.keys()}
print(json.dumps(out))
"""


@pytest.mark.slow
def test_export_opens_in_paraview_with_the_results_fields(result_nc, tmp_path):
    """The export opened in ParaView itself (Debian's pvpython, its XDMF reader Xdmf3ReaderT):
    one time step per recorded crank angle, the crank angle as time, and at three steps the
    film and contact pressure, film thickness and fill of results.nc (read with xarray)
    mirrored onto the skirt and bore surfaces, to 1e-6."""
    import json

    import xarray as xr

    if PVPYTHON is None:
        pytest.skip("Debian's paraview is not installed (.ci/run installs it)")
    _, nc = result_nc
    out = tmp_path / "cycle.xdmf"
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "export", nc, "--out", str(out)],
                       capture_output=True, text=True, env=ENV, timeout=300)
    assert p.returncode == 0, p.stderr
    script = tmp_path / "read.py"
    script.write_text(PV_READ)
    ds = xr.open_dataset(nc)
    crank = ds["crank"].values
    steps = (0, crank.size // 2, crank.size - 1)
    p = subprocess.run([PVPYTHON, str(script), str(out), *map(str, steps)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    np.testing.assert_allclose(got["times"], crank, rtol=0, atol=1e-9)
    for k in steps:
        pd = got["steps"][str(k)]
        for name, var in (("film_pressure", "p"), ("contact_pressure", "P_c"), ("film_thickness", "h"),
                          ("fill_fraction", "g")):
            f = ds[var].values[k]
            full = np.concatenate([f, f[-2:0:-1]]).ravel()
            np.testing.assert_allclose(pd[name], np.concatenate([full, full]), rtol=1e-6,
                                       atol=1e-6 * max(np.abs(f).max(), 1e-30))
    ds.close()


def test_physics_never_imports_viz():
    code = ("import sys, taichi_lube, taichi_lube.engine.cycle, taichi_lube.solid.coupling, taichi_lube.sweep, "
            "taichi_lube.cli; print(any(m.startswith('viz') for m in sys.modules))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, timeout=60)
    assert p.stdout.strip() == "False", p.stderr


def test_recording_holds_a_blueprint_whose_panels_all_have_data(result_nc, tmp_path):
    """The blueprint read back from the .rrd's blueprint store: the crank angle is the timeline,
    every view's origin is an entity (or a parent of entities) of the recording, the maps' titles
    carry their scales and units, and the series sit in four panels, not one tab each."""
    from rerun.chunk import RrdReader

    from viz.rerun_rec import PANELS, record

    r, nc = result_nc
    reader = RrdReader(record(nc, tmp_path / "cycle.rrd"))
    entities = {str(ch.entity_path) for ch in reader.stream().collect().stream()}
    (bp,) = reader.blueprints()
    views, timeline = [], None
    for ch in reader.stream(store=bp).collect().stream():
        b = ch.to_record_batch()
        names = b.schema.names
        if "ViewBlueprint:space_origin" in names:
            origin = b.column("ViewBlueprint:space_origin").to_pylist()[0]
            origin = origin[0] if isinstance(origin, list) else origin
            title = b.column("ViewBlueprint:display_name").to_pylist()[0] if "ViewBlueprint:display_name" in names else ""
            kind = b.column("ViewBlueprint:class_identifier").to_pylist()[0]
            views.append((kind[0] if isinstance(kind, list) else kind, origin, title[0] if isinstance(title, list) else title))
        if "TimePanelBlueprint:timeline" in names:
            timeline = b.column("TimePanelBlueprint:timeline").to_pylist()[0]
    assert timeline in ("crank_angle", ["crank_angle"])
    for kind, origin, title in views:
        o = "/" + origin.strip("/")
        assert any(e == o or e.startswith(o + "/") for e in entities), (kind, origin)
    kinds = [k for k, _, _ in views]
    assert kinds.count("3D") == 1 and kinds.count("TimeSeries") == len(PANELS) and kinds.count("2D") == 3
    titles = {o.strip("/"): t for _, o, t in views}
    assert "MPa" in titles["maps/pressure"] and "MPa" in titles["maps/contact"]
    assert "x200" in titles["world"]
    assert {"/world/piston/contact", "/maps/contact"} <= entities


def test_recording_opens_at_the_peak_with_the_maps_as_the_report_draws_them(result_nc, tmp_path):
    """Issue 40 in the .rrd read back: the crank timeline ends at the cycle's peak film pressure
    (where Rerun opens a recording; the Meshcat page opens there too) and holds every crank
    angle of the cycle once (the steps after the peak a cycle earlier); each map is an image
    theta across, height down (the report's orientation), the relief grey, with a colour bar
    below it; the skirt's nodes in contact carry the contact colour; the summary is a table."""
    from rerun.chunk import RrdReader

    from viz.rerun_rec import record
    from viz.scene import CONTACT_RGB, load_result, mirror

    r, nc = result_nc
    store = RrdReader(record(nc, tmp_path / "cycle.rrd")).stream().collect()
    res = load_result(nc)
    Pc, theta = res.ds["P_c"].values, res.ds["theta"].values
    nt, ny = Pc.shape[1:]
    relief = res.relief
    assert relief.any()
    rows, static = {}, {}
    for ch in store.stream():
        b = ch.to_record_batch()
        e = str(ch.entity_path)
        if ch.is_static:
            static.setdefault(e, []).append(b)
        else:
            rows.setdefault(e, []).append(b)
    crank = np.concatenate([np.asarray(b.column("crank_angle").to_pylist()) for b in rows["/series/motion/h_min_um"]])
    steps = np.concatenate([np.asarray(b.column("step").to_pylist()) for b in rows["/series/motion/h_min_um"]])
    peak = int(np.argmax(r.array("p_max")))
    assert crank.max() == round(r.crank[peak]) and crank[steps == peak][0] == crank.max()
    assert np.array_equal(np.sort(np.mod(crank, 720)), np.sort(np.round(r.crank).astype(int) % 720))
    for b in rows["/maps/pressure"][:1]:
        fmt = b.column("Image:format").to_pylist()[0]
        fmt = fmt[0] if isinstance(fmt, list) else fmt
        assert (fmt["width"], fmt["height"]) == (nt, ny)
        buf = b.column("Image:buffer").to_pylist()[0]
        img = np.asarray(buf[0] if isinstance(buf[0], list) else buf, np.uint8).reshape(ny, nt, 3)
        assert (img[relief.T] == 153).all() and not (img[~relief.T] == 153).all(axis=-1).all()
    for m in ("pressure", "contact", "fill"):
        names = {n for b in static[f"/maps/{m}/colourbar"] for n in b.schema.names}
        assert {"Image:buffer", "Transform3D:translation"} <= names
    # the skirt's vertex colours at a step with contact: the contact colour on its nodes only
    k = int(np.argmax(r.array("contact_nodes")))
    assert r.array("contact_nodes")[k] > 0
    skirt = [b for b in rows["/world/piston/skirt"] if "Mesh3D:vertex_colors" in b.schema.names]
    cols = np.concatenate([np.asarray([c for c in b.column("Mesh3D:vertex_colors").to_pylist()], dtype=object)
                           for b in skirt])
    sk_steps = np.concatenate([np.asarray(b.column("step").to_pylist()) for b in skirt])
    c = np.asarray(cols[sk_steps == k][0], np.uint32)
    rgb = np.stack([(c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255], axis=-1).astype(float)
    pink = np.all(np.abs(rgb - np.asarray(CONTACT_RGB) * 255) <= 1, axis=-1)
    on = mirror(theta, Pc[k][None])[0].ravel() > 0
    assert on.any() and np.array_equal(pink, on)
    text = static["/summary"][0].column("TextDocument:text").to_pylist()[0]
    text = text[0] if isinstance(text, list) else text
    assert "| h_min | " in text and f"| {res.summary['h_min_um']:.4g} | um |" in text and "|---|" in text


def _dom(html, fragment="", budget=4000):
    p = subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                        "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
                        "--no-first-run", f"--user-data-dir={tempfile.mkdtemp()}", "--window-size=800,600",
                        f"--virtual-time-budget={budget}", "--dump-dom", f"file://{html}{fragment}"],
                       capture_output=True, text=True, timeout=120, check=True)
    return p.stdout


@pytest.mark.slow
def test_static_page_reads_at_a_glance(result_nc, tmp_path):
    """The page in Chromium: it opens on the cycle's peak film pressure, its legend gives the
    colour scale's top in MPa and the exaggeration, the readout follows the frame on screen
    (the frame an address ``#frame=N`` asks for, with that step's crank angle, h_min and contact
    state), and two frames render differently from each other and from an empty scene."""
    import re

    if CHROMIUM is None:
        pytest.skip("Debian's chromium is not installed (.ci/run installs it)")
    r, nc = result_nc
    html = tmp_path / "cycle.html"
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "view", nc, "--html", str(html), "--frames", "24"],
                       capture_output=True, text=True, env=ENV, timeout=300)
    assert p.returncode == 0, p.stderr
    n = len(r.crank)
    steps = np.unique(np.linspace(0, n - 1, min(n, 24)).round().astype(int))
    p_max = r.array("p_max")
    start = int(np.argmax(p_max[steps]))
    vmax = float(np.max(r.fields["p"])) / 1e6
    for k in (0, 7):
        dom = _dom(html, f"#frame={k}")
        m = re.search(r'id="tl-readout" data-frame="(\d+)"[^>]*>(.*?)</div>', dom, re.S)
        assert m and int(m.group(1)) == k, (m and m.group(0))
        i = steps[(start + k) % steps.size]
        text = re.sub("<[^>]+>", " ", m.group(2))
        assert f"{r.crank[i]:.1f} deg" in text
        assert f"h_min {r.array('h_min')[i] * 1e6:.2f} um" in text
        nodes = int(r.array("contact_nodes")[i])
        assert (f"contact: {nodes} nodes" in text) if nodes else ("no contact" in text)
        if k == 0:
            assert p_max[i] == p_max[steps].max()            # opens on the peak
        # the crank-angle control: in degrees, at the frame on screen
        ctl = re.search(r'<input id="tl-crank"[^>]*>', dom).group(0)
        assert 'data-unit="deg"' in ctl and f'max="{steps.size - 1}"' in ctl
        assert re.search(r'id="tl-crank-label">([^<]*)<', dom).group(1) == f"{r.crank[i]:.1f} deg"
    marks = re.findall(r'class="tl-orient" data-mark="([^"]+)"', dom)
    assert marks == ["thrust", "anti-thrust", "pin axis", "up"]
    legend = re.search(r'id="tl-legend".*?</div>\s*</div>', dom, re.S).group(0)
    assert f"{vmax:.3g} MPa" in legend and "x200" in legend
    shots = []
    for k in (0, 12):
        png = tmp_path / f"f{k}.png"
        subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                        "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
                        "--no-first-run", f"--user-data-dir={tempfile.mkdtemp()}", "--window-size=800,600",
                        "--virtual-time-budget=4000", f"--screenshot={png}", f"file://{html}#frame={k}"],
                       capture_output=True, timeout=120, check=True)
        import matplotlib.image as mpimg

        shots.append(mpimg.imread(png)[..., :3])
    base = _empty_scene_shot(tmp_path)
    differ = lambda a, b: (np.abs(a - b).max(axis=-1) > 0.1).mean()      # noqa: E731
    assert differ(shots[0], shots[1]) > 0.005
    assert differ(shots[0], base) > 0.05 and differ(shots[1], base) > 0.05


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_run_streams_every_step_live_to_a_rerun_server_on_loopback(tmp_path):
    """`run --rerun ADDRESS` against Rerun's own gRPC server (the `rerun` executable, bound to
    127.0.0.1, saving what it receives): one row per converged step of every cycle, the
    periodicity error once per cycle, and the converged cycle marked in the log."""
    from rerun.chunk import RrdReader

    from viz.rerun_rec import rerun_executable

    exe = rerun_executable()                    # the binary itself: a signal to the wrapper would orphan it
    port, saved = _free_port(), tmp_path / "live.rrd"
    server = subprocess.Popen([exe, "--bind", "127.0.0.1", "--port", str(port), "--save", str(saved)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    try:
        t0 = time.time()
        while time.time() - t0 < 30:
            try:
                import socket

                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.2)
        out = tmp_path / "out"
        args = ["run", "--set", "numerics.crank_step=4", "--grid", "19x11", "--set", "numerics.elastic=false",
                "--out", str(out), "--quiet", "--rerun", f"rerun+http://127.0.0.1:{port}/proxy"]
        p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", *args], capture_output=True, text=True, env=ENV,
                           timeout=600)
        assert p.returncode == 0, p.stderr
        time.sleep(2.0)                         # let the server write what it received
        server.send_signal(signal.SIGINT)       # its Ctrl-C: it closes the file and exits
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            # late in the full suite the server was seen not to exit on Ctrl-C (it does when the
            # file runs alone; not understood yet). It streams what it receives into the file, so
            # it is stopped and the file read: what it saved is checked below either way
            server.kill()
            server.wait(timeout=30)
    finally:
        if server.poll() is None:
            server.kill()
    import json

    s = json.loads((out / "summary.json").read_text())
    rows, logs = {}, []
    for ch in RrdReader(str(saved)).stream().collect().stream():
        e = str(ch.entity_path)
        if not ch.is_static:            # the series' styles (names, colours) are static rows
            rows[e] = rows.get(e, 0) + ch.num_rows
        if e == "/log":
            logs += [v[0] if isinstance(v, list) else v for v in ch.to_record_batch().column("TextLog:text").to_pylist()]
    assert rows["/series/motion/h_min_um"] == s["cycles"] * 180          # every step of every cycle
    assert rows["/world/piston"] == s["cycles"] * 180
    assert rows["/series/convergence/periodicity_error"] == s["cycles"]
    assert any("converged cycle" in t for t in logs) and any(t.startswith("converged:") for t in logs), logs


def test_record_serve_hosts_the_web_viewer_on_loopback_only(result_nc, tmp_path):
    """`record --serve`: Rerun's web viewer answers over HTTP, every socket of the command and
    its children listens on 127.0.0.1 only (Rerun's default is 0.0.0.0), and Ctrl-C stops it."""
    from test_reliability import _descendants, _listening

    _, nc = result_nc
    p = subprocess.Popen([sys.executable, "-u", "-m", "taichi_lube.cli", "record", nc, str(tmp_path / "c.rrd"),
                          "--serve"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        line, t0 = "", time.time()
        while "serving the recording at" not in line and time.time() - t0 < 60:
            line = p.stdout.readline()
        assert "http://127.0.0.1:" in line, (line, p.stderr.read() if p.poll() is not None else "")
        url = line.split(" at ")[1].split(" ")[0]
        port = int(url.split("http://127.0.0.1:")[1].split("/")[0])
        body = None
        while time.time() - t0 < 60:
            try:
                body = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5).read()
                break
            except OSError:
                time.sleep(0.5)
        assert body and b"<html" in body.lower()
        socks = _listening(_descendants(p.pid))
        assert ("0100007F", port) in socks and all(a == "0100007F" for a, _ in socks), socks
    finally:
        p.send_signal(signal.SIGINT)
        p.wait(timeout=30)
    assert p.returncode == 0
    time.sleep(1.0)
    with open("/proc/net/tcp") as f:            # the web viewer's port is closed: its server stopped
        assert not any(ln.split()[1].endswith(f":{port:04X}") and ln.split()[3] == "0A" for ln in list(f)[1:])


@pytest.mark.skipif(bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")),
                    reason="a display is there: the viewer would open")
def test_run_rerun_without_a_display_says_what_to_do(tmp_path):
    """`run --rerun` with no address spawns the native viewer; with no display it cannot start,
    and the run stops at once with one line that says what to give instead."""
    args = ["run", "--grid", "19x11", "--set", "numerics.crank_step=4", "--set", "numerics.elastic=false",
            "--out", str(tmp_path / "out"), "--quiet", "--rerun"]
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", *args], capture_output=True, text=True, env=ENV,
                       timeout=120)
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "could not start" in lines[0] and "--rrd" in lines[0], p.stderr
    assert not os.path.exists(tmp_path / "out" / "results.nc")


@pytest.mark.skipif(bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")),
                    reason="a display is there: the viewer would open")
def test_record_spawn_without_a_display_keeps_the_recording_and_says_so(result_nc, tmp_path):
    """`record --spawn` with no display: the viewer cannot start; the recording is written, the
    command succeeds, and one line says why (Rerun's own reason, whole) and how to open it."""
    _, nc = result_nc
    rrd = tmp_path / "c.rrd"
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "record", nc, str(rrd), "--spawn"],
                       capture_output=True, text=True, env=ENV, timeout=120)
    assert p.returncode == 0 and rrd.stat().st_size > 0
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "could not start" in lines[0] and f"rerun {rrd}" in lines[0], p.stderr
    assert "DISPLAY is set" in lines[0] and ".rs:" not in lines[0], lines[0]


def test_kill_9_of_record_serve_takes_rerun_s_server_with_it(result_nc, tmp_path):
    """Issue 41, item 9: the rerun web server (a native child in its own session) dies with the
    command that started it, even by kill -9."""
    from test_reliability import _alive, _descendants

    _, nc = result_nc
    p = subprocess.Popen([sys.executable, "-u", "-m", "taichi_lube.cli", "record", nc, str(tmp_path / "c.rrd"),
                          "--serve"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    line, t0 = "", time.time()
    while "serving the recording at" not in line and time.time() - t0 < 60:
        line = p.stdout.readline()
    assert "serving the recording at" in line, p.stderr.read() if p.poll() is not None else ""
    kids = [k for k in _descendants(p.pid) if k != p.pid]
    assert kids
    p.kill()
    p.wait(timeout=20)
    t0 = time.time()
    while time.time() - t0 < 20 and any(_alive(k) for k in kids):
        time.sleep(0.2)
    assert not any(_alive(k) for k in kids)


@pytest.mark.slow
def test_rerun_web_viewer_renders_the_recording_offline_in_headless_chromium(result_nc, tmp_path):
    """examples/screenshots.py's Rerun shot, as the README's is made: the web viewer that
    `record --serve` starts, opened at the address it prints (the WebGL renderer, an empty
    examples manifest) in headless Chromium for 60 s of real time. The screenshot is drawn
    (not the loading screen's single colour), and the console's only errors are the viewer's
    requests to hosts this offline machine cannot reach that taichi-lube does not control
    (Rerun's telemetry, its release check, a web font): not its examples list."""
    if CHROMIUM is None:
        pytest.skip("Debian's chromium is not installed (.ci/run installs it)")
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
    from screenshots import rerun_shot

    _, nc = result_nc
    png = tmp_path / "rerun.png"
    errors = rerun_shot(nc, str(png), wait=60.0)
    import matplotlib.image as mpimg

    img = mpimg.imread(png)[..., :3]
    colours = np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert colours.shape[0] > 500, colours.shape           # panels, curves and the skirt, not a blank page
    outside = ("tel.rerun.io", "api.github.com", "fonts.googleapis.com", "Failed to fetch")
    assert all(any(h in e for h in outside) for e in errors), [e[:200] for e in errors]
    assert not any("manifest" in e or "examples" in e for e in errors)

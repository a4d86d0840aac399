"""The drawn skirt, the distorted bore and the hot clearance enter the film thickness where they
should (issue 18): h(theta, y) against closed forms, the tables' interpolation at their own
points, and bad tables refused with one line naming the key and the file."""

import numpy as np
import pytest

from taichi_lube import load_config
from taichi_lube.cli import main
from taichi_lube.film.skirt import SkirtGrid

PLAIN = {"skirt.profile": ["0 um"], "numerics.grid_theta": 37, "numerics.grid_axial": 21}


def grid_of(**over):
    case = load_config(**{**PLAIN, **over})
    return case, SkirtGrid.from_case(case)


def test_ovality_is_the_ellipse_of_the_drawing():
    """A concentric skirt whose section is an ellipse, semi-axes R (thrust) and R - ov/2 (pin):
    r(theta) = ab / sqrt((b cos)^2 + (a sin)^2). The gap to a round bore R + c is c + R - r,
    which the ovality's (ov/4)(1 - cos 2 theta) matches to O(ov^2 / R)."""
    ov = 60e-6
    case, g = grid_of(**{"skirt.ovality": f"{ov * 1e6:g} um"})
    R, c = case.R, case.skirt.clearance
    a, b = R, R - ov / 2
    th = g.theta[:, None]
    r = a * b / np.sqrt((b * np.cos(th)) ** 2 + (a * np.sin(th)) ** 2)
    h = g.thickness(c, 0.0, 0.0)
    assert np.max(np.abs(h - (c + R - r))) <= ov ** 2 / R
    assert np.allclose(h[0], c) and np.allclose(h[g.theta.size // 2], c + ov / 2)   # thrust side, pin axis


def _distortion_csv(path, rows, sin=False):
    head = "height_mm,order,cos_um" + (",sin_um" if sin else "")
    path.write_text(head + "\n" + "".join(",".join(f"{v:g}" for v in r) + "\n" for r in rows))
    return path


def test_bore_distortion_orders_2_and_4(tmp_path):
    """Order 2 with a constant amplitude, order 4 varying linearly with height (PCHIP is exact on
    a line): h = c + A2 cos 2 theta + (A4 + B4 y) cos 4 theta on the concentric plain skirt, and
    the tilted piston's term on top, unchanged."""
    L_mm = 70.0
    p = _distortion_csv(tmp_path / "bore.csv", [(0, 2, 8), (L_mm, 2, 8), (0, 4, 2), (35, 4, 4), (L_mm, 4, 6)])
    case, g = grid_of(**{"bore.distortion": str(p)})
    assert abs(case.skirt.length * 1e3 - L_mm) < 1e-9
    c = case.skirt.clearance
    th, y = g.theta[:, None], g.y[None, :]
    want = c + 8e-6 * np.cos(2 * th) + (2e-6 + 4e-6 * y / (L_mm * 1e-3)) * np.cos(4 * th)
    assert np.allclose(g.thickness(c, 0.0, 0.0), want, rtol=0, atol=1e-15)
    e_t, e_b = -10e-6, 6e-6
    tilt = (e_t + (e_b - e_t) * y / g.L) * np.cos(th)
    assert np.allclose(g.thickness(c, e_t, e_b), want + tilt, rtol=0, atol=1e-15)


def test_uniform_thermal_growth_and_the_hot_clearance():
    """Skirt at 120 degC, bore at 100 degC, from 20: h grows by a_b (R + c) 80 K - a_s R 100 K
    everywhere (here negative: the aluminium skirt grows more)."""
    over = {"thermal.skirt_temperature": "120 degC", "thermal.bore_temperature": "373.15 K",
            "thermal.skirt_expansion": "21e-6 1/K", "thermal.bore_expansion": "11 ppm/K",
            "skirt.clearance": "120 um"}
    case, g = grid_of(**over)
    R, c = case.R, case.skirt.clearance
    growth = 11e-6 * (R + c) * 80.0 - 21e-6 * R * 100.0
    assert growth < 0
    assert np.allclose(g.thickness(c, 0.0, 0.0), c + growth, rtol=0, atol=1e-15)
    assert np.allclose(g.geometry.hot_clearance(c), c + growth, rtol=0, atol=1e-15)


def test_hot_clearance_in_the_summary():
    from taichi_lube import simulate

    from examples.presets import COARSE, RIGID

    over = {**COARSE, **RIGID, "skirt.clearance": "120 um", "thermal.skirt_temperature": "120 degC",
            "thermal.bore_temperature": "100 degC", "numerics.max_cycles": 1}
    r = simulate(load_config(**over), build_progress=False)
    s = r.summary()
    R = load_config().R
    hot = 120e-6 + 11e-6 * (R + 120e-6) * 80.0 - 21e-6 * R * 100.0
    assert s["clearance_cold_um"] == pytest.approx(120.0)
    assert s["clearance_hot_um"] == pytest.approx(hot * 1e6, rel=1e-12)
    assert s["clearance_hot_range_um"] == pytest.approx([hot * 1e6] * 2, rel=1e-12)


def test_profile_table_is_reproduced_at_its_points_and_does_not_overshoot(tmp_path):
    """A drawn barrel profile on every fifth grid node: the film's f equals the table there, and
    between the points PCHIP stays within the neighbouring values (no overshoot)."""
    case0, g0 = grid_of()
    y = g0.y[::5]
    drop = np.array([30.0, 4.0, 0.0, 6.0, 45.0])[: y.size] * 1e-6
    p = tmp_path / "profile.csv"
    p.write_text("height_mm,drop_um\n" + "".join(f"{a * 1e3:.12g},{d * 1e6:.12g}\n" for a, d in zip(y, drop)))
    case, g = grid_of(**{"skirt.profile_table": str(p)})
    f = g.f[0]
    assert np.allclose(f[::5], drop, rtol=0, atol=1e-15)
    for k in range(drop.size - 1):
        seg = f[5 * k: 5 * k + 6]
        assert seg.min() >= min(drop[k], drop[k + 1]) - 1e-15 and seg.max() <= max(drop[k], drop[k + 1]) + 1e-15


def _overlap(a0, a1, b0, b1):
    return np.clip(np.minimum(a1, b1) - np.maximum(a0, b0), 0.0, None)


@pytest.mark.parametrize("nt", [37, 41])
def test_windows_and_the_relief_leave_each_node_the_part_of_its_cell_on_the_skirt(nt, capsys):
    """A window overlapping the relief, on a grid whose nodes lie on the edges (37 angles,
    2 mm apart axially) and one where the angles do not (41): each node's area is its trapezoid cell
    less its overlaps with the relief and the window, the overlap of the two counted once (an
    independent sum of interval overlaps); the nodes whose cell lies in them carry no film, the
    nodes whose cell reaches into them hold p = 0, and the skirt's area is exact on both."""
    # the window (20-70 deg, 30-60 mm) reaches 10 deg into the relief (60-120 deg)
    over = {"skirt.windows": [["20 deg", "70 deg", "30 mm", "60 mm"]], "numerics.grid_theta": nt,
            "numerics.grid_axial": 36}
    case, g = grid_of(**over)
    t, y = np.degrees(g.theta), g.y
    te = np.concatenate([[0.0], 0.5 * (t[1:] + t[:-1]), [180.0]])
    ye = np.concatenate([[0.0], 0.5 * (y[1:] + y[:-1]), [g.L]])
    rel = _overlap(te[:-1], te[1:], 60.0, 120.0)[:, None] * np.diff(ye)[None, :]
    win = _overlap(te[:-1], te[1:], 20.0, 70.0)[:, None] * _overlap(ye[:-1], ye[1:], 30e-3, 60e-3)[None, :]
    both = _overlap(te[:-1], te[1:], 60.0, 70.0)[:, None] * _overlap(ye[:-1], ye[1:], 30e-3, 60e-3)[None, :]
    cell = np.diff(te)[:, None] * np.diff(ye)[None, :]
    want = np.radians(cell - rel - win + both) * g.R
    np.testing.assert_allclose(g.area, want, rtol=0, atol=1e-12 * want.max())
    skirt = g.R * (np.radians(120.0) * g.L - np.radians(40.0) * 30e-3)   # 20-60 deg of the window
    assert g.area.sum() == pytest.approx(skirt, rel=1e-12)
    dry = np.radians(rel + win - both) * g.R
    assert np.array_equal(g.relief, want < 1e-9 * np.radians(cell) * g.R)
    assert np.array_equal(g.rim, (dry > 1e-9 * np.radians(cell) * g.R) & ~g.relief)
    assert np.array_equal(g.held, g.relief | g.rim)
    # on 37 angles the edges are nodes: those nodes hold p = 0 on their half cells
    assert main(["check", "--set", 'skirt.windows=[["20 deg", "70 deg", "30 mm", "60 mm"]]',
                 "--grid", f"{nt}x36"]) == 0
    err = capsys.readouterr().err
    if nt == 37:
        j = np.flatnonzero(np.isclose(y, 30e-3))
        beside = (y < 30e-3 - 1e-12) | (y > 60e-3 + 1e-12)           # the relief's edge beside the window
        assert j.size == 1 and g.rim[np.isclose(t, 20.0), j].all() and g.rim[np.isclose(t, 60.0), beside].all()
        assert "falls between two nodes" not in err
    else:
        # 41 angles (4.5 deg): 20, 60 and 70 deg fall between nodes; the window's heights,
        # on the axial nodes 2 mm apart, do not
        assert "skirt.relief_start/relief_end: its theta_1 at 60 deg falls between two nodes" in err
        assert "skirt.windows[0]: its theta_1 at 20 deg" in err and "y_1" not in err


def test_a_region_edge_a_rounding_below_the_domain_end_is_cut_exactly():
    """A window reaching to one ulp below the skirt's bottom edge, and on the full domain a relief
    starting half a cell past 0 deg, whose mirror image ends half a cell before 360 deg: slivers
    whose midpoints round onto the last cell edge still land in the last cell, and the dry area
    is the regions' own."""
    from taichi_lube.geometry import cell_edges, dry_area

    L = 0.07
    y = np.linspace(0.0, L, 21)
    te, ye = cell_edges(np.linspace(0.0, np.pi, 37), 0.0, np.pi), cell_edges(y, 0.0, L)
    a = dry_area(te, ye, [("w", 20.0, 40.0, 0.03, np.nextafter(L, 0.0))])
    assert a.sum() == pytest.approx(np.radians(20.0) * (L - 0.03), rel=1e-12)
    theta = np.arange(72) * (np.pi / 36)
    start = 2.5                                  # half a cell of 5 deg
    a = dry_area(cell_edges(theta, None, None), ye, [("r", start, 60.0, 0.0, L), ("r", 360.0 - 60.0, 360.0 - start, 0.0, L)])
    assert a.sum() == pytest.approx(2 * np.radians(60.0 - start) * L, rel=1e-12)
    cell = np.radians(5.0) * L
    # node 0's cell (-2.5 to 2.5 deg) lies between the two; node 1's and the last node's in them
    assert a[0].sum() < 1e-12 * cell and a[1].sum() == pytest.approx(cell, rel=1e-12)
    assert a[-1].sum() == pytest.approx(cell, rel=1e-12)


def test_check_names_the_edges_the_case_gives_on_the_full_domain(capsys):
    """On the full circumference the relief's mirror image is there too, but the note names the
    edge the case gives (61 deg), not its image's (299 deg), and not the end at 120 deg, a node."""
    assert main(["check", "--set", 'skirt.relief_start="61 deg"', "--set", 'numerics.domain="full"',
                 "--grid", "37x21"]) == 0
    err = capsys.readouterr().err
    assert "its theta_1 at 61 deg falls between two nodes" in err
    assert "299" not in err and "theta_2" not in err


@pytest.mark.parametrize("name, text, words", [
    ("non-monotonic", "height_mm,drop_um\n0,10\n40,0\n30,5\n70,20\n", ["heights must increase"]),
    ("nan", "height_mm,drop_um\n0,10\n35,nan\n70,20\n", ["NaN", "row 3"]),
    ("one-point", "height_mm,drop_um\n0,10\n", ["at least 2 rows"]),
    ("short", "height_mm,drop_um\n0,10\n50,20\n", ["must cover the skirt"]),
    ("closes", "height_mm,drop_um\n0,0\n70,-60\n", ["closes the gap"]),
    ("no-unit", "height,drop_um\n0,0\n70,20\n", ["height_<unit>"]),
    ("binary", None, ["not UTF-8"]),
])
def test_bad_profile_tables_are_refused(capsys, tmp_path, name, text, words):
    p = tmp_path / f"{name}.csv"
    if text is None:
        p.write_bytes(bytes(range(256)))
    else:
        p.write_text(text)
    rc = main(["check", "--set", f"skirt.profile_table={p}"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert "skirt.profile_table" in err and p.name in err
    for w in words:
        assert w in err


@pytest.mark.parametrize("rows, sin, words", [
    ([(0, 13, 5), (70, 13, 5)], False, ["order 13", "0 to 12"]),
    ([(0, 2, 5), (70, 2, 5)], True, ["sin terms", "cos terms only"]),
])
def test_bad_distortion_tables_are_refused(capsys, tmp_path, rows, sin, words):
    p = _distortion_csv(tmp_path / "bore.csv", [(*r, 1.0) if sin else r for r in rows], sin=sin)
    rc = main(["check", "--set", f"bore.distortion={p}"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "bore.distortion" in err and "bore.csv" in err, err
    for w in words:
        assert w in err


def test_recording_draws_the_oval_skirt_and_the_distorted_bore(tmp_path):
    """The Rerun recording, read back with rerun's reader: the skirt's vertices sit at
    R - k (ov/4)(1 - cos 2 theta) and the bore's middle ring at R + c + k b(theta), with k the
    exaggeration written in the summary."""
    from rerun.chunk import RrdReader

    from examples.presets import COARSE, RIGID
    from taichi_lube import simulate
    from viz.rerun_rec import record

    p = _distortion_csv(tmp_path / "bore.csv", [(0, 2, 8), (70, 2, 8)])
    case = load_config(**{**COARSE, **RIGID, "skirt.profile": ["0 um"], "skirt.ovality": "30 um", "bore.distortion": str(p),
                          "numerics.max_cycles": 1})
    r = simulate(case, build_progress=False)
    nc = r.write(str(tmp_path / "out"))["results.nc"]
    k = 200.0
    store = RrdReader(record(nc, tmp_path / "c.rrd", exaggeration=k)).stream().collect()
    got = {}
    for ch in store.stream():
        if ch.is_static and str(ch.entity_path) in ("/world/piston/skirt", "/world/bore"):
            b = ch.to_record_batch()
            for name in b.schema.names:
                if name.endswith("vertex_positions") or name.endswith("strips"):
                    got[str(ch.entity_path)] = b.column(name).to_pylist()[0]
    R, c = case.R, case.skirt.clearance
    V = np.array(got["/world/piston/skirt"], float) / 1e3
    r_v, th_v = np.hypot(V[:, 0], V[:, 1]), np.arctan2(V[:, 1], -V[:, 0])
    # rerun stores float32 positions [mm]: 60 mm to 4e-6 mm; the drawn ovality is 200 x 7.5 um = 1.5 mm
    assert np.allclose(r_v, R - k * 30e-6 / 4 * (1 - np.cos(2 * th_v)), rtol=0, atol=1e-8)
    rings = [np.array(s, float) / 1e3 for s in got["/world/bore"]]
    mid = [s for s in rings if s.shape[0] > 2 and np.allclose(s[:, 2], -case.skirt.length / 2, atol=1e-6)]
    assert len(mid) == 1
    s = mid[0]
    r_b, th_b = np.hypot(s[:, 0], s[:, 1]), np.arctan2(s[:, 1], -s[:, 0])
    assert np.allclose(r_b, R + c + k * 8e-6 * np.cos(2 * th_b), rtol=0, atol=1e-8)


@pytest.mark.slow
def test_geometry_study_example_at_coarse_settings(shared_simulate, monkeypatch):
    """examples/geometry_study.py on the coarse grid: every case converges, the ovality takes
    film off the skirt (less hydrodynamic loss than the round skirt), and the distorted bore
    lengthens the contact (README, geometry study)."""
    from examples import geometry_study
    from examples.presets import COARSE, PRE_FIT

    monkeypatch.setattr(geometry_study, "simulate", shared_simulate)
    rows = dict(geometry_study.run(**COARSE, **PRE_FIT))       # as the README's study was run
    assert all(s["converged"] for s in rows.values()), {k: s["message"] for k, s in rows.items()}
    plain, oval, hot = rows["plain"], rows["oval"], rows["oval + hot bore"]
    assert oval["E_h_J"] < plain["E_h_J"]
    span = lambda s: sum(b - a for a, b in s["contact_ranges_deg"])      # noqa: E731
    assert span(hot) > span(plain)

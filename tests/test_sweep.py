"""Design studies on a real local Dask cluster: same numbers as one by one, resumable after a
kill, failures reported without stopping the others, bad sweep files refused up front."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from taichi_lube import load_config, simulate
from taichi_lube.sweep import SweepError, load_sweep, run_sweep

ENV = {**os.environ, "TI_SKIP_VERSION_CHECK": "ON"}
FIXED = '''"numerics.crank_step" = [4]
"numerics.grid_theta" = [19]
"numerics.grid_axial" = [11]
"numerics.elastic" = [false]
'''


def write(tmp_path, body, name="sweep.toml"):
    p = tmp_path / name
    p.write_text(body)
    return p


@pytest.mark.slow
def test_local_cluster_gives_the_numbers_of_one_by_one_runs(tmp_path):
    sw = load_sweep(write(tmp_path, "[sweep]\n" + FIXED + '"operating.rpm" = [800, 1200]\n'))
    r = run_sweep(sw, tmp_path / "out", dask="local", workers=2, progress=False)
    assert r["cases"] == 2 and r["ran"] == 2 and r["failed"] == 0
    rows = {float(row["operating.rpm"]): row for row in r["table"]}
    for rpm in (800, 1200):
        direct = simulate(load_config(**{"numerics.crank_step": 4, "numerics.grid_theta": 19, "numerics.grid_axial": 11,
                                         "numerics.elastic": False, "operating.rpm": rpm}), build_progress=False).summary()
        for m in ("h_min_um", "h_min_crank_deg", "E_h_J", "F_h_max_N", "cycles"):
            assert rows[rpm][m] == direct[m], (rpm, m)
    import xarray as xr

    ds = xr.open_dataset(tmp_path / "out" / "summary.nc", engine="h5netcdf")
    assert sorted(ds["h_min_um"].values.tolist()) == sorted(row["h_min_um"] for row in r["table"])
    assert (tmp_path / "out" / "summary.csv").read_text().splitlines()[0].startswith("case,numerics.crank_step")
    rep = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "sweep-report", str(tmp_path / "out"), "--metrics",
                          "h_min_um", "E_h_J"], env=ENV, capture_output=True, text=True, timeout=120)
    assert rep.returncode == 0, rep.stderr
    pngs = rep.stdout.split()
    assert any(p.endswith("h_min_um_vs_operating.rpm.png") for p in pngs)
    for p in pngs:
        data = open(p, "rb").read()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


@pytest.mark.slow
def test_a_killed_sweep_resumes_without_recomputing_and_reports_a_failing_case(tmp_path):
    # four cases; the two with max_cycles = 1 cannot become periodic and must be reported
    body = "[sweep]\n" + FIXED + '"operating.rpm" = [900, 1100]\n"numerics.max_cycles" = [20, 1]\n'
    sw = write(tmp_path, body)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "taichi_lube.cli", "sweep", str(sw), "--out", str(out), "--workers", "1", "--quiet"]
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    cases = out / "cases"
    t0 = time.time()
    while time.time() - t0 < 300:
        # a published case only: a case is written in a hidden folder, renamed when whole, and a
        # kill between its summary and the rename leaves nothing published
        done = ([d for d in cases.glob("*") if not d.name.startswith(".") and (d / "summary.json").exists()]
                if cases.exists() else [])
        if done:
            break
        time.sleep(0.2)
    assert done, "no case finished"
    os.killpg(p.pid, signal.SIGKILL)                   # the CLI, its scheduler and its worker
    p.wait(timeout=30)
    first = {d.name: (d / "results.nc").stat().st_mtime_ns for d in cases.glob("*") if not d.name.startswith(".")}
    assert first and all((cases / k / "summary.json").exists() for k in first)   # only whole cases
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 1, r.stderr                 # one case failed, and says so
    assert f"{len(first)} already done" in r.stdout
    for k, t in first.items():                         # finished cases were not recomputed
        assert (cases / k / "results.nc").stat().st_mtime_ns == t
    failed = json.loads((out / "failed.json").read_text())
    assert len(failed) == 2 and all(f["overrides"]["numerics.max_cycles"] == 1 for f in failed)
    assert all("not periodic" in f["error"] for f in failed) and "failed" in r.stderr
    finished = [d for d in cases.glob("*") if not d.name.startswith(".")]
    assert len(finished) == 2                          # both good cases, nothing lost
    rows = (out / "summary.csv").read_text().splitlines()
    assert len(rows) == 3


@pytest.mark.parametrize("body, message", [
    ('[sweep]\n"operating.rmp" = [800]\n', "unknown key operating.rmp (did you mean 'rpm'?)"),
    ('[sweep]\n"operating.rpm" = []\n', "[sweep] operating.rpm: empty list"),
    ('[sweep]\n"numerics.crank_step" = [2, 7]\n', "numerics.crank_step=7: expected a step in [0.01, 10] deg that divides 720"),
    ('[sweep]\n"skirt.clearance" = ["30 um", "3 kg"]\n', "'3 kg': 'kg' is a mass unit"),
    ('[design]\nsamples = 4\n"skirt.clearance" = ["40 um", "30 um"]\n', "empty range; expected low < high"),
    ('[design]\n"skirt.clearance" = ["30 um", "40 um"]\n', "samples = None: expected a whole number"),
    ('base = "nowhere.toml"\n[sweep]\n"operating.rpm" = [800]\n', "base='nowhere.toml': no such case file"),
    ('[sweeps]\n"operating.rpm" = [800]\n', "unknown entry 'sweeps'"),
])
def test_bad_sweep_files_are_refused_before_anything_runs(tmp_path, body, message):
    sw = write(tmp_path, body)
    with pytest.raises(SweepError) as e:
        load_sweep(sw)
    assert message in str(e.value)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "sweep", str(sw), "--out", str(out)], env=ENV,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_latin_hypercube_puts_one_sample_in_each_stratum(tmp_path):
    sw = load_sweep(write(tmp_path, '[design]\nsamples = 8\nseed = 3\n"skirt.clearance" = ["20 um", "40 um"]\n'
                                    '"operating.rpm" = [800, 1600]\n'))
    assert len(sw.cases) == 8
    c = sorted(float(o["skirt.clearance"].split()[0]) for o in sw.cases)
    rpm = sorted(o["operating.rpm"] for o in sw.cases)
    for vals, lo, hi in ((c, 20, 40), (rpm, 800, 1600)):
        strata = [int((v - lo) / (hi - lo) * 8) for v in vals]
        assert strata == list(range(8))


@pytest.mark.parametrize("name", ["speeds", "amplitudes", "elastic_rigid", "cavitation", "clearance_design"])
def test_the_example_sweeps_are_valid(name):
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    sw = load_sweep(os.path.join(root, "examples", "sweeps", f"{name}.toml"))
    assert sw.cases and len({json.dumps(c, sort_keys=True) for c in sw.cases}) == len(sw.cases)


@pytest.mark.slow
def test_case_runner_runs_each_case_once_in_order_and_names_a_failure(tmp_path):
    from taichi_lube.sweep import CaseRunner

    fixed = {"numerics.crank_step": 4, "numerics.grid_theta": 19, "numerics.grid_axial": 11, "numerics.elastic": False}
    a, b = {**fixed, "operating.rpm": 1100}, {**fixed, "operating.rpm": 900}
    bad = {**fixed, "operating.rpm": 900, "numerics.max_cycles": 1}     # cannot become periodic
    with CaseRunner(tmp_path / "out", workers=2) as runner:
        first = runner.summaries([a, b])
        folders = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out" / "cases").iterdir()}
        again = runner.summaries([b, a, b])                  # finished cases are read, not rerun
        assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out" / "cases").iterdir()} == folders
        with pytest.raises(RuntimeError, match="max_cycles"):
            runner.summaries([a, bad])
        mixed = runner.summaries([bad, a], strict=False)
    direct = simulate(load_config(**a), build_progress=False).summary()
    assert first[0]["h_min_um"] == direct["h_min_um"] and first[0]["E_h_J"] == direct["E_h_J"]
    assert first[1]["h_min_um"] != first[0]["h_min_um"]
    assert [s["h_min_um"] for s in again] == [first[1]["h_min_um"], first[0]["h_min_um"], first[1]["h_min_um"]]
    assert mixed[0]["failed"] and "max_cycles" in mixed[0]["error"] and mixed[1]["h_min_um"] == direct["h_min_um"]


@pytest.mark.parametrize("damage", ["results-deleted", "results-corrupted", "summary-edited"])
def test_a_finished_case_is_checked_before_it_counts_as_done(tmp_path, damage):
    """Issue 41, item 7: a case folder counts as done only where every file matches its manifest;
    a deleted or damaged results.nc, or an edited summary.json, makes the case run again, and the
    edited value never reaches summary.csv."""
    sw = load_sweep(write(tmp_path, "[sweep]\n" + FIXED + '"operating.rpm" = [1000]\n"numerics.periodic_tol" = [0.05]\n'))
    out = tmp_path / "out"
    r = run_sweep(sw, out, workers=1, progress=False)
    assert r["ran"] == 1 and r["failed"] == 0
    (case,) = [d for d in (out / "cases").iterdir() if not d.name.startswith(".")]
    h_min = r["table"][0]["h_min_um"]
    if damage == "results-deleted":
        (case / "results.nc").unlink()
    elif damage == "results-corrupted":
        data = bytearray((case / "results.nc").read_bytes())
        data[len(data) // 2] ^= 0xFF
        (case / "results.nc").write_bytes(bytes(data))
    else:
        s = json.loads((case / "summary.json").read_text())
        (case / "summary.json").write_text(json.dumps(dict(s, h_min_um=123.0)))
    again = run_sweep(sw, out, workers=1, progress=False)
    assert again["ran"] == 1                           # run again, not "already done"
    assert again["table"][0]["h_min_um"] == h_min
    assert "123" not in (out / "summary.csv").read_text()

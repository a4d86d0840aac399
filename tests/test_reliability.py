"""Reliability and security through the command line (issue 17): for each class of bad input or
interrupted work, the exit code, the one-line message and the files left behind."""

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest

from conftest import ROOT
from taichi_lube.cli import main

ENV = {**os.environ, "TI_SKIP_VERSION_CHECK": "ON"}
# the rigid calibration at coarse settings, as command-line settings
QUICK = ["--grid", "19x11", "--set", "numerics.crank_step=4", "--set", "numerics.elastic=false",
         "--set", 'skirt.profile=["0 um", "0 um", "20 um"]', "--set", 'surface.waviness_amplitude="0 um"']


def cli(capsys, *argv):
    """Run the CLI in this process: (exit code, stdout, stderr)."""
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:           # argparse's refusals
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def one_line_error(err, *words):
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def converged(tmp_path_factory, shared_simulate):
    """A converged result set of the QUICK case (rigid, coarse), written as `taichi-lube run`
    writes it (``CycleResult.write``). Periodic to 0.05 of the clearance: these checks need a
    converged set, not the tight periodicity (3 cycles fewer)."""
    from taichi_lube import load_config
    from taichi_lube.cli import _overrides, _parser

    out = tmp_path_factory.mktemp("converged")
    args = _parser().parse_args(["run", *QUICK, "--set", "numerics.periodic_tol=0.05"])
    res = shared_simulate(load_config(**_overrides(args)))
    assert res.converged
    res.write(str(out))
    return out


def _copy_set(src, dst):
    shutil.copytree(src, dst)
    return dst


# ----------------------------------------------------------------------------- 1. view on loopback

def _listening(pids):
    """(address hex, port) of the TCP sockets in LISTEN held by ``pids``."""
    inodes = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            pass
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            next(f)
            for line in f:
                cols = line.split()
                addr, state, inode = cols[1], cols[3], cols[9]
                if state == "0A" and inode in inodes:
                    a, port = addr.split(":")
                    out.append((a, int(port, 16)))
    return out


def _descendants(pid):
    kids = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
                kids.setdefault(ppid, []).append(int(d))
            except (OSError, ValueError, IndexError):
                pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += kids.get(p, [])
    return out


def test_view_listens_on_loopback_only(converged):
    proc = subprocess.Popen([sys.executable, "-m", "taichi_lube.cli", "view", str(converged / "results.nc")],
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "serving the cycle at http://127.0.0.1:" in line, (line, proc.stderr.read() if proc.poll() else "")
        port = int(line.split("http://127.0.0.1:")[1].split("/")[0])
        socks = _listening(_descendants(proc.pid))
        assert (("0100007F", port)) in socks, socks           # the web port, on 127.0.0.1
        assert socks and all(a == "0100007F" for a, _ in socks), socks   # nothing on 0.0.0.0 or [::]
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)


# ----------------------------------------------------------------------------- 2. no stale sweep results

@pytest.mark.slow
def test_sweep_reruns_a_case_whose_input_file_changed(tmp_path):
    from taichi_lube import load_config
    from taichi_lube.engine.gas import wiebe_trace

    deg, p = wiebe_trace(load_config())
    gas = tmp_path / "gas.csv"
    keep = slice(None, None, 50)                                  # every 5 deg

    def write_gas(scale):
        gas.write_text("crank_deg,pressure_Pa\n" + "".join(f"{d:g},{v * scale:.6g}\n" for d, v in zip(deg[keep], p[keep])))

    write_gas(1.0)
    case = tmp_path / "case.toml"
    text = open(os.path.join(ROOT, "taichi_lube", "cases", "f8l413.toml")).read()
    case.write_text(text.replace('gas_pressure = "wiebe"', 'gas_pressure = "gas.csv"', 1))
    assert 'gas_pressure = "gas.csv"' in case.read_text()
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('base = "case.toml"\n[sweep]\n"operating.rpm" = [1000]\n"numerics.grid_theta" = [19]\n'
                     '"numerics.grid_axial" = [11]\n"numerics.crank_step" = [4]\n"numerics.elastic" = [false]\n'
                     '"surface.waviness_amplitude" = ["0 um"]\n')
    cmd = [sys.executable, "-m", "taichi_lube.cli", "sweep", str(sweep), "--out", str(tmp_path / "study"),
           "--workers", "1", "--quiet"]
    runs = []
    for scale in (1.0, 1.0, 1.3):
        write_gas(scale)
        r = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        runs.append(r.stdout)
    assert "1 run, 0 already done" in runs[0]
    assert "0 run, 1 already done" in runs[1]           # the same inputs: reused
    assert "1 run, 0 already done" in runs[2], runs[2]   # the CSV changed: computed again
    cases = [d for d in os.listdir(tmp_path / "study" / "cases") if not d.startswith(".")]
    assert len(cases) == 2


# ----------------------------------------------------------------------------- 3. --out checked first

@pytest.mark.parametrize("where", ["file", "under-a-file", "proc"])
def test_unwritable_out_is_refused_before_computing(capsys, tmp_path, where):
    target = {"file": tmp_path / "f", "under-a-file": tmp_path / "f" / "sub", "proc": "/proc/taichi-lube-out"}[where]
    (tmp_path / "f").write_text("x")
    t0 = time.perf_counter()
    rc, _, err = cli(capsys, "run", "--out", target, "--quiet")        # the default, elastic case: minutes
    assert rc == 2 and time.perf_counter() - t0 < 20.0
    one_line_error(err, "--out", str(target))
    assert (tmp_path / "f").read_text() == "x"


# ----------------------------------------------------------------------------- 4-6. the result set

def test_unconverged_run_keeps_the_converged_set(capsys, converged, tmp_path):
    out = _copy_set(converged, tmp_path / "out")
    before = (out / "results.nc").read_bytes()
    rc, _, err = cli(capsys, "run", *QUICK, "--set", "numerics.max_cycles=1", "--out", out, "--quiet")
    assert rc == 1
    assert "converged result in" in err and "is kept" in err
    assert (out / "results.nc").read_bytes() == before
    assert json.loads((out / "summary.json").read_text())["converged"] is True
    s = json.loads((out / "unconverged" / "summary.json").read_text())
    assert s["converged"] is False


def _strict_json(text):
    def refuse(c):
        raise ValueError(f"not JSON: {c}")

    return json.loads(text, parse_constant=refuse)


def test_unconverged_summary_is_strict_json_with_nulls(capsys, tmp_path):
    rc, _, _ = cli(capsys, "run", *QUICK, "--set", "numerics.max_cycles=1", "--out", tmp_path, "--quiet")
    assert rc == 1
    s = _strict_json((tmp_path / "summary.json").read_text())        # no bare NaN
    assert s["converged"] is False and s["E_h_J"] is None
    m = _strict_json((tmp_path / "manifest.json").read_text())
    assert m["complete"] is True and set(m["files"]) == {"results.nc", "series.csv", "summary.json"}


KILL_BETWEEN_FILES = """
import os, signal, sys
from taichi_lube import load_config, simulate
from taichi_lube.cli import _setting
from taichi_lube.engine import results
res = simulate(load_config(**dict(_setting(a) for a in sys.argv[2:])), build_progress=False)
calls = [0]
replace = os.replace
def dying_replace(a, b):
    calls[0] += 1
    if calls[0] == 3:                  # the manifest marked incomplete, results.nc replaced, then killed
        os.kill(os.getpid(), signal.SIGKILL)
    replace(a, b)
results.os.replace = dying_replace
res.write(sys.argv[1])
"""


@pytest.mark.slow
def test_kill_9_between_the_files_leaves_a_set_that_is_refused(capsys, converged, tmp_path):
    out = _copy_set(converged, tmp_path / "out")
    old_summary = (out / "summary.json").read_text()
    (out / ".results.nc.stale1").write_text("half")               # left by an earlier kill
    p = subprocess.run([sys.executable, "-c", KILL_BETWEEN_FILES, str(out), "numerics.grid_theta=19",
                        "numerics.grid_axial=11", "numerics.crank_step=4", "numerics.elastic=false",
                        "operating.rpm=1200", 'surface.waviness_amplitude="0 um"'], env=ENV, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == -signal.SIGKILL
    assert (out / "summary.json").read_text() == old_summary      # the old summary, beside a new results.nc
    assert json.loads((out / "manifest.json").read_text())["complete"] is False
    for argv in (["view", out / "results.nc", "--html", tmp_path / "v.html"],
                 ["record", out / "results.nc", tmp_path / "r.rrd"],
                 ["report", out / "results.nc", "--out", tmp_path / "figs"]):
        rc, _, err = cli(capsys, *argv)
        assert rc == 2
        one_line_error(err, "cut short")
    assert not any(os.path.exists(tmp_path / n) for n in ("v.html", "r.rrd", "figs"))
    # the next run cleans up and writes a whole set
    rc, _, _ = cli(capsys, "run", *QUICK, "--out", out, "--quiet")
    assert rc == 0
    assert not [n for n in os.listdir(out) if n.startswith(".")]
    assert json.loads((out / "manifest.json").read_text())["complete"] is True


# ----------------------------------------------------------------------------- 7. integrity

@pytest.mark.parametrize("with_manifest", [True, False])
def test_zeroed_bytes_in_results_nc_are_refused(capsys, converged, tmp_path, with_manifest):
    out = tmp_path / "out"
    out.mkdir()
    shutil.copy(converged / "results.nc", out / "results.nc")
    if with_manifest:
        shutil.copy(converged / "manifest.json", out / "manifest.json")
    data = bytearray((out / "results.nc").read_bytes())
    mid = len(data) // 2
    data[mid:mid + 4096] = bytes(4096)
    (out / "results.nc").write_bytes(bytes(data))
    rc, _, err = cli(capsys, "report", out / "results.nc", "--out", tmp_path / "figs")
    assert rc == 2
    one_line_error(err, "results.nc")
    assert ("does not match its manifest" in err) if with_manifest else ("cannot be read" in err)
    assert not os.path.exists(tmp_path / "figs")


# ----------------------------------------------------------------------------- 8-9. compliance files

def _coarse_nodes():
    theta = np.linspace(0.0, np.pi, 19)
    y = np.linspace(0.0, 0.07, 11)          # the default skirt length [m]
    TH, Y = np.meshgrid(theta, y, indexing="ij")
    return TH.ravel(), Y.ravel()


def _spd(th, y):
    """A smooth SPD compliance [m/N]: a Gaussian kernel over the skirt, plus a diagonal."""
    R = 0.0625
    X = np.column_stack([R * np.cos(th), R * np.sin(th), y])
    d2 = ((X[:, None, :] - X[None, :, :]) ** 2).sum(-1)
    return 1e-8 * np.exp(-d2 / 0.02 ** 2) + 1e-9 * np.eye(th.size)


@pytest.mark.parametrize("kind, words", [
    ("valid", None),
    ("asymmetric", "not symmetric"),
    ("indefinite", "indefinite"),
    ("negative", "negative definite"),
    ("pickled", "never loaded"),
])
def test_check_validates_compliance_files(capsys, tmp_path, kind, words):
    from taichi_lube.solid.compliance import write_matrix

    th, y = _coarse_nodes()
    C = _spd(th, y)
    path = tmp_path / "C.npz"
    if kind == "asymmetric":
        C = C + 0.05 * np.triu(C, 1)
    elif kind == "indefinite":
        C = C - 2e-9 * np.diag(np.r_[np.ones(5), np.zeros(th.size - 5)]) * 10
    elif kind == "negative":
        C = -C
    if kind == "pickled":
        np.savez(path, C=np.array([C], dtype=object), theta=th, y=y)
    else:
        write_matrix(path, C, th, y)
    rc, out, err = cli(capsys, "check", "--grid", "19x11", "--set", "numerics.elastic=true",
                       "--set", f"compliance.skirt={path}", "--set", "compliance.liner=rigid")
    if words is None:
        assert rc == 0 and "ok" in out, err
    else:
        assert rc == 2
        one_line_error(err, "compliance.skirt", "C.npz", words)


# ----------------------------------------------------------------------------- 10-11. sizes

@pytest.mark.parametrize("argv, words", [
    (["--set", f"numerics.grid_theta={2 ** 63 - 1}"], ["numerics.grid_theta", "5 to 4097"]),
    (["--grid", "4097x4097"], ["4097x4097", "GB", "free here"]),
    # the FE model on the film grid itself (the auto FE grid is at most 73x41, and 301x201 fits)
    (["--grid", "301x201", "--set", "numerics.elastic=true", "--set", "compliance.fe_grid=film"],
     ["301x201", "GB", "FE compliance"]),
])
def test_sizes_that_cannot_fit_are_refused_with_the_estimate(capsys, argv, words):
    t0 = time.perf_counter()
    rc, _, err = cli(capsys, "check", *argv)
    assert rc == 2 and time.perf_counter() - t0 < 10.0
    one_line_error(err, *words)


@pytest.mark.parametrize("body, words", [
    ('[design]\nsamples = 100000000\n"skirt.clearance" = ["20 um", "40 um"]\n', ["100,000,000 cases", "at most 100,000"]),
    ("[sweep]\n" + "".join(f'"{k}" = [{", ".join(str(800 + i) for i in range(10))}]\n'
                           for k in ("operating.rpm", "combustion.heat_release", "piston.mass", "skirt.length",
                                     "lubricant.viscosity", "engine.bore")), ["1,000,000 cases"]),
])
def test_huge_sweeps_are_refused_at_once(capsys, tmp_path, body, words):
    sw = tmp_path / "s.toml"
    sw.write_text(body)
    t0 = time.perf_counter()
    rc, _, err = cli(capsys, "sweep", sw, "--out", tmp_path / "o", "--quiet")
    assert rc == 2 and time.perf_counter() - t0 < 10.0
    one_line_error(err, *words)
    assert not os.path.exists(tmp_path / "o")


def test_the_cli_says_its_version_the_installed_one(capsys):
    from importlib.metadata import version

    rc, out, _ = cli(capsys, "--version")
    assert rc == 0 and out.strip() == f"taichi-lube {version('taichi-lube')}"


def test_a_sweep_without_the_dist_extra_says_which_extra_to_install(capsys, tmp_path, monkeypatch):
    """Dask is the ``dist`` extra's: without it a sweep is refused in one line that names the
    extra (not an internal error), before anything is written."""
    for name in ("dask", "dask.distributed"):
        monkeypatch.setitem(sys.modules, name, None)         # what an install without it sees
    sw = tmp_path / "s.toml"
    sw.write_text('[sweep]\n"operating.rpm" = [1000]\n')
    rc, _, err = cli(capsys, "sweep", sw, "--out", tmp_path / "o", "--quiet")
    assert rc == 2
    one_line_error(err, "'sweep' needs dask", "pip install 'taichi-lube[dist]'")
    assert not os.path.exists(tmp_path / "o")


@pytest.mark.parametrize("n", ["-1", "0", "two"])
def test_sweep_workers_must_be_positive(capsys, tmp_path, n):
    sw = tmp_path / "s.toml"
    sw.write_text('[sweep]\n"operating.rpm" = [1000]\n')
    rc, _, err = cli(capsys, "sweep", sw, "--out", tmp_path / "o", "--workers", n)
    assert rc == 2 and "--workers" in err and ">= 1" in err
    assert not os.path.exists(tmp_path / "o")


# ----------------------------------------------------------------------------- 12. physics bounds

@pytest.mark.parametrize("setting, words", [
    ("combustion.gamma=0.5", ["combustion.gamma", "(1, 1.667]"]),
    ("operating.rpm=1e12", ["operating.rpm", "10 to 30000"]),
    ('surface.waviness_amplitude="1 m"', ["surface.waviness_amplitude", "slope"]),
    # the slope's bound lies above the clearance: the message gives the clearance's too
    ('surface.waviness_amplitude="40 um"', ["slope", "Omega <= 39.8 um", "below skirt.clearance=35 um"]),
    ("numerics.crank_step=1e-6", ["numerics.crank_step", "[0.01, 10]"]),
    ('skirt.clearance="30 mm"', ["skirt.clearance=0.03 m", "less than bore/20 = 6 mm"]),
])
def test_values_outside_the_model_are_refused(capsys, setting, words):
    rc, _, err = cli(capsys, "check", "--set", setting)
    assert rc == 2
    one_line_error(err, *words)


def test_check_names_the_clearance_and_waviness_it_checked(capsys):
    """A new user set --amplitude and could not see it in check's line: it names both."""
    rc, out, _ = cli(capsys, "check", "--amplitude", "16um", "--set", 'skirt.clearance="30 um"')
    assert rc == 0 and "clearance 30 um" in out and "waviness 16 um" in out


def test_unusual_values_warn(capsys):
    rc, out, err = cli(capsys, "check", "--rpm", "200")
    assert rc == 0 and "ok" in out
    one_line_error(err, "warning", "operating.rpm=200")


# ----------------------------------------------------------------------------- 13. tribometer

@pytest.fixture
def slide_csv(tmp_path):
    t = np.linspace(0, 0.5, 40)
    p = tmp_path / "run.csv"
    p.write_text("t,x\n" + "".join(f"{a:.6g},{0.5 * 0.8 * a * a:.8g}\n" for a in t))     # a = 0.8 m/s^2
    return p


@pytest.mark.parametrize("argv, words", [
    (["--angle", "20", "--angle-std", "-1"], ["angle-std"]),
    (["--angle", "20", "--angle-std", "nan"], ["angle-std"]),
    (["--angle", "2"], ["g sin(angle)", "mu_d would be < 0"]),
])
def test_tribometer_refuses_bad_angles(capsys, slide_csv, argv, words):
    rc, out, err = cli(capsys, "tribometer", slide_csv, *argv)
    assert rc == 2 and out == ""
    one_line_error(err, *words)


def test_tribometer_refuses_huge_values_without_lapack_noise(tmp_path):
    p = tmp_path / "huge.csv"
    p.write_text("t,x\n" + "".join(f"{i}e200,{i * i}e300\n" for i in range(1, 9)))
    r = subprocess.run([sys.executable, "-m", "taichi_lube.cli", "tribometer", str(p), "--angle", "20"],
                       env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    one_line_error(r.stderr, "check the columns' units")


# ----------------------------------------------------------------------------- 14. messages

def test_binary_inputs_name_the_file(capsys, tmp_path):
    blob = bytes(range(256)) * 4
    case = tmp_path / "case.toml"
    case.write_bytes(blob)
    rc, _, err = cli(capsys, "check", case)
    assert rc == 2
    one_line_error(err, "case.toml", "not UTF-8")
    gas = tmp_path / "gas.csv"
    gas.write_bytes(blob)
    rc, _, err = cli(capsys, "check", "--set", f"operating.gas_pressure={gas}")
    assert rc == 2
    one_line_error(err, "gas.csv", "not UTF-8")
    assert "codec" not in err


def test_gas_csv_over_more_than_a_cycle_says_so(capsys, tmp_path):
    gas = tmp_path / "gas.csv"
    gas.write_text("crank_deg,pressure_bar\n" + "".join(f"{d},1\n" for d in range(0, 1000, 5)))
    rc, _, err = cli(capsys, "check", "--set", f"operating.gas_pressure={gas}")
    assert rc == 2
    one_line_error(err, "spans 995 deg", "one 720 deg cycle")


def test_amplitude_without_unit_asks_for_one(capsys):
    rc, _, err = cli(capsys, "check", "--amplitude", "12")
    assert rc == 2
    one_line_error(err, "surface.waviness_amplitude='12'", "no unit", "a length needs one", "um")


# ----------------------------------------------------------------------------- 15. relative paths

def test_relative_paths_command_line_from_cwd_case_file_from_its_folder(capsys, tmp_path, monkeypatch):
    gas = "crank_deg,pressure_bar\n" + "".join(f"{d},{1 + 50 * np.exp(-((d - 370) / 20) ** 2):.4g}\n"
                                               for d in range(0, 720, 5))
    (tmp_path / "here.csv").write_text(gas)
    monkeypatch.chdir(tmp_path)
    rc, out, err = cli(capsys, "check", "--set", "operating.gas_pressure=here.csv")
    assert rc == 0, err
    sub = tmp_path / "cases"
    sub.mkdir()
    (sub / "beside.csv").write_text(gas)
    text = open(os.path.join(ROOT, "taichi_lube", "cases", "f8l413.toml")).read()
    (sub / "c.toml").write_text(text.replace('gas_pressure = "wiebe"', 'gas_pressure = "beside.csv"', 1))
    rc, out, err = cli(capsys, "check", sub / "c.toml")           # from tmp_path: beside.csv is in cases/
    assert rc == 0, err
    rc, _, err = cli(capsys, "check", "--set", "operating.gas_pressure=beside.csv")   # not in the cwd
    assert rc == 2 and "beside.csv" in err


# ----------------------------------------------------------------------------- 16. view/record/report inputs

def test_results_missing_a_variable_are_refused_and_nothing_written(capsys, converged, tmp_path):
    import xarray as xr

    with xr.open_dataset(converged / "results.nc", engine="h5netcdf") as f:
        ds = f.load()
    lone = tmp_path / "lone.nc"
    ds.drop_vars("e_b").to_netcdf(lone, engine="h5netcdf")
    for argv, made in ((["view", lone, "--html", tmp_path / "v.html"], "v.html"),
                       (["record", lone, tmp_path / "r.rrd"], "r.rrd"),
                       (["report", lone, "--out", tmp_path / "figs"], "figs")):
        rc, _, err = cli(capsys, *argv)
        assert rc == 2
        one_line_error(err, "lone.nc", "lacks", "e_b")
        assert not os.path.exists(tmp_path / made)
    assert sorted(os.listdir(tmp_path)) == ["lone.nc"]


@pytest.mark.parametrize("argv, flag", [
    (["report", "{nc}", "--out", "{tmp}/f", "--angles", "9999"], "--angles"),
    (["report", "{nc}", "--out", "{tmp}/f", "--angles", "-5"], "--angles"),
    (["report", "{nc}", "--out", "{tmp}/f", "--angles", "nan"], "--angles"),
    (["view", "{nc}", "--html", "{tmp}/v.html", "--frames", "0"], "--frames"),
    (["view", "{nc}", "--html", "{tmp}/v.html", "--exaggeration", "nan"], "--exaggeration"),
    (["record", "{nc}", "{tmp}/r.rrd", "--exaggeration", "-1"], "--exaggeration"),
])
def test_view_options_are_checked(capsys, converged, tmp_path, argv, flag):
    argv = [a.format(nc=converged / "results.nc", tmp=tmp_path) for a in argv]
    rc, _, err = cli(capsys, *argv)
    assert rc == 2 and flag in err
    assert os.listdir(tmp_path) == []


# ----------------------------------------------------------------------------- 17. the README's commands

def _readme_commands():
    """Every `taichi-lube ...` of the README: code-block lines and inline code spans."""
    import re

    text = open(os.path.join(ROOT, "README.md")).read()
    cmds, block = [], False
    for ln in text.splitlines():
        if ln.strip().startswith("```"):
            block = not block
            continue
        if block and ln.strip().startswith("taichi-lube "):
            cmds.append(ln.strip().split(" #")[0].strip())
        elif not block:
            cmds += [m for m in re.findall(r"`(taichi-lube [^`]+)`", ln)]
    return cmds


def test_every_command_in_the_readme_exists():
    """The documented interface exists: every option the README gives a subcommand is one of
    its options, and every concrete command (no placeholders) parses as written."""
    import re
    import shlex

    from taichi_lube.cli import _parser

    parser = _parser()
    subs = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction").choices
    cmds = _readme_commands()
    assert any(c.split()[1] == "run" and "--grid" in c for c in cmds)
    assert any(c.split()[1] == "check" and "--set" in c for c in cmds)
    concrete = 0
    for c in cmds:
        sub = c.split()[1]
        assert sub in subs, f"README: {c!r}: no subcommand {sub!r}"
        for flag in re.findall(r"(?<![\w-])--[a-z][a-z-]*", c):
            assert flag in subs[sub]._option_string_actions, f"README: {c!r}: {sub} has no option {flag}"
        if len(c.split()) >= 3 and not re.search(r"\[|\.\.\.|\||<|[A-Z]{2,}", c):    # not a mention
            concrete += 1
            try:
                parser.parse_args(shlex.split(c)[1:])
            except SystemExit as exc:
                raise AssertionError(f"README: {c!r} is not accepted by the command line") from exc
    assert concrete >= 5


# --------------------------------------------------------------------------- issue 41: inputs
SECRET = "root:$6$s3cr3t-hash:19000:0:99999:7:::"


@pytest.mark.parametrize("key", ["operating.gas_pressure", "skirt.profile_table", "skirt.ovality_table",
                                 "thermal.skirt_temperature_table", "thermal.bore_temperature_table",
                                 "bore.distortion"])
def test_a_path_key_never_quotes_the_file_it_names(capsys, tmp_path, key):
    """A path key can name any file the user can read; the refusal says what is wrong with the
    file (its header's shape, the column it lacks), never what it holds."""
    f = tmp_path / "shadow"
    f.write_text(SECRET + "\nmore:secret:lines\n")
    rc, _, err = cli(capsys, "check", "--set", f'{key}="{f}"')
    assert rc == 2
    line = one_line_error(err, key, str(f))          # refused for what the file holds, not the key
    assert "s3cr3t" not in err and "19000" not in err and "more:secret" not in err, line


def test_the_tribometer_never_quotes_the_file_it_reads(capsys, tmp_path):
    f = tmp_path / "run.csv"
    f.write_text(SECRET + "\n1,2\n3,4\n")
    rc, _, err = cli(capsys, "tribometer", f, "--angle", "30")
    assert rc == 2
    one_line_error(err, "header")
    assert "s3cr3t" not in err


@pytest.mark.parametrize("what", ["fifo", "device", "folder", "huge"])
def test_an_input_that_is_not_a_regular_file_is_refused_at_once(tmp_path, what):
    """A FIFO, a device or an oversized file named as the case or a table is refused before it is
    read (a FIFO with no writer would block the reader for ever, /dev/zero fill the memory)."""
    if what == "fifo":
        path = tmp_path / "pipe"
        os.mkfifo(path)
    elif what == "device":
        path = "/dev/zero"
    elif what == "folder":
        path = tmp_path
    else:
        path = tmp_path / "big.toml"
        with open(path, "wb") as f:
            f.truncate(65 * 2**20)             # sparse: 65 MiB on paper, nothing on disk
    expect = {"fifo": "not a regular file", "device": "not a regular file", "folder": "is a folder",
              "huge": "MiB"}[what]
    for argv in (["check", str(path)], ["check", "--set", f'operating.gas_pressure="{path}"'],
                 ["tribometer", str(path), "--angle", "20"]):
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "taichi_lube.cli", *argv], env=ENV, capture_output=True, text=True,
                           timeout=120)
        assert p.returncode == 2, (argv, p.stderr)
        assert expect in p.stderr, (argv, p.stderr)
        assert time.perf_counter() - t0 < 60


def test_a_waviness_above_the_clearance_is_refused(capsys):
    """Crests taller than the clearance interfere with the bore all round with the piston
    centred: outside the contact law's reach (it ran to E_f = 2.6e6 J and 2.8 GPa before)."""
    rc, _, err = cli(capsys, "check", "--set", 'surface.waviness_amplitude="38 um"', "--set",
                     'skirt.clearance="35 um"')
    assert rc == 2
    one_line_error(err, "surface.waviness_amplitude=38", "35 um")
    rc, _, _ = cli(capsys, "check", "--set", 'surface.waviness_amplitude="34 um"', "--set", 'skirt.clearance="35 um"')
    assert rc == 0


@pytest.mark.parametrize("argv", [
    ["record", "{set}/results.nc", "{set}/results.nc"],
    ["record", "{set}/results.nc", "{set}/summary.json"],
    ["view", "{set}/results.nc", "--html", "{set}/results.nc"],
    ["view", "{set}/results.nc", "--html", "{set}/manifest.json"],
    ["view", "{set}/results.nc", "--html", "{other}/series.csv"],
])
def test_an_output_never_overwrites_its_input_or_a_result_set(capsys, tmp_path, converged, argv):
    """``record`` and ``view --html`` refuse an output that is their input or a file of any
    result set, and leave every file of the sets as it was."""
    sets = {"set": tmp_path / "a", "other": tmp_path / "b"}
    for d in sets.values():
        shutil.copytree(converged, d)
    before = {p: p.read_bytes() for d in sets.values() for p in d.iterdir() if p.is_file()}
    rc, _, err = cli(capsys, *[a.format(**sets) for a in argv])
    assert rc == 2
    one_line_error(err, "result set" if "other" in " ".join(argv) or "summary" in argv[-1]
                   or "manifest" in argv[-1] else "input")
    assert {p: p.read_bytes() for p in before} == before


# --------------------------------------------------------------------------- issue 41: result sets

def _set_bytes(d):
    return {n: (d / n).read_bytes() for n in ("results.nc", "series.csv", "summary.json", "manifest.json")}


@pytest.fixture(scope="module")
def unconverged(tmp_path_factory, shared_simulate):
    """An unconverged result of the QUICK case (one cycle), as a CycleResult."""
    from taichi_lube import load_config
    from taichi_lube.cli import _overrides, _parser

    args = _parser().parse_args(["run", *QUICK, "--set", "numerics.max_cycles=1"])
    res = shared_simulate(load_config(**_overrides(args)))
    assert not res.converged
    return res


@pytest.fixture
def small_disk(tmp_path):
    """A tmpfs of a given size mounted for the test (it needs root, as CI and this project's
    machines have): call it with the size in bytes; it returns the mount point."""
    mounts = []

    def make(size):
        mnt = tmp_path / "small"
        mnt.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mnt)], capture_output=True,
                           text=True)
        assert r.returncode == 0, f"this test mounts a small tmpfs and needs root: {r.stderr.strip()}"
        mounts.append(mnt)
        return mnt

    yield make
    for mnt in mounts:
        subprocess.run(["umount", str(mnt)], check=True)


def test_a_full_disk_is_one_line_and_leaves_the_previous_set(capsys, converged, small_disk):
    """Item 1: the previous set on a device with room for half as much again, then a run whose
    set does not fit: exit 2, one line, the old set byte for byte and still whole, no staging
    left."""
    from taichi_lube.engine.results import set_problem

    size = sum(p.stat().st_size for p in converged.iterdir())
    out = small_disk(int(1.5 * size) + 65536) / "out"
    _copy_set(converged, out)
    before = _set_bytes(out)
    rc, _, err = cli(capsys, "run", *QUICK, "--set", "numerics.periodic_tol=0.05", "--out", out, "--quiet")
    assert rc == 2
    one_line_error(err, "no space left", "untouched")
    assert _set_bytes(out) == before and set_problem(str(out)) is None
    assert not [n for n in os.listdir(out) if n.startswith(".")]


KILL_WHILE_WRITING = """
import os, signal, sys
from taichi_lube import load_config
from taichi_lube.cli import _setting
from taichi_lube.engine import cycle, results
res = cycle.simulate(load_config(**dict(_setting(a) for a in sys.argv[2:])), build_progress=False)
write = results._write_bytes
def dying(path, data):
    if path.endswith("series.csv"):      # results.nc staged, then killed
        os.kill(os.getpid(), signal.SIGKILL)
    write(path, data)
results._write_bytes = dying
res.write(sys.argv[1])
"""


@pytest.mark.slow
def test_kill_9_while_a_set_is_written_leaves_the_old_one_whole(capsys, converged, tmp_path):
    """Item 2: killed while writing its files, a run leaves the converged set as it was (not
    marked incomplete); the next unconverged run goes beside it, not over it."""
    from taichi_lube.engine.results import set_problem

    out = _copy_set(converged, tmp_path / "out")
    before = _set_bytes(out)
    p = subprocess.run([sys.executable, "-c", KILL_WHILE_WRITING, str(out), "numerics.grid_theta=19",
                        "numerics.grid_axial=11", "numerics.crank_step=4", "numerics.elastic=false",
                        "operating.rpm=1200", 'surface.waviness_amplitude="0 um"'], env=ENV, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == -signal.SIGKILL
    assert _set_bytes(out) == before and set_problem(str(out)) is None
    rc, _, err = cli(capsys, "run", *QUICK, "--set", "numerics.max_cycles=1", "--out", out, "--quiet")
    assert rc == 1 and "is kept" in err
    assert _set_bytes(out) == before
    assert set_problem(str(out / "unconverged")) is None
    assert not [n for n in os.listdir(out) if n.startswith(".")]


def test_a_kill_between_the_moves_is_finished_by_the_next_write(converged, unconverged, tmp_path):
    """A kill in the moves themselves (after results.nc, before the rest) leaves a manifest that
    names the staged set; readers refuse it as cut short, and the next write completes the
    moves first, so the converged set it was installing is kept from the unconverged run."""
    from taichi_lube.engine import results

    out = _copy_set(converged, tmp_path / "out")
    stage = out / ".staging-x"
    _copy_set(converged, stage)
    (stage / "results.nc").replace(out / "results.nc")          # the first move done, then killed
    results._atomic(str(out), "manifest.json",
                    lambda p: results._dump_json(p, dict(complete=False, files={}, installing=stage.name)))
    with pytest.raises(ValueError, match="cut short"):
        results.verify_set(str(out / "results.nc"))
    paths = unconverged.write(str(out))
    assert paths["kept"] == str(out) and results.set_problem(str(out)) is None
    assert _set_bytes(out) == _set_bytes(converged)
    assert not stage.exists()


def test_concurrent_writes_to_one_folder_all_complete(unconverged, tmp_path):
    """Item 4: writers of one folder wait for each other (a lock on the folder) instead of
    removing each other's temporary files; every write succeeds and the set is whole."""
    from concurrent.futures import ThreadPoolExecutor

    from taichi_lube.engine.results import set_problem

    out = str(tmp_path / "out")
    with ThreadPoolExecutor(8) as pool:
        done = list(pool.map(lambda _: unconverged.write(out)["dir"], range(24)))
    assert done == [out] * 24
    assert set_problem(out) is None
    assert not [n for n in os.listdir(out) if n.startswith(".")]


@pytest.mark.parametrize("damage", ["summary-edited", "complete-a-string", "files-a-list", "results-deleted"])
def test_a_set_that_does_not_match_its_manifest_is_refused_and_kept(capsys, converged, unconverged, tmp_path,
                                                                    damage):
    """Item 5: the summary is checked against its hash like the other files, ``complete`` must be
    true itself and ``files`` a table; such a set is refused by the readers and never written
    over by a run that did not converge."""
    from taichi_lube.engine.results import set_problem

    out = _copy_set(converged, tmp_path / "out")
    man = json.loads((out / "manifest.json").read_text())
    if damage == "summary-edited":
        s = json.loads((out / "summary.json").read_text())
        (out / "summary.json").write_text(json.dumps(dict(s, converged=False)))
    elif damage == "complete-a-string":
        (out / "manifest.json").write_text(json.dumps(dict(man, complete="no")))
    elif damage == "files-a-list":
        (out / "manifest.json").write_text(json.dumps(dict(man, files=[])))
    else:
        (out / "results.nc").unlink()
    assert set_problem(str(out)) is not None
    if damage != "results-deleted":
        rc, _, err = cli(capsys, "report", out / "results.nc", "--out", tmp_path / "figs")
        assert rc == 2, err
        one_line_error(err, "run the case again")
    before = {n: (out / n).read_bytes() for n in os.listdir(out) if (out / n).is_file()}
    paths = unconverged.write(str(out))
    kept = damage != "complete-a-string"      # a set whose manifest says it is not complete is written over
    assert (paths["kept"] == str(out)) == kept
    if kept:
        assert {n: (out / n).read_bytes() for n in before} == before


def test_a_disk_that_fills_during_the_write_is_one_line_too(capsys, converged, small_disk, monkeypatch):
    """Where the space check passes but the device fills while the set is written (another
    writer), the write fails cleanly (results.nc is rendered in memory: HDF5 on a full device
    crashed the process): one line, exit 2, the previous set whole, no staging left."""
    import collections
    import shutil as sh

    from taichi_lube.engine import results

    usage = collections.namedtuple("usage", "total used free")
    monkeypatch.setattr(sh, "disk_usage", lambda p: usage(1 << 40, 0, 1 << 40))   # the check passes
    size = sum(p.stat().st_size for p in converged.iterdir())
    out = small_disk(size + 1_000_000) / "out"
    _copy_set(converged, out)
    before = _set_bytes(out)
    rc, _, err = cli(capsys, "run", *QUICK, "--set", "numerics.periodic_tol=0.05", "--set", "numerics.crank_step=2",
                     "--out", out, "--quiet")
    assert rc == 2
    one_line_error(err, "no space left", "untouched")
    assert _set_bytes(out) == before and results.set_problem(str(out)) is None
    assert not [n for n in os.listdir(out) if n.startswith(".")]


@pytest.mark.parametrize("var, value", [("p", np.nan), ("h_min", np.inf), ("P_c", -np.inf)])
def test_non_finite_values_in_a_results_nc_are_refused_by_every_reader(capsys, converged, tmp_path, var, value):
    """Item 6: a results.nc without its manifest (or rewritten since) holding NaN or infinity in
    a variable the views use is refused by report, record and view, naming the variable, and
    nothing is written."""
    import xarray as xr

    out = tmp_path / "out"
    out.mkdir()
    with xr.open_dataset(converged / "results.nc", engine="h5netcdf") as f:
        ds = f.load()
    a = ds[var].values.copy()
    a.flat[a.size // 2] = value
    ds[var] = (ds[var].dims, a, ds[var].attrs)
    ds.to_netcdf(out / "results.nc", engine="h5netcdf")
    for argv, made in ((["report", out / "results.nc", "--out", tmp_path / "figs"], "figs"),
                       (["record", out / "results.nc", tmp_path / "r.rrd"], "r.rrd"),
                       (["view", out / "results.nc", "--html", tmp_path / "v.html"], "v.html")):
        rc, _, err = cli(capsys, *argv)
        assert rc == 2, (argv, err)
        one_line_error(err, f"{var} holds NaN or infinity")
        assert not os.path.exists(tmp_path / made)


# --------------------------------------------------------------------------- issue 41: servers

def _view_server(converged):
    proc = subprocess.Popen([sys.executable, "-m", "taichi_lube.cli", "view", str(converged / "results.nc")],
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    assert "serving the cycle at http://127.0.0.1:" in line, (line, proc.stderr.read() if proc.poll() else "")
    return proc, int(line.split("http://127.0.0.1:")[1].split("/")[0])


def _get(port, host, path="/static/", upgrade=False):
    """The status of a GET to 127.0.0.1:port with the Host header ``host``."""
    import http.client

    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    headers = {"Host": host}
    if upgrade:
        headers.update({"Connection": "Upgrade", "Upgrade": "websocket", "Sec-WebSocket-Version": "13",
                        "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ=="})
    c.request("GET", path, headers=headers)
    status = c.getresponse().status
    c.close()
    return status


def test_the_viewer_answers_only_the_names_it_serves(converged):
    """Item 10: a request whose Host is another DNS name (DNS rebinding) gets 403, the page and
    the websocket upgrade alike; the loopback names are served."""
    proc, port = _view_server(converged)
    try:
        assert _get(port, f"127.0.0.1:{port}") == 200
        assert _get(port, f"localhost:{port}") == 200
        assert _get(port, f"evil.example:{port}") == 403
        assert _get(port, "evil.example", path="/", upgrade=True) == 403
        assert _get(port, f"127.0.0.1:{port}", path="/", upgrade=True) == 101
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)


def test_kill_9_of_view_takes_its_server_with_it(converged):
    """Item 9: the server child (in its own session, so Ctrl-C reaches the command first) dies
    with the command that started it, even by kill -9."""
    proc, port = _view_server(converged)
    kids = [p for p in _descendants(proc.pid) if p != proc.pid]
    assert kids
    proc.kill()
    proc.wait(timeout=20)
    t0 = time.time()
    while time.time() - t0 < 20 and any(os.path.exists(f"/proc/{k}") and _alive(k) for k in kids):
        time.sleep(0.2)
    assert not any(os.path.exists(f"/proc/{k}") and _alive(k) for k in kids)
    # (not a connection test of the port: another test's server may take it once it is free)


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1].split()[0] != "Z"        # a zombie has exited
    except OSError:
        return False


@pytest.mark.parametrize("argv, words", [
    (["view", "{nc}", "--host", "999.1.1.1"], "--host '999.1.1.1': expected an IP address"),
    (["view", "{nc}", "--host", "some.name.example"], "expected an IP address"),
    (["view", "{nc}", "--port", "70000"], "--port '70000': expected a TCP port in 1..65535"),
    (["record", "{nc}", "{tmp}/r.rrd", "--serve", "--host", ""], "--host '': expected an IP address"),
    (["run", "--rerun", "rerun+http://127.0.0.1:1/proxy"], "no viewer answers at 127.0.0.1:1"),
    (["run", "--rerun", "127.0.0.1:9876"], "expected a viewer's address"),
])
def test_a_server_or_viewer_address_that_cannot_work_is_refused_at_once(converged, tmp_path, argv, words):
    """Item 16: these hung (a name to look up, a viewer not there) or claimed a port or an
    address they did not serve; each is now refused before anything starts, within seconds,
    and no overlay page is left in the temporary folder."""
    import glob

    before = set(glob.glob(os.path.join(tempfile.gettempdir(), "taichi-lube-overlay.*")))
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "taichi_lube.cli",
                        *[a.format(nc=converged / "results.nc", tmp=tmp_path) for a in argv]],
                       env=ENV, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    assert words in p.stderr, p.stderr
    assert time.perf_counter() - t0 < 30
    assert not os.path.exists(tmp_path / "r.rrd")
    assert set(glob.glob(os.path.join(tempfile.gettempdir(), "taichi-lube-overlay.*"))) <= before


def test_an_unconverged_result_is_marked_in_every_view(capsys, unconverged, tmp_path, monkeypatch):
    """Item 17: the report's figures, the page and the recording of a run that did not converge
    say so, and the commands warn in one line; a converged one carries no mark."""
    from viz import report as rep

    out = tmp_path / "set"
    unconverged.write(str(out))
    nc = out / "results.nc"
    titles = []
    save = rep.save
    monkeypatch.setattr(rep, "save", lambda fig, path, **kw: (save(fig, path, **kw), titles.append(
        fig._suptitle.get_text() if fig._suptitle else ""))[0])
    rc, _, err = cli(capsys, "report", nc, "--out", tmp_path / "figs")
    assert rc == 0
    one_line_error(err, "warning", "NOT CONVERGED", "not periodic")
    assert titles and all(t.startswith("NOT CONVERGED: not periodic") for t in titles), titles
    rc, _, _ = cli(capsys, "view", nc, "--html", tmp_path / "v.html")
    assert rc == 0 and 'id="tl-warning"' in (tmp_path / "v.html").read_text()
    rc, _, _ = cli(capsys, "record", nc, tmp_path / "r.rrd")
    assert rc == 0
    from rerun.chunk import RrdReader

    texts = {}
    for ch in RrdReader(str(tmp_path / "r.rrd")).stream().collect().stream():
        b = ch.to_record_batch()
        for col in b.schema.names:
            if col.endswith(":text"):
                v = b.column(col).to_pylist()[0]
                texts[str(ch.entity_path)] = str(v[0] if isinstance(v, list) else v)
    assert texts.get("/warning", "").startswith("NOT CONVERGED: not periodic"), texts.keys()
    assert texts["/summary"].startswith("**NOT CONVERGED")         # the summary table's first line, in bold


def test_a_converged_result_carries_no_mark(capsys, converged, tmp_path):
    rc, _, err = cli(capsys, "view", converged / "results.nc", "--html", tmp_path / "v.html")
    assert rc == 0 and "warning" not in err
    assert "tl-warning" not in (tmp_path / "v.html").read_text()


def test_the_memory_estimate_counts_the_fe_model_s_layers_and_extension(capsys):
    """Item 15: a wall of 1000 layers or a barrel modelled 1 km beyond the skirt passed the
    estimate (0.82 GB) and ran out of memory a minute later; refused now, naming the cause."""
    for setting, word in (("compliance.layers=1000", "compliance.layers=1000"),
                          ('compliance.liner_extension="1e6 mm"', "liner_extension=1e+06 mm")):
        rc, _, err = cli(capsys, "check", "--set", setting)
        assert rc == 2
        one_line_error(err, "more than the", word)
    rc, _, _ = cli(capsys, "check", "--set", "compliance.layers=2")
    assert rc == 0


@pytest.mark.parametrize("kind", ["npz", "mtx"])
def test_an_imported_matrix_declaring_a_huge_shape_is_refused_before_loading(capsys, tmp_path, kind):
    """Item 15: a 40000^2 .npz in a few kB (its header says so; loading it would need 12.8 GB)
    and an .mtx declaring 200000^2 are refused from their headers, in seconds."""
    import zipfile

    nodes = tmp_path / "nodes.csv"
    nodes.write_text("theta_rad,y_m\n0,0\n")
    if kind == "npz":
        path = tmp_path / "bomb.npz"
        with zipfile.ZipFile(path, "w") as z:
            with z.open("C.npy", "w") as f:
                np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False,
                                                         "shape": (40000, 40000)})
                f.write(b"\0" * 64)
            for name in ("theta.npy", "y.npy"):
                with z.open(name, "w") as f:
                    np.lib.format.write_array(f, np.zeros(40000))
        shape = "40000 x 40000"
    else:
        path = tmp_path / "big.mtx"
        path.write_text("%%MatrixMarket matrix coordinate real general\n200000 200000 1\n1 1 1.0\n")
        shape = "200000 x 200000"
    t0 = time.perf_counter()
    rc, _, err = cli(capsys, "check", "--set", f'compliance.skirt="{path}"', "--set", f'compliance.skirt_nodes="{nodes}"')
    assert rc == 2
    one_line_error(err, "compliance.skirt", shape, "over the 20000 rows")
    assert time.perf_counter() - t0 < 30


def test_a_damaged_npz_is_a_one_line_error_not_an_internal_one(capsys, tmp_path):
    """Item 19: a corrupt .npz was "internal error: BadZipFile" (exit 3)."""
    path = tmp_path / "bad.npz"
    path.write_bytes(b"PK\x03\x04 this is not a zip archive")
    rc, _, err = cli(capsys, "check", "--set", f'compliance.skirt="{path}"')
    assert rc == 2
    one_line_error(err, "compliance.skirt", "not a readable .npz")


def test_a_run_refused_before_it_writes_leaves_no_empty_output_folder(capsys, tmp_path):
    """Item 15: the refused run left the --out folder it had made, empty."""
    out = tmp_path / "new"
    rc, _, err = cli(capsys, "run", "--set", "compliance.layers=1000", "--out", out, "--quiet")
    assert rc == 2
    one_line_error(err, "compliance.layers=1000")
    assert not out.exists()
    kept = tmp_path / "kept"
    kept.mkdir()
    rc, _, _ = cli(capsys, "run", "--set", "compliance.layers=1000", "--out", kept, "--quiet")
    assert rc == 2 and kept.is_dir()              # a folder the user made stays


@pytest.mark.parametrize("body, words", [
    ("\ufeff[operating]\nrpm = 1200\n", None),                              # a BOM: read as the case
    ("a = " + "[" * 2000 + "]" * 2000 + "\n", "nested too deeply"),
])
def test_case_files_with_a_bom_or_absurd_nesting(capsys, tmp_path, body, words):
    """Item 19: a UTF-8 BOM failed at line 1; a deeply nested file said "maximum recursion
    depth" without naming the file."""
    f = tmp_path / "case.toml"
    f.write_text(open(os.path.join(ROOT, "taichi_lube", "cases", "f8l413.toml")).read() if words is None else body,
                 encoding="utf-8")
    if words is None:
        f.write_bytes(b"\xef\xbb\xbf" + f.read_bytes())
    rc, out, err = cli(capsys, "check", f)
    if words is None:
        assert rc == 0, err
    else:
        assert rc == 2
        one_line_error(err, str(f), words)


def test_an_empty_out_is_refused(capsys, tmp_path):
    rc, _, err = cli(capsys, "run", *QUICK, "--out", "", "--quiet")
    assert rc == 2
    one_line_error(err, "--out ''")


def test_a_sweep_runs_one_case_once_and_no_more_workers_than_cases(tmp_path):
    """Item 19: [1000, 1000, "1000 rpm"] ran one case three times, and --workers 6 on one case
    started six workers; a seed that is not a whole number was an internal TypeError."""
    from taichi_lube.sweep import SweepError, load_sweep

    fixed = ('"numerics.crank_step" = [4]\n"numerics.grid_theta" = [19]\n"numerics.grid_axial" = [11]\n'
             '"numerics.elastic" = [false]\n"numerics.periodic_tol" = [0.05]\n')
    sw = tmp_path / "s.toml"
    sw.write_text('[sweep]\n' + fixed + '"operating.rpm" = [1000, 1000, "1000 rpm"]\n')
    s = load_sweep(sw)
    assert len(s.cases) == 1 and len(s.names) == 1
    bad = tmp_path / "b.toml"
    bad.write_text('[design]\nsamples = 2\nseed = "abc"\n"operating.rpm" = [800, 1200]\n')
    with pytest.raises(SweepError, match="seed = 'abc'"):
        load_sweep(bad)
    p = subprocess.run([sys.executable, "-c", "import sys\nfrom taichi_lube import sweep\nseen = []\n"
                        "real = sweep._client\nsweep._client = lambda d, w: (seen.append(w), real(d, w))[1]\n"
                        "r = sweep.run_sweep(sweep.load_sweep(sys.argv[1]), sys.argv[2], workers=6, progress=False)\n"
                        "print(seen, r['ran'])", str(sw), str(tmp_path / "out")],
                       env=ENV, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split("\n")[-2] == "[1] 1"


@pytest.mark.parametrize("make, words", [
    (lambda d: ["--set", 'skirt.relief_start="0 deg"', "--set", 'skirt.relief_end="180 deg"'], "film nodes"),
    (lambda d: ["--set", 'skirt.profile=["1e300 um"]'], "beyond the 1 mm"),
    (lambda d: ["--set", f'operating.gas_pressure="{d}/gas.csv"'], "above the 100 MPa"),
    (lambda d: ["--set", f'thermal.skirt_temperature_table="{d}/t.csv"'], "below absolute zero"),
])
def test_impossible_geometry_and_tables_are_refused_by_check(capsys, tmp_path, make, words):
    """Item 13: a relief covering the skirt (no film, yet p_h,max 10.7 MPa), a profile drop of
    1e300 um, a gas trace at 1e300 MPa and a temperature table at -500 degC passed check."""
    deg = np.arange(0, 720, 5)
    (tmp_path / "gas.csv").write_text("crank_deg,pressure_MPa\n" + "".join(f"{d},{1e300 if d == 360 else 0.1}\n"
                                                                           for d in deg))
    (tmp_path / "t.csv").write_text("height_mm,temperature_degC\n0,150\n70,-500\n")
    rc, _, err = cli(capsys, "check", *make(tmp_path))
    assert rc == 2
    one_line_error(err, words)


def test_a_film_tolerance_below_round_off_is_refused_with_the_reason(capsys):
    """Item 19: reynolds_tol = 1e-15 failed in the run, blaming "h, U and the edges"."""
    rc, _, err = cli(capsys, "check", "--set", "numerics.reynolds_tol=1e-15")
    assert rc == 2
    one_line_error(err, "numerics.reynolds_tol=1e-15", "round-off floor", "37x21")
    rc, _, _ = cli(capsys, "check", "--set", "numerics.reynolds_tol=1e-9")
    assert rc == 0


@pytest.mark.parametrize("kind", ["complex", "text", "collinear"])
def test_an_imported_matrix_that_is_not_a_real_compliance_names_its_key(capsys, tmp_path, kind):
    """Items 13 and 19: a complex compliance lost its imaginary part silently; a string-valued C
    named no key; collinear nodes dumped Qhull's output."""
    th, y = _coarse_nodes()
    C = _spd(th, y)
    if kind == "complex":
        C = C + 1j * 1e-12
    elif kind == "text":
        C = np.array([["a"] * 3] * 3)
        th, y = th[:3], y[:3]
    else:
        y = np.zeros_like(y)                         # every node on one line
    path = tmp_path / "C.npz"
    np.savez(path, C=C, theta=th, y=y)
    rc, _, err = cli(capsys, "check", "--set", f'compliance.skirt="{path}"')
    assert rc == 2
    words = {"complex": "complex entries", "text": "numeric arrays", "collinear": "span no area"}[kind]
    one_line_error(err, "compliance.skirt", words)


def test_a_library_warning_is_one_line_without_its_source(capsys):
    """Item 19: RuntimeWarnings reached stderr with the source line that raised them."""
    import warnings

    from taichi_lube.cli import _warnings_shown_as

    show = _warnings_shown_as(warnings.showwarning)
    show(RuntimeWarning("invalid value encountered in divide\n  x = a / b"), RuntimeWarning, "/x/y/solver.py", 12)
    err = capsys.readouterr().err
    assert err == "taichi-lube: warning: RuntimeWarning: invalid value encountered in divide (solver.py:12)\n"


@pytest.mark.parametrize("argv, words", [
    (["check", "--set", "skirt.clearance=30"], 'write the unit, e.g. "30 um"'),
    (["check", "--set", "skirt.clearance=30", "um"], "needs quotes around the whole setting"),
    (["view", "{tmp}"], "is a folder; expected its results.nc"),
    (["report", "{nc}", "--out", "{tmp}/file.txt"], "exists and is not a folder"),
])
def test_a_new_user_s_slips_get_the_message_that_helps(capsys, converged, tmp_path, argv, words):
    """What a first user tried (a fresh-eyed trial of the README): each is one line that says
    what to do, not a wrong or raw message."""
    (tmp_path / "file.txt").write_text("x")
    rc, _, err = cli(capsys, *[a.format(tmp=tmp_path, nc=converged / "results.nc") for a in argv])
    assert rc == 2
    one_line_error(err, words)


def test_no_progress_bar_where_nobody_watches():
    """The README promises the build's bar only on a terminal (a Python caller's log got empty bars)."""
    from taichi_lube.solid.deformation import _progress_bar

    assert not sys.stderr.isatty()
    assert _progress_bar("compliance", True) is None
    seen = []
    assert _progress_bar("compliance", lambda d, t: seen.append(d)) is not None       # a callback still is


@pytest.mark.parametrize("argv, words", [
    (["--set", "compliance.layers=x"], "compliance.layers='x': expected a whole number"),
    (["--set", "numerics.grid_axial"], "expected dotted.key=value"),
    (["--grids", "37x21,73"], "--grids='37x21,73': expected NTxNY"),
])
def test_the_grid_examples_refuse_a_bad_option_before_any_work(capsys, argv, words):
    """``--set`` in the examples is parsed and checked as ``taichi-lube run --set`` is (a number
    is a number: ``compliance.layers=2`` once reached the case as the string '2')."""
    from examples import edge_compliance, film_error, grid_study

    for script in (edge_compliance.main, film_error.main, grid_study.main):
        with pytest.raises(SystemExit) as stop:
            script(argv)
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert words in err, err

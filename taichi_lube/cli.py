"""Command line: ``taichi-lube``. Thin over the Python API (``load_config``, ``simulate``);
errors are one line on stderr with a non-zero exit, never a traceback."""

from __future__ import annotations

import argparse
import os
import re
import sys
import time


def _grid(text: str):
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m or int(m.group(1)) < 3 or int(m.group(2)) < 3:
        raise argparse.ArgumentTypeError(f"--grid {text!r}: expected two node counts NxM, both at least 3, e.g. 37x21")
    return int(m.group(1)), int(m.group(2))


def _setting(text: str):
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"--set {text!r}: expected dotted.key=value, e.g. skirt.clearance=30um")
    key, value = text.split("=", 1)
    return key.strip(), _parse_value(value.strip())


def _parse_value(value: str):
    """A TOML value if it parses as one (30, 1e-6, true, "30 um", [..]), else the bare string."""
    from .config import tomllib

    try:
        return tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return value


def _positive_int(flag):
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: expected a whole number >= 1") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: expected a whole number >= 1")
        return v
    return parse


def _finite(flag, lo=None, hi=None, positive=False):
    def parse(text):
        import math

        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: expected a number") from None
        ok = math.isfinite(v) and (not positive or v > 0) and (lo is None or v >= lo) and (hi is None or v < hi)
        if not ok:
            rng = "> 0" if positive else f"in [{lo:g}, {hi:g})"
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: expected a finite number {rng}")
        return v
    return parse


def _case_args(p):
    """The options that change a case (run and check take the same)."""
    p.add_argument("case", nargs="?", default=None, help="case TOML (default: the embedded F8L413 case)")
    p.add_argument("--rpm", type=float, default=None, help="engine speed [rpm] (operating.rpm)")
    p.add_argument("--amplitude", default=None, help="waviness amplitude with its unit, e.g. 12um "
                   "(surface.waviness_amplitude)")
    p.add_argument("--grid", type=_grid, default=None, metavar="NTxNY",
                   help="film grid, e.g. 73x41 (numerics.grid_theta x grid_axial)")
    p.add_argument("--set", dest="settings", type=_setting, action="append", default=[],
                   metavar="KEY=VALUE", help="override any case key, e.g. --set skirt.clearance=30um (repeatable); "
                   "a relative path is read from the current folder")


def _runtime_args(p):
    p.add_argument("--arch", default=None, help="Taichi backend: cpu (default), cuda, vulkan, metal, gpu")
    p.add_argument("--threads", type=int, default=None, help="CPU threads for the kernels")


def _host(flag):
    """An address to serve on: an IP literal, ``localhost`` or this machine's name (a name that
    needs a DNS lookup could hang, and binds nowhere useful)."""
    def parse(text):
        import ipaddress
        import socket

        t = str(text).strip()
        try:
            return str(ipaddress.ip_address(t))
        except ValueError:
            if t.lower() in ("localhost", socket.gethostname().lower()):
                return t
        raise argparse.ArgumentTypeError(f"{flag} {text!r}: expected an IP address (127.0.0.1 for this machine only, "
                                         "0.0.0.0 for every interface), localhost or this machine's name")
    return parse


def _port(text):
    try:
        v = int(text)
    except ValueError:
        v = -1
    if not 1 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"--port {text!r}: expected a TCP port in 1..65535")
    return v


def _rerun_address(text):
    """``--rerun``'s viewer address: ``rerun+http://HOST:PORT/proxy``, checked by a connection
    attempt before any computing (a viewer that is not there made the run hang)."""
    import socket
    from urllib.parse import urlparse

    if text == "spawn":                 # the flag alone (argparse passes its const through here)
        return text
    u = urlparse(text)
    if u.scheme not in ("rerun+http", "rerun+https", "rerun") or not u.hostname or u.port is None:
        raise argparse.ArgumentTypeError(f"--rerun {text!r}: expected a viewer's address, e.g. "
                                         "rerun+http://127.0.0.1:9876/proxy, or no value to spawn a viewer")
    try:
        socket.create_connection((u.hostname, u.port), timeout=5).close()
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"--rerun {text!r}: no viewer answers at {u.hostname}:{u.port} "
                                         f"({exc.strerror or exc}); start one with 'rerun', or give --rerun "
                                         "alone to spawn it") from None
    return text


def _parser():
    from . import __version__

    p = argparse.ArgumentParser(prog="taichi-lube", description=__doc__)
    p.add_argument("--version", action="version", version=f"taichi-lube {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate the engine cycle until periodic and write the results")
    _case_args(run)
    run.add_argument("--out", default=None, help="output folder (default: output.dir, ./taichi-lube-out)")
    run.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    run.add_argument("--rrd", default=None, metavar="FILE.rrd", help="also write a Rerun recording of the last cycle")
    run.add_argument("--spawn", action="store_true", help="open the recording in the Rerun viewer, if installed")
    run.add_argument("--rerun", nargs="?", const="spawn", default=None, metavar="ADDRESS", type=_rerun_address,
                     help="stream every step to Rerun while computing: a viewer's gRPC address "
                          "(rerun+http://127.0.0.1:9876/proxy), or none to spawn a viewer")
    _runtime_args(run)
    rec = sub.add_parser("record", help="a Rerun recording (.rrd) of a saved result")
    rec.add_argument("results", help="results.nc of a run")
    rec.add_argument("rrd", help="recording to write (.rrd)")
    rec.add_argument("--exaggeration", type=_finite("--exaggeration", positive=True), default=200.0,
                     help="scale of the drawn piston motion (200)")
    rec.add_argument("--spawn", action="store_true", help="open it in the Rerun viewer, if installed")
    rec.add_argument("--serve", action="store_true", help="then serve Rerun's web viewer with it (Ctrl-C to stop)")
    rec.add_argument("--host", default="127.0.0.1", type=_host("--host"), help="address the web viewer serves on with --serve "
                     "(default 127.0.0.1, this machine only)")
    view = sub.add_parser("view", help="the cycle in a browser (Meshcat): serve it, or write a static page")
    view.add_argument("results", help="results.nc of a run")
    view.add_argument("--html", default=None, metavar="FILE.html", help="write a self-contained page and exit")
    view.add_argument("--exaggeration", type=_finite("--exaggeration", positive=True), default=200.0,
                      help="scale of the drawn piston motion (200)")
    view.add_argument("--frames", type=_positive_int("--frames"), default=72, help="animation frames over the cycle (72)")
    view.add_argument("--host", default="127.0.0.1", type=_host("--host"),
                      help="address to serve on (default 127.0.0.1, this machine only; 0.0.0.0 exposes the "
                           "results to the network)")
    view.add_argument("--port", type=_port, default=None, help="web port (default: 7000 or the next free)")
    rep = sub.add_parser("report", help="PNG figures of a saved result")
    rep.add_argument("results", help="results.nc of a run")
    rep.add_argument("--out", required=True, help="folder for the figures")
    rep.add_argument("--angles", type=_finite("--angles", 0.0, 720.0), nargs="+", default=[360.0, 395.0, 450.0],
                     help="crank angles [deg] of the pressure maps (360 395 450)")
    cmp = sub.add_parser("compare", help="two or more saved results side by side in one report (PNG figures)")
    cmp.add_argument("results", nargs="+", help="results.nc of two or more runs")
    cmp.add_argument("--out", required=True, help="folder for the figures")
    cmp.add_argument("--labels", nargs="+", default=None, help="one label per result (default: their folders' names)")
    cmp.add_argument("--angles", type=_finite("--angles", 0.0, 720.0), nargs="+", default=[360.0, 395.0, 450.0],
                     help="crank angles [deg] of the pressure maps (360 395 450)")
    exp = sub.add_parser("export", help="the cycle's fields as a ParaView time series (XDMF + HDF5)")
    exp.add_argument("results", help="results.nc of a run (with its fields)")
    exp.add_argument("--out", required=True, help="the .xdmf file to write (its .h5 beside it)")
    chk = sub.add_parser("check", help="validate a case file and exit")
    _case_args(chk)
    tri = sub.add_parser("tribometer", help="friction coefficients from a variable-incidence tribometer run")
    tri.add_argument("data", help="CSV with columns t,x [s, m] or dx,dt [m, s]")
    tri.add_argument("--angle", type=float, required=True, help="breakaway angle of the plate [deg]")
    tri.add_argument("--angle-std", type=float, default=0.5, help="uncertainty of the angle reading [deg] (0.5)")
    tri.add_argument("--json", action="store_true", help="print a JSON object")
    demo = sub.add_parser("demo", help="the film-solver demo: a JFO journal bearing, both backends")
    demo.add_argument("--grid", type=_grid, default=(128, 33), help="film grid NXxNY (default 128x33)")
    demo.add_argument("--quiet", action="store_true", help="print only the result table")
    _runtime_args(demo)
    sw = sub.add_parser("sweep", help="run a design study on Dask (resumable)")
    sw.add_argument("sweep", help="sweep TOML (base case, [sweep] lists, [design] ranges)")
    sw.add_argument("--out", required=True, help="study folder: cases/, summary.csv, summary.nc, failed.json")
    sw.add_argument("--dask", default="local", help="'local' (a LocalCluster on this machine) or a scheduler address")
    sw.add_argument("--workers", type=_positive_int("--workers"), default=None,
                    help="local workers (default: one per core)")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    swr = sub.add_parser("sweep-report", help="PNG figures of chosen metrics against the swept parameters")
    swr.add_argument("dir", help="study folder of `taichi-lube sweep`")
    swr.add_argument("--metrics", nargs="+", default=None, help="summary.json keys (default h_min_um E_f_J ...)")
    return p


def _overrides(args):
    out = {}
    if args.rpm is not None:
        out["operating.rpm"] = args.rpm
    if args.amplitude is not None:
        out["surface.waviness_amplitude"] = args.amplitude
    if args.grid is not None:
        out["numerics.grid_theta"], out["numerics.grid_axial"] = args.grid
    for key, value in args.settings:
        out[key] = value
    return out


def _progress(quiet):
    if quiet or not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    bar = {"b": None}

    def update(cycle, n, total):
        if bar["b"] is None or bar["b"].desc != f"cycle {cycle}":
            if bar["b"] is not None:
                bar["b"].close()
            bar["b"] = tqdm(total=total, desc=f"cycle {cycle}", unit="step", leave=False)
        bar["b"].update(1)

    return update, lambda: bar["b"] and bar["b"].close()


def _pair(v):
    return "-" if not v else f"{v[0]:.2f} .. {v[1]:.2f}"


def _table(summary):
    rows = [("converged", summary["converged"]), ("cycles", summary["cycles"]),
            ("h_min [um]", f"{summary.get('h_min_um', float('nan')):.3f} at {summary.get('h_min_crank_deg', float('nan')):g} deg"),
            ("e_t range [um]", _pair(summary.get("e_t_range_um"))),
            ("e_b range [um]", _pair(summary.get("e_b_range_um"))),
            ("p_h max [MPa]", f"{summary.get('p_h_max_MPa', float('nan')):.3f}"),
            ("F_h max [N]", f"{summary.get('F_h_max_N', float('nan')):.1f}"),
            ("E_h [J]", f"{summary.get('E_h_J', float('nan')):.4g}"),
            ("contact [deg]", summary.get("contact_ranges_deg") or "none"),
            ("P_c max [MPa]", f"{summary.get('p_c_max_MPa', float('nan')):.3f}"),
            ("E_c [J], E_c/E_f", f"{summary.get('E_c_J', float('nan')):.4g}, "
                                 f"{100 * summary.get('E_c_over_E_f', float('nan')):.1f}%"),
            ("full film, mean/least", f"{100 * summary['wetted_mean']:.0f}%, {100 * summary['wetted_min']:.0f}%"
                                      if "wetted_mean" in summary else "n/a"),
            ("slap, largest [mJ]", _slap_line(summary)),
            ("Reynolds solves/step", f"{summary.get('solves_per_step', float('nan')):.2f}"),
            ("skirt", f"elastic, max opening {summary.get('d_max_um', float('nan')):.2f} um"
                      if summary.get("elastic") else "rigid")]
    return "\n".join(f"  {k:22s} {v}" for k, v in rows)


def _slap_line(summary):
    """The largest impact of the summary's ``slap``: energy, crank angle, side, pin speed."""
    events = summary.get("slap")
    if not events:
        return "none"
    ev = max(events, key=lambda e: e["E_kin_J"])
    return (f"{ev['E_kin_J'] * 1e3:.3g} at {ev['impact_crank_deg']:g} deg, to {ev['to']}, "
            f"{ev['v_impact_m_s'] * 1e3:.2f} mm/s")


def _new_output(path, flag, *inputs):
    """Refuse an output file that is one of the ``inputs`` or a file of a result set (a folder
    with a manifest): writing it would overwrite the result it is made from, or another."""
    from .engine.results import MANIFEST, RESULT_FILES

    real = os.path.realpath(path)
    for src in inputs:
        if src is not None and real == os.path.realpath(src):
            raise ValueError(f"{flag} {path!r}: is the input {src!r}; name a new file")
    if os.path.basename(real) in RESULT_FILES and os.path.exists(os.path.join(os.path.dirname(real), MANIFEST)):
        raise ValueError(f"{flag} {path!r}: is a file of the result set in {os.path.dirname(path) or '.'!r}; "
                         "name a file outside it")


def _not_a_file(out_dir, flag="--out"):
    """Refuse an output folder that is an existing file."""
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise OSError(f"{flag} {out_dir!r}: exists and is not a folder")


def _writable_folder(out_dir, flag="--out"):
    """Make sure ``out_dir`` is (or can be made) a folder this process can write into, before any
    computing: an existing file or a read-only folder is refused now, not after the run."""
    import tempfile

    _not_a_file(out_dir, flag)
    try:
        os.makedirs(out_dir, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test.", dir=out_dir)
        os.close(fd)
        os.remove(probe)
    except OSError as exc:
        raise OSError(f"{flag} {out_dir!r}: cannot write there ({exc.strerror or exc})") from None


def _check(args):
    """Validate as ``run`` does before its first step: the keys (``load_config``), the memory
    estimate (which ``Simulation`` repeats) and the imported compliance matrices."""
    from . import load_config, preflight

    case = load_config(args.case, **_overrides(args))
    est = preflight.check(case)
    from .engine.gas import GasPressure
    from .film.skirt import SkirtGrid

    GasPressure.from_case(case)         # the gas trace, as run builds it: its model's failures too
    grid = SkirtGrid.from_case(case)    # the skirt's geometry and its tables, as run reads them
    from .film.viscosity import film_viscosity

    film_viscosity(case, grid)          # the oil's viscosity over it (a temperature table below Vogel's c)
    if case.numerics.elastic:
        from .solid.deformation import imported

        for part in ("skirt", "liner"):
            imported(case, grid, part)
    print(f"{args.case or case.source}: ok ({case.operating.rpm:g} rpm, clearance {case.skirt.clearance * 1e6:g} um, "
          f"waviness {case.surface.waviness_amplitude * 1e6:g} um, {case.numerics.cavitation} cavitation, "
          f"grid {case.numerics.grid_theta}x{case.numerics.grid_axial}; "
          f"needs {est.describe()})")
    import numpy as np

    from . import geometry

    for name, edge, value in geometry.edges_between_nodes(geometry.dry_regions(case, mirrors=False), np.degrees(grid.theta),
                                                          grid.y, grid.full):
        print(f"note: {name}: its {edge} at {value} falls between two nodes of the grid, so the film's p = 0 "
              "sits up to half a cell from it (an error of first order in the grid; on a node it is second "
              "order): a grid with a node there converges faster", file=sys.stderr)
    return 0


def _run(args):
    from . import load_config

    case = load_config(args.case, **_overrides(args))       # Simulation checks the memory estimate
    if args.out == "":
        raise ValueError("--out '': expected a folder name (leave --out out for output.dir)")
    out_dir = args.out or case.output.dir
    made = not os.path.exists(out_dir)
    _writable_folder(out_dir)
    try:
        if args.rrd:
            _new_output(args.rrd, "--rrd", args.case)
        return _run_into(args, case, out_dir)
    except BaseException:
        if made and os.path.isdir(out_dir) and not os.listdir(out_dir):
            os.rmdir(out_dir)           # made for this run, which wrote nothing there
        raise


def _run_into(args, case, out_dir):
    from . import simulate

    update, close = _progress(args.quiet)
    t0 = time.perf_counter()
    if args.rerun:
        from .engine.cycle import Simulation
        from viz.rerun_live import LiveStream

        sim = Simulation(case, build_progress=not args.quiet and sys.stderr.isatty())
        live = LiveStream(sim, None if args.rerun == "spawn" else args.rerun)
        result = None
        try:
            result = sim.run(progress=update, observer=live)
        finally:
            live.close(None if result is None else result.summary())
    else:
        result = simulate(case, progress=update, build_progress=not args.quiet and sys.stderr.isatty())
    close()
    paths = result.write(out_dir)
    if paths["kept"]:
        print(f"taichi-lube: this run did not converge; the converged result in {paths['kept']}/ is kept, this "
              f"run's is in {paths['dir']}/", file=sys.stderr)
    out_dir = paths["dir"]
    summary = result.summary()
    if args.rrd:
        from viz.rerun_rec import record

        record(paths["results.nc"], args.rrd, spawn=args.spawn)
    if not args.quiet:
        print(f"taichi-lube: {case.source} at {case.operating.rpm:g} rpm, "
              f"{time.perf_counter() - t0:.1f} s, results in {os.path.join(out_dir, '')}")
        print(_table(summary))
    if result.failed or not result.converged:
        print(f"taichi-lube: error: {result.message} (what was computed is in {paths['results.nc']})",
              file=sys.stderr)
        return 1
    return 0


def _view(args):
    from viz import meshcat_view

    if args.html:
        _new_output(args.html, "--html", args.results)
        n = meshcat_view.write_html(args.results, args.html, exaggeration=args.exaggeration, max_frames=args.frames)
        print(f"{args.html}: {n} frames")
        return 0
    import contextlib
    import io

    _warn_if_exposed(args.host, "these results")
    with contextlib.redirect_stdout(io.StringIO()):
        vis, url = meshcat_view.serve(args.results, host=args.host, port=args.port, exaggeration=args.exaggeration,
                                      max_frames=args.frames)
    _serve_until_stopped(lambda: True, lambda: meshcat_view._stop(vis),
                         f"taichi-lube: serving the cycle at {url} (Ctrl-C to stop)")
    return 0


def _warn_if_exposed(host, what):
    if host not in ("127.0.0.1", "localhost", "::1"):
        print(f"taichi-lube: warning: serving on {host}: anyone who can reach this machine there can read {what}",
              file=sys.stderr)


def _serve_until_stopped(alive, stop, banner):
    """Print ``banner``, then wait until Ctrl-C, SIGTERM or ``alive()`` turns false; then
    ``stop()``. The handlers are installed before the banner, so a Ctrl-C sent as soon as it
    shows is never lost (a process started with SIGINT ignored would otherwise serve on)."""
    import contextlib
    import signal

    def _interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _interrupt)      # a service manager's stop is a clean stop too
    # a process started in the background by a shell inherits SIGINT ignored, and Python then
    # leaves it so: Ctrl-C (or kill -INT) must stop the viewer however it was started
    signal.signal(signal.SIGINT, _interrupt)
    try:
        with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C or SIGTERM ends the serving
            print(banner, flush=True)
            while alive():
                time.sleep(0.5)
    finally:
        stop()


def _warnings_shown_as(shown):
    """The case's warnings as one line each; others as Python shows them."""
    from .config import CaseWarning
    from .errors import ResultWarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, (CaseWarning, ResultWarning)):
            print(f"taichi-lube: warning: {message}", file=sys.stderr)
        elif issubclass(category, (DeprecationWarning, PendingDeprecationWarning)):
            shown(message, category, filename, lineno, file, line)      # for developers; hidden by default
        else:
            # a library's warning, as one line, without the source line it came from
            first = str(message).strip().splitlines()[0] if str(message).strip() else ""
            print(f"taichi-lube: warning: {category.__name__}: {first} ({os.path.basename(filename)}:{lineno})",
                  file=sys.stderr)
    return show


def _tribometer(args):
    import json

    from .tribometer import read_csv

    r = read_csv(args.data, args.angle, args.angle_std)
    if args.json:
        print(json.dumps(r.as_dict()))
    else:
        print(f"mu_s = {r.mu_s:.4f} +/- {r.mu_s_std:.4f}   (tan of {args.angle:g} deg)")
        print(f"mu_d = {r.mu_d:.4f} +/- {r.mu_d_std:.4f}   (a = {r.acceleration:.4f} +/- "
              f"{r.acceleration_std:.4f} m/s^2 from {r.samples} samples)")
    return 0


def _record(args):
    from viz.rerun_rec import record, serve_web

    _new_output(args.rrd, "rrd", args.results)
    print(record(args.results, args.rrd, exaggeration=args.exaggeration, spawn=args.spawn))
    if args.serve:
        _warn_if_exposed(args.host, "this recording")
        proc, url = serve_web(args.rrd, host=args.host)
        _serve_until_stopped(lambda: proc.poll() is None, lambda: (proc.terminate(), proc.wait(10)),
                             f"taichi-lube: serving the recording at {url} (Ctrl-C to stop)")
    return 0


def _report(args):
    from viz.report import report

    _not_a_file(args.out)               # made by report itself, once the result is read and checked
    for path in report(args.results, args.out, angles=args.angles):
        print(path)
    return 0


def _compare(args):
    from viz.compare import compare

    _not_a_file(args.out)
    for path in compare(args.results, args.out, labels=args.labels, angles=args.angles):
        print(path)
    return 0


def _export(args):
    from viz.export import export

    for out in (args.out, os.path.splitext(args.out)[0] + ".h5"):
        _new_output(out, "--out", args.results)
    for path in export(args.results, args.out):
        print(path)
    return 0


def _sweep(args):
    from .sweep import load_sweep, run_sweep

    sweep = load_sweep(args.sweep, progress=not args.quiet)
    r = run_sweep(sweep, args.out, dask=args.dask, workers=args.workers, progress=not args.quiet)
    print(f"taichi-lube: {r['cases']} cases: {r['ran']} run, {r['skipped']} already done, "
          f"{r['failed']} failed; table in {args.out}/summary.csv")
    for k, err in r["failures"].items():
        print(f"taichi-lube: case {k} failed: {err}", file=sys.stderr)
    return 1 if r["failed"] else 0


def _sweep_report(args):
    from viz.sweep_report import DEFAULT_METRICS, sweep_report

    for path in sweep_report(args.dir, metrics=args.metrics or DEFAULT_METRICS):
        print(path)
    return 0


def _demo(args):
    from . import demo

    if not args.quiet:
        print("Film-solver demo (the engine cycle is `taichi-lube run`).")
    demo.main(*args.grid)
    return 0


COMMANDS = {"run": _run, "check": _check, "tribometer": _tribometer, "record": _record, "view": _view,
            "report": _report, "compare": _compare, "export": _export, "sweep": _sweep, "sweep-report": _sweep_report, "demo": _demo}
"""Each subcommand's function of the parsed arguments, returning the exit status."""


OPTIONAL_MODULES = {"dask": "dist", "distributed": "dist", "matplotlib": "viz", "rerun": "viz", "meshcat": "viz",
                    "meshio": "viz", "sksparse": "fe"}
"""The modules of the optional extras (pyproject.toml), by the extra that installs them: a
command that needs one that is not installed says which extra to install."""


def main(argv=None) -> int:
    import warnings

    args = _parser().parse_args(argv)
    shown = warnings.showwarning
    warnings.showwarning = _warnings_shown_as(shown)
    try:
        from . import runtime

        if getattr(args, "arch", None) is not None or getattr(args, "threads", None) is not None:
            runtime.configure(arch=args.arch, threads=args.threads)
        command = COMMANDS.get(args.command)
        return command(args) if command is not None else 0
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"taichi-lube: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print("taichi-lube: error: out of memory; use a coarser grid (numerics.grid_theta, grid_axial) or "
              "output.fields = false", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - the command line prints one line, never a traceback
        extra = OPTIONAL_MODULES.get((exc.name or "").split(".")[0]) if isinstance(exc, ModuleNotFoundError) else None
        if extra is not None:
            print(f"taichi-lube: error: '{args.command}' needs {exc.name}, from the '{extra}' extra: "
                  f"pip install 'taichi-lube[{extra}]'", file=sys.stderr)
            return 2
        print(f"taichi-lube: internal error: {type(exc).__name__}: {exc} (please report it)", file=sys.stderr)
        return 3
    finally:
        warnings.showwarning = shown


if __name__ == "__main__":
    sys.exit(main())

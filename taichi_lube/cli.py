"""Command line: ``taichi-lube``. Thin over the Python API (``load_config``, ``simulate``);
errors are one line on stderr with a non-zero exit, never a traceback."""

from __future__ import annotations

import argparse
import re
import sys
import time


def _grid(text: str):
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m or int(m.group(1)) < 3 or int(m.group(2)) < 3:
        raise argparse.ArgumentTypeError(f"--grid {text!r}: expected NXxNY with both at least 3, e.g. 128x33")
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


def _runtime_args(p):
    p.add_argument("--arch", default=None, help="Taichi backend: cpu (default), cuda, vulkan, metal, gpu")
    p.add_argument("--threads", type=int, default=None, help="CPU threads for the kernels")


def _parser():
    p = argparse.ArgumentParser(prog="taichi-lube", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate the engine cycle until periodic and write the results")
    run.add_argument("case", nargs="?", default=None, help="case TOML (default: the embedded F8L413 case)")
    run.add_argument("--rpm", type=float, default=None, help="engine speed [rpm] (operating.rpm)")
    run.add_argument("--amplitude", default=None, help="waviness amplitude, e.g. 12um (surface.waviness_amplitude)")
    run.add_argument("--set", dest="settings", type=_setting, action="append", default=[],
                     metavar="KEY=VALUE", help="override any dotted key, e.g. --set numerics.crank_step=2")
    run.add_argument("--out", default=None, help="output folder (default: output.dir, ./taichi-lube-out)")
    run.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    run.add_argument("--rrd", default=None, metavar="FILE.rrd", help="also write a Rerun recording of the last cycle")
    run.add_argument("--spawn", action="store_true", help="open the recording in the Rerun viewer, if installed")
    _runtime_args(run)
    rec = sub.add_parser("record", help="a Rerun recording (.rrd) of a saved result")
    rec.add_argument("results", help="results.nc of a run")
    rec.add_argument("rrd", help="recording to write (.rrd)")
    rec.add_argument("--exaggeration", type=float, default=200.0, help="scale of the drawn piston motion (200)")
    rec.add_argument("--spawn", action="store_true", help="open it in the Rerun viewer, if installed")
    view = sub.add_parser("view", help="the cycle in a browser (Meshcat): serve it, or write a static page")
    view.add_argument("results", help="results.nc of a run")
    view.add_argument("--html", default=None, metavar="FILE.html", help="write a self-contained page and exit")
    view.add_argument("--exaggeration", type=float, default=200.0, help="scale of the drawn piston motion (200)")
    view.add_argument("--frames", type=int, default=72, help="animation frames over the cycle (72)")
    rep = sub.add_parser("report", help="PNG figures of a saved result")
    rep.add_argument("results", help="results.nc of a run")
    rep.add_argument("--out", required=True, help="folder for the figures")
    rep.add_argument("--angles", type=float, nargs="+", default=[360.0, 395.0, 450.0],
                     help="crank angles [deg] of the pressure maps (360 395 450)")
    chk = sub.add_parser("check", help="validate a case file and exit")
    chk.add_argument("case", help="case TOML")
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
    sw.add_argument("--workers", type=int, default=None, help="local workers (default: one per core)")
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
            ("Reynolds solves/step", f"{summary.get('solves_per_step', float('nan')):.2f}"),
            ("skirt", f"elastic, max opening {summary.get('d_max_um', float('nan')):.2f} um"
                      if summary.get("elastic") else "rigid")]
    return "\n".join(f"  {k:22s} {v}" for k, v in rows)


def _run(args):
    from . import load_config, simulate

    case = load_config(args.case, **_overrides(args))
    out_dir = args.out or case.output.dir
    update, close = _progress(args.quiet)
    t0 = time.perf_counter()
    result = simulate(case, progress=update, build_progress=not args.quiet and sys.stderr.isatty())
    close()
    paths = result.write(out_dir)
    summary = result.summary()
    if args.rrd:
        from viz.rerun_rec import record

        record(paths["results.nc"], args.rrd, spawn=args.spawn)
    if not args.quiet:
        print(f"taichi-lube: {case.source} at {case.operating.rpm:g} rpm, "
              f"{time.perf_counter() - t0:.1f} s, results in {out_dir}/")
        print(_table(summary))
    if result.failed or not result.converged:
        print(f"taichi-lube: error: {result.message} (what was computed is in {paths['results.nc']})",
              file=sys.stderr)
        return 1
    return 0


def _view(args):
    from viz import meshcat_view

    if args.html:
        n = meshcat_view.write_html(args.results, args.html, exaggeration=args.exaggeration, max_frames=args.frames)
        print(f"{args.html}: {n} frames")
        return 0
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        vis, url = meshcat_view.serve(args.results, exaggeration=args.exaggeration, max_frames=args.frames)
    print(f"taichi-lube: serving the cycle at {url} (Ctrl-C to stop)", flush=True)
    import signal

    def _interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _interrupt)      # a service manager's stop is a clean stop too
    # a process started in the background by a shell inherits SIGINT ignored, and Python then
    # leaves it so: Ctrl-C (or kill -INT) must stop the viewer however it was started
    signal.signal(signal.SIGINT, _interrupt)
    try:
        with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C or SIGTERM ends the serving
            while True:
                time.sleep(1.0)
    finally:
        meshcat_view._stop(vis)
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        from . import runtime

        if getattr(args, "arch", None) is not None or getattr(args, "threads", None) is not None:
            runtime.configure(arch=args.arch, threads=args.threads)
        if args.command == "run":
            return _run(args)
        if args.command == "check":
            from . import load_config

            case = load_config(args.case)
            print(f"{args.case}: ok ({case.operating.rpm:g} rpm, clearance "
                  f"{case.skirt.clearance * 1e6:g} um, {case.numerics.cavitation} cavitation)")
            return 0
        if args.command == "tribometer":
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
        if args.command == "record":
            from viz.rerun_rec import record

            print(record(args.results, args.rrd, exaggeration=args.exaggeration, spawn=args.spawn))
            return 0
        if args.command == "view":
            return _view(args)
        if args.command == "report":
            from viz.report import report

            for path in report(args.results, args.out, angles=args.angles):
                print(path)
            return 0
        if args.command == "sweep":
            from .sweep import load_sweep, run_sweep

            sweep = load_sweep(args.sweep)
            r = run_sweep(sweep, args.out, dask=args.dask, workers=args.workers, progress=not args.quiet)
            print(f"taichi-lube: {r['cases']} cases: {r['ran']} run, {r['skipped']} already done, "
                  f"{r['failed']} failed; table in {args.out}/summary.csv")
            for k, err in r["failures"].items():
                print(f"taichi-lube: case {k} failed: {err}", file=sys.stderr)
            return 1 if r["failed"] else 0
        if args.command == "sweep-report":
            from viz.sweep_report import DEFAULT_METRICS, sweep_report

            for path in sweep_report(args.dir, metrics=args.metrics or DEFAULT_METRICS):
                print(path)
            return 0
        if args.command == "demo":
            from . import demo

            if not args.quiet:
                print("Film-solver demo (the engine cycle is `taichi-lube run`).")
            demo.main(*args.grid)
            return 0
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"taichi-lube: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

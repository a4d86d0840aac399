"""Design studies: many cycle simulations on Dask (dask.distributed), resumable.

A sweep file (TOML):

    base = "case.toml"              # optional; the embedded default case when absent
    [sweep]                         # full factorial over the lists
    "operating.rpm" = [800, 1200]
    "surface.waviness_amplitude" = ["12 um", "14 um"]
    [design]                        # optional: ranges sampled by Latin hypercube
    samples = 8
    seed = 1
    "skirt.clearance" = ["25 um", "40 um"]     # [low, high], in the key's units

Each case is the base case with one combination of overrides, named by a stable hash of them
(``case_key``). ``run_sweep`` validates every case before anything runs, then submits the
unfinished ones to a Dask cluster: a ``LocalCluster`` sized to the machine, or a running
scheduler's address. Each case writes ``DIR/cases/<key>/`` (results.nc, series.csv,
summary.json, overrides.json) into a temporary folder that is renamed when complete, so a
killed sweep leaves only whole cases: run it again and those are skipped. A case that raises
or does not converge is reported with its error in ``DIR/failed.json`` and retried next time;
it never stops the others. ``DIR/summary.csv`` and ``DIR/summary.nc`` gather a row per
finished case: a column per swept key and per scalar metric of its summary.json.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field

import numpy as np

from .config import FILE_KEYS, ConfigError, _read_toml, default_case_path, load_config
from .engine.results import file_sha256


class SweepError(ValueError):
    """A sweep file that cannot run; the message names the key."""


MAX_CASES = 100_000
"""Most cases a sweep may hold: each is validated before any runs (about a millisecond each),
and a study beyond this is a job for several sweeps."""
PROGRESS_FROM = 200
"""Validation shows a progress bar from this many cases."""


@dataclass(frozen=True)
class Sweep:
    base: str                          # the base case file
    keys: tuple                        # swept dotted keys, in order
    cases: tuple                       # tuple of dicts {dotted key: value as written}
    source: str = ""
    settings: dict = field(default_factory=dict)
    names: tuple = ()                  # case_key of each case, in order


_CODE = None


def code_fingerprint() -> str:
    """The project's version and a hash of its source: a result computed by other code is stale."""
    global _CODE
    if _CODE is None:
        from . import __version__

        root = os.path.dirname(os.path.abspath(__file__))
        h = hashlib.sha256(__version__.encode())
        for folder, _, files in sorted(os.walk(root)):
            for name in sorted(files):
                if name.endswith((".py", ".toml")):
                    p = os.path.join(folder, name)
                    h.update(os.path.relpath(p, root).encode())
                    h.update(file_sha256(p).encode())
        _CODE = f"{__version__}+{h.hexdigest()[:12]}"
    return _CODE


_DIGESTS: dict = {}


def _digest(path):
    """file_sha256, remembered by (path, size, mtime): a sweep's cases share their input files."""
    st = os.stat(path)
    key = (os.path.abspath(path), st.st_size, st.st_mtime_ns)
    if key not in _DIGESTS:
        _DIGESTS[key] = file_sha256(path)
    return _DIGESTS[key]


def case_key(case) -> str:
    """Stable name of a case: a hash of everything it computes from, the validated case (SI), the
    content of every file it reads (gas-pressure CSV, compliance matrices and their nodes, the
    geometry and temperature tables: ``config.FILE_KEYS``) and
    ``code_fingerprint()``. Change any of them and the case runs again."""
    files = {}
    if case.gas_table is not None:
        files["operating.gas_pressure"] = hashlib.sha256(np.ascontiguousarray(case.gas_table).tobytes()).hexdigest()
    for dotted, words in FILE_KEYS.items():
        sec, k = dotted.split(".")
        v = getattr(getattr(case, sec), k)
        if v is not None and v not in words and dotted not in files:
            files[dotted] = _digest(v)
    d = case.as_dict()
    d.pop("source", None)
    payload = json.dumps({"case": d, "files": files, "code": code_fingerprint()}, sort_keys=True, default=repr)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def _latin_hypercube(ranges, n, seed):
    """n samples of the ranges {key: (lo, hi, unit)}: one per stratum of every axis."""
    rng = np.random.default_rng(seed)
    out = [dict() for _ in range(n)]
    for key, (lo, hi, unit) in ranges.items():
        u = (rng.permutation(n) + rng.uniform(size=n)) / n
        for i in range(n):
            v = lo + u[i] * (hi - lo)
            out[i][key] = f"{v:.6g} {unit}" if unit else float(f"{v:.6g}")
    return out


def _is_number(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


def _split_value(key, v):
    """(number, unit) of a range end given as a number or "<number> <unit>"."""
    if isinstance(v, bool):
        raise SweepError(f"[design] {key}: expected numbers or quantities, got {v!r}")
    if isinstance(v, (int, float)):
        return float(v), ""
    parts = v.split() if isinstance(v, str) else []
    if len(parts) == 2 and _is_number(parts[0]):
        return float(parts[0]), parts[1]
    raise SweepError(f"[design] {key}: {v!r} is not a number or '<number> <unit>'")


def load_sweep(path, progress=False) -> Sweep:
    """Read and validate a sweep file: every case is checked by load_config before any runs
    (with ``progress``, a bar from ``PROGRESS_FROM`` cases)."""
    raw = _read_toml(path)
    unknown = set(raw) - {"base", "sweep", "design"}
    if unknown:
        raise SweepError(f"sweep file {str(path)!r}: unknown entry {sorted(unknown)[0]!r}; expected base, [sweep], [design]")
    base = raw.get("base")
    if base is None:
        base = default_case_path()
    elif not os.path.isabs(base):
        base = os.path.join(os.path.dirname(os.path.abspath(path)), base)
    if not os.path.exists(base):
        raise SweepError(f"base={raw.get('base')!r}: no such case file")
    grid = raw.get("sweep", {})
    design = dict(raw.get("design", {}))
    if not isinstance(grid, dict) or not isinstance(design, dict):
        raise SweepError("[sweep] and [design] must be tables")
    for key, values in grid.items():
        if not isinstance(values, list):
            raise SweepError(f"[sweep] {key} = {values!r}: expected a list of values")
        if not values:
            raise SweepError(f"[sweep] {key}: empty list; give at least one value")
    n = design.pop("samples", None)
    seed = design.pop("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f"[design] seed = {seed!r}: expected a whole number >= 0")
    ranges = {}
    for key, v in design.items():
        if key in grid:
            raise SweepError(f"{key}: in both [sweep] and [design]; give it in one")
        if not (isinstance(v, list) and len(v) == 2):
            raise SweepError(f"[design] {key} = {v!r}: expected a range [low, high]")
        (lo, ul), (hi, uh) = _split_value(key, v[0]), _split_value(key, v[1])
        if ul != uh:
            raise SweepError(f"[design] {key} = {v!r}: both ends need the same unit")
        if not lo < hi:
            raise SweepError(f"[design] {key} = {v!r}: empty range; expected low < high")
        ranges[key] = (lo, hi, ul)
    if ranges and not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        raise SweepError(f"[design] samples = {n!r}: expected a whole number >= 1 with ranges")
    keys = tuple(grid) + tuple(ranges)
    if not keys:
        raise SweepError(f"sweep file {str(path)!r}: nothing to vary; add a [sweep] or [design] table")
    count = int(np.prod([len(v) for v in grid.values()], dtype=float)) * (n if ranges else 1)
    if count > MAX_CASES:
        raise SweepError(f"sweep file {str(path)!r}: {count:,} cases ({' x '.join(str(len(v)) for v in grid.values()) or '1'}"
                         f"{f' x {n} samples' if ranges else ''}); at most {MAX_CASES:,}: split the study")
    combos = [dict(zip(grid, vals)) for vals in itertools.product(*grid.values())] if grid else [{}]
    samples = _latin_hypercube(ranges, n, seed) if ranges else [{}]
    cases = tuple({**a, **b} for a in combos for b in samples)
    bar = None
    if progress and len(cases) >= PROGRESS_FROM:
        from tqdm import tqdm

        bar = tqdm(total=len(cases), desc="validating", unit="case", leave=False)
    names, kept = [], []
    try:
        for over in cases:
            try:
                name = case_key(load_config(base, **over))
            except ConfigError as exc:
                raise SweepError(f"case {over}: {exc}") from None
            except OSError as exc:
                raise SweepError(f"case {over}: cannot read an input ({exc})") from None
            if name not in names:       # 1000 and "1000 rpm" are one case, run once
                names.append(name)
                kept.append(over)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return Sweep(base, keys, tuple(kept), source=str(path), settings={"samples": n, "seed": seed}, names=tuple(names))


# --------------------------------------------------------------------------- one case (on a worker)

def run_case(base, overrides, out_dir, key):
    """Simulate one case and write it into ``out_dir/cases/key`` atomically.

    Returns ``{"key", "ok", "error", "summary"}``; never raises for a failed simulation.
    """
    import traceback

    from .engine.cycle import simulate

    final = os.path.join(out_dir, "cases", key)
    tmp = tempfile.mkdtemp(prefix=f".{key}.", dir=os.path.join(out_dir, "cases"))
    try:
        res = simulate(load_config(base, **overrides), build_progress=False)
        res.write(tmp)
        with open(os.path.join(tmp, "overrides.json"), "w") as f:
            json.dump(overrides, f, indent=2)
        s = res.summary()
        if not (res.converged and not res.failed):
            return dict(key=key, ok=False, error=res.message or "not converged", summary=None)
        if os.path.exists(final) and _done(final):      # another run finished it meanwhile
            shutil.rmtree(tmp)
        else:
            if os.path.exists(final):        # a damaged or partial set: this one replaces it
                shutil.rmtree(final)
            os.rename(tmp, final)
        return dict(key=key, ok=True, error="", summary=_metrics(s))
    except Exception as exc:  # noqa: BLE001 - a failed case is reported, never fatal
        return dict(key=key, ok=False, error=f"{type(exc).__name__}: {exc}",
                    summary=None, trace=traceback.format_exc(limit=3))
    finally:
        if os.path.exists(tmp):
            shutil.rmtree(tmp, ignore_errors=True)


def _metrics(summary):
    """The scalar metrics of a summary.json (numbers and booleans)."""
    return {k: v for k, v in summary.items() if isinstance(v, (int, float, bool)) and not isinstance(v, dict)}


# --------------------------------------------------------------------------- the sweep

def _client(dask, workers):
    from dask.distributed import Client, LocalCluster

    if dask in (None, "local"):
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        return Client(cluster), cluster
    return Client(dask), None


def run_sweep(sweep: Sweep, out_dir, dask=None, workers=None, progress=True):
    """Run the unfinished cases of ``sweep`` on Dask; gather the tables. Returns a report dict."""
    from dask.distributed import as_completed

    os.makedirs(os.path.join(out_dir, "cases"), exist_ok=True)
    _clean_cases(os.path.join(out_dir, "cases"))
    keyed = _keyed(sweep)
    todo = [(k, o) for k, o in keyed if not _done(os.path.join(out_dir, "cases", k))]
    failed = {}
    if todo:
        # no more local workers than cases to run: each is a process with its own Taichi
        client, cluster = _client(dask, min(workers or os.cpu_count() or 1, len(todo)))
        try:
            futures = [client.submit(run_case, sweep.base, o, os.path.abspath(out_dir), k, key=f"case-{k}", pure=False)
                       for k, o in todo]
            bar = None
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=len(keyed), initial=len(keyed) - len(todo), desc="sweep", unit="case")
            for fut in as_completed(futures):
                r = fut.result()
                if not r["ok"]:
                    failed[r["key"]] = r["error"]
                if bar is not None:
                    bar.update(1)
            if bar is not None:
                bar.close()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    _write_json(os.path.join(out_dir, "failed.json"),
                [dict(key=k, overrides=o, error=failed[k]) for k, o in keyed if k in failed])
    table = gather(sweep, out_dir, keyed)
    return dict(cases=len(keyed), ran=len(todo), skipped=len(keyed) - len(todo), failed=len(failed),
                failures={k: failed[k] for k in failed}, table=table)


class CaseRunner:
    """Runs batches of cases on one Dask cluster, from a script or a notebook: each case (the
    base case with a dict of overrides) runs once into ``out_dir/cases/<case_key>`` as a sweep's
    cases do, and a later batch, or a later run of the script, reuses it. For studies whose next
    cases depend on the last ones (a fit, a bisection); a fixed design is a sweep file.

        with CaseRunner("out") as runner:
            summaries = runner.summaries([{"operating.rpm": 600}, {"operating.rpm": 800}])

    In a script, create it under ``if __name__ == "__main__":``: the cluster's worker processes
    import the main module.
    """

    def __init__(self, out_dir, base=None, dask=None, workers=None):
        self.out_dir = os.path.abspath(out_dir)
        self.base = base
        os.makedirs(os.path.join(self.out_dir, "cases"), exist_ok=True)
        _clean_cases(os.path.join(self.out_dir, "cases"))
        self._dask, self._workers = dask, workers
        self._client = self._cluster = None

    def summaries(self, batch, strict=True):
        """The summary dicts of a list of override dicts, in order, running the unfinished ones
        together. A case that fails raises a RuntimeError naming it and its error; with
        ``strict=False`` its place holds ``{"failed": True, "error": ...}`` instead (a failure
        is not kept: the case runs again next time)."""
        keys = [case_key(load_config(self.base, **o)) for o in batch]
        todo = {k: o for k, o in zip(keys, batch) if not _done(os.path.join(self.out_dir, "cases", k))}
        if todo:
            if self._client is None:
                self._client, self._cluster = _client(self._dask, self._workers)
            futures = {k: self._client.submit(run_case, self.base, o, self.out_dir, k, key=f"case-{k}", pure=False)
                       for k, o in todo.items()}
            errors = {k: r["error"] for k, r in ((k, f.result()) for k, f in futures.items()) if not r["ok"]}
            if errors and strict:
                raise RuntimeError("; ".join(f"case {k} ({todo[k]}) failed: {e}" for k, e in errors.items()))
        else:
            errors = {}
        out = []
        for k in keys:
            if k in errors:
                out.append({"failed": True, "error": errors[k]})
                continue
            with open(os.path.join(self.out_dir, "cases", k, "summary.json")) as f:
                out.append(json.load(f))
        return out

    def close(self):
        if self._client is not None:
            self._client.close()
            if self._cluster is not None:
                self._cluster.close()
            self._client = self._cluster = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _keyed(sweep):
    names = sweep.names or tuple(case_key(load_config(sweep.base, **o)) for o in sweep.cases)
    return list(zip(names, sweep.cases))


def _done(case_dir):
    """A case folder holds a whole result set: its manifest complete, every file there with the
    hash the manifest gives (a deleted, damaged or edited file makes the case run again)."""
    from .engine.results import set_problem

    return set_problem(case_dir) is None


def _clean_cases(cases_dir):
    """Remove the temporary case folders (``.<key>.*``) a killed sweep left behind."""
    for name in os.listdir(cases_dir):
        if name.startswith("."):
            shutil.rmtree(os.path.join(cases_dir, name), ignore_errors=True)


def _write_json(path, obj):
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(obj, f, indent=2)
    os.replace(tmp, path)


def gather(sweep: Sweep, out_dir, keyed=None):
    """Write DIR/summary.csv and DIR/summary.nc from the finished cases; return the rows."""
    import csv

    if keyed is None:
        keyed = _keyed(sweep)
    rows = []
    for k, over in keyed:
        p = os.path.join(out_dir, "cases", k, "summary.json")
        if _done(os.path.dirname(p)):
            with open(p) as f:
                s = json.load(f)
            rows.append({"case": k, **{key: over.get(key, "") for key in sweep.keys}, **_metrics(s)})
    metrics = sorted({m for r in rows for m in r} - {"case", *sweep.keys})
    cols = ["case", *sweep.keys, *metrics]
    fd, tmp = tempfile.mkstemp(dir=out_dir, suffix=".csv.tmp")
    with os.fdopen(fd, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([r.get(c, "") for c in cols])
    os.replace(tmp, os.path.join(out_dir, "summary.csv"))
    import xarray as xr

    data = {}
    for c in cols[1:]:
        vals = [r.get(c, np.nan) for r in rows]
        data[c] = ("case", np.array([str(v) for v in vals]) if c in sweep.keys else np.array(vals, dtype=float))
    ds = xr.Dataset(data, coords={"case": [r["case"] for r in rows]}, attrs={"sweep": sweep.source})
    fd, tmp = tempfile.mkstemp(dir=out_dir, suffix=".nc.tmp")
    os.close(fd)
    ds.to_netcdf(tmp, engine="h5netcdf")
    os.replace(tmp, os.path.join(out_dir, "summary.nc"))
    return rows

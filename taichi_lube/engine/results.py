"""Results of a cycle simulation: series over crank angle, fields of the last cycle, summary.

``CycleResult.to_dataset()`` gives an xarray Dataset (SI units in each variable's ``units``
attribute; coordinates ``crank`` [deg], ``theta`` [rad], ``y`` [m]). ``write(dir)`` writes
``results.nc`` (netCDF4 via h5netcdf, every variable with HDF5's fletcher32 checksum),
``series.csv`` and ``summary.json``, each atomically (temporary file, then rename), and last
``manifest.json`` with their SHA-256: a set cut short or changed is refused when read.
"""

from __future__ import annotations

import csv
import errno
import json
import os
import tempfile
from dataclasses import dataclass

import numpy as np

from .state import Evaluation, Loads, StepInfo

# (units, long_name) of every series recorded at each crank step, in their order, CF-style
SERIES_VARIABLES = {
    "e_t": ("m", "lateral eccentricity of the skirt top, + toward anti-thrust"),
    "e_b": ("m", "lateral eccentricity of the skirt bottom, + toward anti-thrust"),
    "e_t_dot": ("m/s", "rate of the skirt-top eccentricity"),
    "e_b_dot": ("m/s", "rate of the skirt-bottom eccentricity"),
    "v_pin": ("m/s", "lateral speed of the pin axis, + toward anti-thrust"),
    "a_cg": ("m/s^2", "lateral acceleration of the piston's centre of gravity, + toward anti-thrust"),
    "psi_ddot": ("rad/s^2", "tilting acceleration of the piston, of the tilt (e_b - e_t)/skirt length"),
    "E_kin": ("J", "kinetic energy of the secondary motion: the piston's lateral and tilting motion and "
                   "the pin's lateral motion"),
    "h_min": ("m", "minimum film thickness on the wetted skirt"),
    "h_min_theta": ("rad", "circumferential position of the minimum film, 0 at the major-thrust side"),
    "h_min_y": ("m", "axial position of the minimum film below the skirt top"),
    "p_max": ("Pa", "maximum film pressure"),
    "wetted": ("1", "share of the skirt's film area in full film (g = 1): below 1 where the film is "
                    "cavitated or, fed lubricant.supply_film or supply_table, starved"),
    "F_h": ("N", "lateral film force on the piston, + toward anti-thrust"),
    "M_h": ("N m", "film moment about the pin axis"),
    "F_f": ("N", "axial film friction force on the piston, + up"),
    "M_f": ("N m", "moment of the film friction about the pin axis"),
    "F_c": ("N", "lateral asperity-contact force on the piston, + toward anti-thrust"),
    "M_c": ("N m", "contact moment about the pin axis"),
    "F_fc": ("N", "axial contact friction force on the piston, + up"),
    "M_fc": ("N m", "moment of the contact friction about the pin axis"),
    "p_c_max": ("Pa", "maximum asperity-contact pressure"),
    "p_c_patch": ("Pa", "largest mean asperity-contact pressure over a square patch of numerics.contact_patch"),
    "contact_nodes": ("1", "skirt nodes in asperity contact"),
    "contact_band": ("1", "axial width in nodes of the contact band, the least over the theta columns "
                          "that carry 10% or more of the contact load (0: no contact)"),
    "F_side": ("N", "lateral force of the connecting rod on the pin"),
    "F_G": ("N", "axial gas force on the crown, + up"),
    "p_gas": ("Pa", "cylinder pressure, absolute"),
    "s": ("m", "piston distance below top dead centre"),
    "v": ("m/s", "piston upward speed"),
    "d_max": ("m", "largest gap opening by the skirt and barrel deformation"),
    "elastic_iters": ("1", "film solves of the elastic coupling at the converged position"),
    "newton_iters": ("1", "Newton iterations of the step"),
    "solves": ("1", "film solves of the step"),
    "residual": ("1", "normalised residual of the equations of motion reached"),
}
# and of the fields kept of the last cycle (output.fields)
FIELD_VARIABLES = {
    "p": ("Pa", "film pressure"),
    "g": ("1", "fill fraction of the film (1: full film)"),
    "h": ("m", "film thickness"),
    "P_c": ("Pa", "asperity-contact pressure"),
    "d": ("m", "gap opening by the skirt and barrel deformation"),
}
SERIES = tuple(SERIES_VARIABLES)
"""The series recorded at every crank step, in this order."""
VARIABLES = {**SERIES_VARIABLES, **FIELD_VARIABLES}
UNITS = {k: v[0] for k, v in VARIABLES.items()}


def contact_band(P_c, share=0.1):
    """Axial width [nodes] of the contact band: the number of nodes in contact (P_c > 0) in each
    theta column that carries ``share`` or more of the contact's load (the column sums of P_c;
    the most loaded column where none does), the least of them; 0 without contact. A band one
    node wide is a line load by construction: its pressure cannot converge with the grid."""
    P = np.asarray(P_c, float)
    col = P.sum(axis=1)
    total = col.sum()
    if total <= 0.0:
        return 0
    cols = np.flatnonzero(col >= share * total)
    if cols.size == 0:
        cols = np.array([int(np.argmax(col))])
    return int(min((P[i] > 0).sum() for i in cols))


@dataclass(frozen=True)
class RunInfo:
    """What the recorder needs to know of the run, given once (it never reads the simulation)."""

    theta: np.ndarray           # grid [rad]
    y: np.ndarray               # grid [m]
    relief: np.ndarray          # (nt, ny) bool: no film
    crank_step_deg: float
    rpm: float
    dt: float                   # crank step [s]
    mu_p: float                 # contact friction coefficient
    step_stroke: float          # s(crank step) [m]: the stroke from TDC over one step (paper's eq. 17)
    contact_threshold: float    # contact ranges: |F_c| above this fraction of the cycle's largest
    compliance: dict | None     # where the compliance came from (None: rigid skirt)
    case: dict                  # the case in SI (Case.as_dict)
    keep_fields: bool           # record the fields of the last cycle
    clearance: float = float("nan")     # cold radial clearance c [m]
    geometry: object = None     # geometry.Geometry on the grid (None: a plain cylinder)
    start: dict | None = None   # the coarse-grid start (numerics.start_grid), None: from rest
    patch: object = None        # skirt.PatchMean of numerics.contact_patch (None: no p_c_patch)
    piston: object = None       # dynamics.RigidPiston (its slap series: v_pin, a_cg, psi_ddot, E_kin)
    area: np.ndarray | None = None      # (nt, ny) the film nodes' area weights [m^2] (the wetted share)


class CycleResult:
    """The recorder of a run (``Simulation.run`` drives its lifecycle: ``begin_cycle``,
    ``record`` at every step, ``end_cycle``, then ``finish`` or ``fail``) and what a user
    reads: ``array``, ``summary``, ``to_dataset``, ``write``."""

    def __init__(self, info: RunInfo, names=SERIES):
        self.info = info
        self.names = names
        self.cycle = 0
        self.cycle_errors: list[float] = []
        self.converged = False
        self.failed = False
        self.message = ""
        self.keep_fields = info.keep_fields
        self._reset()

    def _reset(self):
        self.crank: list[float] = []
        self.euler_steps: list[float] = []      # crank angles [deg] where a failed BDF2 step was retaken by Euler
        self.series = {k: [] for k in self.names}
        self.fields = {"p": [], "g": [], "h": [], "P_c": [], "d": []}

    # lifecycle, driven by Simulation.run
    def begin_cycle(self, cycle):
        self.cycle = cycle
        self._reset()

    def record(self, e, edot, eddot, ev: Evaluation, loads: Loads, step: StepInfo, side_force):
        """One converged step: eccentricities ``e`` [m], their rates ``edot`` [m/s] and
        accelerations ``eddot`` [m/s^2] (the time scheme's, which the step solved with), the
        evaluation and loads there, how it was solved, and the rod's side force [N]."""
        wet = ~self.info.relief
        h, sol = ev.h, ev.sol
        hw = np.where(wet, h, np.inf)
        k = np.unravel_index(int(np.argmin(hw)), h.shape)
        kin = step.crank
        fl, cl = loads.film, loads.contact
        pis = self.info.piston
        nan = float("nan")
        slap = (dict(v_pin=pis.at_depth(edot, pis.a), a_cg=pis.at_depth(eddot, pis.b), psi_ddot=pis.tilt(eddot),
                     E_kin=pis.kinetic_energy(edot)) if pis is not None
                else dict(v_pin=nan, a_cg=nan, psi_ddot=nan, E_kin=nan))
        A = np.where(wet, self.info.area if self.info.area is not None else 1.0, 0.0)
        vals = dict(e_t=e[0], e_b=e[1], e_t_dot=edot[0], e_b_dot=edot[1], **slap, h_min=hw[k],
                    wetted=float(A[sol.g >= 1.0].sum() / A.sum()),
                    h_min_theta=self.info.theta[k[0]], h_min_y=self.info.y[k[1]], p_max=float(sol.p.max()), F_h=fl.F,
                    M_h=fl.M, F_f=fl.F_f, M_f=fl.M_f, F_c=cl.F, M_c=cl.M, F_fc=cl.F_f, M_fc=cl.M_f,
                    p_c_max=float(ev.P_c.max()),
                    p_c_patch=self.info.patch(ev.P_c) if self.info.patch is not None and ev.P_c.max() > 0 else 0.0,
                    contact_nodes=int((ev.P_c > 0).sum()), contact_band=contact_band(ev.P_c),
                    F_side=side_force,
                    F_G=kin.F_G, p_gas=kin.p_gas, s=kin.s, v=kin.v,
                    d_max=float(np.max(np.where(wet, ev.d, -np.inf))), elastic_iters=ev.elastic_iters,
                    newton_iters=step.newton_iters, solves=step.solves, residual=step.residual)
        self.crank.append(kin.deg)
        if step.euler:
            self.euler_steps.append(float(kin.deg))
        for name in self.names:
            self.series[name].append(float(vals[name]))
        if self.keep_fields:
            self.fields["p"].append(sol.p.copy())
            self.fields["g"].append(sol.g.copy())
            self.fields["h"].append(h.copy())
            self.fields["P_c"].append(ev.P_c.copy())
            self.fields["d"].append(ev.d.copy())

    def last(self) -> dict:
        """The last recorded step's series (SI) and its ``crank`` [deg]."""
        return {"crank": self.crank[-1], **{k: self.series[k][-1] for k in self.names}}

    def end_cycle(self, periodic_err):
        self.cycle_errors.append(periodic_err)

    def fail(self, message):
        self.failed = True
        self.converged = False
        self.message = message

    def finish(self, converged, message=""):
        self.converged = converged
        self.message = message

    # what a user reads
    def array(self, name):
        return np.asarray(self.series[name])

    def summary(self) -> dict:
        """The run's summary (``analysis.summary``: what the series say)."""
        from .analysis import summary

        return summary(self)

    def to_dataset(self):
        import xarray as xr

        crank = np.asarray(self.crank)
        data = {k: ("crank", self.array(k), _attrs(k)) for k in self.names}
        coords = {"crank": ("crank", crank, {"units": "deg", "long_name": "crank angle, 0 at TDC of intake, "
                                             "firing TDC at 360"}),
                  "theta": ("theta", self.info.theta, {"units": "rad", "long_name": "skirt angle from the "
                                                       "major-thrust side"}),
                  "y": ("y", self.info.y, {"units": "m", "long_name": "axial position below the skirt top"})}
        data["relief"] = (("theta", "y"), np.asarray(self.info.relief, np.int8),
                          {"units": "1", "long_name": "1 where the skirt carries no film: the pin-boss relief "
                           "and windows"})
        geo = self.info.geometry
        if geo is not None:
            data["skirt_shape"] = (("theta", "y"), -(geo.skirt_drop + geo.skirt_growth[None, :]),
                                   {"units": "m", "long_name": "change of the skirt's radius: -(drop + thermal growth)"})
            data["bore_shape"] = (("theta", "y"), geo.bore_deviation + geo.bore_growth[None, :],
                                  {"units": "m", "long_name": "change of the bore's radius: distortion + thermal growth"})
        if self.keep_fields and self.fields["p"]:
            for name in ("p", "g", "h", "P_c", "d"):
                data[name] = (("crank", "theta", "y"), np.stack(self.fields[name]), _attrs(name))
        attrs = {"summary": json.dumps(json_safe(self.summary()), allow_nan=False), "converged": int(self.converged)}
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def write(self, out_dir) -> dict:
        """Write the result set (results.nc, series.csv, summary.json and manifest.json) into
        ``out_dir``; return their paths, with ``"dir"`` the folder they went to.

        The set is one unit, written whole beside the old one before it replaces it: the files
        are rendered in memory, written into a staging folder inside ``out_dir`` with a
        manifest that holds each file's SHA-256, and only then moved in, the manifest last
        (``_install``). A full disk or a kill while the files are written leaves the previous
        set as it was; a kill in the moves themselves leaves a manifest that says so, and the
        next write there finishes them first. One writer at a time holds the folder (a lock on
        it). A run that did not converge never replaces a converged set, nor one that no longer
        matches its manifest (``_keeps``): it goes to ``out_dir/unconverged/`` instead
        (``"kept"`` then names the folder kept). Stale files of an interrupted write are removed
        first.
        """
        os.makedirs(out_dir, exist_ok=True)
        with folder_lock(out_dir):
            finish_install(out_dir)
            clean_stale(out_dir)
            kept = None
            if not (self.converged and not self.failed) and _keeps(out_dir):
                kept = out_dir
                out_dir = os.path.join(out_dir, UNCONVERGED_DIR)
                os.makedirs(out_dir, exist_ok=True)
                finish_install(out_dir)
                clean_stale(out_dir)
            paths = _install(out_dir, self._rendered())
        paths["dir"] = out_dir
        paths["kept"] = kept
        return paths

    def _rendered(self) -> dict:
        """The set's files as bytes, in the order they are moved in. results.nc is rendered in
        memory: HDF5 writing to a device that fills crashes the process, where a plain write
        fails with ENOSPC. (Inside a Dask worker xarray would take a cluster lock named after
        the in-memory file, which the scheduler does not know: the render is local.)"""
        import contextlib
        import io

        ds = self.to_dataset()
        nc = io.BytesIO()
        try:
            import dask

            local = dask.config.set(scheduler="synchronous")
        except ImportError:
            local = contextlib.nullcontext()
        with local:
            ds.to_netcdf(nc, engine="h5netcdf", encoding={k: {"fletcher32": True} for k in ds.data_vars})
        buf = io.StringIO(newline="")
        w = csv.writer(buf)
        w.writerow(["crank_deg"] + [f"{k}_{UNITS[k].replace(' ', '')}" for k in self.names])
        for i, d in enumerate(self.crank):
            w.writerow([f"{d:.6g}"] + [f"{self.series[k][i]:.10g}" for k in self.names])
        summary = json.dumps(json_safe(self.summary()), indent=2, allow_nan=False)
        return {"results.nc": nc.getvalue(), "series.csv": buf.getvalue().encode(), "summary.json": summary.encode()}


MANIFEST = "manifest.json"
RESULT_FILES = ("results.nc", "series.csv", "summary.json", MANIFEST)
"""The files of a result set (``CycleResult.write``)."""
UNCONVERGED_DIR = "unconverged"
STAGING = ".staging-"
"""The prefix of the folder a set is written into before it is moved in (``_install``)."""
STALE_PATTERNS = (".results.nc.*", ".series.csv.*", ".summary.json.*", f".{MANIFEST}.*", "*.html.tmp",
                  f"{STAGING}*")
"""Temporary files an interrupted write leaves (``_atomic``'s names; staging folders; ``viz`` pages)."""
_FULL = {errno.ENOSPC, errno.EFBIG, errno.EDQUOT}
"""The device, the file size limit or the quota is full."""


class folder_lock:
    """An exclusive lock on the folder itself (``flock`` on its descriptor), held while a set is
    written there: a second writer waits for the first instead of removing its files."""

    def __init__(self, folder):
        self.folder = folder

    def __enter__(self):
        import fcntl

        self.fd = os.open(self.folder, os.O_RDONLY)
        fcntl.flock(self.fd, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        os.close(self.fd)           # closing the descriptor releases the lock


def _install(out_dir, files: dict) -> dict:
    """Write ``files`` (name: bytes) and their manifest into a staging folder in ``out_dir``, then
    move them in, the manifest last; return the paths. While they move, ``out_dir``'s manifest
    names the staging folder (``finish_install`` completes the moves after a kill). A set that
    cannot fit in the free space is not started; one that meets a full device all the same
    (another writer) is removed, with the same message."""
    import hashlib
    import shutil

    need = sum(len(d) for d in files.values()) + 2**16

    def full(err):
        return OSError(err, f"{out_dir}: no space left to write the result set ({need / 1e6:.3g} MB); the set "
                            "there is untouched: free some space or give another --out")

    if shutil.disk_usage(out_dir).free < need:
        raise full(errno.ENOSPC)
    stage = tempfile.mkdtemp(prefix=STAGING, dir=out_dir)
    try:
        for name, data in files.items():
            _write_bytes(os.path.join(stage, name), data)
        hashes = {name: hashlib.sha256(data).hexdigest() for name, data in files.items()}
        _write_bytes(os.path.join(stage, MANIFEST), json.dumps(dict(complete=True, files=hashes), indent=2).encode())
        os.chmod(stage, 0o755)
    except BaseException as exc:
        shutil.rmtree(stage, ignore_errors=True)
        if isinstance(exc, OSError) and exc.errno in _FULL:
            raise full(exc.errno) from None
        raise
    _atomic(out_dir, MANIFEST, lambda p: _dump_json(p, dict(complete=False, files={},
                                                             installing=os.path.basename(stage))))
    return _move_in(out_dir, stage)


def _move_in(out_dir, stage) -> dict:
    """Move a staged set's files into ``out_dir``, its manifest last, and remove the stage."""
    paths = {}
    for name in RESULT_FILES:
        src, dst = os.path.join(stage, name), os.path.join(out_dir, name)
        if os.path.exists(src):
            os.replace(src, dst)
        paths[name] = dst
    os.rmdir(stage)
    return paths


def finish_install(out_dir):
    """Complete the moves of a set whose write was killed while moving it in (its manifest names
    the staging folder, which still holds the staged manifest); else nothing."""
    try:
        m = read_manifest(out_dir)
    except ValueError:
        return
    stage = m.get("installing") if isinstance(m, dict) else None
    if isinstance(stage, str) and stage.startswith(STAGING) and os.sep not in stage:
        stage = os.path.join(out_dir, stage)
        if os.path.exists(os.path.join(stage, MANIFEST)):
            _move_in(out_dir, stage)


def _write_bytes(path, data):
    """Write ``data`` to ``path`` and sync it to the device, with the permissions of an ordinary
    file."""
    umask = os.umask(0)
    os.umask(umask)
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.chmod(path, 0o666 & ~umask)


def json_safe(obj):
    """``obj`` with every non-finite float replaced by None: JSON has no NaN (summary.json's
    quantities that a run did not reach are null)."""
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        return json_safe(obj.item())
    return obj


def _dump_json(path, obj):
    with open(path, "w") as f:
        json.dump(obj, f, indent=2, allow_nan=False)


def file_sha256(path):
    """SHA-256 of a file's content (hex)."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _keeps(out_dir):
    """Whether a run that did not converge must go beside what ``out_dir`` holds: a whole
    converged set, or a set that cannot be checked or no longer matches its manifest (edited
    or damaged: it may be a converged one). Nothing, a set cut short or a whole unconverged
    set is written over."""
    try:
        m = read_manifest(out_dir)
    except ValueError:
        return True
    if m is None or m.get("complete") is not True:
        return False
    if set_problem(out_dir) is not None:
        return True
    with open(os.path.join(out_dir, "summary.json")) as f:
        s = json.load(f)
    return not isinstance(s, dict) or (s.get("converged") is not False and not s.get("failed"))


def clean_stale(out_dir):
    """Remove the temporary files and staging folders an interrupted write left in ``out_dir``;
    return their names."""
    import glob
    import shutil

    gone = []
    for pat in STALE_PATTERNS:
        for p in glob.glob(os.path.join(glob.escape(out_dir), pat)):
            try:
                if os.path.isdir(p):
                    shutil.rmtree(p)
                else:
                    os.remove(p)
                gone.append(os.path.basename(p))
            except OSError:
                pass
    return gone


def read_manifest(out_dir):
    """The folder's manifest.json as a dict, or None where there is none; a manifest that is not
    the writer's (not JSON, or ``files`` not a table of names and hashes) is a ValueError."""
    p = os.path.join(out_dir, MANIFEST)
    if not os.path.exists(p):
        return None
    try:
        with open(p) as f:
            m = json.load(f)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{p}: unreadable manifest ({exc}); the result set is incomplete: run the case again") from None
    files = m.get("files") if isinstance(m, dict) else None
    if not isinstance(files, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in files.items()):
        raise ValueError(f"{p}: not a manifest this program wrote (no table of file hashes); the result set "
                         "cannot be checked: run the case again")
    return m


def set_problem(out_dir, names=("results.nc", "series.csv", "summary.json")):
    """Why ``out_dir`` is not a whole result set, or None: a manifest that says ``complete: true``
    and lists ``names``, each present with the SHA-256 it lists."""
    try:
        m = read_manifest(out_dir)
    except ValueError as exc:
        return str(exc)
    if m is None:
        return f"{out_dir}/ has no manifest.json"
    if m.get("complete") is not True:
        return (f"its result set in {out_dir}/ was cut short while being written (manifest.json says incomplete); "
                "run the case again")
    for name in names:
        p = os.path.join(out_dir, name)
        want = m["files"].get(name)
        if want is None or not os.path.exists(p):
            return f"{p}: missing from its result set; run the case again"
        if file_sha256(p) != want:
            return f"{p}: does not match its manifest.json (changed or damaged since it was written); run the case again"
    return None


def verify_set(path):
    """Check ``path`` (a results.nc) and the summary beside it against their manifest, where there
    is one: refuse a set cut short or a file changed since it was written. A lone results.nc
    (no manifest) passes."""
    folder, name = os.path.split(os.path.abspath(path))
    if read_manifest(folder) is None:
        return
    problem = set_problem(folder, names=(name, "summary.json"))
    if problem is not None:
        raise ValueError(problem if problem.startswith(folder) else f"{path}: {problem}")


def _attrs(name):
    units, long_name = VARIABLES[name]
    return {"units": units, "long_name": long_name}


def _atomic(out_dir, name, writer):
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=out_dir)
    os.close(fd)
    try:
        writer(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)      # mkstemp makes 0600; results are ordinary files
        final = os.path.join(out_dir, name)
        os.replace(tmp, final)
        return final
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise

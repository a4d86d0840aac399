"""What every view of a result shares: reading ``results.nc``, the skirt and bore geometry,
the piston motion and the colour scale.

Frames (as ``taichi_lube/film/skirt.py``): X toward the anti-thrust side, Z up, the skirt top at
Z = 0; lengths in mm. A skirt node at ``theta`` sits at ``X = -R cos(theta)``,
``Y = R sin(theta)``; the half domain is mirrored to the full circumference (``theta`` and
``-theta``), a full domain's (``numerics.domain = "full"``) drawn as it is. The piston's lateral motion ``e(y) = e_t + (e_b - e_t) y/L`` is drawn exaggerated
by ``exaggeration`` (default 200: 10 um show as 2 mm).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

import numpy as np

EXAGGERATION = 200.0


@dataclass(frozen=True)
class Result:
    """A cycle result read back from results.nc (SI, as written)."""

    ds: object               # the xarray Dataset
    summary: dict
    R: float                 # skirt radius [m]
    L: float                 # skirt length [m]
    c: float                 # clearance [m]

    @property
    def crank(self):
        return self.ds["crank"].values

    def series(self, name):
        return self.ds[name].values

    @property
    def warning(self) -> str | None:
        """None for a converged run; else what every view shows of it, in one line: "NOT
        CONVERGED" or "FAILED" and the run's own message."""
        s = self.summary
        if s.get("converged") is True and not s.get("failed"):
            return None
        what = "FAILED" if s.get("failed") else "NOT CONVERGED"
        msg = " ".join(str(s.get("message") or "").split())
        return f"{what}: {msg[:160]}{'...' if len(msg) > 160 else ''}" if msg else what

    def has_fields(self):
        return "p" in self.ds

    def shape(self, name):
        """``skirt_shape`` or ``bore_shape`` (theta, y) [m], zeros for a result without them."""
        if name in self.ds:
            return self.ds[name].values
        return np.zeros((self.ds["theta"].size, self.ds["y"].size))

    def total_pressure(self):
        """Film plus contact pressure [Pa], (crank, theta, y)."""
        return self.ds["p"].values + self.ds["P_c"].values

    @property
    def relief(self):
        """(theta, y) bool: the nodes without skirt (the pin-boss relief, windows); none for a
        results.nc written before it held the mask."""
        if "relief" in self.ds:
            return self.ds["relief"].values.astype(bool)
        return np.zeros((self.ds["theta"].size, self.ds["y"].size), bool)


SERIES_USED = ("e_t", "e_b", "h_min", "F_h", "F_c", "F_side", "F_f", "F_fc", "p_max", "p_c_max")
"""The series the views read; a results.nc without one of them is refused before any output."""
FIELDS = ("p", "g", "h", "P_c", "d")


def load_result(path) -> Result:
    """Read and check a results.nc: the manifest beside it (where there is one), the file's
    checksums (fletcher32, verified as the data are read) and every variable the views use.
    Errors are one-line ValueErrors naming the file and what is wrong."""
    import xarray as xr
    from taichi_lube.engine.results import verify_set

    path = str(path)
    if not os.path.isfile(path):
        raise ValueError(f"results file {path!r}: " + ("is a folder; expected its results.nc" if os.path.isdir(path)
                                                        else "no such file"))
    verify_set(path)
    try:
        with xr.open_dataset(path, engine="h5netcdf") as f:
            ds = f.load()
    except Exception as exc:  # noqa: BLE001 - h5py raises OSError, KeyError or RuntimeError on damage
        raise ValueError(f"results file {path!r}: cannot be read as a taichi-lube results.nc "
                         f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'damaged'})") from None
    if "summary" not in ds.attrs or "crank" not in ds.coords:
        raise ValueError(f"results file {path!r}: not a taichi-lube result (no summary, no crank axis)")
    try:
        s = json.loads(ds.attrs["summary"])
        case = s["case"]
        R, L, c = case["engine"]["bore"] / 2.0, case["skirt"]["length"], case["skirt"]["clearance"]
        case["surface"]["waviness_amplitude"]
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"results file {path!r}: its summary lacks {exc} (not written by taichi-lube run?)") from None
    missing = [k for k in SERIES_USED if k not in ds]
    missing += [k for k in ("theta", "y") if k not in ds.coords]
    if any(k in ds for k in FIELDS):
        missing += [k for k in FIELDS if k not in ds]
    if missing:
        raise ValueError(f"results file {path!r}: lacks the variable(s) {', '.join(missing)} "
                         "(damaged, or not written by taichi-lube run)")
    n = ds["crank"].size
    if n == 0:
        raise ValueError(f"results file {path!r}: holds no crank steps")
    for k in SERIES_USED + FIELDS + ("crank", "theta", "y"):
        if k in ds and not np.isfinite(v := ds[k].values).all():
            # a written run holds finite values only: this is damage the checksums missed (a
            # file without its manifest) or a file edited since
            bad = np.unravel_index(int(np.argmax(~np.isfinite(v))), v.shape)
            where = f" at {float(ds['crank'].values[bad[0]]):g} deg" if ds[k].dims[:1] == ("crank",) else ""
            raise ValueError(f"results file {path!r}: {k} holds NaN or infinity{where} (damaged, or not written by "
                             "taichi-lube run)")
    res = Result(ds, s, R, L, c)
    if res.warning:
        import warnings

        from taichi_lube.errors import ResultWarning

        warnings.warn(f"{path}: {res.warning}", ResultWarning, stacklevel=2)
    return res


def full_domain(theta) -> bool:
    """Whether ``theta`` covers the full circumference (``numerics.domain = "full"``, [0, 2 pi))
    rather than the half [0, pi]."""
    return float(np.max(theta)) > np.pi + 1e-9


def mirror(theta, field=None):
    """Full-circumference angles (and field columns) from the half domain [0, pi]; a full
    domain's as they are."""
    if full_domain(theta):
        return np.asarray(theta) if field is None else np.asarray(field)
    th = np.concatenate([theta, -theta[-2:0:-1]])
    if field is None:
        return th
    return np.concatenate([field, field[..., -2:0:-1, :]], axis=-2)


def skirt_mesh(theta, y, R, dr=None, exaggeration=EXAGGERATION, hole=None):
    """Vertices (n, 3) [mm] and triangles (m, 3) of the full skirt surface, rows of theta_full.
    ``dr`` (nt, ny) [m]: the skirt's change of radius on the half domain (``skirt_shape``: its
    drop, ovality and thermal growth), drawn ``exaggeration`` times, as the motion is.
    ``hole`` (nt, ny) bool: nodes without skirt (``Result.relief``); a cell whose four corners
    are all such nodes is left out, so the relief shows as a hole."""
    th = mirror(theta)
    nt, ny = th.size, y.size
    T, Y = np.meshgrid(th, y, indexing="ij")
    r = R if dr is None else R + exaggeration * mirror(theta, np.asarray(dr)[None])[0]
    V = np.column_stack([(-r * np.cos(T)).ravel(), (r * np.sin(T)).ravel(), -Y.ravel()]) * 1e3
    quads = ring_quads(nt, ny)
    if hole is not None:
        dry = mirror(theta, np.asarray(hole, bool)[None])[0].ravel()
        quads = quads[~dry[quads].all(axis=1)]
    F = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    return V, F


def ring_quads(nt, ny, first=0):
    """(m, 4) vertex indices of the quadrilaterals of a closed ring of ``nt`` x ``ny`` vertices
    (rows of theta by y, numbered from ``first``): the last theta row joins the first."""
    idx = first + np.arange(nt * ny).reshape(nt, ny)
    a, b = idx, np.roll(idx, -1, axis=0)
    return np.stack([a[:, :-1], b[:, :-1], b[:, 1:], a[:, 1:]], axis=-1).reshape(-1, 4)


def bore_rings(R, L, c, n=96, shape=None, exaggeration=EXAGGERATION):
    """Line strips [mm] of the bore: rings 10 mm beyond the skirt's ends, and a few generators.
    ``shape``: ``(theta, y, dr)``, the bore's change of radius [m] over the skirt's half domain
    (``bore_shape``: distortion and thermal growth); it adds rings at the skirt's top, middle and
    bottom drawn with it, ``exaggeration`` times, in the skirt's frame (X = -r cos theta)."""
    q = np.linspace(0, 2 * np.pi, n + 1)
    r = (R + c) * 1e3
    rings = [np.column_stack([r * np.cos(q), r * np.sin(q), np.full_like(q, z)]) for z in (10.0, -L * 1e3 - 10.0)]
    gens = [np.array([[r * np.cos(a), r * np.sin(a), 10.0], [r * np.cos(a), r * np.sin(a), -L * 1e3 - 10.0]])
            for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    if shape is not None:
        theta, y, dr = (np.asarray(v, float) for v in shape)
        full = full_domain(theta)
        th = np.concatenate([theta, [] if full else 2 * np.pi - theta[-2:0:-1], [2 * np.pi]])   # closed ring
        for j in sorted({0, y.size // 2, y.size - 1}):
            d = np.concatenate([dr[:, j], [] if full else dr[-2:0:-1, j], [dr[0, j]]])
            rr = (R + c + exaggeration * d) * 1e3
            rings.append(np.column_stack([-rr * np.cos(th), rr * np.sin(th), np.full_like(th, -y[j] * 1e3)]))
    return rings + gens


def piston_pose(e_t, e_b, L, exaggeration=EXAGGERATION):
    """(translation [mm], tilt about +Y [rad]) of the skirt, exaggerated.

    The skirt top moves by e_t (negative toward the thrust side, -X); the tilt
    (e_b - e_t)/L moves the lower skirt further: X(Z) = k e_t + k (e_b - e_t)(-Z)/L, a rotation by
    -k (e_b - e_t)/L about +Y for small angles.
    """
    k = exaggeration
    return np.array([k * e_t * 1e3, 0.0, 0.0]), -k * (e_b - e_t) / L


def colour_scale(values, vmax):
    """RGB in [0, 1] of a perceptual map (viridis, sampled) for values / vmax, white above 1."""
    from matplotlib import colormaps

    x = np.clip(np.asarray(values, float) / vmax, 0.0, None)
    rgb = colormaps["viridis"](np.minimum(x, 1.0))[..., :3]
    return np.where((x > 1.0)[..., None], 1.0, rgb)


ORIENTATION = (("thrust", "thrust side (theta = 0)", 0xd62728),
               ("anti-thrust", "anti-thrust side (theta = 180 deg)", 0xff7f0e),
               ("pin axis", "pin axis (theta = 90 deg)", 0x1f77b4),
               ("up", "up, toward the crown", 0x2ca02c))
"""The 3-D views' orientation marks: (label, what the legend says, colour 0xRRGGBB)."""

def orientation_arrows(R):
    """{label: (origin, end)} [m] of the orientation marks (``ORIENTATION``), from the bore's
    axis above the skirt (Z = 0.5 R, above the drawn crown): to the thrust side (-X), the
    anti-thrust side (+X), along the pin axis (toward -Y, the cameras' side) and up."""
    o = np.array([0.0, 0.0, 0.5 * R])
    d = {"thrust": [-1.35 * R, 0, 0], "anti-thrust": [1.35 * R, 0, 0], "pin axis": [0, -1.35 * R, 0],
         "up": [0, 0, 0.45 * R]}
    return {label: (o, o + np.asarray(d[label], float)) for label, _, _ in ORIENTATION}


CONTACT_RGB = (0.93, 0.17, 0.55)
"""The colour of a skirt node in asperity contact, in every view: outside the film's map."""


def skirt_colours(p, P_c, vmax):
    """RGB in [0, 1] of the skirt's nodes: the film pressure ``p`` on viridis from 0 to
    ``vmax`` (held at its top above it), and every node with contact pressure ``P_c`` > 0 in
    ``CONTACT_RGB``, so that the contact shows wherever it is, not only where it is large."""
    from matplotlib import colormaps

    x = np.clip(np.asarray(p, float) / vmax, 0.0, 1.0)
    rgb = colormaps["viridis"](x)[..., :3]
    return np.where((np.asarray(P_c) > 0.0)[..., None], np.asarray(CONTACT_RGB), rgb)


def pressure_scale(result):
    """The colour scale's top [Pa]: the largest film pressure of the cycle (contact above
    it shows white), so the film's map is not washed out by the stiff contact's spikes."""
    return max(float(result.ds["p"].values.max()), 1.0)

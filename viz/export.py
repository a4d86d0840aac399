"""The cycle as a time series ParaView opens: ``export(result, path)`` writes an XDMF file (its
arrays in an HDF5 file beside it) through meshio.

One surface mesh holds the skirt (radius R plus its shape) and the bore (R + c plus its shape),
quadrilaterals over the full circumference (a half-domain result mirrored, as the views do),
in metres in the frames of ``viz.scene`` (X toward the anti-thrust side, Z up, the skirt top at
Z = 0). Point data at each recorded crank angle, the time value being the angle in degrees:
``film_pressure`` and ``contact_pressure`` [Pa], ``film_thickness`` [m] and ``fill_fraction``
on both surfaces (the film lies between them), ``surface`` (0 skirt, 1 bore) and ``no_film``
(1 on the relief and windows). ParaView reads it with its XDMF reader ("Xdmf3ReaderT").
"""

from __future__ import annotations

import os
import shutil
import tempfile

import numpy as np

from .scene import load_result, mirror, ring_quads

FIELDS = {"film_pressure": "p", "contact_pressure": "P_c", "film_thickness": "h", "fill_fraction": "g"}
"""Point data written at every step: the export's name -> the results.nc variable."""


def surface_mesh(res):
    """(points (n, 3) [m], quads (m, 4), surface id (n,)) of the skirt and the bore, rows of
    ``mirror(theta)`` by y, the skirt first."""
    theta, y = res.ds["theta"].values, res.ds["y"].values
    th = mirror(theta)
    nt, ny = th.size, y.size
    T, Y = np.meshgrid(th, y, indexing="ij")
    pts, quads = [], []
    for k, (r0, shape) in enumerate(((res.R, "skirt_shape"), (res.R + res.c, "bore_shape"))):
        r = r0 + mirror(theta, res.shape(shape)[None])[0]
        pts.append(np.column_stack([(-r * np.cos(T)).ravel(), (r * np.sin(T)).ravel(), -Y.ravel()]))
        quads.append(ring_quads(nt, ny, first=k * nt * ny))
    surface = np.repeat([0.0, 1.0], nt * ny)
    return np.vstack(pts), np.vstack(quads), surface


def point_field(res, name, step):
    """The results.nc field ``name`` at the step index ``step`` on the export's points (both
    surfaces), mirrored like the mesh."""
    f = mirror(res.ds["theta"].values, res.ds[name].values[step][None])[0].ravel()
    return np.concatenate([f, f])


def _writer_class():
    import meshio

    class Writer(meshio.xdmf.TimeSeriesWriter):
        """meshio's writer with its HDF5 file beside the .xdmf, which names it without a folder
        (meshio 5.3 opens it in the working directory instead)."""

        def __enter__(self):
            import h5py

            self.h5_filename = str(self.filename.with_suffix(".h5"))
            self.h5_file = h5py.File(self.h5_filename, "w")
            return self

    return Writer


def _Writer(path):
    return _writer_class()(path)


def export(result, path):
    """Write ``result`` (a results.nc path or a loaded result) as ``path`` (.xdmf) and its .h5;
    return the paths written. Refuses a result without fields (``output.fields = false``)."""
    res = load_result(result) if not hasattr(result, "ds") else result
    if not res.has_fields():
        raise ValueError(f"{result!r}: the result has no fields (output.fields = false); nothing to export over "
                         "the skirt")
    path = str(path)
    if not path.endswith(".xdmf"):
        raise ValueError(f"--out {path!r}: expected a .xdmf file (ParaView's XDMF reader)")
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    points, quads, surface = surface_mesh(res)
    relief = res.ds["relief"].values if "relief" in res.ds else np.zeros((res.ds["theta"].size, res.ds["y"].size))
    dry = mirror(res.ds["theta"].values, np.asarray(relief, float)[None])[0].ravel()
    static = {"surface": surface, "no_film": np.concatenate([dry, dry])}
    h5 = os.path.splitext(path)[0] + ".h5"
    for p in (path, h5):
        if os.path.isdir(p):
            raise ValueError(f"--out {path!r}: {p!r} is a folder")
    # written whole in a staging folder beside, then moved in, the .xdmf last: a failure leaves
    # the previous export (or none), never half of one
    stage = tempfile.mkdtemp(prefix=".export-", dir=folder)
    try:
        staged = os.path.join(stage, os.path.basename(path))
        with _Writer(staged) as w:
            w.write_points_cells(points, [("quad", quads)])
            for k, deg in enumerate(res.crank):
                w.write_data(float(deg), point_data={**static, **{out: point_field(res, var, k)
                                                                 for out, var in FIELDS.items()}})
        os.replace(os.path.splitext(staged)[0] + ".h5", h5)
        os.replace(staged, path)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return [path, h5]

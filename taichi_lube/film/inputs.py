"""Checks of the film solver's inputs: one message per failure, naming the argument."""

from __future__ import annotations

import math
import numbers

import numpy as np


MAX_NODES = 2**26
"""The most nodes a film grid may have (8192 x 8192; 5 GB of a solve's arrays)."""


def grid_shape(shape, name="shape"):
    """``shape`` as (nx, ny): two whole numbers >= 1, at most ``MAX_NODES`` nodes together."""
    try:
        nx, ny = shape
    except (TypeError, ValueError):
        raise ValueError(f"{name}={shape!r}: expected a pair (nx, ny) of node counts") from None
    for n in (nx, ny):
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, numbers.Integral) or n < 1:
            raise ValueError(f"{name}={shape!r}: expected whole node counts >= 1")
    if int(nx) * int(ny) > MAX_NODES:
        raise ValueError(f"{name}={shape!r}: {int(nx) * int(ny):.3g} nodes, over the {MAX_NODES:.3g} a film grid "
                         "may have")
    return int(nx), int(ny)


def as_float_array(name, value, shape=None):
    """``value`` as a float64 array, real, finite, of ``shape`` when given."""
    if type(value) is np.ndarray and value.dtype == np.float64:
        arr = value             # the solvers' own arrays: a repeated solve's fast path
    else:
        if np.iscomplexobj(value):
            raise ValueError(f"{name}: expected real numbers, got a complex array")
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{name}: expected an array of numbers, got {type(value).__name__}") from None
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape} (the shape of h), got {arr.shape}")
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: non-finite value {arr[tuple(bad)]} at index {tuple(int(b) for b in bad)}")
    return arr


def positive_scalar(name, value):
    """``value`` as a finite float > 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}={value!r}: expected a positive number")
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name}={value!r}: expected a finite number > 0")
    return v


def film_thickness(name, h, shape=None):
    """A film thickness field [m]: 2-D, finite, > 0."""
    h = as_float_array(name, h, shape)
    if h.ndim != 2 or min(h.shape) < 1:
        raise ValueError(f"{name}: expected a 2-D array (nx, ny), got shape {h.shape}")
    if (h <= 0.0).any():
        bad = np.argwhere(h <= 0.0)[0]
        raise ValueError(f"{name}: film thickness must be > 0, got {h[tuple(bad)]:g} m at index "
                         f"{tuple(int(b) for b in bad)}")
    return h

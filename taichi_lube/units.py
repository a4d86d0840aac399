"""Quantities with units, converted to SI once at load time.

A value is a bare number (taken in the key's documented unit) or a string ``"<number>
<unit>"`` such as ``"35 um"``, ``"1000 rpm"``, ``"9 MPa"``. Each key has a dimension; a unit of
another dimension is an error that names the key.
"""

from __future__ import annotations

import math
import re

# unit -> (dimension, factor to SI)
UNITS = {
    # length
    "m": ("length", 1.0), "cm": ("length", 1e-2), "mm": ("length", 1e-3),
    "um": ("length", 1e-6), "µm": ("length", 1e-6), "micron": ("length", 1e-6), "nm": ("length", 1e-9),
    # mass
    "kg": ("mass", 1.0), "g": ("mass", 1e-3),
    # moment of inertia
    "kg m2": ("inertia", 1.0), "kg m^2": ("inertia", 1.0), "kg mm2": ("inertia", 1e-6),
    "kg mm^2": ("inertia", 1e-6), "g mm2": ("inertia", 1e-9), "g mm^2": ("inertia", 1e-9),
    "kg cm2": ("inertia", 1e-4), "kg cm^2": ("inertia", 1e-4),
    # pressure / modulus
    "Pa": ("pressure", 1.0), "kPa": ("pressure", 1e3), "MPa": ("pressure", 1e6),
    "GPa": ("pressure", 1e9), "bar": ("pressure", 1e5),
    # viscosity
    "Pa s": ("viscosity", 1.0), "Pa.s": ("viscosity", 1.0), "mPa s": ("viscosity", 1e-3),
    "mPa.s": ("viscosity", 1e-3), "cP": ("viscosity", 1e-3),
    # rotational speed
    "rpm": ("speed", 1.0), "rev/min": ("speed", 1.0), "rad/s": ("speed", 60.0 / (2 * math.pi)),
    # angle
    "deg": ("angle", 1.0), "rad": ("angle", 180.0 / math.pi),
    # time
    "s": ("time", 1.0), "ms": ("time", 1e-3),
    # dimensionless
    "": ("ratio", 1.0), "%": ("ratio", 1e-2),
    # energy
    "J": ("energy", 1.0), "kJ": ("energy", 1e3),
    # temperature (degrees Celsius inside; kelvin by an offset, see to_si)
    "degC": ("temperature", 1.0), "°C": ("temperature", 1.0), "K": ("temperature", 1.0),
    # thermal expansion coefficient
    "1/K": ("expansion", 1.0), "1/degC": ("expansion", 1.0), "ppm/K": ("expansion", 1e-6),
    # pressure-viscosity coefficient (Barus's alpha)
    "1/Pa": ("piezoviscosity", 1.0), "1/MPa": ("piezoviscosity", 1e-6), "1/GPa": ("piezoviscosity", 1e-9),
    # shear rate
    "1/s": ("rate", 1.0),
    # areal density (asperities per area)
    "1/m2": ("density", 1.0), "1/m^2": ("density", 1.0), "1/mm2": ("density", 1e6), "1/mm^2": ("density", 1e6),
}
KELVIN = 273.15
"""0 degC in kelvin: a temperature in K is converted by this offset, not a factor."""

# the unit a bare number is taken in, per dimension (speed stays in rpm, angles in degrees)
BARE = {"length": "m", "mass": "kg", "inertia": "kg m2", "pressure": "Pa", "viscosity": "Pa s",
        "speed": "rpm", "angle": "deg", "time": "s", "ratio": "", "energy": "J", "temperature": "degC",
        "expansion": "1/K", "density": "1/m2", "piezoviscosity": "1/Pa", "rate": "1/s"}

_NUM = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")


def to_si(key: str, value, dimension: str) -> float:
    """Convert ``value`` for config key ``key`` to SI (rpm for speed, degrees for angles)."""
    if isinstance(value, bool):
        raise ValueError(f"{key}={value!r}: expected a number or a string with a {dimension} unit")
    if isinstance(value, (int, float)):
        v = float(value) * UNITS[BARE[dimension]][1]
    elif isinstance(value, str):
        m = _NUM.match(value)
        if not m:
            raise ValueError(f"{key}={value!r}: expected '<number> <unit>', e.g. {example(dimension)!r}")
        unit = m.group(2)
        if unit == "" and dimension != "ratio":
            raise ValueError(f"{key}={value!r}: no unit; a {dimension} needs one, e.g. {example(dimension)!r} "
                             f"({', '.join(units_of(dimension))})")
        if unit not in UNITS:
            raise ValueError(f"{key}={value!r}: unknown unit {unit!r}; {dimension} units: {', '.join(units_of(dimension))}")
        dim, factor = UNITS[unit]
        if dim != dimension:
            raise ValueError(f"{key}={value!r}: {unit!r} is a {dim} unit, expected a {dimension} "
                             f"unit ({', '.join(units_of(dimension))})")
        v = float(m.group(1)) * factor
        if unit == "K":
            v -= KELVIN
    else:
        raise ValueError(f"{key}={value!r}: expected a number or a string with a {dimension} unit")
    if not math.isfinite(v):
        raise ValueError(f"{key}={value!r}: expected a finite value")
    if dimension == "temperature" and v < -KELVIN:
        raise ValueError(f"{key}={value!r}: below absolute zero (-273.15 degC, 0 K)")
    return v


def units_of(dimension: str):
    return [u for u, (d, _) in UNITS.items() if d == dimension and u]


def example(dimension: str) -> str:
    return {"length": "35 um", "mass": "2.1 kg", "inertia": "0.012 kg m2", "pressure": "9 MPa",
            "viscosity": "10 mPa s", "speed": "1000 rpm", "angle": "30 deg", "time": "1 ms",
            "ratio": "0.5", "energy": "1 J", "temperature": "150 degC", "expansion": "21e-6 1/K",
            "density": "160 1/mm2", "piezoviscosity": "20 1/GPa", "rate": "1e6 1/s"}[dimension]

"""The case: a TOML file with units written out, validated and converted to SI at load.

``load_config(path=None, **overrides)`` returns a frozen :class:`Case`. ``path=None`` loads the
embedded Deutz F8L413-like default (``taichi_lube/cases/f8l413.toml``, the same file as
``examples/f8l413.toml``). Overrides use dotted keys: ``load_config(**{"operating.rpm": 1500})``
or, in Python, ``operating__rpm=1500``.

Every error is a ``ConfigError`` (a ValueError) whose message names the key, the value and what
is allowed. ``SCHEMA`` (made from the typed sections of ``case.py``) documents each key, its
unit and its default.
"""

from __future__ import annotations

import difflib
import os
from importlib import resources

import numpy as np

from .case import REQUIRED, SCHEMA, SECTIONS, Case, Spec
from .csvfile import MAX_TABLE_BYTES, input_file, read_rows
from .units import UNITS, to_si

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib


class ConfigError(ValueError):
    """A case that failed validation; the message names the key."""


class CaseWarning(UserWarning):
    """A legal value outside the range the model was built and checked for."""


def _warn(msg):
    import warnings

    warnings.warn(msg, CaseWarning, stacklevel=3)


RPM_RANGE = (10.0, 30000.0)
"""Engine speeds the model accepts [rpm]; outside USUAL_RPM it warns."""
USUAL_RPM = (300.0, 10000.0)
USUAL_VISCOSITY = (5e-4, 0.5)
"""Dynamic viscosities [Pa s] of engine oils, from a thin oil running hot to a cool start;
outside it warns (a bare number is in Pa s: "5" for 5 mPa s is a thousandfold slip)."""
GAMMA_RANGE = (1.0, 5.0 / 3.0)
"""Ratio of specific heats: above 1 (a gas that heats when compressed), at most a monatomic gas's."""
MIN_CRANK_STEP = 0.01
"""Smallest crank step [deg]: 72,000 steps a cycle."""
MAX_SLOPE = 1.0
"""Largest waviness slope 2 pi Omega / lambda: Johnson's contact and the flow factors assume a
gently wavy surface."""
MAX_GRID = 4097
"""Most film nodes along one axis (the memory estimate of ``preflight`` bounds the product)."""
MIN_GRID = 5
MAX_GRADING = 50.0
"""The largest axial grading (top cell over bottom cell): beyond it the top cells would be
coarser than the profile they carry on any grid this project runs."""
"""Fewest nodes along either axis of the film grid."""


def _suggest(name, options):
    m = difflib.get_close_matches(name, list(options), n=1, cutoff=0.5)
    return f" (did you mean {m[0]!r}?)" if m else ""


def _convert(key, spec: Spec, value):
    if spec.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}={value!r}: expected a whole number")
        return value
    if spec.kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{key}={value!r}: expected true or false")
        return value
    if spec.kind == "str":
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{key}={value!r}: expected a non-empty string")
        return value
    if spec.kind == "choice":
        if value not in spec.choices:
            raise ConfigError(f"{key}={value!r}: expected one of {', '.join(spec.choices)}")
        return value
    if spec.kind == "mu":
        if value == "ploughing":
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value < 2.0:
            raise ConfigError(f"{key}={value!r}: expected 'ploughing' or a friction coefficient in [0, 2)")
        return float(value)
    if spec.kind in ("windows", "windows360"):
        top = 180.0 if spec.kind == "windows" else 360.0
        if not isinstance(value, list) or not all(isinstance(w, list) and len(w) == 4 for w in value):
            raise ConfigError(f"{key}={value!r}: expected a list of [theta_1, theta_2, y_1, y_2], e.g. "
                              "[[\"70 deg\", \"110 deg\", \"45 mm\", \"70 mm\"]]")
        out = []
        for i, (t1, t2, y1, y2) in enumerate(value):
            w = (_si(f"{key}[{i}][0]", t1, "angle"), _si(f"{key}[{i}][1]", t2, "angle"),
                 _si(f"{key}[{i}][2]", y1, "length"), _si(f"{key}[{i}][3]", y2, "length"))
            if not (0.0 <= w[0] < w[1] <= top and 0.0 <= w[2] < w[3]):
                raise ConfigError(f"{key}[{i}]={value[i]!r}: expected 0 <= theta_1 < theta_2 <= {top:g} deg and "
                                  "0 <= y_1 < y_2")
            out.append(w)
        return out
    if spec.kind == "lengths":
        if not isinstance(value, list) or not 1 <= len(value) <= 5:
            raise ConfigError(f"{key}={value!r}: expected a list of 1 to 5 lengths, e.g. [\"0 um\", \"0 um\", \"40 um\"]")
        return [_si(f"{key}[{i}]", v, "length") for i, v in enumerate(value)]
    return _si(key, value, spec.kind)


def _si(key, value, dim):
    try:
        return to_si(key, value, dim)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


MAX_GAS_PRESSURE = 100e6
"""The highest cylinder pressure accepted in a measured trace [Pa] (diesels peak at 15 to 25 MPa)."""

MAX_COMPRESSION = 50.0
"""The largest compression ratio accepted (diesels run 14 to 23, HCCI research engines to 40)."""

MAX_CASE_BYTES = 2**20
"""The largest case file read (the full reference case is under 10 kB)."""


def _read_toml(path):
    if not os.path.exists(path) and str(path) in UNITS:
        # "--set skirt.clearance=30 um" unquoted: the shell split off the unit
        raise ConfigError(f"case file {path!r}: no such file; a value with a unit needs quotes around the whole "
                          f"setting, e.g. --set 'skirt.clearance=30 {path}'")
    input_file(path, f"case file {path!r}", MAX_CASE_BYTES, ConfigError)
    try:
        with open(path, "rb") as f:
            data = f.read()
        if data.startswith(b"\xef\xbb\xbf"):
            data = data[3:]             # a UTF-8 byte-order mark, as some Windows editors write
        return tomllib.loads(data.decode("utf-8"))
    except RecursionError:
        raise ConfigError(f"case file {path!r}: nested too deeply to be a case file (tables or arrays within "
                          "each other hundreds of levels down)") from None
    except FileNotFoundError:
        raise ConfigError(f"case file {path!r}: no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"case file {path!r}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"case file {path!r}: not UTF-8 text (a binary file?); expected a TOML case file") from None
    except IsADirectoryError:
        raise ConfigError(f"case file {path!r}: is a folder; expected a TOML case file") from None


def default_case_path() -> str:
    return str(resources.files("taichi_lube") / "cases" / "f8l413.toml")


def _apply_overrides(raw, overrides):
    raw = {k: dict(v) if isinstance(v, dict) else v for k, v in raw.items()}
    for dotted, value in overrides.items():
        dotted = dotted.replace("__", ".")
        parts = dotted.split(".")
        if len(parts) != 2:
            raise ConfigError(f"override {dotted!r}: expected a dotted key section.name, e.g. operating.rpm")
        sec, key = parts
        if sec not in SCHEMA:
            raise ConfigError(f"override {dotted!r}: unknown section {sec!r}{_suggest(sec, SCHEMA)}")
        raw.setdefault(sec, {})[key] = value
    return raw


FILE_KEYS = {"operating.gas_pressure": ("wiebe",), "compliance.skirt": ("builtin",),
             "compliance.liner": ("builtin", "rigid"), "compliance.skirt_nodes": (), "compliance.liner_nodes": (),
             "skirt.profile_table": (), "skirt.ovality_table": (), "bore.distortion": (),
             "thermal.skirt_temperature_table": (), "thermal.bore_temperature_table": (),
             "lubricant.supply_table": ()}
"""Keys that may name a file, with the words they take instead of one. Relative paths in a case
file are read from the file's folder; given as overrides (the command line's ``--set``, Python
keywords), from the current folder."""
PATH_KEYS = tuple(FILE_KEYS)
_KEYWORDS = tuple({w for words in FILE_KEYS.values() for w in words})


def _grid_spec(section, key, words, example, nu):
    """A grid key: one of ``words`` or "NTxNY" (both at least 5, at most the film grid), lower-cased."""
    value = str(section[key.split(".")[1]]).strip().lower()
    if value in words:
        return value
    parts = value.split("x")
    if not (len(parts) == 2 and all(p.strip().isdigit() and int(p) >= 5 for p in parts)):
        raise ConfigError(f"{key}={value!r}: expected {words[0]!r}, {words[1]!r} or NTxNY with both at least 5 "
                          f"(e.g. {example!r})")
    if int(parts[0]) > nu["grid_theta"] or int(parts[1]) > nu["grid_axial"]:
        raise ConfigError(f"{key}={value!r}: finer than the film grid {nu['grid_theta']}x{nu['grid_axial']}; "
                          "it may be at most the film grid")
    return value


def load_config(path: str | os.PathLike | None = None, **overrides) -> Case:
    """Load, override and validate a case. See the module docstring."""
    source = default_case_path() if path is None else os.fspath(path)
    overrides = {k.replace("__", "."): v for k, v in overrides.items()}
    for k in PATH_KEYS:
        v = overrides.get(k)
        if isinstance(v, str) and v and v not in _KEYWORDS and not os.path.isabs(v):
            overrides[k] = os.path.abspath(v)
    raw = _apply_overrides(_read_toml(source), overrides)
    return validate(raw, source=source)


def validate(raw: dict, source: str = "") -> Case:
    """Check every key of ``raw`` (a parsed TOML dict) and return the Case in SI."""
    if not isinstance(raw, dict):
        raise ConfigError("case: expected a table of sections")
    for sec, body in raw.items():
        if sec not in SCHEMA:
            raise ConfigError(f"unknown section [{sec}]{_suggest(sec, SCHEMA)}; sections: {', '.join(SCHEMA)}")
        if not isinstance(body, dict):
            raise ConfigError(f"[{sec}]: expected a table of keys, got {body!r}")
        for key in body:
            if key not in SCHEMA[sec]:
                raise ConfigError(f"unknown key {sec}.{key}{_suggest(key, SCHEMA[sec])}; "
                                  f"keys of [{sec}]: {', '.join(SCHEMA[sec])}")
    out = {}
    for sec, specs in SCHEMA.items():
        body = raw.get(sec, {})
        vals = {}
        for key, spec in specs.items():
            dotted = f"{sec}.{key}"
            if key in body:
                vals[key] = _convert(dotted, spec, body[key])
            elif spec.default is REQUIRED:
                raise ConfigError(f"missing required key {dotted} ({spec.doc})")
            elif spec.default is None:
                vals[key] = None
            else:
                vals[key] = _convert(dotted, spec, spec.default) if spec.kind not in ("int", "bool", "str", "choice", "mu") else spec.default
        out[sec] = vals
    _check_physics(out, raw)
    for dotted, words in FILE_KEYS.items():
        sec, k = dotted.split(".")
        v = out[sec][k]
        if v is None or v in words:
            continue
        if not os.path.isabs(v) and source:
            v = os.path.join(os.path.dirname(os.path.abspath(source)), v)
        if not os.path.exists(v):
            alt = " or ".join([repr(w) for w in words] + ["a file path"]) if words else "a file path"
            raise ConfigError(f"{dotted}={out[sec][k]!r}: no such file (expected {alt})")
        out[sec][k] = input_file(v, f"{dotted}={out[sec][k]!r}", MAX_TABLE_BYTES, ConfigError)
    gas = out["operating"]["gas_pressure"]
    gas_table = None if gas == "wiebe" else read_pressure_csv(gas, key="operating.gas_pressure")
    supply = out["lubricant"]["supply_table"]
    supply_trace = None if supply is None else _supply_trace(supply)
    sections = {name: SECTIONS[name](**{k: tuple(v) if isinstance(v, list) else v for k, v in vals.items()})
                for name, vals in out.items()}
    case = Case(**sections, raw=raw, source=source, gas_table=gas_table, supply_trace=supply_trace)
    _check_geometry(case)
    return case


GEOMETRY_KEYS = ("skirt.profile", "skirt.profile_table", "skirt.ovality", "skirt.ovality_table", "bore.distortion",
                 "thermal")


def _check_geometry(case):
    """Read the geometry tables and refuse a shape that closes the gap anywhere on the skirt
    (checked on a 181 x 401 grid, finer than any film grid's node spacing matters)."""
    from . import geometry

    L = case.skirt.length
    full = case.numerics.domain == "full"
    theta = np.linspace(0.0, 2.0 * np.pi if full else np.pi, 361 if full else 181)
    y = np.linspace(0.0, L, 401)
    try:
        g = geometry.from_case(case, theta, y)
    except geometry.GeometryError as exc:
        raise ConfigError(str(exc)) from None
    gap = case.skirt.clearance + g.gap
    if gap.min() <= 0.0:
        i, j = np.unravel_index(int(np.argmin(gap)), gap.shape)
        given = [_written(case.raw, k) for k in GEOMETRY_KEYS if _given(case.raw, k)] or ["skirt.profile"]
        raise ConfigError(f"{', '.join(given)}: closes the gap (c + drop + bore deviation + thermal growth "
                          f"= {gap[i, j] * 1e6:.2f} um at theta = {np.degrees(theta[i]):.0f} deg, y = "
                          f"{y[j] * 1e3:.1f} mm); the gap must stay > 0")


def _written(raw, dotted):
    sec, _, k = dotted.partition(".")
    return f"[{sec}]" if not k else f"{dotted}={raw[sec][k]!r}"


def _given(raw, dotted):
    sec, _, k = dotted.partition(".")
    body = raw.get(sec, {})
    return bool(body) if not k else (k in body)


def _shown(raw, dotted, v):
    """The value as the user wrote it, or the SI value of a default."""
    sec, key = dotted.split(".")
    body = raw.get(sec, {})
    return repr(body[key]) if key in body else f"{v:g}"


def _raw_value(raw, dotted):
    """The value as the user wrote it (None where it was not written)."""
    sec, key = dotted.split(".")
    body = raw.get(sec, {})
    return body.get(key) if isinstance(body, dict) else None


def _positive(out, raw, dotted, allow_zero=False):
    sec, key = dotted.split(".")
    v = out[sec][key]
    if v is None or not (v > 0 or (allow_zero and v == 0)):
        raise ConfigError(f"{dotted}={_shown(raw, dotted, v)}: expected a value {'>= 0' if allow_zero else '> 0'}")


def _check_physics(out, raw):
    """What the schema cannot say: ranges, and the relations between keys (each check names
    its key, the value and what is allowed)."""
    _check_engine(out, raw)
    _check_lubricant(out, raw)
    _check_operation(out, raw)
    _check_tolerances(out, raw)
    _check_compliance(out, raw)
    _check_combustion(out, raw)


def _model_keys(lub, choice, model, keys, meaning):
    """Whether ``lubricant.<choice>`` is ``model``, whose ``keys`` must then all be given (else
    none of them may be); ``meaning`` says what they are in the message."""
    if lub[choice] == model:
        missing = [k for k in keys if lub[k] is None]
        if missing:
            raise ConfigError(f"lubricant.{choice}={model!r}: needs lubricant.{', lubricant.'.join(missing)} "
                              f"({meaning})")
        return True
    if any(lub[k] is not None for k in keys):
        raise ConfigError(f"lubricant.{', '.join(keys)}: used by lubricant.{choice}={model!r}, which is not "
                          "chosen (set it, or leave them out)")
    return False


def _check_lubricant(out, raw):
    """The oil: its viscosity model (Vogel's keys and the temperatures it reads, Barus's
    coefficient) and its supply (a layer or a table, and where it feeds)."""
    lub, th = out["lubricant"], out["thermal"]
    mu = lub["viscosity"]
    if lub["viscosity_model"] == "constant" and mu is not None and not USUAL_VISCOSITY[0] <= mu <= USUAL_VISCOSITY[1]:
        bare = isinstance(_raw_value(raw, "lubricant.viscosity"), (int, float))
        _warn(f"lubricant.viscosity={mu:g} Pa s: outside {USUAL_VISCOSITY[0]:g} to {USUAL_VISCOSITY[1]:g} Pa s, "
              "an engine oil's from running hot to a cool start"
              + ("; a bare number is in Pa s: write the unit, e.g. \"5 mPa s\"" if bare else ""))
    if not 0.0 <= lub["pressure_viscosity"] <= MAX_PIEZOVISCOSITY:
        raise ConfigError(f"lubricant.pressure_viscosity={_shown(raw, 'lubricant.pressure_viscosity', lub['pressure_viscosity'])}: "
                          f"expected a Barus coefficient in [0, {MAX_PIEZOVISCOSITY * 1e9:g} 1/GPa] (oils: 5 to 40 1/GPa)")
    if _model_keys(lub, "viscosity_model", "vogel", ("vogel_a", "vogel_b", "vogel_c"),
                   "a [viscosity], b [K], c [temperature] of a exp(b / (T - c))"):
        _positive(out, raw, "lubricant.vogel_a")
        _positive(out, raw, "lubricant.vogel_b")
        for part in ("skirt", "bore"):
            if th[f"{part}_temperature"] is None and th[f"{part}_temperature_table"] is None:
                raise ConfigError(f"lubricant.viscosity_model='vogel': takes the film's temperature from "
                                  f"thermal.{part}_temperature (or {part}_temperature_table), which is not set; "
                                  "give the running temperatures, e.g. '150 degC'")
            T = th[f"{part}_temperature"]
            if T is not None and T <= lub["vogel_c"]:
                raise ConfigError(f"thermal.{part}_temperature={T:g} degC: at or below lubricant.vogel_c="
                                  f"{lub['vogel_c']:g} degC, where Vogel's law diverges")
    if _model_keys(lub, "shear_thinning", "cross", ("cross_ratio", "cross_shear_rate", "cross_exponent"),
                   "r, gamma_c [rate], m of mu [r + (1 - r)/(1 + (gamma/gamma_c)^m)]"):
        if not 0.0 < lub["cross_ratio"] <= 1.0:
            raise ConfigError(f"lubricant.cross_ratio={_shown(raw, 'lubricant.cross_ratio', lub['cross_ratio'])}: "
                              "expected the high-shear over the low-shear viscosity, in (0, 1] (multigrade oils: "
                              "0.6 to 0.9)")
        _positive(out, raw, "lubricant.cross_shear_rate")
        if not 0.0 < lub["cross_exponent"] <= 2.0:
            raise ConfigError(f"lubricant.cross_exponent={_shown(raw, 'lubricant.cross_exponent', lub['cross_exponent'])}: "
                              "expected Cross's m in (0, 2] (oils: 0.5 to 1)")
    if lub["supply_film"] is not None:
        _positive(out, raw, "lubricant.supply_film")
        if lub["supply_table"] is not None:
            raise ConfigError("lubricant.supply_film / lubricant.supply_table: give one of them (a layer, or a "
                              "layer over the cycle), not both")
    elif lub["supply_edges"] != "both" and lub["supply_table"] is None:
        raise ConfigError(f"lubricant.supply_edges={lub['supply_edges']!r}: says where "
                          "lubricant.supply_film feeds the film, which is not set (the skirt is flooded); "
                          "set lubricant.supply_film, e.g. '5 um', or lubricant.supply_table")


def _check_engine(out, raw):
    """The engine, piston, materials and skirt: the lengths and moduli positive, the geometry possible."""
    e, pi, sk = out["engine"], out["piston"], out["skirt"]
    if (e["stroke"] is None) == (e["crank_radius"] is None):
        raise ConfigError("engine.stroke / engine.crank_radius: give exactly one of them")
    if e["crank_radius"] is None:
        e["crank_radius"] = e["stroke"] / 2.0
    e["stroke"] = 2.0 * e["crank_radius"]
    for k in ("materials.skirt_modulus", "materials.liner_modulus", "engine.bore", "engine.crank_radius", "engine.rod_length", "piston.mass", "piston.pin_mass",
              "piston.inertia", "skirt.length", "skirt.clearance", "lubricant.viscosity", "operating.rpm",
              "surface.waviness_wavelength", "operating.intake_pressure", "combustion.heat_release",
              "surface.roughness", "surface.asperity_density", "surface.asperity_radius"):
        _positive(out, raw, k, allow_zero=k == "combustion.heat_release")
    _positive(out, raw, "surface.waviness_amplitude", allow_zero=True)
    for k in ("skirt_poisson", "liner_poisson"):
        if not 0.0 <= out["materials"][k] < 0.5:
            raise ConfigError(f"materials.{k}={out['materials'][k]:g}: expected a Poisson ratio in [0, 0.5)")
    if e["rod_length"] <= e["crank_radius"]:
        raise ConfigError(f"engine.rod_length={e['rod_length']:g} m: must exceed the crank radius {e['crank_radius']:g} m")
    if not 1.0 < e["compression_ratio"] <= MAX_COMPRESSION:
        raise ConfigError(f"engine.compression_ratio={e['compression_ratio']:g}: expected a ratio in "
                          f"(1, {MAX_COMPRESSION:g}]")
    L = sk["length"]
    if not 0.0 < pi["a"] < L:
        raise ConfigError(f"piston.a={_shown(raw, 'piston.a', pi['a'])}: the pin axis must lie on the skirt, "
                          f"0 < a < skirt.length={L * 1e3:g} mm")
    for k in ("pin_offset", "cg_offset"):
        if not abs(pi[k]) < e["bore"] / 2:
            raise ConfigError(f"piston.{k}={_shown(raw, 'piston.' + k, pi[k])}: off the piston; expected "
                              f"|{k}| < bore/2 = {e['bore'] * 500:g} mm")
    if not abs(pi["b"]) < L + e["bore"]:
        raise ConfigError(f"piston.b={_shown(raw, 'piston.b', pi['b'])}: the CG would lie off the piston; expected "
                          f"|b| < skirt.length + bore = {(L + e['bore']) * 1e3:g} mm")
    if not 0.0 <= sk["profile_center"] <= 1.0:
        raise ConfigError(f"skirt.profile_center={sk['profile_center']:g}: expected a fraction of the skirt's length "
                          "in [0, 1]")
    if sk["clearance"] >= e["bore"] / 20:
        raise ConfigError(f"skirt.clearance={sk['clearance']:g} m: implausibly large against bore {e['bore']:g} m; "
                          f"expected less than bore/20 = {e['bore'] * 50:g} mm"
                          + ("; a bare number is in metres: write the unit, e.g. \"30 um\""
                             if isinstance(_raw_value(raw, "skirt.clearance"), (int, float)) else ""))
    if sk["windows_asymmetric"] and out["numerics"]["domain"] != "full":
        raise ConfigError(f"skirt.windows_asymmetric={_raw_value(raw, 'skirt.windows_asymmetric')!r}: one-sided "
                          "windows need the full circumference; set numerics.domain = \"full\" (or give "
                          "mirrored windows in skirt.windows)")
    if not 0.0 <= sk["relief_start"] < sk["relief_end"] <= 180.0:
        raise ConfigError(f"skirt.relief_start/relief_end=({sk['relief_start']:g}, {sk['relief_end']:g}) deg: "
                          "expected 0 <= start < end <= 180")


def _check_operation(out, raw):
    """The grid, the crank step, the speed and the surface the contact model can take."""
    sk, nu = out["skirt"], out["numerics"]
    for k in ("grid_theta", "grid_axial"):
        if not MIN_GRID <= nu[k] <= MAX_GRID:
            raise ConfigError(f"numerics.{k}={nu[k]}: expected {MIN_GRID} to {MAX_GRID} nodes")
    for k, what in (("axial_grading", "the top cell over the bottom one"),
                    ("theta_grading", "the spacing at 180 deg over that at 0 deg")):
        if not 1.0 <= nu[k] <= MAX_GRADING:
            raise ConfigError(f"numerics.{k}={_shown(raw, f'numerics.{k}', nu[k])}: expected {what} in "
                              f"[1, {MAX_GRADING:g}] (1: uniform)")
    if nu["theta_grading"] != 1.0 and nu["domain"] == "full":
        raise ConfigError(f"numerics.theta_grading={_shown(raw, 'numerics.theta_grading', nu['theta_grading'])}: "
                          "grades the half domain toward the thrust line; the full domain (numerics.domain = "
                          "\"full\") is uniform around")
    step = nu["crank_step"]
    n = 720.0 / step if step > 0 else 0
    if step < MIN_CRANK_STEP or step > 10 or abs(n - round(n)) > 1e-9:
        raise ConfigError(f"numerics.crank_step={_shown(raw, 'numerics.crank_step', step)}: expected a step in "
                          f"[{MIN_CRANK_STEP:g}, 10] deg that divides 720")
    rpm = out["operating"]["rpm"]
    if not RPM_RANGE[0] <= rpm <= RPM_RANGE[1]:
        raise ConfigError(f"operating.rpm={_shown(raw, 'operating.rpm', rpm)}: expected {RPM_RANGE[0]:g} to "
                          f"{RPM_RANGE[1]:g} rpm")
    if not USUAL_RPM[0] <= rpm <= USUAL_RPM[1]:
        _warn(f"operating.rpm={rpm:g}: outside {USUAL_RPM[0]:g} to {USUAL_RPM[1]:g} rpm, where the model was checked")
    su = out["surface"]
    slope = 2.0 * np.pi * su["waviness_amplitude"] / su["waviness_wavelength"]
    if slope > MAX_SLOPE:
        most = MAX_SLOPE * su["waviness_wavelength"] / (2 * np.pi)      # the amplitude that slope allows
        raise ConfigError(f"surface.waviness_amplitude={_shown(raw, 'surface.waviness_amplitude', su['waviness_amplitude'])}: "
                          f"slope 2 pi Omega/lambda = {slope:.3g} against wavelength {su['waviness_wavelength'] * 1e6:g} um; "
                          f"the contact model needs at most {MAX_SLOPE:g} (Omega <= {most * 1e6:.3g} um)"
                          + (f", and an amplitude below skirt.clearance={sk['clearance'] * 1e6:g} um"
                             if sk["clearance"] < most else ""))
    if su["waviness_amplitude"] >= sk["clearance"]:
        # the crests would then interfere with the bore all round with the piston centred: the
        # contact law is one of crests that touch, and its pressures there are not physical
        raise ConfigError(f"surface.waviness_amplitude={su['waviness_amplitude'] * 1e6:g} um: not below the clearance "
                          f"skirt.clearance={sk['clearance'] * 1e6:g} um, so the waviness crests would interfere with "
                          "the bore all round; expected an amplitude below the clearance")


def _check_tolerances(out, raw):
    """The numerics' tolerances and fractions."""
    sk, nu = out["skirt"], out["numerics"]
    for k in ("reynolds_tol", "newton_tol", "periodic_tol", "elastic_tol"):
        if not 0 < nu[k] < 1:
            raise ConfigError(f"numerics.{k}={nu[k]!r}: expected a number in (0, 1)")
    from .engine.tolerances import ELASTIC_REYNOLDS_FACTOR

    # a film residual cannot fall below round-off, up to about 1e-16 N^2 relative on an N-node
    # side; refused well below that (a hundredth: the bound is rough, and only tolerances no
    # solve can reach are refused). An elastic run's film solves run ELASTIC_REYNOLDS_FACTOR
    # tighter than reynolds_tol.
    floor = 1e-18 * max(nu["grid_theta"], nu["grid_axial"]) ** 2 / (ELASTIC_REYNOLDS_FACTOR if nu["elastic"] else 1.0)
    if nu["reynolds_tol"] < floor:
        raise ConfigError(f"numerics.reynolds_tol={nu['reynolds_tol']:g}: below the round-off floor of the film "
                          f"solves on a {nu['grid_theta']}x{nu['grid_axial']} grid (about {floor:.2g}"
                          f"{', the elastic coupling solving 1000 times tighter' if nu['elastic'] else ''}); expected "
                          f"at least {floor:.2g}")
    if not 0 <= nu["contact_threshold"] < 1:
        raise ConfigError(f"numerics.contact_threshold={nu['contact_threshold']!r}: expected a fraction in [0, 1)")
    if not 0 < nu["contact_patch"] <= sk["length"]:
        raise ConfigError(f"numerics.contact_patch={nu['contact_patch'] * 1e3:g} mm: expected a length in "
                          f"(0, skirt.length = {sk['length'] * 1e3:g} mm]")
    if not 0 < nu["elastic_relax"] <= 1:
        raise ConfigError(f"numerics.elastic_relax={nu['elastic_relax']!r}: expected a number in (0, 1]")


def _check_compliance(out, raw):
    """The elastic bodies' model."""
    nu = out["numerics"]
    co = out["compliance"]
    for k in ("skirt_thickness", "liner_thickness", "boss_radius"):
        _positive(out, raw, f"compliance.{k}")
    _positive(out, raw, "compliance.liner_extension", allow_zero=True)
    if co["skirt_thickness"] >= out["engine"]["bore"] / 2:
        raise ConfigError(f"compliance.skirt_thickness={_shown(raw, 'compliance.skirt_thickness', co['skirt_thickness'])}: "
                          f"must be less than the skirt radius {out['engine']['bore'] / 2 * 1e3:g} mm")
    if not 0 < co["lowrank_tol"] < 1:
        raise ConfigError(f"compliance.lowrank_tol={co['lowrank_tol']!r}: expected a number in (0, 1)")
    if co["skirt"] == "rigid":
        raise ConfigError("compliance.skirt='rigid': expected 'builtin' or a matrix path; for a rigid skirt set "
                          "numerics.elastic = false")
    if co["layers"] < 1:
        raise ConfigError(f"compliance.layers={co['layers']}: expected at least 1")
    if nu["domain"] == "full" and nu["elastic"]:
        for part in ("skirt", "liner"):
            if co[part] not in ("builtin", "rigid"):
                raise ConfigError(f"compliance.{part}={co[part]!r}: an imported compliance lives on the half "
                                  "domain; numerics.domain = \"full\" takes the built-in FE model "
                                  f"(compliance.{part} = \"builtin\")")
    co["fe_grid"] = _grid_spec(co, "compliance.fe_grid", ("auto", "film"), "73x41", nu)
    nu["start_grid"] = _grid_spec(nu, "numerics.start_grid", ("auto", "none"), "37x21", nu)
    for k in ("max_newton", "max_cycles", "max_elastic"):
        if nu[k] < 1:
            raise ConfigError(f"numerics.{k}={nu[k]}: expected at least 1")


def _check_combustion(out, raw):
    """The gas-pressure model."""
    c = out["combustion"]
    if not GAMMA_RANGE[0] < c["gamma"] <= GAMMA_RANGE[1]:
        raise ConfigError(f"combustion.gamma={c['gamma']:g}: expected a ratio of specific heats in "
                          f"({GAMMA_RANGE[0]:g}, {GAMMA_RANGE[1]:.4g}]")
    if not 180.0 < c["ivc"] < 360.0 < c["evo"] < 540.0:
        raise ConfigError(f"combustion.ivc/evo=({c['ivc']:g}, {c['evo']:g}) deg: expected 180 < ivc < 360 < evo < 540")
    if not 0 <= c["premixed_fraction"] <= 1:
        raise ConfigError(f"combustion.premixed_fraction={c['premixed_fraction']:g}: expected a value in [0, 1]")
    for k in ("premixed_duration", "diffusion_duration"):
        if not c[k] > 0.0:
            raise ConfigError(f"combustion.{k}={_shown(raw, 'combustion.' + k, c[k])}: expected a burn duration "
                              "above 0 deg")
    for k in ("premixed_shape", "diffusion_shape"):
        # the Wiebe fraction 1 - exp(-a x^(m + 1)) rises from 0 only for m > -1
        if not c[k] > -1.0:
            raise ConfigError(f"combustion.{k}={c[k]:g}: expected a Wiebe shape m > -1 (usually 0 to 5)")
    if not c["wiebe_a"] > 0.0:
        raise ConfigError(f"combustion.wiebe_a={c['wiebe_a']:g}: expected a Wiebe efficiency a > 0 (6.9 burns "
                          "99.9% of the charge)")

_P_UNITS = {"pa": 1.0, "kpa": 1e3, "mpa": 1e6, "bar": 1e5}


_L_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6}
MAX_PIEZOVISCOSITY = 100e-9
"""The largest Barus coefficient a case may give [1/Pa]: oils lie at 5 to 40 1/GPa, and at 100
the skirt's few MPa already double the viscosity."""


def read_crank_csv(path, key, quantity, units):
    """A trace over the cycle: header ``crank_deg, <quantity>_<unit>`` (``units``: {unit: factor
    to SI}, lower case), angles increasing, covering the 720 deg cycle with no gap over 10 deg.
    Returns (deg, values in SI)."""
    shown = f"'crank_deg, {quantity}_<unit>'"
    rows = read_rows(path, f"{key}={path!r}", f"a CSV with header {shown}", ConfigError)
    if len(rows) < 3:
        raise ConfigError(f"{key}={path!r}: expected a header and at least 2 rows")
    header = [h.strip().lower() for h in rows[0]]
    if len(header) < 2 or "deg" not in header[0]:
        raise ConfigError(f"{key}={path!r}: its header ({len(header)} column(s)) does not start with a crank angle "
                          f"column; expected {shown}")
    unit = header[1].replace("[", "_").replace("]", "").replace(" ", "_").split("_")[-1]
    if unit not in units:
        raise ConfigError(f"{key}={path!r}: its {quantity} column (the second) names no unit; expected "
                          + ", ".join(f"{quantity}_{u}" for u in units))
    try:
        data = np.array([[float(r[0]), float(r[1])] for r in rows[1:]])
    except (ValueError, IndexError):
        raise ConfigError(f"{key}={path!r}: every row needs two numbers (crank angle, {quantity})") from None
    bad = ~np.isfinite(data).all(axis=1)
    if bad.any():
        raise ConfigError(f"{key}={path!r}: NaN or infinite value in row {int(np.argmax(bad)) + 2}")
    deg, p = data[:, 0], data[:, 1] * units[unit]
    steps = np.diff(deg)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise ConfigError(f"{key}={path!r}: crank angles must increase; row {i + 3} ({deg[i + 1]:g} deg) "
                          f"follows {deg[i]:g} deg")
    if deg[-1] - deg[0] > 720.0:
        raise ConfigError(f"{key}={path!r}: spans {deg[-1] - deg[0]:g} deg ({deg[0]:g} to {deg[-1]:g}); expected "
                          "one 720 deg cycle (the last sample before the first plus 720)")
    wrap = 720.0 - (deg[-1] - deg[0])
    gaps = np.append(steps, wrap)
    if np.max(gaps) > 10.0 + 1e-9:
        i = int(np.argmax(gaps > 10.0 + 1e-9))    # the first one
        raise ConfigError(f"{key}={path!r}: gap of {gaps[i]:g} deg after {deg[i]:g} deg; the trace must "
                          "cover the 720 deg cycle with samples at most 10 deg apart")
    return deg, p


def _supply_trace(path, key="lubricant.supply_table"):
    """The bore's oil layer over the cycle: header ``crank_deg, film_<unit>`` (m, mm, um), every
    value > 0 and at most 1 mm (a layer thicker than every gap floods the skirt)."""
    deg, film = read_crank_csv(path, key, "film", _L_UNITS)
    if np.any(film <= 0.0) or film.max() > 1e-3:
        i = int(np.argmax((film <= 0.0) | (film > 1e-3)))
        raise ConfigError(f"{key}={path!r}: a layer of {film[i] * 1e6:g} um in row {i + 2}; expected a "
                          "thickness > 0 and at most 1 mm (check the film column's unit)")
    return deg, film


def read_pressure_csv(path, key="operating.gas_pressure"):
    """A measured cylinder-pressure trace: header ``crank_deg, pressure_<unit>`` (unit Pa, kPa,
    MPa or bar), angles increasing, covering the 720 deg cycle with no gap over 10 deg."""
    if not os.path.exists(path):
        raise ConfigError(f"{key}={path!r}: no such file (expected 'wiebe' or a CSV path)")
    deg, p = read_crank_csv(path, key, "pressure", _P_UNITS)
    if np.any(p < 0):
        raise ConfigError(f"{key}={path!r}: negative absolute pressure in row {int(np.argmax(p < 0)) + 2}")
    if p.max() > MAX_GAS_PRESSURE:
        raise ConfigError(f"{key}={path!r}: {p.max() / 1e6:.3g} MPa in row {int(np.argmax(p)) + 2}, above the "
                          f"{MAX_GAS_PRESSURE / 1e6:g} MPa a cylinder holds; check the pressure column's unit")
    return deg, p

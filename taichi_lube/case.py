"""The typed case: one frozen dataclass per section of the case file, built once by ``config``.

Every value is in SI (m, kg, s, Pa, J), except the engine speed (rpm) and angles (degrees).
Each field carries its :class:`Spec` (unit dimension, default, documentation); ``SCHEMA``,
read by the validator and the documentation, is made from these fields, so a key is declared
in one place only. Lifetimes follow ROSS's grouping: a :class:`Case` is built once per
analysis and never changes; what changes per crank step lives in ``engine/state.py``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from .film.flow_factors import MODELS as FLOW_FACTOR_MODELS
from .solid.contact import LAWS as CONTACT_LAWS
from .film.problem import CAVITATION_MODELS

REQUIRED = object()


@dataclass(frozen=True)
class Spec:
    """How a key is read: ``kind`` is a unit dimension of ``units.to_si``, or ``int``, ``bool``,
    ``str``, ``lengths`` (a list of lengths), ``choice`` (one of ``choices``) or ``mu`` (a
    friction coefficient or 'ploughing')."""

    kind: str
    default: object = REQUIRED
    doc: str = ""
    choices: tuple = ()


def key(kind, default=REQUIRED, doc="", choices=()):
    """A case field: its Spec lives in the field's metadata (every field is set by config)."""
    return field(metadata={"spec": Spec(kind, default, doc, tuple(choices))})


CAVITATION = CAVITATION_MODELS
FLOW_FACTORS = tuple(FLOW_FACTOR_MODELS)


@dataclass(frozen=True)
class Engine:
    bore: float = key("length", doc="cylinder bore; the skirt radius R is bore/2")
    stroke: float = key("length", None, "piston stroke (give stroke or crank_radius)")
    crank_radius: float = key("length", None, "crank radius r = stroke/2")
    rod_length: float = key("length", doc="connecting-rod length l, centre to centre")
    compression_ratio: float = key("ratio", 18.0, "geometric compression ratio (gas model)")


@dataclass(frozen=True)
class Piston:
    mass: float = key("mass", doc="piston mass without pin")
    pin_mass: float = key("mass", doc="wrist-pin mass")
    inertia: float = key("inertia", doc="piston moment of inertia about its CG, pin axis direction")
    a: float = key("length", doc="skirt top to pin axis, along the axis")
    b: float = key("length", doc="skirt top to piston CG, along the axis")
    pin_offset: float = key("length", 0.0, "C_p: pin axis from piston axis, + toward anti-thrust")
    cg_offset: float = key("length", 0.0, "C_g: CG from piston axis, + toward anti-thrust")


@dataclass(frozen=True)
class Skirt:
    length: float = key("length", doc="skirt length L")
    clearance: float = key("length", doc="radial clearance c")
    profile: tuple = key("lengths", ["0 um"], "coefficients f_k of f(y) = sum f_k xi^k, "
                         "xi = (y - profile_center L)/L, degree <= 4")
    profile_center: float = key("ratio", 0.5, "where the barrel crown sits, as a fraction of L")
    relief_start: float = key("angle", 60.0, "theta_1: start of the pin-boss relief (no film)")
    relief_end: float = key("angle", 120.0, "theta_2: end of the pin-boss relief")
    profile_table: str = key("str", None, "the drawn axial profile, a CSV 'height_<unit>, drop_<unit>' "
                             "(height from the skirt top, radial drop from R); replaces profile")
    ovality: float = key("length", 0.0, "diametral ovality D_thrust - D_pin: radial drop (ovality/4)(1 - cos 2 theta)")
    ovality_table: str = key("str", None, "radial drop over (theta, height), a CSV 'theta_deg, height_<unit>, "
                             "drop_<unit>' on a full grid; adds to ovality")
    windows: tuple = key("windows", [], "regions without film (windows, cut-outs): "
                         "[[theta_1, theta_2, y_1, y_2], ...] with units, 0 <= theta <= 180 deg, on both "
                         "sides of the thrust plane (mirrored)")
    windows_asymmetric: tuple = key("windows360", [], "regions without film on one side only: as windows "
                                    "with 0 <= theta <= 360 deg, each where it is (numerics.domain = full)")

    def drop(self, y):
        """Axial profile f(y) [m] (the barrel), y [m] from the skirt top (docs/model.md eq. 4)."""
        return profile(self.profile, self.profile_center, self.length, y)


def profile(coefficients, center, length, y):
    """f(y) = sum f_k xi^k, xi = (y - center L)/L [m]."""
    xi = (np.asarray(y, float) - center * length) / length
    return sum(fk * xi ** k for k, fk in enumerate(coefficients))


@dataclass(frozen=True)
class Lubricant:
    viscosity: float = key("viscosity", doc="dynamic viscosity of the oil in the skirt film (viscosity_model "
                           "= constant)")
    viscosity_model: str = key("choice", "constant", "the oil's viscosity: constant (viscosity) or vogel "
                               "(vogel_a exp(vogel_b / (T - vogel_c)) at the film's temperature T, the mean of "
                               "[thermal]'s skirt and bore temperatures at each height)", ("constant", "vogel"))
    vogel_a: float = key("viscosity", None, "Vogel's a: the viscosity the law tends to when hot")
    vogel_b: float = key("ratio", None, "Vogel's b, in kelvin")
    vogel_c: float = key("temperature", None, "Vogel's c: the temperature at which the law diverges")
    pressure_viscosity: float = key("piezoviscosity", 0.0, "Barus's alpha: the viscosity grows as exp(alpha p) "
                                    "with the film pressure p (a mineral oil: 15 to 25 1/GPa); 0: none")
    shear_thinning: str = key("choice", "none", "a multigrade oil's loss of viscosity at high shear: none "
                              "(Newtonian) or cross (mu [r + (1 - r)/(1 + (gamma/gamma_c)^m)] at the film's "
                              "Couette shear rate gamma = |U|/h)", ("none", "cross"))
    cross_ratio: float = key("ratio", None, "Cross's r: the high-shear viscosity over the low-shear one, in (0, 1]")
    cross_shear_rate: float = key("rate", None, "Cross's gamma_c: the shear rate of half the loss")
    cross_exponent: float = key("ratio", None, "Cross's m, in (0, 2]")
    supply_film: float = key("length", None, "the oil layer on the bore that the film takes in at the "
                             "skirt's edges and relief, what the ring pack leaves (a starved or partly "
                             "flooded skirt, docs/cycle.md); none: flooded, every edge fully filled")
    supply_table: str = key("str", None, "the layer over the cycle instead of supply_film, a CSV "
                            "'crank_deg, film_<unit>' (unit m, mm or um) covering the 720 deg cycle, "
                            "periodic")
    supply_edges: str = key("choice", "both", "where supply_film feeds the film: both (both edges and the "
                            "relief) or top (the skirt's top edge, fed from the ring pack on the up-stroke; "
                            "the bottom edge and the relief flooded from the crankcase)", ("both", "top"))


@dataclass(frozen=True)
class Surface:
    waviness_amplitude: float = key("length", 0.0, "Omega: machining waviness amplitude")
    waviness_wavelength: float = key("length", 250e-6, "lambda: waviness wavelength")
    flow_factors: str = key("choice", "paper", "waviness flow factors in the film: paper (eq. 6), "
                            "sinusoidal (exact averages), smooth, or paper-printed-sign (eq. 6 with "
                            "the shear-flow term's sign as printed, for comparison)", FLOW_FACTORS)
    contact_law: str = key("choice", "paper", "the waviness contact law: paper (eq. 10 as printed), "
                           "westergaard (the exact mean gap of a sinusoid on a half-plane) or "
                           "paper-lambda (eq. 10 with the approach normalised by the wavelength) or "
                           "greenwood-tripp (the roughness's asperities on the waves); docs/model.md",
                           CONTACT_LAWS)
    roughness: float = key("length", 0.5e-6, "sigma: combined RMS roughness of skirt and bore "
                           "(greenwood-tripp contact, patir-cheng flow factors)")
    asperity_density: float = key("density", 160e6, "eta: asperity summits per area (greenwood-tripp)")
    asperity_radius: float = key("length", 500e-6, "beta: asperity summit radius (greenwood-tripp)")


@dataclass(frozen=True)
class Materials:
    skirt_modulus: float = key("pressure", 70e9, "Young's modulus of the skirt (aluminium alloy)")
    skirt_poisson: float = key("ratio", 0.33, "")
    liner_modulus: float = key("pressure", 120e9, "Young's modulus of the cylinder (grey cast iron)")
    liner_poisson: float = key("ratio", 0.26, "")


@dataclass(frozen=True)
class Friction:
    contact_mu: object = key("mu", "ploughing", "contact friction coefficient: 'ploughing' (2 Omega/lambda, "
                             "Bowden-Tabor) or a measured value, e.g. from `taichi-lube tribometer`")


@dataclass(frozen=True)
class Operating:
    rpm: float = key("speed", doc="engine speed")
    gas_pressure: str = key("str", "wiebe", "'wiebe' (built-in model) or a CSV path of crank "
                            "angle [deg] and pressure (unit in the header)")
    intake_pressure: float = key("pressure", 1e5, "cylinder pressure during gas exchange")

    @property
    def omega(self) -> float:
        """Crank speed [rad/s]."""
        return self.rpm * 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class Combustion:
    start: float = key("angle", 355.0, "start of combustion (firing TDC at 360 deg)")
    premixed_fraction: float = key("ratio", 0.15, "share of heat in the premixed Wiebe")
    premixed_duration: float = key("angle", 12.0, "")
    diffusion_duration: float = key("angle", 60.0, "")
    premixed_shape: float = key("ratio", 2.0, "Wiebe shape m of the premixed phase")
    diffusion_shape: float = key("ratio", 1.0, "Wiebe shape m of the diffusion phase")
    wiebe_a: float = key("ratio", 6.9, "Wiebe efficiency parameter a")
    heat_release: float = key("energy", 3400.0, "net heat released per cycle")
    gamma: float = key("ratio", 1.35, "ratio of specific heats, single zone")
    ivc: float = key("angle", 215.0, "intake valve closing")
    evo: float = key("angle", 490.0, "exhaust valve opening")


@dataclass(frozen=True)
class Numerics:
    grid_theta: int = key("int", 37, "film nodes over the half circumference 0..180 deg (the full domain "
                          "has twice its cells at the same spacing)")
    domain: str = key("choice", "half", "the film's domain: half (0..180 deg, mirrored about the thrust plane) "
                      "or full (0..360 deg, periodic: an asymmetric bore distortion or skirt; twice the nodes)",
                      ("half", "full"))
    grid_axial: int = key("int", 21, "film nodes along the skirt")
    axial_grading: float = key("ratio", 1.0, "the axial grid's first cell (at the skirt's top) over its last "
                               "(at the free lower edge, where the contact sits): 1 uniform; above 1, refined "
                               "toward the lower edge, smoothly (grid.graded_axis)")
    theta_grading: float = key("ratio", 1.0, "the circumferential spacing at the anti-thrust side (180 deg) "
                               "over that at the thrust line (0 deg), where the contact sits: 1 uniform; above 1, "
                               "refined toward the thrust line (grid.graded_arc; the half domain only)")
    crank_step: float = key("angle", 1.0, "crank-angle step; 720 must be a whole multiple")
    cavitation: str = key("choice", "jfo", "film cavitation model", CAVITATION)
    face_thickness: str = key("choice", "mean", "the film's cell faces: mean (each face's conductance the mean "
                              "of its two nodes') or interpolated (the conductance of the film thickness "
                              "interpolated to the face: a smaller error where the film narrows fast; "
                              "docs/model.md)", ("mean", "interpolated"))
    elastic: bool = key("bool", True, "elastic skirt and cylinder ([compliance]); false: rigid")
    elastic_tol: float = key("ratio", 1e-6, "deformation fixed point: max |G(d) - d| / clearance")
    elastic_relax: float = key("ratio", 1.0, "step of the deformation fixed point, in (0, 1]: 1 is the Newton "
                               "step of the film-response preconditioner; restarts halve it")
    max_elastic: int = key("int", 200, "film solves per deformation fixed point")
    deformation_load: str = key("choice", "total", "what deforms the bodies: total (film and contact "
                                "pressure act on both skirt and barrel, action and reaction) or paper "
                                "(the split of the paper's eqs. 5a-5b: the skirt under the film "
                                "pressure, the barrel under the contact pressure)", ("total", "paper"))
    time_scheme: str = key("choice", "bdf2", "time differences of the squeeze term and the equations of "
                           "motion: bdf2 (second order) or euler (backward Euler, docs/model.md's; first "
                           "order: the contact's share of the load then depends on the crank step, "
                           "docs/cycle.md)", ("bdf2", "euler"))
    reynolds_tol: float = key("ratio", 1e-7, "relative residual of each film solve")
    newton_tol: float = key("ratio", 1e-6, "normalised residual of the equations of motion (above the "
                            "film forces' noise, about reynolds_tol)")
    max_newton: int = key("int", 30, "Newton iterations per step")
    jacobian: str = key("choice", "carry", "Newton Jacobian of each step: carry (the last step's, "
                        "Broyden-updated, measured afresh when it stops paying) or fresh (finite "
                        "differences at every step: two more film evaluations)", ("carry", "fresh"))
    predictor: str = key("choice", "quadratic", "extrapolation in time that starts each step (the piston "
                         "position and the deformation): quadratic (fewer film solves than linear: "
                         "a nearer start) or linear", ("quadratic", "linear"))
    preconditioner: str = key("choice", "film", "the elastic coupling's preconditioner: film (the film's "
                              "linearised response, a Newton step) or local (its local estimate -3 p/h, "
                              "the reference path of benchmarks/bench_elastic.py)", ("film", "local"))
    max_cycles: int = key("int", 20, "cycles before giving up on periodicity")
    periodic_tol: float = key("ratio", 0.001, "periodicity: max |e(720) - e(0)| / clearance (looser, "
                              "the friction loss E_c is not yet settled)")
    start_grid: str = key("str", "auto", "where the cycles start: auto (grids above 777 nodes start from "
                          "the periodic cycle of a coarser grid, interpolated: every second node's where "
                          "that grid is above 777 nodes, itself started so, else the finest subsampling "
                          "within 777 nodes; coarser ones from rest), none (from rest), or NTxNY (that "
                          "grid's periodic cycle, from rest)")
    periodic_method: str = key("choice", "extrapolate", "how each cycle starts the next: plain (the last cycle's "
                               "end) or extrapolate (a secant step on the cycle-to-cycle map of the "
                               "eccentricities at 0 deg; it can settle on another periodic state where "
                               "contact makes the map far from linear: docs/cycle.md)", ("plain", "extrapolate"))
    contact_threshold: float = key("ratio", 0.01, "contact ranges: the crank steps where the contact load "
                                   "|F_c| exceeds this fraction of the cycle's largest, in [0, 1); 0 counts "
                                   "any node with P_c > 0")
    contact_patch: float = key("length", 0.01, "the side of the square patch over which p_c_patch, the peak "
                               "contact pressure that converges with the grid, is the largest mean "
                               "(the nodal p_c_max of a load along the free edge grows as the grid refines)")


@dataclass(frozen=True)
class Compliance:
    skirt: str = key("str", "builtin", "skirt compliance: 'builtin' (the FE model below) or the path of an "
                     "exported matrix (.npz with C, theta, y; or .mtx/.csv with skirt_nodes)")
    liner: str = key("str", "builtin", "barrel compliance: 'builtin', 'rigid' or a matrix path")
    skirt_nodes: str = key("str", None, "node CSV (theta_rad, y_m) of a .mtx/.csv skirt matrix")
    liner_nodes: str = key("str", None, "node CSV (theta_rad, y_m) of a .mtx/.csv barrel matrix")
    skirt_thickness: float = key("length", 6e-3, "skirt wall thickness (built-in FE model)")
    liner_thickness: float = key("length", 8e-3, "barrel wall thickness (built-in FE model)")
    liner_extension: float = key("length", 40e-3, "barrel modelled beyond each skirt edge, held at its ends")
    boss_radius: float = key("length", 30e-3, "pin boss: the fixed patch around the pin axis at 90 deg")
    layers: int = key("int", 1, "quadratic tetrahedra through each wall")
    fe_grid: str = key("str", "auto", "the FE model's surface grid: auto (the film grid up to 73x41 nodes, "
                       "above it every k-th film node within that size, interpolated onto the film grid), "
                       "film, or NTxNY (at most the film grid)")
    method: str = key("choice", "auto", "influence sums: auto (numpy BLAS on a CPU, the Taichi kernel on a GPU), "
                      "numpy, taichi or lowrank", ("auto", "numpy", "taichi", "lowrank"))
    lowrank_tol: float = key("ratio", 1e-3, "lowrank: spectral error sigma_r+1/sigma_1 of the truncation")


@dataclass(frozen=True)
class Output:
    dir: str = key("str", "taichi-lube-out", "output folder")
    fields: bool = key("bool", True, "write p, g, h fields of the last cycle to results.nc")


@dataclass(frozen=True)
class Bore:
    distortion: str = key("str", None, "the bore's radial deviation by Fourier order, a CSV 'height_<unit>, "
                          "order, cos_<unit>' (orders 0 to 12; + opens the gap), from an FE bore-distortion analysis")


@dataclass(frozen=True)
class Thermal:
    reference_temperature: float = key("temperature", 20.0, "temperature of the cold (drawn) dimensions")
    skirt_temperature: float = key("temperature", None, "running skirt temperature (default: the reference)")
    bore_temperature: float = key("temperature", None, "running bore temperature (default: the reference)")
    skirt_temperature_table: str = key("str", None, "skirt temperature over height, a CSV 'height_<unit>, "
                                       "temperature_degC'; replaces skirt_temperature")
    bore_temperature_table: str = key("str", None, "bore temperature over height, as skirt_temperature_table")
    skirt_expansion: float = key("expansion", 21e-6, "skirt's linear expansion coefficient (aluminium alloy)")
    bore_expansion: float = key("expansion", 11e-6, "bore's linear expansion coefficient (grey cast iron)")


SECTIONS = {"engine": Engine, "piston": Piston, "skirt": Skirt, "lubricant": Lubricant, "surface": Surface,
            "materials": Materials, "friction": Friction, "operating": Operating, "combustion": Combustion,
            "numerics": Numerics, "compliance": Compliance, "output": Output, "bore": Bore, "thermal": Thermal}

SCHEMA: dict[str, dict[str, Spec]] = {
    name: {f.name: f.metadata["spec"] for f in fields(cls)} for name, cls in SECTIONS.items()}
"""Every key of the case file by section: its unit dimension, default and meaning."""


@dataclass(frozen=True)
class Case:
    """A validated case (``config.load_config``), one typed section per table of the file."""

    engine: Engine
    piston: Piston
    skirt: Skirt
    lubricant: Lubricant
    surface: Surface
    materials: Materials
    friction: Friction
    operating: Operating
    combustion: Combustion
    numerics: Numerics
    compliance: Compliance
    output: Output
    bore: Bore
    thermal: Thermal
    raw: dict = field(repr=False)           # the case as written, overrides applied
    source: str = ""
    gas_table: tuple | None = field(default=None, repr=False)   # (deg, Pa) from a CSV
    supply_trace: tuple | None = field(default=None, repr=False)   # (deg, m): lubricant.supply_table

    @property
    def R(self) -> float:
        """Skirt radius [m]."""
        return self.engine.bore / 2.0

    def as_dict(self) -> dict:
        """The case in SI, JSON-ready (for result files)."""
        out = {}
        for name in SECTIONS:
            sec = asdict(getattr(self, name))
            out[name] = {k: list(v) if isinstance(v, tuple) else v for k, v in sec.items()}
        return out | {"source": self.source}

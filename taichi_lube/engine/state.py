"""Typed state of the cycle, by lifetime: per crank angle (:class:`Crank`), carried from step to
step (:class:`StepState`), and per evaluation of the residual (:class:`Evaluation`, :class:`Loads`).

Units SI; crank angles in degrees (0..720, firing TDC at 360); eccentricities ``e = (e_t, e_b)``
[m], + toward the anti-thrust side; fields (n_theta, n_y) on the skirt grid (``film/skirt.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Crank:
    """The imposed motion and gas load at one crank angle."""

    deg: float          # crank angle [deg]
    s: float            # piston's distance below TDC [m]
    v: float            # piston's upward speed [m/s]: the barrel's speed along +y in the piston frame
    z_ddot: float       # piston's axial acceleration [m/s^2], + up
    phi: float          # rod angle [rad]
    p_gas: float        # cylinder pressure [Pa], absolute
    F_G: float          # axial gas force on the crown [N], + up


@dataclass(frozen=True, kw_only=True)
class StepState:
    """What a step needs from the last ones: the motion for the backward differences and the
    predictor, the film for the squeeze term and the JFO mass, and warm starts."""

    e1: np.ndarray                  # e at n-1 [m]
    e2: np.ndarray                  # e at n-2
    e3: np.ndarray | None           # e at n-3 (None until known): the quadratic predictor
    h: np.ndarray                   # film at n-1 [m] (squeeze)
    g: np.ndarray                   # fill fraction at n-1 (JFO mass)
    p: np.ndarray                   # film pressure at n-1 [Pa] (warm start)
    d_s: np.ndarray                 # skirt opening at n-1 [m]
    d_s2: np.ndarray | None         # skirt opening at n-2, n-3 (None until known): the
    d_s3: np.ndarray | None         # deformation's predictor
    d_c: np.ndarray                 # barrel opening at n-1 [m]
    P_c: np.ndarray                 # contact pressure at n-1 [Pa] (warm start)
    h2: np.ndarray | None = None    # film and fill at n-2 (None until known): the BDF2 squeeze
    g2: np.ndarray | None = None

    @classmethod
    def at_rest(cls, h0) -> "StepState":
        """The piston centred and at rest, a full film ``h0`` without pressure or deformation."""
        z = np.zeros_like(h0)
        return cls(e1=np.zeros(2), e2=np.zeros(2), e3=None, h=h0, g=np.ones_like(h0), p=z, d_s=z, d_s2=None,
                   d_s3=None, d_c=z, P_c=z)

    def advance(self, e, h, g, p, d_s, d_c, P_c) -> "StepState":
        """The state after a step that ended at ``e`` with this film and deformation."""
        return StepState(e1=e, e2=self.e1, e3=self.e2, h=h, g=g, p=p, d_s=d_s, d_s2=self.d_s, d_s3=self.d_s2, d_c=d_c,
                         P_c=P_c, h2=self.h, g2=self.g)


@dataclass(frozen=True)
class Evaluation:
    """The film state at one trial position: deformed film ``h`` [m], the film solution, the
    contact pressure ``P_c`` [Pa], the deformation ``d = d_s + d_c`` [m] (0 for a rigid skirt)
    and the film solves it took."""

    h: np.ndarray
    sol: object             # film.ReynoldsSolution
    P_c: np.ndarray
    d: np.ndarray
    elastic_iters: int = 0


@dataclass(frozen=True)
class CoupledState:
    """The elastic film's solution at the last evaluated position: the next evaluation's warm
    start (skirt and barrel openings d_s, d_c [m], contact and film pressure [Pa], fill)."""

    d_s: np.ndarray
    d_c: np.ndarray
    P_c: np.ndarray
    p: np.ndarray
    g: np.ndarray

    @classmethod
    def of_step(cls, state: StepState) -> "CoupledState":
        return cls(state.d_s, state.d_c, state.P_c, state.p, state.g)


@dataclass(frozen=True)
class SkirtMemory:
    """What the skirt model carries from one evaluation to the next, as a value: each
    evaluation takes one and returns the next, and the stepper keeps the one it may go back to
    (the position a line search started from, a step's start). Empty for a rigid skirt.

    ``warm``: the last evaluation's coupled solution (the next one's warm start); ``anchor``:
    the last evaluated position and its skirt opening (where the deformation's predictions
    start); ``sens``: d(d_s)/de (n, 2) [m/m], measured by the Jacobian's differences, secant-
    updated between; ``first``: the next evaluation is its step's first (its prediction is
    extrapolated in time, and it does not secant-update ``sens``)."""

    warm: CoupledState | None = None
    anchor: Anchor | None = None
    sens: np.ndarray | None = None
    first: bool = False

    @property
    def opening(self):
        """The gap opening d_s + d_c [m] of the last evaluation (0: none, or a rigid skirt)."""
        return 0.0 if self.warm is None else self.warm.d_s + self.warm.d_c

    def openings(self, state: StepState):
        """(d_s, d_c) [m] the next step's state carries: the last evaluation's, else ``state``'s."""
        w = self.warm
        return (w.d_s, w.d_c) if w is not None else (state.d_s, state.d_c)


@dataclass(frozen=True)
class Anchor:
    """A solved position ``e`` [m] and the skirt opening ``d_s`` [m] there: where the
    deformation's predictions start from."""

    e: np.ndarray
    d_s: np.ndarray


@dataclass(frozen=True)
class Loads:
    """Film and contact loads of one evaluation (``film.skirt.FilmLoads``, ``solid.contact.ContactLoads``)."""

    film: object
    contact: object


@dataclass(frozen=True)
class StepInfo:
    """How a step was solved."""

    crank: Crank
    newton_iters: int
    solves: int             # film solves
    residual: float         # normalised residual of the equations of motion reached
    euler: bool = False     # a failed BDF2 step retaken by backward Euler


@dataclass(frozen=True)
class StepOutcome:
    """A solved step: the eccentricities ``e`` [m] at its end, the evaluation and loads there,
    how it was solved, and what the next step starts from besides the StepState: the skirt
    model's memory and the Jacobian of the equations of motion (carried, Broyden-updated)."""

    e: np.ndarray
    ev: Evaluation
    loads: Loads
    info: StepInfo
    memory: SkirtMemory
    J: np.ndarray | None

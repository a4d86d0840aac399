"""Settings the examples, the tests and the benchmarks share.

- ``COARSE``: a 19x11 film grid and 4 deg steps, for quick runs (tests, ``--coarse``).
- ``RIGID``: the rigid-skirt calibration of the speed and amplitude studies (the README's
  Tables 1-3): no elasticity, and the 5 um barrel drop that brought the rigid no-contact film
  near the paper's 9.7 um, on a smooth skirt. The default case is elastic, with a 10 um drop and
  Omega = 12 um.
"""

COARSE = {"numerics.crank_step": 4, "numerics.grid_theta": 19, "numerics.grid_axial": 11}
RIGID = {"numerics.elastic": False, "skirt.profile": ["0 um", "0 um", "20 um"], "surface.waviness_amplitude": "0 um"}
# The default case's skirt and oil before the Table 1 fit (docs/validation.md, the calibrated
# baseline): a symmetric 10 um barrel drop and 10 mPa s, chosen on the mixed case. Its smooth
# skirt's bottom corner closes at 600 rpm.
DROP_10UM = {"skirt.profile": ["0 um", "0 um", "40 um"], "skirt.profile_center": 0.5, "lubricant.viscosity": "10 mPa s"}
# The whole default case before the fit, with eq. 6's flow factors (``--pre-fit``): the studies
# in docs/validation.md after "The calibrated baseline" were measured on it
PRE_FIT = {**DROP_10UM, "surface.flow_factors": "paper"}


def from_argv(argv):
    """Overrides from the flags ``--coarse``, ``--pre-fit`` and ``--rigid`` (default: the default
    elastic case)."""
    over = dict(COARSE) if "--coarse" in argv else {}
    if "--pre-fit" in argv:
        over.update(PRE_FIT)
    if "--rigid" in argv:
        over.update(RIGID)
    return over

"""The oil's viscosity from temperature (``lubricant.viscosity_model = "vogel"``). The film's
side, a viscosity field, is checked on the slider with a viscosity that varies along it
(tests/validation/test_closed_forms.py); here the law, the case keys and the cycle."""

import numpy as np
import pytest

from taichi_lube import ConfigError, load_config
from taichi_lube.film.viscosity import vogel

# a 15W-40's Vogel fit through 15, 9 and 6 mPa s at 90, 110 and 130 degC (docs/inputs.md)
OIL = {"lubricant.viscosity_model": "vogel", "lubricant.vogel_a": "0.17650 mPa s", "lubricant.vogel_b": 683.854,
       "lubricant.vogel_c": "-63.934 degC"}


def hot(T):
    """The running temperatures at ``T`` (a string), the reference there too: no thermal growth."""
    return {"thermal.skirt_temperature": T, "thermal.bore_temperature": T, "thermal.reference_temperature": T}


def test_the_vogel_fit_passes_through_its_points():
    a, b, c = 0.17650e-3, 683.854, -63.934
    assert vogel([90.0, 110.0, 130.0], a, b, c) == pytest.approx([15e-3, 9e-3, 6e-3], rel=1e-4)


def test_the_isoviscous_limit_is_the_constant_viscosity_run(shared_simulate):
    """Vogel with b -> 0 is the constant a: the run on the viscosity field is the run on the
    constant, to round-off."""
    from conftest import COARSE

    flat = {**OIL, "lubricant.vogel_b": 1e-12, **hot("130 degC")}
    field = shared_simulate(load_config(**COARSE, **flat))
    const = shared_simulate(load_config(**COARSE, **{"lubricant.viscosity": "0.17650 mPa s"}))
    for name in ("h_min", "F_h", "F_f"):
        assert np.allclose(field.array(name), const.array(name), rtol=1e-9, atol=0), name


def test_a_hotter_film_is_thinner(shared_simulate):
    """The same oil at 110 and 150 degC (9 and 4.3 mPa s): the hotter film carries the side
    load on a thinner film and shears less."""
    from conftest import COARSE

    warm = shared_simulate(load_config(**COARSE, **OIL, **hot("110 degC"))).summary()
    hotter = shared_simulate(load_config(**COARSE, **OIL, **hot("150 degC"))).summary()
    assert hotter["h_min_um"] < warm["h_min_um"] and hotter["E_h_J"] < warm["E_h_J"]


@pytest.mark.parametrize("over, match", [
    ({"lubricant.viscosity_model": "vogel"}, "needs lubricant.vogel_a, lubricant.vogel_b, lubricant.vogel_c"),
    ({**OIL}, "thermal.skirt_temperature"),
    ({**OIL, **hot("-70 degC")}, "at or below lubricant.vogel_c"),
    ({"lubricant.vogel_a": "1 mPa s"}, "viscosity_model='vogel', which is not chosen"),
    ({**OIL, "lubricant.vogel_b": -5, **hot("100 degC")}, "lubricant.vogel_b"),
])
def test_an_incomplete_or_impossible_vogel_oil_is_refused(over, match):
    with pytest.raises(ConfigError, match=match):
        load_config(**over)


def test_barus_thickens_the_film_and_zero_is_the_default(shared_simulate):
    """Barus's pressure-viscosity (``lubricant.pressure_viscosity``; the film's side against a
    shooting solution in tests/validation/test_closed_forms.py): the film's viscosity grows
    where it carries load, so the piston rides on a thicker film and the film shears more; at 0
    the run is the default one, bit for bit."""
    from conftest import COARSE

    base = shared_simulate(load_config(**COARSE))
    zero = shared_simulate(load_config(**COARSE, **{"lubricant.pressure_viscosity": "0 1/GPa"}))
    barus = shared_simulate(load_config(**COARSE, **{"lubricant.pressure_viscosity": "40 1/GPa"}))
    assert (zero.array("h_min") == base.array("h_min")).all()
    assert barus.array("h_min").min() > base.array("h_min").min()
    assert barus.summary()["E_h_J"] > base.summary()["E_h_J"]


@pytest.mark.parametrize("value, match", [("200 1/GPa", r"in \[0, 100 1/GPa\]"), ("-1 1/GPa", r"in \[0, 100"),
                                          ("20 GPa", "piezoviscosity unit")])
def test_a_barus_coefficient_out_of_range_is_refused(value, match):
    with pytest.raises(ConfigError, match=f"lubricant.pressure_viscosity.*{match}"):
        load_config(**{"lubricant.pressure_viscosity": value})


CROSS = {"lubricant.shear_thinning": "cross", "lubricant.cross_ratio": 0.6, "lubricant.cross_shear_rate": "2e5 1/s",
         "lubricant.cross_exponent": 0.8}


def test_cross_thinning_thins_the_film_and_r_1_is_newtonian(shared_simulate):
    """Cross's shear thinning (the film's side against a quadrature in
    tests/validation/test_closed_forms.py): with r = 1 the oil is Newtonian and the run is the
    default's bit for bit; at r = 0.6 with half the loss at 2e5 1/s (the skirt's film shears at
    1e5 to 1e6 1/s) the oil is thinner where it carries the load: the piston rides lower and the
    film shears less."""
    from conftest import COARSE

    base = shared_simulate(load_config(**COARSE))
    newtonian = shared_simulate(load_config(**COARSE, **{**CROSS, "lubricant.cross_ratio": 1.0}))
    thin = shared_simulate(load_config(**COARSE, **CROSS))
    for name in ("h_min", "F_h", "F_f"):
        assert (newtonian.array(name) == base.array(name)).all(), name
    assert thin.array("h_min").min() < base.array("h_min").min()
    assert thin.summary()["E_h_J"] < base.summary()["E_h_J"]


@pytest.mark.parametrize("over, match", [
    ({"lubricant.shear_thinning": "cross"}, "needs lubricant.cross_ratio, lubricant.cross_shear_rate"),
    ({**CROSS, "lubricant.cross_ratio": 1.5}, r"lubricant.cross_ratio=1.5.*\(0, 1\]"),
    ({**CROSS, "lubricant.cross_shear_rate": "-3 1/s"}, "lubricant.cross_shear_rate"),
    ({**CROSS, "lubricant.cross_shear_rate": "3 MPa"}, "rate unit"),
    ({**CROSS, "lubricant.cross_exponent": 0}, r"lubricant.cross_exponent=0.*\(0, 2\]"),
    ({"lubricant.cross_ratio": 0.7}, "shear_thinning='cross', which is not chosen"),
])
def test_an_incomplete_or_impossible_cross_oil_is_refused(over, match):
    with pytest.raises(ConfigError, match=match):
        load_config(**over)

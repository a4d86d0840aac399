"""The oil supply (``lubricant.supply_film``): the skirt fed the bore's oil layer at the nodes
held at ambient pressure. The film's side is checked on the starved slider's closed form
(tests/validation/test_closed_forms.py); here the case key and the cycle."""

import numpy as np
import pytest

from taichi_lube import ConfigError, load_config


def test_a_layer_thicker_than_every_gap_is_the_flooded_run(shared_simulate):
    """A layer above every gap of the skirt (its edges and relief included) fills every inlet:
    the run is the flooded one, bit for bit, the wetted share's series too."""
    from conftest import COARSE

    flooded = shared_simulate(load_config(**COARSE))
    fed = shared_simulate(load_config(**COARSE, **{"lubricant.supply_film": "5 mm"}))
    for name in ("h_min", "F_h", "F_f", "p_max", "wetted"):
        assert (fed.array(name) == flooded.array(name)).all(), name
    assert 0.0 < flooded.array("wetted").min() <= flooded.array("wetted").max() <= 1.0


def test_a_thin_layer_starves_the_skirt(shared_simulate):
    """A layer thinner than the clearance leaves less of the skirt in full film at every
    crank angle, and the same side load on less film: the piston runs closer to the bore,
    at a higher peak pressure."""
    from conftest import COARSE

    flooded = shared_simulate(load_config(**COARSE))
    fed = shared_simulate(load_config(**COARSE, **{"lubricant.supply_film": "15 um"}))
    w0, w1 = flooded.array("wetted"), fed.array("wetted")
    assert (w1 <= w0 + 1e-12).all() and w1.mean() < 0.5 * w0.mean()
    s = fed.summary()
    assert s["wetted_mean"] == pytest.approx(w1.mean()) and s["wetted_min"] == w1.min()
    assert fed.array("h_min").min() < flooded.array("h_min").min()
    assert fed.array("p_max").max() > flooded.array("p_max").max()


def test_a_layer_at_the_top_edge_alone_starves_less(shared_simulate):
    """``supply_edges = "top"``: the ring pack's layer feeds the top edge, the bottom edge and
    the relief stay flooded, so the skirt is in full film on more of its area than when the
    layer feeds every inlet, and on less than when flooded."""
    from conftest import COARSE

    both = shared_simulate(load_config(**COARSE, **{"lubricant.supply_film": "15 um"})).array("wetted")
    top = shared_simulate(load_config(**COARSE, **{"lubricant.supply_film": "15 um",
                                                   "lubricant.supply_edges": "top"})).array("wetted")
    flooded = shared_simulate(load_config(**COARSE)).array("wetted")
    assert both.mean() < top.mean() < flooded.mean()


def test_supply_edges_without_a_layer_is_refused():
    with pytest.raises(ConfigError, match="lubricant.supply_edges='top'.*lubricant.supply_film"):
        load_config(**{"lubricant.supply_edges": "top"})


def test_a_constant_table_is_the_constant_layer(shared_simulate, tmp_path):
    """``supply_table``, the layer over the cycle, read in its unit and interpolated
    periodically: a table of one layer in millimetres, unevenly sampled, runs as that layer
    (to round-off: 0.015 mm and 15 um differ in their last bit)."""
    from conftest import COARSE

    path = tmp_path / "layer.csv"
    path.write_text("crank_deg, film_mm\n0, 0.015\n7.5, 0.015\n15, 0.015\n"
                    + "".join(f"{d}, 0.015\n" for d in range(20, 720, 10)))
    table = shared_simulate(load_config(**COARSE, **{"lubricant.supply_table": str(path)}))
    layer = shared_simulate(load_config(**COARSE, **{"lubricant.supply_film": "15 um"}))
    for name in ("h_min", "F_h", "wetted"):
        assert np.allclose(table.array(name), layer.array(name), rtol=1e-8, atol=0), name


@pytest.mark.parametrize("text, match", [
    ("crank_deg, film\n0, 5\n360, 5\n", "names no unit"),
    ("crank_deg, film_um\n0, 5\n300, 5\n", "gap of"),
    ("crank_deg, film_um\n0, 5\n" + "".join(f"{d}, 0\n" for d in range(10, 720, 10)), "a layer of 0 um"),
])
def test_a_bad_supply_table_is_refused(tmp_path, text, match):
    path = tmp_path / "layer.csv"
    path.write_text(text)
    with pytest.raises(ConfigError, match=f"lubricant.supply_table.*{match}"):
        load_config(**{"lubricant.supply_table": str(path)})


def test_a_layer_and_a_table_together_are_refused(tmp_path):
    path = tmp_path / "layer.csv"
    path.write_text("crank_deg, film_um\n" + "".join(f"{d}, 5\n" for d in range(0, 720, 10)))
    with pytest.raises(ConfigError, match="supply_film / lubricant.supply_table"):
        load_config(**{"lubricant.supply_table": str(path), "lubricant.supply_film": "5 um"})


@pytest.mark.parametrize("value", ["0 um", "-3 um", "'thick'"])
def test_a_supply_that_is_not_a_positive_length_is_refused(value):
    with pytest.raises(ConfigError, match="lubricant.supply_film"):
        load_config(**{"lubricant.supply_film": value})

"""Scene-adaptive model choices: each auto rule on scenes that should and should not
trigger it, with the reason stored in the case."""
import pytest
from conftest import PAPER_TANK, make_raw

from solver.case import resolve

PAPER = {"tank": PAPER_TANK, "fill_height": 0.2998,
         "forcing": {"amplitude": 0.0092, "period": 0.9059, "ramp_periods": 15},
         "duration_periods": 85}


def paper(liquid, n, **model):
    return resolve(dict(PAPER, liquid=liquid, resolution=n, model=model))


@pytest.mark.parametrize("n", [40, 60, 80])
def test_boundary_rule_reproduces_the_paper_choices_at_its_resolutions(n):
    # seed paper: free-slip for water (its wall layer holds a fraction of a particle even at
    # N = 80), no-slip for the three oils
    assert paper("water", n).boundary == "free-slip"
    for oil in ("sunflower_oil", "castor_oil", "glycerin"):
        assert paper(oil, n).boundary == "no-slip", oil


def test_boundary_rule_follows_the_stokes_layer_damping_not_the_resolution():
    # no-slip where the wall layers damp the mode by >= 0.2 % (the oils), at any N;
    # free-slip for water (0.09 %)
    for n in (5, 40):
        assert paper("sunflower_oil", n).boundary == "no-slip"
        assert paper("water", n).boundary == "free-slip"
    c = paper("sunflower_oil", 5)
    assert "zeta_s" in c.decisions["boundary"] and "unresolved" in c.decisions["boundary"]
    assert "negligible" in paper("water", 5).decisions["boundary"]
    # a liquid between the two: the threshold decides (nu such that zeta_s straddles 0.2 %)
    thin, thick = paper({"density": 1000.0, "kinematic_viscosity": 2e-6}, 5), \
        paper({"density": 1000.0, "kinematic_viscosity": 1e-5}, 5)
    assert thin.boundary == "free-slip" and thick.boundary == "no-slip"
    # a user's choice always wins, and the decision says so
    c = paper("sunflower_oil", 5, boundary="free-slip")
    assert c.boundary == "free-slip" and "set by the user" in c.decisions["boundary"]


def test_les_only_where_the_reynolds_number_calls_for_it():
    assert paper("glycerin", 40).turbulence == "none"  # Re = 428: laminar, smooth
    for liquid in ("water", "sunflower_oil", "castor_oil"):  # Re >= 4943
        assert paper(liquid, 40).turbulence == "les", liquid
    assert "Re =" in paper("glycerin", 40).decisions["turbulence"]
    assert paper("glycerin", 40, turbulence="les").turbulence == "les"
    # a syrup-like inline liquid in the small tank: laminar
    c = resolve(make_raw(liquid={"density": 1300, "kinematic_viscosity": 5e-4}))
    assert c.turbulence == "none"


def test_roof_decision_uses_the_run_up_estimate():
    c = paper("water", 10)
    assert "may reach the roof" in c.decisions["roof"]
    rest = resolve(make_raw())  # tank at rest: the liquid stays at H
    assert "not expected" in rest.decisions["roof"]


def test_shifting_off_only_for_a_tank_at_rest():
    assert resolve(make_raw()).shifting is False
    assert resolve(make_raw(forcing={"amplitude": 0.002})).shifting is True
    assert resolve(make_raw(initial_wave={"mode": [1, 0], "amplitude": 0.003})).shifting is True

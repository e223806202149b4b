"""Scene-adaptive model choices (issue 6): each auto rule on scenes that should and should not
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


def test_boundary_rule_follows_resolution_and_says_why():
    # the same oil: wall layer invisible at N = 5 (0.05 dx), resolved at N = 40 (0.39 dx)
    coarse, fine = paper("sunflower_oil", 5), paper("sunflower_oil", 40)
    assert coarse.boundary == "free-slip" and fine.boundary == "no-slip"
    assert "H/sqrt(Re)" in coarse.decisions["boundary"] and "invisible" in coarse.decisions["boundary"]
    assert "0.25 dx" in fine.decisions["boundary"]
    # a user's choice always wins, and the decision says so
    c = paper("sunflower_oil", 5, boundary="no-slip")
    assert c.boundary == "no-slip" and "set by the user" in c.decisions["boundary"]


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

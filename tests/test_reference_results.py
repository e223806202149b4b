"""The committed reference results carry what the project promises about them."""
import os

import pandas as pd

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REF = os.path.join(ROOT, "reference_results")


def test_every_case_of_the_reference_campaign_rests_on_at_least_three_realizations():
    table = pd.read_csv(os.path.join(REF, "campaign", "tables", "dissipation.csv"))
    assert len(table) == 8 and (table["n_realizations"] >= 3).all()
    assert table["P_diss_ci95_W"].notna().all() and (table["status"] == "complete").all()
    runs = pd.read_csv(os.path.join(REF, "campaign", "tables", "realizations.csv"))
    assert len(runs) == table["n_realizations"].sum()


def test_the_reference_regime_map_is_planar_well_below_resonance():
    regimes = pd.read_csv(os.path.join(REF, "regimes", "tables", "regimes.csv"))
    assert os.path.getsize(os.path.join(REF, "regimes", "figures", "regime_map.png")) > 10_000
    low = regimes[(regimes["frequency_ratio"] <= 0.9)
                  & (regimes["amplitude_ratio"] == regimes["amplitude_ratio"].min())]
    assert len(low) >= 2 and (low["regime"] == "planar").all()

"""The seed paper's published numbers that the campaign's tables compare with."""
from __future__ import annotations

# Seed paper, Table II: P_diss [W] in the quasi-periodic regime, by liquid and N = H/dx.
PAPER_P_DISS = {
    "water": {40: 7.98, 60: 7.66, 80: 7.62},
    "sunflower_oil": {40: 5.61, 60: 5.79, 80: 5.88},
    "castor_oil": {40: 5.45, 60: 5.44, 80: 5.44},
    "glycerin": {40: 4.87, 60: 4.77, 80: 4.76},
}
# Seed paper, Table I as printed: mass [kg], nu [m^2/s], Delta E [J], Re (docs/model.md §9.4).
PAPER_TABLE1 = {
    "water": (104.1, 1.02e-6, 153.1, 253100.0),
    "sunflower_oil": (131.7, 4.99e-5, 138.9, 5155.0),
    "castor_oil": (93.9, 1.04e-4, 147.4, 2469.0),
    "glycerin": (100.3, 1.20e-3, 193.6, 214.8),
}
# The paper's free-surface instants (Fig. 3), in forcing periods.
PAPER_INSTANTS = (10.50, 20.50, 53.75, 58.00, 63.25)

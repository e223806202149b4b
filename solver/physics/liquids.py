"""Liquid table: name -> density [kg/m^3], kinematic viscosity [m^2/s], source.

Values of the seed paper (Pilloton et al., SPHERIC 2023, Table I), with the density corrected as
explained in docs/model.md §9.4: the printed mass column is permuted among the three oils, so the
densities are backed out of the printed reference energy dE = m g H / 2 (V = L^2 H = 0.10437 m^3).
The viscosities are the printed ones (25 degC).
"""

LIQUIDS = {
    "water": {
        "density": 997.0,
        "kinematic_viscosity": 1.02e-6,
        "source": "seed paper Table I (nu); density from dE = 153.1 J (docs/model.md §9.4)",
    },
    "sunflower_oil": {
        "density": 905.0,
        "kinematic_viscosity": 4.99e-5,
        "source": "seed paper Table I (nu); density from dE = 138.9 J (docs/model.md §9.4)",
    },
    "castor_oil": {
        "density": 960.0,
        "kinematic_viscosity": 1.04e-4,
        "source": "seed paper Table I (nu); density from dE = 147.4 J (docs/model.md §9.4)",
    },
    "glycerin": {
        "density": 1261.0,
        "kinematic_viscosity": 1.20e-3,
        "source": "seed paper Table I (nu); density from dE = 193.6 J (docs/model.md §9.4)",
    },
}

# The Reynolds numbers printed in the seed paper's Table I (they equal sqrt(gH) H / (2 nu), docs/model.md §9.4).
PAPER_REYNOLDS = {"water": 253100.0, "sunflower_oil": 5155.0, "castor_oil": 2469.0, "glycerin": 214.8}


def liquid_names():
    return sorted(LIQUIDS)

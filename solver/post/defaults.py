"""The defaults of a campaign's ``analysis`` keys (docs/campaign.md), written once: the analysis
functions take them as their keyword defaults, the study and the workflow's scripts read them.
workflow/schemas/config.schema.yaml gives Snakemake the same values (tests/test_architecture.py
checks that the two agree)."""

WINDOW_PERIODS = 20.0  # the late window of the tables, the regime and the force orbits [periods]
SWIRL_RATIO = 0.3  # swirl onset: amp(F_y)/amp(F_x) per period above this ...
SWIRL_PERSIST = 3  # ... for this many consecutive periods
QUASI_PERIODIC_TOLERANCE = 0.1  # a window whose mean input power differs from P_diss by more
# than this fraction of it is flagged (not quasi-periodic)

ANALYSIS_DEFAULTS = {"window_periods": WINDOW_PERIODS, "swirl_ratio": SWIRL_RATIO,
                     "swirl_persist": SWIRL_PERSIST,
                     "quasi_periodic_tolerance": QUASI_PERIODIC_TOLERANCE}

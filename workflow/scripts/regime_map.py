# Snakemake script: <prefix>/figures/regime_map.png from regimes.csv.
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

import pandas as pd

from solver.post import plots

plots.regime_map(pd.read_csv(sm.input[0]), sm.output[0])

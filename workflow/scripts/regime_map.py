# Snakemake script: <prefix>/figures/regime_map.png and frequency_response.png from regimes.csv.
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

import pandas as pd

from solver.post import plots

table = pd.read_csv(sm.input[0])
plots.regime_map(table, sm.output[0])
plots.frequency_response(table, sm.output[1])

# Snakemake script: <prefix>/figures/regime_map.png from regimes.csv.
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

import pandas as pd  # noqa: E402

from solver.post import plots  # noqa: E402

plots.regime_map(pd.read_csv(sm.input[0]), sm.output[0])

# Snakemake script: <results>/settings/tables/settings.{csv,md} from the settings matrix's
# dissipation table (solver/fidelity.py).
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

import pandas as pd  # noqa: E402

from solver.post.fidelity import recommendations, settings_markdown, settings_table  # noqa: E402

table = settings_table(pd.read_csv(sm.input[0]))
table.to_csv(sm.output.csv, index=False)
with open(sm.output.md, "w", encoding="utf-8") as fh:
    fh.write(settings_markdown(table, recommendations(table), sm.params.variants))

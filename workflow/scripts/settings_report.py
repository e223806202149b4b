# Snakemake script: <results>/settings/tables/settings.{csv,md} from the settings matrix's
# dissipation table (solver/post/fidelity.py).
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

import pandas as pd

from solver.post.fidelity import recommendations, settings_markdown, settings_table

table = settings_table(pd.read_csv(sm.input[0]))
table.to_csv(sm.output.csv, index=False)
with open(sm.output.md, "w", encoding="utf-8") as fh:
    fh.write(settings_markdown(table, recommendations(table), sm.params.variants))

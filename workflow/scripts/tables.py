# Snakemake script: <prefix>/tables/dissipation.{csv,md}, realizations.csv, regimes.csv, cases.csv.
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

import json

from solver.post.tables import (cases_table, dissipation_markdown, dissipation_table,
                                 realizations_table, regimes_table)

rows = [json.load(open(p, encoding="utf-8")) for p in sm.input]
realizations_table(rows).to_csv(sm.output.realizations, index=False)
df = dissipation_table(rows)
df.to_csv(sm.output.csv, index=False)
regimes_table(df).to_csv(sm.output.regimes, index=False)
with open(sm.output.md, "w", encoding="utf-8") as fh:
    fh.write(dissipation_markdown(df))
cases_table(sm.params.config).to_csv(sm.output.cases, index=False)

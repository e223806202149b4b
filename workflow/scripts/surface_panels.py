# Snakemake script: the free surface of every liquid at the paper's instants in one figure, laid
# out as the seed paper's Fig. 3 (rows: instants, columns: liquids; the finest resolution).
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

from solver.post import plots  # noqa: E402

panels = {}
for liquid, path in zip(sm.params.liquids, sm.input):
    for inst in sm.params.instants:
        snap = plots.snapshot_at(path, inst)
        if snap is not None:
            pos, _, t_T, case = snap
            panels[(inst, liquid)] = (pos, case, f"{plots.LABEL.get(liquid, liquid)}, "
                                                 f"N = {case['resolution']}: {t_T:.2f} T")
plots.free_surface_panels(panels, sm.params.instants, sm.params.liquids, sm.output[0])

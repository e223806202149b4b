# Snakemake script: the free surface of every liquid at the paper's instants in one figure, laid
# out as the seed paper's Fig. 3 (rows: instants, columns: liquids; the finest resolution).
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

from solver.post import plots

panels = {}
for liquid, path in zip(sm.params.liquids, sm.input):
    for inst in sm.params.instants:
        snap = plots.snapshot_at(path, inst)
        if snap is not None:
            pos, _, t_T, case = snap
            panels[(inst, liquid)] = (pos, case, f"{plots.LABEL.get(liquid, liquid)}, "
                                                 f"N = {case['resolution']}: {t_T:.2f} T")
plots.free_surface_panels(panels, sm.params.instants, sm.params.liquids, sm.output[0])

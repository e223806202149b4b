# Snakemake script: the free surface of every liquid at the paper's instants in one figure, laid
# out as the seed paper's Fig. 3 (rows: instants, columns: liquids; the finest resolution).
# Every configured instant has its row: an instant the run does not reach (a campaign shorter
# than the paper's instants, a failed run) is a panel that says where the run ends.
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

from solver.post import plots

panels, notes = {}, {}
for liquid, path in zip(sm.params.liquids, sm.input):
    end_T, status = plots.run_end(path)
    for inst in sm.params.instants:
        snap = plots.snapshot_at(path, inst)
        if snap is None:
            notes[(inst, liquid)] = plots.not_reached_note(inst, end_T, status)
            print(f"surface_panels: {liquid} at t = {inst:g} T: {notes[(inst, liquid)]}")
            continue
        pos, _, t_T, case = snap
        panels[(inst, liquid)] = (pos, case, f"{plots.LABEL.get(liquid, liquid)}, "
                                             f"N = {case['resolution']}: {t_T:.2f} T")
if not sm.params.instants:
    print("surface_panels: analysis.surface_instants is empty: the figure says so")
plots.free_surface_panels(panels, sm.params.instants, sm.params.liquids, sm.output[0], notes)

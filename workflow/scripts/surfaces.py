# Snakemake script: free-surface views of one run at the paper's instants (seed paper Fig. 3).
# (Only the instants within duration_periods are outputs; one the run does not reach, because
# it failed earlier, is a figure that says where the run ends.)
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

from pathlib import Path

from solver.post import plots

end_T, status = plots.run_end(sm.input[0])
for inst, out in zip(sm.params.instants, sm.output):
    snap = plots.snapshot_at(sm.input[0], inst)
    if snap is None:
        note = plots.not_reached_note(inst, end_T, status)
        print(f"surface_views: t = {inst:g} T: {note}")
        plots.text_figure(out, f"{Path(sm.input[0]).stem}: t = {inst:g} T\n{note}", size=(5, 2))
        continue
    pos, vel, t_T, case = snap
    plots.free_surface_view(pos, vel, t_T, case, out, f"{case['name']}: t = {inst:g} T",
                            style=sm.params.style)

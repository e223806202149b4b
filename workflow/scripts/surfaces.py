# Snakemake script: free-surface views of one run at the paper's instants (seed paper Fig. 3).
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from solver.post import plots  # noqa: E402

for inst, out in zip(sm.params.instants, sm.output):
    snap = plots.snapshot_at(sm.input[0], inst)
    if snap is None:
        fig, ax = plt.subplots(figsize=(5, 2))
        ax.axis("off")
        ax.text(0.5, 0.5, f"{Path(sm.input[0]).stem}: t = {inst:g} T\n"
                          "not reached (run ended or failed earlier)", ha="center", va="center")
        fig.savefig(out, dpi=100)
        plt.close(fig)
        continue
    pos, vel, t_T, case = snap
    plots.free_surface_view(pos, vel, t_T, case, out, f"{case['name']}: t = {inst:g} T",
                            style=sm.params.style)

# Snakemake script: free-surface views of one run at the paper's instants (seed paper Fig. 3).
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

import matplotlib  # noqa: E402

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

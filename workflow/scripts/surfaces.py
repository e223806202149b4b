# Snakemake script: free-surface views of one run at the paper's instants (seed paper Fig. 3).
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

import h5py  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from solver import plots  # noqa: E402

with h5py.File(sm.input[0], "r") as f:
    case = yaml.safe_load(f.attrs["case_yaml"])
    snaps = [(float(g.attrs["t"]), g) for g in f["snapshots"].values()]
    for inst, out in zip(sm.params.instants, sm.output):
        t_want = inst * case["period"]
        best = min(snaps, key=lambda s: abs(s[0] - t_want)) if snaps else None
        title = f"{case['name']}: t = {inst:g} T"
        if best is None or abs(best[0] - t_want) > 0.01 * case["period"]:
            fig, ax = plt.subplots(figsize=(5, 2))
            ax.axis("off")
            ax.text(0.5, 0.5, f"{title}\nnot reached (run ended or failed earlier)",
                    ha="center", va="center")
            fig.savefig(out, dpi=100)
            plt.close(fig)
            continue
        g = best[1]
        plots.free_surface_view(np.asarray(g["position"]), np.asarray(g["velocity"]),
                                best[0] / case["period"], case, out, title)

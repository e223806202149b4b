"""What the campaign's figures share (solver.post.plots, solver.post.surface_figures): the Agg
backend, the liquids' labels, and a figure that only says why it has nothing to draw."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

LABEL = {"water": "water", "sunflower_oil": "sunflower oil", "castor_oil": "castor oil",
         "glycerin": "glycerin"}


def text_figure(path, text, size=(6.0, 2.4)):
    """A figure that only says ``text``: what a figure shows when it has nothing to draw (every
    run failed before its first sample, no instant configured), instead of failing the job."""
    fig, ax = plt.subplots(figsize=size)
    ax.axis("off")
    ax.text(0.5, 0.5, text, ha="center", va="center", fontsize=9, wrap=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)

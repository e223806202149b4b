"""Free-surface figures (the seed paper's Fig. 3): the snapshot of a run nearest an instant, where
a run ends, and the reconstructed free surface drawn in the tank frame, one run or every liquid
at every instant. (solver.post.plots re-exports these names.)"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from solver.post.figure_base import LABEL, text_figure  # noqa: E402

SURFACE_STYLES = ("height", "particles")


def snapshot_at(path, instant, tolerance=0.01):
    """(position, velocity, t / T, case dict) of the snapshot of an output file nearest to
    ``instant`` periods, or None when none lies within ``tolerance`` periods of it."""
    import h5py
    import yaml
    with h5py.File(path, "r") as f:
        case = yaml.safe_load(f.attrs["case_yaml"])
        period = float(case["period"])
        best = None
        for g in (f["snapshots"].values() if "snapshots" in f else ()):
            d = abs(float(g.attrs["t"]) / period - instant)
            if best is None or d < best[0]:
                best = (d, g)
        if best is None or best[0] > tolerance:
            return None
        g = best[1]
        return (np.asarray(g["position"]), np.asarray(g["velocity"]),
                float(g.attrs["t"]) / period, case)


def run_end(path):
    """(t / T of the run's last sample, its status) of an output file: where a run ended, for
    the figures' 'not reached' notes (0.0 for a run without samples)."""
    import h5py
    import yaml
    with h5py.File(path, "r") as f:
        case = yaml.safe_load(f.attrs["case_yaml"])
        status = f.attrs.get("status", "")
        status = status.decode() if isinstance(status, bytes) else str(status)
        t = f["timeseries"]["t"][()] if "timeseries" in f and "t" in f["timeseries"] else ()
    return (float(t[-1]) / float(case["period"]) if len(t) else 0.0), status


def not_reached_note(instant, end_T, status):
    """The text of a free-surface panel without a snapshot at ``instant`` periods."""
    if instant > end_T + 0.01:
        how = "fails" if status == "failed" else "ends"
        return f"not reached: the run {how} at {end_T:.3g} T"
    return f"no snapshot stored within 0.01 T of it (the run ends at {end_T:.3g} T)"


def _tank_outline(ax, case):
    L, W, Ht = case["length"], case["width"], case["height"]
    for a, b in (((0, 0), (L, 0)), ((L, 0), (L, W)), ((L, W), (0, W)), ((0, W), (0, 0))):
        for z in (0.0, Ht):
            ax.plot([a[0], b[0]], [a[1], b[1]], [z, z], color="0.4", lw=0.6)
        ax.plot([a[0], a[0]], [a[1], a[1]], [0.0, Ht], color="0.4", lw=0.6)


def _frame(ax, case, labels=True):
    ax.set_xlim(0, case["length"])
    ax.set_ylim(0, case["width"])
    ax.set_zlim(0, case["height"])
    ax.set_box_aspect((case["length"], case["width"], case["height"]))
    if labels:
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
    else:
        ax.set_xticklabels([])
        ax.set_yticklabels([])
        ax.set_zticklabels([])


def draw_height_surface(ax, pos, case, vmax=None, field=None):
    """The reconstructed free surface (solver.surface: the gauges' column rule on the lattice's
    columns; ``field`` = its (xs, ys, heights) where already computed) as a shaded surface
    coloured by the elevation above the still level, inside the tank outline. Dry columns are
    drawn at the floor. Returns (elevation limit used, heights)."""
    from matplotlib.colors import LightSource

    from solver.sph.surface import case_height_field
    xs, ys, hf = field if field is not None else case_height_field(pos, case)
    z = np.where(np.isfinite(hf), hf, 0.0)
    eta = z - case["depth"]
    lim = vmax if vmax else max(float(np.max(np.abs(eta))), 1e-6)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    rgb = LightSource(azdeg=315, altdeg=40).shade(eta, cmap=plt.get_cmap("coolwarm"),
                                                  blend_mode="soft", vmin=-lim, vmax=lim)
    ax.plot_surface(X, Y, z, facecolors=rgb, rstride=1, cstride=1, linewidth=0,
                    antialiased=False, shade=False)
    _tank_outline(ax, case)
    return lim, hf


def free_surface_view(pos, vel, t_over_T, case, path, title="", style="height"):
    """Fig. 3 analogue, tank frame: ``style`` 'height' (default) draws the reconstructed free
    surface shaded and coloured by elevation (draw_height_surface); 'particles' every particle
    coloured by speed."""
    if style not in SURFACE_STYLES:
        raise ValueError(f"style: {style!r}; allowed: {', '.join(SURFACE_STYLES)}")
    fig = plt.figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot(projection="3d")
    if style == "height":
        lim, _ = draw_height_surface(ax, pos, case)
        sm = plt.cm.ScalarMappable(cmap="coolwarm", norm=plt.Normalize(-lim, lim))
        fig.colorbar(sm, ax=ax, shrink=0.6, label=r"$\eta$ = height - H [m]")
    else:
        speed = np.linalg.norm(vel, axis=1)
        sc = ax.scatter(pos[:, 0], pos[:, 1], pos[:, 2], c=speed, s=3, cmap="plasma")
        fig.colorbar(sc, ax=ax, shrink=0.6, label="|u| [m/s]")
    _frame(ax, case)
    ax.set_title(title or f"t = {t_over_T:.2f} T")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def free_surface_panels(panels, instants, liquids, path, notes=None):
    """Fig. 3 layout: one row per instant (in periods), one column per liquid, the reconstructed
    free surface in each (``panels[(instant, liquid)]`` = (pos, case, title) or None: 'not
    reached', or the text ``notes[(instant, liquid)]``); one colour scale for the whole figure
    (the largest elevation drawn). Without any instant, a figure that says so."""
    from solver.sph.surface import case_height_field
    notes = notes or {}
    if not instants:
        text_figure(path, "no free-surface instant: analysis.surface_instants is empty")
        return
    fields = {k: case_height_field(v[0], v[1]) for k, v in panels.items() if v is not None}
    lim = 1e-6
    for k, (_, _, hf) in fields.items():
        if np.isfinite(hf).any():
            lim = max(lim, float(np.nanmax(np.abs(hf - panels[k][1]["depth"]))))
    fig = plt.figure(figsize=(3.1 * len(liquids), 2.6 * len(instants)))
    for r, inst in enumerate(instants):
        for c, liquid in enumerate(liquids):
            ax = fig.add_subplot(len(instants), len(liquids), r * len(liquids) + c + 1,
                                 projection="3d")
            v = panels.get((inst, liquid))
            if v is None:
                ax.set_axis_off()
                why = notes.get((inst, liquid), "not reached")
                ax.text2D(0.5, 0.5, f"{LABEL.get(liquid, liquid)}\nt = {inst:g} T\n{why}",
                          transform=ax.transAxes, ha="center", va="center", fontsize=8,
                          wrap=True)
                continue
            draw_height_surface(ax, v[0], v[1], vmax=lim, field=fields[(inst, liquid)])
            _frame(ax, v[1], labels=False)
            ax.set_title(v[2], fontsize=8)
    fig.subplots_adjust(left=0.02, right=0.9, bottom=0.02, top=0.96, wspace=0.02, hspace=0.12)
    if fields:  # (no colour scale when no panel was reached)
        sm = plt.cm.ScalarMappable(cmap="coolwarm", norm=plt.Normalize(-lim, lim))
        cax = fig.add_axes([0.92, 0.3, 0.015, 0.4])
        fig.colorbar(sm, cax=cax, label=r"$\eta$ = height - H [m]")
    fig.savefig(path, dpi=100)
    plt.close(fig)

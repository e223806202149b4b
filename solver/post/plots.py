"""Campaign figures: the seed paper's Figs. 2-7 from our runs (Fig. 3, the free surface, is in
solver.post.surface_figures; its names are re-exported here).

Every function takes already-read runs: ``runs`` maps (liquid, N) to (series, case dict) as
returned by :func:`solver.post.runs.read_run`; figures are written with the Agg backend.
"""
from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from solver.physics.constants import G  # noqa: E402
from solver.post.defaults import WINDOW_PERIODS  # noqa: E402
from solver.post.figure_base import LABEL, text_figure  # noqa: E402,F401
from solver.post.orbits import ORBIT_QUANTILE, orbit_geometry  # noqa: E402
from solver.post.stages import transient_stages  # noqa: E402



def _grid(n):
    cols = 2 if n > 1 else 1
    rows = int(math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, 3.6 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def _liquids(runs):
    seen = []
    for liquid, _ in runs:
        if liquid not in seen:
            seen.append(liquid)
    return seen


def _finest(runs, liquid):
    ns = sorted(n for (l_, n) in runs if l_ == liquid)
    return ns[-1] if ns else None


def _ref_energy(case):
    m = case["rho0"] * case["length"] * case["width"] * case["depth"]
    return m, m * G * case["depth"] / 2


def save_figure(fig, path, dpi=120):
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def finish_log_panel(fig, ax, path):
    """Grid on both decades, legend, and save: the single-panel log-axis figures."""
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    save_figure(fig, path)


NO_RUNS = "no run to show: every run ended before its first sample (see the tables' status)"


def _per_liquid(runs, path, draw, legend_size=8):
    """One panel per liquid; ``draw(fig, ax, liquid)`` plots it and returns its title (a text
    figure without any run)."""
    liquids = _liquids(runs)
    if not liquids:
        text_figure(path, NO_RUNS)
        return
    fig, axes = _grid(len(liquids))
    for ax, liquid in zip(axes, liquids):
        ax.set_title(draw(fig, ax, liquid))
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=legend_size)
    save_figure(fig, path)


def _which(case):
    """', realization k' for a run of an ensemble (its name ends in _r{k}), else ''."""
    k = case.get("realization", 0) or 0
    return f", realization {k}" if str(case.get("name", "")).endswith(f"_r{k}") else ""


def _label(liquid, n, case):
    return f"{LABEL.get(liquid, liquid)}, N = {n}{_which(case)}"


def _finest_run(runs, liquid):
    n = _finest(runs, liquid)
    s, case = runs[(liquid, n)]
    return n, s, case, s["t"] / case["period"]


STAGE_NAMES = ("I", "II", "III", "IV")


def run_stages(s, case):
    """stages.transient_stages of one run's series (the criteria's defaults)."""
    return transient_stages(s["t"], s["E_M"], s["W_NF"], s["F_x"], s["F_y"], case["period"])


def energy_histories(runs, path):
    """Fig. 2 analogue: E_M(t)/Delta E per liquid, one line per resolution, and the ends of the
    transient's stages I-IV (stages.transient_stages) of the finest resolution as dotted lines."""
    def draw(fig, ax, liquid):
        ns = sorted(n for (l_, n) in runs if l_ == liquid)
        for n in ns:
            s, case = runs[(liquid, n)]
            _, de = _ref_energy(case)
            ax.plot(s["t"] / case["period"], (s["E_M"] - s["E_M"][0]) / de, lw=0.8,
                    label=f"N = {n}{_which(case)}")
        s, case = runs[(liquid, ns[-1])]
        st = run_stages(s, case)
        drawn = False
        for name in STAGE_NAMES:
            tb = st[f"t_{name}"]
            if tb == tb:
                ax.axvline(tb, color="0.3", lw=0.7, ls=":",
                           label=None if drawn else f"end of stage (N = {ns[-1]})")
                ax.annotate(name, (tb, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(-2, -2), textcoords="offset points", ha="right", va="top",
                            fontsize=7, color="0.3")
                drawn = True
        ax.set_xlabel("t / T")
        ax.set_ylabel(r"$(E_M - E_M(0)) / \Delta E$")
        return f"{LABEL.get(liquid, liquid)}: mechanical energy"
    _per_liquid(runs, path, draw)


def force_histories(runs, path):
    """Fig. 4 analogue: F_x and F_y over m g, finest resolution of each liquid."""
    def draw(fig, ax, liquid):
        n, s, case, tt = _finest_run(runs, liquid)
        m, _ = _ref_energy(case)
        ax.plot(tt, s["F_x"] / (m * G), lw=0.7, label="$F_x / mg$")
        ax.plot(tt, s["F_y"] / (m * G), lw=0.7, label="$F_y / mg$")
        ax.set_xlabel("t / T")
        ax.set_ylabel("force / (m g)")
        return f"{_label(liquid, n, case)}: horizontal force on the tank"
    _per_liquid(runs, path, draw)


def parallelogram_corners(geom, fx, fy, window_mask, quantile=ORBIT_QUANTILE):
    """The four corners (5 x 2, closed) of the orbit's parallelogram (orbits.orbit_geometry)
    from the window's samples, or None for a planar orbit (no lean)."""
    lean = geom["lean_deg"]
    if lean != lean:
        return None
    c = math.tan(math.radians(lean))
    x, y = fx[window_mask], fy[window_mask]
    ylo, yhi = np.quantile(y, quantile), np.quantile(y, 1 - quantile)
    u = x - c * y
    ulo, uhi = np.quantile(u, quantile), np.quantile(u, 1 - quantile)
    pts = [(ulo + c * ylo, ylo), (uhi + c * ylo, ylo), (uhi + c * yhi, yhi), (ulo + c * yhi, yhi)]
    return np.asarray(pts + pts[:1])


def sense_arrow(ax, fx, fy, window_mask):
    """An arrow on the last loop of the orbit, at its highest F_y, along the direction of travel."""
    idx = np.nonzero(window_mask)[0]
    if len(idx) < 4:
        return
    tail = idx[-max(4, len(idx) // 20):]  # about the last period of a 20-period window
    i = tail[int(np.argmax(fy[tail]))]
    j = min(i + 1, len(fx) - 1)
    if j == i:
        return
    ax.annotate("", xy=(fx[j], fy[j]), xytext=(fx[i], fy[i]),
                arrowprops={"arrowstyle": "-|>", "color": "crimson", "lw": 1.2,
                            "mutation_scale": 14})


def orbit_window(tt, case, window_periods):
    """(window in periods, note) of a run's force orbit: the last ``window_periods`` of the run,
    cut where the run ended before that window was over the forcing ramp (a failed run); 0 with
    a note when the run never left the ramp."""
    ramp = float(case.get("ramp_periods", 0.0) or 0.0)
    end = float(tt[-1]) if len(tt) else 0.0
    after_ramp = end - max(ramp, float(tt[0]) if len(tt) else 0.0)
    if after_ramp <= 0:
        return 0.0, f"no orbit: the run ends at {end:.3g} T, within the forcing ramp ({ramp:g} T)"
    if window_periods > after_ramp + 1e-9:
        return after_ramp, (f"the run ends at {end:.3g} T: its last {after_ramp:.3g} T after the "
                            f"ramp, not {window_periods:g} T")
    return float(window_periods), ""


def force_orbits(runs, path, window_periods=WINDOW_PERIODS):
    """Fig. 5 analogue: (F_x, F_y)/(m g) orbits coloured by t/T, finest resolution; the
    parallelogram of the last ``window_periods`` (orbits.orbit_geometry, dashed; shorter when the
    run ended earlier, none when it never left the forcing ramp, and the legend says so), an
    arrow in the sense of rotation (the signed-area measure) and the orbit measures."""
    def draw(fig, ax, liquid):
        n, s, case, tt = _finest_run(runs, liquid)
        m, _ = _ref_energy(case)
        fx, fy = s["F_x"] / (m * G), s["F_y"] / (m * G)
        seg = np.stack([np.column_stack([fx[:-1], fy[:-1]]), np.column_stack([fx[1:], fy[1:]])], 1)
        lc = LineCollection(seg, array=0.5 * (tt[:-1] + tt[1:]), cmap="viridis", lw=0.6)
        ax.add_collection(lc)
        ax.autoscale()
        fig.colorbar(lc, ax=ax, label="t / T")
        window, note = orbit_window(tt, case, window_periods)
        if window <= 0:
            ax.plot([], [], " ", label=note)
            ax.set_xlabel("$F_x / mg$")
            ax.set_ylabel("$F_y / mg$")
            return f"{_label(liquid, n, case)}: force orbit (seen from above)"
        if note:
            ax.plot([], [], " ", label=note)
        geom = orbit_geometry(s["t"], fx, fy, case["period"], window)
        win = tt >= tt[-1] - window
        corners = parallelogram_corners(geom, fx, fy, win)
        if corners is not None:
            ax.plot(corners[:, 0], corners[:, 1], "k--", lw=0.8,
                    label=f"last {window:.3g} T: height {geom['height']:.3f}, "
                          f"lean {geom['lean_deg']:+.1f} deg")
            sense_arrow(ax, fx, fy, win)
            ax.plot([], [], color="crimson", lw=1.2,
                    label=f"sense (area): {geom['sense_area']}; from lean: {geom['sense_lean']}")
        else:
            ax.plot([], [], " ", label=f"planar: height {geom['height']:.3f} (last "
                                      f"{window:.3g} T)")
        ax.set_xlabel("$F_x / mg$")
        ax.set_ylabel("$F_y / mg$")
        ax.set_aspect("equal", adjustable="datalim")
        return f"{_label(liquid, n, case)}: force orbit (seen from above)"
    _per_liquid(runs, path, draw, legend_size=6)


def energy_budget(runs, path):
    """Fig. 6 analogue: E_M - E_M(0), W_NF and E_diss (both routes) per liquid, finest N."""
    def draw(fig, ax, liquid):
        n, s, case, tt = _finest_run(runs, liquid)
        ax.plot(tt, s["E_M"] - s["E_M"][0], lw=0.8, label=r"$E_M - E_M(0)$")
        ax.plot(tt, s["W_NF"], lw=0.8, label=r"$W_{NF}$")
        ax.plot(tt, s["E_diss"], lw=0.8, label=r"$E_{diss}$ (sum of dissipation powers)")
        ax.plot(tt, s["E_diss_balance"], "--", lw=0.8, label=r"$W_{NF} - \Delta E_M$ (balance)")
        ax.set_xlabel("t / T")
        ax.set_ylabel("energy [J]")
        return f"{_label(liquid, n, case)}: energy budget"
    _per_liquid(runs, path, draw, legend_size=7)


def pdiss_vs_re(table, paper, path):
    """Fig. 7 analogue: P_diss against Re = sqrt(gH) H / nu (log x), one series per N, with the
    paper's Table II values (placed at the same Re definition).  With realizations the point is
    their mean and the bar its 95 % confidence interval (Student t); the legend says how many
    realizations each series rests on."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ok = table[table["P_diss_W"].notna()]
    for n, g in ok.groupby("N"):
        g = g.sort_values("Re")
        k = g["n_realizations"] if "n_realizations" in g else np.ones(len(g))
        ci = g["P_diss_ci95_W"].fillna(0.0) if "P_diss_ci95_W" in g else np.zeros(len(g))
        ks = sorted(set(int(x) for x in k))
        what = (f"K = {ks[0]}" if len(ks) == 1 else f"K = {ks[0]}-{ks[-1]}")
        ax.errorbar(g["Re"], g["P_diss_W"], yerr=ci, fmt="o-", capsize=3,
                    label=f"sph-slosh N = {n} ({what}" + (", mean and 95 % CI)" if ks[-1] > 1 else ")"))
    re_of = dict(zip(table["liquid"], table["Re"]))
    for n in (40, 60, 80):
        xs = [re_of[lq] for lq in paper if lq in re_of]
        ys = [paper[lq][n] for lq in paper if lq in re_of]
        if xs:
            order = np.argsort(xs)
            ax.plot(np.asarray(xs)[order], np.asarray(ys)[order], "s--", mfc="none",
                    label=f"paper N = {n} (one run)")
    ax.set_xscale("log")
    ax.set_xlabel(r"Re = $\sqrt{gH}\,H/\nu$")
    ax.set_ylabel(r"$P_{diss}$ [W]")
    ax.set_title("dissipation rate in the quasi-periodic window")
    finish_log_panel(fig, ax, path)


REGIME_STYLE = {"planar": ("o", "tab:blue"), "swirling": ("^", "tab:red"),
                "irregular": ("s", "tab:orange"), "mixed": ("D", "tab:purple"),
                "undetermined": ("x", "grey")}


def regime_map(table, path):
    """sigma/sigma1 on x, A/L on y, one marker per case (realizations pooled: the majority regime,
    'mixed' without a majority), one panel per liquid and N."""
    groups = list(table.groupby(["liquid", "N"]))
    fig, axes = _grid(len(groups))
    for ax, ((liquid, n), g) in zip(axes, groups):
        for regime, (marker, colour) in REGIME_STYLE.items():
            sel = g[g["regime"] == regime]
            if len(sel):
                ax.scatter(sel["frequency_ratio"], sel["amplitude_ratio"], marker=marker, s=70,
                           color=colour, label=regime, zorder=3)
        for _, r in g.iterrows():
            k = int(r["n_realizations"]) if np.isfinite(r["n_realizations"]) else 0
            if k > 1:
                ax.annotate(f"{r['swirl_fraction']:.2g}", (r["frequency_ratio"], r["amplitude_ratio"]),
                            textcoords="offset points", xytext=(0, 7), ha="center", fontsize=6)
        ax.axvline(1.0, color="k", lw=0.5, ls=":")
        ks = sorted(set(int(x) for x in g["n_realizations"] if np.isfinite(x)))
        ax.set_title(f"{LABEL.get(liquid, liquid)}, N = {n}: regimes (K = "
                     f"{'-'.join(map(str, ks[:1] + ks[-1:] if len(ks) > 1 else ks))})")
        ax.set_xlabel(r"$\sigma / \sigma_1$ (linear theory)")
        ax.set_ylabel("A / L")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    save_figure(fig, path)


def frequency_response(table, path):
    """P_diss against sigma/sigma1, one line per amplitude A/L, error bars the 95 % CI of the
    realizations' mean, the marker the case's regime; one panel per liquid and N (the sweep's
    response curve beside the regime map)."""
    groups = list(table.groupby(["liquid", "N"]))
    fig, axes = _grid(len(groups))
    for ax, ((liquid, n), g) in zip(axes, groups):
        seen = set()
        for i, (amp, ga) in enumerate(g.groupby("amplitude_ratio")):
            ga = ga.sort_values("frequency_ratio")
            colour = f"C{i}"
            err = np.nan_to_num(ga["P_diss_ci95_W"].to_numpy(dtype=float))
            ax.errorbar(ga["frequency_ratio"], ga["P_diss_W"], yerr=err, color=colour, lw=1,
                        capsize=3, label=f"A/L = {amp:g}")
            for regime, (marker, _) in REGIME_STYLE.items():
                sel = ga[ga["regime"] == regime]
                if len(sel):
                    ax.scatter(sel["frequency_ratio"], sel["P_diss_W"], marker=marker, s=45,
                               color=colour, edgecolor="k", linewidth=0.4, zorder=3)
                    seen.add(regime)
        for regime in (r for r in REGIME_STYLE if r in seen):  # the marker legend, colourless
            ax.scatter([], [], marker=REGIME_STYLE[regime][0], s=45, color="0.6", edgecolor="k",
                       linewidth=0.4, label=regime)
        ax.axvline(1.0, color="k", lw=0.5, ls=":")
        ax.set_title(f"{LABEL.get(liquid, liquid)}, N = {n}: P_diss vs forcing frequency",
                     fontsize=9)
        ax.set_xlabel(r"$\sigma / \sigma_1$ (linear theory)")
        ax.set_ylabel("P_diss [W]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    save_figure(fig, path)


# the free-surface figures (Fig. 3), in their own module; their names are plots' too
from solver.post.surface_figures import (SURFACE_STYLES, _frame, _tank_outline,  # noqa: E402,F401
                                         draw_height_surface, free_surface_panels,
                                         free_surface_view, not_reached_note, run_end,
                                         snapshot_at)

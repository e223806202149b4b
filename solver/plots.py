"""Campaign figures (issue 4): the seed paper's Figs. 2-7 from our runs.

Every function takes already-read runs: ``runs`` maps (liquid, N) to (series, case dict) as
returned by :func:`solver.campaign.read_run`; figures are written with the Agg backend.
"""
from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
import numpy as np  # noqa: E402

from .case import G  # noqa: E402

LABEL = {"water": "water", "sunflower_oil": "sunflower oil", "castor_oil": "castor oil",
         "glycerin": "glycerin"}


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


def _per_liquid(runs, path, draw, legend_size=8):
    """One panel per liquid; ``draw(fig, ax, liquid)`` plots it and returns its title."""
    liquids = _liquids(runs)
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


def energy_histories(runs, path):
    """Fig. 2 analogue: E_M(t)/Delta E per liquid, one line per resolution."""
    def draw(fig, ax, liquid):
        for n in sorted(n for (l_, n) in runs if l_ == liquid):
            s, case = runs[(liquid, n)]
            _, de = _ref_energy(case)
            ax.plot(s["t"] / case["period"], (s["E_M"] - s["E_M"][0]) / de, lw=0.8,
                    label=f"N = {n}{_which(case)}")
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


def force_orbits(runs, path):
    """Fig. 5 analogue: (F_x, F_y)/(m g) orbits coloured by t/T, finest resolution."""
    def draw(fig, ax, liquid):
        n, s, case, tt = _finest_run(runs, liquid)
        m, _ = _ref_energy(case)
        fx, fy = s["F_x"] / (m * G), s["F_y"] / (m * G)
        seg = np.stack([np.column_stack([fx[:-1], fy[:-1]]), np.column_stack([fx[1:], fy[1:]])], 1)
        lc = LineCollection(seg, array=0.5 * (tt[:-1] + tt[1:]), cmap="viridis", lw=0.6)
        ax.add_collection(lc)
        ax.autoscale()
        fig.colorbar(lc, ax=ax, label="t / T")
        ax.set_xlabel("$F_x / mg$")
        ax.set_ylabel("$F_y / mg$")
        ax.set_aspect("equal", adjustable="datalim")
        return f"{_label(liquid, n, case)}: force orbit (seen from above)"
    _per_liquid(runs, path, draw)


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


def free_surface_view(pos, vel, t_over_T, case, path, title=""):
    """Fig. 3 analogue: the particles in 3-D coloured by speed, tank frame."""
    fig = plt.figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot(projection="3d")
    speed = np.linalg.norm(vel, axis=1)
    sc = ax.scatter(pos[:, 0], pos[:, 1], pos[:, 2], c=speed, s=3, cmap="plasma")
    ax.set_xlim(0, case["length"])
    ax.set_ylim(0, case["width"])
    ax.set_zlim(0, case["height"])
    ax.set_box_aspect((case["length"], case["width"], case["height"]))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    fig.colorbar(sc, ax=ax, shrink=0.6, label="|u| [m/s]")
    ax.set_title(title or f"t = {t_over_T:.2f} T")
    save_figure(fig, path, dpi=110)

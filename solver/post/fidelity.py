"""Fidelity at coarse resolution: the settings comparison and the convergence campaign.

Both are campaign matrices (solver/post/matrix.py) with their own reports:

* **settings** (``snakemake settings``): every liquid at one coarse N, run with model variants; each
  variant's P_diss (mean of K realizations, 95 % confidence interval) is compared with the seed
  paper's N = 80 value, and the variant closest to it is named per liquid, with whether the
  difference from the default settings is beyond the realizations' spread.
* **convergence** (``snakemake convergence``): the paper's case at N = 5, 7, 10 (12), P_diss vs N
  with error bars, the observed order, the Richardson estimate and its GCI, and how far the
  finest N is from the paper.

Pure functions of tables; the Snakemake scripts in workflow/scripts call them.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd

from solver.post.convergence import richardson
from solver.post.paper import PAPER_P_DISS
from solver.post.tables import markdown_table

REFERENCE_N = 80  # the paper's finest resolution: the reference of every comparison here
# the regime of the paper's runs in their quasi-periodic window (its Sec. III-B: the swirl of
# stage IV for water and the oils, a planar wave for glycerin up to 150 periods)
PAPER_REGIME = {"water": "swirling", "sunflower_oil": "swirling", "castor_oil": "swirling",
                "glycerin": "planar"}


def paper_reference(liquid):
    return PAPER_P_DISS.get(liquid, {}).get(REFERENCE_N, math.nan)


# ----------------------------------------------------------------------------------------------
# Settings comparison
def settings_table(dissipation, base="default"):
    """One row per (liquid, variant): P_diss, its CI, the relative difference from the paper's
    N = 80 value and from the default settings, the cost relative to the default."""
    df = dissipation.copy()
    df["variant"] = df["variant"].fillna(base).replace("", base)
    rows = []
    for (liquid, n), g in df.groupby(["liquid", "N"], sort=False):
        ref = paper_reference(liquid)
        b = g[g["variant"] == base]
        b = b.iloc[0] if len(b) else None
        for _, r in g.iterrows():
            per_run = r["wall_seconds"] / max(1, r["n_realizations"])
            row = {"liquid": liquid, "N": int(n), "variant": r["variant"],
                   "K": int(r["n_realizations"]), "P_diss_W": r["P_diss_W"],
                   "P_diss_ci95_W": r["P_diss_ci95_W"], "P_diss_min_W": r["P_diss_min_W"],
                   "P_diss_max_W": r["P_diss_max_W"], "P_input_W": r["P_input_W"],
                   "P_model_W": r.get("P_model_W", math.nan),
                   "numerical_fraction": r.get("P_numerical_W", math.nan) / r["P_diss_W"],
                   "quasi_periodic": r["quasi_periodic"], "regime": r["regime"],
                   "P_diss_paper_N80_W": ref,
                   "rel_diff_paper_N80": (r["P_diss_W"] - ref) / ref if ref == ref else math.nan,
                   "wall_seconds_per_run": per_run, "status": r["status"]}
            if b is not None:
                row["change_vs_default"] = (r["P_diss_W"] - b["P_diss_W"]) / b["P_diss_W"]
                ci = r["P_diss_ci95_W"] + b["P_diss_ci95_W"]
                # unknown (None) without two realizations on each side: no interval to compare
                row["beyond_spread"] = (bool(abs(r["P_diss_W"] - b["P_diss_W"]) > ci)
                                        if np.isfinite(ci) else None)
                row["cost_vs_default"] = per_run / (b["wall_seconds"] / max(1, b["n_realizations"]))
            else:
                row.update(change_vs_default=math.nan, beyond_spread=None,
                           cost_vs_default=math.nan)
            rows.append(row)
    out = pd.DataFrame(rows)
    out["abs_rel_diff_paper_N80"] = out["rel_diff_paper_N80"].abs()
    return out


def recommendations(table, base="default"):
    """Per liquid: the variant closest to the paper's N = 80 value and the evidence."""
    out = {}
    for liquid, g in table.groupby("liquid", sort=False):
        g = g[g["status"] == "complete"]
        if not len(g):
            continue
        best = g.loc[g["abs_rel_diff_paper_N80"].idxmin()]
        b = g[g["variant"] == base]
        # the closest among the variants that do not get there by dissipating numerically: the
        # numerical share of P_diss at most 5 points above the default's
        share0 = float(b["numerical_fraction"].iloc[0]) if len(b) else math.nan
        fair = g[g["numerical_fraction"] <= share0 + 0.05] if share0 == share0 else g.iloc[0:0]
        fair_best = fair.loc[fair["abs_rel_diff_paper_N80"].idxmin()] if len(fair) else None
        out[liquid] = {
            "variant_not_numerical": fair_best["variant"] if fair_best is not None else None,
            "rel_diff_not_numerical": (float(fair_best["rel_diff_paper_N80"])
                                       if fair_best is not None else math.nan),
            "variant": best["variant"], "P_diss_W": float(best["P_diss_W"]),
            "rel_diff_paper_N80": float(best["rel_diff_paper_N80"]),
            "default_rel_diff_paper_N80": float(b["rel_diff_paper_N80"].iloc[0]) if len(b) else math.nan,
            "beyond_spread": (None if best.get("beyond_spread") is None
                              or pd.isna(best.get("beyond_spread"))
                              else bool(best.get("beyond_spread"))),
            "numerical_fraction": float(best.get("numerical_fraction", math.nan)),
            "default_numerical_fraction": (float(b["numerical_fraction"].iloc[0]) if len(b)
                                           else math.nan),
            "cost_vs_default": float(best.get("cost_vs_default", math.nan)),
        }
    return out


def settings_markdown(table, recs, variants, base="default"):
    n = sorted(set(int(x) for x in table["N"]))
    lines = [f"# Which settings bring coarse P_diss closest to the seed paper (N = {', '.join(map(str, n))})",
             "",
             f"Reference: the paper's Table II at N = {REFERENCE_N} (one run each). Each row is the "
             "mean of K realizations +- the 95 % confidence interval of the mean; `beyond_spread` "
             "says whether the change from the default settings exceeds the two intervals "
             "together (otherwise it is not distinguishable from the chaotic spread with these "
             "K). numerical_fraction: the share of P_diss from the numerical terms (density "
             "diffusion, shifting, wall terms: E_N) rather than the viscous and eddy-viscosity "
             "ones; a variant that gets closer to the paper by dissipating numerically is not "
             "better physics. Cost: wall time per run relative to the default (the first run of "
             "each kernel support also settles the lattice, ~5 % of a run here).", "",
             "Variants: " + "; ".join(f"`{k}` = {v}" for k, v in variants.items()), ""]
    show = table[["liquid", "variant", "K", "P_diss_W", "P_diss_ci95_W", "P_input_W",
                  "numerical_fraction", "rel_diff_paper_N80", "change_vs_default",
                  "beyond_spread", "cost_vs_default", "regime", "status"]]
    lines.append(markdown_table(show))
    lines += ["", "## Closest to the paper, per liquid", ""]
    for liquid, r in recs.items():
        lines.append(f"- **{liquid}**: `{r['variant']}`, P_diss {r['P_diss_W']:.3g} W, "
                     f"{100 * r['rel_diff_paper_N80']:+.0f} % from the paper's N = {REFERENCE_N} "
                     f"(default: {100 * r['default_rel_diff_paper_N80']:+.0f} %); "
                     + ("the change from the default is beyond the realizations' spread"
                        if r["beyond_spread"] is True else
                        "within the realizations' spread of the default"
                        if r["beyond_spread"] is False else
                        "no spread to compare with (fewer than two realizations)")
                     + (f", cost {r['cost_vs_default']:.2f}x" if r["cost_vs_default"] == r["cost_vs_default"] else "")
                     + (f"; numerical share of P_diss {100 * r['numerical_fraction']:.0f} % "
                        f"(default {100 * r['default_numerical_fraction']:.0f} %)"
                        if r["numerical_fraction"] == r["numerical_fraction"] else "")
                     + (f". Closest without a larger numerical share: `{r['variant_not_numerical']}` "
                        f"({100 * r['rel_diff_not_numerical']:+.0f} %)"
                        if r.get("variant_not_numerical") else ""))
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------------------------
# Convergence campaign
def convergence_table(dissipation):
    """One row per (liquid, N) with the pooled P_diss, then per liquid the observed order,
    the Richardson estimate and the GCI from the three finest N (columns repeated per row)."""
    df = dissipation[dissipation["variant"].isna() | (dissipation["variant"] == "")].copy() \
        if "variant" in dissipation else dissipation.copy()
    rows = []
    for liquid, g in df.groupby("liquid", sort=False):
        g = g.sort_values("N")
        done = g[(g["status"] == "complete") & np.isfinite(g["P_diss_W"])]
        # one row per N for the order: where a refined run and a full run share an N, the full
        # one (a refined row is marked in the table: refined_from_N)
        done = done.assign(_refined=_refined_from(done).notna()).sort_values(
            ["N", "_refined"]).drop_duplicates("N").drop(columns="_refined")
        supports = (done.sort_values("N", ascending=False)["kernel_support"].head(3)
                    if "kernel_support" in done else pd.Series(dtype=float))
        mixed = supports.nunique() > 1
        # a flow that changes regime between the three finest N (planar -> swirling) is not one
        # converging solution: no order, no extrapolation
        regimes = (done.sort_values("N", ascending=False)["regime"].head(3).astype(str)
                   if "regime" in done else pd.Series(dtype=str))
        regime_change = regimes.nunique() > 1
        if len(done) >= 3 and not mixed and not regime_change:
            rich = richardson(1.0 / done["N"].values, done["P_diss_W"].values)
        else:
            rich = {"p": math.nan, "f_extrapolated": math.nan, "gci_fine": math.nan,
                    "oscillatory": False}
        rich["mixed_supports"] = bool(mixed)
        rich["regime_change"] = bool(regime_change)
        ref = paper_reference(liquid)
        for _, r in g.iterrows():
            rf = _refined_from(r)
            rows.append({"liquid": liquid, "N": int(r["N"]), "K": int(r["n_realizations"]),
                         "status": r["status"], "Re": r.get("Re", math.nan),
                         "kernel_support": r.get("kernel_support", math.nan),
                         "sigma_ratio_numerical": r.get("sigma_ratio_numerical", math.nan),
                         "P_diss_W": r["P_diss_W"],
                         "P_diss_ci95_W": r["P_diss_ci95_W"], "P_diss_min_W": r["P_diss_min_W"],
                         "P_diss_max_W": r["P_diss_max_W"], "P_input_W": r["P_input_W"],
                         "quasi_periodic": r["quasi_periodic"], "regime": r["regime"],
                         "P_diss_paper_N80_W": ref,
                         "rel_diff_paper_N80": (r["P_diss_W"] - ref) / ref,
                         "observed_order": rich["p"], "oscillatory": rich["oscillatory"],
                         "mixed_supports": rich["mixed_supports"],
                         "regime_change": rich["regime_change"],
                         "P_diss_richardson_W": rich["f_extrapolated"],
                         "gci_fine": rich["gci_fine"],
                         "wall_seconds": r["wall_seconds"],
                         "refined_from_N": rf,
                         "wall_path_seconds": (r.get("wall_path_seconds", math.nan)
                                               if np.isfinite(rf) else math.nan)})
    return pd.DataFrame(rows)


def _refined_from(rows):
    """The coarse N a row (or each row of a frame) was refined from (sph-slosh refine), or NaN
    for a run from rest."""
    if isinstance(rows, pd.DataFrame):
        col = rows["refined_from_N"] if "refined_from_N" in rows else pd.Series(np.nan, rows.index)
        return pd.to_numeric(col, errors="coerce").where(lambda v: np.isfinite(v))
    v = rows.get("refined_from_N", math.nan)
    try:
        v = float(v)
    except (TypeError, ValueError):
        return math.nan
    return v if np.isfinite(v) else math.nan


def convergence_markdown(table, wall_note=""):
    lines = ["# Convergence toward the seed paper's Table II", "",
             "P_diss [W] per liquid and N (mean of K realizations +- 95 % CI), the paper's N = 40/"
             "60/80 values, the observed order p and the Richardson estimate with its fine-grid "
             "GCI from the three finest N (Celik et al. 2008; not given with fewer than three "
             "complete N, or when the three ran with different kernel supports or changed regime "
             "between them; meaningless when the differences change sign: `oscillatory`).",
             ""]
    if wall_note:
        lines += [wall_note, ""]
    columns = ["liquid", "N", "K", "status", "kernel_support", "P_diss_W", "P_diss_ci95_W",
               "P_input_W", "rel_diff_paper_N80", "regime", "wall_seconds"]
    if _refined_from(table).notna().any():
        columns += ["refined_from_N", "wall_path_seconds"]
        lines += ["Rows with a `refined_from_N` ran from the state of a coarser run at a switch time "
                  "(`sph-slosh refine`): the transient at that N, the window at the row's. "
                  "`wall_seconds` is the time of a row's runs, summed over its K realizations; "
                  "`wall_path_seconds`, for a refined row, the time of one realization's path "
                  "(its refined run and its coarse run up to the switch; the mean over the "
                  "realizations).", ""]
    lines.append(markdown_table(table[columns]))
    lines += ["", "## Per liquid", ""]
    for liquid, g in table.groupby("liquid", sort=False):
        done = g[g["status"] == "complete"]
        paper = PAPER_P_DISS.get(liquid, {})
        words = f"- **{liquid}** (paper: " + ", ".join(f"N = {k}: {v} W" for k, v in paper.items()) + "): "
        if not len(done):
            lines.append(words + "no complete N yet.")
            continue
        f = done.iloc[-1]
        rf = _refined_from(f)
        words += (f"finest complete N = {int(f['N'])}"
                  + (f" (refined from N = {int(rf)})" if np.isfinite(rf) else "")
                  + f": {f['P_diss_W']:.3g} W "
                  f"({100 * f['rel_diff_paper_N80']:+.0f} % from the paper's N = {REFERENCE_N})")
        if 10 not in set(done["N"]):
            words += "; N = 10 not complete yet"
        elif int(f["N"]) != 10:
            n10 = done[done["N"] == 10].iloc[0]
            words += (f"; N = 10: {n10['P_diss_W']:.3g} W "
                      f"({100 * n10['rel_diff_paper_N80']:+.0f} %)")
        ours, theirs = str(f.get("regime", "")), PAPER_REGIME.get(liquid)
        if theirs and ours and ours != "mixed":
            words += (f"; {ours} at N = {int(f['N'])} as the paper's runs" if ours == theirs else
                      f"; {ours} at N = {int(f['N'])} where the paper's runs are {theirs}: the "
                      "regime, not the resolution of the flow we have, separates the numbers")
        p = g["observed_order"].iloc[0]
        if g["mixed_supports"].iloc[0]:
            words += ("; no observed order: the three finest N ran with different kernel supports "
                      "(not one discretisation family)")
        elif g["regime_change"].iloc[0]:
            words += ("; no observed order: the flow changes regime between the three finest N "
                      "(" + ", ".join(f"N = {int(n)} {r}" for n, r in
                                      zip(done["N"].tail(3), done["regime"].tail(3))) + ")")
        elif p == p:
            words += (f"; observed order {p:.2g}"
                      + (" (oscillatory)" if g["oscillatory"].iloc[0] else "")
                      + f", Richardson {g['P_diss_richardson_W'].iloc[0]:.3g} W, "
                        f"GCI {100 * g['gci_fine'].iloc[0]:.0f} %")
            if p > TREND_ORDERS[1] and not g["oscillatory"].iloc[0]:
                words += (f" (an order above {TREND_ORDERS[1]:g}, the largest taken for an error "
                          "law: the three N are not in the asymptotic range, and the GCI "
                          "understates the error)")
        lines.append(words + ".")
    lines += table_ii_lines(table)
    return "\n".join(lines) + "\n"


TABLE_II_TOLERANCE = 0.15  # "within 15 % of the paper's N = 80" in the Table II summary
TABLE_II_MIN_K = 2  # a Table II row rests on at least this many realizations
# the orders of a discretisation's leading error term for which the paper's own three N may be
# extended below N = 40 (a smaller order is no trend; a larger one, from three values that differ
# by a few times their printed rounding, is the noise of the last digit, not an error law)
TREND_ORDERS = (0.5, 3.0)


def paper_trend(liquid, paper=None):
    """The paper's own convergence of P_diss: P(N) = P_inf - C N^-p through its three N (order and
    limit from the Richardson analysis of its values). Returns dict(p, P_inf, C, usable); usable
    where the values are monotone and p lies in ``TREND_ORDERS``, the only case in which the law
    is worth extending to the coarse N of a workstation."""
    values = (paper if paper is not None else PAPER_P_DISS).get(liquid, {})
    out = {"p": math.nan, "P_inf": math.nan, "C": math.nan, "usable": False}
    if len(values) < 3:
        return out
    n = np.array(sorted(values), dtype=float)
    f = np.array([values[k] for k in sorted(values)], dtype=float)
    rich = richardson(1.0 / n, f)
    p, f_inf = rich["p"], rich["f_extrapolated"]
    if not (p == p and f_inf == f_inf):
        return out
    c = (f_inf - f[-1]) * n[-1] ** p
    out.update(p=float(p), P_inf=float(f_inf), C=float(c),
               usable=bool(not rich["oscillatory"] and TREND_ORDERS[0] <= p <= TREND_ORDERS[1]))
    return out


def trend_n_range(liquid, reference, rounding=0.005, tolerance=TABLE_II_TOLERANCE):
    """The smallest and largest ``trend_n_within`` over the paper's values shifted by up to their
    printed rounding (+-0.005 W: Table II gives two decimals), each of the 27 corner cases."""
    values = PAPER_P_DISS.get(liquid, {})
    keys = sorted(values)
    found = []
    for shift in itertools.product((-rounding, 0.0, rounding), repeat=len(keys)):
        moved = {k: values[k] + d for k, d in zip(keys, shift)}
        n = trend_n_within(paper_trend(liquid, {liquid: moved}), reference, tolerance)
        if n == n:
            found.append(n)
    return (min(found), max(found)) if found else (math.nan, math.nan)


def trend_value(trend, n):
    """The paper's trend (``paper_trend``) at resolution N."""
    return trend["P_inf"] - trend["C"] * float(n) ** -trend["p"] if trend["usable"] else math.nan


def trend_n_within(trend, reference, tolerance=TABLE_II_TOLERANCE):
    """The N from which the paper's trend lies within ``tolerance`` of ``reference`` (NaN when
    the trend is not usable or never gets there)."""
    if not trend["usable"] or abs(trend["P_inf"] - reference) > tolerance * reference:
        return math.nan
    # P_inf - C N^-p within tol ref of ref, on the side the trend comes from (C > 0: from below)
    edge = reference * (1.0 - tolerance) if trend["C"] > 0 else reference * (1.0 + tolerance)
    gap = abs(trend["P_inf"] - edge)
    return float((abs(trend["C"]) / gap) ** (1.0 / trend["p"]))


def table_ii_rows(table, min_k=TABLE_II_MIN_K):
    """Per liquid, the finest complete N with at least ``min_k`` realizations: the Table II row
    (P_diss, its CI, the paper's N = 80 value and the distance to it, the regime against the
    paper's). Liquids without such an N are left out."""
    rows = []
    for liquid, g in table.groupby("liquid", sort=False):
        done = g[(g["status"] == "complete") & (g["K"] >= min_k) & np.isfinite(g["P_diss_W"])]
        if not len(done):
            continue
        f = done.sort_values("N").iloc[-1]
        rel = f["rel_diff_paper_N80"]
        theirs = PAPER_REGIME.get(liquid, "")
        trend = paper_trend(liquid)
        rows.append({"liquid": liquid, "Re": f.get("Re", math.nan), "N": int(f["N"]),
                     "K": int(f["K"]), "P_diss_W": f["P_diss_W"],
                     "P_diss_ci95_W": f["P_diss_ci95_W"],
                     "P_diss_paper_N80_W": f["P_diss_paper_N80_W"], "rel_diff_paper_N80": rel,
                     "within_15pct": bool(abs(rel) <= TABLE_II_TOLERANCE) if rel == rel else False,
                     "regime": f["regime"], "paper_regime": theirs,
                     "regime_as_paper": str(f["regime"]) == theirs,
                     "paper_trend_W": trend_value(trend, f["N"]),
                     "N_within_by_trend": trend_n_within(trend, f["P_diss_paper_N80_W"])})
    return pd.DataFrame(rows)


def table_ii_lines(table, min_k=TABLE_II_MIN_K):
    rows = table_ii_rows(table, min_k)
    if not len(rows):
        return []
    ok = rows["within_15pct"] & rows["regime_as_paper"]
    return ["", f"## Table II at each liquid's finest N with K >= {min_k}", "",
            f"The finest complete N resting on at least {min_k} realizations, against the "
            f"paper's N = {REFERENCE_N} (within {100 * TABLE_II_TOLERANCE:.0f} % and in the "
            f"paper's regime: {int(ok.sum())} of {len(rows)} liquids).", "",
            markdown_table(rows)] + trend_lines(rows)


def trend_lines(rows):
    """Where a liquid is outside the tolerance, what the paper's own convergence (its N = 40, 60,
    80) says: its value at our N, against ours, and the N from which it is within tolerance."""
    lines = []
    for _, r in rows.iterrows():
        if r["within_15pct"]:
            continue
        t = paper_trend(r["liquid"])
        if not t["usable"]:
            why = (f"order {t['p']:.2g}, outside {TREND_ORDERS[0]}-{TREND_ORDERS[1]}"
                   if t["p"] == t["p"] else "no order: its values do not approach a limit")
            lines.append(f"- **{r['liquid']}** ({100 * r['rel_diff_paper_N80']:+.0f} %): the "
                         f"paper's three N give no trend to extend below N = 40 ({why}).")
            continue
        lo, hi = trend_n_range(r["liquid"], r["P_diss_paper_N80_W"])
        lines.append(
            f"- **{r['liquid']}** ({100 * r['rel_diff_paper_N80']:+.0f} %): the paper's own values "
            f"(N = 40, 60, 80) converge with order {t['p']:.2g} toward {t['P_inf']:.3g} W; "
            f"extended to N = {int(r['N'])} that law gives {r['paper_trend_W']:.3g} W, against "
            f"our {r['P_diss_W']:.3g} +- {r['P_diss_ci95_W']:.2g} W, and it comes within "
            f"{100 * TABLE_II_TOLERANCE:.0f} % of the paper's N = {REFERENCE_N} from "
            f"N = {r['N_within_by_trend']:.0f} (N = {lo:.0f}-{hi:.0f} within the rounding "
            "of the paper's values to 0.01 W).")
    return (["", "Where a liquid is outside the tolerance, the paper's own convergence extended "
             "to our N (P = P_inf - C N^-p through its N = 40, 60, 80; a law extended beyond "
             "the range it was measured in):", ""] + lines) if lines else []


def convergence_figure(table, path):
    from solver.post.plots import plt
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for i, (liquid, g) in enumerate(table.groupby("liquid", sort=False)):
        c = f"C{i}"
        g = g[np.isfinite(g["P_diss_W"])]
        err = np.nan_to_num(g["P_diss_ci95_W"].values)
        ax.errorbar(g["N"], g["P_diss_W"], yerr=err, fmt="o-", color=c, capsize=3,
                    label=f"{liquid.replace('_', ' ')} (sph-slosh)")
        paper = PAPER_P_DISS.get(liquid, {})
        ax.plot(list(paper), list(paper.values()), "s--", color=c, mfc="none",
                label=f"{liquid.replace('_', ' ')} (paper)")
        trend = paper_trend(liquid)
        if trend["usable"] and len(g):
            n = np.geomspace(min(g["N"].min(), min(paper)), min(paper), 40)
            ax.plot(n, [trend_value(trend, k) for k in n], ":", color=c, lw=1,
                    label=f"{liquid.replace('_', ' ')} (paper's order-{trend['p']:.2g} law, "
                          "extended)")
    ax.set_xscale("log")
    ticks = sorted(set(int(n) for n in table["N"]) | {20, 40, 60, 80})
    ax.set_xticks(ticks)
    ax.set_xticklabels([str(n) for n in ticks])
    ax.xaxis.set_minor_formatter(plt.NullFormatter())  # no 6x10^0, 3x10^1 beside them
    ax.set_xlabel("N = H / dz")
    ax.set_ylabel("P_diss [W]")
    ax.set_title("P_diss vs resolution (error bars: 95 % CI of the realizations' mean)", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

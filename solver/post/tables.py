"""The campaign's tables and their files: realizations, dissipation (with its Markdown), regimes,
the cases (Table I analogue), a small Markdown renderer and the JSON writer."""
from __future__ import annotations

import json
import math

import numpy as np

from solver.case import resolve
from solver.physics.constants import G
from solver.post.matrix import case_raw
from solver.post.paper import PAPER_TABLE1
from solver.post.pooling import pool_realizations
from solver.post.summary import ORBIT_COLUMNS, STAGE_COLUMNS

REALIZATION_COLUMNS = ("case", "liquid", "N", "variant", "frequency_ratio", "amplitude_ratio", "realization",
                       "status", "P_diss_W", "P_input_W", "quasi_periodic", "closure_error",
                       "swirl_onset_T", "swirl_direction", "regime", "regime_sense",
                       "transverse_ratio", "steady_fraction", "modulation",
                       "transverse_growth_window_per_T", "P_diss_trend_per_T") + STAGE_COLUMNS \
    + ORBIT_COLUMNS + ("t_end_T", "window_T", "stopped_early", "wall_seconds", "max_rss_MB", "steps", "refined_from_N",
                       "refined_at_T", "parent_transverse_growth_per_T", "note")


def realizations_table(rows):
    import pandas as pd
    df = pd.DataFrame(rows)
    for c in REALIZATION_COLUMNS:
        if c not in df:
            df[c] = np.nan if c not in ("note", "status", "swirl_direction", "regime",
                                        "variant", "orbit_sense_area", "orbit_sense_lean",
                                        "orbit_senses_agree") else ""
    order = ["liquid", "N", "frequency_ratio", "amplitude_ratio", "realization"]
    probes = sorted(c for c in df.columns if c.startswith("probe_"))
    return df[list(REALIZATION_COLUMNS) + probes].sort_values(order, na_position="first") \
        .reset_index(drop=True)


DISSIPATION_COLUMNS = ("liquid", "N", "case", "variant", "frequency_ratio", "amplitude_ratio", "status",
                       "n_realizations", "Re", "Re_paper_printed", "P_diss_W", "P_diss_std_W",
                       "P_diss_ci95_W", "P_diss_min_W", "P_diss_max_W", "P_input_W",
                       "P_diss_balance_W", "P_model_W", "P_numerical_W", "P_molecular_W",
                       "P_eddy_W", "nu_t_over_nu", "eddy_wall_share", "molecular_wall_share",
                       "wall_band_volume", "quasi_periodic", "closure_error", "P_diss_paper_W",
                       "rel_diff_paper", "swirl_fraction", "swirl_onset_T", "swirl_onset_min_T",
                       "swirl_onset_max_T", "swirl_onset_std_T", "swirl_direction", "regime",
                       "regime_counts", "t_I_T", "t_II_T", "t_III_T", "t_IV_T", "stages_reached",
                       "orbit_height", "swirl_growth_per_T", "orbit_senses_agree",
                       "t_end_T", "window_T", "boundary", "turbulence",
                       "kernel_support", "period_error_expected", "sigma_ratio_numerical", "n_fluid",
                       "wall_seconds", "max_rss_MB", "statistics_note", "note",
                       "refined_from_N", "refined_at_T", "wall_path_seconds")
REGIME_COLUMNS = ("liquid", "N", "frequency_ratio", "amplitude_ratio", "regime", "swirl_fraction",
                  "regime_counts", "n_realizations", "P_diss_W", "P_diss_ci95_W", "case")


def dissipation_table(rows):
    """One row per case: ``rows`` are per-run rows (pooled here) or already pooled rows."""
    import pandas as pd
    if rows and "n_realizations" not in rows[0]:
        rows = pool_realizations(rows)
    df = pd.DataFrame(rows)
    text = ("note", "status", "swirl_direction", "regime", "regime_counts", "statistics_note",
            "case", "variant", "stages_reached", "orbit_senses_agree")
    for c in DISSIPATION_COLUMNS:
        if c not in df:
            df[c] = np.nan if c not in text else ""
    order = ["liquid", "N", "frequency_ratio", "amplitude_ratio", "case"]
    probes = sorted(c for c in df.columns if c.startswith("probe_"))
    df = df[list(DISSIPATION_COLUMNS) + probes].sort_values(order, na_position="first") \
        .reset_index(drop=True)
    return df


def dissipation_markdown(df):
    """dissipation.md: the table in words, how many realizations each number rests on."""
    ks = sorted(set(int(k) for k in df["n_realizations"] if np.isfinite(k)))
    window = df["window_T"].dropna()
    lines = ["# Dissipation rate in the quasi-periodic window (seed paper Table II analogue)", ""]
    rest = ("one realization per case (no spread: a single run of a chaotic flow is one sample)"
            if ks == [1] else
            f"{ks[0]} realizations per case" if len(ks) == 1 else
            f"{ks[0]} to {ks[-1]} realizations per case (column n_realizations)")
    lines.append(
        f"Each number rests on {rest}; with more than one, P_diss is their mean, +- its 95 % "
        "confidence interval (Student t, t_0.975,K-1 s / sqrt K), min-max beside it. P_diss: "
        "least-squares slope of E_diss over the last "
        f"{window.max():g} forcing periods"
        + (" (fewer where runs stopped once their window had converged, case key early_stop: "
           "the shortest such window in window_T, the count in the note)"
           if df["note"].astype(str).str.contains("(early_stop)", regex=False).any() else "")
        + "; P_input: mean power of the non-inertial forces over "
        "the same window (a window where the two differ by more than the tolerance is flagged: "
        "quasi_periodic = False); closure_error: |E_diss - (W_NF - Delta E_M)| / E_diss at the "
        "end; swirl: the fraction of realizations that swirl, the onset (mean, min-max, in "
        "periods), the direction counts; regime over the window (majority of the realizations); "
        "Re = sqrt(gH) H / nu (the paper prints half of it); P_diss_paper_W: the paper's Table II "
        "at the same N where it has one (N = 40, 60, 80, one run each); 2h/dx: the kernel support "
        "the run used; sigma/sigma1_num: the forcing frequency over the natural frequency the "
        "measured period-error law expects of the discretised tank (the forcing is at the "
        "theory's sigma1; a coarse tank is detuned by its period error); stages: the ends of the "
        "transient's stages I-IV in periods (docs/campaign.md, 'Transient stages'; mean over the "
        "realizations that reach each, '-' where none does); orbit height: of the force orbit's "
        "parallelogram over the window, in units of m g (mean; 'Orbit geometry')." if len(window)
        else "")
    lines.append("")

    def pm(r):
        if not np.isfinite(r["P_diss_W"]):
            return ""
        if r["n_realizations"] > 1 and np.isfinite(r["P_diss_ci95_W"]):
            return (f"{r['P_diss_W']:.3g} +- {r['P_diss_ci95_W']:.2g} "
                    f"({r['P_diss_min_W']:.3g}-{r['P_diss_max_W']:.3g})")
        return f"{r['P_diss_W']:.3g}"

    def onset(r):
        if not np.isfinite(r["swirl_onset_T"]):
            return "none"
        if r["swirl_onset_min_T"] != r["swirl_onset_max_T"]:
            return f"{r['swirl_onset_T']:.3g} ({r['swirl_onset_min_T']:g}-{r['swirl_onset_max_T']:g})"
        return f"{r['swirl_onset_T']:.3g}"

    def stages(r):
        vals = [r.get(f"t_{k}_T", math.nan) for k in ("I", "II", "III", "IV")]
        return " / ".join(f"{v:.4g}" if v == v else "-" for v in vals)

    import pandas as pd
    show = pd.DataFrame({
        "case": df["case"], "K": df["n_realizations"], "status": df["status"], "Re": df["Re"],
        "2h/dx": df["kernel_support"], "sigma/sigma1_num": df["sigma_ratio_numerical"],
        "P_diss_W": [pm(r) for _, r in df.iterrows()], "P_input_W": df["P_input_W"],
        "quasi_periodic": df["quasi_periodic"], "closure_error": df["closure_error"],
        "P_diss_paper_W": df["P_diss_paper_W"], "swirl_fraction": df["swirl_fraction"],
        "swirl_onset_T": [onset(r) for _, r in df.iterrows()],
        "swirl_direction": df["swirl_direction"], "regime": df["regime"],
        "stages_T": [stages(r) for _, r in df.iterrows()], "orbit_height": df["orbit_height"],
        "wall_seconds": df["wall_seconds"]})
    out = "\n".join(lines) + "\n" + markdown_table(show)
    failed = df[df["status"] != "complete"]
    if len(failed):
        out += "\nNot complete: " + "; ".join(f"{_case_words(r)}: {r.status} ({r.note})"
                                             for r in failed.itertuples()) + "\n"
    flagged = df[(df["status"] == "complete") & (df["quasi_periodic"] == False)]  # noqa: E712
    if len(flagged):
        out += "\nNot quasi-periodic over the window: " + "; ".join(
            f"{r.case} ({r.note})" for r in flagged.itertuples()) + "\n"
    return out


def _case_words(r):
    words = f"{r.liquid} N = {r.N}"
    if r.frequency_ratio == r.frequency_ratio and r.frequency_ratio is not None:
        words += f", sigma/sigma1 = {r.frequency_ratio:g}"
    if r.amplitude_ratio == r.amplitude_ratio and r.amplitude_ratio is not None:
        words += f", A/L = {r.amplitude_ratio:g}"
    return words


def regimes_table(dissipation):
    """regimes.csv: one row per case of a sweep (realizations pooled)."""
    return dissipation[list(REGIME_COLUMNS)].copy()


def cases_table(config):
    """Table I analogue: mass, nu, Delta E = m g H / 2, Re (ours and the paper's printed values)."""
    import pandas as pd
    rows = []
    for liquid in config["liquids"]:
        c = resolve(case_raw(config, liquid, config["resolutions"][0]))
        m = c.mass
        pm, pnu, pde, pre = PAPER_TABLE1.get(liquid, (math.nan,) * 4)
        rows.append({
            "liquid": liquid, "density_kg_m3": c.rho0, "mass_kg": m, "nu_m2_s": c.nu,
            "Delta_E_J": m * G * c.depth / 2, "Re": c.reynolds,
            "paper_mass_kg": pm, "paper_Delta_E_J": pde, "paper_Re_printed": pre,
            "note": ("density backed out of the paper's Delta E (printed masses permuted among the "
                     "oils); Re = sqrt(gH) H / nu = 2x the printed value (docs/model.md §9.4)"),
        })
    return pd.DataFrame(rows)


def markdown_table(df, floatfmt=4):
    """A small Markdown rendering (no tabulate dependency)."""
    def fmt(v):
        if isinstance(v, float):
            if math.isnan(v):
                return ""
            return f"{v:.{floatfmt}g}"
        return str(v)
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(fmt(r[c]) for c in cols) + " |")
    return "\n".join(lines) + "\n"


def write_json(obj, path):
    def conv(o):
        if isinstance(o, (np.floating, np.integer)):
            return o.item()
        raise TypeError(type(o))
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(obj, fh, indent=1, default=conv, allow_nan=True)

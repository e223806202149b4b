"""Speed/accuracy study and stability map: case matrix, trade-off table, reports.

One liquid, a short window of the paper's case (ramp and duration shortened), swept in
resolution and in the numerical knobs that trade cost for accuracy; every run is compared with
the finest run of the resolution series.  Pure functions of dicts and files, called by the
Snakemake rules in workflow/rules/study.smk.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from solver.case import resolve
from solver.case.raw import raw_case, scaled_sound_speed
from solver.post.defaults import SWIRL_PERSIST, SWIRL_RATIO
from solver.post.convergence import pareto_front, richardson
from solver.post.runs import read_run
from solver.post.signals import window_mask
from solver.post.summary import summarise_run

# What each knob means, for the summary.
KNOB_DOC = {
    "resolution": "N = H/dx (cost ~ N^4)",
    "sound_speed_factor": "c0 as a multiple of the auto value 10 sqrt(2 g H) (dt ~ 1/c0)",
    "kernel_support": "2h/dx (neighbours ~ support^3)",
    "shifting": "particle shifting on/off",
    "turbulence": "Smagorinsky LES on/off",
    "cfl": "acoustic time-step factor (paper: 0.6)",
    "boundary": "wall condition",
}


def base_raw(study, n=None):
    """The study's case at resolution n (default: the base resolution)."""
    return raw_case(study["tank"], study["fill_height"], study["liquid"],
                    n or study["base_resolution"], forcing=study["forcing"],
                    duration_periods=study["duration_periods"],
                    model=copy.deepcopy(study.get("model", {})),
                    output={"sample_every_periods": study.get("sample_every_periods", 0.05)})


def apply_knobs(raw, knobs):
    """A copy of raw with the study knobs applied (sound_speed_factor -> absolute c0)."""
    raw = copy.deepcopy(raw)
    for k, v in knobs.items():
        if k == "resolution":
            raw["resolution"] = int(v)
        elif k == "sound_speed_factor":
            raw["model"]["sound_speed"] = scaled_sound_speed(raw, v)
        elif k == "amplitude":
            raw["forcing"]["amplitude"] = float(v)
        elif k == "kinematic_viscosity":
            c = resolve(raw)
            raw["liquid"] = {"name": f"nu={v:g}", "density": c.rho0, "kinematic_viscosity": float(v)}
        elif k == "duration_periods":
            raw["duration_periods"] = v
        else:
            raw["model"][k] = v
    return raw


def study_matrix(study):
    """name -> (knobs dict, raw case) for the trade-off runs: the N series, then the variants."""
    out = {}
    for n in study["resolutions"]:
        out[f"N{n}"] = ({"resolution": n}, base_raw(study, n))
    for name, knobs in (study.get("variants") or {}).items():
        out[name] = (dict(knobs), apply_knobs(base_raw(study), knobs))
    return out


def stability_matrix(study):
    """name -> (knobs, raw case) for the stability map (extremes of every knob)."""
    out = {}
    base = base_raw(study)
    base["duration_periods"] = study.get("stability_periods", 4)
    for name, knobs in (study.get("extremes") or {}).items():
        out[name] = (dict(knobs), apply_knobs(base, knobs))
    return out


def run_row(path, name, knobs, study, benchmark=None):
    """Outputs that matter for one study run: P_diss, input power, closure, swirl onset, force
    amplitude, cost (wall time, peak memory) and the status."""
    row = summarise_run(path, study["liquid"], knobs.get("resolution", study["base_resolution"]),
                        study["window_periods"], study.get("swirl_ratio", SWIRL_RATIO),
                        study.get("swirl_persist", SWIRL_PERSIST), benchmark=benchmark)
    row["name"] = name
    row["knobs"] = ", ".join(f"{k}={v}" for k, v in knobs.items())
    try:
        s, attrs, case = read_run(path)
        t = s["t"]
        m = window_mask(t, t[-1], study["window_periods"] * case["period"])
        row["F_x_amplitude_N"] = float(0.5 * (s["F_x"][m].max() - s["F_x"][m].min())) if m.sum() else math.nan
        row["dt_s"] = float(np.median(s["dt"])) if len(s["dt"]) else math.nan
    except (OSError, KeyError, ValueError):
        row["F_x_amplitude_N"] = math.nan
    return row


METRICS = ("P_diss_W", "P_input_W", "F_x_amplitude_N")


def tradeoff_table(rows, study):
    """The trade-off table: each run's outputs, cost and relative error against the finest run of
    the resolution series (the reference)."""
    import pandas as pd
    df = pd.DataFrame(rows)
    ns = [f"N{n}" for n in study["resolutions"]]
    ref_name = ns[int(np.argmax(study["resolutions"]))]
    ref = df.set_index("name").loc[ref_name]
    for m in METRICS:
        df[f"err_{m}"] = (df[m] - ref[m]).abs() / abs(ref[m]) if ref[m] else math.nan
    df["err_swirl_onset_T"] = (df["swirl_onset_T"] - ref["swirl_onset_T"]).abs()
    # a knob's own effect: the change against the base configuration at the same resolution
    base_name = f"N{study['base_resolution']}"
    if base_name in set(df["name"]):
        base = df.set_index("name").loc[base_name]
        df["change_vs_base_P_diss"] = (df["P_diss_W"] - base["P_diss_W"]) / base["P_diss_W"]
        df["cost_vs_base"] = df["wall_seconds"] / base["wall_seconds"]
    df["reference"] = ref_name
    df["speedup_vs_reference"] = ref["wall_seconds"] / df["wall_seconds"]
    return df


def convergence(df, study):
    """Observed order, Richardson-extrapolated P_diss and fine-grid GCI from the N series."""
    ns = sorted(study["resolutions"])
    sub = df.set_index("name").loc[[f"N{n}" for n in ns]]
    ok = sub["P_diss_W"].notna().values
    h = 1.0 / np.asarray(ns, dtype=float)[ok]
    f = sub["P_diss_W"].values[ok]
    if len(h) < 3:
        return {"p": math.nan, "f_extrapolated": math.nan, "gci_fine": math.nan,
                "e_approx": math.nan, "oscillatory": False, "n_used": list(np.asarray(ns)[ok])}
    r = richardson(h, f)
    r["n_used"] = [int(round(1 / x)) for x in np.sort(h)[:3]]
    return r


def pareto_figure(df, path, metric="err_P_diss_W"):
    # matplotlib (Agg) only when a figure is drawn
    from solver.post.plots import finish_log_panel, plt
    d = df[df["status"] == "complete"].copy()
    d = d[d["name"] != d["reference"]]
    fig, ax = plt.subplots(figsize=(7, 4.8))
    err = d[metric].clip(lower=1e-4)
    ax.scatter(d["wall_seconds"], err, c="C0")
    for _, r in d.iterrows():
        ax.annotate(r["name"], (r["wall_seconds"], max(r[metric], 1e-4)), fontsize=7,
                    xytext=(3, 3), textcoords="offset points")
    front = pareto_front(d["wall_seconds"].values, err.values)
    if front:
        fx = d["wall_seconds"].values[front]
        fy = err.values[front]
        ax.step(fx, fy, where="post", color="C3", lw=1.2, label="Pareto front")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time of the run [s] (this machine, 1 thread)")
    ax.set_ylabel(f"relative error of P_diss vs {d['reference'].iloc[0] if len(d) else 'reference'}")
    ax.set_title("speed against accuracy (errors below 1e-4 drawn at 1e-4)")
    finish_log_panel(fig, ax, path)


def stability_table(rows):
    import pandas as pd
    df = pd.DataFrame(rows)
    keep = [c for c in ("name", "knobs", "status", "note", "t_end_T", "closure_error",
                        "wall_seconds") if c in df]
    df = df[keep].copy()
    # complete = no instability check tripped (NaN, escape, density band, dt collapse, broken
    # energy budget); the note carries the solver's reason otherwise
    df["stable"] = df["status"] == "complete"
    if "note" not in df:
        df["note"] = ""
    df["note"] = df["note"].fillna("")
    return df


def write_study_reports(trade_rows, stab_rows, study, csv_path, fig_path, stab_path, md_path):
    from solver.post.tables import markdown_table
    df = tradeoff_table(trade_rows, study)
    df.to_csv(csv_path, index=False)
    pareto_figure(df, fig_path)
    conv = convergence(df, study)
    st = stability_table(stab_rows) if stab_rows else None
    if st is not None:
        st.to_csv(stab_path, index=False)
    else:
        open(stab_path, "w").write("name,knobs,status,note,stable\n")
    ref = df["reference"].iloc[0]
    tank = study["tank"]
    lines = [f"# Speed against accuracy: {study['liquid']}, tank {tank['length']} x {tank['width']} m, H = {study['fill_height']} m, "
             f"{study['duration_periods']} periods (ramp {study['forcing'].get('ramp_periods', 0)} T), "
             f"window = last {study['window_periods']} periods", "",
             f"Reference: the finest run of the resolution series ({ref}). err_* are relative to "
             f"it; change_vs_base_P_diss and cost_vs_base compare a variant with the default "
             f"settings at the same N (N{study['base_resolution']}), i.e. the knob's own effect. "
             "Wall time is one thread on this machine (Snakemake benchmark files).", ""]
    cols = ["name", "knobs", "status", "P_diss_W", "err_P_diss_W", "change_vs_base_P_diss",
            "cost_vs_base", "P_input_W", "err_P_input_W",
            "F_x_amplitude_N", "err_F_x_amplitude_N", "closure_error", "swirl_onset_T",
            "wall_seconds", "speedup_vs_reference", "max_rss_MB"]
    lines.append(markdown_table(df[[c for c in cols if c in df]]))
    total = float(df["wall_seconds"].sum()) + (float(st["wall_seconds"].sum()) if st is not None
                                               else 0.0)
    lines += [f"Sum of the run wall times (trade-off and stability runs, one thread each): "
              f"{total:.0f} s; Snakemake runs two at a time on two cores.", ""]
    lines += ["## Convergence with resolution (P_diss)", ""]
    if math.isnan(conv["p"]):
        lines.append(f"Observed order: not defined from N = {conv['n_used']} (the differences do "
                     "not shrink monotonically); no Richardson extrapolation.")
    else:
        lines.append(f"Three finest grids N = {conv['n_used']}: observed order p = {conv['p']:.3g}"
                     f"{' (oscillatory)' if conv['oscillatory'] else ''}, Richardson-extrapolated "
                     f"P_diss = {conv['f_extrapolated']:.4g} W, fine-grid GCI = "
                     f"{100 * conv['gci_fine']:.3g} %. Errors against the reference that are "
                     "smaller than this are within the reference's own uncertainty (a coarse run "
                     "can land close to it by chance when the convergence is not monotone).")
    lines += ["", "## What a user gets for the time (this machine)", ""]
    d = df[(df["status"] == "complete") & (df["name"] != ref)].sort_values("wall_seconds")
    front = set(pareto_front(d["wall_seconds"].values, d["err_P_diss_W"].values))
    for k, (_, r) in enumerate(d.iterrows()):
        tag = " (on the Pareto front)" if k in front else ""
        own = ""
        if "change_vs_base_P_diss" in r and not r["name"].startswith("N"):
            own = (f"; against the defaults at N{study['base_resolution']}: P_diss "
                   f"{100 * r['change_vs_base_P_diss']:+.1f} % for {r['cost_vs_base']:.2f}x the time")
        lines.append(f"- `{r['name']}` ({r['knobs']}): {r['wall_seconds']:.0f} s, P_diss within "
                     f"{100 * r['err_P_diss_W']:.1f} % of {ref}{tag}{own}")
    if st is not None:
        lines += ["", "## Stability map", "", markdown_table(st)]
    with open(md_path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    return df, conv, st

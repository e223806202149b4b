"""The summary of one run: a row of the realizations table (the energy balance, swirl, regime,
transient stages, orbit and probe measures over the analysis window) from its output file."""
from __future__ import annotations

import math
import os

import numpy as np

from solver.physics import linear
from solver.physics.constants import G
from solver.physics.liquids import PAPER_REYNOLDS
from solver.post.defaults import (QUASI_PERIODIC_TOLERANCE, SWIRL_PERSIST, SWIRL_RATIO,
                                   WINDOW_PERIODS)
from solver.post.energy import (DRIFT_TOLERANCE, closure_error, dissipation_rate, dissipation_trend,
                                mean_input_power, quasi_periodic)
from solver.post.matrix import case_name
from solver.post.orbits import orbit_geometry, swirl_growth_rate
from solver.post.paper import PAPER_P_DISS
from solver.post.runs import read_run
from solver.post.stages import transient_stages
from solver.post.swirl import (GROWTH_PERIODS, classify_regime, developing_note, rotation_direction,
                               swirl_onset, transverse_growth)


def summarise_run(path, liquid, n, window_periods=WINDOW_PERIODS, swirl_ratio=SWIRL_RATIO,
                  swirl_persist=SWIRL_PERSIST, benchmark=None, spec=None, regime=None,
                  quasi_periodic_tolerance=QUASI_PERIODIC_TOLERANCE):
    """One row of the realizations table, from an output file (and its Snakemake benchmark TSV).

    ``spec``: the run's place in the matrix (expand_matrix: frequency_ratio, amplitude_ratio,
    realization); ``regime``: thresholds of swirl.classify_regime."""
    row = matrix_columns(liquid, n, spec or {})
    if not os.path.exists(path):
        row.update(status="missing")
        return row
    s, attrs, case = read_run(path)
    period = float(case["period"])
    t = s.get("t", np.zeros(0))
    status = str(attrs.get("status", "unknown"))
    if len(t) < 3:  # failed at once: nothing to analyse
        row.update(unanalysed_columns(t, attrs, case, status))
        return row
    stopped = bool(attrs.get("stopped_early", False))
    if stopped:  # the run ended once its window converged (case key early_stop): the window is
        # from its start to the end of the series (whole periods on the sample grid; up to one
        # sample more where the window's edges fall between samples)
        window_periods = (float(t[-1]) - float(attrs["early_stop_window_start"])) / period
        if abs(window_periods - round(window_periods)) < 1e-6:
            window_periods = round(window_periods)
    window = window_periods * period
    energy = energy_columns(t, s, window, case)
    p_diss, p_in = energy["P_diss_W"], energy["P_input_W"]
    onset = swirl_onset(t, s["F_x"], s["F_y"], period, swirl_ratio, swirl_persist)
    direction = (rotation_direction(s["F_x"], s["F_y"], t, onset * period)
                 if onset is not None else "none")
    qp = quasi_periodic(p_diss, p_in, quasi_periodic_tolerance)
    row.update(regime_columns(t, s, case, window_periods, regime), quasi_periodic=bool(qp),
               frequency_ratio_actual=float(case["T1"]) / period,
               amplitude_ratio_actual=float(case["amplitude"]) / float(case["length"]))
    row.update(transient_columns(t, s, case, window_periods, swirl_ratio, swirl_persist))
    row.update(probe_columns(path, t, window_periods * period))
    if not qp and status == "complete":
        row["note"] = (f"window not quasi-periodic: P_input {p_in:.3g} W vs P_diss {p_diss:.3g} W "
                       f"(tolerance {100 * quasi_periodic_tolerance:g} %)")
    wall, rss = benchmark_columns(attrs, benchmark)
    row.update(rss)
    row.update({
        "status": status,
        "t_end_T": float(t[-1] / period) if len(t) else 0.0,
        "window_T": window_periods,
        "stopped_early": stopped,
        "Re": linear.reynolds(float(case["depth"]), float(case["nu"])),
        "Re_paper_printed": PAPER_REYNOLDS.get(liquid, math.nan),
        **energy,
        "swirl_onset_T": onset if onset is not None else math.nan,
        "swirl_direction": direction,
        **paper_columns(liquid, n, p_diss),
        "wall_seconds": wall,
        **run_columns(attrs, case),
    })
    row["wall_path_seconds"] = wall + parent_wall_to_switch(attrs)
    row.update(establishment_columns(t, s, attrs, period, window))
    _, trend = dissipation_trend(t, s["E_diss"], window, period)
    row["P_diss_trend_per_T"] = trend
    drift = (f"P_diss drifts across the window: {100 * trend:+.2f} %/T of its mean "
             f"({100 * trend * window_periods:+.0f} % over {window_periods:g} periods; stationary: "
             f"within +-{100 * DRIFT_TOLERANCE:g} %)"
             if np.isfinite(trend) and abs(trend) * window_periods > DRIFT_TOLERANCE else None)
    notes = [n for n in (drift, row.pop("_window_note"), row.pop("_switch_note")) if n]
    if notes and status == "complete":
        row["note"] = "; ".join(([row["note"]] if row.get("note") else []) + notes)
    if status != "complete":
        row["note"] = str(attrs.get("reason", status))
    return row


def establishment_columns(t, s, attrs, period, window):
    """Whether the regime had settled where it matters: the transverse response's growth
    (swirl.transverse_growth) over the first GROWTH_PERIODS periods of the window and, for a
    refined run, over the last GROWTH_PERIODS periods of its parent before the switch (the
    refined run inherits where the coarse run is in its transient); notes where it had not."""
    t_w = float(t[-1]) - window
    r_w, g_w = transverse_growth(t, s["F_x"], s["F_y"], period, t_w, t_w + GROWTH_PERIODS * period)
    out = {"transverse_growth_window_per_T": g_w,
           "_window_note": developing_note(r_w, g_w, "at the window's start"),
           "parent_transverse_ratio": math.nan, "parent_transverse_growth_per_T": math.nan,
           "_switch_note": None}
    if "parent_time" in attrs:
        t_s = float(attrs["parent_time"])
        r_p, g_p = transverse_growth(t, s["F_x"], s["F_y"], period,
                                     t_s - GROWTH_PERIODS * period, t_s)
        out.update(parent_transverse_ratio=r_p, parent_transverse_growth_per_T=g_p,
                   _switch_note=developing_note(r_p, g_p, "in the parent at the switch"))
    return out


def parent_wall_to_switch(attrs):
    """A refined run's share of its parent's wall time: the attribute parent_wall_to_switch the
    run recorded when it started, or (a run written before it) the parent's wall_seconds times
    the share of its steps taken before the switch (0 for a run that is not refined, nan where
    neither says)."""
    path = attrs.get("parent_path")
    if not path:
        return 0.0
    recorded = float(attrs.get("parent_wall_to_switch", math.nan))
    if math.isfinite(recorded):  # (taken when the run started from it)
        return recorded
    try:
        import h5py
        with h5py.File(str(path), "r") as f:
            steps = float(f.attrs["steps"])
            k = int(attrs["parent_samples"])
            at = float(f["timeseries/step"][k]) if k < f["timeseries/step"].shape[0] else steps
            return float(f.attrs["wall_seconds"]) * at / steps
    except (OSError, KeyError, ValueError, ZeroDivisionError):
        return math.nan


def matrix_columns(liquid, n, spec):
    """The run's place in the matrix: liquid, N, case, variant, sweep point, realization."""
    return {"liquid": liquid, "N": int(n), "case": case_name({"liquid": liquid, "N": int(n), **spec}),
            "variant": spec.get("variant"),
            "frequency_ratio": spec.get("frequency_ratio"),
            "amplitude_ratio": spec.get("amplitude_ratio"),
            "realization": spec.get("realization") or 0}


def unanalysed_columns(t, attrs, case, status):
    """The columns of a run with fewer than three samples (failed at once): why, Re, how far it
    got, its wall time."""
    period = float(case["period"])
    return dict(status=status, note=str(attrs.get("reason", status)),
                Re=linear.reynolds(float(case["depth"]), float(case["nu"])),
                t_end_T=float(t[-1] / period) if len(t) else 0.0,
                wall_seconds=float(attrs.get("wall_seconds", math.nan)))


def energy_columns(t, s, window, case):
    """The energy balance over the window: P_diss, its balance route, the input power, where
    P_diss goes (model and numerical terms, dissipation_split) and the closure error."""
    p_diss = dissipation_rate(t, s["E_diss"], window)
    p_in = mean_input_power(t, s["W_NF"], window)
    p_bal = dissipation_rate(t, s["E_diss_balance"], window)
    # where P_diss goes: the viscous and eddy-viscosity terms (the model's physics) and the
    # numerical terms (density diffusion, shifting, wall terms: E_N), docs/output.md
    p_model = (dissipation_rate(t, s["E_V"], window) + dissipation_rate(t, s["E_V_turb"], window)
               if "E_V" in s and "E_V_turb" in s else math.nan)
    p_num = dissipation_rate(t, s["E_N"], window) if "E_N" in s else math.nan
    split = dissipation_split(t, s, window, case)
    return {
        "P_diss_W": p_diss,
        "P_diss_balance_W": p_bal,
        "P_input_W": p_in,
        "P_model_W": p_model,
        "P_numerical_W": p_num,
        **split,
        "closure_error": closure_error(s["E_diss"], s["E_diss_balance"]),
    }


def regime_columns(t, s, case, window_periods, regime=None):
    """The regime over the window (swirl.classify_regime with the thresholds ``regime``) and its
    measures."""
    period = float(case["period"])
    reg = classify_regime(t, s["F_x"], s["F_y"], period,
                          **dict({"window_periods": window_periods}, **(regime or {})))
    return dict(regime=reg["regime"], regime_sense=reg["sense"],
                transverse_ratio=reg["transverse_ratio"], steady_fraction=reg["steady_fraction"],
                modulation=reg["modulation"])


def benchmark_columns(attrs, benchmark=None):
    """(wall time [s], {max_rss_MB} or {}): from the Snakemake benchmark TSV where there is one,
    else the wall time the run wrote."""
    wall = float(attrs.get("wall_seconds", math.nan))
    rss = {}
    if benchmark and os.path.exists(benchmark):
        import pandas as pd
        b = pd.read_csv(benchmark, sep="\t")
        wall = float(b["s"].iloc[0])
        rss["max_rss_MB"] = float(b["max_rss"].iloc[0]) if "max_rss" in b else math.nan
    return wall, rss


def paper_columns(liquid, n, p_diss):
    """The seed paper's P_diss at the same liquid and N (nan where it has none) and our relative
    difference from it."""
    paper = PAPER_P_DISS.get(liquid, {}).get(int(n))
    return {"P_diss_paper_W": paper if paper is not None else math.nan,
            "rel_diff_paper": (p_diss - paper) / paper if paper else math.nan}


def run_columns(attrs, case):
    """What the run was: its size and steps, boundary and turbulence models, kernel support, the
    expected period error and the detuning it implies."""
    return {
        "n_fluid": int(attrs.get("n_fluid", 0)),
        "steps": int(attrs.get("steps", 0)),
        "boundary": case.get("boundary", ""),
        "turbulence": case.get("turbulence", ""),
        "kernel_support": float((case.get("model") or {}).get("kernel_support", math.nan)),
        "period_error_expected": float(case.get("period_error_expected", math.nan)),
        "sigma_ratio_numerical": float(case.get("sigma_ratio_numerical", math.nan)),
        # a refined run (sph-slosh refine, start_from): from which N, at which instant, which file
        "refined_from_N": float(attrs.get("parent_resolution", math.nan)),
        "refined_at_T": (float(attrs["parent_time"]) / float(case["period"])
                         if "parent_time" in attrs else math.nan),
        "parent_run": os.path.basename(str(attrs.get("parent_path", ""))),
    }


STAGE_COLUMNS = ("t_I_T", "t_II_T", "t_III_T", "t_IV_T",
                 "W_NF_I_J", "W_NF_II_J", "W_NF_III_J", "W_NF_IV_J",
                 "dE_M_I_J", "dE_M_II_J", "dE_M_III_J", "dE_M_IV_J")
ORBIT_COLUMNS = ("orbit_height", "orbit_width", "orbit_lean_deg", "orbit_lean_se_deg",
                 "orbit_phase_deg", "orbit_sense_area", "orbit_sense_lean", "orbit_senses_agree",
                 "swirl_growth_per_T")


def wall_band_volume(case):
    """The fraction of the liquid's volume at rest within 2h of the floor or a side wall: what
    the wall shares of the dissipation would be if it were spread evenly."""
    L, W, H, two_h = (float(case[k]) for k in ("length", "width", "depth", "h"))
    two_h *= 2.0
    inner = max(L - 2 * two_h, 0.0) * max(W - 2 * two_h, 0.0) * max(H - two_h, 0.0)
    return 1.0 - inner / (L * W * H)


def dissipation_split(t, s, window, case=None):
    """Where P_diss goes over the window: the molecular (P_V) and eddy-viscosity (P_V_turb) powers
    [W, dissipated > 0], their ratio (the dissipation-weighted mean of nu_t / nu: both powers are
    the same pair sums with mu and mu^T_ij), and the shares of each from the particles within 2h
    of the floor or a side wall (E_V_wall, E_V_turb_wall; nan for runs written before these
    series existed)."""
    rate = lambda k: dissipation_rate(t, s[k], window) if k in s else math.nan  # noqa: E731
    p_v, p_t = rate("E_V"), rate("E_V_turb")
    p_vw, p_tw = rate("E_V_wall"), rate("E_V_turb_wall")
    div = lambda a, b: a / b if b and np.isfinite(a) and np.isfinite(b) else math.nan  # noqa: E731
    return {"P_molecular_W": p_v, "P_eddy_W": p_t, "nu_t_over_nu": div(p_t, p_v),
            "eddy_wall_share": div(p_tw, p_t), "molecular_wall_share": div(p_vw, p_v),
            "wall_band_volume": wall_band_volume(case) if case else math.nan}


def probe_columns(path, t, window):
    """Per probe of the run (output.probes): probe_<name>_max (the largest value over the run:
    the highest surface or the peak pressure) and probe_<name>_amp (half the peak-to-peak value
    over the analysis window), nan-aware (a dry gauge or a probe out of the liquid is nan)."""
    from solver.runtime.output import read_probes
    row = {}
    m = np.asarray(t) >= t[-1] - window - 1e-12
    for name, v in read_probes(path).items():
        v = np.asarray(v, dtype=float)
        finite = np.isfinite(v)
        row[f"probe_{name}_max"] = float(np.max(v[finite])) if finite.any() else math.nan
        w = v[m & finite]
        row[f"probe_{name}_amp"] = float(0.5 * (w.max() - w.min())) if len(w) else math.nan
    return row


def transient_columns(t, s, case, window_periods=WINDOW_PERIODS, swirl_ratio=SWIRL_RATIO,
                      swirl_persist=SWIRL_PERSIST):
    """The transient stages (stages.transient_stages; times in periods, energies in J) and the
    orbit measures over the window (orbits.orbit_geometry on F / mg; swirl_growth_rate) of one
    run, as columns of the realizations table."""
    period = float(case["period"])
    st = transient_stages(t, s["E_M"], s["W_NF"], s["F_x"], s["F_y"], period,
                          swirl_ratio=swirl_ratio, swirl_persist=swirl_persist)
    row = {f"{k}_T" if k.startswith("t_") else k: v for k, v in st.items()}
    mg = float(case["rho0"]) * float(case["length"]) * float(case["width"]) \
        * float(case["depth"]) * G
    g = orbit_geometry(t, s["F_x"] / mg, s["F_y"] / mg, period, window_periods)
    row.update(orbit_height=g["height"], orbit_width=g["width"], orbit_lean_deg=g["lean_deg"],
               orbit_lean_se_deg=g["lean_se_deg"], orbit_phase_deg=g["phase_deg"],
               orbit_sense_area=g["sense_area"], orbit_sense_lean=g["sense_lean"],
               orbit_senses_agree=("" if g["senses_agree"] is None else
                                   "yes" if g["senses_agree"] else "no"),
               swirl_growth_per_T=swirl_growth_rate(t, s["F_x"], s["F_y"], period,
                                                    ratio=swirl_ratio))
    return row

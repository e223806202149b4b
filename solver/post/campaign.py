"""Campaign layer: case files from a campaign config, run summaries and the tables.

The Snakemake workflow (Snakefile, workflow/) calls these functions through thin scripts; they are
plain functions of files and dicts so that they can be unit tested without Snakemake.
"""
from __future__ import annotations

import copy
import json
import math
import os
import re

import h5py
import numpy as np
import yaml

from solver.case import resolve
from solver.physics import linear
from solver.physics.constants import G
from solver.physics.liquids import LIQUIDS, PAPER_REYNOLDS
from solver.post import analysis as an

# Seed paper, Table II: P_diss [W] in the quasi-periodic regime, by liquid and N = H/dx.
PAPER_P_DISS = {
    "water": {40: 7.98, 60: 7.66, 80: 7.62},
    "sunflower_oil": {40: 5.61, 60: 5.79, 80: 5.88},
    "castor_oil": {40: 5.45, 60: 5.44, 80: 5.44},
    "glycerin": {40: 4.87, 60: 4.77, 80: 4.76},
}
# Seed paper, Table I as printed: mass [kg], nu [m^2/s], Delta E [J], Re (docs/model.md §9.4).
PAPER_TABLE1 = {
    "water": (104.1, 1.02e-6, 153.1, 253100.0),
    "sunflower_oil": (131.7, 4.99e-5, 138.9, 5155.0),
    "castor_oil": (93.9, 1.04e-4, 147.4, 2469.0),
    "glycerin": (100.3, 1.20e-3, 193.6, 214.8),
}
# The paper's free-surface instants (Fig. 3), in forcing periods.
PAPER_INSTANTS = (10.50, 20.50, 53.75, 58.00, 63.25)


def run_name(liquid, n, frequency_ratio=None, amplitude_ratio=None, realization=None,
             variant=None):
    """{liquid}_N{N}[_v-{variant}][_f{ratio}][_a{ratio}][_r{k}]: the name of one run (and of its
    case)."""
    name = f"{liquid}_N{n}"
    if variant is not None:
        name += f"_v-{variant}"
    if frequency_ratio is not None:
        name += f"_f{frequency_ratio:g}"
    if amplitude_ratio is not None:
        name += f"_a{amplitude_ratio:g}"
    if realization is not None:
        name += f"_r{realization}"
    return name


def case_name(spec):
    """The case a run belongs to (its realizations pooled): the run name without _r{k}."""
    return run_name(spec["liquid"], spec["N"], spec.get("frequency_ratio"),
                    spec.get("amplitude_ratio"), variant=spec.get("variant"))


def realizations_of(config, liquid, n=None):
    """K for one liquid at resolution n: realizations_per_liquid[liquid], else
    realizations_per_resolution[n], else realizations (default 1)."""
    per = config.get("realizations_per_liquid") or {}
    if liquid in per:
        return int(per[liquid])
    per_n = {int(k): v for k, v in (config.get("realizations_per_resolution") or {}).items()}
    if n is not None and int(n) in per_n:
        return int(per_n[int(n)])
    return int(config.get("realizations", 1) or 1)


def resolutions_of(config, liquid):
    """The resolutions of one liquid: resolutions_per_liquid[liquid], else resolutions."""
    per = config.get("resolutions_per_liquid") or {}
    return list(per.get(liquid, config.get("resolutions") or []))


def expand_matrix(config):
    """Every run of a campaign config: {run name: spec} with spec = dict(liquid, N, variant (None
    without `variants`), frequency_ratio, amplitude_ratio (None without a sweep), realization
    (None when K = 1))."""
    sweep = config.get("sweep") or {}
    fr = sweep.get("frequency_ratios") or [None]
    ar = sweep.get("amplitude_ratios") or [None]
    variants = list(config.get("variants") or {}) or [None]
    runs = {}
    for liquid in config.get("liquids") or []:
        for n in resolutions_of(config, liquid):
            k_max = realizations_of(config, liquid, n)
            for v in variants:
                for f in fr:
                    for a in ar:
                        for k in (range(k_max) if k_max > 1 else [None]):
                            spec = {"liquid": liquid, "N": int(n), "frequency_ratio": f,
                                    "amplitude_ratio": a, "realization": k}
                            if v is not None:
                                spec["variant"] = v
                            runs[run_name(liquid, n, f, a, k, v)] = spec
    return runs


def representative_runs(runs):
    """One run per (liquid, N) for the figures that show single runs: realization 0 of the first
    sweep point.  {(liquid, N): run name}."""
    out = {}
    for name, s in runs.items():
        out.setdefault((s["liquid"], s["N"]), name)
    return out


def case_raw_spec(config, spec):
    """The case mapping of one run of expand_matrix: the campaign's case, with the sweep's
    forcing (period T1 / frequency_ratio, amplitude amplitude_ratio x L) and the realization."""
    raw = case_raw(config, spec["liquid"], spec["N"])
    raw["name"] = run_name(spec["liquid"], spec["N"], spec.get("frequency_ratio"),
                           spec.get("amplitude_ratio"), spec.get("realization"),
                           spec.get("variant"))
    if spec.get("variant") is not None:
        apply_variant(raw, (config.get("variants") or {})[spec["variant"]], spec["variant"])
    forcing = raw["forcing"]
    if spec.get("frequency_ratio") is not None:
        from solver.physics.linear import natural_frequency
        sigma1 = natural_frequency(raw["tank"]["length"], raw["tank"]["width"],
                                      raw["fill_height"], 1, 0)
        forcing["period"] = 2 * math.pi / (sigma1 * float(spec["frequency_ratio"]))
    if spec.get("amplitude_ratio") is not None:
        forcing["amplitude"] = float(spec["amplitude_ratio"]) * raw["tank"]["length"]
    if spec.get("realization"):
        forcing["realization"] = int(spec["realization"])
    return raw


def case_raw(config, liquid, n):
    """The case mapping (docs/case-file.md) of one campaign job."""
    model = copy.deepcopy(config.get("model", {}))
    model.update(copy.deepcopy(config.get("model_per_liquid", {}).get(liquid, {})))
    output = copy.deepcopy(config.get("output", {}))
    raw = {
        "name": run_name(liquid, n),
        "tank": dict(config["tank"]),
        "fill_height": config["fill_height"],
        "liquid": liquid,
        "resolution": int(n),
        "forcing": dict(config["forcing"]),
        "duration_periods": config["duration_periods"],
        "model": model,
        "output": output,
    }
    return raw


def apply_variant(raw, knobs, name="?"):
    """Apply a campaign variant (a mapping of model keys) to a case mapping, in place.  The key
    sound_speed_factor means c0 = factor x the auto value 10 sqrt(2 g H)."""
    knobs = dict(knobs or {})
    factor = knobs.pop("sound_speed_factor", None)
    raw["model"].update(copy.deepcopy(knobs))
    if factor is not None:
        if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not factor > 0:
            raise ValueError(f"campaign key 'variants.{name}.sound_speed_factor': "
                             f"got {factor!r}; allowed: a number > 0 (c0 as a multiple of the "
                             "automatic value)")
        probe = copy.deepcopy(raw)
        probe["model"]["sound_speed"] = "auto"
        raw["model"]["sound_speed"] = float(factor) * resolve(probe).c0
    return raw


def check_config(config):
    """Resolve every case of the matrix once (raises CaseError naming the key) before any job."""
    liquids = config.get("liquids") or []
    resolutions = config.get("resolutions") or []
    if not liquids or not resolutions:
        raise ValueError("campaign key 'liquids'/'resolutions': the matrix is empty; "
                         "give at least one liquid and one resolution")
    for liquid in liquids:
        if liquid not in LIQUIDS:
            raise ValueError(f"campaign key 'liquids': unknown liquid {liquid!r}; allowed: "
                             + ", ".join(sorted(LIQUIDS)))
    for key in ("realizations_per_liquid", "resolutions_per_liquid"):
        for liquid in config.get(key) or {}:
            if liquid not in liquids:
                raise ValueError(f"campaign key '{key}.{liquid}': not one of the campaign's "
                                 "liquids (" + ", ".join(liquids) + ")")
    for name, knobs in (config.get("variants") or {}).items():
        if not re.fullmatch(r"[A-Za-z0-9_.+-]+", str(name)):
            raise ValueError(f"campaign key 'variants.{name}': not a valid variant name; allowed: "
                             "letters, digits and _ . + - (it becomes part of file names)")
        if not isinstance(knobs, dict):
            raise ValueError(f"campaign key 'variants.{name}': got {knobs!r}; allowed: a mapping "
                             "of model keys (and sound_speed_factor)")
    for spec in expand_matrix(config).values():
        resolve(case_raw_spec(config, spec))


def write_case(config, liquid, n, path):
    raw = case_raw(config, liquid, n)
    resolve(raw)
    with open(path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(raw, fh, sort_keys=False)


# ----------------------------------------------------------------------------------------------
class RunFileError(OSError):
    """A run's output file that cannot be read (truncated, overwritten, not HDF5)."""


def run_file_problem(path):
    """Why the output file ``path`` cannot serve as a finished run, or None when it can."""
    try:
        with h5py.File(path, "r") as f:
            status = f.attrs.get("status")
            status = status.decode() if isinstance(status, bytes) else status
            if status not in ("complete", "failed"):
                return f"status = {status!r}, not a finished run"
            if "timeseries" in f and "t" in f["timeseries"]:
                f["timeseries"]["t"][()]
            elif status == "complete":  # (a run that failed at once may have none)
                return "no time series"
    except Exception as exc:  # noqa: BLE001 (h5py: OSError, KeyError, RuntimeError, ...)
        return f"cannot be read ({type(exc).__name__}: {str(exc).splitlines()[0][:120]})"
    return None


def set_aside_damaged_runs(matrices):
    """Move every existing run file of the matrices ({prefix: (config, runs)}) that cannot be read
    to ``<run>.h5.damaged`` (its XDMF sidecar too), so that the campaign reruns it; one message
    per file moved.  A run file only appears when its run has ended (the solver renames it into
    place), so an unreadable one was damaged afterwards."""
    moved = []
    for prefix, (_cfg, runs) in matrices.items():
        for run in runs:
            path = os.path.join(prefix, "runs", f"{run}.h5")
            if not os.path.exists(path):
                continue
            why = run_file_problem(path)
            if why is None:
                continue
            os.replace(path, path + ".damaged")
            xdmf = os.path.splitext(path)[0] + ".xdmf"
            if os.path.exists(xdmf):
                os.replace(xdmf, xdmf + ".damaged")
            moved.append(f"run file {path} {why}: moved to {path}.damaged, the run is redone")
    return moved


def read_run(path):
    """(series dict, attrs dict, case dict) of one output file; RunFileError (one line) if it
    cannot be read."""
    why = run_file_problem(path)
    if why is not None:
        raise RunFileError(f"{path}: {why}; delete it (or rerun the campaign, which sets damaged "
                           "run files aside) and run the case again")
    with h5py.File(path, "r") as f:
        series = {k: f["timeseries"][k][()] for k in f["timeseries"]}
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    case = yaml.safe_load(attrs.get("case_yaml", "{}")) or {}
    return series, attrs, case


def summarise_run(path, liquid, n, window_periods=20.0, swirl_ratio=0.3, swirl_persist=3,
                  benchmark=None, spec=None, regime=None, quasi_periodic_tolerance=0.1):
    """One row of the realizations table, from an output file (and its Snakemake benchmark TSV).

    ``spec``: the run's place in the matrix (expand_matrix: frequency_ratio, amplitude_ratio,
    realization); ``regime``: thresholds of analysis.classify_regime."""
    spec = spec or {}
    row = {"liquid": liquid, "N": int(n), "case": case_name({"liquid": liquid, "N": int(n), **spec}),
           "variant": spec.get("variant"),
           "frequency_ratio": spec.get("frequency_ratio"),
           "amplitude_ratio": spec.get("amplitude_ratio"),
           "realization": spec.get("realization") or 0}
    if not os.path.exists(path):
        row.update(status="missing")
        return row
    s, attrs, case = read_run(path)
    period = float(case["period"])
    t = s.get("t", np.zeros(0))
    status = str(attrs.get("status", "unknown"))
    if len(t) < 3:  # failed at once: nothing to analyse
        row.update(status=status, note=str(attrs.get("reason", status)),
                   Re=linear.reynolds(float(case["depth"]), float(case["nu"])),
                   t_end_T=float(t[-1] / period) if len(t) else 0.0,
                   wall_seconds=float(attrs.get("wall_seconds", math.nan)))
        return row
    window = window_periods * period
    p_diss = an.dissipation_rate(t, s["E_diss"], window)
    p_in = an.mean_input_power(t, s["W_NF"], window)
    p_bal = an.dissipation_rate(t, s["E_diss_balance"], window)
    # where P_diss goes: the viscous and eddy-viscosity terms (the model's physics) and the
    # numerical terms (density diffusion, shifting, wall terms: E_N), docs/output.md
    p_model = (an.dissipation_rate(t, s["E_V"], window) + an.dissipation_rate(t, s["E_V_turb"], window)
               if "E_V" in s and "E_V_turb" in s else math.nan)
    p_num = an.dissipation_rate(t, s["E_N"], window) if "E_N" in s else math.nan
    split = dissipation_split(t, s, window, case)
    onset = an.swirl_onset(t, s["F_x"], s["F_y"], period, swirl_ratio, swirl_persist)
    direction = (an.rotation_direction(s["F_x"], s["F_y"], t, onset * period)
                 if onset is not None else "none")
    depth = float(case["depth"])
    nu = float(case["nu"])
    reg = an.classify_regime(t, s["F_x"], s["F_y"], period,
                             **dict({"window_periods": window_periods}, **(regime or {})))
    qp = an.quasi_periodic(p_diss, p_in, quasi_periodic_tolerance)
    row.update(regime=reg["regime"], regime_sense=reg["sense"],
               transverse_ratio=reg["transverse_ratio"], steady_fraction=reg["steady_fraction"],
               modulation=reg["modulation"], quasi_periodic=bool(qp),
               frequency_ratio_actual=float(case["T1"]) / period,
               amplitude_ratio_actual=float(case["amplitude"]) / float(case["length"]))
    row.update(transient_columns(t, s, case, window_periods, swirl_ratio, swirl_persist))
    row.update(probe_columns(path, t, window_periods * period))
    if not qp and status == "complete":
        row["note"] = (f"window not quasi-periodic: P_input {p_in:.3g} W vs P_diss {p_diss:.3g} W "
                       f"(tolerance {100 * quasi_periodic_tolerance:g} %)")
    paper = PAPER_P_DISS.get(liquid, {}).get(int(n))
    wall = float(attrs.get("wall_seconds", math.nan))
    if benchmark and os.path.exists(benchmark):
        import pandas as pd
        b = pd.read_csv(benchmark, sep="\t")
        wall = float(b["s"].iloc[0])
        row["max_rss_MB"] = float(b["max_rss"].iloc[0]) if "max_rss" in b else math.nan
    row.update({
        "status": status,
        "t_end_T": float(t[-1] / period) if len(t) else 0.0,
        "window_T": window_periods,
        "Re": linear.reynolds(depth, nu),
        "Re_paper_printed": PAPER_REYNOLDS.get(liquid, math.nan),
        "P_diss_W": p_diss,
        "P_diss_balance_W": p_bal,
        "P_input_W": p_in,
        "P_model_W": p_model,
        "P_numerical_W": p_num,
        **split,
        "closure_error": an.closure_error(s["E_diss"], s["E_diss_balance"]),
        "swirl_onset_T": onset if onset is not None else math.nan,
        "swirl_direction": direction,
        "P_diss_paper_W": paper if paper is not None else math.nan,
        "rel_diff_paper": (p_diss - paper) / paper if paper else math.nan,
        "wall_seconds": wall,
        "n_fluid": int(attrs.get("n_fluid", 0)),
        "steps": int(attrs.get("steps", 0)),
        "boundary": case.get("boundary", ""),
        "turbulence": case.get("turbulence", ""),
        "kernel_support": float((case.get("model") or {}).get("kernel_support", math.nan)),
        "period_error_expected": float(case.get("period_error_expected", math.nan)),
        "sigma_ratio_numerical": float(case.get("sigma_ratio_numerical", math.nan)),
    })
    if status != "complete":
        row["note"] = str(attrs.get("reason", status))
    return row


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
    rate = lambda k: an.dissipation_rate(t, s[k], window) if k in s else math.nan  # noqa: E731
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


def transient_columns(t, s, case, window_periods=20.0, swirl_ratio=0.3, swirl_persist=3):
    """The transient stages (analysis.transient_stages; times in periods, energies in J) and the
    orbit measures over the window (analysis.orbit_geometry on F / mg; swirl_growth_rate) of one
    run, as columns of the realizations table."""
    period = float(case["period"])
    st = an.transient_stages(t, s["E_M"], s["W_NF"], s["F_x"], s["F_y"], period,
                             swirl_ratio=swirl_ratio, swirl_persist=swirl_persist)
    row = {f"{k}_T" if k.startswith("t_") else k: v for k, v in st.items()}
    mg = float(case["rho0"]) * float(case["length"]) * float(case["width"]) \
        * float(case["depth"]) * G
    g = an.orbit_geometry(t, s["F_x"] / mg, s["F_y"] / mg, period, window_periods)
    row.update(orbit_height=g["height"], orbit_width=g["width"], orbit_lean_deg=g["lean_deg"],
               orbit_lean_se_deg=g["lean_se_deg"], orbit_phase_deg=g["phase_deg"],
               orbit_sense_area=g["sense_area"], orbit_sense_lean=g["sense_lean"],
               orbit_senses_agree=("" if g["senses_agree"] is None else
                                   "yes" if g["senses_agree"] else "no"),
               swirl_growth_per_T=an.swirl_growth_rate(t, s["F_x"], s["F_y"], period,
                                                       ratio=swirl_ratio))
    return row


REALIZATION_COLUMNS = ("case", "liquid", "N", "variant", "frequency_ratio", "amplitude_ratio", "realization",
                       "status", "P_diss_W", "P_input_W", "quasi_periodic", "closure_error",
                       "swirl_onset_T", "swirl_direction", "regime", "regime_sense",
                       "transverse_ratio", "steady_fraction", "modulation") + STAGE_COLUMNS \
    + ORBIT_COLUMNS + ("t_end_T", "wall_seconds", "max_rss_MB", "steps", "note")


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


def pool_case(rows):
    """One row of the dissipation table from the rows of one case's realizations: the means and
    their spread (analysis.ensemble_stats), the swirl fraction, the onset spread, the direction
    and regime counts, the realizations whose window is not quasi-periodic."""
    first = dict(rows[0])
    done = [r for r in rows if r.get("status") == "complete"]
    out = {k: first.get(k) for k in ("liquid", "N", "case", "variant", "frequency_ratio",
                                     "amplitude_ratio",
                                     "Re", "Re_paper_printed", "P_diss_paper_W", "window_T",
                                     "boundary", "turbulence", "kernel_support",
                                     "period_error_expected", "sigma_ratio_numerical",
                                     "n_fluid")}
    out["n_realizations"] = len(done)
    out["status"] = ("complete" if len(done) == len(rows) else
                     str(first.get("status")) if len(rows) == 1 else
                     f"{len(done)} of {len(rows)} complete")
    for key, name in (("P_diss_W", "P_diss"), ("P_input_W", "P_input"),
                      ("P_diss_balance_W", "P_diss_balance"), ("P_model_W", "P_model"),
                      ("P_numerical_W", "P_numerical"), ("P_molecular_W", "P_molecular"),
                      ("P_eddy_W", "P_eddy")):
        st = an.ensemble_stats([r.get(key) for r in done])
        out[f"{name}_W"] = st["mean"]
        if name == "P_diss":
            out.update(P_diss_std_W=st["std"], P_diss_ci95_W=st["ci95"], P_diss_min_W=st["min"],
                       P_diss_max_W=st["max"], statistics_note=st["note"])
    for key in ("nu_t_over_nu", "eddy_wall_share", "molecular_wall_share", "wall_band_volume"):
        out[key] = an.ensemble_stats([r.get(key) for r in done])["mean"]
    out["closure_error"] = max((r.get("closure_error", math.nan) for r in done), default=math.nan)
    paper = out.get("P_diss_paper_W")
    out["rel_diff_paper"] = ((out["P_diss_W"] - paper) / paper
                             if paper is not None and np.isfinite(paper) else math.nan)
    onsets = [r.get("swirl_onset_T") for r in done]
    onsets = [o for o in onsets if o is not None and np.isfinite(o)]
    out["swirl_fraction"] = len(onsets) / len(done) if done else math.nan
    o = an.ensemble_stats(onsets)
    out.update(swirl_onset_T=o["mean"], swirl_onset_min_T=o["min"], swirl_onset_max_T=o["max"],
               swirl_onset_std_T=o["std"])
    dirs = [r.get("swirl_direction", "none") for r in done]
    out["swirl_direction"] = _counts(dirs, ("anticlockwise", "clockwise", "none"))
    regimes = [r.get("regime", "") for r in done]
    out["regime"] = _majority(regimes)
    out["regime_counts"] = _counts(regimes, ("planar", "swirling", "irregular", "undetermined"))
    out.update(pool_transient(done))
    for key in sorted({k for r in done for k in r if k.startswith("probe_")}):
        out[key] = an.ensemble_stats([r.get(key) for r in done])["mean"]
    not_qp = [str(r.get("realization", 0)) for r in done if not r.get("quasi_periodic", True)]
    out["quasi_periodic"] = not not_qp
    notes = [r["note"] for r in rows if r.get("note")]
    if not_qp:
        notes.insert(0, f"window not quasi-periodic in realization(s) {', '.join(not_qp)} "
                        "(P_input and P_diss differ by more than the tolerance)")
    out["note"] = "; ".join(dict.fromkeys(notes))
    out["t_end_T"] = min((r.get("t_end_T", math.nan) for r in rows), default=math.nan)
    out["wall_seconds"] = float(np.nansum([r.get("wall_seconds", math.nan) for r in rows]))
    out["max_rss_MB"] = max((r.get("max_rss_MB", math.nan) for r in rows), default=math.nan)
    return out


def pool_transient(done):
    """The stage ends (mean over the realizations that reach each; stages_reached counts them),
    the mean orbit height and swirl growth rate, and how often the two senses agree."""
    out = {}
    reached = []
    for name in ("I", "II", "III", "IV"):
        st = an.ensemble_stats([r.get(f"t_{name}_T") for r in done])
        out[f"t_{name}_T"] = st["mean"]
        reached.append(f"{name} {st['n']}")
    out["stages_reached"] = ", ".join(reached) + f" of {len(done)}" if done else ""
    for key in ("orbit_height", "swirl_growth_per_T"):
        out[key] = an.ensemble_stats([r.get(key) for r in done])["mean"]
    agree = [r.get("orbit_senses_agree", "") for r in done]
    out["orbit_senses_agree"] = ", ".join(f"{w} {agree.count(k)}" for k, w in
                                          (("yes", "agree"), ("no", "disagree")) if agree.count(k))
    return out


def _counts(values, order):
    c = {k: values.count(k) for k in order if values.count(k)}
    return ", ".join(f"{k} {v}" for k, v in c.items()) if c else ""


def _majority(values):
    if not values:
        return ""
    best = max(set(values), key=lambda v: (values.count(v), v == "irregular"))
    return best if values.count(best) > len(values) / 2 else "mixed"


def pool_realizations(rows):
    """The rows of the dissipation table (one per case) from the rows of every run."""
    by_case = {}
    for r in rows:
        by_case.setdefault(r.get("case") or run_name(r["liquid"], r["N"]), []).append(r)
    return [pool_case(rs) for rs in by_case.values()]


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
                       "wall_seconds", "max_rss_MB", "statistics_note", "note")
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
        f"{window.iloc[0]:g} forcing periods; P_input: mean power of the non-inertial forces over "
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

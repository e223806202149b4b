"""Pooling the realizations of a case: one row of the dissipation table (means, spread, swirl
fraction, direction and regime counts, transient stages) from the rows of its runs."""
from __future__ import annotations

import math

import numpy as np

from solver.post.ensembles import ensemble_stats
from solver.post.matrix import run_name


def pool_case(rows):
    """One row of the dissipation table from the rows of one case's realizations: the means and
    their spread (ensembles.ensemble_stats), the swirl fraction, the onset spread, the direction
    and regime counts, the realizations whose window is not quasi-periodic."""
    first = dict(rows[0])
    done = [r for r in rows if r.get("status") == "complete"]
    out = {k: first.get(k) for k in ("liquid", "N", "case", "variant", "frequency_ratio",
                                     "amplitude_ratio",
                                     "Re", "Re_paper_printed", "P_diss_paper_W", "window_T",
                                     "boundary", "turbulence", "kernel_support",
                                     "period_error_expected", "sigma_ratio_numerical",
                                     "n_fluid", "refined_from_N", "refined_at_T")}
    # the wall time of the path to this case's numbers: a refined run's own and, when the
    # summaries give it, its coarse run's up to the switch (wall_path_seconds)
    out["wall_path_seconds"] = ensemble_stats([r.get("wall_path_seconds", r.get("wall_seconds"))
                                               for r in done])["mean"]
    out["n_realizations"] = len(done)
    out["status"] = ("complete" if len(done) == len(rows) else
                     str(first.get("status")) if len(rows) == 1 else
                     f"{len(done)} of {len(rows)} complete")
    for key, name in (("P_diss_W", "P_diss"), ("P_input_W", "P_input"),
                      ("P_diss_balance_W", "P_diss_balance"), ("P_model_W", "P_model"),
                      ("P_numerical_W", "P_numerical"), ("P_molecular_W", "P_molecular"),
                      ("P_eddy_W", "P_eddy")):
        st = ensemble_stats([r.get(key) for r in done])
        out[f"{name}_W"] = st["mean"]
        if name == "P_diss":
            out.update(P_diss_std_W=st["std"], P_diss_ci95_W=st["ci95"], P_diss_min_W=st["min"],
                       P_diss_max_W=st["max"], statistics_note=st["note"])
    for key in ("nu_t_over_nu", "eddy_wall_share", "molecular_wall_share", "wall_band_volume"):
        out[key] = ensemble_stats([r.get(key) for r in done])["mean"]
    out["closure_error"] = max((r.get("closure_error", math.nan) for r in done), default=math.nan)
    paper = out.get("P_diss_paper_W")
    out["rel_diff_paper"] = ((out["P_diss_W"] - paper) / paper
                             if paper is not None and np.isfinite(paper) else math.nan)
    onsets = [r.get("swirl_onset_T") for r in done]
    onsets = [o for o in onsets if o is not None and np.isfinite(o)]
    out["swirl_fraction"] = len(onsets) / len(done) if done else math.nan
    o = ensemble_stats(onsets)
    out.update(swirl_onset_T=o["mean"], swirl_onset_min_T=o["min"], swirl_onset_max_T=o["max"],
               swirl_onset_std_T=o["std"])
    dirs = [r.get("swirl_direction", "none") for r in done]
    out["swirl_direction"] = _counts(dirs, ("anticlockwise", "clockwise", "none"))
    regimes = [r.get("regime", "") for r in done]
    out["regime"] = _majority(regimes)
    out["regime_counts"] = _counts(regimes, ("planar", "swirling", "irregular", "undetermined"))
    out.update(pool_transient(done))
    for key in sorted({k for r in done for k in r if k.startswith("probe_")}):
        out[key] = ensemble_stats([r.get(key) for r in done])["mean"]
    not_qp = [str(r.get("realization", 0)) for r in done if not r.get("quasi_periodic", True)]
    out["quasi_periodic"] = not not_qp
    notes = [r["note"] for r in rows if r.get("note")]
    early = [r for r in done if r.get("stopped_early")]
    if early:  # (case key early_stop) their windows are shorter: the table gives the shortest
        ws = [float(r.get("window_T", math.nan)) for r in done]
        out["window_T"] = min(ws)
        notes.insert(0, f"{len(early)} of {len(done)} realizations stopped once the window had "
                        f"converged (early_stop): windows of {min(ws):g}-{max(ws):g} periods")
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
        st = ensemble_stats([r.get(f"t_{name}_T") for r in done])
        out[f"t_{name}_T"] = st["mean"]
        reached.append(f"{name} {st['n']}")
    out["stages_reached"] = ", ".join(reached) + f" of {len(done)}" if done else ""
    for key in ("orbit_height", "swirl_growth_per_T"):
        out[key] = ensemble_stats([r.get(key) for r in done])["mean"]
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

"""Campaign layer (issue 4): case files from a campaign config, run summaries and the tables.

The Snakemake workflow (Snakefile, workflow/) calls these functions through thin scripts; they are
plain functions of files and dicts so that they can be unit tested without Snakemake.
"""
from __future__ import annotations

import copy
import json
import math
import os

import h5py
import numpy as np
import yaml

from . import analysis as an
from .case import G, resolve
from .liquids import LIQUIDS, PAPER_REYNOLDS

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


def run_name(liquid, n):
    return f"{liquid}_N{n}"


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
    for liquid in liquids:
        for n in resolutions:
            resolve(case_raw(config, liquid, n))


def write_case(config, liquid, n, path):
    raw = case_raw(config, liquid, n)
    resolve(raw)
    with open(path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(raw, fh, sort_keys=False)


# ----------------------------------------------------------------------------------------------
def read_run(path):
    """(series dict, attrs dict, case dict) of one output file."""
    with h5py.File(path, "r") as f:
        series = {k: f["timeseries"][k][()] for k in f["timeseries"]}
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    case = yaml.safe_load(attrs.get("case_yaml", "{}")) or {}
    return series, attrs, case


def summarise_run(path, liquid, n, window_periods=20.0, swirl_ratio=0.3, swirl_persist=3,
                  benchmark=None):
    """One row of the dissipation table, from an output file (and its Snakemake benchmark TSV)."""
    row = {"liquid": liquid, "N": int(n)}
    if not os.path.exists(path):
        row.update(status="missing")
        return row
    s, attrs, case = read_run(path)
    period = float(case["period"])
    t = s.get("t", np.zeros(0))
    status = str(attrs.get("status", "unknown"))
    if len(t) < 3:  # failed at once: nothing to analyse
        row.update(status=status, note=str(attrs.get("reason", status)),
                   Re=an.reynolds(float(case["depth"]), float(case["nu"])),
                   t_end_T=float(t[-1] / period) if len(t) else 0.0,
                   wall_seconds=float(attrs.get("wall_seconds", math.nan)))
        return row
    window = window_periods * period
    p_diss = an.dissipation_rate(t, s["E_diss"], window)
    p_in = an.mean_input_power(t, s["W_NF"], window)
    p_bal = an.dissipation_rate(t, s["E_diss_balance"], window)
    onset = an.swirl_onset(t, s["F_x"], s["F_y"], period, swirl_ratio, swirl_persist)
    direction = (an.rotation_direction(s["F_x"], s["F_y"], t, onset * period)
                 if onset is not None else "none")
    depth = float(case["depth"])
    nu = float(case["nu"])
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
        "Re": an.reynolds(depth, nu),
        "Re_paper_printed": PAPER_REYNOLDS.get(liquid, math.nan),
        "P_diss_W": p_diss,
        "P_diss_balance_W": p_bal,
        "P_input_W": p_in,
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
    })
    if status != "complete":
        row["note"] = str(attrs.get("reason", status))
    return row


DISSIPATION_COLUMNS = ("liquid", "N", "status", "Re", "Re_paper_printed", "P_diss_W", "P_input_W",
                       "P_diss_balance_W", "closure_error", "P_diss_paper_W", "rel_diff_paper",
                       "swirl_onset_T", "swirl_direction", "t_end_T", "window_T", "boundary",
                       "turbulence", "n_fluid", "steps", "wall_seconds", "max_rss_MB", "note")


def dissipation_table(rows):
    import pandas as pd
    df = pd.DataFrame(rows)
    for c in DISSIPATION_COLUMNS:
        if c not in df:
            df[c] = np.nan if c not in ("note", "status", "swirl_direction") else ""
    df = df[list(DISSIPATION_COLUMNS)].sort_values(["liquid", "N"]).reset_index(drop=True)
    return df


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

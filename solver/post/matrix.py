"""The campaign matrix: run and case names, the runs of a campaign config (liquids x resolutions
x variants x sweep x realizations), and the case file of each run.

The Snakemake workflow (Snakefile, workflow/) calls these through thin scripts; they are plain
functions of dicts so that they can be unit tested without Snakemake.
"""
from __future__ import annotations

import copy
import math
import re

import yaml

from solver.case import resolve
from solver.case.raw import raw_case, scaled_sound_speed
from solver.physics.liquids import LIQUIDS


def run_name(liquid, n, frequency_ratio=None, amplitude_ratio=None, realization=None,
             variant=None, refined_from=None):
    """{liquid}_N{N}[_rf{N0}][_v-{variant}][_f{ratio}][_a{ratio}][_r{k}]: the name of one run (and
    of its case); _rf{N0}: refined from the run at N0 (campaign key ``refine``)."""
    name = f"{liquid}_N{n}"
    if refined_from is not None:
        name += f"_rf{refined_from}"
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
                    spec.get("amplitude_ratio"), variant=spec.get("variant"),
                    refined_from=spec.get("refined_from"))


def refine_of(config, liquid):
    """The cascade of one liquid (campaign key ``refine``: {liquid or 'all': {from, at_periods}}),
    or None: a coarse run at N = from, and every finer N of the liquid refined from it at
    at_periods (sph-slosh refine, docs/campaign.md)."""
    per = config.get("refine") or {}
    r = per.get(liquid, per.get("all"))
    return None if r is None else {"from": int(r["from"]), "at_periods": float(r["at_periods"])}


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
        cascade = refine_of(config, liquid)
        ns = resolutions_of(config, liquid)
        if cascade is not None and cascade["from"] not in ns:  # the coarse run is a row too
            ns = sorted(set(ns) | {cascade["from"]})
        # the coarse run of a cascade runs every realization one of its refined runs starts from
        k_coarse = (max(realizations_of(config, liquid, n) for n in ns if n >= cascade["from"])
                    if cascade is not None else None)
        for n in ns:
            k_max = realizations_of(config, liquid, n)
            rf = cascade["from"] if cascade is not None and n > cascade["from"] else None
            if cascade is not None and n == cascade["from"]:
                k_max = k_coarse
            for v in variants:
                for f in fr:
                    for a in ar:
                        for k in (range(k_max) if k_max > 1 else [None]):
                            spec = {"liquid": liquid, "N": int(n), "frequency_ratio": f,
                                    "amplitude_ratio": a, "realization": k}
                            if v is not None:
                                spec["variant"] = v
                            if rf is not None:
                                spec["refined_from"] = rf
                                spec["parent"] = run_name(liquid, rf, f, a,
                                                          _coarse_k(k, k_coarse), v)
                            runs[run_name(liquid, n, f, a, k, v, rf)] = spec
    return runs


def _coarse_k(k, k_coarse):
    """The realization label of the coarse run a refined run with label ``k`` starts from (None
    for a campaign with one realization; a refined run of K = 1 beside a coarse run of K > 1 starts
    from realization 0)."""
    if k_coarse > 1:
        return 0 if k is None else k
    return None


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
    cascade = refine_of(config, spec["liquid"])
    if cascade is not None:
        if spec.get("refined_from") is not None:  # refined from the coarse run of this point
            raw["name"] = run_name(spec["liquid"], spec["N"], spec.get("frequency_ratio"),
                                   spec.get("amplitude_ratio"), spec.get("realization"),
                                   spec.get("variant"), spec["refined_from"])
            raw["start_from"] = {"run": f"../runs/{spec['parent']}.h5",
                                 "time": cascade["at_periods"] * _period_of(raw)}
        elif spec["N"] == cascade["from"]:  # the coarse run: a snapshot at the switch
            # (and no early stop: it must reach the switch whatever its own window does)
            raw.pop("early_stop", None)
            out = raw["output"]
            out["snapshot_periods"] = sorted(set(out.get("snapshot_periods") or [])
                                             | {cascade["at_periods"]})
    return raw


def _period_of(raw):
    """The forcing period of a raw case [s] (``auto``: the linear theory's mode (1,0))."""
    period = raw["forcing"].get("period", "auto")
    if period == "auto":
        from solver.physics.linear import natural_frequency
        return 2 * math.pi / natural_frequency(raw["tank"]["length"], raw["tank"]["width"],
                                               raw["fill_height"], 1, 0)
    return float(period)


def case_raw(config, liquid, n):
    """The case mapping (docs/case-file.md) of one campaign job."""
    model = copy.deepcopy(config.get("model", {}))
    model.update(copy.deepcopy(config.get("model_per_liquid", {}).get(liquid, {})))
    output = copy.deepcopy(config.get("output", {}))
    extra = {}
    es = config.get("early_stop")
    if es not in (None, False):  # the early stop's window is the campaign's analysis window
        es = {} if es is True else copy.deepcopy(es)
        if isinstance(es, dict) and "window_periods" in (config.get("analysis") or {}):
            es.setdefault("window_periods", config["analysis"]["window_periods"])
        extra["early_stop"] = es
    return raw_case(config["tank"], config["fill_height"], liquid, n, name=run_name(liquid, n),
                    forcing=config["forcing"], duration_periods=config["duration_periods"],
                    model=model, output=output, **extra)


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
        raw["model"]["sound_speed"] = scaled_sound_speed(raw, factor)
    return raw


def check_config(config, resolve_cases=True):
    """Check the matrix of a campaign config (ValueError naming the key) and, with
    ``resolve_cases``, resolve every case once (raises CaseError naming the key) before any job;
    returns resolved_cases(config) then, else None."""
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
    es, window = config.get("early_stop"), (config.get("analysis") or {}).get("window_periods")
    if isinstance(es, dict) and "window_periods" in es and window is not None \
            and float(es["window_periods"]) != float(window):
        raise ValueError(f"campaign key 'early_stop.window_periods': got {es['window_periods']!r}; "
                         f"allowed: the campaign's analysis window ({window:g}, "
                         "analysis.window_periods), or leave it out")
    for liquid, r in (config.get("refine") or {}).items():
        if liquid != "all" and liquid not in liquids:
            raise ValueError(f"campaign key 'refine.{liquid}': not one of the campaign's liquids "
                             "(" + ", ".join(liquids) + ") or 'all'")
        if not isinstance(r, dict) or set(r) != {"from", "at_periods"}:
            raise ValueError(f"campaign key 'refine.{liquid}': got {r!r}; allowed: a mapping "
                             "{from: N, at_periods: T}")
        at, dur = float(r["at_periods"]), float(config.get("duration_periods", 0))
        if not 0 < at < dur:
            raise ValueError(f"campaign key 'refine.{liquid}.at_periods': got {at:g}; allowed: "
                             f"0 < at_periods < duration_periods = {dur:g}")
        every = float((config.get("output") or {}).get("sample_every_periods", 0.025))
        if abs(at / every - round(at / every)) > 1e-6:
            raise ValueError(f"campaign key 'refine.{liquid}.at_periods': got {at:g}; allowed: "
                             f"a multiple of output.sample_every_periods = {every:g} (the switch "
                             "is a sample instant of the coarse run)")
        for lq in (liquids if liquid == "all" else [liquid]):
            if not any(int(n) > int(r["from"]) for n in resolutions_of(config, lq)):
                raise ValueError(f"campaign key 'refine.{liquid}.from': {r['from']}; allowed: a "
                                 f"resolution below one of {lq}'s resolutions "
                                 f"({', '.join(map(str, resolutions_of(config, lq)))})")
    for name, knobs in (config.get("variants") or {}).items():
        if not re.fullmatch(r"[A-Za-z0-9_.+-]+", str(name)):
            raise ValueError(f"campaign key 'variants.{name}': not a valid variant name; allowed: "
                             "letters, digits and _ . + - (it becomes part of file names)")
        if not isinstance(knobs, dict):
            raise ValueError(f"campaign key 'variants.{name}': got {knobs!r}; allowed: a mapping "
                             "of model keys (and sound_speed_factor)")
    return resolved_cases(config) if resolve_cases else None


def resolved_cases(config, runs=None):
    """{run: (spec, raw case, resolved case)} of every run of the matrix (``runs`` =
    expand_matrix(config) unless given), each case resolved once; raises CaseError naming the key.
    The raw case is case_raw_spec's mapping, exactly as a case file gets it."""
    out = {}
    for run, spec in (expand_matrix(config) if runs is None else runs).items():
        raw = case_raw_spec(config, spec)
        out[run] = (spec, raw, resolve(copy.deepcopy(raw)))
    return out


def write_case(config, liquid, n, path):
    raw = case_raw(config, liquid, n)
    resolve(raw)
    with open(path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(raw, fh, sort_keys=False)

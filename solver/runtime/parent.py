"""The parent of a refined run (``sph-slosh refine``, case key ``start_from``): a complete run
file at one of its snapshots, or a checkpoint at its own instant, read and checked (one-line
RefineError for a parent that is missing, damaged, partial, of another case, or an instant it does
not hold).  solver.runtime.refine builds the fine state from what ``read_parent`` returns."""
from __future__ import annotations

import hashlib
import json
import math
import os

import numpy as np

from solver.case import CaseError
from solver.sph.eos import pressure
from solver.sph.integrate import INTEGRATED

MATCH_KEYS = ("length", "width", "height", "depth", "liquid_name", "rho0", "nu", "amplitude",
              "period", "ramp_periods", "forcing_phase", "forcing_direction", "motion",
              "initial_wave", "transverse_perturbation", "perturbation_periods", "realization")
MATCH_DEFAULTS = {"realization": 0, "forcing_phase": 0.0, "forcing_direction": 0.0}  # (older files)


TIME_TOLERANCE = 0.005  # [periods]: how far start_from.time may be from the instant it names


class RefineError(CaseError):
    """A parent or an instant that cannot be refined (exit code 2, nothing written)."""


def file_sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 22):
            h.update(chunk)
    return h.hexdigest()


def _instants(f, period):
    """[(t, snapshot key, k, on_grid)] of the snapshots refinement can start from: k is the number
    of samples before the instant; a snapshot on a sample instant has the budget in the series, one
    between samples carries it in its attributes (``works``: snapshots written since refinement
    exists)."""
    t = f["timeseries"]["t"][()]
    eps = 1e-9 * period
    out = []
    for key in sorted(f["snapshots"]):
        g = f["snapshots"][key]
        ts = float(g.attrs["t"])
        k = int(np.searchsorted(t, ts - eps))
        on_grid = k < len(t) and abs(t[k] - ts) < eps
        if on_grid or "works" in g.attrs:
            out.append((ts, key, k, on_grid))
    return out


def is_checkpoint(f):
    """Whether an open HDF5 file is a checkpoint (``OUT.h5.ckpt``, or its ``.prev``)."""
    return "case_hash" in f.attrs and "status" not in f.attrs and "pos" in f


def parent_case(path):
    """The resolved case (dict) of a parent run file or checkpoint; RefineError (one line) for a
    file that holds none.  A checkpoint written before checkpoints carried their case takes it
    from its run's partial output beside it (``OUT.h5.partial``), checked against its hash."""
    import yaml

    from solver.runtime.checkpoint import dict_hash
    from solver.runtime.output import open_run_file
    path = os.fspath(path)
    with open_run_file(path, RefineError, "start_from.run ") as f:
        try:
            if "case_yaml" in f.attrs:
                return _mapping(yaml.safe_load(f.attrs["case_yaml"]), path)
            checkpoint, recorded = is_checkpoint(f), str(f.attrs.get("case_hash", ""))
        except (OSError, ValueError, yaml.YAMLError) as exc:
            raise RefineError(f"start_from.run '{path}': not a whole sph-slosh run file "
                              f"({type(exc).__name__}: {exc})") from None
    base = path[:-len(".prev")] if path.endswith(".prev") else path
    partial = (base[:-len(".ckpt")] if base.endswith(".ckpt") else base) + ".partial"
    if not checkpoint or not os.path.isfile(partial):
        raise RefineError(f"start_from.run '{path}': not an sph-slosh run file or checkpoint (no "
                          "case_yaml" + ("; its run's partial output is not beside it"
                                         if checkpoint else "") + ")")
    try:
        with open_run_file(partial, RefineError, "start_from.run: its partial output ") as f:
            case = _mapping(yaml.safe_load(f.attrs["case_yaml"]), partial)
    except (KeyError, OSError, yaml.YAMLError) as exc:
        raise RefineError(f"start_from.run '{path}': its partial output '{partial}' holds no "
                          f"case ({type(exc).__name__})") from None
    if dict_hash(case) != recorded:
        raise RefineError(f"start_from.run '{path}': its partial output '{partial}' is of "
                          "another case than the checkpoint")
    return case


def _mapping(case, path):
    if not isinstance(case, dict) or "period" not in case or "end_time" not in case:
        raise RefineError(f"start_from.run '{path}': its case_yaml is not an sph-slosh case")
    return case


def read_parent(path, time, fine=None):
    """What refinement needs of the parent ``path`` at ``time`` [s]: {case (dict), pos, vel,
    pressure, density, mass (or None), series (the samples before the instant), index, works,
    E_M0 (the budget's reference: the first sample's E_M, moved by the jumps of the refinements
    the parent itself started from), t, next_sample (the parent's first
    sample instant from t on), step, n_reflections, sha256, resolution, path}.  The parent is a
    complete run file (the instant one of its snapshots) or a checkpoint (``OUT.h5.ckpt``, of a
    run still going or stopped; the instant its own).  RefineError (one line) for a parent that is
    missing, damaged, partial, of another tank, liquid or forcing than ``fine`` (a resolved Case),
    not coarser than it, or an instant it does not hold."""
    from solver.runtime.output import open_run_file
    path = os.fspath(path)
    with open_run_file(path, RefineError, "start_from.run ") as f:
        parent = None if is_checkpoint(f) else _read_run_parent(f, path, time)
    if parent is None:
        parent = _read_checkpoint_parent(path, time)
    if fine is not None:
        t, period = parent["t"], float(parent["case"]["period"])
        pinned = (fine.start_from or {}).get("sha256")
        if pinned and pinned != parent["sha256"]:
            raise RefineError(f"start_from.sha256: '{path}' has SHA-256 {parent['sha256']}, not "
                              f"the {pinned} this case names; allowed: the file it was written "
                              "for (restore it, or remove the key)")
        _check_match(path, parent["case"], fine)
        if fine.end_time <= t + 1e-9 * period:
            raise RefineError(f"end_time: {fine.end_time:.6g} s; allowed: after the instant "
                              f"refined from ({t:.6g} s)")
    return parent


def _no_instant(path, time, period, held):
    return RefineError(f"start_from.time: {time:.6g} s is not an instant '{path}' holds; "
                       f"allowed: {held}")


def _read_run_parent(f, path, time):
    import yaml
    try:
        status = f.attrs["status"]
        case = _mapping(yaml.safe_load(f.attrs["case_yaml"]), path)
        period = float(case["period"])
        inst = _instants(f, period)
    except (KeyError, OSError, ValueError, TypeError, yaml.YAMLError) as exc:
        raise RefineError(f"start_from.run '{path}': not a whole sph-slosh run file "
                          f"({type(exc).__name__}: {exc})") from None
    if status != "complete":
        ckpt = (path[:-len(".partial")] if path.endswith(".partial") else path) + ".ckpt"
        raise RefineError(f"start_from.run '{path}': status '{status}'; allowed: a complete "
                          "run (let it finish, or resume it), or its checkpoint "
                          f"('{ckpt}', while it has one)")
    held = ", ".join(f"{x[0]:.6g} s ({x[0] / period:.4g} T)" for x in inst) or "none"
    # a time typed to a few digits finds its instant: the nearest within 0.005 T
    match = sorted((x for x in inst if abs(x[0] - time) <= TIME_TOLERANCE * period),
                   key=lambda x: abs(x[0] - time))
    if not match:
        raise _no_instant(path, time, period, "one of its snapshots: " + held)
    t, key, k, on_grid = match[0]
    g = f["snapshots"][key]
    try:
        snap = {n: g[n][()] for n in ("position", "velocity", "pressure", "density")}
        snap["mass"] = g["mass"][()] if "mass" in g else None
        ts = f["timeseries"]
        series = {n: ts[n][:k] for n in ts}
        if on_grid:
            row = {n: float(ts[n][k]) for n in ts}
            works = {n: row[n] for n in INTEGRATED if n in row}
            step, refl = int(row.get("step", 0)), int(row.get("n_reflections", 0))
        else:  # between two samples: the snapshot's own record of the budget
            works = json.loads(g.attrs["works"])
            step, refl = int(g.attrs["step"]), int(g.attrs["n_reflections"])
        next_sample = t if on_grid else (float(ts["t"][k]) if k < ts["t"].shape[0] else t)
        E_M0 = float(ts["E_M"][0])
        if "parent_time" in f.attrs:  # itself refined: its budget's reference moved at its switch
            E_M0 = float(ts["E_M"][-1] - ts["W_NF"][-1] + ts["E_diss_balance"][-1])
        probes = ({f"probes/{n}": f["probes"][n][:k] for n in f["probes"]}
                  if "probes" in f else {})
        wall = _wall_to(f, step)
        sha = file_sha256(path)
    except (KeyError, OSError, ValueError, TypeError) as exc:
        raise RefineError(f"start_from.run '{path}': snapshot {key} or its series damaged "
                          f"({type(exc).__name__}: {exc})") from None
    return {"case": case, "pos": snap["position"], "vel": snap["velocity"],
            "pressure": snap["pressure"], "density": snap["density"], "mass": snap["mass"],
            "series": dict(series, **probes), "index": k, "works": works, "E_M0": E_M0,
            "t": t, "next_sample": next_sample, "step": step, "n_reflections": refl,
            "sha256": sha, "resolution": int(case["resolution"]), "path": os.path.abspath(path),
            "wall_to_switch": wall}


def _wall_to(f, step):
    """The parent's wall time up to its step ``step``: its wall_seconds times the share of its
    steps taken by then (nan where the file does not say)."""
    try:
        return float(f.attrs["wall_seconds"]) * step / float(f.attrs["steps"])
    except (KeyError, ValueError, TypeError, ZeroDivisionError):
        return math.nan


def _read_checkpoint_parent(path, time):
    """A checkpoint as a parent: its state at its own instant, its series so far (the samples
    before the instant), its works and loop counters; verified as a resume verifies it."""
    from solver.runtime.checkpoint import (CheckpointDamaged, CheckpointFormatError, dict_hash,
                                           read_checkpoint)
    sha = file_sha256(path)
    case = parent_case(path)
    try:
        ck = read_checkpoint(path)
    except (CheckpointDamaged, CheckpointFormatError) as exc:
        raise RefineError(f"start_from.run: {exc}") from None
    if file_sha256(path) != sha:  # (its run goes on and wrote a new one meanwhile)
        raise RefineError(f"start_from.run '{path}': the checkpoint changed while it was read "
                          "(its run goes on); copy it and refine from the copy")
    if ck["loop"].get("phase", "run") != "run":
        raise RefineError(f"start_from.run '{path}': a checkpoint of the settling phase (before "
                          "t = 0); allowed: a checkpoint of the run itself")
    if dict_hash(case) != ck["case_hash"]:
        raise RefineError(f"start_from.run '{path}': its case and its state disagree (case "
                          "hash); the checkpoint was changed or damaged")
    period, t = float(case["period"]), ck["t"]
    if abs(t - time) > TIME_TOLERANCE * period:
        raise _no_instant(path, time, period,
                          f"the checkpoint's instant, {t:.6g} s ({t / period:.4g} T)")
    try:
        series = {k: np.asarray(v, dtype=np.float64) for k, v in ck["series"].items()}
        n = len(series["t"])
        # (samples at or after the instant are not the parent's past: the refined run writes them)
        k = int(np.searchsorted(series["t"], t - 1e-9 * period)) if n else 0
        next_sample = float(series["t"][k]) if k < n else float(ck["loop"]["next_sample"])
        series = {name: v[:k] for name, v in series.items()}
        E_M0 = float(ck["loop"]["E_M0"])
    except (KeyError, TypeError, ValueError) as exc:
        raise RefineError(f"start_from.run '{path}': its series or loop state damaged "
                          f"({type(exc).__name__}: {exc})") from None
    rho = np.asarray(ck["rho"], dtype=np.float64)
    p = pressure(float(case["c0"]) ** 2, rho, float(case["rho0"]))
    return {"case": case, "pos": ck["pos"], "vel": ck["vel"], "pressure": p, "density": rho,
            "mass": ck["mass"], "series": series, "index": k, "works": dict(ck["works"]),
            "E_M0": E_M0, "t": t, "next_sample": next_sample, "step": ck["step"],
            "n_reflections": ck["n_reflections"], "sha256": sha,
            "wall_to_switch": float(ck["loop"].get("wall_seconds", math.nan)),
            "resolution": int(case["resolution"]), "path": os.path.abspath(path)}


def _check_match(path, parent, fine):
    d = fine.to_dict()
    for k in MATCH_KEYS:
        a, b = parent.get(k, MATCH_DEFAULTS.get(k)), d.get(k)
        same = (math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0) if isinstance(a, float)
                and isinstance(b, float) else a == b)
        if not same:
            raise RefineError(f"start_from.run '{path}': its {k} is {a!r}, this case's {b!r}; "
                              "allowed: a run of the same tank, liquid, forcing (realization "
                              "included) and tank motion")
    if int(parent["resolution"]) >= fine.resolution:
        raise RefineError(f"resolution: {fine.resolution}; allowed: finer than the parent's "
                          f"N = {parent['resolution']} (start_from.run '{path}')")
    if fine.start_from and fine.start_from.get("method") == "split" \
            and fine.resolution % int(parent["resolution"]):
        raise RefineError(f"start_from.method: split needs a resolution that is a multiple of "
                          f"the parent's N = {parent['resolution']} (got {fine.resolution})")

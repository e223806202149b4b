"""A campaign's run files: whether one can serve as a finished run, setting damaged ones aside so
that the campaign reruns them, and reading one (series, attributes, case)."""
from __future__ import annotations

import os

import h5py
import yaml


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


def damaged_runs(matrices):
    """{path: why} of every existing run file of the matrices ({prefix: (config, runs)}) that
    cannot serve as a finished run (reads only; the campaign checks each run file as Snakemake
    plans its job, solver/campaign/plan.py). A run file only appears when its run has ended
    (the solver renames it into place), so an unreadable one was damaged afterwards."""
    out = {}
    for prefix, (_cfg, runs) in matrices.items():
        for run in runs:
            path = os.path.join(prefix, "runs", f"{run}.h5")
            if os.path.exists(path):
                why = run_file_problem(path)
                if why is not None:
                    out[path] = why
    return out


def set_aside_run_file(path, why):
    """Move the damaged run file ``path`` to ``<run>.h5.damaged`` (its XDMF sidecar too), so
    that the campaign reruns it; returns the message that says so."""
    os.replace(path, path + ".damaged")
    xdmf = os.path.splitext(path)[0] + ".xdmf"
    if os.path.exists(xdmf):
        os.replace(xdmf, xdmf + ".damaged")
    return f"run file {path} {why}: moved to {path}.damaged, the run is redone"


def set_aside_damaged_runs(matrices):
    """Move every existing run file of the matrices ({prefix: (config, runs)}) that cannot be read
    to ``<run>.h5.damaged`` (set_aside_run_file); one message per file moved."""
    return [set_aside_run_file(path, why) for path, why in damaged_runs(matrices).items()]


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

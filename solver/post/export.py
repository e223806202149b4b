"""A run's time series as CSV (``sph-slosh export RUN.h5 --csv OUT.csv``): one column per series,
its unit in the header, for spreadsheets, MATLAB (``readtable``) or pandas.

The header row is ``name [unit]``; the first column is ``t [s]``.  With ``probes=True`` the probe
series follow as ``probe:<name> [m]`` (elevation) or ``probe:<name> [Pa]`` (pressure).  Values are
written with 17 significant digits (float64 round-trips exactly); a missing value is empty.
"""
from __future__ import annotations

import csv
import os
import re

import h5py
import numpy as np

from solver.util.safe_output import atomic_path, check_new_output
from solver.util.textfile import InputError

# The unit of each time series (docs/output.md, "/timeseries"): exact names first, then patterns.
UNITS = {
    "t": "s", "dt": "s", "dt_limit": "-", "step": "-", "n_reflections": "-",
    "E_diss": "J", "E_diss_balance": "J", "E_C_rate": "J", "W_NF": "J", "dE_C": "W",
    "P_N_residual_error": "W", "x_tank": "m", "y_tank": "m", "a_tank": "m/s^2",
    "a_tank_y": "m/s^2", "z_max": "m", "max_speed": "m/s", "rho_min": "kg/m^3",
    "rho_max": "kg/m^3", "nu_t_max": "m^2/s", "nu_delta_max": "m^2/s",
    "roll": "deg", "pitch": "deg", "yaw": "deg",
}
PATTERNS = ((r"E_.*", "J"), (r"P_.*", "W"), (r"W_.*", "J"), (r"F(_global)?_[xyz]", "N"),
            (r"M(_global)?_[xyz]", "N m"), (r"[xyz]_cm", "m"), (r"eta_.*", "m"))
PROBE_UNITS = {"elevation": "m", "pressure": "Pa"}


def unit_of(name):
    """The SI unit of time series ``name`` ('-' for a count or a code), or None if unknown."""
    if name in UNITS:
        return UNITS[name]
    for pat, unit in PATTERNS:
        if re.fullmatch(pat, name):
            return unit
    return None


class ExportError(ValueError):
    """A file or folder that cannot be exported (exit code 2)."""


def _columns(path, probes, complete_only=False, notes=None):
    import yaml

    from solver.runtime.output import incomplete_note
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ExportError(f"'{path}': not a readable HDF5 file ({exc})") from None
    with f:
        if "timeseries" not in f or "t" not in f["timeseries"]:
            raise ExportError(f"'{path}': no time series (not an sph-slosh output?)")
        note = incomplete_note(f, path)
        if note and complete_only:
            raise ExportError(f"{note}; refused (--complete-only)")
        if note and notes is not None:
            notes.append(note)
        ts = f["timeseries"]
        names = ["t"] + sorted(k for k in ts if k != "t")
        cols = [(f"{k} [{unit_of(k) or '?'}]", ts[k][()]) for k in names]
        if probes:
            case = yaml.safe_load(f.attrs.get("case_yaml", "{}")) or {}
            kinds = {p["name"]: p["type"] for p in (case.get("output") or {}).get("probes", [])}
            for k in sorted(f["probes"]) if "probes" in f else ():
                cols.append((f"probe:{k} [{PROBE_UNITS.get(kinds.get(k), '?')}]",
                             f["probes"][k][()]))
    n = len(cols[0][1])
    return [(h, v) for h, v in cols if len(v) == n]


def export_csv(path, out, probes=False, complete_only=False, notes=None):
    """Write the time series of output file ``path`` to CSV file ``out`` (atomically: a temporary
    name in the same folder, then a rename); returns (rows, columns).  A run that is not complete
    is refused with ``complete_only``, else a line about it is appended to ``notes``."""
    cols = _columns(path, probes, complete_only, notes)
    data = np.column_stack([v for _, v in cols])
    with atomic_path(out) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow([h for h, _ in cols])
        for row in data:
            w.writerow(["" if not np.isfinite(x) else repr(float(x)) for x in row])
    return data.shape


def _check_target(target, run, overwrite):
    if not target.lower().endswith(".csv"):
        raise ExportError(f"--csv '{target}': allowed: a file name ending in .csv (or a folder)")
    try:
        check_new_output(target, (run,), overwrite, what="--csv")
    except InputError as exc:
        raise ExportError(str(exc)) from None


def export(source, csv_out, probes=False, overwrite=False, complete_only=False, notes=None):
    """``source`` a run file: write ``csv_out``.  ``source`` a folder: write ``csv_out``/<run>.csv
    for every ``*.h5`` in it (``csv_out`` a folder, created).  Returns [(csv path, rows, cols)].
    An existing CSV file is replaced only with ``overwrite``; a run file never; every target is
    checked before the first is written.  ``complete_only``/``notes``: as in export_csv."""
    if os.path.isdir(source):
        runs = sorted(f for f in os.listdir(source) if f.endswith((".h5", ".hdf5")))
        if not runs:
            raise ExportError(f"'{source}': no .h5 run files in this folder")
        if os.path.exists(csv_out) and not os.path.isdir(csv_out):
            raise ExportError(f"--csv '{csv_out}': with a folder of runs, give a folder for the "
                              "CSV files")
        jobs = [(os.path.join(source, r), os.path.join(csv_out, os.path.splitext(r)[0] + ".csv"))
                for r in runs]
        if os.path.isdir(csv_out):
            for run, target in jobs:
                _check_target(target, run, overwrite)
        if complete_only:  # refuse before the first CSV is written
            for run, _ in jobs:
                _columns(run, False, True)
        os.makedirs(csv_out, exist_ok=True)
        return [(target, *export_csv(run, target, probes, complete_only, notes))
                for run, target in jobs]
    if not os.path.exists(source):
        raise ExportError(f"'{source}': not found")
    if os.path.isdir(csv_out):
        csv_out = os.path.join(csv_out, os.path.splitext(os.path.basename(source))[0] + ".csv")
    _check_target(csv_out, source, overwrite)
    return [(csv_out, *export_csv(source, csv_out, probes, complete_only, notes))]

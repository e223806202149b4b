"""The Python interface for notebooks and scripts (docs/api.md): ``solver.run`` and ``solver.load``.

These two calls and ``RunResult`` are the stable names; the modules behind them may move.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np


@dataclass
class RunResult:
    """One run: its time series, probe series, attributes and resolved case.

    ``series``: {name: 1-D array} (docs/output.md, "/timeseries"); ``probes``: {name: 1-D array};
    ``attrs``: the output's root attributes (status, steps, wall_seconds, ...); ``case``: the
    resolved case as a dict (every key with its default and the derived numbers); ``path``: the
    HDF5 file, or None when nothing was written."""
    series: dict
    probes: dict
    attrs: dict
    case: dict
    path: str | None = None
    snapshot_times: list = field(default_factory=list)

    @property
    def t(self):
        return self.series["t"]

    def snapshot(self, k):
        """{field: array} of snapshot ``k`` (position, velocity, pressure, density, lambda) and
        its time under 't'; needs the file (``path``)."""
        if self.path is None:
            raise ValueError("snapshots are kept in the output file: run with output=...")
        import h5py
        with h5py.File(self.path, "r") as f:
            keys = sorted(f["snapshots"])
            g = f["snapshots"][keys[k]]
            out = {name: g[name][()] for name in g}
            out["t"] = float(g.attrs["t"])
        return out


def _raw_case(case, overrides):
    from solver.case import CaseError, load_raw, set_by_path
    if isinstance(case, (str, os.PathLike)):
        return load_raw(os.fspath(case), list(overrides))
    if isinstance(case, dict):
        import copy
        raw = copy.deepcopy(case)
        for a in overrides:
            set_by_path(raw, a)
        return raw
    raise CaseError(f"case: got {type(case).__name__}; allowed: a dict of case-file keys or the "
                    "path of a case file")


def run(case, output=None, threads=None, overrides=(), progress=False, restart=False,
        overwrite=False, settle_cache=None, backend=None, max_memory=None):
    """Run one case and return its RunResult.

    ``case``: a dict of case-file keys (docs/case-file.md) or the path of a case file;
    ``overrides``: ``"key.path=value"`` strings as ``--set``; ``output``: an HDF5 file to write
    (with its checkpoints, resumable as on the command line), or None to write nothing;
    ``threads``: numba threads (default: all cores); ``settle_cache``: a folder of settled states
    (default: none, settle every time); ``max_memory``: as ``--max-memory`` (default: what the
    machine has available).  Raises CaseError for invalid input (the message names the key),
    SolverError when the run goes unstable."""
    import numba

    from solver import cli
    from solver.case import resolve
    from solver.runtime.observers import root_attrs
    from solver.runtime.simulation import run_case
    c = resolve(_raw_case(case, overrides))
    if backend is not None:
        c.model["backend"] = backend
    n = cli._set_threads(threads) if threads is not None else numba.get_num_threads()
    cli._check_memory(c, n, max_memory)
    if output is None:
        r = run_case(c, progress=progress, threads=n, settle_cache=settle_cache)
        st = r["stats"]
        # the root attributes an output file would have (simulation.root_attrs), and its stats
        attrs = dict(root_attrs(c, r["state"], st["settling_steps"], r["solver"].backend.name),
                     status="complete", solver_version=_version(), steps=st["steps"],
                     wall_seconds=st["wall_seconds"], n_rebuilds=st["n_rebuilds"],
                     n_inner_rebuilds=st["n_inner_rebuilds"], n_reflections=st["n_reflections"])
        from solver.runtime.output import PROBE_PREFIX
        series = {k: v for k, v in r["series"].items() if not k.startswith(PROBE_PREFIX)}
        probes = {k[len(PROBE_PREFIX):]: v for k, v in r["series"].items()
                  if k.startswith(PROBE_PREFIX)}
        return RunResult(series, probes, attrs, c.to_dict())
    from solver.case import CaseError
    from solver.runtime.runlock import OutputLock
    output = os.fspath(output)
    cli._check_output_path(output, c, overwrite=overwrite)
    with OutputLock(output):
        if os.path.exists(output) and not overwrite:
            raise CaseError(f"output '{output}': exists already; pass overwrite=True")
        run_case(c, out_path=output, progress=progress, restart=restart, threads=n,
                 settle_cache=settle_cache)
    return load(output)


def _version():
    from solver.util.version import __version__
    return __version__


def load(path):
    """Read an output file (a finished run, or a partial file) back as a RunResult."""
    import h5py
    import yaml
    path = os.fspath(path)
    with h5py.File(path, "r") as f:
        series = {k: f["timeseries"][k][()] for k in f["timeseries"]} if "timeseries" in f else {}
        probes = {k: f["probes"][k][()] for k in f["probes"]} if "probes" in f else {}
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()
                 if k != "case_yaml"}
        case = yaml.safe_load(f.attrs.get("case_yaml", "")) or {}
        times = sorted(float(g.attrs["t"]) for g in f["snapshots"].values()) \
            if "snapshots" in f else []
    for k, v in attrs.items():
        if isinstance(v, np.generic):
            attrs[k] = v.item()
    return RunResult(series, probes, attrs, case, path, times)

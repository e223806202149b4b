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
    if isinstance(case, (str, os.PathLike)):  # (the overrides were checked by _check_args)
        return load_raw(os.fspath(case), list(overrides))
    if isinstance(case, dict):
        import copy
        raw = copy.deepcopy(case)
        for a in overrides:
            set_by_path(raw, a)
        return raw
    raise CaseError(f"case: got {type(case).__name__}; allowed: a dict of case-file keys or the "
                    "path of a case file")


def _check_args(threads, output, overrides, backend, max_memory, settle_cache, flags):
    """The arguments of ``run``, each checked for what it may be (CaseError, one line each);
    returns the overrides as a list of strings."""
    from solver.case import CaseError
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                or threads < 1):
        raise CaseError(f"threads: got {threads!r}; allowed: an integer >= 1 or None")
    for name, v in (("output", output), ("settle_cache", settle_cache)):
        if v is not None and not isinstance(v, (str, os.PathLike)):
            raise CaseError(f"{name}: got {type(v).__name__} {v!r}; allowed: a path (str or "
                            "os.PathLike) or None")
    if isinstance(overrides, str):
        overrides = [overrides]  # one "key.path=value", not its characters
    try:
        overrides = list(overrides)
    except TypeError:
        raise CaseError(f"overrides: got {type(overrides).__name__}; allowed: a list of "
                        "'key.path=value' strings (or one such string)") from None
    for o in overrides:
        if not isinstance(o, str) or "=" not in o:
            raise CaseError(f"overrides: got {o!r}; allowed: 'key.path=value' strings")
    from solver.sph.backends import BACKENDS
    if backend is not None and backend not in BACKENDS:
        raise CaseError(f"backend: got {backend!r}; allowed: {', '.join(map(repr, BACKENDS))} "
                        "or None (the case's model.backend)")
    if max_memory is not None and (isinstance(max_memory, bool)
                                   or not isinstance(max_memory, (str, int, float))):
        raise CaseError(f"max_memory: got {max_memory!r}; allowed: a size such as '2000M', "
                        "'64G', a number of MB, or None")
    for name, v in flags.items():
        if not isinstance(v, bool):
            raise CaseError(f"{name}: got {v!r}; allowed: True or False")
    return overrides


def run(case, output=None, threads=None, overrides=(), progress=False, restart=False,
        overwrite=False, settle_cache=None, backend=None, max_memory=None):
    """Run one case and return its RunResult.

    ``case``: a dict of case-file keys (docs/case-file.md) or the path of a case file;
    ``overrides``: ``"key.path=value"`` strings as ``--set`` (one string is one override);
    ``output``: an HDF5 file to write (with its checkpoints, resumable as on the command line),
    or None to write nothing; ``threads``: numba threads (default: all cores); ``settle_cache``:
    a folder of settled states (default: none, settle every time); ``backend``: "cpu" or "cuda"
    (default: the case's model.backend); ``max_memory``: as ``--max-memory`` (default: what the
    machine and the process limits allow).  Raises CaseError (a ValueError) for an invalid
    argument or case (the message names it, nothing is written), SolverError when the run goes
    unstable."""
    import numba

    from solver.case import CaseError, resolve
    from solver.runtime.observers import root_attrs
    from solver.runtime.preflight import check_memory, check_output_path, set_threads
    from solver.runtime.simulation import run_case
    from solver.sph.backends import BackendUnavailable, backend_status
    overrides = _check_args(threads, output, overrides, backend, max_memory, settle_cache,
                            {"progress": progress, "restart": restart, "overwrite": overwrite})
    if backend is not None:
        overrides.append(f"model.backend={backend}")
    c = resolve(_raw_case(case, overrides))
    ok, why = backend_status(c.model["backend"])
    if not ok:
        raise CaseError(f"backend {c.model['backend']}: {why}")
    n = set_threads(threads) if threads is not None else numba.get_num_threads()
    check_memory(c, n, max_memory)
    settle_cache = None if settle_cache is None else os.fspath(settle_cache)
    try:
        if output is None:
            r = run_case(c, progress=progress, threads=n, settle_cache=settle_cache)
        else:
            from solver.runtime.runlock import OutputLock
            output = os.fspath(output)
            check_output_path(output, c, overwrite=overwrite)
            with OutputLock(output):
                if os.path.exists(output) and not overwrite:
                    raise CaseError(f"output '{output}': exists already; pass overwrite=True")
                run_case(c, out_path=output, progress=progress, restart=restart, threads=n,
                         settle_cache=settle_cache)
            return load(output)
    except BackendUnavailable as exc:  # the backend cannot run here after all (make_backend)
        raise CaseError(str(exc)) from None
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


def _version():
    from solver.util.version import __version__
    return __version__


class RunFileError(ValueError):
    """``load`` of something that is not a run file (missing, not HDF5, a checkpoint, a file of
    another program), or of a run that is not complete with ``complete_only``."""


class PartialRunWarning(UserWarning):
    """``load`` of a run that is not complete (partial, interrupted or failed): the warning's text
    says its status and how far its series go."""


def load(path, complete_only=False):
    """Read an output file (a finished run, or a partial file) back as a RunResult.  A run that
    is not complete gives a PartialRunWarning (or, with ``complete_only``, a RunFileError);
    anything that is not an sph-slosh output gives a RunFileError saying what it is."""
    import warnings

    import yaml

    from solver.runtime.output import incomplete_note, open_run_file
    path = os.fspath(path)
    with open_run_file(path, RunFileError) as f:
        if "case_hash" in f.attrs and "pos" in f and "timeseries" not in f:
            raise RunFileError(f"'{path}': a checkpoint, not a run file; the run it belongs to "
                               "is resumed by rerunning its command (docs/case-file.md)")
        if "case_yaml" not in f.attrs or "status" not in f.attrs:
            raise RunFileError(f"'{path}': an HDF5 file but not an sph-slosh output (no status "
                               "or case_yaml attribute)")
        note = incomplete_note(f, path)
        if note and complete_only:
            raise RunFileError(f"{note}; refused (complete_only=True)")
        series = {k: f["timeseries"][k][()] for k in f["timeseries"]} if "timeseries" in f else {}
        probes = {k: f["probes"][k][()] for k in f["probes"]} if "probes" in f else {}
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()
                 if k != "case_yaml"}
        case = yaml.safe_load(f.attrs.get("case_yaml", "")) or {}
        times = sorted(float(g.attrs["t"]) for g in f["snapshots"].values()) \
            if "snapshots" in f else []
    if note:
        warnings.warn(note, PartialRunWarning, stacklevel=2)
    for k, v in attrs.items():
        if isinstance(v, np.generic):
            attrs[k] = v.item()
    return RunResult(series, probes, attrs, case, path, times)

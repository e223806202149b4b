"""Checkpoints (issue 5): the complete integrator and time-loop state, written atomically.

A checkpoint ``OUT.h5.ckpt`` is a small HDF5 file written to ``OUT.h5.ckpt.tmp`` and renamed
over the previous one (``os.replace`` is atomic on POSIX), so a kill at any moment leaves either
the old or the new checkpoint, never a torn one.  It holds everything the next step depends on:

* the particle state (positions, velocities, densities, masses), time, step, accumulated works,
  reflection count;
* the neighbour-list reference positions: the list and the ghost set are a deterministic function
  of them, so the resumed run rebuilds exactly the same list and sums in exactly the same order;
* the time-loop state (next sample time, samples and snapshots written so far, E_M(0)) and the
  time series recorded so far (so the partial output can be rebuilt if it was damaged);
* a hash of the resolved case, so that a changed case file is detected and refused.

With the same thread count, a resumed run reproduces the uninterrupted run bit for bit (all pair
loops are gather loops with a fixed order; the reductions are split the same way).
"""
from __future__ import annotations

import hashlib
import json
import os

import h5py
import numpy as np

from . import __version__

FORMAT = 2  # 2: the inner neighbour list (inner_ref, n_inner_rebuilds)


# output keys that do not change the computed solution (they may change between two attempts)
NOT_HASHED = ("checkpoint_every_seconds", "checkpoint_every_periods", "progress_every_seconds")
NOT_HASHED_MODEL = ("backend",)
SLASH = "::"  # stands for "/" in the names of the checkpoint's series


def case_hash(case):
    """SHA-256 of the resolved case (every input, default and auto decision), except the output
    keys that cannot change the solution (checkpoint cadence, progress interval) and the
    backend (model.backend: the same solution to round-off; checkpoints are interchangeable)."""
    import yaml
    d = case.to_dict()
    d["output"] = {k: v for k, v in d["output"].items() if k not in NOT_HASHED}
    # the backend computes the same solution (to round-off): a checkpoint of one resumes on the other
    d["model"] = {k: v for k, v in d["model"].items() if k not in NOT_HASHED_MODEL}
    # keys added after a checkpoint format: at their defaults they change nothing (so checkpoints
    # of the cases that had no such key still resume)
    for k, default in (("forcing_phase", 0.0), ("forcing_direction", 0.0)):
        if d.get(k) == default:
            d.pop(k)
    if d.get("motion") is None:
        d.pop("motion", None)
    if d["output"].get("probes") == []:
        d["output"].pop("probes")
    return hashlib.sha256(yaml.safe_dump(d, sort_keys=True).encode()).hexdigest()


def write_checkpoint(path, case, state, solver, loop, series, threads):
    """Write the checkpoint atomically.  loop: dict(next_sample, n_samples, n_snapshots, E_M0,
    wall_seconds)."""
    tmp = path + ".tmp"
    with h5py.File(tmp, "w") as f:
        a = f.attrs
        a["format"] = FORMAT
        a["solver_version"] = __version__
        a["case_hash"] = case_hash(case)
        a["t"] = state.t
        a["step"] = state.step
        a["n_reflections"] = state.n_reflections
        a["works"] = json.dumps(state.works)
        a["threads"] = threads
        a["n_rebuilds"] = solver.n_rebuilds
        a["dt_limit_counts"] = json.dumps(solver.dt_limit_counts)
        a["loop"] = json.dumps(loop)
        for k in ("pos", "vel", "rho", "mass"):
            f.create_dataset(k, data=getattr(state, k))
        f.create_dataset("ref_pos", data=solver.ref_pos)
        f.create_dataset("inner_ref", data=solver.inner_ref)
        a["n_inner_rebuilds"] = solver.n_inner_rebuilds
        g = f.create_group("series")
        for k, v in series.items():  # ("probes/<name>" keys: "/" would make a group)
            g.create_dataset(k.replace("/", SLASH), data=np.asarray(v, dtype=np.float64))
    os.replace(tmp, path)


class CheckpointFormatError(OSError):
    """A checkpoint written by a solver with another checkpoint format."""


def read_checkpoint(path):
    """The checkpoint as a dict (raises OSError if it cannot be read)."""
    with h5py.File(path, "r") as f:
        a = f.attrs
        if int(a["format"]) != FORMAT:
            raise CheckpointFormatError(f"checkpoint '{path}' has format {a['format']} (this solver "
                                        f"reads {FORMAT})")
        out = {
            "case_hash": str(a["case_hash"]), "t": float(a["t"]), "step": int(a["step"]),
            "n_reflections": int(a["n_reflections"]), "works": json.loads(a["works"]),
            "threads": int(a["threads"]), "n_rebuilds": int(a["n_rebuilds"]),
            "dt_limit_counts": json.loads(a["dt_limit_counts"]), "loop": json.loads(a["loop"]),
            "solver_version": str(a["solver_version"]),
        }
        out["n_inner_rebuilds"] = int(a["n_inner_rebuilds"])
        for k in ("pos", "vel", "rho", "mass", "ref_pos", "inner_ref"):
            out[k] = f[k][()]
        out["series"] = {k.replace(SLASH, "/"): list(f["series"][k][()]) for k in f["series"]}
    return out

"""Checkpoints: the complete integrator and time-loop state, written atomically and verified.

A checkpoint ``OUT.h5.ckpt`` is a small HDF5 file written to ``OUT.h5.ckpt.tmp``; the previous
checkpoint is renamed to ``OUT.h5.ckpt.prev`` and the new one into place (``os.replace`` is atomic
on POSIX), so a kill at any moment leaves at least one whole checkpoint.  Each carries a SHA-256
of its attributes and datasets (attribute ``checksum``): ``read_checkpoint`` recomputes it and
checks that every dataset is there, and a checkpoint that fails (truncated, overwritten, a
dataset missing) raises ``CheckpointDamaged``; the time loop then moves it aside to
``OUT.h5.ckpt.damaged`` and falls back to the previous one.  It holds everything the next step
depends on:

* the particle state (positions, velocities, densities, masses), time, step, accumulated works,
  reflection count;
* the neighbour-list reference positions: the list and the ghost set are a deterministic function
  of them, so the resumed run rebuilds exactly the same list and sums in exactly the same order;
* the time-loop state (next sample time, samples and snapshots written so far, E_M(0)) and the
  time series recorded so far (so the partial output can be rebuilt if it was damaged);
* a hash of the resolved case, so that a changed case file is detected and refused, and the
  resolved case itself (``case_yaml``: a checkpoint is a state ``sph-slosh refine`` starts from).

With the same thread count, a resumed run reproduces the uninterrupted run bit for bit (all pair
loops are gather loops with a fixed order; the reductions are split the same way).
"""
from __future__ import annotations

import hashlib
import json
import os

import h5py
import numpy as np

from solver.runtime.storage import OutputError, arrays_bytes, ensure_room
from solver.util.version import __version__

FORMAT = 2  # 2: the inner neighbour list (inner_ref, n_inner_rebuilds)


# output keys that do not change the computed solution (they may change between two attempts)
NOT_HASHED = ("checkpoint_every_seconds", "checkpoint_every_periods", "progress_every_seconds")
NOT_HASHED_MODEL = ("backend",)
SLASH = "::"  # stands for "/" in the names of the checkpoint's series


def case_hash(case):
    """SHA-256 of the resolved case (every input, default and auto decision), except the output
    keys that cannot change the solution (checkpoint cadence, progress interval), the early stop
    and the backend (model.backend: the same solution to round-off; checkpoints are
    interchangeable)."""
    return dict_hash(case.to_dict())


def dict_hash(d):
    """case_hash of a resolved case given as its dict (``Case.to_dict()``, or an output's or a
    checkpoint's ``case_yaml`` loaded)."""
    import yaml
    d = dict(d)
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
    if d.get("start_from") is None:
        d.pop("start_from", None)
    elif "sha256" in d["start_from"]:  # (a pin checks the parent; it does not change the run)
        d["start_from"] = {k: v for k, v in d["start_from"].items() if k != "sha256"}
    # the early stop (case key early_stop) does not change the solution, only where the run may
    # end: a run given one, or relieved of it, while it goes resumes from its checkpoint
    d.pop("early_stop", None)
    if d["output"].get("probes") == []:
        d["output"].pop("probes")
    for k, default in (("les_wall_damping", "none"),):
        if d["model"].get(k) == default:
            d["model"].pop(k)
    return hashlib.sha256(yaml.safe_dump(d, sort_keys=True).encode()).hexdigest()


REQUIRED_DATASETS = ("pos", "vel", "rho", "mass", "ref_pos", "inner_ref")
REQUIRED_ATTRS = ("format", "solver_version", "case_hash", "t", "step", "n_reflections", "works",
                  "threads", "n_rebuilds", "dt_limit_counts", "loop", "n_inner_rebuilds")


def _digest(f):
    """SHA-256 of a checkpoint's attributes (but ``checksum``) and datasets, in a fixed order."""
    h = hashlib.sha256()
    for k in sorted(f.attrs):
        if k == "checksum":
            continue
        v = f.attrs[k]
        h.update(k.encode())
        h.update(v.encode() if isinstance(v, str) else np.asarray(v).tobytes())
    names = []
    f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
    for name in sorted(names):
        d = f[name][()]
        h.update(name.encode())
        h.update(f"{d.dtype.str}{d.shape}".encode())
        h.update(np.ascontiguousarray(d).tobytes())
    return h.hexdigest()


def previous_path(path):
    return path + ".prev"


def write_checkpoint(path, case, state, solver, loop, series, threads):
    """Write the checkpoint atomically (the previous one becomes ``path.prev``).  loop:
    dict(next_sample, n_samples, n_snapshots, E_M0, wall_seconds).  Raises OutputError (the
    previous checkpoints untouched) when it cannot be written."""
    tmp = path + ".tmp"
    n_series = sum(len(v) for v in series.values())
    ensure_room(tmp, arrays_bytes([state.pos, state.vel, state.rho, state.mass, solver.ref_pos,
                                   solver.inner_ref]) + 8 * n_series + 1024 * len(series))
    try:
        _write(tmp, case, state, solver, loop, series, threads)
        with h5py.File(tmp, "r+") as f:
            f.attrs["checksum"] = _digest(f)
    except (RuntimeError, OSError) as exc:
        try:
            os.remove(tmp)
        except OSError:
            pass
        raise OutputError(tmp, f"write failed: {exc}") from None
    if os.path.exists(path):
        os.replace(path, previous_path(path))
    os.replace(tmp, path)


def _write(tmp, case, state, solver, loop, series, threads):
    with h5py.File(tmp, "w") as f:
        a = f.attrs
        a["format"] = FORMAT
        a["solver_version"] = __version__
        a["case_hash"] = case_hash(case)
        a["case_yaml"] = case.to_yaml()  # (a checkpoint is a parent `sph-slosh refine` can read)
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


class CheckpointFormatError(OSError):
    """A checkpoint written by a solver with another checkpoint format."""


class CheckpointDamaged(OSError):
    """A checkpoint that cannot be trusted: unreadable, incomplete, or its checksum differs."""


def read_checkpoint(path):
    """The checkpoint as a dict, verified.  Raises CheckpointFormatError for another format and
    CheckpointDamaged for a file that cannot be read or fails its checks."""
    try:
        return _read(path)
    except (CheckpointFormatError, CheckpointDamaged):
        raise
    except Exception as exc:  # noqa: BLE001 (h5py raises OSError, KeyError, ValueError, ...)
        raise CheckpointDamaged(f"checkpoint '{path}' cannot be read ({type(exc).__name__}: "
                                f"{exc})") from None


def _read(path):
    with h5py.File(path, "r") as f:
        a = f.attrs
        if "format" not in a:
            raise CheckpointDamaged(f"checkpoint '{path}' has no format attribute")
        if int(a["format"]) != FORMAT:
            raise CheckpointFormatError(f"checkpoint '{path}' has format {a['format']} (this solver "
                                        f"reads {FORMAT})")
        lacks = ([k for k in REQUIRED_ATTRS if k not in a]
                 + [k for k in (*REQUIRED_DATASETS, "series") if k not in f])
        if lacks:
            raise CheckpointDamaged(f"checkpoint '{path}' lacks {', '.join(lacks)}")
        if "checksum" in a and str(a["checksum"]) != _digest(f):  # (older writers had none)
            raise CheckpointDamaged(f"checkpoint '{path}': checksum mismatch (the file was "
                                    "changed or damaged after it was written)")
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

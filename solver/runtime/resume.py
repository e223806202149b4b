"""Resuming a run from its checkpoint: opening and verifying it, refilling the partial output."""
from __future__ import annotations

import logging
import os
import sys

import numpy as np

from solver.runtime.observers import LoopCounters, root_attrs
from solver.runtime.output import OutputFile
from solver.runtime.schedule import snapshot_times
from solver.runtime.storage import OutputError
from solver.sph.integrate import State

log = logging.getLogger(__name__)


class ResumeError(ValueError):
    """A checkpoint exists but does not belong to this case (exit code 2)."""


def resume(case, solver, ck, partial, log_stream):
    """(state, output file, loop) of a run resumed from the checkpoint ``ck``."""
    loop_d = ck["loop"]
    loop = LoopCounters(loop_d.get("phase", "run"), loop_d.get("next_sample", 0.0),
                 loop_d.get("settling_steps", 0), loop_d.get("wall_seconds", 0.0))
    state = State(ck["pos"], ck["vel"], ck["rho"], ck["mass"], ck["t"], ck["step"],
                  ck["works"], ck["n_reflections"])
    solver.restore_neighbour_list(ck["ref_pos"], ck["inner_ref"], state.rho, state.mass)
    solver.n_rebuilds = ck["n_rebuilds"]
    solver.n_inner_rebuilds = ck["n_inner_rebuilds"]
    solver.dt_limit_counts.update(ck["dt_limit_counts"])
    out = None
    if partial is not None:
        lost = []
        try:
            out = OutputFile.reopen(partial, loop_d["n_samples"], loop_d["n_snapshots"],
                                    ck["series"])
            lost = out.missing
            before = str(out.f.attrs.get("backend", "cpu"))
            if solver.backend.name not in before.split(","):  # resumed on another backend
                out.set_attrs(backend=f"{before},{solver.backend.name}")
        except OutputError:
            raise
        except (OSError, KeyError, ValueError) as exc:  # partial file missing or damaged
            log.warning("partial output unusable (%s): rewritten from the checkpoint; snapshots "
                        "before t = %.6g s are lost", exc, state.t)
            out = OutputFile(partial, case, root_attrs(case, state, loop.settling_steps,
                                                        solver.backend.name))
            for k in range(loop_d["n_samples"]):
                out.add_sample({key: v[k] for key, v in ck["series"].items()})
            out.flush()
            out.n_snap = loop_d["n_snapshots"]
            lost = list(range(loop_d["n_snapshots"]))
        if lost:
            _record_missing(case, out, lost, log_stream)
    where = " (settling phase, before t = 0)" if loop.phase == "settling" else ""
    log_stream.write(f"[sph-slosh] resuming from the checkpoint{where} at t = {state.t:.6g} s "
                     f"({state.t / case.period:.3f} T), step {state.step}\n")
    return state, out, loop


def open_checkpoint(case, ckpt_path, restart, threads, log_stream=sys.stderr):
    """The checkpoint to resume from, or None (``restart`` deletes it).

    The checkpoint is verified first (checkpoint.read_checkpoint); a damaged one is moved aside
    to ``<name>.damaged`` with one line on ``log_stream``, and the previous checkpoint
    (``OUT.h5.ckpt.prev``) is tried next; with neither, the run starts from t = 0 (the settled
    state comes from the cache where it has it)."""
    from solver.runtime.checkpoint import (CheckpointDamaged, CheckpointFormatError, case_hash,
                                           previous_path, read_checkpoint)
    if ckpt_path is None:
        return None
    candidates = [p for p in (ckpt_path, previous_path(ckpt_path)) if os.path.exists(p)]
    if restart:
        for p in candidates:
            os.remove(p)
        return None
    for i, path in enumerate(candidates):
        try:
            ck = read_checkpoint(path)
        except CheckpointFormatError as exc:
            raise ResumeError(f"{exc}; rerun with --restart to start over") from None
        except CheckpointDamaged as exc:
            aside = path + ".damaged"
            os.replace(path, aside)
            fallback = ("the previous checkpoint" if i + 1 < len(candidates) else
                        "the start (t = 0; a cached settled state is used where there is one)")
            log_stream.write(f"[sph-slosh] warning: {exc}; moved to {aside}, resuming from "
                             f"{fallback}\n")
            continue
        if ck["case_hash"] != case_hash(case):
            raise ResumeError(
                f"checkpoint '{path}' was written for a different case (the case file or "
                "an option changed since); rerun with --restart to start over, or restore the case")
        if ck["threads"] != threads:
            log.warning("resuming with %d thread(s), the checkpoint was written with %d: results "
                        "will not be bitwise equal to an uninterrupted run", threads, ck["threads"])
        return ck
    return None


def _record_missing(case, out, lost, log_stream):
    """Record in the output the snapshots a damaged partial file lost (attributes
    snapshots_missing: their count, snapshots_missing_t: their times [s])."""
    times = snapshot_times(case)[0]
    lost_t = [times[k] for k in lost if k < len(times)]
    before = list(out.f.attrs.get("snapshots_missing_t", []))
    all_t = sorted(set(before) | set(lost_t))
    out.set_attrs(snapshots_missing=len(all_t), snapshots_missing_t=np.asarray(all_t, dtype=float))
    log_stream.write(f"[sph-slosh] warning: {len(lost_t)} snapshot(s) lost with the damaged partial "
                     f"file (t = {', '.join(f'{t:.6g}' for t in lost_t[:5])}"
                     f"{' ...' if len(lost_t) > 5 else ''} s); recorded in the output as "
                     "snapshots_missing\n")

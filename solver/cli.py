"""Command line: ``sph-slosh run CASE.yaml -o OUT.h5`` and ``sph-slosh info CASE.yaml`` (docs/case-file.md).

Exit codes: 0 done; 2 invalid input (nothing written), including an output folder that cannot be
written, too little disk space or memory, another run writing the same output, or a checkpoint of
a different case; 3 the run went unstable (the output file keeps the data up to the failure, with
status = failed and the reason); 4 an I/O error during the run (disk full, a quota, a file-size
limit: the last checkpoint is kept, rerun to resume); 128 + signal number (129 SIGHUP, 130 SIGINT,
143 SIGTERM) after a signal: a checkpoint was written, rerun to resume.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys

from solver.case import CaseError, load_raw, resolve
from solver.runtime.info import info_text
from solver.runtime.preflight import check_memory, check_output_path, set_threads
from solver.util.version import __version__

DESCRIPTION = ("sph-slosh: 3-D delta-LES-SPH simulation of sloshing in box tanks. 'sph-slosh run "
               "CASE.yaml -o OUT.h5' runs one case, 'sph-slosh info CASE.yaml' shows what a run "
               "would do and cost. The case-file keys, outputs and exit codes are described in "
               "docs/case-file.md and docs/output.md of the project.")


def _run_options(q, set_help):
    """The options ``run`` and ``refine`` share."""
    q.add_argument("-o", "--output", required=True, help="output HDF5 file (.h5 or .hdf5)")
    q.add_argument("--threads", type=int, default=None, help="numba threads (default: all cores)")
    q.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE", help=set_help)
    q.add_argument("--quiet", action="store_true", help="no progress line")
    q.add_argument("--backend", choices=("cpu", "cuda"), default=None,
                   help="where the stages run: cpu (numba, default) or cuda (one NVIDIA GPU, "
                        "pip install -e '.[gpu]'); overrides model.backend")
    q.add_argument("--restart", action="store_true",
                   help="ignore (delete) a checkpoint of an earlier attempt and start again")
    q.add_argument("--overwrite", action="store_true",
                   help="replace an existing output file (otherwise the run refuses to start)")
    q.add_argument("--max-memory", metavar="SIZE", default=None,
                   help="memory the run may use, e.g. 2000M or 64G (default: what the machine has "
                        "available now); a case whose estimated peak is larger is refused")


def _parser():
    p = argparse.ArgumentParser(prog="sph-slosh", description=DESCRIPTION)
    p.add_argument("--version", action="version", version=f"sph-slosh {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one case and write an HDF5 file",
                       description="Run one case and write an HDF5 file (exit codes: 0 done, 2 "
                                   "invalid input, 3 unstable run, 4 I/O error, 130/143 stopped "
                                   "by a signal after a checkpoint).")
    r.add_argument("case", help="case file (YAML)")
    _run_options(r, "override a case key, e.g. --set model.boundary=no-slip (repeatable)")
    _settle_cache_options(r)
    f = sub.add_parser("refine", help="continue a run at a finer resolution from one of its "
                       "instants", description="Refine a run: from the state PARENT.h5 holds at "
                       "--at TIME (one of its snapshots, or a checkpoint's own instant), build the state at the finer "
                       "--resolution (the same liquid volume on the finer lattice, velocity and "
                       "pressure interpolated, mass and momentum exact) and run it to the parent's "
                       "end time, continuing its series and energy budget (docs/case-file.md).")
    f.add_argument("parent", help="a complete run file (.h5) of the same case at a coarser N, or "
                   "a checkpoint of one (OUT.h5.ckpt: a run still going or stopped)")
    f.add_argument("--resolution", type=int, required=True, metavar="N",
                   help="the finer resolution (layers of particles over the depth)")
    f.add_argument("--at", type=float, required=True, metavar="SECONDS",
                   help="the parent's instant to refine from [s]; one of its snapshots, or "
                   "the checkpoint's instant")
    _run_options(f, "override a key of the refined case, e.g. --set end_time=60 (repeatable)")
    _settle_cache_options(f, " (used by start_from.method = settled)")
    i = sub.add_parser("info", help="derived numbers, model choices and cost, before running")
    i.add_argument("case", help="case file (YAML)")
    i.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    i.add_argument("--threads", type=int, default=None, help="threads of the run (default: all cores)")
    i.add_argument("--jobs", type=int, default=1,
                   help="runs sharing the machine at once, for the wall-time estimate (a campaign "
                        "runs cores / threads_per_run of them; default 1)")
    a = sub.add_parser("animate", help="an animation of a run's free surface, one frame per snapshot",
                       description="Write an animation of a run: one frame per snapshot, the "
                                   "free surface reconstructed from the particles, one colour "
                                   "scale for the whole run, the time in periods and the tank's "
                                   "position. GIF always; MP4 where ffmpeg is installed.")
    a.add_argument("run", help="output file of a run (.h5)")
    a.add_argument("-o", "--output", required=True, help="animation file (.gif or .mp4)")
    a.add_argument("--fps", type=float, default=4.0, help="frames per second (default 4)")
    a.add_argument("--view", choices=("iso", "top", "side"), default="iso",
                   help="iso (default), top (from above) or side (along y)")
    a.add_argument("--dpi", type=int, default=80, help="resolution of the frames (default 80)")
    e = sub.add_parser("export", help="a run's time series as CSV",
                       description="Write the time series of a run as CSV, one column each, the "
                                   "unit of each in the header. Given a folder of runs, write one "
                                   "CSV per run into the --csv folder.")
    e.add_argument("run", help="output file of a run (.h5), or a folder of them")
    e.add_argument("--csv", required=True, help="CSV file (a folder when RUN is a folder)")
    e.add_argument("--probes", action="store_true", help="add the probe series (output.probes)")
    for q, what in ((a, "animation"), (e, "CSV file")):
        q.add_argument("--overwrite", action="store_true",
                       help=f"replace an existing {what} (never the run file itself)")
        q.add_argument("--complete-only", action="store_true",
                       help="refuse (exit 2) a run that is not complete instead of saying so")
    c = sub.add_parser("calibrate", help="measure this machine's speed for the wall-time estimates",
                       description="Run the benchmark case (the paper's tank, water, N = 10, 0.2 s "
                                   "simulated, one thread; about 10 s) and store this machine's "
                                   "speed relative to the development machine, which 'info' and "
                                   "the campaign's estimates then use.")
    c.add_argument("--output", default=None, help="where to store it (default: "
                   "$SPH_SLOSH_CALIBRATION or ~/.cache/sph-slosh/calibration.json)")
    return p


def _calibrate(path):
    import json

    from solver.util.safe_output import atomic_path
    from solver.runtime.cost import calibration_path, measure_speed
    path = path or calibration_path()
    sys.stderr.write("[sph-slosh] measuring (the paper's tank, N = 10, one thread) ...\n")
    d = measure_speed()
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        json.dump(d, fh, indent=1)
    print(f"{d['fluid_particle_steps_per_s']:.4g} fluid-particle-steps/s on one thread: wall-time "
          f"factor {d['speed_factor']:.3g} against the development machine (load average "
          f"{d['load_average']:.2f}); written to {path}")
    return 0


def _after_run(args):
    """``animate`` and ``export``: what users reach for after a run."""
    notes = []
    try:
        if args.command == "animate":
            from solver.post.animate import AnimationError, animate
            try:
                frames, size = animate(args.run, args.output, fps=args.fps, view=args.view,
                                       dpi=args.dpi, overwrite=args.overwrite,
                                       complete_only=args.complete_only, notes=notes)
            except AnimationError as exc:
                return _error(str(exc))
            _notes(notes)
            print(f"{args.output}: {frames} frames, {size / 1e6:.2f} MB")
            return 0
        from solver.post.export import ExportError, export
        try:
            done = export(args.run, args.csv, probes=args.probes, overwrite=args.overwrite,
                          complete_only=args.complete_only, notes=notes)
        except ExportError as exc:
            return _error(str(exc))
        _notes(notes)
        for path, rows, cols in done:
            print(f"{path}: {rows} rows x {cols} columns")
        return 0
    except OSError as exc:
        return _error(f"{args.command}: cannot write the result ({exc})", 4)


def _settle_cache_options(p, use=""):
    g = p.add_mutually_exclusive_group()
    g.add_argument("--settle-cache", metavar="DIR", default=None,
                   help="folder of cached settled states (default: $SPH_SLOSH_SETTLE_CACHE or "
                        "~/.cache/sph-slosh/settled)" + use)
    g.add_argument("--no-settle-cache", action="store_true",
                   help="settle from the lattice and store nothing")


def _refine_raw(args, overrides):
    """The raw case of ``sph-slosh refine``: the parent's case at the finer resolution, starting
    from the parent at ``--at``, with the ``--set`` overrides."""
    from solver.case import set_by_path
    from solver.runtime.parent import parent_case, read_parent
    from solver.runtime.refine import raw_of_case
    parent = parent_case(args.parent)
    if args.at >= float(parent["end_time"]):  # (past its record: say which instants it holds)
        read_parent(args.parent, args.at)
    raw = raw_of_case(parent)
    if args.resolution is not None:
        raw["resolution"] = args.resolution
    raw["name"] = f"{parent['name']}_N{raw['resolution']}"
    raw["start_from"] = {"run": os.path.abspath(args.parent), "time": args.at}
    if any(o.split("=", 1)[0].strip() == "duration_periods" for o in overrides):
        raw.pop("end_time")
    for o in overrides:
        set_by_path(raw, o)
    return raw


def _switch_note(parent, period):
    """A note when the parent's transverse response still develops at the switch: the refined run
    then starts in the coarse run's transient and inherits its timing (docs/model.md §6.4)."""
    from solver.post.swirl import GROWTH_PERIODS, developing_note, transverse_growth
    se, t_s = parent["series"], parent["t"]
    if not {"t", "F_x", "F_y"} <= set(se):
        return
    r, g = transverse_growth(se["t"], se["F_x"], se["F_y"], period,
                             t_s - GROWTH_PERIODS * period, t_s)
    note = developing_note(r, g, f"in the parent at {t_s / period:.4g} T")
    if note:
        _notes([note + "; the refined run starts in the coarse run's transient and inherits "
                "its timing"])


def _notes(notes):
    for n in notes:
        sys.stderr.write(f"sph-slosh: note: {n}\n")


def _error(msg, code=2):
    sys.stderr.write(f"sph-slosh: error: {msg}\n")
    return code


def main(argv=None):
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if args.command == "calibrate":
        try:
            return _calibrate(args.output)
        except OSError as exc:
            return _error(f"calibrate: cannot write the result ({exc})", 4)
    if args.command in ("animate", "export"):
        return _after_run(args)
    try:
        overrides = list(args.set)
        if getattr(args, "backend", None):
            overrides.append(f"model.backend={args.backend}")
        if args.command == "refine":
            case = resolve(_refine_raw(args, overrides))
        else:
            case = resolve(load_raw(args.case, overrides))
        if case.start_from is not None:  # the parent run and the instant, checked now
            from solver.runtime.parent import read_parent
            _switch_note(read_parent(case.start_from["run"], case.start_from["time"], case),
                         case.period)
        wait = None
        if args.command in ("run", "refine") and case.model["backend"] == "cpu":
            from solver.runtime.threads import decide  # before numba starts its threads
            wait = decide(args.threads)
        threads = set_threads(args.threads)
        if args.command == "info":
            if args.jobs < 1:
                raise CaseError(f"--jobs: got {args.jobs}; allowed: an integer >= 1")
            print(info_text(case, threads, args.jobs))
            return 0
        check_memory(case, threads, args.max_memory)
        check_output_path(args.output, case, overwrite=args.overwrite)
        from solver.sph.backends import backend_status
        ok, why = backend_status(case.model["backend"])
        if not ok:
            raise CaseError(f"model.backend = {case.model['backend']}: {why}")
    except CaseError as exc:
        return _error(str(exc))
    from solver.runtime.runlock import LockHeld, OutputLock
    lock = OutputLock(args.output)
    try:
        lock.acquire()
    except LockHeld as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"output '{args.output}': cannot create its lock file {lock.path} "
                      f"({exc.strerror})")
    try:
        if os.path.exists(args.output) and not args.overwrite:  # finished while we checked
            return _error(f"output '{args.output}': exists already; pass --overwrite to replace "
                          "it, or choose another name")
        return _run(args, case, threads, lock, wait)
    finally:
        lock.release()


def _run(args, case, threads, lock, wait=None):
    from solver.runtime.checks import case_warnings
    from solver.runtime.settle_cache import default_dir
    for w in case_warnings(case):
        sys.stderr.write(f"sph-slosh: warning: {w}\n")
    settle_cache = None if args.no_settle_cache else (args.settle_cache or default_dir())
    import signal

    from solver.runtime.cost import memory_mb
    from solver.runtime.resume import ResumeError
    from solver.runtime.simulation import run_case
    from solver.sph.backends import BackendUnavailable
    from solver.runtime.stop import Interrupted, StopRequest
    from solver.sph.integrate import SolverError

    stop = StopRequest(stream=sys.stderr)
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, stop)
    sys.stderr.write(f"[sph-slosh] {case.name}: {case.n_fluid} fluid particles, "
                     f"{case.end_time:.4g} s simulated, "
                     + (f"{threads} thread(s)" if case.model["backend"] == "cpu" else
                        "backend cuda") + "\n")
    if wait and threads > 1 and not args.quiet:
        sys.stderr.write(f"[sph-slosh] threads: {wait}\n")
    try:
        result = run_case(case, out_path=args.output, progress=not args.quiet,
                          restart=args.restart, stop=stop, threads=threads,
                          settle_cache=settle_cache)
    except (ResumeError, BackendUnavailable, CaseError) as exc:  # (nothing written yet)
        return _error(str(exc))
    except MemoryError as exc:
        need = memory_mb(case)
        ckpt = args.output + ".ckpt"
        kept = (f"the checkpoint {ckpt} is kept" if os.path.exists(ckpt) else
                "there is no checkpoint yet")
        return _error(f"memory: the run ran out of memory ({type(exc).__name__}) with an "
                      f"estimated peak of {need:,.0f} MB for N = {case.resolution}; {kept}; "
                      "lower the resolution or free memory, then rerun the same command", 2)
    except SolverError as exc:
        return _error(f"run unstable: {exc}; data up to the failure kept in {args.output} "
                      "(status = failed)", 3)
    except Interrupted as exc:
        return _error(f"{exc}", 128 + exc.signum)
    except OSError as exc:
        from solver.runtime.checkpoint import previous_path
        ckpt = args.output + ".ckpt"
        kept = [p for p in (ckpt, previous_path(ckpt)) if os.path.exists(p)]
        then = (f"the last checkpoint ({kept[0]}) is kept: rerun the same command to resume once "
                "there is room" if kept else "there is no checkpoint yet: rerun the same command "
                "to start again once there is room")
        what = str(exc) if args.output in str(exc) else f"{args.output}: {exc}"
        _error(f"I/O error while writing {what}; {then}", 4)
        # HDF5 cannot release a file whose writes failed without writing to it (and crashing):
        # leave at once, the files on disk are those of the last good write
        sys.stderr.flush()
        sys.stdout.flush()
        lock.release()
        os._exit(4)
    st = result["stats"]
    sys.stderr.write(f"[sph-slosh] done: {st['steps']} steps in {st['wall_seconds']:.1f} s, "
                     f"wrote {args.output}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

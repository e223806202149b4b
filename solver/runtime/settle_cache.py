"""Cache of settled states (docs/model.md 6.3): runs that share what the settling depends on settle once.

The settling phase before t = 0 (jittered lattice, damped velocities, constant delta, shifting at
the resonant-scene strength, no viscous term, free-slip walls) is a function of a short list of
inputs only: the tank, the fill height, the liquid density, the resolution, the numerical keys
that enter its steps, the thread count and the source of the solver modules it runs.  :func:`settle_key` hashes
exactly those (:func:`settle_inputs` lists them); the settled state is stored under that hash as
``<dir>/<key>.h5``:

* particle positions, densities and masses, the step count, and the neighbour-list reference
  positions (the ghost set, the Verlet list and the inner list are a deterministic function of
  them, as for a checkpoint), so that a run that loads it continues bit for bit as the run that
  computed it;
* the inputs themselves (attribute ``inputs``, YAML) for a human reading the folder.

Concurrency: a writer holds an exclusive ``fcntl`` lock on ``<key>.lock`` while it settles, so a
second job with the same key waits and then reads the result instead of settling again; the file
is written to a temporary name and renamed (a reader never sees a torn file).  Where locks are
not available (some network file systems) the jobs settle independently and the last rename
wins; both wrote the same bits.  Deleting the folder is always safe.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import time

import numpy as np

FORMAT = 1
ENV = "SPH_SLOSH_SETTLE_CACHE"

# model keys that enter the settling phase (everything else acts from t = 0 on)
SETTLE_MODEL_KEYS = ("kernel_support", "cfl", "dt_force_factor", "dt_viscous_factor",
                     "settling_time", "settling_jitter", "shifting_free_surface", "shifting_normal",
                     "shifting_length", "neighbour_skin", "neighbour_inner_skin", "precision")


def default_dir():
    """$SPH_SLOSH_SETTLE_CACHE, else $XDG_CACHE_HOME/sph-slosh/settled (~/.cache/...)."""
    if os.environ.get(ENV):
        return os.environ[ENV]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "sph-slosh", "settled")


# the code the settling phase runs: every module of the case, physics and sph layers (a change to
# any of them invalidates every cached state; this errs on the safe side: the cuda modules count
# too) and the time loop's; the CLI, the cost model, the analysis, plots, campaign and output code
# do not enter it
SETTLE_PACKAGES = ("case", "physics", "sph")
SETTLE_SOURCES = ("runtime/simulation.py", "runtime/settling.py", "runtime/settle_cache.py")
SOLVER_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # solver/


def settle_source_files():
    """The source files (relative to solver/) whose text is part of every settle key."""
    names = []
    for package in SETTLE_PACKAGES:
        for root, _, files in os.walk(os.path.join(SOLVER_DIR, package)):
            names += [os.path.relpath(os.path.join(root, f), SOLVER_DIR).replace(os.sep, "/")
                      for f in files if f.endswith(".py")]
    return sorted(names) + list(SETTLE_SOURCES)


def _source_hash():
    """SHA-256 of the sources of the modules the settling runs."""
    h = hashlib.sha256()
    for name in settle_source_files():
        with open(os.path.join(SOLVER_DIR, name), "rb") as fh:
            h.update(name.encode() + b"\0" + fh.read())
    return h.hexdigest()


def settle_inputs(case, threads, duration, damping_time):
    """The inputs of the settling phase, as a plain dict (what :func:`settle_key` hashes)."""
    from solver.physics.constants import G
    m = case.model
    return {
        "format": FORMAT, "source": _source_hash(), "threads": int(threads), "g": G,
        "tank": [case.length, case.width, case.height], "fill_height": case.depth,
        "density": case.rho0, "resolution": case.resolution, "sound_speed": case.c0,
        "shifting": bool(case.shifting), "duration": float(duration),
        "damping_time": float(damping_time),
        "model": {k: m[k] for k in SETTLE_MODEL_KEYS},
    }


def settle_key(inputs):
    import yaml
    return hashlib.sha256(yaml.safe_dump(inputs, sort_keys=True).encode()).hexdigest()[:32]


class SettleCache:
    """One cache folder.  ``folder=None`` disables the cache (every call is a miss, nothing stored)."""

    def __init__(self, folder):
        self.folder = folder

    @property
    def enabled(self):
        return self.folder is not None

    def path(self, key):
        return os.path.join(self.folder, key + ".h5")

    def load(self, key):
        """The stored settled state as a dict, or None."""
        if not self.enabled:
            return None
        p = self.path(key)
        if not os.path.exists(p):
            return None
        import h5py
        try:
            with h5py.File(p, "r") as f:
                if int(f.attrs["format"]) != FORMAT:
                    return None
                d = {k: f[k][()] for k in ("pos", "rho", "mass", "ref_pos", "inner_ref")}
                for k in ("steps", "n_rebuilds", "n_inner_rebuilds"):
                    d[k] = int(f.attrs[k])
            return d
        except (OSError, KeyError):  # damaged or foreign file: settle again (and replace it)
            return None

    def store(self, key, inputs, state, solver, steps):
        if not self.enabled or steps == 0 or solver.ref_pos is None:  # nothing settled: nothing
            return None                                               # to save
        import h5py
        import yaml
        os.makedirs(self.folder, exist_ok=True)
        from solver.runtime.storage import arrays_bytes, ensure_room
        p = self.path(key)
        tmp = f"{p}.{os.getpid()}.tmp"
        # (an OutputError is an OSError: the caller warns and the run goes on without the cache)
        ensure_room(tmp, arrays_bytes([state.pos, state.rho, state.mass, solver.ref_pos,
                                       solver.inner_ref]))
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["inputs"] = yaml.safe_dump(inputs, sort_keys=True)
            f.attrs["steps"] = steps
            f.attrs["n_rebuilds"] = solver.n_rebuilds
            f.attrs["n_inner_rebuilds"] = solver.n_inner_rebuilds
            for k, v in (("pos", state.pos), ("rho", state.rho), ("mass", state.mass),
                         ("ref_pos", solver.ref_pos), ("inner_ref", solver.inner_ref)):
                f.create_dataset(k, data=v)
        os.replace(tmp, p)
        return p

    @contextlib.contextmanager
    def lock(self, key, stop=None, log_stream=None):
        """Exclusive lock for one key while it is computed (no-op when disabled or unsupported).
        Waiting honours ``stop`` (a signal): yields False if the wait was interrupted."""
        if not self.enabled:
            yield True
            return
        try:
            import fcntl
            os.makedirs(self.folder, exist_ok=True)
            fh = open(os.path.join(self.folder, key + ".lock"), "a+")
        except (ImportError, OSError):
            yield True
            return
        got, told = False, False
        try:
            while True:
                try:
                    fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                    got = True
                    break
                except BlockingIOError:
                    if stop is not None and stop.signum:
                        break
                    if not told and log_stream is not None:
                        log_stream.write("[sph-slosh] another run is settling the same state; "
                                         "waiting for it\n")
                        log_stream.flush()
                        told = True
                    time.sleep(0.2)
                except OSError:  # locks not supported here: go on without
                    got = True
                    break
            yield got
        finally:
            if got:
                with contextlib.suppress(OSError):
                    fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
            fh.close()


def restore(solver, state_cls, d):
    """A State at t = 0 from a cached settled state, the solver's lists rebuilt as they were."""
    pos, rho, mass = d["pos"], d["rho"], d["mass"]
    state = state_cls(pos.copy(), np.zeros_like(pos), rho.copy(), mass.copy())
    solver.restore_neighbour_list(d["ref_pos"], d["inner_ref"], state.rho, state.mass)
    solver.n_rebuilds = d["n_rebuilds"]
    solver.n_inner_rebuilds = d["n_inner_rebuilds"]
    return state

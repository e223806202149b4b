"""Many short runs, each in a child process (``python -m solver run``), a few at a time: the runner
of the free-decay table (solver.decay_sweep). A run whose output is already a complete run of the
same case is not run again, so a stopped sweep resumes where it was."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed


def is_complete_run(path, raw):
    """Whether ``path`` is a complete output of exactly the case ``raw`` (its resolved model, its
    resolution and its name): then it is analysed, not run again."""
    if not os.path.exists(path):
        return False
    import h5py
    import yaml

    from solver.case import resolve
    try:
        with h5py.File(path, "r") as f:
            status = f.attrs.get("status")
            stored = yaml.safe_load(f.attrs.get("case_yaml", "{}"))
    except OSError:
        return False
    status = status.decode() if isinstance(status, bytes) else status
    return status == "complete" and stored.get("model") == resolve(raw).model \
        and stored.get("resolution") == raw["resolution"] and stored.get("name") == raw["name"]


def run_case_file(raw, base, threads=1):
    """Write the case ``raw`` to ``base``.yaml and run it into ``base``.h5 in a child process (one
    quiet run of ``threads`` threads, replacing an unfinished output), unless ``base``.h5 is
    already a complete run of it. Returns (exit code, the child's stderr, wall seconds: nan when
    it was not run)."""
    import yaml
    with open(base + ".yaml", "w", encoding="utf-8") as fh:
        yaml.safe_dump(raw, fh, sort_keys=False)
    if is_complete_run(base + ".h5", raw):  # a run that ended after its sweep was stopped
        return 0, "", float("nan")
    t0 = time.time()
    cmd = [sys.executable, "-m", "solver", "run", base + ".yaml", "-o", base + ".h5",
           "--threads", str(threads), "--overwrite", "--quiet"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    return p.returncode, p.stderr, time.time() - t0


def run_cases(cases, folder, on_done, jobs=2, threads=1):
    """Run the cases ``cases`` ({key: raw case}) into ``folder``/<name>.h5, ``jobs`` at a time
    (run_case_file), and call ``on_done(key, raw, h5 path, wall seconds)`` in this thread as each
    finishes; a failed run is reported on stdout (its exit code and the end of its stderr) and
    skipped."""
    def one(key):
        raw = cases[key]
        base = os.path.join(folder, raw["name"])
        code, err, wall = run_case_file(raw, base, threads)
        if code != 0:
            print(f"FAILED {raw['name']} (exit {code}): {err.strip()[-300:]}", flush=True)
            return None
        return key, base + ".h5", wall

    with ThreadPoolExecutor(max_workers=jobs) as ex:
        for fut in as_completed([ex.submit(one, k) for k in cases]):  # each as it finishes
            done = fut.result()
            if done is not None:
                key, path, wall = done
                on_done(key, cases[key], path, wall)

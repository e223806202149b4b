"""The free-decay sweep (docs/validation.md, "Numerical natural frequency and damping"):
``python -m solver.post.decay sweep OUTDIR`` runs the free-decay matrix (tanks x resolutions x
kernel supports x {free-slip water, no-slip castor oil}) with ``sph-slosh run``, two jobs at a
time, resumable (a finished row is not rerun), and writes ``decay.csv``; ``python -m
solver.post.decay report OUTDIR`` fits the error law and draws ``decay.png``.

The command sits above the analysis layer because it runs cases: the runs are
solver.runtime.batch's, the table's definitions and its analysis solver.post.decay's (which hands
``python -m solver.post.decay`` over to this module)."""
from __future__ import annotations

import argparse
import json
import os

from solver.post import decay
from solver.post.decay import DECAY_TIME, RESOLUTIONS, SCENES, SUPPORTS, TANKS
from solver.runtime.batch import run_cases


def _jobs(tanks, scenes, resolutions, supports):
    for scene in scenes:          # water first: it sets the auto rule
        for tank in tanks:
            for s in supports:
                for N in resolutions:
                    yield tank, scene, N, s


def sweep(outdir, tanks=tuple(TANKS), scenes=tuple(SCENES), resolutions=RESOLUTIONS,
          supports=SUPPORTS, jobs=2, threads=1, duration=DECAY_TIME):
    """Run the rows of the free-decay table that ``outdir``/decay.csv lacks and add each to it
    as it finishes (decay.analyse_run); returns the table's path."""
    import pandas as pd
    os.makedirs(os.path.join(outdir, "runs"), exist_ok=True)
    csv = os.path.join(outdir, "decay.csv")
    done = pd.read_csv(csv) if os.path.exists(csv) else pd.DataFrame()
    have = set(zip(done.get("tank", []), done.get("scene", []), done.get("N", []),
                   done.get("support", [])))
    todo = {j: decay.decay_raw(*j, duration) for j in _jobs(tanks, scenes, resolutions, supports)
            if (j[0], j[1], j[2], j[3]) not in have}
    rows = done.to_dict("records")

    def add(job, raw, path, wall):
        tank, scene, N, s = job
        row = {"tank": tank, "scene": scene, "N": N, "support": s, "wall_s": round(wall, 1)}
        row.update(decay.analyse_run(raw, path))
        print(f"{raw['name']}: period error {100 * row['period_error']:+.2f} % "
              f"(inviscid {100 * row['period_error_inviscid']:+.2f} %), damping "
              f"{row['damping_factor']:.2f}x theory, {wall:.0f} s", flush=True)
        rows.append(row)
        pd.DataFrame(rows).sort_values(["scene", "tank", "support", "N"]).to_csv(
            csv, index=False, float_format="%.6g")

    run_cases(todo, os.path.join(outdir, "runs"), add, jobs, threads)
    return csv


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m solver.decay",
                                 description=decay.__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sw = sub.add_parser("sweep", help="run the free-decay matrix (resumable)")
    sw.add_argument("outdir")
    sw.add_argument("--tanks", nargs="+", default=list(TANKS), choices=list(TANKS))
    sw.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    sw.add_argument("--resolutions", nargs="+", type=int, default=list(RESOLUTIONS))
    sw.add_argument("--supports", nargs="+", type=float, default=list(SUPPORTS))
    sw.add_argument("--jobs", type=int, default=2)
    sw.add_argument("--duration", type=float, default=DECAY_TIME)
    rp = sub.add_parser("report", help="fit the error law, draw decay.png")
    rp.add_argument("outdir")
    a = ap.parse_args(argv)
    if a.cmd == "sweep":
        sweep(a.outdir, a.tanks, a.scenes, a.resolutions, a.supports, a.jobs, duration=a.duration)
    else:
        print(json.dumps(decay.report(a.outdir), indent=1))


if __name__ == "__main__":
    main()

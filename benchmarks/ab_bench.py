"""Two source trees timed in one sitting: bench.py's run of each (the paper's tank, water,
resonant forcing from the lattice), alternated round by round so that the machine's drift
falls on both alike.

    python benchmarks/ab_bench.py OLD_TREE NEW_TREE [--N 10 20] [--threads 1 2] [--rounds 3]
                                  [--time 0.2] [--time20 0.02] [--json FILE]

Each round runs, for each N and thread count, OLD then NEW (the order flips every round), one
timed run each after bench.py's warm-up (``bench.py --single``: a fresh process per run).
Prints the wall seconds per simulated second of every run and, per N and thread count, the
median of NEW/OLD over the rounds with its range, and the machine's load before the sitting.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys


def one(tree, N, threads, sim):
    env = dict(os.environ, PYTHONPATH=os.path.abspath(tree))
    cmd = [sys.executable, os.path.join(tree, "benchmarks", "bench.py"), "--single", str(N),
           "--time", str(sim), "--threads", str(threads), "--repeat", "1"]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env,
                         cwd=tree).stdout
    return json.loads(out.strip().splitlines()[-1])["wall_per_sim"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--N", type=int, nargs="+", default=[10, 20])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--time", type=float, default=0.2, help="simulated seconds below N = 20")
    ap.add_argument("--time20", type=float, default=0.02, help="simulated seconds from N = 20")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    print(f"load before {os.getloadavg()[0]:.2f}, cpus {os.cpu_count()}", flush=True)
    res = {}
    for rnd in range(args.rounds):
        for N in args.N:
            sim = args.time20 if N >= 20 else args.time
            for th in args.threads:
                order = ("old", "new") if rnd % 2 == 0 else ("new", "old")
                for which in order:
                    w = one(getattr(args, which), N, th, sim)
                    res.setdefault(f"N{N}_t{th}", {}).setdefault(which, []).append(w)
                    print(f"round {rnd} N {N} threads {th} {which}: {w:.3f} s per simulated s",
                          flush=True)
    summary = {}
    for key, d in res.items():
        ratios = [n / o for n, o in zip(d["new"], d["old"])]
        summary[key] = {"old": d["old"], "new": d["new"], "median_ratio": statistics.median(ratios),
                        "min_ratio": min(ratios), "max_ratio": max(ratios)}
        print(f"{key}: new/old median {statistics.median(ratios):.3f} "
              f"(range {min(ratios):.3f}-{max(ratios):.3f}; old median "
              f"{statistics.median(d['old']):.2f}, new {statistics.median(d['new']):.2f} s/sim s)")
    print(f"load after {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main()

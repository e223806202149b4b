"""Free decay refined mid-way against a full run at the fine resolution (docs/validation.md,
"Refinement"): the period and the damping rate of mode (1,0) must not depend on how the fine
state was reached.

    python benchmarks/refine_decay.py OUTDIR [--tank paper|rect] [--liquid castor_oil|water]
        [--coarse 6] [--fine 12] [--switch 1.0] [--duration 4.0] [--threads 2]
        [--method lattice|split|settled]

Runs the free-decay case of solver.post.decay (initial standing wave of mode (1,0)) at N_coarse
to the end with a snapshot at the switch time, the same case at N_fine from t = 0, and
``sph-slosh refine`` from the coarse run's switch instant to N_fine; fits a damped sinusoid to
the wall elevation eta_x0 over the same window (from half a period after the switch to the
end) for the full and the refined fine runs and prints the period, the damping rate and their
differences; the same fit to F_x and the high-frequency rms of F_x (the pressure noise a
refined state starts with) beside them.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import h5py
import numpy as np
import yaml


def _run(args, log):
    with open(log, "w") as fh:
        r = subprocess.run([sys.executable, "-m", "solver", *map(str, args)], stdout=fh,
                           stderr=subprocess.STDOUT)
    if r.returncode != 0:
        raise SystemExit(f"failed ({r.returncode}): {' '.join(map(str, args))}; see {log}")


def fit(path, t_from, series="eta_x0"):
    """Damped-sinusoid fit of one series over t >= t_from: the wall elevation eta_x0 (the
    surface's motion) or the force F_x (which also carries the pressure noise)."""
    from solver.post.decay import fit_damped
    with h5py.File(path, "r") as f:
        t, x = f["timeseries/t"][()], f[f"timeseries/{series}"][()]
    try:
        r = fit_damped(t, x, t_from)
    except (np.linalg.LinAlgError, ValueError):  # (noise without a mode: no fit)
        nan = float("nan")
        return {"period_s": nan, "gamma_per_s": nan, "rms": nan}
    return {"period_s": 2 * 3.141592653589793 / r["omega"], "gamma_per_s": r["gamma"],
            "rms": r["rms"]}


def hf_rms(path, t_from, series="F_x", width=9):
    """The rms of ``series`` minus its running mean over ``width`` samples, t >= t_from: the
    high-frequency (acoustic) noise a state carries."""
    import numpy as np
    with h5py.File(path, "r") as f:
        t, x = f["timeseries/t"][()], f[f"timeseries/{series}"][()]
    keep = t >= t_from
    return float(np.std((x - np.convolve(x, np.ones(width) / width, "same"))[keep][width:-width]))


def main(argv=None):
    from solver.post.decay import decay_raw
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("outdir")
    ap.add_argument("--tank", default="paper")
    ap.add_argument("--liquid", default="castor_oil")
    ap.add_argument("--coarse", type=int, default=6)
    ap.add_argument("--fine", type=int, default=12)
    ap.add_argument("--switch", type=float, default=1.0, help="switch time [s]")
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--method", default="lattice", choices=("lattice", "split", "settled"),
                    help="start_from.method of the refined run")
    a = ap.parse_args(argv)
    os.makedirs(a.outdir, exist_ok=True)
    from solver.case import resolve
    probe = resolve(decay_raw(a.tank, a.liquid, a.coarse, None, a.duration))
    step = probe.output["sample_every_periods"] * probe.period  # the switch on a sample instant
    a.switch = round(a.switch / step) * step
    paths = {}
    for tag, N in (("coarse", a.coarse), ("full", a.fine)):
        raw = decay_raw(a.tank, a.liquid, N, None, a.duration)
        raw["output"] = dict(raw["output"], snapshot_times=[a.switch])
        case = os.path.join(a.outdir, f"{tag}.yaml")
        with open(case, "w") as fh:
            yaml.safe_dump(raw, fh)
        out = os.path.join(a.outdir, f"{tag}_N{N}.h5")
        if not os.path.exists(out):
            _run(["run", case, "-o", out, "--threads", a.threads, "--quiet"],
                 out.replace(".h5", ".log"))
        paths[tag] = out
    suffix = "" if a.method == "lattice" else f"_{a.method}"
    out = os.path.join(a.outdir, f"refined_N{a.coarse}_to_N{a.fine}{suffix}.h5")
    if not os.path.exists(out):
        _run(["refine", paths["coarse"], "--resolution", a.fine, "--at", a.switch, "-o", out,
              "--threads", a.threads, "--quiet", "--set", f"start_from.method={a.method}"],
             out.replace(".h5", ".log"))
    paths["refined"] = out
    with h5py.File(paths["full"], "r") as f:
        period = yaml.safe_load(f.attrs["case_yaml"])["T1"]
    t_from = a.switch + 0.5 * period
    res = {tag: fit(p, t_from) for tag, p in paths.items()}
    res["F_x"] = {tag: fit(p, t_from, "F_x") for tag, p in paths.items()}
    res["F_x_hf_rms_N"] = {tag: hf_rms(p, t_from) for tag, p in paths.items()}
    with h5py.File(out, "r") as f:
        res["jump"] = {k: float(f.attrs[k]) for k in f.attrs if k.startswith("refine_E_")}
        res["wall_seconds"] = {tag: float(h5py.File(p, "r").attrs["wall_seconds"])
                               for tag, p in paths.items()}
    dT = res["refined"]["period_s"] / res["full"]["period_s"] - 1.0
    dg = res["refined"]["gamma_per_s"] / res["full"]["gamma_per_s"] - 1.0
    res["difference"] = {"period": dT, "gamma": dg}
    print(f"fit window t >= {t_from:.4g} s; linear theory T1 = {period:.5g} s")
    for tag in ("coarse", "full", "refined"):
        r = res[tag]
        print(f"{tag:8s} period {r['period_s']:.5f} s  gamma {r['gamma_per_s']:.5f} 1/s  "
              f"(fit rms {r['rms']:.3f})  wall {res['wall_seconds'][tag]:.0f} s")
    print(f"refined vs full at N = {a.fine} (fit to eta_x0): period {100 * dT:+.3f} %, damping "
          f"rate {100 * dg:+.2f} %")
    fx = res["F_x"]
    print("fit to F_x: " + "; ".join(f"{tag} {fx[tag]['period_s']:.5f} s, {fx[tag]['gamma_per_s']:.4f} 1/s "
                                     f"(rms {fx[tag]['rms']:.3g})" for tag in fx))
    print("F_x high-frequency rms [N]: " + ", ".join(f"{tag} {v:.4f}"
                                                      for tag, v in res["F_x_hf_rms_N"].items()))
    with open(os.path.join(a.outdir, f"refine_decay{suffix}.json"), "w") as fh:
        json.dump(res, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

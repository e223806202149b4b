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


def _series(path, series):
    with h5py.File(path, "r") as f:
        return f["timeseries/t"][()], f[f"timeseries/{series}"][()]


def fit(path, t_from, series="eta_x0", boot=200, seed=1):
    """Damped-sinusoid fit of one series over t >= t_from: the wall elevation eta_x0 (the
    surface's motion at one wall), the liquid's centre of mass x_cm (the mode's integral: the
    wall force integrated twice, so the pressure noise enters it divided by omega^2) or the
    force F_x (which carries the pressure noise in full).

    ``gamma_se_per_s`` is the standard error of the damping rate from a moving-block bootstrap
    of the fit's residuals (blocks of one period, ``boot`` resamples, 1.4826 x the median absolute
    deviation of the refitted rates; nan where more than a tenth of the refits lose the mode).
    """
    from solver.post.decay import fit_damped
    t, x = _series(path, series)
    nan = float("nan")
    try:
        r = fit_damped(t, x, t_from)
    except (np.linalg.LinAlgError, ValueError):  # (noise without a mode: no fit)
        return {"period_s": nan, "gamma_per_s": nan, "rms": nan, "gamma_se_per_s": nan}
    keep = t >= t_from
    tk = t[keep]
    model = r["offset"] + r["amplitude"] * np.exp(-r["gamma"] * (tk - tk[0])) * np.cos(
        r["omega"] * (tk - tk[0]) + r["phase"])
    res = x[keep] - model
    n = res.size
    block = max(1, int(round(2 * np.pi / r["omega"] / (tk[1] - tk[0]))))
    rng = np.random.default_rng(seed)
    rates = []
    with np.errstate(all="ignore"):
        for _ in range(boot if n > 2 * block else 0):
            starts = rng.integers(0, n - block, size=n // block + 1)
            idx = (starts[:, None] + np.arange(block)[None, :]).ravel()[:n]
            try:
                g = fit_damped(tk, model + res[idx], t_from)["gamma"]
            except (np.linalg.LinAlgError, ValueError):
                continue
            if np.isfinite(g) and 0.0 < g < 3.0 * r["gamma"]:
                rates.append(g)
    # nan where more than a tenth of the resamples lose the mode: the fit does not follow them
    se = (1.4826 * float(np.median(np.abs(np.array(rates) - np.median(rates))))
          if boot and len(rates) >= 0.9 * boot else nan)
    return {"period_s": 2 * 3.141592653589793 / r["omega"], "gamma_per_s": r["gamma"],
            "rms": r["rms"], "gamma_se_per_s": se}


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
    res["x_cm"] = {tag: fit(p, t_from, "x_cm") for tag, p in paths.items()}
    res["F_x"] = {tag: fit(p, t_from, "F_x", boot=0) for tag, p in paths.items()}
    res["F_x_hf_rms_N"] = {tag: hf_rms(p, t_from) for tag, p in paths.items()}
    with h5py.File(out, "r") as f:
        res["jump"] = {k: float(f.attrs[k]) for k in f.attrs if k.startswith("refine_E_")}
        res["wall_seconds"] = {tag: float(h5py.File(p, "r").attrs["wall_seconds"])
                               for tag, p in paths.items()}

    def difference(fits):
        full, ref = fits["full"], fits["refined"]
        dg = ref["gamma_per_s"] / full["gamma_per_s"] - 1.0
        se = float(np.hypot(ref["gamma_se_per_s"], full["gamma_se_per_s"]) / full["gamma_per_s"])
        return {"period": ref["period_s"] / full["period_s"] - 1.0, "gamma": dg, "gamma_se": se}

    res["difference"] = difference(res)
    res["difference_x_cm"] = difference(res["x_cm"])
    print(f"fit window t >= {t_from:.4g} s; linear theory T1 = {period:.5g} s")
    for series, fits in (("eta_x0", res), ("x_cm", res["x_cm"])):
        for tag in ("coarse", "full", "refined"):
            r = fits[tag]
            print(f"{series:6s} {tag:8s} period {r['period_s']:.5f} s  gamma {r['gamma_per_s']:.5f}"
                  f" +- {r['gamma_se_per_s']:.5f} 1/s  (fit rms {r['rms']:.3f})  wall "
                  f"{res['wall_seconds'][tag]:.0f} s")
    for series, d in (("eta_x0", res["difference"]), ("x_cm", res["difference_x_cm"])):
        print(f"refined vs full at N = {a.fine} (fit to {series}): period {100 * d['period']:+.3f} %,"
              f" damping rate {100 * d['gamma']:+.2f} % +- {100 * d['gamma_se']:.2f} % (1 s.e.)")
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

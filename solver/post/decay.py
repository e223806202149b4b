"""Free decay of sloshing mode (1,0): the numerical natural frequency and damping.

Pure functions: the table's cases (decay_raw), the damped-sinusoid fit, the analysis of one run,
the error law of the period and the report. The sweep that runs the cases is
:mod:`solver.decay_sweep`, above this layer: ``python -m solver.post.decay sweep OUTDIR`` (and
``report OUTDIR``) hands the command over to it, importing this module runs nothing.
The measured table and its fit are committed in ``reference_results/decay/``
(docs/validation.md "Numerical natural frequency and damping").
"""
from __future__ import annotations

import json
import math
import os

import numpy as np

from solver.case.raw import PAPER_FILL_HEIGHT, PAPER_TANK, raw_case
from solver.physics.linear import viscous_linear
from solver.post.signals import envelope_decay_rate, oscillation_period

# The two tanks of the table: the seed paper's (square base, H/L = 0.508) and a non-square one
# (L/W = 2, H/L = 0.375, the validation tank of tests/test_validation_slow.py).
TANKS = {
    "paper": {"tank": PAPER_TANK, "fill_height": PAPER_FILL_HEIGHT, "amplitude": 0.006},
    "rect": {"tank": {"length": 0.4, "width": 0.2, "height": 0.3}, "fill_height": 0.15,
             "amplitude": 0.004},
}
# Water with free-slip walls (the inviscid-like period) and castor oil with no-slip walls (the
# Stokes-layer damping and the frequency shift that comes with it).
SCENES = {"water": {"liquid": "water", "boundary": "free-slip"},
          "castor_oil": {"liquid": "castor_oil", "boundary": "no-slip"}}
RESOLUTIONS = (4, 5, 6, 7, 8, 10, 12)
SUPPORTS = (2.7, 3.0, 3.3)
DECAY_TIME = 4.0  # seconds of free decay (~4.4 T1 in the paper's tank, 5.1 T1 in the other)


# ----------------------------------------------------------------------------------------------
# Linear theory
# ----------------------------------------------------------------------------------------------
# The fit
def fit_damped(t, x, t_from=0.0):
    """Least-squares fit x(t) = c + A exp(-gamma t) cos(omega t + phi) over t >= t_from.

    Start values from the upward zero crossings (omega) and the half-period extrema (gamma), then
    Gauss-Newton on the five parameters.  Returns a dict: omega, gamma, amplitude (>= 0) and phase
    (at the first sample t >= t_from), offset, rms (residual rms / amplitude).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    keep = t >= t_from
    t, x = t[keep], x[keep]
    period = oscillation_period(t, x)
    if not period == period:
        raise ValueError("fit_damped: fewer than two upward zero crossings")
    omega = 2 * math.pi / period
    gamma = envelope_decay_rate(t, x)
    gamma = 0.0 if not gamma == gamma else gamma
    # linear least squares for (c, A cos phi, A sin phi) at the start (omega, gamma)
    tt = t - t[0]

    def basis(om, ga):
        e = np.exp(-ga * tt)
        return np.column_stack([np.ones_like(tt), e * np.cos(om * tt), -e * np.sin(om * tt)])

    c, p, q = np.linalg.lstsq(basis(omega, gamma), x, rcond=None)[0]
    amp, phi = math.hypot(p, q), math.atan2(q, p)
    par = np.array([c, amp, gamma, omega, phi])
    for _ in range(50):
        c, amp, ga, om, ph = par
        e = np.exp(-ga * tt)
        co, si = np.cos(om * tt + ph), np.sin(om * tt + ph)
        model = c + amp * e * co
        r = x - model
        J = np.column_stack([np.ones_like(tt), e * co, -tt * amp * e * co,
                             -tt * amp * e * si, -amp * e * si])
        step = np.linalg.lstsq(J, r, rcond=None)[0]
        par = par + step
        if np.all(np.abs(step[2:4]) < 1e-12 * max(1.0, abs(par[3]))):
            break
    c, amp, ga, om, ph = par
    res = x - (c + amp * np.exp(-ga * tt) * np.cos(om * tt + ph))
    if amp < 0:  # the same curve with a positive amplitude
        amp, ph = -amp, ph + math.pi
    return {"omega": float(om), "gamma": float(ga), "amplitude": float(amp),
            "phase": float(ph), "offset": float(c),
            "rms": float(np.sqrt(np.mean(res ** 2)) / abs(amp))}


# ----------------------------------------------------------------------------------------------
# The error law of the period: e(N) = e_inf + b / N**p per kernel support (fitted by report()).
def period_error_law(N, law):
    """Relative period error (T_SPH / T_theory - 1) the law predicts at resolution N."""
    return law["e_inf"] + law["b"] * float(N) ** (-law["p"])


def fit_error_law(N, err, p_grid=np.linspace(0.5, 4.0, 351)):
    """Fit err(N) = e_inf + b N^-p (least squares; p on a grid, e_inf and b linear for each p)."""
    N = np.asarray(N, dtype=float)
    err = np.asarray(err, dtype=float)
    best = None
    for p in p_grid:
        A = np.column_stack([np.ones_like(N), N ** (-p)])
        coef, *_ = np.linalg.lstsq(A, err, rcond=None)
        ss = float(np.sum((A @ coef - err) ** 2))
        if best is None or ss < best[0]:
            best = (ss, p, coef)
    ss, p, (e_inf, b) = best
    # an exponent at the edge of the grid: the data do not pin the order (nor e_inf) down
    at_bound = bool(p <= p_grid[0] + 1e-12 or p >= p_grid[-1] - 1e-12)
    return {"e_inf": float(e_inf), "b": float(b), "p": float(p),
            "rms": float(math.sqrt(ss / len(N))), "p_at_bound": at_bound}


# ----------------------------------------------------------------------------------------------
# The cases of the table
def decay_raw(tank_key, scene_key, N, support, duration=DECAY_TIME):
    """The free-decay case of one table row (support None: the auto kernel support)."""
    tk = TANKS[tank_key]
    sc = SCENES[scene_key]
    name = f"decay_{tank_key}_{scene_key}_N{N}_s{support if support is not None else 'auto'}"
    return raw_case(tk["tank"], tk["fill_height"], sc["liquid"], N, name=name,
                    end_time=float(duration),
                    initial_wave={"mode": [1, 0], "amplitude": tk["amplitude"]},
                    model=({"kernel_support": float(support)} if support is not None else {})
                    | {"boundary": sc["boundary"]},
                    output={"sample_every_periods": 0.01, "snapshot_every_periods": None,
                            "progress_every_seconds": 60.0})


def analyse_run(raw, h5_path):
    """One row of the table from a finished run."""
    from solver.case import resolve
    from solver.runtime.output import read_timeseries
    case = resolve(raw)
    s = read_timeseries(h5_path)
    fit = fit_damped(s["t"], s["x_cm"], t_from=0.25 * case.T1)
    sigma0 = case.sigma1
    sig_v, gam_v = viscous_linear(case.length, case.width, case.depth, case.nu,
                                  case.boundary == "no-slip")
    return {"omega": fit["omega"], "gamma": fit["gamma"], "fit_rms": fit["rms"],
            "sigma_inviscid": sigma0, "sigma_viscous": sig_v, "gamma_theory": gam_v,
            "period_error_inviscid": sigma0 / fit["omega"] - 1,
            "period_error": sig_v / fit["omega"] - 1,
            "damping_ratio": fit["gamma"] / fit["omega"],
            "damping_factor": fit["gamma"] / gam_v,
            "n_fluid": case.n_fluid, "dx": case.dx}


def law_table(df):
    """{tank: {support: law}} fitted on the free-slip water rows over support_law.FIT_RANGE: what
    solver/support_law.py holds (rounded), refitted from a table."""
    from solver.case.support_law import FIT_RANGE
    out = {}
    w = df[(df.scene == "water") & (df.N >= FIT_RANGE[0]) & (df.N <= FIT_RANGE[1])]
    for (tank, s), g in w.groupby(["tank", "support"]):
        if len(g) >= 4:
            out.setdefault(tank, {})[round(float(s), 3)] = fit_error_law(g["N"], g["period_error"])
    return out


def report(outdir):
    """Fit the error law per (tank, scene, support) over support_law.FIT_RANGE and draw the
    figure; writes decay_fit.json."""
    import pandas as pd
    df = pd.read_csv(os.path.join(outdir, "decay.csv"))
    from solver.case.support_law import FIT_RANGE
    fits = {}
    for (tank, scene, s), g in df.groupby(["tank", "scene", "support"]):
        g = g[(g.N >= FIT_RANGE[0]) & (g.N <= FIT_RANGE[1])].sort_values("N")
        if len(g) >= 4:
            fits[f"{tank}/{scene}/{s:g}"] = fit_error_law(g["N"], g["period_error"])
    with open(os.path.join(outdir, "decay_fit.json"), "w", encoding="utf-8") as fh:
        json.dump(fits, fh, indent=1, sort_keys=True)
    with open(os.path.join(outdir, "decay.md"), "w", encoding="utf-8") as fh:
        fh.write(decay_markdown(df, fits))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    scenes = sorted(df["scene"].unique(), key=lambda k: list(SCENES).index(k))
    tanks = sorted(df["tank"].unique(), key=lambda k: list(TANKS).index(k))
    fig, axes = plt.subplots(2, len(scenes) * len(tanks), figsize=(4.2 * len(scenes) * len(tanks), 7),
                             squeeze=False, sharex=True)
    col = 0
    for scene in scenes:
        for tank in tanks:
            a0, a1 = axes[0, col], axes[1, col]
            for s, g in df[(df.scene == scene) & (df.tank == tank)].groupby("support"):
                g = g.sort_values("N")
                ln, = a0.plot(g["N"], 100 * g["period_error"], "o-", label=f"2h = {s:g} dx")
                key = f"{tank}/{scene}/{s:g}"
                if key in fits:
                    nn = np.linspace(g["N"].min(), 40, 200)
                    a0.plot(nn, [100 * period_error_law(n, fits[key]) for n in nn], ":",
                            color=ln.get_color())
                a1.plot(g["N"], g["damping_factor"] if scene != "water" else 100 * g["damping_ratio"],
                        "o-", color=ln.get_color())
            a0.axhspan(-1, 1, color="0.9", zorder=0)
            a0.axhline(0, color="k", lw=0.5)
            a0.set_title(f"{tank} tank, {scene.replace('_', ' ')}"
                         f" ({'no-slip' if scene != 'water' else 'free-slip'})", fontsize=9)
            a0.set_ylabel("period error T/T_theory - 1 [%]")
            a1.set_ylabel("damping / linear theory" if scene != "water"
                          else "damping ratio gamma/omega [%]")
            if scene != "water":
                a1.axhline(1, color="k", lw=0.5)
            a1.set_xlabel("N = H / dz")
            a0.set_xlim(3.5, 13)
            a0.legend(fontsize=8)
            col += 1
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "decay.png"), dpi=110)
    return fits


def decay_markdown(df, fits):
    """decay.md: period error and damping per tank, scene, N and support, and the fitted laws."""
    from solver.case.support_law import FIT_RANGE
    from solver.post.tables import markdown_table
    lines = ["# Free decay of mode (1,0): numerical period and damping", "",
             "Period error = T_SPH / T_theory - 1 (theory: the inviscid sigma1 for free-slip water, "
             "the viscous sigma1 - gamma_s for no-slip castor oil, docs/model.md §10.3), from a "
             "damped-cosine fit of the centre of mass x over 4 s after the first quarter period. "
             "Damping: the fitted decay rate gamma as gamma/omega (water: the physical one is "
             "~1e-5) or as a multiple of the linear theory (castor oil, no-slip). Command: "
             "`python -m solver.decay sweep DIR` then `python -m solver.decay report DIR` "
             "(2 jobs of 1 thread).", ""]
    order = [(t, sc) for sc in SCENES for t in TANKS]
    for (tank, scene), g in sorted(df.groupby(["tank", "scene"]), key=lambda kv: order.index(kv[0])):
        t = TANKS[tank]["tank"]
        lines.append(f"## {tank} tank ({t['length']} x {t['width']} m, H = {TANKS[tank]['fill_height']} m), "
                     f"{scene.replace('_', ' ')} ({SCENES[scene]['boundary']})")
        lines.append("")
        piv = g.pivot_table(index="N", columns="support", values="period_error")
        cols = {f"period error 2h = {s:g} dx [%]": 100 * piv[s] for s in piv.columns}
        dam = g.pivot_table(index="N", columns="support",
                            values="damping_ratio" if scene == "water" else "damping_factor")
        for s in dam.columns:
            cols[(f"gamma/omega 2h = {s:g} dx [%]" if scene == "water"
                  else f"gamma/theory 2h = {s:g} dx")] = (100 if scene == "water" else 1) * dam[s]
        import pandas as pd
        tab = pd.DataFrame(cols)
        tab.insert(0, "N", tab.index)
        lines.append(markdown_table(tab.reset_index(drop=True), floatfmt=3))
        for s in piv.columns:
            f = fits.get(f"{tank}/{scene}/{s:g}")
            if f:
                lines.append(f"- 2h = {s:g} dx: e(N) = {100 * f['e_inf']:+.2f} % + {100 * f['b']:.3g} % "
                             f"N^-{f['p']:.2f} (fit over N = {FIT_RANGE[0]}-{FIT_RANGE[1]}, rms "
                             f"{100 * f['rms']:.2f} %"
                             + ("; the exponent sits at the edge of the fitted range 0.5-4: the "
                                "data do not determine the order, nor e_inf, well" if f.get("p_at_bound") else "")
                             + ")")
        lines.append("")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # the command runs cases: solver.decay_sweep, above this layer
    import runpy
    runpy.run_module("solver.decay_sweep", run_name="__main__", alter_sys=True)

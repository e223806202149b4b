"""The motion, the probes and the force of one run of a motion example, in one figure:

    python examples/motion/plot_probes.py RUN.h5 FIGURE.png

Panels: the tank's displacement (x, y) and acceleration (or its roll, pitch and yaw); every
elevation probe (the height above the still level); every pressure probe; the horizontal force of
the liquid on the tank over m g.
"""
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402


def main(run, figure):
    with h5py.File(run, "r") as f:
        case = yaml.safe_load(f.attrs["case_yaml"])
        ts = {k: f["timeseries"][k][()] for k in f["timeseries"]}
        probes = {k: f["probes"][k][()] for k in f["probes"]} if "probes" in f else {}
    kinds = {p["name"]: p["type"] for p in case["output"].get("probes", [])}
    t = ts["t"]
    mg = case["rho0"] * case["length"] * case["width"] * case["depth"] * 9.81
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    ax = axes[0]
    ax.plot(t, 1e3 * ts["x_tank"], label="x")
    ax.plot(t, 1e3 * ts["y_tank"], label="y")
    ax.set_ylabel("tank displacement [mm]")
    ax2 = ax.twinx()
    angles = [k for k in ("roll", "pitch", "yaw") if k in ts]
    if angles:  # a rotating tank: its attitude
        for k in angles:
            ax2.plot(t, ts[k], lw=0.8, ls="--", label=k)
        ax2.set_ylabel("angle [deg]")
        ax2.legend(loc="upper right", fontsize=8)
    else:
        ax2.plot(t, ts["a_tank"], color="0.6", lw=0.6, label="a_x")
        ax2.set_ylabel("a_x [m/s²]", color="0.4")
    ax.legend(loc="upper left", fontsize=8)
    for name, v in probes.items():
        if kinds.get(name) == "elevation":
            axes[1].plot(t, 1e3 * (v - case["depth"]), lw=0.8, label=name)
        else:
            axes[2].plot(t, v, lw=0.8, label=name)
    axes[1].set_ylabel("elevation above H [mm]")
    axes[2].set_ylabel("pressure [Pa]")
    axes[3].plot(t, ts["F_x"] / mg, lw=0.8, label="F_x / mg")
    axes[3].plot(t, ts["F_y"] / mg, lw=0.8, label="F_y / mg")
    axes[3].set_ylabel("force / (m g)")
    axes[3].set_xlabel("t [s]")
    for a in axes[1:]:
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=8, ncol=2)
    for a in axes:
        a.grid(alpha=0.3)
    fig.suptitle(f"{case['name']}: N = {case['resolution']}, {case['liquid_name']}")
    fig.tight_layout()
    fig.savefig(figure, dpi=110)
    print(f"wrote {figure}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(np.str_(sys.argv[1]), sys.argv[2])

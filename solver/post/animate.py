"""An animation of a run (``sph-slosh animate RUN.h5 -o RUN.gif``): one frame per snapshot.

Each frame draws the free surface reconstructed from the particles (solver.surface, the shaded
height field of the free-surface figures) inside the tank outline, with one colour scale for the
whole run (the largest elevation of any frame), the time in forcing periods and the tank's
displacement (a marker on a scale of ±A beneath the tank, and its value).  GIF through Pillow
(always there with matplotlib); MP4 through ffmpeg where it is installed.
"""
from __future__ import annotations

import os
import shutil

import h5py
import numpy as np

from solver.util.safe_output import atomic_path, check_new_output
from solver.util.textfile import InputError

VIEWS = {"iso": (28, -60), "top": (90, -90), "side": (8, -90)}  # (elevation, azimuth) [deg]
FORMATS = (".gif", ".mp4")


class AnimationError(ValueError):
    """A run or an option that cannot be animated (exit code 2)."""


def read_frames(path, complete_only=False, notes=None):
    """(case dict, [(t [s], positions)], (t, x_tank, y_tank)) of an output file.  A run that is
    not complete is refused with ``complete_only``, else a line about it goes to ``notes``."""
    import yaml

    from solver.runtime.output import incomplete_note
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise AnimationError(f"'{path}': not a readable HDF5 file ({exc})") from None
    with f:
        note = incomplete_note(f, path)
        if note and complete_only:
            raise AnimationError(f"{note}; refused (--complete-only)")
        if note and notes is not None:
            notes.append(note)
        case = yaml.safe_load(f.attrs.get("case_yaml", "")) or {}
        snaps = sorted(((float(g.attrs["t"]), np.asarray(g["position"]))
                        for g in (f["snapshots"].values() if "snapshots" in f else ())),
                       key=lambda s: s[0])
        ts = f["timeseries"] if "timeseries" in f else {}
        motion = tuple(np.asarray(ts[k][()]) if k in ts else np.zeros(0)
                       for k in ("t", "x_tank", "y_tank"))
    if not snaps:
        raise AnimationError(f"'{path}': the run has no snapshots to animate (set "
                             "output.snapshot_every_periods in the case)")
    if "length" not in case:
        raise AnimationError(f"'{path}': no case_yaml attribute (not an sph-slosh output?)")
    return case, snaps, motion


def animate(path, out, fps=4.0, view="iso", dpi=80, overwrite=False, complete_only=False,
            notes=None):
    """Write the animation of output file ``path`` to ``out`` (.gif or .mp4; an existing file only
    with ``overwrite``, atomically); returns (frames, bytes written)."""
    ext = os.path.splitext(out)[1].lower()
    if ext not in FORMATS:
        raise AnimationError(f"-o '{out}': allowed: a file name ending in .gif or .mp4")
    try:
        check_new_output(out, (path,), overwrite, what="-o")
    except InputError as exc:
        raise AnimationError(str(exc)) from None
    if view not in VIEWS:
        raise AnimationError(f"--view: got '{view}'; allowed: {', '.join(VIEWS)}")
    if not fps > 0:
        raise AnimationError(f"--fps: got {fps}; allowed: a number > 0")
    if ext == ".mp4" and shutil.which("ffmpeg") is None:
        raise AnimationError("-o .mp4 needs ffmpeg, which is not installed here; write a .gif")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    from solver.post.plots import _frame, draw_height_surface
    from solver.sph.surface import case_height_field
    case, snaps, (tt, xt, yt) = read_frames(path, complete_only, notes)
    fields = [case_height_field(pos, case) for _, pos in snaps]
    lim = 1e-6
    for _, _, hf in fields:
        if np.isfinite(hf).any():
            lim = max(lim, float(np.nanmax(np.abs(hf - case["depth"]))))
    period = float(case["period"])
    amp = float(case.get("amplitude") or 0.0)
    span_mm = 1e3 * max(amp, float(np.max(np.abs(xt))) if len(xt) else 0.0, 1e-3)

    fig = plt.figure(figsize=(5.6, 4.6))
    ax = fig.add_subplot(projection="3d")
    bar = fig.add_axes([0.22, 0.09, 0.5, 0.025])
    sm = plt.cm.ScalarMappable(cmap="coolwarm", norm=plt.Normalize(-lim, lim))
    fig.colorbar(sm, ax=ax, shrink=0.55, pad=0.08, label=r"$\eta$ = height - H [m]")
    writer = (animation.PillowWriter(fps=fps) if ext == ".gif"
              else animation.FFMpegWriter(fps=fps))
    name = case.get("name", os.path.splitext(os.path.basename(path))[0])
    with atomic_path(out) as tmp, writer.saving(fig, tmp, dpi):
        for (t, pos), field in zip(snaps, fields):
            ax.cla()
            draw_height_surface(ax, pos, case, vmax=lim, field=field)
            _frame(ax, case, labels=False)
            ax.view_init(*VIEWS[view])
            x = float(np.interp(t, tt, xt)) if len(tt) else 0.0
            y = float(np.interp(t, tt, yt)) if len(tt) else 0.0
            ax.set_title(f"{name}   t = {t / period:6.2f} T  ({t:.3f} s)", fontsize=9)
            bar.cla()
            bar.axhline(0.0, color="0.6", lw=1)
            bar.plot([1e3 * x], [0.0], "s", color="k", ms=6)
            bar.set_xlim(-1.05 * span_mm, 1.05 * span_mm)
            bar.set_yticks([])
            bar.tick_params(labelsize=7)
            bar.set_title(f"tank position x = {1e3 * x:+.1f} mm, y = {1e3 * y:+.1f} mm",
                          fontsize=8)
            writer.grab_frame()
    plt.close(fig)
    return len(snaps), os.path.getsize(out)

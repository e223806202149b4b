"""The ``motion`` section of a case: the table file, its interpolation and pivot, validated
against the tank and the run's duration (the laws themselves: :mod:`solver.physics.motion`)."""
from __future__ import annotations

import os

from solver.case.schema import check_mapping
from solver.physics.motion import (COLUMNS, INTERPOLATIONS, ROTATIONS, MotionError, TabulatedMotion,
                                   file_sha256, read_table)


def resolve_motion(section, tank, end_time):
    """The case's ``motion`` section validated: {file (absolute), sha256, columns, interpolation,
    pivot, t_end}; raises MotionError naming the key."""
    if not isinstance(section, dict):
        raise MotionError(f"case key 'motion': {section!r} (allowed: a mapping with file, and "
                          "optional pivot and interpolation)")
    check_mapping("motion", section, ("file", "pivot", "interpolation"))
    if "file" not in section:
        raise MotionError("case key 'motion.file': missing (required: the motion table, a CSV)")
    f = section["file"]
    if not isinstance(f, str) or not f:
        raise MotionError(f"case key 'motion.file': {f!r} (allowed: a path to a CSV file)")
    path = os.path.normpath(f)  # load_raw made it relative to the case file; else the cwd
    interp = section.get("interpolation", "cubic")
    if interp not in INTERPOLATIONS:
        raise MotionError(f"case key 'motion.interpolation': {interp!r} (allowed: "
                          + ", ".join(INTERPOLATIONS) + ")")
    L, W, D = tank
    pivot = section.get("pivot", [0.5 * L, 0.5 * W, 0.0])
    if (not isinstance(pivot, list) or len(pivot) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pivot)):
        raise MotionError(f"case key 'motion.pivot': {pivot!r} (allowed: [x, y, z] in metres, "
                          "tank coordinates)")
    for v, lim, c in zip(pivot, (L, W, D), "xyz"):
        if not 0.0 <= v <= lim:
            raise MotionError(f"case key 'motion.pivot': {c} = {v} (allowed: inside the tank, "
                              f"0 <= {c} <= {lim} m)")
    table = read_table(path)
    for c in ROTATIONS:
        if c in table and table[c][0] != 0.0:
            raise MotionError(f"case key 'motion.file': column '{c}' of '{path}' starts at "
                              f"{table[c][0]:g} deg (allowed: 0 at t = 0: the liquid settles in "
                              "the upright tank)")
    TabulatedMotion(table, interp)  # the combination is valid (rotations need cubic)
    t_end = float(table["t"][-1])
    if end_time > t_end * (1.0 + 1e-12):
        raise MotionError(f"case key 'motion.file': the table ends at t = {t_end:g} s, before the "
                          f"end of the run ({end_time:g} s): extend the table or shorten the run")
    return {"file": path, "sha256": file_sha256(path),
            "columns": [c for c in COLUMNS if c in table and c != "t"],
            "interpolation": interp, "pivot": [float(v) for v in pivot], "t_end": t_end}

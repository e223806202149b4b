"""Raw case mappings built in code (the campaign's, the study's, the free-decay table's, the speed
calibration's), through one builder, and the seed paper's scene that several of them start from.

A raw mapping is what a case file holds (docs/case-file.md); :func:`solver.case.resolve` turns it
into a Case."""
from __future__ import annotations

import copy

from solver.case.resolver import resolve

# The seed paper's tank, depth and forcing (docs/model.md §9.1, §9.3): a square base of 0.5901 m,
# 0.6 m high, filled to 0.2998 m, shaken by 9.2 mm at 0.9059 s after a ramp of 15 periods. Pass
# them to raw_case (which copies them); never change them in place.
PAPER_TANK = {"length": 0.5901, "width": 0.5901, "height": 0.6}
PAPER_FILL_HEIGHT = 0.2998
PAPER_FORCING = {"amplitude": 0.0092, "period": 0.9059, "ramp_periods": 15}

# the keys raw_case writes, in the order of a case file
RAW_KEYS = ("name", "tank", "fill_height", "liquid", "resolution", "forcing", "duration_periods",
            "end_time", "initial_wave", "model", "output", "early_stop")


def raw_case(tank, fill_height, liquid, resolution, **keys):
    """The raw case mapping of a tank, a depth, a liquid and a resolution, with the other case
    keys given (name, forcing, duration_periods or end_time, initial_wave, model, output,
    early_stop), in the order of RAW_KEYS. The tank and the forcing are copied (one level); the
    other values are taken as given."""
    unknown = set(keys) - set(RAW_KEYS)
    if unknown:
        raise TypeError(f"raw_case: unknown case keys {sorted(unknown)}")
    keys.update(tank=dict(tank), fill_height=fill_height, liquid=liquid,
                resolution=int(resolution))
    if "forcing" in keys:
        keys["forcing"] = dict(keys["forcing"])
    return {k: keys[k] for k in RAW_KEYS if k in keys}


def scaled_sound_speed(raw, factor):
    """c0 [m/s] as ``factor`` times the automatic sound speed of the case ``raw`` (its
    model.sound_speed as if it were ``auto``): the campaign variants' and the study's
    sound_speed_factor. ``raw`` is not changed."""
    probe = copy.deepcopy(raw)
    probe.setdefault("model", {})["sound_speed"] = "auto"
    return float(factor) * resolve(probe).c0

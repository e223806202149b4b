"""Harmonic forcing with a phase and a direction."""
import math

import numpy as np
import pytest
from conftest import make_raw

from solver.case import CaseError, resolve
from solver.physics.motion import Forcing
from solver.runtime.simulation import run_case

SQUARE = {"length": 0.4, "width": 0.4, "height": 0.3}


def test_acceleration_is_the_second_derivative_of_the_motion_along_the_direction():
    f = Forcing(0.01, 0.8, ramp_periods=1.0, phase=0.7, direction_deg=30.0)
    e = np.array([math.cos(math.radians(30)), math.sin(math.radians(30)), 0.0])
    for t in (0.05, 0.3, 0.77, 1.9):
        h = 1e-4
        fd = (f.position(t + h) - 2 * f.position(t) + f.position(t - h)) / h ** 2
        a = f.acceleration(t)
        assert np.allclose(a, fd, rtol=1e-5, atol=1e-6 * np.abs(a).max())
        assert np.linalg.norm(np.cross(a, e)) < 1e-12 * np.linalg.norm(a)  # along e
    # the seed paper's motion: phase 0 along x, x = A erf(2t/tau) sin(sigma t)
    g = Forcing(0.01, 0.8, 1.0)
    t = 0.3
    assert g.position(t)[0] == 0.01 * math.erf(2 * t / 0.8) * math.sin(2 * math.pi * t / 0.8)
    assert g.position(t)[1] == 0.0


@pytest.mark.parametrize("key,value", [("direction", "z"), ("direction", [1, 0]),
                                       ("phase", "late")])
def test_bad_phase_or_direction_is_a_clear_error(key, value):
    with pytest.raises(CaseError, match=f"forcing.{key}"):
        resolve(make_raw(forcing={"amplitude": 0.01, key: value}))


def _run(direction):
    raw = make_raw(tank=SQUARE, resolution=4, duration_periods=1.5,
                   forcing={"amplitude": 0.002, "ramp_periods": 0.5, "direction": direction,
                            "transverse_perturbation": 0.0},
                   model={"settling_time": 0, "settling_jitter": 0, "precision": "float64"},
                   output={"sample_every_periods": 0.05})
    return run_case(resolve(raw))["series"]


def test_sway_along_y_is_the_surge_along_x_with_the_axes_swapped_and_45_degrees_excites_both():
    sx, sy, sd = _run("x"), _run("y"), _run(45.0)
    for a, b in (("x_cm", "y_cm"), ("F_x", "F_y"), ("eta_x0", "eta_y0"), ("E_K", "E_K"),
                 ("E_diss", "E_diss")):
        scale = np.abs(sx[a]).max()
        assert np.abs(sx[a] - sy[b]).max() < 1e-6 * scale, (a, b)
    assert np.abs(sx["y_cm"] - sx["y_cm"][0]).max() < 1e-9 * np.abs(sx["x_cm"] - sx["x_cm"][0]).max()
    # at 45 degrees: modes (1,0) and (0,1) equally (by the tank's diagonal symmetry)
    dx, dy = sd["x_cm"] - sd["x_cm"][0], sd["y_cm"] - sd["y_cm"][0]
    assert np.abs(dx - dy).max() < 1e-6 * np.abs(dx).max()
    # and each is the x-surge response times cos 45 (small amplitude: linear; 0.7077 measured)
    ratio = np.abs(dx).max() / np.abs(sx["x_cm"] - sx["x_cm"][0]).max()
    assert abs(ratio * math.sqrt(2) - 1.0) < 0.01, ratio

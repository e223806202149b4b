"""Orbit geometry of the horizontal force: the parallelogram's height, lean and
the sense of rotation from synthetic orbits with known shape; the swirl growth rate."""
import math

import numpy as np
import pytest

from solver.post.orbits import LEAN_CLOCKWISE, orbit_geometry, swirl_growth_rate
from solver.post.swirl import rotation_direction

T = 0.9
A, B = 0.3, 0.2  # longitudinal and transverse force amplitudes (units of m g)


def _orbit(phi_deg, periods=30, samples=40, b=B):
    t = np.arange(0, periods * T, T / samples)
    w = 2 * math.pi / T
    return t, A * np.cos(w * t), b * np.cos(w * t + math.radians(phi_deg))


@pytest.mark.parametrize("phi", [100.0, 120.0, -80.0, -60.0])
def test_height_lean_and_sense_of_an_elliptic_orbit(phi):
    t, fx, fy = _orbit(phi)
    g = orbit_geometry(t, fx, fy, T, window_periods=20)
    # height: the 2 %-98 % quantile range of B cos: 2 B cos(0.02 pi)
    assert g["height"] == pytest.approx(2 * B * math.cos(0.02 * math.pi), rel=2e-3)
    # the sides along the diameter conjugate to F_x: dF_x/dF_y = A cos(phi) / B
    lean = math.degrees(math.atan(A * math.cos(math.radians(phi)) / B))
    assert g["lean_deg"] == pytest.approx(lean, abs=0.05)
    assert g["phase_deg"] == pytest.approx(phi, abs=0.1)
    # the kinematic sense: the signed area has the sign of -sin(phi)
    sense = "clockwise" if math.sin(math.radians(phi)) > 0 else "anticlockwise"
    assert g["sense_area"] == sense == rotation_direction(fx, fy)
    # phi = +-90 deg + delta, delta > 0, is what the convention reads: the lean gives the same sense
    assert LEAN_CLOCKWISE == -1
    assert g["sense_lean"] == sense and g["senses_agree"] is True


@pytest.mark.parametrize("phi", [80.0, -100.0])
def test_an_orbit_outside_the_conventions_quadrant_is_reported_as_disagreeing(phi):
    t, fx, fy = _orbit(phi)
    g = orbit_geometry(t, fx, fy, T)
    assert g["sense_area"] != "none" and g["sense_lean"] != "none"
    assert g["senses_agree"] is False


def test_a_mirrored_orbit_flips_sense_and_lean_but_not_height():
    t, fx, fy = _orbit(105.0)
    g, gm = orbit_geometry(t, fx, fy, T), orbit_geometry(t, fx, -fy, T)
    assert gm["height"] == pytest.approx(g["height"])
    assert gm["lean_deg"] == pytest.approx(-g["lean_deg"])
    assert {g["sense_area"], gm["sense_area"]} == {"clockwise", "anticlockwise"}


def test_a_sheared_parallelogram_path_gives_its_height_and_lean():
    # a path around a parallelogram of height 0.2 whose sides lean by +20 deg (dx/dy = tan 20)
    c = math.tan(math.radians(20.0))
    corners = np.array([[-0.3, -0.1], [0.3, -0.1], [0.3 + 0.2 * c, 0.1], [0.2 * c, 0.1],
                        [-0.3, -0.1]])
    corners[3, 0] = -0.3 + 0.2 * c
    path = np.concatenate([np.linspace(corners[i], corners[i + 1], 100, endpoint=False)
                           for i in range(4)])
    path = np.tile(path, (25, 1))
    t = np.arange(len(path)) * T / 400
    g = orbit_geometry(t, path[:, 0], path[:, 1], T, quantile=0.0)
    assert g["height"] == pytest.approx(0.2, rel=1e-9)
    # the regression line of F_x on F_y of a sheared rectangle traversed uniformly is the shear
    assert g["lean_deg"] == pytest.approx(20.0, abs=0.5)
    assert g["width"] == pytest.approx(0.6, rel=0.02)


def test_a_planar_orbit_has_zero_height_no_lean_and_no_sense():
    t, fx, _ = _orbit(0.0)
    g = orbit_geometry(t, fx, np.zeros_like(fx), T)
    assert g["height"] == 0.0
    assert math.isnan(g["lean_deg"])
    assert g["sense_area"] == g["sense_lean"] == "none" and g["senses_agree"] is None
    # a small transverse noise (below the swirl criterion's 0.3 of the width) stays planar
    rng = np.random.default_rng(3)
    g = orbit_geometry(t, fx, 0.01 * rng.standard_normal(len(t)), T)
    assert math.isnan(g["lean_deg"]) and g["sense_area"] == "none"


def test_a_lean_within_its_noise_gives_no_sense():
    # an upright orbit (cos(phi) = 0: no lean) with a period-to-period jitter of the transverse
    # phase of +-4 degrees, alternating: the lean scatters around zero, within two standard errors
    t = np.arange(0, 30 * T, T / 40)
    jitter = np.radians(4.0) * (-1.0) ** np.floor(t / T + 1e-9)
    w = 2 * math.pi / T
    fx, fy = A * np.cos(w * t), B * np.cos(w * t + math.pi / 2 + jitter)
    g = orbit_geometry(t, fx, fy, T)
    assert g["sense_area"] == "clockwise"
    assert abs(g["lean_deg"]) < 2 * g["lean_se_deg"]
    assert g["sense_lean"] == "none" and g["senses_agree"] is None
    # the same orbit leaning by 15 deg of phase is read
    fy = B * np.cos(w * t + math.radians(105.0) + jitter)
    g = orbit_geometry(t, fx, fy, T)
    assert g["sense_lean"] == "clockwise" and g["senses_agree"] is True


@pytest.mark.parametrize("rate", [0.15, 0.4])
def test_the_swirl_growth_rate_of_an_exponentially_growing_transverse_force(rate):
    t = np.arange(0, 80 * T, T / 40)
    k = t / T
    # logistic growth of amp(F_y) from 1e-4 to 0.25 at `rate` per period, centred on 40 T
    amp = 0.25 / (1.0 + np.exp(-rate * (k - 40.0)))
    fx = A * np.cos(2 * math.pi * k)
    fy = amp * np.sin(2 * math.pi * k)
    got = swirl_growth_rate(t, fx, fy, T)
    # in the 5 %-70 % stretch the logistic's log-slope falls from 0.95 to 0.3 of the rate: the
    # least-squares slope over it lies between, and grows with the rate
    assert 0.5 * rate < got < rate


def test_no_growth_rate_for_a_flow_that_stays_planar():
    t = np.arange(0, 60 * T, T / 40)
    k = t / T
    fx = A * np.cos(2 * math.pi * k)
    fy = 0.01 * np.exp(0.05 * k) / np.exp(3.0) * np.sin(2 * math.pi * k)  # grows, stays small
    assert math.isnan(swirl_growth_rate(t, fx, fy, T))

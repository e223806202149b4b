"""Free-surface reconstruction: the height field of a flat liquid at rest, of a
linear standing wave, its agreement with the wave gauges, and the figures drawn from it."""
import math
import os

import numpy as np
import pytest
from conftest import make_raw

from solver.case import resolve
from solver.post import plots
from solver.sph.diagnostics import gauge_elevation
from solver.sph.initial import hydrostatic_state, lattice
from solver.sph.surface import case_height_field, height_field, lattice_spacings


@pytest.fixture(scope="module")
def case():
    return resolve(make_raw(resolution=8))


def test_a_liquid_at_rest_is_flat_at_its_depth(case):
    pos, _, _, _ = hydrostatic_state(case)
    xs, ys, hf = case_height_field(pos, case)
    assert hf.shape == (case.nx, case.ny)
    assert np.allclose(hf, case.depth, atol=1e-12)
    # a settled state is not a lattice: positions jittered by 0.1 spacing stay flat within 0.2 dz
    rng = np.random.default_rng(1)
    jittered = pos + 0.1 * case.dz * rng.uniform(-1, 1, pos.shape)
    _, _, hf = case_height_field(jittered, case)
    assert np.nanmax(np.abs(hf - case.depth)) <= 0.2 * case.dz


def test_a_linear_standing_wave_is_reconstructed_within_its_stated_resolution(case):
    # the lattice filled up to eta = H + a cos(pi x / L) (mode (1,0)): each column's top particle
    # is less than dz below the surface, and the window of one spacing adds at most |slope| dx
    a = 0.25 * case.depth
    pos, _ = lattice(case)
    full = np.concatenate([pos, pos + [0, 0, case.depth]])  # room for the crest
    eta = lambda x: case.depth + a * np.cos(math.pi * x / case.length)  # noqa: E731
    wet = full[full[:, 2] < eta(full[:, 0])]
    xs, ys, hf = case_height_field(wet, case)
    exact = eta(xs)[:, None] * np.ones(len(ys))
    slope = a * math.pi / case.length
    bound = 0.5 * case.dz + slope * case.dx_h
    err = hf - exact
    assert np.max(np.abs(err)) <= bound
    assert abs(np.mean(err)) <= 0.25 * case.dz + slope * case.dx_h
    # the error is the lattice's quantisation (uniform over a spacing: rms dz / sqrt 12), and the
    # wave's amplitude (projection on the mode) comes back within 0.15 dz
    assert np.sqrt(np.mean(err ** 2)) <= 0.3 * case.dz
    c = np.cos(math.pi * xs / case.length)
    a_rec = np.sum((hf.mean(axis=1) - case.depth) * c) / np.sum(c * c)
    assert a_rec == pytest.approx(a, abs=0.15 * case.dz)


def test_the_height_field_at_a_node_is_the_gauge_reading_there(case):
    pos, _, _, _ = hydrostatic_state(case)
    rng = np.random.default_rng(2)
    pos = pos + 0.3 * case.dz * rng.uniform(-1, 1, pos.shape)
    xs, ys, hf = case_height_field(pos, case)
    for i, j in ((0, 0), (3, 5), (case.nx - 1, case.ny // 2)):
        assert hf[i, j] == pytest.approx(gauge_elevation(pos, case, xs[i], ys[j]), abs=1e-12)


def test_a_dry_column_is_nan_and_the_case_dict_gives_the_same_spacings(case):
    pos, _, _, _ = hydrostatic_state(case)
    dry = pos[pos[:, 0] > 0.5 * case.length]
    xs, ys, hf = case_height_field(dry, case)
    assert np.all(np.isnan(hf[xs < 0.5 * case.length - 1.01 * case.dx_h]))
    assert np.all(np.isfinite(hf[xs > 0.5 * case.length + 1.01 * case.dx_h]))
    import yaml
    as_dict = yaml.safe_load(case.to_yaml())
    assert lattice_spacings(as_dict) == pytest.approx(lattice_spacings(case))
    assert np.array_equal(height_field(dry, case.length, case.width, *lattice_spacings(as_dict)),
                          hf, equal_nan=True)


def test_the_surface_figures_are_drawn_in_both_styles_and_as_panels(case, tmp_path):
    import yaml
    c = yaml.safe_load(case.to_yaml())
    pos, vel, _, _ = hydrostatic_state(case)
    for style in plots.SURFACE_STYLES:
        out = tmp_path / f"{style}.png"
        plots.free_surface_view(pos, vel, 1.0, c, out, style=style)
        assert os.path.getsize(out) > 5_000
    with pytest.raises(ValueError, match="style"):
        plots.free_surface_view(pos, vel, 1.0, c, tmp_path / "x.png", style="mesh")
    panels = {(1.0, "water"): (pos, c, "water"), (2.0, "water"): None}
    out = tmp_path / "panels.png"
    plots.free_surface_panels(panels, [1.0, 2.0], ["water", "glycerin"], out)
    assert os.path.getsize(out) > 5_000

"""The resolved case: every input with its default, every derived number and every decision.

A :class:`Case` is complete when it is constructed (:func:`solver.case.resolver` builds it); it
holds no field that is filled in later."""
from __future__ import annotations

import math
from dataclasses import dataclass

import yaml

from solver.case.schema import REALIZATION_STEP
from solver.physics.linear import reynolds


def is_disturbed(amplitude, initial_wave, motion):
    """Whether the liquid moves: harmonic forcing, a motion table, or an initial wave of nonzero
    amplitude. The one test behind ``Case.moving``, the shifting rule, the run-up estimate and
    the cost model's slosh factor."""
    return (amplitude > 0 or motion is not None
            or bool(initial_wave and initial_wave["amplitude"] > 0))


@dataclass(frozen=True)
class Case:
    """A fully resolved case (see the module docstring). The fields keep the order of the
    ``case_yaml`` attribute of the output files."""

    name: str
    length: float
    width: float
    height: float
    depth: float
    liquid_name: str
    rho0: float
    nu: float
    amplitude: float
    period: float
    ramp_periods: float
    transverse_perturbation: float
    perturbation_periods: float
    resolution: int
    end_time: float
    initial_wave: dict | None
    model: dict
    output: dict
    # derived: the lattice (solver/sph/discretisation.py)
    nx: int
    ny: int
    nz: int
    dx_h: float
    dy_h: float
    dz: float
    dx: float
    h: float
    # the auto decisions (solver/case/decisions.py), each with its reason in `decisions`
    c0: float
    u_max: float
    boundary: str
    shifting: bool
    nu_delta_cap: float
    turbulence: str
    # the linear theory's mode (1,0)
    sigma1: float
    T1: float
    # the expected numerical natural frequency of mode (1,0) from the measured period-error law
    # (solver/case/support_law.py; nan for a support outside the table) and sigma_forcing / it
    sigma1_numerical: float
    period_error_expected: float
    decisions: dict
    realization: int
    # harmonic forcing: phase [rad] and direction [deg from x] of the tank motion
    forcing_phase: float
    forcing_direction: float
    # a tabulated rigid motion (solver/physics/motion.py) instead of the harmonic forcing:
    # {file, sha256, columns, interpolation, pivot, t_end}, or None
    motion: dict | None
    # a refined start (solver/runtime/refine.py): {run (absolute path), time [s]}, or None
    start_from: dict | None = None
    # the early stop of the measuring window (solver/runtime/window_stop.py): the rule's
    # parameters, or None (the run goes to its end time)
    early_stop: dict | None = None

    @property
    def moving(self):
        """Whether the tank moves or the liquid starts disturbed (:func:`is_disturbed`)."""
        return is_disturbed(self.amplitude, self.initial_wave, self.motion)

    @property
    def transverse_seed(self):
        """The transverse perturbation of this realization: eps (1 + REALIZATION_STEP k)."""
        return self.transverse_perturbation * (1.0 + REALIZATION_STEP * self.realization)

    @property
    def n_fluid(self):
        return self.nx * self.ny * self.nz

    @property
    def mass(self):
        return self.rho0 * self.length * self.width * self.depth

    @property
    def reynolds(self):
        """Re = sqrt(g H) H / nu, the seed paper's stated definition (docs/model.md §9.4)."""
        return reynolds(self.depth, self.nu)

    @property
    def stokes_layer(self):
        """Stokes-layer thickness sqrt(2 nu / sigma1) [m] of the first sloshing mode."""
        return math.sqrt(2.0 * self.nu / self.sigma1)

    @property
    def sigma_ratio(self):
        """sigma / sigma1: forcing frequency over the linear theory's first natural frequency."""
        return self.T1 / self.period

    @property
    def sigma_ratio_numerical(self):
        """sigma / sigma1_numerical: the forcing frequency over the expected natural frequency of
        the discretised tank (nan where the period-error law has no entry)."""
        return 2 * math.pi / self.period / self.sigma1_numerical

    def to_dict(self):
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["sigma_ratio"] = self.sigma_ratio
        d["sigma_ratio_numerical"] = self.sigma_ratio_numerical
        d["n_fluid"] = self.n_fluid
        d["reynolds"] = self.reynolds
        d["mass"] = self.mass
        return d

    def to_yaml(self):
        return yaml.safe_dump(self.to_dict(), sort_keys=False)

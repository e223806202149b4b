"""What every backend shares: the names, the refusal, the constants a backend takes from the
case's ``Discretisation``, and the sequence of one RK stage, written once.

A backend (``CpuBackend``, ``CudaBackend``) owns the particle rows of a stage, the ghosts, the
two neighbour lists and the RK4 buffers, and fills in the steps of :meth:`StageBackend.rates`
(memory and launches only): ``_stage_state``, ``_displacements``, ``_body``, ``_rebuild``,
``_load``, ``_build_list``, ``_compact_list``, ``_loop_a``, ``_ghost_lambda``,
``_mark_vicinity``, ``_shifting``, ``_finish_rows``, ``_loop_b`` and ``_sums``."""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from solver.sph.kernels import wendland_w
from solver.physics.constants import G
from solver.sph.records import Closures, ShiftRule, SumConstants, loop_constants

BACKENDS = ("cpu", "cuda")
# the records of one kind of stage (StageBackend.stage_records)
StageRecords = namedtuple("StageRecords", ("closures", "shift_rule", "sums"))


class BackendUnavailable(ValueError):
    """The backend cannot run here (exit code 2 with what is missing)."""


class StageBackend:
    """The stage sequence and the constants of a backend (see the module docstring)."""

    name = "?"

    def __init__(self, disc):
        self.disc = disc
        self.h, self.two_h = disc.h, disc.two_h
        self.skin, self.inner_skin = disc.skin, disc.inner_skin
        self.c0, self.rho0 = disc.c0, disc.rho0
        self.nu_delta_cap = disc.nu_delta_cap
        self.w_dx = wendland_w(disc.dx, disc.h)
        # model.precision: the pair loops run on float64 rows or on a float32 copy of them
        self.single = disc.single
        ftype = disc.ftype
        self.bounds = np.array(disc.bounds)
        self.x_off = 0.5 * self.bounds  # the tank centre: the float32 rows' origin
        self.sum_bounds = self.bounds
        # the walls in the coordinates of the loops' rows
        lo, hi = ((-self.x_off, self.x_off) if self.single else (np.zeros(3), self.bounds))
        self.kc = loop_constants(self.h, ftype, disc.les_wall_len2, lo, hi)
        self.w_dx_c = ftype(self.w_dx)
        self.rho_off = ftype(self.rho0 if self.single else 0.0)
        self.n_rebuilds = 0
        self.n_inner_rebuilds = 0
        self._stage_records = {}

    def stage_records(self, stage):
        """The StageRecords of a StageModel (the run's or the settling phase's), built once per
        stage kind: loop A's records.Closures, the records.ShiftRule and the stage sums'
        records.SumConstants, which read the tank's (L, W, D) from ``self.sum_bounds`` (the
        host array, or the cuda backend's device copy)."""
        rec = self._stage_records.get(stage.name)
        if rec is None:
            disc = self.disc
            wall_band = self.two_h  # the wall-dissipation band: particles within 2h of a wall
            rec = StageRecords(
                Closures(self.w_dx_c, stage.les_coef, stage.delta_coef, stage.delta_const,
                         self.nu_delta_cap, stage.shift_coef),
                ShiftRule(stage.u_cap, disc.vicinity, disc.lambda_normal, disc.shifting),
                SumConstants(G, self.c0, self.rho0, stage.mu, self.two_h, self.sum_bounds,
                             wall_band))
            self._stage_records[stage.name] = rec
        return rec

    def rates(self, particles, body, a_tank, stage, full=True, rotation=None):
        """One RK stage of the ``stage`` model (Discretisation.run or .settling) of the fluid
        ``particles`` (records.Particles: pos, vel, rho, mass; host arrays) with the body
        force ``body`` = g - a_tank: fills the backend's acc, drho and shift; returns the stage
        sums as a host array (with ``full=False`` only the powers and the finiteness flag:
        diagnostics.stage_sums). ``rotation`` = (omega, alpha, pivot) of a rotating tank.

        Two lists: the Verlet list (2h + skin, cell-list build, with the ghost set) and the
        inner list the pair loops use (2h + inner skin, compacted from the Verlet list); when
        each is due: Discretisation.list_refresh."""
        pos, vel, rho, mass = self._stage_state(*particles, rotation)
        stale, d_outer, d_inner = self._displacements(pos)
        rebuild, inner = self.disc.list_refresh(stale, d_outer, d_inner)
        body_rows = self._body(body)
        if rebuild:
            self._rebuild(pos)
        self._load(pos, vel, rho, mass, body_rows, stage, rotation)
        if rebuild:
            self._build_list()
        if inner:
            self._compact_list(pos)
        self._loop_a(stage)
        self._ghost_lambda()
        if self.disc.vicinity and self.disc.shifting:
            self._mark_vicinity()
        self._shifting(stage)
        self._finish_rows(body_rows)
        self._loop_b(stage, body_rows)
        return self._sums(pos, vel, rho, mass, body_rows, a_tank, stage, full, rotation)

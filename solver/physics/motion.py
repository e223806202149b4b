"""The tank motion laws: the harmonic forcing of the seed paper (:class:`Forcing`) and a tabulated
rigid motion (:class:`TabulatedMotion`, case-file section ``motion``).

A CSV table with a header row: ``t`` [s] and any of ``x``, ``y``, ``z`` [m] (the displacement of
the tank's origin) and ``roll``, ``pitch``, ``yaw`` [deg]. The table is interpolated

* ``cubic``: the not-a-knot cubic spline through the rows of each column (C2: the velocity and
  the acceleration the tank frame needs are its first and second derivatives; the acceleration
  is continuous and piecewise linear; the ends follow the data, as a polynomial of degree three
  over the first and the last two intervals);
* ``linear``: straight lines between the rows. The velocity then jumps at every row and the
  acceleration is a train of impulses: the solver lands a step on every row and changes the
  liquid's velocity relative to the tank by minus the jump of the tank's velocity there (the
  liquid cannot follow an instantaneous change of the tank's velocity), with the work of that
  impulse, -dV . sum m (u- + u+)/2, added to W_NF (it is exactly the change of the kinetic
  energy it causes).

Rotations (``roll``, ``pitch``, ``yaw``, applied in that order about the pivot) are solved in the
tank frame with the Euler, centrifugal and Coriolis terms and the gravity turned into the tank's
axes (docs/model.md, "Tank motion"); they need ``cubic`` and zero angles at t = 0.
"""
from __future__ import annotations

import csv
import hashlib
import io
import math

import numpy as np

from solver.physics.constants import G
from solver.util.textfile import InputError, read_text_file

COLUMNS = ("t", "x", "y", "z", "roll", "pitch", "yaw")
TRANSLATIONS = ("x", "y", "z")
ROTATIONS = ("roll", "pitch", "yaw")
INTERPOLATIONS = ("cubic", "linear")


class MotionError(InputError):
    """An invalid motion table (the message names the key and what is allowed)."""


# A motion table's bounds: rows and bytes (a 1 kHz record of 15 minutes has 900,000 rows; every
# row becomes a sample of the spline, 5 values of 8 bytes per column; the check counts the lines
# of the file before it is parsed, so a huge table is refused in a second, not after minutes)
TABLE_ROWS_MAX = 1_000_000
TABLE_BYTES_MAX = 128 * 2**20


def table_rows(path):
    """Lines of a motion table (a cheap upper bound of its rows; 0 when it cannot be read)."""
    try:
        n = 0
        with open(path, "rb") as fh:
            while chunk := fh.read(1 << 20):
                n += chunk.count(b"\n")
        return n
    except OSError:
        return 0


def table_bytes(rows, columns=7):
    """Memory [bytes] a motion table of ``rows`` takes in a run (the table, its spline, the copy
    the output file keeps)."""
    return int(rows) * int(columns) * 8 * 7


def read_table(path, key="motion.file"):
    """{column: float64 array} of a motion CSV; raises MotionError naming ``key`` and the fault
    (missing file, no header, unknown or missing column, a value that is not a number, fewer
    than two rows, t not starting at 0 or not increasing, more than TABLE_ROWS_MAX rows)."""
    import os
    try:
        size = os.path.getsize(path) if os.path.isfile(path) else 0
    except OSError:
        size = 0
    if size > TABLE_BYTES_MAX:
        raise MotionError(f"case key '{key}': '{path}' is {size / 2**20:.0f} MiB (allowed: up to "
                          f"{TABLE_BYTES_MAX / 2**20:.0f} MiB and {TABLE_ROWS_MAX:,} rows; "
                          "resample the record)")
    if size and table_rows(path) > TABLE_ROWS_MAX + 1:
        raise MotionError(f"case key '{key}': '{path}' has more than {TABLE_ROWS_MAX:,} rows "
                          f"({table_rows(path):,} lines; allowed: up to {TABLE_ROWS_MAX:,}; "
                          "resample the record)")
    text = read_text_file(path, f"case key '{key}': motion table", MotionError)
    rows = (r for r in csv.reader(io.StringIO(text, newline="")) if r and any(c.strip() for c in r)
            and not r[0].lstrip().startswith("#"))
    first = next(rows, None)
    if first is None:
        raise MotionError(f"case key '{key}': '{path}' is empty (allowed: a header row t, x, y, "
                          "z, roll, pitch, yaw (any of them but t) and rows of numbers)")
    header = [c.strip() for c in first]
    for c in header:
        if c not in COLUMNS:
            raise MotionError(f"case key '{key}': unknown column '{c}' in '{path}' (allowed: "
                              + ", ".join(COLUMNS) + ")")
    if len(set(header)) != len(header):
        raise MotionError(f"case key '{key}': a column appears twice in '{path}'")
    if "t" not in header:
        raise MotionError(f"case key '{key}': column 't' missing in '{path}' (required: the time "
                          "in seconds)")
    if len(header) < 2:
        raise MotionError(f"case key '{key}': '{path}' has no motion column (allowed: any of x, "
                          "y, z, roll, pitch, yaw beside t)")
    from array import array
    cols = [array("d") for _ in header]  # 8 bytes a value, not a Python list of lists
    for n, r in enumerate(rows, start=2):
        if len(r) != len(header):
            raise MotionError(f"case key '{key}': line {n} of '{path}' has {len(r)} values, the "
                              f"header {len(header)}")
        try:
            vals = [float(v) for v in r]
        except ValueError:
            raise MotionError(f"case key '{key}': line {n} of '{path}': not a number "
                              f"({', '.join(r)[:120]})") from None
        if not all(math.isfinite(v) for v in vals):
            raise MotionError(f"case key '{key}': line {n} of '{path}': a value is not finite")
        for c, v in zip(cols, vals):
            c.append(v)
    del text
    data = cols[0]
    if len(data) < 2:
        raise MotionError(f"case key '{key}': '{path}' needs at least two rows of numbers")
    table = {c: np.frombuffer(col, dtype=np.float64).copy() for c, col in zip(header, cols)}
    t = table["t"]
    if t[0] != 0.0:
        raise MotionError(f"case key '{key}': the table must start at t = 0 (it starts at "
                          f"t = {t[0]:g} s)")
    bad = np.nonzero(np.diff(t) <= 0.0)[0]
    if len(bad):
        i = int(bad[0])
        raise MotionError(f"case key '{key}': t must increase from row to row (t = {t[i]:g} s is "
                          f"followed by t = {t[i + 1]:g} s, data row {i + 2})")
    return table


def file_sha256(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def spline_moments(t, y):
    """Second derivatives M_i at the knots of the not-a-knot cubic spline through (t_i, y_i):
    the third derivative is continuous at the second and the last-but-one knot (the first two
    and the last two intervals are one cubic each), so the ends follow the data (a natural
    spline would force zero acceleration there). Rows i = 1 .. n-2 of
    h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (s_i - s_{i-1}) (s_i the slopes),
    with M_0 and M_{n-1} eliminated by the end conditions, stay tridiagonal (Thomas algorithm).
    Two rows: a straight line (M = 0); three: the parabola through them."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = len(t)
    if n < 3:
        return np.zeros(n)
    h = np.diff(t)
    s = np.diff(y) / h
    if n == 3:
        return np.full(3, 2.0 * (s[1] - s[0]) / (h[0] + h[1]))
    a = h[:-1].copy()  # sub-diagonal of rows 1 .. n-2 (a[0] unused)
    b = 2.0 * (h[:-1] + h[1:])
    c = h[1:].copy()  # super-diagonal (c[-1] unused)
    d = 6.0 * (s[1:] - s[:-1])
    # not-a-knot at t_1: M_0 = ((h0 + h1) M_1 - h0 M_2) / h1
    h0, h1 = h[0], h[1]
    b[0] += h0 * (h0 + h1) / h1
    c[0] -= h0 * h0 / h1
    # at t_{n-2}: M_{n-1} = ((hl + hp) M_{n-2} - hl M_{n-3}) / hp, hp = h[-2], hl = h[-1]
    hp, hl = h[-2], h[-1]
    b[-1] += hl * (hl + hp) / hp
    a[-1] -= hl * hl / hp
    m_in = len(b)
    for i in range(1, m_in):  # forward elimination
        w = a[i] / b[i - 1]
        b[i] -= w * c[i - 1]
        d[i] -= w * d[i - 1]
    x = np.zeros(m_in)
    x[-1] = d[-1] / b[-1]
    for i in range(m_in - 2, -1, -1):
        x[i] = (d[i] - c[i] * x[i + 1]) / b[i]
    m = np.empty(n)
    m[1:-1] = x
    m[0] = ((h0 + h1) * x[0] - h0 * x[1]) / h1 if m_in > 1 else x[0]
    m[-1] = ((hl + hp) * x[-1] - hl * x[-2]) / hp if m_in > 1 else x[-1]
    return m


def rotation_matrix(roll, pitch, yaw):
    """R = Rz(yaw) Ry(pitch) Rx(roll) [rad]: tank axes -> lab axes (roll applied first)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def body_rates(ang, rate, acc):
    """(omega, alpha): the tank's angular velocity and acceleration in its own axes from the
    angles (roll phi, pitch theta, yaw psi) [rad], their rates and second derivatives, for
    R = Rz(psi) Ry(theta) Rx(phi): omega = (phi' - psi' sin th, th' cos phi + psi' cos th sin phi,
    -th' sin phi + psi' cos th cos phi), alpha = d omega / dt."""
    ph, th, _ = ang
    dph, dth, dps = rate
    aph, ath, aps = acc
    sph, cph, sth, cth = math.sin(ph), math.cos(ph), math.sin(th), math.cos(th)
    omega = np.array([dph - dps * sth,
                      dth * cph + dps * cth * sph,
                      -dth * sph + dps * cth * cph])
    alpha = np.array([aph - aps * sth - dps * dth * cth,
                      ath * cph - dth * dph * sph + aps * cth * sph + dps * dph * cth * cph
                      - dps * dth * sth * sph,
                      -ath * sph - dth * dph * cph + aps * cth * cph - dps * dph * cth * sph
                      - dps * dth * sth * cph])
    return omega, alpha


class TabulatedMotion:
    """The tank's motion from a motion table: ``position``, ``velocity`` and ``acceleration`` of
    its translation (3-vectors, lab axes) at any t inside the table, with the interface of
    integrate.Forcing, and, for a table with rotations, ``frame(t)``: the rotation and the
    non-inertial terms in the tank's axes. ``nodes``: the rows' times (where a linear table's
    velocity jumps)."""

    def __init__(self, table, interpolation="cubic", pivot=(0.0, 0.0, 0.0)):
        if interpolation not in INTERPOLATIONS:
            raise MotionError(f"case key 'motion.interpolation': {interpolation!r} (allowed: "
                              + ", ".join(INTERPOLATIONS) + ")")
        self.t = np.asarray(table["t"], dtype=float)
        self.interpolation = interpolation
        self.pivot = np.asarray(pivot, dtype=float)
        self.cols = [np.asarray(table[c], dtype=float) if c in table else None
                     for c in TRANSLATIONS]
        self.angles = [np.radians(np.asarray(table[c], dtype=float)) if c in table else None
                       for c in ROTATIONS]
        self.rotating = any(a is not None and np.any(a != 0.0) for a in self.angles)
        if self.rotating and interpolation != "cubic":
            raise MotionError("case key 'motion.interpolation': 'linear' with rotations (allowed: "
                              "cubic: a linear table's jumps of the angular velocity are not "
                              "implemented)")
        cubic = interpolation == "cubic"
        self.moments = [spline_moments(self.t, y) if y is not None and cubic else None
                        for y in self.cols]
        self.angle_moments = [spline_moments(self.t, y) if y is not None and cubic else None
                              for y in self.angles]
        self.t_end = float(self.t[-1])
        self.nodes = self.t[1:-1] if interpolation == "linear" else np.zeros(0)

    def _interval(self, t):
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        return min(max(i, 0), len(self.t) - 2)

    def _eval(self, t, order, side="right", cols=None, moments=None):
        """Derivative ``order`` (0, 1, 2) of every column of ``cols`` (the translations by
        default) at t; for a linear table the velocity at a row is that of the interval after it
        (``side='right'``) or before it."""
        cols = self.cols if cols is None else cols
        moments = self.moments if moments is None else moments
        out = np.zeros(3)
        t = min(max(t, 0.0), self.t_end)
        i = self._interval(t)
        if side == "left" and i > 0 and t == self.t[i]:
            i -= 1
        t0, t1 = self.t[i], self.t[i + 1]
        h = t1 - t0
        for k, y in enumerate(cols):
            if y is None:
                continue
            y0, y1 = y[i], y[i + 1]
            if self.interpolation == "linear":
                out[k] = (y0 + (y1 - y0) * (t - t0) / h if order == 0 else
                          (y1 - y0) / h if order == 1 else 0.0)
                continue
            m0, m1 = moments[k][i], moments[k][i + 1]
            a, b = (t1 - t) / h, (t - t0) / h
            if order == 0:
                out[k] = (a * y0 + b * y1 + ((a ** 3 - a) * m0 + (b ** 3 - b) * m1) * h * h / 6.0)
            elif order == 1:
                out[k] = ((y1 - y0) / h + (-(3 * a * a - 1) * m0 + (3 * b * b - 1) * m1) * h / 6.0)
            else:
                out[k] = a * m0 + b * m1
        return out

    def position(self, t):
        return self._eval(t, 0)

    def velocity(self, t, side="right"):
        return self._eval(t, 1, side)

    def acceleration(self, t):
        """The translation's acceleration [m/s^2], lab axes (zero for a linear table between its
        rows: its velocity jumps are the impulses of ``velocity_jump``)."""
        return self._eval(t, 2)

    def angles_at(self, t, order=0):
        """(roll, pitch, yaw) [rad] at t, or their derivative of ``order``."""
        return self._eval(t, order, cols=self.angles, moments=self.angle_moments)

    def frame(self, t, g=G):
        """The tank frame at t: R (tank -> lab axes), omega and alpha (tank axes), the gravity
        g_b = R^T (0, 0, -g) and the pivot's acceleration a_b = R^T X'' in tank axes."""
        ang = self.angles_at(t)
        R = rotation_matrix(*ang)
        omega, alpha = body_rates(ang, self.angles_at(t, 1), self.angles_at(t, 2))
        return {"R": R, "omega": omega, "alpha": alpha,
                "g_b": R.T @ np.array([0.0, 0.0, -g]), "a_b": R.T @ self.acceleration(t)}

    def velocity_jump(self, t):
        """V(t+) - V(t-) of a linear table at the interior row nearest to t (the loop lands on
        it to round-off); zero for a cubic table."""
        out = np.zeros(3)
        if self.interpolation != "linear" or len(self.t) < 3:
            return out
        k = int(np.clip(np.rint(np.interp(t, self.t, np.arange(len(self.t)))), 1, len(self.t) - 2))
        for c, y in enumerate(self.cols):
            if y is not None:
                out[c] = ((y[k + 1] - y[k]) / (self.t[k + 1] - self.t[k])
                          - (y[k] - y[k - 1]) / (self.t[k] - self.t[k - 1]))
        return out

    def next_node(self, t, eps):
        """The first row time after t + eps where the velocity jumps (inf: none)."""
        if not len(self.nodes):
            return math.inf
        i = int(np.searchsorted(self.nodes, t + eps, side="right"))
        return float(self.nodes[i]) if i < len(self.nodes) else math.inf


class Forcing:
    """Tank motion X(t) = A erf(2t/tau) sin(sigma t + phase) e along the horizontal direction
    e = (cos theta, sin theta, 0) (seed paper eq. 8 for phase 0, theta 0), exact derivatives.

    A symmetry-breaking transverse motion eps A sin(sigma t) along e_perp = (-sin theta, cos theta,
    0) for t < perturbation time (docs/model.md §6.3) can be added.
    """

    def __init__(self, amplitude, period, ramp_periods=0.0, eps=0.0, eps_periods=0.0, phase=0.0,
                 direction_deg=0.0):
        self.A = amplitude
        self.sigma = 2.0 * math.pi / period
        self.tau = ramp_periods * period
        self.eps = eps if amplitude > 0 else 0.0
        self.t_eps = eps_periods * period
        self.phase = phase
        self.along_x = direction_deg == 0.0  # the seed paper's case: the original expressions
        th = math.radians(direction_deg)
        self.e = (math.cos(th), math.sin(th))

    def ramp(self, t):
        """A(t), dA/dt, d2A/dt2."""
        if self.tau <= 0.0:
            return self.A, 0.0, 0.0
        a = self.A * math.erf(2.0 * t / self.tau)
        da = self.A * 4.0 / (math.sqrt(math.pi) * self.tau) * math.exp(-(2.0 * t / self.tau) ** 2)
        dda = -da * 8.0 * t / self.tau ** 2
        return a, da, dda

    def _place(self, along, across):
        """(x, y, 0) of a motion ``along`` the forcing direction and ``across`` it."""
        if self.along_x:
            return np.array([along, across, 0.0])
        c, s = self.e
        return np.array([c * along - s * across, s * along + c * across, 0.0])

    def position(self, t):
        a, _, _ = self.ramp(t)
        y = self.eps * self.A * math.sin(self.sigma * t) if t < self.t_eps else 0.0
        return self._place(a * math.sin(self.sigma * t + self.phase), y)

    def acceleration(self, t):
        """Tank acceleration a_tank(t) = X''(t) [m/s^2]; the fluid feels f_NF = -a_tank."""
        if self.A == 0.0:
            return np.zeros(3)
        a, da, dda = self.ramp(t)
        arg = self.sigma * t + self.phase
        s, c = math.sin(arg), math.cos(arg)
        ax = dda * s + 2.0 * da * self.sigma * c - a * self.sigma ** 2 * s
        st = math.sin(self.sigma * t)
        ay = -self.eps * self.A * self.sigma ** 2 * st if t < self.t_eps else 0.0
        return self._place(ax, ay)



def motion_of(case):
    """The motion law of a resolved case: the harmonic :class:`Forcing`, or the
    :class:`TabulatedMotion` of its ``motion`` section (the file is read again and must still
    have the content it had when the case was resolved)."""
    m = case.motion
    if m is None:
        return Forcing(case.amplitude, case.period, case.ramp_periods, case.transverse_seed,
                       case.perturbation_periods, case.forcing_phase, case.forcing_direction)
    if file_sha256(m["file"]) != m["sha256"]:
        raise MotionError(f"case key 'motion.file': '{m['file']}' changed since the case was "
                          "resolved")
    return TabulatedMotion(read_table(m["file"]), m["interpolation"], m["pivot"])

"""HDF5 output (docs/output.md) and the XDMF sidecar for ParaView.

Layout: root attributes (status, case_yaml, solver_version, n_fluid, dx, h, c0, mass, steps,
wall_seconds, ...), ``/timeseries/<name>`` (1-D float64, one sample per output interval, appended
as the run goes) and ``/snapshots/<NNNNN>`` groups (attribute t; position, velocity, pressure,
density).
"""
from __future__ import annotations

import os

import h5py
import numpy as np

from solver.runtime.storage import (SERIES_CHUNK, OutputError, arrays_bytes, ensure_room,
                                    series_bytes)
from solver.util.version import __version__

SNAPSHOT_FIELDS = ("position", "velocity", "pressure", "density")


class OutputFile:
    """Incremental writer: the file is valid HDF5 with a ``status`` attribute at all times.

    ``path`` is the file written while the run goes (the CLI passes ``OUT.h5.partial`` and renames
    it to ``OUT.h5`` when the run has ended).
    """

    def __init__(self, path, case, attrs):
        self.path = path
        self.broken = None  # the reason of a failed write: nothing more is written then
        self.refused = None  # the reason of a write refused before it started (the file is whole)
        ensure_room(path, 0)
        self.f = h5py.File(path, "w")
        self.f.attrs["status"] = "running"
        self.f.attrs["case_yaml"] = case.to_yaml()
        self.f.attrs["solver_version"] = __version__
        for k, v in attrs.items():
            self.f.attrs[k] = v
        self.ts = self.f.create_group("timeseries")
        self.snaps = self.f.create_group("snapshots")
        if getattr(case, "motion", None) is not None:  # the table the run followed, as read
            from solver.physics.motion import read_table
            g = self.f.create_group("motion")
            for k, v in read_table(case.motion["file"]).items():
                g.create_dataset(k, data=v)
            g.attrs["file"] = case.motion["file"]
            g.attrs["sha256"] = case.motion["sha256"]
            g.attrs["interpolation"] = case.motion["interpolation"]
        self.buffer = {}
        self.n_snap = 0

    @classmethod
    def reopen(cls, path, n_samples, n_snapshots, series=None):
        """Reopen a partial file to resume: keep the first ``n_samples`` samples and
        ``n_snapshots`` snapshots (those written before the checkpoint), drop the rest.

        Samples the file lacks (a flush that failed) are filled from ``series``, the checkpoint's
        copy; a snapshot it lacks, or holds incomplete, cannot be recovered: ``self.missing`` lists
        the indices.  Raises OSError when the file cannot be used at all (then it is rebuilt)."""
        self = cls.__new__(cls)
        self.path = path
        self.broken = None
        self.refused = None
        ensure_room(path, 0)
        self.f = h5py.File(path, "r+")
        try:
            self._reopen(path, n_samples, n_snapshots, series)
        except BaseException:
            self.f.close()
            raise
        return self

    def _reopen(self, path, n_samples, n_snapshots, series):
        self.f.attrs["status"] = "running"
        self.ts = self.f["timeseries"]
        self.snaps = self.f["snapshots"]
        groups = [(self.ts, "")] + ([(self.f["probes"], PROBE_PREFIX)] if "probes" in self.f else [])
        for grp, prefix in groups:
            for k in grp:
                n = grp[k].shape[0]
                if n < n_samples:
                    src = (series or {}).get(prefix + k)
                    if src is None or len(src) < n_samples:
                        raise OSError(f"{path}: time series '{k}' holds fewer samples than the "
                                      "checkpoint")
                    grp[k].resize((n_samples,))
                    grp[k][n:] = np.asarray(src[n:n_samples], dtype=np.float64)
                grp[k].resize((n_samples,))
        for key, src in (series or {}).items():  # series never flushed to the file
            if n_samples and self._dataset_of(key) is None:
                if len(src) < n_samples:
                    raise OSError(f"{path}: the checkpoint's series '{key}' is short")
                grp, name = self._place(key)
                grp.create_dataset(name, data=np.asarray(src[:n_samples], dtype=np.float64),
                                   maxshape=(None,), chunks=(SERIES_CHUNK,))
        for key in list(self.snaps.keys()):
            complete = all(f in self.snaps[key] for f in SNAPSHOT_FIELDS)
            if int(key) >= n_snapshots or not complete:
                del self.snaps[key]
        self.missing = [k for k in range(n_snapshots) if f"{k:05d}" not in self.snaps]
        self.buffer = {}
        self.n_snap = n_snapshots

    def _room(self, nbytes):
        """Check before a write (storage.ensure_room); a failure refuses every later write (the
        file stays the consistent one of its last flush; only ``close`` may still mark it)."""
        if self.broken or self.refused:
            why = self.broken or self.refused
            raise OutputError(self.path, f"not written after an earlier failure ({why})")
        try:
            ensure_room(self.path, nbytes)
        except OutputError as exc:
            self.refused = exc.reason
            raise

    def _failed(self, exc):
        self.broken = str(exc)
        return OutputError(self.path, f"write failed: {exc}")

    def pad_series(self, key, n):
        """Start series ``key`` with n nan samples (a series absent from the resumed file)."""
        grp, name = self._place(key)
        if name not in grp:
            self._room(8 * n + 4096)
            grp.create_dataset(name, data=np.full(n, np.nan), maxshape=(None,),
                               chunks=(SERIES_CHUNK,))

    def add_sample(self, sample: dict):
        for k, v in sample.items():
            self.buffer.setdefault(k, []).append(float(v))

    def _place(self, key, create=True):
        """(group, dataset name) of sample key ``key``: ``/timeseries/<key>``, or
        ``/probes/<name>`` for ``probes/<name>``; the probes group is made if ``create`` (else
        None when absent)."""
        if not key.startswith(PROBE_PREFIX):
            return self.ts, key
        name = key[len(PROBE_PREFIX):]
        return (self.f.require_group("probes") if create else self.f.get("probes")), name

    def _dataset_of(self, key):
        grp, name = self._place(key, create=False)
        return grp[name] if grp is not None and name in grp else None

    def flush(self):
        """Buffered samples to the file: ``/timeseries/<k>``, and ``/probes/<name>`` for the keys
        ``probes/<name>`` (output.probes)."""
        lengths, added = [], []
        for k, vals in self.buffer.items():
            d = self._dataset_of(k)
            lengths.append(0 if d is None else d.shape[0])
            added.append(len(vals))
        self._room(series_bytes(lengths, added))
        try:
            self._flush()
        except (RuntimeError, OSError) as exc:
            raise self._failed(exc) from None

    def _flush(self):
        for k, vals in self.buffer.items():
            if not vals:
                continue
            grp, name = self._place(k)
            if name not in grp:
                grp.create_dataset(name, shape=(0,), maxshape=(None,), dtype="f8",
                                   chunks=(SERIES_CHUNK,))
            d = grp[name]
            n = d.shape[0]
            d.resize((n + len(vals),))
            d[n:] = np.asarray(vals)
            vals.clear()
        self.f.flush()

    def add_snapshot(self, t, pos, vel, pressure, density, extra=None, attrs=None):
        extra = extra or {}
        self._room(arrays_bytes([pos, vel, pressure, density, *extra.values()]))
        try:
            self._add_snapshot(t, pos, vel, pressure, density, extra, attrs or {})
        except (RuntimeError, OSError) as exc:
            raise self._failed(exc) from None

    def _add_snapshot(self, t, pos, vel, pressure, density, extra, attrs):
        g = self.snaps.create_group(f"{self.n_snap:05d}")
        g.attrs["t"] = t
        for k, v in attrs.items():
            g.attrs[k] = v
        g.create_dataset("position", data=pos)
        g.create_dataset("velocity", data=vel)
        g.create_dataset("pressure", data=pressure)
        g.create_dataset("density", data=density)
        for k, v in extra.items():
            g.create_dataset(k, data=v)
        self.n_snap += 1
        self.f.flush()  # the file on disk is whole after every write (a later failure keeps it)

    @property
    def last_snapshot_time(self):
        """Time [s] of the last snapshot written, nan without one."""
        if not self.n_snap:
            return float("nan")
        return float(self.snaps[f"{self.n_snap - 1:05d}"].attrs["t"])

    def set_attrs(self, **attrs):
        if self.broken:
            raise OutputError(self.path, f"not written after an earlier failure ({self.broken})")
        try:
            for k, v in attrs.items():
                self.f.attrs[k] = v
        except (RuntimeError, OSError) as exc:
            raise self._failed(exc) from None

    def close(self, status, **attrs):
        """Flush, set the status and close.  A file whose writes failed is left as it was after
        its last good flush (HDF5 cannot close it without writing): OutputError."""
        if self.broken:
            _ABANDONED.append(self.f)  # never released: releasing would write to it
            raise OutputError(self.path, f"not finalised after an earlier failure ({self.broken})")
        if self.refused:
            # a write was refused before it started (storage.ensure_room): the file is whole.
            # Its status can still be set if the small closing write fits (docs/output.md: a
            # partial file stopped by an I/O error says `interrupted`); otherwise leave it as
            # its last flush had it (`running`), never risking a half-written file.
            try:
                ensure_room(self.path, 0, margin=CLOSE_MARGIN_BYTES)
            except OutputError:
                _ABANDONED.append(self.f)
                raise OutputError(self.path, f"not finalised after an earlier failure "
                                             f"({self.refused})") from None
            try:
                self.f.attrs["status"] = "interrupted" if status == "complete" else status
                for k, v in attrs.items():
                    self.f.attrs[k] = v
                self.f.close()
            except (RuntimeError, OSError) as exc:
                raise self._failed(exc) from None
            raise OutputError(self.path, f"closed as {status} without its last samples "
                                         f"({self.refused})")
        self.flush()
        self.set_attrs(status=status, **attrs)
        try:
            self.f.close()
        except (RuntimeError, OSError) as exc:
            raise self._failed(exc) from None
        if not self.path.endswith(".partial"):  # the caller writes it next to the final file
            write_xdmf(self.path)


_ABANDONED = []  # h5py files whose writes failed (see OutputFile.close)
CLOSE_MARGIN_BYTES = 64 * 1024  # room a close that only sets attributes needs (measured: a few kB)


def write_xdmf(h5_path, as_path=None):
    """XDMF 3 sidecar (temporal collection of point clouds) next to the HDF5 file; ``as_path``:
    the name the HDF5 file will have (the sidecar of a partial file about to be renamed)."""
    target = as_path or h5_path
    xdmf_path = os.path.splitext(target)[0] + ".xdmf"
    name = os.path.basename(target)
    grids = []
    with h5py.File(h5_path, "r") as f:
        for key in sorted(f["snapshots"].keys()):
            g = f["snapshots"][key]
            n = g["position"].shape[0]
            t = float(g.attrs["t"])
            attrs = []
            for field in g:
                if field == "position":
                    continue
                shape = g[field].shape
                kind = "Vector" if len(shape) == 2 and shape[1] == 3 else "Scalar"
                dims = f"{n} 3" if kind == "Vector" else f"{n}"
                attrs.append(
                    f'        <Attribute Name="{field}" AttributeType="{kind}" Center="Node">\n'
                    f'          <DataItem Dimensions="{dims}" NumberType="Float" Precision="8" '
                    f'Format="HDF">{name}:/snapshots/{key}/{field}</DataItem>\n'
                    f"        </Attribute>")
            grids.append(
                f'      <Grid Name="t{key}" GridType="Uniform">\n'
                f'        <Time Value="{t:.9g}"/>\n'
                f'        <Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>\n'
                f'        <Geometry GeometryType="XYZ">\n'
                f'          <DataItem Dimensions="{n} 3" NumberType="Float" Precision="8" '
                f'Format="HDF">{name}:/snapshots/{key}/position</DataItem>\n'
                f"        </Geometry>\n" + "\n".join(attrs) + "\n      </Grid>")
    text = ('<?xml version="1.0" ?>\n<Xdmf Version="3.0">\n  <Domain>\n'
            '    <Grid Name="particles" GridType="Collection" CollectionType="Temporal">\n'
            + "\n".join(grids) + "\n    </Grid>\n  </Domain>\n</Xdmf>\n")
    try:
        with open(xdmf_path, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as exc:
        raise OutputError(xdmf_path, f"[Errno {exc.errno}] {exc.strerror}") from None
    return xdmf_path


PROBE_PREFIX = "probes/"  # sample keys of the probes (Recorder), written to /probes/<name>


def read_probes(path):
    """{name: series} of a result's probes (output.probes; empty without)."""
    with h5py.File(path, "r") as f:
        return {k: f["probes"][k][()] for k in f["probes"]} if "probes" in f else {}


def read_timeseries(path):
    """All time series of an output file as a dict of numpy arrays."""
    with h5py.File(path, "r") as f:
        return {k: f["timeseries"][k][()] for k in f["timeseries"]}


def incomplete_note(f, path):
    """One line saying that the open output file ``f`` (h5py) does not hold a complete run: its
    status and how far its series go; None for a complete run.  ``path`` names it."""
    status = f.attrs.get("status", "unknown")
    status = status.decode() if isinstance(status, bytes) else str(status)
    if status == "complete":
        return None
    ts = f["timeseries"] if "timeseries" in f else None
    t_end = float(ts["t"][-1]) if ts is not None and "t" in ts and ts["t"].shape[0] else None
    end, period = None, None
    try:
        import yaml
        case = yaml.safe_load(f.attrs.get("case_yaml", "")) or {}
        end, period = float(case["end_time"]), float(case["period"])
    except Exception:  # noqa: BLE001 (a foreign or damaged file: say less)
        pass
    kind = ("a partial run" if status in ("running", "interrupted") else
            "a failed run" if status == "failed" else f"a run with status '{status}'")
    reach = ("no samples yet" if t_end is None else
             f"its series end at t = {t_end:.6g} s" + (f" ({t_end / period:.2f} T)" if period
                                                         else "")
             + (f" of {end:.6g} s" if end else ""))
    reason = f.attrs.get("reason", "")
    reason = reason.decode() if isinstance(reason, bytes) else str(reason)
    return (f"'{path}' is {kind} (status {status}" + (f": {reason[:160]}" if reason else "")
            + f"); {reach}")


def open_run_file(path, error, what=""):
    """``h5py.File(path, "r")`` of a user-named run file; ``error`` (one line, ``what`` in front of
    the quoted path) for a folder, a missing file or one that is not readable HDF5."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise error(f"{what}'{path}': is a folder, expected a run file (.h5)")
    if not os.path.exists(path):
        raise error(f"{what}'{path}': not found")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise error(f"{what}'{path}': not a readable HDF5 file ({exc})") from None


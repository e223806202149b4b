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

from . import __version__


class OutputFile:
    """Incremental writer: the file is valid HDF5 with a ``status`` attribute at all times.

    ``path`` is the file written while the run goes (the CLI passes ``OUT.h5.partial`` and renames
    it to ``OUT.h5`` when the run has ended, issue 5).
    """

    def __init__(self, path, case, attrs):
        self.path = path
        self.f = h5py.File(path, "w")
        self.f.attrs["status"] = "running"
        self.f.attrs["case_yaml"] = case.to_yaml()
        self.f.attrs["solver_version"] = __version__
        for k, v in attrs.items():
            self.f.attrs[k] = v
        self.ts = self.f.create_group("timeseries")
        self.snaps = self.f.create_group("snapshots")
        if getattr(case, "motion", None) is not None:  # the table the run followed, as read
            from .motion import read_table
            g = self.f.create_group("motion")
            for k, v in read_table(case.motion["file"]).items():
                g.create_dataset(k, data=v)
            g.attrs["file"] = case.motion["file"]
            g.attrs["sha256"] = case.motion["sha256"]
            g.attrs["interpolation"] = case.motion["interpolation"]
        self.buffer = {}
        self.n_snap = 0

    @classmethod
    def reopen(cls, path, n_samples, n_snapshots):
        """Reopen a partial file to resume: keep the first ``n_samples`` samples and
        ``n_snapshots`` snapshots (those written before the checkpoint), drop the rest."""
        self = cls.__new__(cls)
        self.path = path
        self.f = h5py.File(path, "r+")
        self.f.attrs["status"] = "running"
        self.ts = self.f["timeseries"]
        self.snaps = self.f["snapshots"]
        groups = [self.ts] + ([self.f["probes"]] if "probes" in self.f else [])
        for grp in groups:
            for k in grp:
                if grp[k].shape[0] < n_samples:
                    raise OSError(f"{path}: time series '{k}' holds fewer samples than the "
                                  "checkpoint")
                grp[k].resize((n_samples,))
        for key in list(self.snaps.keys()):
            if int(key) >= n_snapshots:
                del self.snaps[key]
        if len(self.snaps) != n_snapshots:
            raise OSError(f"{path}: fewer snapshots than the checkpoint")
        self.buffer = {}
        self.n_snap = n_snapshots
        return self

    def pad_series(self, key, n):
        """Start series ``key`` with n nan samples (a series absent from the resumed file)."""
        grp, name = self.ts, key
        if key.startswith(PROBE_PREFIX):
            grp, name = self.f.require_group("probes"), key[len(PROBE_PREFIX):]
        if name not in grp:
            grp.create_dataset(name, data=np.full(n, np.nan), maxshape=(None,), chunks=(1024,))

    def add_sample(self, sample: dict):
        for k, v in sample.items():
            self.buffer.setdefault(k, []).append(float(v))

    def flush(self):
        """Buffered samples to the file: ``/timeseries/<k>``, and ``/probes/<name>`` for the keys
        ``probes/<name>`` (output.probes)."""
        for k, vals in self.buffer.items():
            if not vals:
                continue
            grp, name = self.ts, k
            if k.startswith(PROBE_PREFIX):
                grp, name = self.f.require_group("probes"), k[len(PROBE_PREFIX):]
            if name not in grp:
                grp.create_dataset(name, shape=(0,), maxshape=(None,), dtype="f8", chunks=(1024,))
            d = grp[name]
            n = d.shape[0]
            d.resize((n + len(vals),))
            d[n:] = np.asarray(vals)
            vals.clear()
        self.f.flush()

    def add_snapshot(self, t, pos, vel, pressure, density, extra=None):
        g = self.snaps.create_group(f"{self.n_snap:05d}")
        g.attrs["t"] = t
        g.create_dataset("position", data=pos)
        g.create_dataset("velocity", data=vel)
        g.create_dataset("pressure", data=pressure)
        g.create_dataset("density", data=density)
        for k, v in (extra or {}).items():
            g.create_dataset(k, data=v)
        self.n_snap += 1

    def set_attrs(self, **attrs):
        for k, v in attrs.items():
            self.f.attrs[k] = v

    def close(self, status, **attrs):
        self.flush()
        self.set_attrs(status=status, **attrs)
        self.f.close()
        if not self.path.endswith(".partial"):  # the caller writes it next to the final file
            write_xdmf(self.path)


def write_xdmf(h5_path):
    """XDMF 3 sidecar (temporal collection of point clouds) next to the HDF5 file."""
    xdmf_path = os.path.splitext(h5_path)[0] + ".xdmf"
    name = os.path.basename(h5_path)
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
    with open(xdmf_path, "w", encoding="utf-8") as fh:
        fh.write(text)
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

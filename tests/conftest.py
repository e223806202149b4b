import os

os.environ.setdefault("OMP_WAIT_POLICY", "passive")
# the tests' own cache of settled states (solver.runtime.settle_cache), never the user's
import tempfile  # noqa: E402

os.environ.setdefault("SPH_SLOSH_SETTLE_CACHE", tempfile.mkdtemp(prefix="sph-slosh-test-settled-"))

import pytest  # noqa: E402

PAPER_TANK = {"length": 0.5901, "width": 0.5901, "height": 0.6}
SMALL_TANK = {"length": 0.4, "width": 0.3, "height": 0.3}


def assert_same_outputs(a, b, attrs=("steps",)):
    """Two complete output files hold bitwise the same series, snapshots and ``attrs``."""
    import h5py
    import numpy as np
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        assert fa.attrs["status"] == fb.attrs["status"] == "complete"
        assert set(fa["timeseries"]) == set(fb["timeseries"])
        for k in fa["timeseries"]:
            assert np.array_equal(fa["timeseries"][k][()], fb["timeseries"][k][()]), k
        assert sorted(fa["snapshots"]) == sorted(fb["snapshots"])
        for s in fa["snapshots"]:
            assert set(fa["snapshots"][s]) == set(fb["snapshots"][s])
            for field in fa["snapshots"][s]:
                assert np.array_equal(fa["snapshots"][s][field][()], fb["snapshots"][s][field][()])
        for k in attrs:
            assert fa.attrs[k] == fb.attrs[k], k


def run_cmd(case, out, *extra):
    """The command line of a quiet single-thread run of ``case`` into ``out``."""
    import sys
    return [sys.executable, "-m", "solver", "run", str(case), "-o", str(out), "--threads", "1",
            "--quiet", *extra]


def run_tiny(raw, folder, name="run"):
    """Write case ``raw`` to ``folder``/``name``.yaml, run it quietly on one thread into
    ``folder``/``name``.h5 (asserting it completes) and return the output path."""
    import subprocess

    import yaml
    case = folder / f"{name}.yaml"
    case.write_text(yaml.safe_dump(raw))
    out = folder / f"{name}.h5"
    r = subprocess.run(run_cmd(case, out), capture_output=True, text=True, timeout=600,
                       env=quiet_env())
    assert r.returncode == 0, r.stderr
    return out


def quiet_env():
    """The environment of a solver subprocess: threads that sleep while they wait."""
    return dict(os.environ, OMP_WAIT_POLICY="passive")


def make_raw(**over):
    """A small valid case (a tank that is not the paper's), with overrides."""
    raw = {"tank": dict(SMALL_TANK), "fill_height": 0.15, "liquid": "water", "resolution": 5,
           "duration_periods": 1}
    raw.update(over)
    return raw


@pytest.fixture
def raw_case():
    return make_raw()

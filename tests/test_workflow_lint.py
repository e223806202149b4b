"""The Snakemake workflow passes `snakemake --lint` (the workflow catalogue's check).

Every rule that runs code has a log and the conda environment workflow/envs/sph-slosh.yaml, no
path is hard-coded, no helper function sits beside rules. About 2 s.
"""
import os
import re
import subprocess
import sys

import yaml

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_snakemake_lint_passes():
    r = subprocess.run([sys.executable, "-m", "snakemake", "--lint"], cwd=REPO,
                       capture_output=True, text=True, timeout=120)
    out = r.stdout + r.stderr
    assert r.returncode == 0, f"snakemake --lint exited {r.returncode}:\n{out}"
    assert "Lints for" not in out, out


def test_conda_environment_has_the_package_pins():
    """workflow/envs/sph-slosh.yaml carries pyproject.toml's dependencies with the same pins."""
    try:
        import tomllib
    except ImportError:  # Python 3.10
        tomllib = None
    env = yaml.safe_load(open(os.path.join(REPO, "workflow", "envs", "sph-slosh.yaml"),
                              encoding="utf-8"))
    specs = {}
    for dep in env["dependencies"]:
        assert isinstance(dep, str), dep  # no pip section: the package comes from the repository
        name, _, pin = dep.partition(" ")
        specs[name] = pin.replace(" ", "")
    assert specs["python"] == ">=3.10"
    if tomllib is None:
        return
    with open(os.path.join(REPO, "pyproject.toml"), "rb") as fh:
        project = tomllib.load(fh)["project"]
    conda_name = {"matplotlib": "matplotlib-base", "snakemake": "snakemake-minimal"}
    for dep in project["dependencies"]:
        name, pin = re.match(r"([A-Za-z0-9_.-]+)(?:\[[^]]*\])?\s*(.*)", dep).groups()
        assert specs.get(conda_name.get(name, name)) == pin.replace(" ", ""), (name, pin, specs)

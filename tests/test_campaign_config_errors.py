"""Campaign configs that must fail before any job, with a message naming the file/key.

Dry runs (-n) of the tiny campaign (.test/config) in a temporary folder, 1-2 s each.
"""
import os
import re
import shutil
import subprocess
import sys

import pytest
import yaml

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SNAKEFILE = os.path.join(REPO, "Snakefile")


def snakemake(workdir, *args):
    """(exit code, stdout + stderr): a dry run writes its errors to stdout, a real run to stderr."""
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", SNAKEFILE, "--directory", str(workdir),
           *args]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    return r.returncode, r.stdout + r.stderr


@pytest.fixture
def work(tmp_path):
    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    return tmp_path


def base_config():
    with open(os.path.join(REPO, ".test", "config", "config.yaml"), encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def write_config(work, cfg):
    with open(work / "config" / "config.yaml", "w", encoding="utf-8") as fh:
        yaml.safe_dump(cfg, fh, sort_keys=False)


def error_line(out, needle):
    """The one line of the output that holds `needle`."""
    lines = [line for line in out.splitlines() if needle in line]
    assert lines, out[-3000:]
    return lines[0]


# -- YAML syntax errors --------------------------------------------------------------------------
def test_yaml_syntax_error_in_the_default_config_names_file_and_line(work):
    text = (work / "config" / "config.yaml").read_text().splitlines()
    assert text[2].startswith("resolutions:")
    text[2] = "resolutions: [4, 5"  # unclosed flow sequence, line 3
    (work / "config" / "config.yaml").write_text("\n".join(text) + "\n")
    rc, out = snakemake(work, "-n")
    assert rc != 0
    line = error_line(out, "YAML syntax error")
    assert "config file 'config/config.yaml'" in line
    assert "at line 4, column " in line  # where the parser notices it ...
    assert "starts at line 3, column 14" in line  # ... and the sequence it was reading
    assert not (work / "results").exists()


def test_yaml_tab_indentation_names_file_and_line(work):
    (work / "config" / "config.yaml").write_text(
        (work / "config" / "config.yaml").read_text() + "extra:\n\t- 1\n")
    n = (work / "config" / "config.yaml").read_text().count("\n")
    rc, out = snakemake(work, "-n")
    assert rc != 0
    line = error_line(out, "YAML syntax error")
    assert f"config file 'config/config.yaml': YAML syntax error at line {n}, column 1:" in line
    assert "'\\t'" in line


def test_yaml_syntax_error_in_a_cli_configfile_fails_before_any_job(work):
    """--configfile files are parsed by Snakemake's command line (snakemake.settings.types.
    ConfigSettings) before the Snakefile runs, so the message is Snakemake's own (it names
    neither file nor line); the run still stops before any job."""
    bad = work / "bad.yaml"
    bad.write_text("liquids: [water\nresolutions: [4]\n")
    rc, out = snakemake(work, "-n", "--configfile", str(bad))
    assert rc != 0
    assert "JSON or YAML" in out or "YAML syntax error" in out, out[-3000:]
    assert not (work / "results").exists()


def test_a_config_that_is_not_a_mapping_is_rejected(work):
    (work / "config" / "config.yaml").write_text("- water\n- glycerin\n")
    rc, out = snakemake(work, "-n")
    assert rc != 0
    assert "config file 'config/config.yaml': the top level must be a mapping" in out


# -- the analysis window ------------------------------------------------------------------------
@pytest.mark.parametrize("window", [3.5, 2.6])  # longer than the run / overlapping the ramp
def test_analysis_window_longer_than_the_run_is_rejected(work, window):
    cfg = base_config()  # duration_periods 3, forcing.ramp_periods 0.5
    cfg["analysis"]["window_periods"] = window
    write_config(work, cfg)
    rc, out = snakemake(work, "-n")
    assert rc != 0
    line = error_line(out, "analysis.window_periods")
    assert f"got {window:g}" in line
    assert "0 < analysis.window_periods <= duration_periods - forcing.ramp_periods = 3 - 0.5 = 2.5" in line
    assert not (work / "results").exists()


def test_analysis_window_up_to_the_end_of_the_ramp_is_accepted(work):
    cfg = base_config()
    cfg["analysis"]["window_periods"] = 2.5
    write_config(work, cfg)
    rc, out = snakemake(work, "-n")
    assert rc == 0, out[-3000:]


def test_a_ramp_as_long_as_the_run_leaves_no_window(work):
    cfg = base_config()
    cfg["forcing"]["ramp_periods"] = 3
    write_config(work, cfg)
    rc, out = snakemake(work, "-n")
    assert rc != 0
    line = error_line(out, "analysis.window_periods")
    assert "leaves no time after the forcing ramp" in line


def test_study_window_longer_than_the_study_run_is_rejected(work):
    cfg = base_config()  # study: duration_periods 2, forcing.ramp_periods 0.5
    cfg["study"]["window_periods"] = 1.8
    write_config(work, cfg)
    rc, out = snakemake(work, "-n", "study")
    assert rc != 0
    line = error_line(out, "study.window_periods")
    assert "study.duration_periods - study.forcing.ramp_periods = 2 - 0.5 = 1.5" in line


# -- settle_cache and cluster keys ---------------------------------------------------------------
@pytest.mark.parametrize("value, expected", [
    (None, "--settle-cache results/settled"),
    ("shared/settled", "--settle-cache shared/settled"),
    (False, "--no-settle-cache"),
])
def test_settle_cache_reaches_the_solver_command(work, value, expected):
    cfg = base_config()
    if value is not None:
        cfg["settle_cache"] = value
    write_config(work, cfg)
    rc, out = snakemake(work, "-n", "-p", "all", "study")
    assert rc == 0, out[-3000:]
    cmds = [line for line in out.splitlines() if "-m solver run" in line]
    assert len(cmds) == 4 + 5 + 2  # campaign runs, study trade-off runs, stability runs
    assert all(expected in c for c in cmds), cmds[:2]


@pytest.mark.parametrize("key, value, needle", [
    ("settle_cache", 3, "settle_cache"),
    ("settle_cache", True, "settle_cache"),
    ("cluster", {"runtime_safety": 1.0}, "runtime_safety"),
    ("cluster", {"memory_safety": 0.5}, "memory_safety"),
    ("cluster", {"max_runtime_hours": 0}, "max_runtime_hours"),
    ("cluster", {"node_memory": 64}, "node_memory"),
])
def test_bad_settle_cache_or_cluster_values_are_rejected(work, key, value, needle):
    cfg = base_config()
    cfg[key] = value
    write_config(work, cfg)
    rc, out = snakemake(work, "-n")
    assert rc != 0
    assert needle in out, out[-3000:]
    assert not (work / "results").exists()


def test_a_case_that_does_not_fit_one_node_is_rejected_by_name(work):
    cfg = base_config()
    cfg["cluster"] = {"node_memory_gb": 0.5}  # every request is at least 1000 MB
    write_config(work, cfg)
    rc, out = snakemake(work, "-n")
    assert rc != 0
    line = error_line(out, "cluster.node_memory_gb")
    assert "case water_N4 needs mem_mb = " in line


def test_the_requests_table_is_printed_once(work):
    rc, out = snakemake(work, "-n")
    assert rc == 0, out[-3000:]
    assert out.count("run_case requests (") == 1
    table = out[out.index("run_case requests ("):]
    for liquid in ("water", "glycerin"):
        for n in (4, 5):
            assert re.search(rf"^  {liquid} +{n} +[\d,]+ +\S+ \S+ +\d+ min +1 +\d+", table, re.M), table

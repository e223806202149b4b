"""What rule run_case asks SLURM for, read from a dry run of the paper matrix.

`snakemake -n --configfile config/paper.yaml --profile profiles/slurm` needs the slurm executor
plugin (the [test] extra) but no cluster: nothing is submitted. The Snakefile prints the table of
requests (solver.runtime.cost.scheduler_request) and every run_case job lists its resources; both are
parsed here. `requested_resources()` is the hook for a numeric check of the cost model.
"""
import os
import re
import shutil
import subprocess
import sys

import pytest
import yaml

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytest.importorskip("snakemake_executor_plugin_slurm")


@pytest.fixture(scope="module")
def paper_dry_run(tmp_path_factory):
    work = tmp_path_factory.mktemp("slurm")
    shutil.copytree(os.path.join(REPO, "config"), work / "config")
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", os.path.join(REPO, "Snakefile"),
           "--directory", str(work), "-n", "--configfile", "config/paper.yaml",
           "--profile", os.path.join(REPO, "profiles", "slurm")]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    return out


def job_resources(out, rule="run_case"):
    """{(liquid, N): {resource: value}} of every `rule` job of a dry run's output."""
    jobs = {}
    for block in re.split(r"\n(?=\[[^\]]+\]\n)|\n(?=rule \w+:)", out):
        m = re.search(rf"^rule {rule}:$", block, re.M)
        if not m:
            continue
        wc = dict(re.findall(r"(\w+)=([^,\s]+)", re.search(r"wildcards: (.*)", block).group(1)))
        res = dict(re.findall(r"(\w+)=([^,\s]+)", re.search(r"resources: (.*)", block).group(1)))
        liquid, n = re.match(r"(.+)_N(\d+)", wc["run"]).groups()  # {liquid}_N{N}[_f..][_a..][_r..]
        jobs[(liquid, int(n))] = res
    return jobs


def printed_requests(out):
    """{(liquid, N): (runtime_min, submissions, mem_mb)} from the table the Snakefile prints."""
    rows = {}
    for m in re.finditer(r"^\s+(\w+)\s+(\d+)\s+[\d,]+\s+[\d.]+ (?:h|min)\s+(\d+) min\s+(\d+)\s+(\d+)",
                         out, re.M):
        rows[(m.group(1), int(m.group(2)))] = (int(m.group(3)), int(m.group(4)), int(m.group(5)))
    return rows


def requested_resources(out):
    """Hook for the cost-model check: {N: (runtime_min, mem_mb)} that SLURM would be asked for
    (per submission; the largest over the liquids at that N), from the dry run's job resources."""
    by_n = {}
    for (liquid, n), res in job_resources(out).items():
        rt, mem = int(res["runtime"]), int(res["mem_mb"])
        old = by_n.get(n, (0, 0))
        by_n[n] = (max(old[0], rt), max(old[1], mem))
    return by_n


def test_every_run_case_job_has_its_request(paper_dry_run):
    jobs = job_resources(paper_dry_run)
    assert len(jobs) == 12
    printed = printed_requests(paper_dry_run)
    assert set(printed) == set(jobs)
    for key, res in jobs.items():
        runtime, submissions, mem_mb = printed[key]
        assert int(res["runtime"]) == runtime, key  # the table is what is submitted
        assert int(res["mem_mb"]) == mem_mb, key
        assert submissions >= 1
        assert res["slurm_partition"] == "compute"
    req = requested_resources(paper_dry_run)
    assert sorted(req) == [40, 60, 80]
    # larger N: no less time, more memory; nothing beyond one node or the partition's limit
    assert req[40][0] <= req[60][0] <= req[80][0]
    assert req[40][1] < req[60][1] < req[80][1]
    for runtime, mem_mb in req.values():
        assert 10 <= runtime <= 72 * 60 and 1000 <= mem_mb <= 64_000


def test_retries_cover_the_longest_run(paper_dry_run):
    """A run split into k submissions needs k - 1 retries (each resumes from the checkpoint)."""
    most = max(s for _, s, _ in printed_requests(paper_dry_run).values())
    prof = yaml.safe_load(open(os.path.join(REPO, "profiles", "slurm", "config.yaml")))
    assert prof["retries"] >= most - 1
    assert "set-threads" not in prof  # threads come from the config's threads_per_run
    default = yaml.safe_load(open(os.path.join(REPO, "profiles", "default", "config.yaml")))
    assert "cores" not in default  # it would cap every cluster job's threads (it overrides)


def _benchmark_line(n, threads=2):
    """(fluid-particle-steps per second, wall s per simulated s, peak RSS MB) of the committed
    benchmark (benchmarks/last_run.txt) at N on ``threads`` threads, float32 (the default)."""
    block = None
    at = None  # column indices, from the table's header line (newer tables have 2h/dx)
    for line in open(os.path.join(REPO, "benchmarks", "last_run.txt"), encoding="utf-8"):
        m = re.search(r"threads (\d+) .*precision (\w+)", line)
        if m:
            block = (int(m.group(1)), m.group(2))
            continue
        cols = line.split()
        if cols[:1] == ["N"]:
            at = [cols.index(k) for k in ("fps/s", "wall/sim", "peakRSS[MB]")]
            continue
        if block == (threads, "float32") and cols and cols[0] == str(n) and at:
            return tuple(float(cols[k]) for k in at)
    raise AssertionError(f"no N = {n} line at {threads} threads in benchmarks/last_run.txt")


def test_the_n40_request_is_within_a_factor_3_of_the_benchmark_and_n80_fits_a_node(paper_dry_run):
    """The estimate from the committed benchmark: N = 40 on 2 threads (benchmarks/last_run.txt,
    wall seconds per simulated second and peak RSS); the paper's 85 periods of 0.9059 s; on the
    job's threads_per_run the 2-thread speed scales by Amdahl's law with the serial share of a
    step that the same file's one-thread profile measured (the 2-thread speed-up itself can
    exceed 2 on this machine, which implies no serial fraction to extrapolate with); a sloshing
    run costs more per step than the lattice the benchmark runs on, by the factor measured on
    whole runs (solver.runtime.cost.slosh_factor, docs/performance.md "Whole runs").  The
    request (runtime over all submissions, memory) must lie within a factor of 3 of it.  N = 80
    must fit one node: the assumption is a compute node of 64 GB (config key
    cluster.node_memory_gb, default 64)."""
    paper = yaml.safe_load(open(os.path.join(REPO, "config", "paper.yaml")))
    threads = paper["threads_per_run"]
    _, wall_per_sim_2, rss40 = _benchmark_line(40, 2)
    text = open(os.path.join(REPO, "benchmarks", "last_run.txt"), encoding="utf-8").read()
    serial = float(re.search(r"serial share .*?: ([\d.]+) % of the wall time on 1 thread",
                             text).group(1)) / 100.0
    speedup = lambda p: 1.0 / (serial + (1.0 - serial) / p)  # noqa: E731
    sim = paper["duration_periods"] * paper["forcing"]["period"]
    from solver.runtime.cost import slosh_factor
    bench_s = wall_per_sim_2 * sim * speedup(2) / speedup(threads) * slosh_factor(40)
    printed = printed_requests(paper_dry_run)
    runtime_min, submissions, mem_mb = max(v for (liq, n), v in printed.items() if n == 40)
    total_s = runtime_min * 60 * submissions
    assert 1 / 3 <= total_s / bench_s <= 3, (total_s / 3600, bench_s / 3600)
    assert 1 / 3 <= mem_mb / rss40 <= 3, (mem_mb, rss40)
    mem80 = max(v[2] for (liq, n), v in printed.items() if n == 80)
    assert mem80 <= 64 * 1000

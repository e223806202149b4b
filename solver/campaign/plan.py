"""The campaign's plan: everything the Snakemake rules need, built once from the config.

The top-level Snakefile calls ``build_plan(config, workflow)`` once, at parse time, and its rules
(workflow/rules/*.smk) read only the returned Plan: its names, paths and targets, and its methods
as the rules' input, params, threads and resources functions (each takes the job's wildcards).
Building the plan checks the campaign's config and the config of each of its sections, expands
their matrices (the refine cascades with them), resolves every case once and computes each run's
cluster request; it writes nothing (a dry run, ``snakemake -n``, changes nothing on disk) and
leaves Snakemake's ``config`` as it was read (the plan holds a checked copy).
"""
from __future__ import annotations

import os
import re
import sys
from dataclasses import dataclass

from snakemake.exceptions import WorkflowError

from solver.campaign.config import (SCHEMA, campaign_config, campaign_matrices, paper_instants,
                                    resolve_matrices, section_configs, settle_cache_option,
                                    study_config, study_matrices)
from solver.campaign.requests import cluster_requests
from solver.post.matrix import expand_matrix, representative_runs
from solver.post.runs import run_file_problem, set_aside_run_file
from solver.util.version import __version__ as SOLVER_VERSION

# the campaign figures of rule figures, in the order of its outputs
FIGURES = ["energy_histories", "force_histories", "force_orbits", "energy_budget",
           "pdiss_vs_re"]

# the keys of a matrix's config that the cases table shows
TABLES_CONFIG_KEYS = ("liquids", "resolutions", "tank", "fill_height", "forcing",
                      "duration_periods", "model", "model_per_liquid", "output")

# The solver's command lines (the shell jobs import the solver package from params.src).
SOLVER_CLI = "PYTHONPATH={params.src:q}${{PYTHONPATH:+:$PYTHONPATH}} {params.py} -m solver"


def solver_command(args):
    """The shell command `python -m solver ARGS` of a job (params.py, params.src), ``args`` its
    arguments (placeholders of the rule, e.g. {input:q})."""
    return f"{SOLVER_CLI} {args}"


def solver_run_shell(output="{output:q}"):
    """The shell command of a solver job (run_case, study_run): ``sph-slosh run`` of the input case
    into ``output`` (the placeholder of the run file). A run that goes unstable (exit code 3)
    keeps its file with status = failed and the job succeeds; any other error fails the job.
    (Snakemake runs shell commands with `set -e`: the exit code is captured explicitly.)"""
    return ("rc=0; %s run {input.case:q} -o %s --threads {threads} {params.settle} > {log:q} 2>&1"
            " || rc=$?; if [ $rc -eq 3 ]; then echo 'run unstable: kept with status = failed' >> {log:q};"
            " elif [ $rc -ne 0 ]; then exit $rc; fi") % (SOLVER_CLI, output)


def job_python(workflow):
    """The interpreter of the shell jobs: the job environment's `python` under --use-conda
    (--sdm conda), else the one running Snakemake (a venv need not be activated)."""
    from snakemake_interface_executor_plugins.settings import DeploymentMethod

    methods = getattr(workflow.deployment_settings, "deployment_method", None) or ()
    return "python" if DeploymentMethod.CONDA in methods else sys.executable


def alternatives(names):
    """A wildcard constraint that matches exactly one of ``names``."""
    return "|".join(re.escape(n) for n in names)


# Damaged run files. A run file that exists but cannot be read (truncated or overwritten after
# its run) would look up to date to Snakemake. Nothing is renamed at parse time: while Snakemake
# plans the DAG, run_case's input function (Plan.run_case_input) reads the run file of each run
# the targets need (reading only: a dry run changes nothing) and, when it is damaged, forces that
# job, as `--forcerun FILE` would; the job, its summary, the tables and the figures are then
# rerun, and a dry run lists them. When the workflow really runs, the Snakefile's onstart handler
# moves each such file to <run>.h5.damaged (with a line) before any job starts, and the forced
# job redoes the run. Forcing is not recorded in Snakemake's metadata, so the next invocation sees
# an ordinary complete run. (A marker input or a parameter that changed with the damage would be
# recorded with the redone run, and rerun it once more afterwards; a marker the downstream rules
# depend on would not see a file damaged after its marker was written.)
class DamagedRunFiles:
    """The damaged run files of the planned DAG ({run file: why}, ``found``), forced to rerun."""

    def __init__(self, workflow):
        self._workflow = workflow
        self.found = {}

    def force(self, path):
        """Force the run job of the run file ``path`` when it exists and cannot be read (a line on
        stderr says so; ``found`` keeps it for set_aside). Only in the Snakemake that plans the
        jobs (not the job-level one of a cluster node: its file was set aside already)."""
        workflow = self._workflow
        if workflow.exec_mode.name != "DEFAULT" or path in self.found or not os.path.exists(path):
            return
        why = run_file_problem(path)
        if why is None:
            return
        dag = getattr(workflow, "dag", None) or getattr(workflow, "_dag", None)
        forced = getattr(dag, "forcefiles", None)
        if not isinstance(forced, set):  # a Snakemake whose DAG this does not know
            raise WorkflowError(f"run file {path} {why}: move it aside (or delete it) and run the "
                                f"same command again, or rerun it with --forcerun {path}")
        forced.add(path)
        self.found[path] = why
        print(f"sph-slosh campaign: run file {path} {why}: its run is redone (the run is set aside "
              f"as {path}.damaged when the workflow runs; a dry run changes nothing)",
              file=sys.stderr)

    def set_aside(self):
        """onstart (the workflow really runs, its DAG planned): move each damaged run file that
        force found to <run>.h5.damaged, before its forced job starts; a line each."""
        for path in self.found:
            why = run_file_problem(path) if os.path.exists(path) else None
            if why is not None:
                print(f"sph-slosh campaign: {set_aside_run_file(path, why)}", file=sys.stderr)


@dataclass(frozen=True)
class Plan:
    """What the rules read. Matrices are {prefix: (config, {run: spec})}: the campaign's under
    ``results`` and each configured section's under <results>/<name>; ``cases`` is {prefix: {run:
    (spec, raw case, resolved case)}} and ``requests`` {(prefix, run): cluster request}."""

    config: dict  # the campaign's config, checked, with the schema's defaults
    results: str  # its results folder, the campaign's prefix
    runspec: dict  # {run: spec} of the campaign, docs/campaign.md
    representative: dict  # (liquid, N) -> the run the single-run figures show
    sections: dict  # {prefix: config or None} of regimes, settings and convergence
    matrices: dict
    instants: list  # the paper's instants the runs reach (their snapshots and surface views)
    cases: dict
    python: str  # the shell jobs' interpreter
    src: str  # the repository root: the shell jobs import the solver package from here
    settle: str  # --settle-cache DIR / --no-settle-cache
    requests: dict
    study: dict  # the study section, with the campaign's tank and forcing unless its own
    study_runs: dict  # {name: (knobs, raw case)} of the speed/accuracy study
    stability_runs: dict  # the same of the stability map
    damaged: DamagedRunFiles
    solver_version: str = SOLVER_VERSION  # a new solver version reruns every case

    solver_command = staticmethod(solver_command)
    solver_run_shell = staticmethod(solver_run_shell)

    # -- names and paths
    @property
    def liquids(self):
        return self.config["liquids"]

    @property
    def resolutions(self):
        return self.config["resolutions"]

    @property
    def representative_runs(self):
        return list(self.representative.values())

    @property
    def regimes_prefix(self):
        return f"{self.results}/regimes"

    @property
    def settings_prefix(self):
        return f"{self.results}/settings"

    @property
    def convergence_prefix(self):
        return f"{self.results}/convergence"

    @property
    def study_prefix(self):
        return f"{self.results}/study"

    @property
    def panel_runs(self):
        """The run files of the free-surface panels: each liquid's shown run at the finest N."""
        n = max(self.resolutions)
        return [f"{self.results}/runs/{self.representative[(liquid, n)]}.h5"
                for liquid in self.liquids]

    @property
    def all_study(self):
        return {**self.study_runs, **self.stability_runs}

    @property
    def study_summaries(self):
        """The summaries of the speed/accuracy study's runs (rule study_report's trade-off rows)."""
        return [f"{self.study_prefix}/summaries/{name}.json" for name in self.study_runs]

    @property
    def stability_summaries(self):
        """The summaries of the stability map's runs."""
        return [f"{self.study_prefix}/summaries/{name}.json" for name in self.stability_runs]

    @property
    def figures(self):
        """The campaign figures of rule figures, in the order of its outputs."""
        return list(FIGURES)

    # -- wildcard constraints
    @property
    def prefix_pattern(self):
        return alternatives(self.matrices)

    @property
    def run_pattern(self):
        return alternatives(r for _, runs in self.matrices.values() for r in runs)

    @property
    def sname_pattern(self):
        return alternatives(self.all_study) or "NONE"

    # -- targets
    @property
    def all_targets(self):
        """The default target: the campaign's tables and figures."""
        r = self.results
        return [f"{r}/tables/dissipation.csv", f"{r}/tables/dissipation.md",
                f"{r}/tables/cases.csv",
                *[f"{r}/figures/{fig}.png" for fig in self.figures],
                f"{r}/tables/realizations.csv", f"{r}/tables/regimes.csv",
                *[f"{r}/figures/surface/{run}_t{inst}.png"
                  for run in self.representative_runs for inst in self.instants],
                f"{r}/figures/free_surface.png",
                *([f"{r}/figures/regime_map.png"] if self.config.get("sweep") else [])]

    @property
    def animation_targets(self):
        return [f"{self.results}/figures/animations/{run}.gif" for run in self.representative_runs]

    @property
    def regimes_targets(self):
        rr = self.regimes_prefix
        return [f"{rr}/tables/regimes.csv", f"{rr}/tables/dissipation.md",
                f"{rr}/figures/regime_map.png"]

    def settings_targets(self, wildcards):
        """The outputs of `snakemake settings`, or a one-line error without a `settings:`
        section."""
        setr = self.settings_prefix
        if setr not in self.matrices:
            raise WorkflowError("snakemake settings: the config has no `settings:` section "
                                "(docs/campaign.md, 'Settings and convergence toward Table II')")
        return [f"{setr}/tables/settings.csv", f"{setr}/tables/settings.md"]

    def convergence_targets(self, wildcards):
        """The outputs of `snakemake convergence`, or a one-line error without its config file."""
        cr = self.convergence_prefix
        if cr not in self.matrices:
            raise WorkflowError(f"snakemake convergence: no convergence config (config key "
                                f"convergence_config = {self.config.get('convergence_config')!r}: "
                                "file not found)")
        return [f"{cr}/convergence.csv", f"{cr}/convergence.md", f"{cr}/figures/convergence.png"]

    # -- the rules' input, params, threads and resources functions (the job's wildcards)
    def run_case_input(self, wildcards):
        """run_case's input, the run's case file; first, the run file is checked (reading only) and
        its job forced when it is damaged (DamagedRunFiles.force)."""
        self.damaged.force(f"{wildcards.prefix}/runs/{wildcards.run}.h5")
        files = {"case": f"{wildcards.prefix}/cases/{wildcards.run}.yaml"}
        parent = self.matrices[wildcards.prefix][1].get(wildcards.run, {}).get("parent")
        if parent:  # a refined run (campaign key refine) starts from its coarse run's file
            files["parent"] = f"{wildcards.prefix}/runs/{parent}.h5"
        return files

    def run_raw(self, wildcards):
        """The raw case of a campaign run (only this case: a change elsewhere reruns nothing)."""
        return self.cases[wildcards.prefix][wildcards.run][1]

    def run_threads(self, wildcards):
        """run_case's threads: the matrix's threads_per_run (a section such as the convergence
        file may set its own), else the campaign's."""
        cfg, _ = self.matrices[wildcards.prefix]
        return int(cfg.get("threads_per_run", self.config["threads_per_run"]))

    def run_runtime(self, wildcards):
        """run_case's runtime request (minutes per submission)."""
        return self.requests[(wildcards.prefix, wildcards.run)]["runtime"]

    def run_mem_mb(self, wildcards):
        """run_case's memory request (MB)."""
        return self.requests[(wildcards.prefix, wildcards.run)]["mem_mb"]

    def run_gres(self, wildcards):
        """run_case's generic resources: one GPU for a model.backend = cuda run, else none."""
        return "gpu:1" if self.requests[(wildcards.prefix, wildcards.run)].get("gpus") else ""

    def matrix_analysis(self, wildcards):
        """The `analysis` keys of the run's matrix."""
        return self.matrices[wildcards.prefix][0]["analysis"]

    def run_spec(self, wildcards):
        """The run's point of its matrix: (liquid, N, sweep point, realization), expand_matrix."""
        return self.matrices[wildcards.prefix][1][wildcards.run]

    def matrix_summaries(self, wildcards):
        """The per-run summaries of every run of the matrix under {prefix}."""
        return [f"{wildcards.prefix}/summaries/{run}.json"
                for run in self.matrices[wildcards.prefix][1]]

    def tables_config(self, wildcards):
        """The keys of the matrix's config that the cases table shows."""
        return {k: self.matrices[wildcards.prefix][0].get(k) for k in TABLES_CONFIG_KEYS}

    def settings_variants(self, wildcards):
        """The model variants of the settings section ({} without one)."""
        setr = self.settings_prefix
        return (self.matrices[setr][0].get("variants") or {}) if setr in self.matrices else {}

    def study_raw(self, wildcards):
        """The raw case of a study run."""
        return self.all_study[wildcards.sname][1]

    def study_knobs(self, wildcards):
        """The knobs (the settings varied) of a study run."""
        return self.all_study[wildcards.sname][0]


def build_plan(config, workflow):
    """The campaign's Plan from Snakemake's ``config`` (not changed) and ``workflow`` (its
    repository root, its execution mode, its deployment settings), in this order: the checked
    copy of the config, the campaign's matrix, the sections' configs and matrices, the paper's
    instants (the default of output.snapshot_periods), every case resolved once, the cluster
    requests (their table printed once, by the Snakemake that plans the jobs), the study's
    matrices, then the shell jobs' interpreter and settled-state cache option. A WorkflowError
    naming the file or the key before any job starts."""
    basedir = workflow.basedir
    planning = workflow.exec_mode.name == "DEFAULT"
    schema = os.path.join(basedir, SCHEMA)
    cfg = campaign_config(config, schema)
    results = cfg["results"]
    runspec = expand_matrix(cfg)  # {run: (liquid, N, sweep point, realization)}
    sections = section_configs(cfg, basedir)
    matrices = campaign_matrices(cfg, runspec, sections, schema)
    instants = paper_instants(cfg, planning)  # also sets cfg's output.snapshot_periods
    cases = resolve_matrices(matrices)
    requests = cluster_requests(cfg, matrices, cases, planning)
    study = study_config(cfg)
    study_runs, stability_runs = study_matrices(study)
    return Plan(config=cfg, results=results, runspec=runspec,
                representative=representative_runs(runspec), sections=sections,
                matrices=matrices, instants=instants, cases=cases, python=job_python(workflow),
                src=basedir, settle=settle_cache_option(cfg, results), requests=requests,
                study=study, study_runs=study_runs, stability_runs=stability_runs,
                damaged=DamagedRunFiles(workflow))

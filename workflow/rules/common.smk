# Helpers of the top-level Snakefile and of workflow/rules/*.smk: the config checks, the matrices
# of the campaign and of its sections, the solver's command lines, the cluster requests and the
# input functions of the rules. Functions and constants only (the linter wants functions and rules
# in separate files); the Snakefile calls the set-up functions in order, once, at parse time.
# Parsing changes nothing on disk (a dry run, `snakemake -n`, must not) and leaves Snakemake's
# `config` as it was read: the set-up works on a validated copy, CFG of the Snakefile.
import copy
import math
import os
import re
import shlex
import sys

import yaml

from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from solver import __version__ as SOLVER_VERSION
from solver.post.matrix import check_config, expand_matrix, representative_runs, resolved_cases
from solver.post.runs import run_file_problem, set_aside_run_file
from solver.post.study import stability_matrix, study_matrix

# the schema of a campaign config and of each section's (snakemake.utils.validate fills defaults)
CONFIG_SCHEMA = os.path.join(workflow.basedir, "workflow", "schemas", "config.schema.yaml")


def check_yaml_syntax(paths):
    """Parse each existing config file with yaml.safe_load first, so that a syntax error names
    the file, the line and the column (Snakemake's own loader says only "Config file is not
    valid JSON or YAML")."""
    for path in paths:
        path = str(path)
        if not os.path.exists(path):
            continue
        with open(path, encoding="utf-8") as fh:
            try:
                data = yaml.safe_load(fh)
            except yaml.MarkedYAMLError as exc:
                mark = exc.problem_mark or exc.context_mark
                where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
                what = exc.problem or exc.context or "invalid YAML"
                if exc.context and exc.context_mark and exc.problem_mark:
                    what += (f" ({exc.context} that starts at line {exc.context_mark.line + 1},"
                             f" column {exc.context_mark.column + 1})")
                raise WorkflowError(f"config file '{path}': YAML syntax error at {where}: {what}")
            except yaml.YAMLError as exc:
                msg = " ".join(str(exc).split())
                raise WorkflowError(f"config file '{path}': YAML syntax error: {msg}")
        if data is not None and not isinstance(data, dict):
            raise WorkflowError(f"config file '{path}': the top level must be a mapping of keys "
                                f"(got a {type(data).__name__})")


def check_windows(config):
    """The analysis window (the last window_periods of a run) must lie inside the run and after
    the forcing ramp; the same for the study's window. Raises WorkflowError naming the key."""
    checks = [("analysis.window_periods", config["analysis"]["window_periods"],
               config["duration_periods"], config["forcing"].get("ramp_periods", 0.0), "")]
    study = config.get("study") or {}
    if study:
        forcing = study.get("forcing") or config["forcing"]
        checks.append(("study.window_periods", study["window_periods"], study["duration_periods"],
                       forcing.get("ramp_periods", 0.0), "study."))
    for key, window, duration, ramp, pre in checks:
        top = duration - ramp
        if window > top:
            if top <= 0:
                allowed = (f"none: {pre}duration_periods = {duration:g} leaves no time after the "
                           f"forcing ramp ({pre}forcing.ramp_periods = {ramp:g})")
            else:
                allowed = (f"0 < {key} <= {pre}duration_periods - {pre}forcing.ramp_periods = "
                           f"{duration:g} - {ramp:g} = {top:g} (the window is the last "
                           f"{key.split('.')[-1]} of the run and must not overlap the ramp)")
            raise WorkflowError(f"invalid campaign config: campaign key '{key}': got {window:g}; "
                                f"allowed: {allowed}")


def settle_cache_option(config, results):
    """The solver's settled-state cache option: --settle-cache DIR (default <results>/settled,
    shared by every run; the solver locks it) or --no-settle-cache (settle_cache: false)."""
    value = config.get("settle_cache")
    if value is False:
        return "--no-settle-cache"
    if value is None:
        value = f"{results}/settled"
    return f"--settle-cache {shlex.quote(str(value))}"


def job_python(workflow):
    """The interpreter of the shell jobs: the job environment's `python` under --use-conda
    (--sdm conda), else the one running Snakemake (a venv need not be activated)."""
    from snakemake_interface_executor_plugins.settings import DeploymentMethod

    methods = getattr(workflow.deployment_settings, "deployment_method", None) or ()
    return "python" if DeploymentMethod.CONDA in methods else sys.executable


def scheduler_requests(config, cases):
    """{run: (resolved case, solver.runtime.cost.scheduler_request dict, spec)} for every run of a
    matrix, from its cases resolved once at parse time ({run: (spec, raw, case)},
    resolve_matrices); raises WorkflowError for a case whose memory request does not fit one
    node."""
    from solver.runtime.cost import scheduler_request

    cluster = config["cluster"]
    node_mb = cluster["node_memory_gb"] * 1000.0
    max_min = cluster["max_runtime_hours"] * 60.0
    out = {}
    for run, (spec, _raw, case) in cases.items():
        req = scheduler_request(case, config["threads_per_run"], cluster)
        if req["mem_mb"] > node_mb:
            raise WorkflowError(
                f"invalid campaign config: case {run} needs mem_mb = "
                f"{req['mem_mb']} (estimated peak {req['estimate_mb']:.0f} MB, "
                f"cluster.memory_safety = {cluster['memory_safety']:g}), more than one node "
                f"has (cluster.node_memory_gb = {cluster['node_memory_gb']:g}); lower the "
                "resolution or raise cluster.node_memory_gb")
        if req["runtime"] > max_min + 1e-9:
            raise WorkflowError(
                f"solver.runtime.cost.scheduler_request: case {run} asks for "
                f"{req['runtime']} min per submission, more than cluster.max_runtime_hours = "
                f"{cluster['max_runtime_hours']:g} h")
        out[run] = (case, req, spec)
    return out


SECTIONS = ("regimes", "settings", "study", "convergence_config")
# keys that shape a matrix: a section config starts without the campaign's
MATRIX_KEYS = ("sweep", "variants", "realizations_per_liquid", "realizations_per_resolution",
               "resolutions_per_liquid")


def section_config(config, name, section=None):
    """The config of a matrix of its own (snakemake regimes / settings / convergence): the
    campaign's, with the keys of ``section`` (default: the config's `name:` section) replaced,
    written under <results>/<name>; None without the section."""
    import copy

    section = config.get(name) if section is None else section
    if not section:
        return None
    cfg = copy.deepcopy({k: v for k, v in config.items() if k not in SECTIONS})
    # the shape of the campaign's own matrix is not inherited: a section names its own
    for k in MATRIX_KEYS:
        cfg[k] = {}
    for k, v in copy.deepcopy(section).items():
        if k in ("analysis", "output") and isinstance(v, dict):
            cfg[k] = {**cfg.get(k, {}), **v}
        else:
            cfg[k] = v
    cfg["results"] = f"{config['results']}/{name}"
    if name == "settings" and "default" not in (cfg.get("variants") or {}):
        raise WorkflowError("invalid campaign config: campaign key 'settings.variants': needs a "
                            "variant named 'default' ({} = the default settings), the reference "
                            "of every comparison")
    return cfg


def section_target(matrices, prefix, files, what):
    """The inputs of a section's target, or a one-line error when the section is not configured."""
    if prefix not in matrices:
        raise WorkflowError(what)
    return files


def convergence_section(config, basedir):
    """The keys of the convergence campaign: the YAML file config["convergence_config"]
    (a relative path from the working directory, else from the repository root), or None when
    the file does not exist."""
    path = config.get("convergence_config")
    if not path:
        return None
    if not os.path.isabs(path) and not os.path.exists(path):
        path = os.path.join(basedir, path)
    if not os.path.exists(path):
        return None  # `snakemake convergence` then says which file is missing (Snakefile)
    check_yaml_syntax([path])
    with open(path, encoding="utf-8") as fh:
        data = yaml.safe_load(fh) or {}
    allowed = {"liquids", "resolutions", "duration_periods", "forcing", "model",
               "model_per_liquid", "output", "analysis", "variants", "realizations",
               "realizations_per_liquid", "realizations_per_resolution", "resolutions_per_liquid",
               "threads_per_run", "refine"}
    for k in data:
        if k not in allowed:
            raise WorkflowError(f"config file '{path}': unknown key '{k}'; allowed: "
                                + ", ".join(sorted(allowed)))
    return data


def _hours(seconds):
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"


def requests_table(requests, threads):
    """A few lines for stderr: what run_case will ask the scheduler for, case by case."""
    head = ("liquid", "N", "particles", "est. wall", "runtime/submission", "submissions", "mem_mb",
            "note")
    worst = {}  # one line per (liquid, N): the largest request over its sweep and realizations
    for case, req, spec in requests.values():
        key = (spec["liquid"], spec["N"])
        if key not in worst or req["runtime"] * req["submissions"] > \
                worst[key][1]["runtime"] * worst[key][1]["submissions"]:
            worst[key] = (case, req)
    rows = [(liquid, str(n), f"{case.n_fluid:,}", _hours(req["estimate_s"]),
             f"{req['runtime']} min", str(req["submissions"]), str(req["mem_mb"]), req["note"])
            for (liquid, n), (case, req) in worst.items()]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head) - 1)]
    fmt = "  ".join(f"{{:{'<' if i == 0 else '>'}{w}}}" for i, w in enumerate(widths))
    lines = [f"run_case requests ({threads} thread(s) per run; solver.runtime.cost, config key 'cluster'):"]
    lines += [f"  {fmt.format(*r[:-1])}  {r[-1]}".rstrip() for r in [head, *rows]]
    most = max(req["submissions"] for _, req, _ in requests.values())
    if most > 1:
        lines.append(f"  the longest run needs {most} submissions of its runtime: run with "
                     f"retries >= {most - 1} (profiles/slurm sets retries); each resumes from "
                     "the solver's checkpoint")
    return "\n".join(lines)


# The campaign's set-up: the Snakefile calls these once, at parse time, in this order.


def _invalid(exc, section):
    where = "" if section is None else f" ({section} section)"
    return WorkflowError(f"invalid campaign config{where}: {exc}")


def check_campaign_config(cfg, section=None):
    """Validate a campaign config (or a section's, named by ``section``) against the schema (which
    fills the defaults, in ``cfg``), then its analysis window and its matrix: a WorkflowError
    before any job starts. (Its cases are resolved once, later: resolve_matrices.)"""
    validate(cfg, CONFIG_SCHEMA)
    check_windows(cfg)
    try:
        check_config(cfg, resolve_cases=False)
    except ValueError as exc:
        raise _invalid(exc, section)


def campaign_config(config):
    """The campaign's config: a checked copy of Snakemake's ``config`` with the schema's defaults
    filled in (check_campaign_config); ``config`` itself is not changed."""
    cfg = copy.deepcopy(config)
    check_campaign_config(cfg)
    return cfg


def section_configs(config, basedir):
    """{prefix: config or None} of the matrices of their own, each under <results>/<name>: the
    regime map (snakemake regimes), the settings comparison (snakemake settings) and the
    convergence campaign (snakemake convergence; its keys from the file convergence_config)."""
    results = config["results"]
    return {
        f"{results}/regimes": section_config(config, "regimes"),
        f"{results}/settings": section_config(config, "settings"),
        f"{results}/convergence": section_config(config, "convergence",
                                                 convergence_section(config, basedir)),
    }


def campaign_matrices(config, runspec, subconfigs):
    """{prefix: (config, {run: spec})}: the campaign's matrix under config["results"] and the
    matrix of every configured section, each section checked as the campaign's is."""
    matrices = {config["results"]: (config, runspec)}
    for prefix, cfg in subconfigs.items():
        if cfg is None:
            continue
        check_campaign_config(cfg, section=prefix.rsplit("/", 1)[-1])
        matrices[prefix] = (cfg, expand_matrix(cfg))
    return matrices


def paper_instants(config, workflow):
    """The seed paper's instants (analysis.surface_instants) that the run reaches; they are
    stored as snapshots in every run of the campaign (the default of output.snapshot_periods, set
    in the campaign's ``config``, the Snakefile's copy). The instants beyond duration_periods get
    no surface view (a line says so) and are 'not reached' panels of free_surface.png."""
    duration = config["duration_periods"]
    configured = config["analysis"]["surface_instants"]
    instants = [x for x in configured if x <= duration]
    config["output"].setdefault("snapshot_periods", instants)
    beyond = [x for x in configured if x > duration]
    if beyond and workflow.exec_mode.name == "DEFAULT":
        print(f"sph-slosh campaign: analysis.surface_instants {', '.join(f'{x:g}' for x in beyond)}"
              f" T lie beyond duration_periods = {duration:g}: no surface views at them; "
              "free_surface.png marks them 'not reached'", file=sys.stderr)
    return instants


def resolve_matrices(matrices):
    """{prefix: {run: (spec, raw case, resolved case)}}: every case of the matrices resolved once
    at parse time (the cluster requests and the case_file jobs use it); a WorkflowError naming
    the key (and the section) for a case that does not resolve."""
    out = {}
    for prefix, (cfg, runs) in matrices.items():
        section = None if prefix == next(iter(matrices)) else prefix.rsplit("/", 1)[-1]
        try:
            out[prefix] = resolved_cases(cfg, runs)
        except ValueError as exc:
            raise _invalid(exc, section)
    return out


def cluster_requests(config, matrices, cases, workflow):
    """{(prefix, run): request} of run_case (runtime per submission, submissions, memory) for
    every run of the campaign (config) and of the other matrices, from their resolved ``cases``
    (resolve_matrices), once at parse time; the campaign's table is printed once per invocation
    (not again by the job-level Snakemake on a cluster node)."""
    results = config["results"]
    out, requests = {}, None
    for prefix, (cfg, _runs) in matrices.items():
        reqs = scheduler_requests(cfg, cases[prefix])  # {run: (case, request, spec)}
        out.update({(prefix, run): req for run, (_c, req, _s) in reqs.items()})
        if prefix == results:
            requests = reqs
    if workflow.exec_mode.name == "DEFAULT":
        print(requests_table(requests, config["threads_per_run"]), file=sys.stderr)
    return out


# Damaged run files. A run file that exists but cannot be read (truncated or overwritten after
# its run) would look up to date to Snakemake. Nothing is renamed at parse time: while Snakemake
# plans the DAG, run_case's input function reads the run file of each run the targets need
# (reading only: a dry run changes nothing) and, when it is damaged, forces that job, as
# `--forcerun FILE` would; the job, its summary, the tables and the figures are then rerun, and a
# dry run lists them. When the workflow really runs, its onstart handler moves each such file
# to <run>.h5.damaged (with a line) before any job starts, and the forced job redoes the run.
# Forcing is not recorded in Snakemake's metadata, so the next invocation sees an ordinary
# complete run. (A marker input or a parameter that changed with the damage would be recorded
# with the redone run, and rerun it once more afterwards; a marker the downstream rules depend
# on would not see a file damaged after its marker was written.)
DAMAGED = {}  # {run file: why}: the damaged run files of the planned DAG, forced to rerun


def force_damaged_run(path):
    """Force the run job of the run file ``path`` when it exists and cannot be read (a line on
    stderr says so; DAMAGED keeps it for set_aside_damaged). Only in the Snakemake that plans the
    jobs (not the job-level one of a cluster node: its file was set aside already)."""
    if workflow.exec_mode.name != "DEFAULT" or path in DAMAGED or not os.path.exists(path):
        return
    why = run_file_problem(path)
    if why is None:
        return
    dag = getattr(workflow, "dag", None) or getattr(workflow, "_dag", None)
    forced = getattr(dag, "forcefiles", None)
    if not isinstance(forced, set):  # a Snakemake whose DAG this does not know
        raise WorkflowError(f"run file {path} {why}: move it aside (or delete it) and run the same "
                            f"command again, or rerun it with --forcerun {path}")
    forced.add(path)
    DAMAGED[path] = why
    print(f"sph-slosh campaign: run file {path} {why}: its run is redone (the run is set aside "
          f"as {path}.damaged when the workflow runs; a dry run changes nothing)", file=sys.stderr)


def set_aside_damaged(damaged):
    """onstart (the workflow really runs, its DAG planned): move each damaged run file that
    force_damaged_run found to <run>.h5.damaged, before its forced job starts; a line each."""
    for path in damaged:
        why = run_file_problem(path) if os.path.exists(path) else None
        if why is not None:
            print(f"sph-slosh campaign: {set_aside_run_file(path, why)}", file=sys.stderr)


def alternatives(names):
    """A wildcard constraint that matches exactly one of ``names``."""
    return "|".join(re.escape(n) for n in names)


def study_config(config):
    """The config's `study:` section ({} without one), a copy: its tank, fill height and forcing
    are the campaign's unless it gives its own."""
    study = copy.deepcopy(config.get("study") or {})
    if study:
        for k in ("tank", "fill_height", "forcing"):
            study.setdefault(k, copy.deepcopy(config[k]))
    return study


def study_matrices(study):
    """({name: (knobs, raw case)} of the speed/accuracy study, the same of the stability map);
    both empty without a study."""
    if not study:
        return {}, {}
    return study_matrix(study), stability_matrix(study)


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


# Input functions of the rules (called by Snakemake with the job's wildcards; they read the
# Snakefile's CFG, MATRICES, CASES, REQ, SETR and CR and study.smk's ALL_STUDY).


def run_case_input(wildcards):
    """run_case's input, the run's case file; first, the run file is checked (reading only) and
    its job forced when it is damaged (force_damaged_run)."""
    force_damaged_run(f"{wildcards.prefix}/runs/{wildcards.run}.h5")
    files = {"case": f"{wildcards.prefix}/cases/{wildcards.run}.yaml"}
    parent = MATRICES[wildcards.prefix][1].get(wildcards.run, {}).get("parent")
    if parent:  # a refined run (campaign key refine) starts from its coarse run's file
        files["parent"] = f"{wildcards.prefix}/runs/{parent}.h5"
    return files


def run_case_raw(wildcards):
    """The raw case of a campaign run (only this case: a change elsewhere reruns nothing), as
    resolved at parse time (CASES, resolve_matrices)."""
    return CASES[wildcards.prefix][wildcards.run][1]


def run_threads(wildcards):
    """run_case's threads: the matrix's threads_per_run (a section such as the convergence file
    may set its own), else the campaign's."""
    cfg, _ = MATRICES[wildcards.prefix]
    return int(cfg.get("threads_per_run", CFG["threads_per_run"]))


def run_runtime(wildcards):
    """run_case's runtime request (minutes per submission), from cluster_requests."""
    return REQ[(wildcards.prefix, wildcards.run)]["runtime"]


def run_mem_mb(wildcards):
    """run_case's memory request (MB), from cluster_requests."""
    return REQ[(wildcards.prefix, wildcards.run)]["mem_mb"]


def run_gres(wildcards):
    """run_case's generic resources: one GPU for a model.backend = cuda run, else none."""
    return "gpu:1" if REQ[(wildcards.prefix, wildcards.run)].get("gpus") else ""


def matrix_analysis(wildcards):
    """The `analysis` keys of the run's matrix."""
    return MATRICES[wildcards.prefix][0]["analysis"]


def run_spec(wildcards):
    """The run's point of its matrix: (liquid, N, sweep point, realization), expand_matrix."""
    return MATRICES[wildcards.prefix][1][wildcards.run]


def matrix_summaries(wildcards):
    """The per-run summaries of every run of the matrix under {prefix}."""
    return expand(f"{wildcards.prefix}/summaries/{{run}}.json",
                  run=list(MATRICES[wildcards.prefix][1]))


TABLES_CONFIG_KEYS = ("liquids", "resolutions", "tank", "fill_height", "forcing",
                      "duration_periods", "model", "model_per_liquid", "output")


def tables_config(wildcards):
    """The keys of the matrix's config that the cases table shows."""
    return {k: MATRICES[wildcards.prefix][0].get(k) for k in TABLES_CONFIG_KEYS}


def settings_variants(wildcards):
    """The model variants of the settings section ({} without one)."""
    return (MATRICES[SETR][0].get("variants") or {}) if SETR in MATRICES else {}


def study_case_raw(wildcards):
    """The raw case of a study run."""
    return ALL_STUDY[wildcards.sname][1]


def study_knobs(wildcards):
    """The knobs (the settings varied) of a study run."""
    return ALL_STUDY[wildcards.sname][0]


def settings_targets(wildcards):
    """The outputs of `snakemake settings`, or a one-line error without a `settings:` section."""
    return section_target(MATRICES, SETR,
                          [f"{SETR}/tables/settings.csv", f"{SETR}/tables/settings.md"],
                          "snakemake settings: the config has no `settings:` section "
                          "(docs/campaign.md, 'Settings and convergence toward Table II')")


def convergence_targets(wildcards):
    """The outputs of `snakemake convergence`, or a one-line error without its config file."""
    return section_target(MATRICES, CR,
                          [f"{CR}/convergence.csv", f"{CR}/convergence.md",
                           f"{CR}/figures/convergence.png"],
                          f"snakemake convergence: no convergence config (config key "
                          f"convergence_config = {CFG.get('convergence_config')!r}: "
                          "file not found)")

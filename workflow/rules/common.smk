# Helpers of the top-level Snakefile: config checks, the solver command line and the cluster
# requests. Functions only (the linter wants functions and rules in separate files).
import math
import os
import shlex
import sys

import yaml

from snakemake.exceptions import WorkflowError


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


def scheduler_requests(config, runs):
    """{run: (resolved case, solver.cost.scheduler_request dict)} for every run of a matrix
    (expand_matrix); raises WorkflowError for a case whose memory request does not fit one node."""
    from solver.case import resolve
    from solver.runtime.cost import scheduler_request

    cluster = config["cluster"]
    node_mb = cluster["node_memory_gb"] * 1000.0
    max_min = cluster["max_runtime_hours"] * 60.0
    out = {}
    for run, spec in runs.items():
        case = resolve(case_raw_spec(config, spec))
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
                f"solver.cost.scheduler_request: case {run} asks for "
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
               "threads_per_run"}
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
    lines = [f"run_case requests ({threads} thread(s) per run; solver.cost, config key 'cluster'):"]
    lines += [f"  {fmt.format(*r[:-1])}  {r[-1]}".rstrip() for r in [head, *rows]]
    most = max(req["submissions"] for _, req, _ in requests.values())
    if most > 1:
        lines.append(f"  the longest run needs {most} submissions of its runtime: run with "
                     f"retries >= {most - 1} (profiles/slurm sets retries); each resumes from "
                     "the solver's checkpoint")
    return "\n".join(lines)

"""The campaign's config and the configs of its sections, read and checked before any job.

Every check raises Snakemake's WorkflowError naming the file or the key, so that Snakemake prints
one line. Nothing here writes a file (a dry run changes nothing on disk), and Snakemake's own
``config`` is never changed: campaign_config works on a copy.
"""
from __future__ import annotations

import copy
import os
import shlex
import sys

import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from solver.post.matrix import check_config, expand_matrix, resolved_cases
from solver.post.study import stability_matrix, study_matrix

# the schema of a campaign config and of each section's, under the repository root
# (snakemake.utils.validate fills its defaults into the config it checks)
SCHEMA = os.path.join("workflow", "schemas", "config.schema.yaml")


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


SECTIONS = ("regimes", "settings", "study", "convergence_config")
# keys that shape a matrix: a section config starts without the campaign's
MATRIX_KEYS = ("sweep", "variants", "realizations_per_liquid", "realizations_per_resolution",
               "resolutions_per_liquid")


def section_config(config, name, section=None):
    """The config of a matrix of its own (snakemake regimes / settings / convergence): the
    campaign's, with the keys of ``section`` (default: the config's `name:` section) replaced,
    written under <results>/<name>; None without the section."""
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


CONVERGENCE_KEYS = {"liquids", "resolutions", "duration_periods", "forcing", "model",
                    "model_per_liquid", "output", "analysis", "variants", "realizations",
                    "realizations_per_liquid", "realizations_per_resolution",
                    "resolutions_per_liquid", "threads_per_run", "refine", "early_stop"}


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
        return None  # `snakemake convergence` then says which file is missing (Plan)
    check_yaml_syntax([path])
    with open(path, encoding="utf-8") as fh:
        data = yaml.safe_load(fh) or {}
    for k in data:
        if k not in CONVERGENCE_KEYS:
            raise WorkflowError(f"config file '{path}': unknown key '{k}'; allowed: "
                                + ", ".join(sorted(CONVERGENCE_KEYS)))
    return data


def _invalid(exc, section):
    where = "" if section is None else f" ({section} section)"
    return WorkflowError(f"invalid campaign config{where}: {exc}")


def check_campaign_config(cfg, schema, section=None):
    """Validate a campaign config (or a section's, named by ``section``) against the ``schema``
    file (which fills the defaults, in ``cfg``), then its analysis window and its matrix: a
    WorkflowError before any job starts. (Its cases are resolved once, later: resolve_matrices.)"""
    validate(cfg, schema)
    check_windows(cfg)
    try:
        check_config(cfg, resolve_cases=False)
    except ValueError as exc:
        raise _invalid(exc, section)


def campaign_config(config, schema):
    """The campaign's config: a checked copy of Snakemake's ``config`` with the schema's defaults
    filled in (check_campaign_config); ``config`` itself is not changed."""
    cfg = copy.deepcopy(config)
    check_campaign_config(cfg, schema)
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


def campaign_matrices(config, runspec, subconfigs, schema):
    """{prefix: (config, {run: spec})}: the campaign's matrix under config["results"] and the
    matrix of every configured section, each section checked as the campaign's is."""
    matrices = {config["results"]: (config, runspec)}
    for prefix, cfg in subconfigs.items():
        if cfg is None:
            continue
        check_campaign_config(cfg, schema, section=prefix.rsplit("/", 1)[-1])
        matrices[prefix] = (cfg, expand_matrix(cfg))
    return matrices


def paper_instants(config, planning):
    """The seed paper's instants (analysis.surface_instants) that the run reaches; they are
    stored as snapshots in every run of the campaign (the default of output.snapshot_periods, set
    in the campaign's ``config``, the plan's copy). The instants beyond duration_periods get no
    surface view (a line says so where the workflow is ``planning`` its jobs) and are 'not
    reached' panels of free_surface.png."""
    duration = config["duration_periods"]
    configured = config["analysis"]["surface_instants"]
    instants = [x for x in configured if x <= duration]
    config["output"].setdefault("snapshot_periods", instants)
    beyond = [x for x in configured if x > duration]
    if beyond and planning:
        print(f"sph-slosh campaign: analysis.surface_instants {', '.join(f'{x:g}' for x in beyond)}"
              f" T lie beyond duration_periods = {duration:g}: no surface views at them; "
              "free_surface.png marks them 'not reached'", file=sys.stderr)
    return instants


def resolve_matrices(matrices):
    """{prefix: {run: (spec, raw case, resolved case)}}: every case of the matrices resolved once
    (the cluster requests and the case_file jobs use it); a WorkflowError naming the key (and the
    section) for a case that does not resolve."""
    out = {}
    for prefix, (cfg, runs) in matrices.items():
        section = None if prefix == next(iter(matrices)) else prefix.rsplit("/", 1)[-1]
        try:
            out[prefix] = resolved_cases(cfg, runs)
        except ValueError as exc:
            raise _invalid(exc, section)
    return out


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

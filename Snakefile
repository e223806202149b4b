# sph-slosh campaign: liquids x resolutions -> runs -> the seed paper's tables and figures.
#   snakemake --cores 2                                  default campaign (config/config.yaml)
#   snakemake --configfile config/paper.yaml --profile profiles/slurm   the paper's matrix
#   add --use-conda (or --sdm conda) to run every job in workflow/envs/sph-slosh.yaml
# Everything is written under config["results"] (default results/, git-ignored); the committed
# reference run is in reference_results/. The top-level Snakefile is the real one (an
# include-only stub would run nothing).
import sys

from snakemake.utils import validate

import re

from solver import __version__ as SOLVER_VERSION
from solver.post.campaign import (case_raw, case_raw_spec, check_config, expand_matrix, representative_runs, run_name, set_aside_damaged_runs)


include: "workflow/rules/common.smk"


# A YAML syntax error names the file and line (Snakemake's loader does not). Files given with
# --configfile were already parsed by Snakemake's command line before this Snakefile runs.
DEFAULT_CONFIG = "config/config.yaml"
check_yaml_syntax([DEFAULT_CONFIG, *workflow.overwrite_configfiles])


configfile: DEFAULT_CONFIG


validate(config, "workflow/schemas/config.schema.yaml")
check_windows(config)  # the analysis window inside the run, after the ramp: before any job
try:
    check_config(config)  # every case of the matrix resolves: fail before any job starts
except ValueError as exc:
    raise WorkflowError(f"invalid campaign config: {exc}")

R = config["results"]
LIQUIDS = config["liquids"]
NS = config["resolutions"]
RUNSPEC = expand_matrix(config)  # {run: (liquid, N, sweep point, realization)}, docs/campaign.md
RUNS = list(RUNSPEC)
REP = representative_runs(RUNSPEC)  # (liquid, N) -> the run the single-run figures show
REP_RUNS = list(REP.values())
# Matrices of their own, each under <results>/<name>: the regime map (snakemake regimes), the
# settings comparison (snakemake settings) and the convergence campaign (snakemake convergence).
RR, SETR, CR = f"{R}/regimes", f"{R}/settings", f"{R}/convergence"
MATRICES = {R: (config, RUNSPEC)}
SUBCONFIGS = {
    RR: section_config(config, "regimes"),
    SETR: section_config(config, "settings"),
    CR: section_config(config, "convergence", convergence_section(config, workflow.basedir)),
}
for _prefix, _cfg in SUBCONFIGS.items():
    if _cfg is None:
        continue
    validate(_cfg, "workflow/schemas/config.schema.yaml")  # a section's values, e.g. convergence.yaml
    check_windows(_cfg)
    try:
        check_config(_cfg)
    except ValueError as exc:
        _name = _prefix.rsplit("/", 1)[-1]
        raise WorkflowError(f"invalid campaign config ({_name} section): {exc}")
    MATRICES[_prefix] = (_cfg, expand_matrix(_cfg))
for _msg in set_aside_damaged_runs(MATRICES):  # a truncated run file is redone, not summarised
    print(f"sph-slosh campaign: {_msg}", file=sys.stderr)
RCONFIG = SUBCONFIGS[RR]
INSTANTS = [x for x in config["analysis"]["surface_instants"] if x <= config["duration_periods"]]
PY = job_python(workflow)  # the shell jobs' interpreter
SRC = workflow.basedir  # the repository root: the jobs import the solver package from here
SETTLE = settle_cache_option(config, R)  # --settle-cache DIR / --no-settle-cache

# The paper instants are stored as snapshots in every run.
config["output"].setdefault("snapshot_periods", INSTANTS)

# Cluster requests of every run (runtime per submission, submissions, memory), once at parse
# time; printed once per invocation (not again by the job-level Snakemake on a cluster node).
_REQUESTS = scheduler_requests(config, RUNSPEC)  # {run: (case, request, spec)}
REQ = {(R, run): req for run, (_case, req, _spec) in _REQUESTS.items()}
for _prefix, (_cfg, _runs) in MATRICES.items():
    if _prefix != R:
        REQ.update({(_prefix, run): req for run, (_c, req, _s)
                    in scheduler_requests(_cfg, _runs).items()})
if workflow.exec_mode.name == "DEFAULT":
    print(requests_table(_REQUESTS, config["threads_per_run"]), file=sys.stderr)


wildcard_constraints:
    prefix="|".join(re.escape(p) for p in MATRICES),
    run="|".join(re.escape(r) for _, runs in MATRICES.values() for r in runs),


FIGURES = ["energy_histories", "force_histories", "force_orbits", "energy_budget",
           "pdiss_vs_re"]


include: "workflow/rules/campaign.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/study.smk"


rule all:
    input:
        f"{R}/tables/dissipation.csv",
        f"{R}/tables/dissipation.md",
        f"{R}/tables/cases.csv",
        expand(f"{R}/figures/{{fig}}.png", fig=FIGURES),
        f"{R}/tables/realizations.csv",
        f"{R}/tables/regimes.csv",
        expand(f"{R}/figures/surface/{{run}}_t{{inst}}.png", run=REP_RUNS, inst=INSTANTS),
        f"{R}/figures/free_surface.png",
        [f"{R}/figures/regime_map.png"] if config.get("sweep") else [],
    default_target: True


rule animations:
    # one GIF per representative run (sph-slosh animate), under <results>/figures/animations
    input:
        expand(f"{R}/figures/animations/{{run}}.gif", run=REP_RUNS),


rule regimes:
    # the regime map of the `regimes:` section (its own matrix, under <results>/regimes)
    input:
        f"{RR}/tables/regimes.csv",
        f"{RR}/tables/dissipation.md",
        f"{RR}/figures/regime_map.png",


rule settings:
    # the settings comparison of the `settings:` section (under <results>/settings)
    input:
        lambda wc: section_target(MATRICES, SETR,
                                  [f"{SETR}/tables/settings.csv", f"{SETR}/tables/settings.md"],
                                  "snakemake settings: the config has no `settings:` section "
                                  "(docs/campaign.md, 'Settings and convergence toward Table II')"),


rule convergence:
    # the convergence campaign of config/convergence.yaml (under <results>/convergence)
    input:
        lambda wc: section_target(MATRICES, CR,
                                  [f"{CR}/convergence.csv", f"{CR}/convergence.md",
                                   f"{CR}/figures/convergence.png"],
                                  f"snakemake convergence: no convergence config (config key "
                                  f"convergence_config = {config.get('convergence_config')!r}: "
                                  "file not found)"),

# sph-slosh campaign: liquids x resolutions -> runs -> the seed paper's tables and figures.
#   snakemake --cores 2                                  default campaign (config/config.yaml)
#   snakemake --configfile config/paper.yaml --profile profiles/slurm   the paper's matrix
#   add --use-conda (or --sdm conda) to run every job in workflow/envs/sph-slosh.yaml
# Everything is written under config["results"] (default results/, git-ignored); the committed
# reference run is in reference_results/. The top-level Snakefile is the real one (an
# include-only stub would run nothing).
include: "workflow/rules/common.smk"


# A YAML syntax error names the file and line (Snakemake's loader does not). Files given with
# --configfile were already parsed by Snakemake's command line before this Snakefile runs.
DEFAULT_CONFIG = "config/config.yaml"
check_yaml_syntax([DEFAULT_CONFIG, *workflow.overwrite_configfiles])


configfile: DEFAULT_CONFIG


# The campaign's matrix and the matrices of its sections (workflow/rules/common.smk), checked
# before any job starts. CFG is a checked copy of `config` with the schema's defaults (Snakemake's
# `config` is left as read); parsing writes nothing (a dry run changes nothing on disk).
CFG = campaign_config(config)
R = CFG["results"]
LIQUIDS = CFG["liquids"]
NS = CFG["resolutions"]
RUNSPEC = expand_matrix(CFG)  # {run: (liquid, N, sweep point, realization)}, docs/campaign.md
RUNS = list(RUNSPEC)
REP = representative_runs(RUNSPEC)  # (liquid, N) -> the run the single-run figures show
REP_RUNS = list(REP.values())
# Matrices of their own, each under <results>/<name>: the regime map (snakemake regimes), the
# settings comparison (snakemake settings) and the convergence campaign (snakemake convergence).
RR, SETR, CR = f"{R}/regimes", f"{R}/settings", f"{R}/convergence"
SUBCONFIGS = section_configs(CFG, workflow.basedir)  # {prefix: config or None}
MATRICES = campaign_matrices(CFG, RUNSPEC, SUBCONFIGS)  # {prefix: (config, {run: spec})}
RCONFIG = SUBCONFIGS[RR]
INSTANTS = paper_instants(CFG, workflow)  # also the default of CFG's output.snapshot_periods
CASES = resolve_matrices(MATRICES)  # {prefix: {run: (spec, raw, case)}}: each case resolved once
PY = job_python(workflow)  # the shell jobs' interpreter
SRC = workflow.basedir  # the repository root: the jobs import the solver package from here
SETTLE = settle_cache_option(CFG, R)  # --settle-cache DIR / --no-settle-cache
REQ = cluster_requests(CFG, MATRICES, CASES, workflow)  # {(prefix, run): request}


# A run file damaged after its run is redone: run_case's input function finds it while the DAG
# is planned (reading only) and forces its job; it is set aside as <run>.h5.damaged only when the
# workflow really runs, here, before any job starts (common.smk, "Damaged run files").
onstart:
    set_aside_damaged(DAMAGED)


wildcard_constraints:
    prefix=alternatives(MATRICES),
    run=alternatives(r for _, runs in MATRICES.values() for r in runs),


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
        [f"{R}/figures/regime_map.png"] if CFG.get("sweep") else [],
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
        settings_targets,


rule convergence:
    # the convergence campaign of config/convergence.yaml (under <results>/convergence)
    input:
        convergence_targets,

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
# before any job starts.
check_campaign_config(config)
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
SUBCONFIGS = section_configs(config, workflow.basedir)  # {prefix: config or None}
MATRICES = campaign_matrices(config, RUNSPEC, SUBCONFIGS)  # {prefix: (config, {run: spec})}
set_aside_damaged(MATRICES)  # a truncated run file is redone, not summarised
RCONFIG = SUBCONFIGS[RR]
INSTANTS = paper_instants(config)  # also the default of output.snapshot_periods
PY = job_python(workflow)  # the shell jobs' interpreter
SRC = workflow.basedir  # the repository root: the jobs import the solver package from here
SETTLE = settle_cache_option(config, R)  # --settle-cache DIR / --no-settle-cache
REQ = cluster_requests(config, RUNSPEC, MATRICES, workflow)  # {(prefix, run): request}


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
        settings_targets,


rule convergence:
    # the convergence campaign of config/convergence.yaml (under <results>/convergence)
    input:
        convergence_targets,

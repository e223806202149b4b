# sph-slosh campaign: liquids x resolutions -> runs -> the seed paper's tables and figures.
#   snakemake --cores 2                                  default campaign (config/config.yaml)
#   snakemake --configfile config/paper.yaml --profile profiles/slurm   the paper's matrix
#   add --use-conda (or --sdm conda) to run every job in workflow/envs/sph-slosh.yaml
# Everything is written under config["results"] (default results/, git-ignored); the committed
# reference run is in reference_results/. The top-level Snakefile is the real one (an
# include-only stub would run nothing).
#
# This file and workflow/rules/*.smk only declare: the set-up (the config checks, the matrices of
# the campaign and of its sections, each case resolved once, the cluster requests, the study) is
# solver.campaign.build_plan, called once here; every rule reads PLAN and nothing else.
from solver.campaign import build_plan, check_yaml_syntax


# A YAML syntax error names the file and line (Snakemake's loader does not). Files given with
# --configfile were already parsed by Snakemake's command line before this Snakefile runs.
DEFAULT_CONFIG = "config/config.yaml"
check_yaml_syntax([DEFAULT_CONFIG, *workflow.overwrite_configfiles])


configfile: DEFAULT_CONFIG


# Checked before any job starts; parsing writes nothing (a dry run changes nothing on disk) and
# leaves Snakemake's `config` as read (PLAN.config is a checked copy with the schema's defaults).
PLAN = build_plan(config, workflow)


# A run file damaged after its run is redone: run_case's input function finds it while the DAG
# is planned (reading only) and forces its job; it is set aside as <run>.h5.damaged only when the
# workflow really runs, here, before any job starts (solver/campaign/plan.py, "Damaged run files").
onstart:
    PLAN.damaged.set_aside()


wildcard_constraints:
    prefix=PLAN.prefix_pattern,
    run=PLAN.run_pattern,


include: "workflow/rules/campaign.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/study.smk"


rule all:
    # the campaign's tables and figures (and the regime map of a campaign with a sweep)
    input:
        PLAN.all_targets,
    default_target: True


rule animations:
    # one GIF per representative run (sph-slosh animate), under <results>/figures/animations
    input:
        PLAN.animation_targets,


rule regimes:
    # the regime map of the `regimes:` section (its own matrix, under <results>/regimes)
    input:
        PLAN.regimes_targets,


rule settings:
    # the settings comparison of the `settings:` section (under <results>/settings)
    input:
        PLAN.settings_targets,


rule convergence:
    # the convergence campaign of config/convergence.yaml (under <results>/convergence)
    input:
        PLAN.convergence_targets,

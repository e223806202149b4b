# sph-slosh campaign: liquids x resolutions -> runs -> the seed paper's tables and figures.
#   snakemake --cores 2                                  default campaign (config/config.yaml)
#   snakemake --configfile config/paper.yaml --profile profiles/slurm   the paper's matrix
# The top-level Snakefile is the real one (an include-only stub would run nothing).
import sys

from snakemake.utils import validate

from solver.campaign import case_raw, check_config, run_name


configfile: "config/config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")
try:
    check_config(config)  # every case of the matrix resolves: fail before any job starts
except ValueError as exc:
    raise WorkflowError(f"invalid campaign config: {exc}")

R = config["results"]
LIQUIDS = config["liquids"]
NS = config["resolutions"]
RUNS = [run_name(l, n) for l in LIQUIDS for n in NS]
INSTANTS = [x for x in config["analysis"]["surface_instants"] if x <= config["duration_periods"]]
PY = sys.executable

# The paper instants are stored as snapshots in every run.
config["output"].setdefault("snapshot_periods", INSTANTS)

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
        expand(f"{R}/figures/surface/{{run}}_t{{inst}}.png", run=RUNS, inst=INSTANTS),
    default_target: True

"""The campaign workflow's plan (the top-level Snakefile's): ``build_plan`` reads and checks the
campaign config once and returns the Plan its rules read; ``check_yaml_syntax`` names the file and
the line of a config file that is not valid YAML (before Snakemake loads it)."""
from solver.campaign.config import check_yaml_syntax
from solver.campaign.plan import Plan, build_plan

__all__ = ["Plan", "build_plan", "check_yaml_syntax"]

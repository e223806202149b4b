"""The campaign's plan (solver.campaign.build_plan), built without Snakemake parsing a Snakefile:
what the Snakefile's rules read, from the tiny campaign of .test/config. About 2 s."""
import copy
import dataclasses
import os
from types import SimpleNamespace

import pytest
import yaml

from solver.campaign import build_plan

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def tiny_config(**changes):
    with open(os.path.join(REPO, ".test", "config", "config.yaml"), encoding="utf-8") as fh:
        cfg = yaml.safe_load(fh)
    cfg["convergence_config"] = "no-such-file.yaml"  # no convergence matrix
    cfg.update(changes)
    return cfg


def plan_of(config, mode="DEFAULT"):
    """The plan as the Snakefile builds it, with a stand-in for Snakemake's workflow object."""
    workflow = SimpleNamespace(basedir=REPO, exec_mode=SimpleNamespace(name=mode),
                               deployment_settings=SimpleNamespace(deployment_method=()))
    return build_plan(config, workflow)


def test_the_plan_holds_what_the_rules_read_and_leaves_config_as_read(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    config = tiny_config()
    as_read = copy.deepcopy(config)
    plan = plan_of(config)
    assert config == as_read  # the plan works on a checked copy
    assert plan.config["analysis"]["window_periods"] == 1.5
    assert plan.config["output"]["snapshot_periods"] == [1.5, 2.5] == plan.instants
    runs = [f"{liquid}_N{n}" for liquid in ("water", "glycerin") for n in (4, 5)]
    assert list(plan.runspec) == runs == plan.representative_runs
    assert list(plan.matrices) == ["results"]  # no regimes, settings or convergence section
    assert "results/figures/surface/water_N4_t2.5.png" in plan.all_targets
    assert plan.panel_runs == ["results/runs/water_N5.h5", "results/runs/glycerin_N5.h5"]
    assert plan.run_pattern == "|".join(runs) and plan.prefix_pattern == "results"
    job = SimpleNamespace(prefix="results", run="water_N4")
    assert plan.run_case_input(job) == {"case": "results/cases/water_N4.yaml"}
    assert plan.run_raw(job)["name"] == "water_N4"
    assert plan.run_threads(job) == 1 and plan.run_mem_mb(job) >= 1000
    assert plan.matrix_summaries(job) == [f"results/summaries/{r}.json" for r in runs]
    assert plan.settle == "--settle-cache results/settled"
    assert list(plan.study_runs) == ["N3", "N4", "N5", "c0_x0.7", "shifting_off"]
    assert plan.study_summaries[0] == "results/study/summaries/N3.json"
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.results = "elsewhere"
    assert not os.listdir(tmp_path)  # building the plan writes nothing


def test_a_refined_run_reads_its_coarse_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    plan = plan_of(tiny_config(liquids=["water"], resolutions=[6], duration_periods=2.5,
                               analysis={"window_periods": 0.5},
                               refine={"water": {"from": 4, "at_periods": 1.5}}))
    assert list(plan.runspec) == ["water_N4", "water_N6_rf4"]
    job = SimpleNamespace(prefix="results", run="water_N6_rf4")
    assert plan.run_case_input(job) == {"case": "results/cases/water_N6_rf4.yaml",
                                        "parent": "results/runs/water_N4.h5"}
    assert plan.run_raw(job)["start_from"]["run"] == "../runs/water_N4.h5"


def test_a_section_target_without_its_section_says_so(tmp_path, monkeypatch):
    from snakemake.exceptions import WorkflowError

    monkeypatch.chdir(tmp_path)
    plan = plan_of(tiny_config())
    with pytest.raises(WorkflowError, match="no `settings:` section"):
        plan.settings_targets(None)
    with pytest.raises(WorkflowError, match="no-such-file.yaml"):
        plan.convergence_targets(None)


@pytest.mark.parametrize("per_resolution", [{6: 2, 8: 2}, {4: 2}, {6: 3}, {}])
def test_every_refined_run_has_its_coarse_run(per_resolution):
    """A cascade feeding several N and realizations: each refined run's parent is a run of the
    matrix (the coarse N runs as many realizations as the finest need), of the same realization
    (realization 0 for a refined N with K = 1), and its case starts from it at the switch."""
    from solver.post.matrix import case_raw_spec, expand_matrix
    cfg = tiny_config(liquids=["water", "glycerin"], resolutions=[6, 8], duration_periods=2.5,
                      realizations=1, realizations_per_resolution=per_resolution,
                      refine={"all": {"from": 4, "at_periods": 1.5}})
    runs = expand_matrix(cfg)
    refined = {k: v for k, v in runs.items() if "parent" in v}
    assert len(refined) == 2 * sum(per_resolution.get(n, 1) for n in (6, 8))
    for name, spec in refined.items():
        parent = runs[spec["parent"]]
        assert parent["N"] == 4 and parent["liquid"] == spec["liquid"]
        assert (parent["realization"] or 0) == (spec["realization"] or 0), name
        raw = case_raw_spec(cfg, spec)
        assert raw["start_from"]["run"] == f"../runs/{spec['parent']}.h5"
        assert (raw["forcing"].get("realization") or 0) == (spec["realization"] or 0)
        assert (case_raw_spec(cfg, parent)["forcing"].get("realization") or 0) \
            == (spec["realization"] or 0)


@pytest.mark.parametrize("refine, expect", [
    ({"oil": {"from": 4, "at_periods": 1.5}}, "refine.oil': not one of the campaign's liquids"),
    ({"water": {"from": 4}}, "allowed: a mapping {from: N, at_periods: T}"),
    ({"water": {"from": 4, "at_periods": 2.5}}, "0 < at_periods < duration_periods"),
    ({"water": {"from": 4, "at_periods": 1.51}}, "a multiple of output.sample_every_periods"),
    ({"water": {"from": 8, "at_periods": 1.5}}, "allowed: a resolution below one of water's"),
])
def test_a_bad_cascade_is_refused_naming_its_key(refine, expect):
    from solver.post.matrix import check_config
    cfg = tiny_config(liquids=["water"], resolutions=[6], duration_periods=2.5,
                      output={"sample_every_periods": 0.05}, refine=refine)
    with pytest.raises(ValueError) as err:
        check_config(cfg, resolve_cases=False)
    assert expect in str(err.value)

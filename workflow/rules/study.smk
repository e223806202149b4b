# Speed/accuracy study and stability map: `snakemake study --cores 2`, under <results>/study.
# PLAN.study: the study section (its tank and forcing the campaign's unless it gives its own);
# PLAN.study_runs and PLAN.stability_runs: {name: (knobs, raw case)} of the study and the map.


wildcard_constraints:
    sname=PLAN.sname_pattern,


rule study_case:
    output:
        f"{PLAN.study_prefix}/cases/{{sname}}.yaml",
    log:
        f"{PLAN.study_prefix}/logs/study_case/{{sname}}.log",
    params:
        raw=PLAN.study_raw,
        solver_version=PLAN.solver_version,  # a new solver version reruns the study
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/write_case.py"


rule study_run:
    input:
        case=f"{PLAN.study_prefix}/cases/{{sname}}.yaml",
    output:
        f"{PLAN.study_prefix}/runs/{{sname}}.h5",
    log:
        f"{PLAN.study_prefix}/logs/{{sname}}.log",
    benchmark:
        f"{PLAN.study_prefix}/benchmarks/{{sname}}.tsv"
    threads: 1
    params:
        py=PLAN.python,
        src=PLAN.src,
        settle=PLAN.settle,
    conda:
        "../envs/sph-slosh.yaml"
    shell:
        PLAN.solver_run_shell("{output:q}")


rule study_summary:
    input:
        h5=f"{PLAN.study_prefix}/runs/{{sname}}.h5",
        benchmark=f"{PLAN.study_prefix}/benchmarks/{{sname}}.tsv",
    output:
        f"{PLAN.study_prefix}/summaries/{{sname}}.json",
    log:
        f"{PLAN.study_prefix}/logs/study_summary/{{sname}}.log",
    params:
        knobs=PLAN.study_knobs,
        study=PLAN.study,
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/study_summary.py"


rule study_report:
    input:
        trade=PLAN.study_summaries,
        stab=PLAN.stability_summaries,
    output:
        csv=report(f"{PLAN.study_prefix}/tradeoff.csv", category="Study",
                   caption="../report/tradeoff.rst"),
        fig=report(f"{PLAN.study_prefix}/pareto.png", category="Study",
                   caption="../report/pareto.rst"),
        stability=report(f"{PLAN.study_prefix}/stability.csv", category="Study",
                         caption="../report/stability.rst"),
        md=f"{PLAN.study_prefix}/summary.md",
    log:
        f"{PLAN.study_prefix}/logs/study_report/study_report.log",
    params:
        study=PLAN.study,
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/study_report.py"


rule study:
    input:
        rules.study_report.output,

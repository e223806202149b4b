# Speed/accuracy study and stability map: `snakemake study --cores 2`.
STUDY = study_config(CFG)  # its tank and forcing: the campaign's unless it gives its own
SR = f"{R}/study"
SMAT, XMAT = study_matrices(STUDY)  # {name: (knobs, raw case)}: the study, the stability map
ALL_STUDY = {**SMAT, **XMAT}


wildcard_constraints:
    sname=alternatives(ALL_STUDY) or "NONE",


rule study_case:
    output:
        f"{SR}/cases/{{sname}}.yaml",
    log:
        f"{SR}/logs/study_case/{{sname}}.log",
    params:
        raw=study_case_raw,
        solver_version=SOLVER_VERSION,  # a new solver version reruns the study
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/write_case.py"


rule study_run:
    input:
        case=f"{SR}/cases/{{sname}}.yaml",
    output:
        f"{SR}/runs/{{sname}}.h5",
    log:
        f"{SR}/logs/{{sname}}.log",
    benchmark:
        f"{SR}/benchmarks/{{sname}}.tsv"
    threads: 1
    params:
        py=PY,
        src=SRC,
        settle=SETTLE,
    conda:
        "../envs/sph-slosh.yaml"
    shell:
        solver_run_shell("{output:q}")


rule study_summary:
    input:
        h5=f"{SR}/runs/{{sname}}.h5",
        benchmark=f"{SR}/benchmarks/{{sname}}.tsv",
    output:
        f"{SR}/summaries/{{sname}}.json",
    log:
        f"{SR}/logs/study_summary/{{sname}}.log",
    params:
        knobs=study_knobs,
        study=STUDY,
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/study_summary.py"


rule study_report:
    input:
        trade=expand(f"{SR}/summaries/{{sname}}.json", sname=list(SMAT)),
        stab=expand(f"{SR}/summaries/{{sname}}.json", sname=list(XMAT)),
    output:
        csv=report(f"{SR}/tradeoff.csv", category="Study", caption="../report/tradeoff.rst"),
        fig=report(f"{SR}/pareto.png", category="Study", caption="../report/pareto.rst"),
        stability=report(f"{SR}/stability.csv", category="Study", caption="../report/stability.rst"),
        md=f"{SR}/summary.md",
    log:
        f"{SR}/logs/study_report/study_report.log",
    params:
        study=STUDY,
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/study_report.py"


rule study:
    input:
        rules.study_report.output,

# Speed/accuracy study and stability map: `snakemake study --cores 2`.
import re as _re

from solver.post.study import stability_matrix, study_matrix

STUDY = config.get("study") or {}
for _k in ("tank", "fill_height"):  # the study's tank is the campaign's unless it says otherwise
    if STUDY:
        STUDY.setdefault(_k, config[_k])
if STUDY:
    STUDY.setdefault("forcing", config["forcing"])
SR = f"{R}/study"
SMAT = study_matrix(STUDY) if STUDY else {}
XMAT = stability_matrix(STUDY) if STUDY else {}
ALL_STUDY = {**SMAT, **XMAT}


wildcard_constraints:
    sname="|".join(_re.escape(n) for n in ALL_STUDY) or "NONE",


rule study_case:
    output:
        f"{SR}/cases/{{sname}}.yaml",
    log:
        f"{SR}/logs/study_case/{{sname}}.log",
    params:
        raw=lambda wc: ALL_STUDY[wc.sname][1],
        solver_version=SOLVER_VERSION,  # a new solver version reruns the study
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/write_case.py"


rule study_run:
    input:
        f"{SR}/cases/{{sname}}.yaml",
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
        "rc=0; PYTHONPATH={params.src:q}${{PYTHONPATH:+:$PYTHONPATH}} {params.py} -m solver run"
        " {input:q} -o {output:q} --threads {threads} {params.settle} > {log:q} 2>&1"
        " || rc=$?; if [ $rc -eq 3 ]; then echo 'run unstable: kept with status = failed' >> {log:q};"
        " elif [ $rc -ne 0 ]; then exit $rc; fi"


rule study_summary:
    input:
        h5=f"{SR}/runs/{{sname}}.h5",
        benchmark=f"{SR}/benchmarks/{{sname}}.tsv",
    output:
        f"{SR}/summaries/{{sname}}.json",
    log:
        f"{SR}/logs/study_summary/{{sname}}.log",
    params:
        knobs=lambda wc: ALL_STUDY[wc.sname][0],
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

# Speed/accuracy study and stability map (issue 6): `snakemake study --cores 2`.
import json as _json
import re as _re

from solver.study import stability_matrix, study_matrix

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
    params:
        raw=lambda wc: ALL_STUDY[wc.sname][1],
    localrule: True
    run:
        import yaml
        from solver.case import resolve

        resolve(params.raw)
        with open(output[0], "w") as fh:
            yaml.safe_dump(params.raw, fh, sort_keys=False)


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
    shell:
        "rc=0; {params.py} -m solver run {input} -o {output} --threads {threads} > {log} 2>&1"
        " || rc=$?; if [ $rc -eq 3 ]; then echo 'run unstable: kept with status = failed' >> {log};"
        " elif [ $rc -ne 0 ]; then exit $rc; fi"


rule study_summary:
    input:
        h5=f"{SR}/runs/{{sname}}.h5",
        benchmark=f"{SR}/benchmarks/{{sname}}.tsv",
    output:
        f"{SR}/summaries/{{sname}}.json",
    params:
        knobs=lambda wc: ALL_STUDY[wc.sname][0],
        study=STUDY,
    localrule: True
    run:
        from solver.campaign import write_json
        from solver.study import run_row

        write_json(run_row(input.h5, wildcards.sname, params.knobs, params.study,
                           benchmark=input.benchmark), output[0])


rule study_report:
    input:
        trade=expand(f"{SR}/summaries/{{sname}}.json", sname=list(SMAT)),
        stab=expand(f"{SR}/summaries/{{sname}}.json", sname=list(XMAT)),
    output:
        csv=report(f"{SR}/tradeoff.csv", category="Study", caption="../report/tradeoff.rst"),
        fig=report(f"{SR}/pareto.png", category="Study", caption="../report/pareto.rst"),
        stability=report(f"{SR}/stability.csv", category="Study", caption="../report/stability.rst"),
        md=f"{SR}/summary.md",
    params:
        study=STUDY,
    localrule: True
    script:
        "../scripts/study_report.py"


rule study:
    input:
        rules.study_report.output,

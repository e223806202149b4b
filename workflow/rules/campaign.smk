# One case file and one solver job per (liquid, N).


rule case_file:
    output:
        f"{R}/cases/{{liquid}}_N{{N}}.yaml",
    log:
        f"{R}/logs/case_file/{{liquid}}_N{{N}}.log",
    params:
        # only this case: a change elsewhere in the config reruns nothing
        raw=lambda wc: case_raw(config, wc.liquid, int(wc.N)),
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/write_case.py"


rule run_case:
    # A run that goes unstable (solver exit code 3) keeps its file with status = failed and the
    # job succeeds, so that the tables mark the failed case; any other error fails the job.
    # On a cluster a run longer than cluster.max_runtime_hours is killed at its time limit (the
    # solver checkpoints on SIGTERM and every output.checkpoint_every_seconds) and the retry
    # (profiles/slurm: retries) resumes it from the checkpoint: REQ[...]["submissions"] of them.
    input:
        f"{R}/cases/{{liquid}}_N{{N}}.yaml",
    output:
        h5=f"{R}/runs/{{liquid}}_N{{N}}.h5",
        xdmf=f"{R}/runs/{{liquid}}_N{{N}}.xdmf",
    log:
        f"{R}/logs/{{liquid}}_N{{N}}.log",
    benchmark:
        f"{R}/benchmarks/{{liquid}}_N{{N}}.tsv"
    threads: config["threads_per_run"]
    resources:
        # solver.cost.scheduler_request, computed once for the matrix in the Snakefile
        runtime=lambda wc: REQ[(wc.liquid, int(wc.N))]["runtime"],
        mem_mb=lambda wc: REQ[(wc.liquid, int(wc.N))]["mem_mb"],
    params:
        py=PY,
        src=SRC,
        settle=SETTLE,
    conda:
        "../envs/sph-slosh.yaml"
    shell:
        # (Snakemake runs shell commands with `set -e`: capture the exit code explicitly)
        "rc=0; PYTHONPATH={params.src:q}${{PYTHONPATH:+:$PYTHONPATH}} {params.py} -m solver run"
        " {input:q} -o {output.h5:q} --threads {threads} {params.settle} > {log:q} 2>&1"
        " || rc=$?; if [ $rc -eq 3 ]; then echo 'run unstable: kept with status = failed' >> {log:q};"
        " elif [ $rc -ne 0 ]; then exit $rc; fi"

# One case file and one solver job per (liquid, N).

rule case_file:
    output:
        f"{R}/cases/{{liquid}}_N{{N}}.yaml",
    params:
        raw=lambda wc: case_raw(config, wc.liquid, int(wc.N)),  # only this case: a change
    localrule: True                                               # elsewhere reruns nothing
    script:
        "../scripts/write_case.py"


rule run_case:
    # A run that goes unstable (solver exit code 3) keeps its file with status = failed and the
    # job succeeds, so that the tables mark the failed case; any other error fails the job.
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
        # rough cost model for cluster schedulers: ~N^4 particle-steps, ~2 kB per particle
        runtime=lambda wc: max(10, int(3e-4 * int(wc.N) ** 4 * config["duration_periods"] / 85 * 60)),
        mem_mb=lambda wc: max(1000, int(0.02 * int(wc.N) ** 3 * 60)),
    params:
        py=PY,
    shell:
        # (Snakemake runs shell commands with `set -e`: capture the exit code explicitly)
        "rc=0; {params.py} -m solver run {input} -o {output.h5} --threads {threads} > {log} 2>&1"
        " || rc=$?; if [ $rc -eq 3 ]; then echo 'run unstable: kept with status = failed' >> {log};"
        " elif [ $rc -ne 0 ]; then exit $rc; fi"

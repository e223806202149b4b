# One case file and one solver job per run of a matrix ({prefix}: the campaign's results folder,
# or <results>/regimes, settings, convergence; {run}: {liquid}_N{N}[_v-{variant}][_f{ratio}][_a{ratio}][_r{k}]).
# Every name, case and request comes from PLAN (the Snakefile's, solver.campaign.build_plan).


rule case_file:
    output:
        "{prefix}/cases/{run}.yaml",
    log:
        "{prefix}/logs/case_file/{run}.log",
    params:
        # only this case: a change elsewhere in the config reruns nothing
        raw=PLAN.run_raw,
        # a new solver version (a changed default, e.g. an auto rule) reruns every case
        solver_version=PLAN.solver_version,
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
    # A run file damaged after its run (unreadable) forces this job (PLAN.run_case_input; the
    # file is set aside as <run>.h5.damaged first, solver/campaign/plan.py "Damaged run files").
    input:
        unpack(PLAN.run_case_input),
    output:
        h5="{prefix}/runs/{run}.h5",
        xdmf="{prefix}/runs/{run}.xdmf",
    log:
        "{prefix}/logs/{run}.log",
    benchmark:
        "{prefix}/benchmarks/{run}.tsv"
    threads: PLAN.run_threads
    resources:
        # solver.runtime.cost.scheduler_request, computed once at parse time (PLAN.requests)
        runtime=PLAN.run_runtime,
        mem_mb=PLAN.run_mem_mb,
        # model.backend = cuda: one GPU per job (the slurm executor's gres; ignored locally)
        gres=PLAN.run_gres,
    params:
        py=PLAN.python,
        src=PLAN.src,
        settle=PLAN.settle,
    conda:
        "../envs/sph-slosh.yaml"
    shell:
        PLAN.solver_run_shell("{output.h5:q}")

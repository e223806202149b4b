# Post-processing: per-run summaries, the tables and the figures.
# (The logs of these steps go to <results>/logs/<rule>/; <results>/logs/*.log are the runs'.)


rule summarise:
    input:
        h5=f"{R}/runs/{{liquid}}_N{{N}}.h5",
        benchmark=f"{R}/benchmarks/{{liquid}}_N{{N}}.tsv",
    output:
        f"{R}/summaries/{{liquid}}_N{{N}}.json",
    log:
        f"{R}/logs/summarise/{{liquid}}_N{{N}}.log",
    params:
        analysis=config["analysis"],
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/summarise.py"


rule tables:
    input:
        expand(f"{R}/summaries/{{run}}.json", run=RUNS),
    output:
        csv=report(f"{R}/tables/dissipation.csv", caption="../report/dissipation.rst",
                   category="Tables"),
        md=f"{R}/tables/dissipation.md",
        cases=report(f"{R}/tables/cases.csv", caption="../report/cases.rst", category="Tables"),
    log:
        f"{R}/logs/tables/tables.log",
    params:
        config={k: config[k] for k in ("liquids", "resolutions", "tank", "fill_height", "forcing",
                                       "duration_periods", "model", "model_per_liquid", "output")},
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/tables.py"


rule figures:
    input:
        runs=expand(f"{R}/runs/{{run}}.h5", run=RUNS),
        table=f"{R}/tables/dissipation.csv",
    output:
        [report(f"{R}/figures/{fig}.png", caption=f"../report/{fig}.rst", category="Figures")
         for fig in FIGURES],
    log:
        f"{R}/logs/figures/figures.log",
    params:
        figures=FIGURES,  # the names of the outputs, in order
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/figures.py"


rule surface_views:
    input:
        f"{R}/runs/{{liquid}}_N{{N}}.h5",
    output:
        [report(f"{R}/figures/surface/{{liquid}}_N{{N}}_t{inst}.png",
                caption="../report/surface.rst", category="Free surface") for inst in INSTANTS],
    log:
        f"{R}/logs/surface_views/{{liquid}}_N{{N}}.log",
    params:
        instants=INSTANTS,
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/surfaces.py"

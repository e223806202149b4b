# Post-processing: per-run summaries, the tables and the figures.

rule summarise:
    input:
        h5=f"{R}/runs/{{liquid}}_N{{N}}.h5",
        benchmark=f"{R}/benchmarks/{{liquid}}_N{{N}}.tsv",
    output:
        f"{R}/summaries/{{liquid}}_N{{N}}.json",
    params:
        analysis=config["analysis"],
    localrule: True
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
    params:
        config={k: config[k] for k in ("liquids", "resolutions", "tank", "fill_height", "forcing",
                                       "duration_periods", "model", "model_per_liquid", "output")},
    localrule: True
    script:
        "../scripts/tables.py"


rule figures:
    input:
        runs=expand(f"{R}/runs/{{run}}.h5", run=RUNS),
        table=f"{R}/tables/dissipation.csv",
    output:
        [report(f"{R}/figures/{fig}.png", caption=f"../report/{fig}.rst", category="Figures")
         for fig in FIGURES],
    params:
        liquids=LIQUIDS,
        resolutions=NS,
        figures=FIGURES,
        folder=f"{R}/figures",
    localrule: True
    script:
        "../scripts/figures.py"


rule surface_views:
    input:
        f"{R}/runs/{{liquid}}_N{{N}}.h5",
    output:
        [report(f"{R}/figures/surface/{{liquid}}_N{{N}}_t{inst}.png",
                caption="../report/surface.rst", category="Free surface") for inst in INSTANTS],
    params:
        instants=INSTANTS,
    localrule: True
    script:
        "../scripts/surfaces.py"

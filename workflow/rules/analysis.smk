# Post-processing: per-run summaries, the tables and the figures (names and paths from PLAN).
# (The logs of these steps go to <results>/logs/<rule>/; <results>/logs/*.log are the runs'.)


rule summarise:
    input:
        h5="{prefix}/runs/{run}.h5",
        benchmark="{prefix}/benchmarks/{run}.tsv",
    output:
        "{prefix}/summaries/{run}.json",
    log:
        "{prefix}/logs/summarise/{run}.log",
    params:
        analysis=PLAN.matrix_analysis,
        spec=PLAN.run_spec,
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/summarise.py"


rule tables:
    input:
        PLAN.matrix_summaries,
    output:
        csv=report("{prefix}/tables/dissipation.csv", caption="../report/dissipation.rst",
                   category="Tables"),
        md="{prefix}/tables/dissipation.md",
        cases=report("{prefix}/tables/cases.csv", caption="../report/cases.rst", category="Tables"),
        realizations=report("{prefix}/tables/realizations.csv",
                            caption="../report/realizations.rst", category="Tables"),
        regimes=report("{prefix}/tables/regimes.csv", caption="../report/regimes.rst",
                       category="Tables"),
    log:
        "{prefix}/logs/tables/tables.log",
    params:
        config=PLAN.tables_config,
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/tables.py"


rule figures:
    input:
        runs=expand(f"{PLAN.results}/runs/{{run}}.h5", run=PLAN.representative_runs),
        table=f"{PLAN.results}/tables/dissipation.csv",
    output:
        [report(f"{PLAN.results}/figures/{fig}.png", caption=f"../report/{fig}.rst",
                category="Figures") for fig in PLAN.figures],
    log:
        f"{PLAN.results}/logs/figures/figures.log",
    params:
        figures=PLAN.figures,  # the names of the outputs, in order
        shown=PLAN.representative,  # (liquid, N) -> the realization shown
        # the force orbits' window (the tables')
        window=PLAN.config["analysis"]["window_periods"],
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/figures.py"


rule regime_map:
    input:
        "{prefix}/tables/regimes.csv",
    output:
        report("{prefix}/figures/regime_map.png", caption="../report/regime_map.rst",
               category="Figures"),
        report("{prefix}/figures/frequency_response.png",
               caption="../report/frequency_response.rst", category="Figures"),
    log:
        "{prefix}/logs/regime_map/regime_map.log",
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/regime_map.py"


rule surface_views:
    input:
        f"{PLAN.results}/runs/{{run}}.h5",
    output:
        [report(f"{PLAN.results}/figures/surface/{{run}}_t{inst}.png",
                caption="../report/surface.rst", category="Free surface")
         for inst in PLAN.instants],
    log:
        f"{PLAN.results}/logs/surface_views/{{run}}.log",
    params:
        instants=PLAN.instants,
        style=PLAN.config["analysis"].get("surface_view", "height"),
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/surfaces.py"


rule surface_panels:
    # the seed paper's Fig. 3 layout: one row per instant, one column per liquid (finest N); an
    # instant the run does not reach is a panel that says where the run ends
    input:
        PLAN.panel_runs,
    output:
        report(f"{PLAN.results}/figures/free_surface.png", caption="../report/free_surface.rst",
               category="Free surface"),
    log:
        f"{PLAN.results}/logs/surface_panels/surface_panels.log",
    params:
        # every one: those not reached say so
        instants=PLAN.config["analysis"]["surface_instants"],
        liquids=PLAN.liquids,
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/surface_panels.py"


rule settings_report:
    # which model variant brings coarse P_diss closest to the paper's N = 80 value
    input:
        f"{PLAN.settings_prefix}/tables/dissipation.csv",
    output:
        csv=report(f"{PLAN.settings_prefix}/tables/settings.csv",
                   caption="../report/settings.rst", category="Fidelity"),
        md=f"{PLAN.settings_prefix}/tables/settings.md",
    log:
        f"{PLAN.settings_prefix}/logs/settings_report/settings_report.log",
    params:
        variants=PLAN.settings_variants,
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/settings_report.py"


rule convergence_report:
    # P_diss vs N toward the paper's Table II: order, Richardson, GCI
    input:
        f"{PLAN.convergence_prefix}/tables/dissipation.csv",
    output:
        csv=report(f"{PLAN.convergence_prefix}/convergence.csv",
                   caption="../report/convergence.rst", category="Fidelity"),
        md=f"{PLAN.convergence_prefix}/convergence.md",
        fig=report(f"{PLAN.convergence_prefix}/figures/convergence.png",
                   caption="../report/convergence.rst", category="Fidelity"),
    log:
        f"{PLAN.convergence_prefix}/logs/convergence_report/convergence_report.log",
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    script:
        "../scripts/convergence_report.py"


rule animation:
    # one frame per snapshot: the reconstructed free surface, the time in periods and the tank's
    # position (sph-slosh animate; docs/campaign.md "Animations")
    input:
        f"{PLAN.results}/runs/{{run}}.h5",
    output:
        report(f"{PLAN.results}/figures/animations/{{run}}.gif", caption="../report/animation.rst",
               category="Animations"),
    log:
        f"{PLAN.results}/logs/animation/{{run}}.log",
    params:
        py=PLAN.python,
        src=PLAN.src,
    localrule: True
    conda:
        "../envs/sph-slosh.yaml"
    shell:
        PLAN.solver_command("animate {input:q} -o {output:q} > {log:q} 2>&1")

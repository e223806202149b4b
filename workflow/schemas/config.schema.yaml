$schema: "https://json-schema.org/draft/2020-12/schema"
title: sph-slosh campaign configuration
description: >
  A liquids x resolutions matrix of resonant-sloshing runs of one tank (config/README.md
  documents every key).  Defaults are filled in by snakemake.utils.validate.
type: object
additionalProperties: false
$defs:
  # a liquid by name from the solver's liquid table (liquids, the sections' liquids, study.liquid)
  liquid: {enum: [water, sunflower_oil, castor_oil, glycerin]}
properties:
  liquids:
    description: liquids by name from the solver's liquid table
    type: array
    minItems: 1
    uniqueItems: true
    items: {$ref: "#/$defs/liquid"}
  resolutions:
    description: N = H / dx for every liquid
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 2}
  tank:
    type: object
    additionalProperties: false
    required: [length, width, height]
    properties:
      length: {type: number, exclusiveMinimum: 0}
      width: {type: number, exclusiveMinimum: 0}
      height: {type: number, exclusiveMinimum: 0}
    default: {length: 0.5901, width: 0.5901, height: 0.6}
  fill_height: {type: number, exclusiveMinimum: 0, default: 0.2998}
  forcing:
    type: object
    additionalProperties: false
    properties:
      amplitude: {type: number, minimum: 0}
      period: {anyOf: [{type: number, exclusiveMinimum: 0}, {const: auto}]}
      ramp_periods: {type: number, minimum: 0}
      transverse_perturbation: {type: number, minimum: 0}
      perturbation_periods: {type: number, minimum: 0}
    default: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
  realizations:
    description: >
      K runs per case that differ only in the transverse seed (realization k: the case-file key
      forcing.realization = k, perturbation eps (1 + 0.001 k)); named _r0 ... _r{K-1} when K > 1
    type: integer
    minimum: 1
    default: 1
  realizations_per_liquid:
    description: "K per liquid, e.g. {glycerin: 1} (a planar, non-chaotic case needs no ensemble)"
    type: object
    additionalProperties: {type: integer, minimum: 1}
    default: {}
  realizations_per_resolution:
    description: "K per resolution, e.g. {10: 2} (realizations_per_liquid wins where both give one)"
    type: object
    additionalProperties: {type: integer, minimum: 1}
    default: {}
  resolutions_per_liquid:
    description: "resolutions of one liquid instead of `resolutions`, e.g. {glycerin: [5, 7, 10, 12]}"
    type: object
    additionalProperties:
      type: array
      minItems: 1
      uniqueItems: true
      items: {type: integer, minimum: 2}
    default: {}
  refine:
    description: >
      cascades: {liquid or all: {from: N0, at_periods: T}}: a run at N0 (a row of its own, with a
      snapshot at T) and every finer N of the liquid refined from it at T (sph-slosh refine;
      runs named {liquid}_N{N}_rf{N0}...)
    type: object
    additionalProperties:
      type: object
      required: [from, at_periods]
      additionalProperties: false
      properties:
        from: {type: integer, minimum: 2}
        at_periods: {type: number, exclusiveMinimum: 0}
    default: {}
  variants:
    description: >
      model variants run for every liquid and N: {name: {model key: value}} (sound_speed_factor:
      c0 as a multiple of the auto value); runs named _v-{name}
    type: object
    additionalProperties: {type: object}
    default: {}
  sweep:
    description: >
      forcing sweep for every liquid and N: sigma/sigma1 (linear theory of the case's tank: the
      period is T1 / ratio) and A/L (the amplitude is ratio x tank.length); runs named _f{ratio},
      _a{ratio}
    type: object
    additionalProperties: false
    properties:
      frequency_ratios:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0}
      amplitude_ratios:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0}
  duration_periods: {type: number, exclusiveMinimum: 0, default: 85}
  model:
    description: "solver model keys (the case file model section) applied to every run"
    type: object
    default: {}
  model_per_liquid:
    description: "per-liquid model overrides, e.g. {water: {boundary: free-slip}}"
    type: object
    additionalProperties: {type: object}
    default: {}
  output:
    description: "the case file output section applied to every run"
    type: object
    default: {sample_every_periods: 0.05}
  early_stop:
    description: >
      the case key early_stop for every run: true (the defaults), a mapping of its keys
      (docs/case-file.md), or false/null (the runs go to duration_periods, the default)
    type: [boolean, object, "null"]
  analysis:
    type: object
    additionalProperties: false
    properties:
      # each default once, as an anchor (&) that the mapping's default below refers to (*); the
      # package's own copy is solver/post/defaults.py (tests/test_architecture.py compares them)
      window_periods: {type: number, exclusiveMinimum: 0, default: &window_periods 20}
      swirl_ratio: {type: number, exclusiveMinimum: 0, default: &swirl_ratio 0.3}
      swirl_persist: {type: integer, minimum: 1, default: &swirl_persist 3}
      quasi_periodic_tolerance:
        description: a window whose mean input power differs from P_diss by more than this fraction is flagged
        type: number
        exclusiveMinimum: 0
        default: &quasi_periodic_tolerance 0.1
      regime:
        description: >
          thresholds of the regime classifier over the analysis window (docs/campaign.md,
          "Regimes"): transverse_ratio (0.3), steady_fraction (0.8), modulation (0.35),
          min_area_fraction (0.05)
        type: object
        additionalProperties: false
        properties:
          transverse_ratio: {type: number, exclusiveMinimum: 0}
          steady_fraction: {type: number, exclusiveMinimum: 0, maximum: 1}
          modulation: {type: number, exclusiveMinimum: 0}
          min_area_fraction: {type: number, exclusiveMinimum: 0}
        default: {}
      surface_instants:
        type: array
        items: {type: number, minimum: 0}
        default: [10.5, 20.5, 53.75, 58.0, 63.25]
      surface_view:
        description: >
          how the free-surface figures draw the liquid: height (the surface reconstructed from the
          particles, shaded; docs/campaign.md, "Free-surface pictures") or particles (every
          particle, coloured by speed)
        enum: [height, particles]
        default: &surface_view height
    # the whole mapping as default: nested defaults are not filled into an inserted {}
    default: {window_periods: *window_periods, swirl_ratio: *swirl_ratio,
              swirl_persist: *swirl_persist, surface_instants: [10.5, 20.5, 53.75, 58.0, 63.25],
              quasi_periodic_tolerance: *quasi_periodic_tolerance, regime: {},
              surface_view: *surface_view}
  threads_per_run: {type: integer, minimum: 1, default: 1}
  regimes:
    description: >
      the regime map (snakemake regimes): campaign keys that replace the campaign's for a forcing
      sweep written under <results>/regimes (liquids, resolutions, duration_periods, forcing,
      model, output, analysis, sweep, realizations, threads_per_run)
    type: object
    additionalProperties: false
    required: [sweep]
    properties:
      liquids: {type: array, minItems: 1, items: {$ref: "#/$defs/liquid"}}
      resolutions: {type: array, minItems: 1, items: {type: integer, minimum: 2}}
      duration_periods: {type: number, exclusiveMinimum: 0}
      forcing: {type: object}
      model: {type: object}
      output: {type: object}
      early_stop: {type: [boolean, object, "null"]}
      analysis: {type: object}
      sweep: {type: object}
      realizations: {type: integer, minimum: 1}
      threads_per_run: {type: integer, minimum: 1}
  settings:
    description: >
      which model settings bring coarse P_diss closest to the seed paper's N = 80 value (snakemake
      settings): campaign keys that replace the campaign's, with `variants`, written under
      <results>/settings
    type: object
    additionalProperties: false
    required: [variants]
    properties:
      liquids: {type: array, minItems: 1, items: {$ref: "#/$defs/liquid"}}
      resolutions: {type: array, minItems: 1, items: {type: integer, minimum: 2}}
      duration_periods: {type: number, exclusiveMinimum: 0}
      forcing: {type: object}
      model: {type: object}
      model_per_liquid: {type: object}
      output: {type: object}
      early_stop: {type: [boolean, object, "null"]}
      analysis: {type: object}
      variants: {type: object}
      realizations: {type: integer, minimum: 1}
      realizations_per_liquid: {type: object}
      realizations_per_resolution: {type: object}
      resolutions_per_liquid: {type: object}
      refine: {type: object}
      threads_per_run: {type: integer, minimum: 1}
  convergence_config:
    description: >
      the convergence campaign toward Table II (snakemake convergence): a YAML file of campaign
      keys that replace the campaign's, written under <results>/convergence (config/convergence.yaml)
    type: string
    minLength: 1
    default: config/convergence.yaml
  study:
    description: "speed/accuracy study and stability map (snakemake study); config/README.md"
    type: object
    additionalProperties: false
    required: [liquid, resolutions, base_resolution, duration_periods, window_periods]
    properties:
      liquid: {$ref: "#/$defs/liquid"}
      tank:
        type: object
        properties:
          length: {type: number, exclusiveMinimum: 0}
          width: {type: number, exclusiveMinimum: 0}
          height: {type: number, exclusiveMinimum: 0}
      fill_height: {type: number, exclusiveMinimum: 0}
      forcing: {type: object}
      model: {type: object, default: {}}
      duration_periods: {type: number, exclusiveMinimum: 0}
      window_periods: {type: number, exclusiveMinimum: 0}
      base_resolution: {type: integer, minimum: 2}
      resolutions:
        type: array
        minItems: 3
        uniqueItems: true
        items: {type: integer, minimum: 2}
      variants:
        type: object
        additionalProperties: {type: object}
        default: {}
      extremes:
        type: object
        additionalProperties: {type: object}
        default: {}
      stability_periods: {type: number, exclusiveMinimum: 0, default: 4}
      sample_every_periods: {type: number, exclusiveMinimum: 0, default: 0.05}
  results:
    description: "output folder of the campaign (git-ignored results/ by default; the committed
      reference run is in reference_results/)"
    type: string
    minLength: 1
    default: results
  settle_cache:
    description: >
      folder of the solver's settled-state cache, shared by every run of the campaign and of the
      study (solver run --settle-cache DIR; the solver locks it, so concurrent jobs may share
      it); null: <results>/settled; false: no cache (--no-settle-cache). Not a declared output.
    anyOf:
      - {type: string, minLength: 1}
      - {type: "null"}
      - {const: false}
    default: null
  cluster:
    description: >
      what rule run_case asks a cluster scheduler for (solver.runtime.cost.scheduler_request): the
      estimated wall time and peak memory of each run times the safety factors; a run longer
      than max_runtime_hours is split into consecutive submissions that resume from the
      solver's checkpoint.
    type: object
    additionalProperties: false
    properties:
      runtime_safety:
        description: requested runtime = estimated wall time x runtime_safety
        type: number
        exclusiveMinimum: 1
        default: 2.0
      memory_safety:
        description: requested memory = estimated peak memory x memory_safety
        type: number
        exclusiveMinimum: 1
        default: 1.5
      max_runtime_hours:
        description: the longest job the partition allows; longer runs take several submissions
        type: number
        exclusiveMinimum: 0
        default: 72
      node_memory_gb:
        description: memory of one node (GB = 1000 MB, as Snakemake's mem_mb); a run that needs more is rejected
        type: number
        exclusiveMinimum: 0
        default: 64
      speed_factor:
        description: >
          wall-time multiplier of a compute node against the development machine the cost model
          was measured on (sph-slosh calibrate on a node prints it); 1 if unknown
        type: number
        exclusiveMinimum: 0
        default: 1.0
      gpu_fluid_particle_steps_per_s:
        description: >
          throughput of one GPU for model.backend = cuda runs (fluid-particle steps per second;
          benchmarks/gpu_check.sh measures it); default 2e7, an assumed value (the target on one
          H100), not a measurement
        type: number
        exclusiveMinimum: 0
        default: 20000000.0
    # the whole mapping as default: nested defaults are not filled into an inserted {}
    default: {runtime_safety: 2.0, memory_safety: 1.5, max_runtime_hours: 72, node_memory_gb: 64,
              speed_factor: 1.0}
required: [liquids, resolutions]

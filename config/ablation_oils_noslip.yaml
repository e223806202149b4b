# The oils' ablation with the walls of the auto rule (no-slip for the oils), at N = 7:
# `benchmarks/ablation_oils.sh config/ablation_oils_noslip.yaml`. config/ablation_oils.yaml ran
# with free-slip oils: Snakemake merges a --configfile into config/config.yaml, whose settings
# section freezes the oils' walls at free-slip (model_per_liquid); here the walls are set back to
# auto. The no-slip default (LES on, 3.0 dx) is the default campaign's N = 7 case (planar in all
# three reference realizations, reference_results/campaign), so the runs here are the variants.
results: results_ablation_noslip
settings:
  liquids: [castor_oil, sunflower_oil, water]
  resolutions: [7]
  duration_periods: 85
  forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
  analysis: {window_periods: 20}
  realizations: 2
  model_per_liquid: {sunflower_oil: {boundary: auto}, castor_oil: {boundary: auto}}
  variants:
    default: {}
    les_off: {turbulence: none}
    cs_half: {smagorinsky_constant: 0.09}
    support_2.7: {kernel_support: 2.7}
    wall_damping: {les_wall_damping: mixing-length}

# The oils' near-wall damping of the eddy viscosity at N = 10 (the N = 7 ablation:
# config/ablation_oils_noslip.yaml, reference_results/ablation_oils). The default at N = 10 (LES,
# no-slip, 3.3 dx) is the convergence campaign's N = 10 row (reference_results/convergence).
results: results_ablation_noslip_n10
settings:
  liquids: [castor_oil, sunflower_oil]
  resolutions: [10]
  duration_periods: 85
  forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
  analysis: {window_periods: 20}
  realizations: 2
  model_per_liquid: {sunflower_oil: {boundary: auto}, castor_oil: {boundary: auto}}
  variants:
    default: {}
    wall_damping: {les_wall_damping: mixing-length}

# (As run on 2026-12-19 the oils' walls were free-slip: the settings section of config/config.yaml
# freezes them so (model_per_liquid), and Snakemake merges this file into it; the auto rule's
# no-slip walls are config/ablation_oils_noslip.yaml.)
# Ablations of the turbulence model and the kernel support for the oils at N = 7 (the fidelity
# work toward Table II for the oils): `snakemake settings --configfile config/ablation_oils.yaml
# --cores 2`. The paper's 85-period case, P_diss over the last 20 periods, two realizations per
# variant, castor and sunflower oil with water as the control, into results_ablation/settings.
# Snakemake merges this file into config/config.yaml, whose settings section has more variants:
# benchmarks/ablation_oils.sh asks for this file's runs only, in order of importance.
results: results_ablation
settings:
  liquids: [castor_oil, sunflower_oil, water]
  resolutions: [7]
  duration_periods: 85
  forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
  analysis: {window_periods: 20}
  realizations: 2
  variants:
    default: {}
    les_off: {turbulence: none}
    cs_half: {smagorinsky_constant: 0.09}
    support_2.7: {kernel_support: 2.7}

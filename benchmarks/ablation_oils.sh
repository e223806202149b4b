#!/usr/bin/env bash
# Runs the ablations of config/ablation_oils.yaml one at a time (one thread), most informative
# first, so that a stopped session leaves the most useful subset. Usage: benchmarks/ablation_oils.sh
set -u
cd "$(dirname "$0")/.."
S=results_ablation/settings/summaries
for r in r0 r1; do
  for v in default les_off; do
    for l in castor_oil sunflower_oil; do echo "$S/${l}_N7_v-${v}_${r}.json"; done
  done
done > /tmp/ablation_targets.txt
for r in r0 r1; do for v in cs_half support_2.7; do for l in castor_oil sunflower_oil; do
  echo "$S/${l}_N7_v-${v}_${r}.json"; done; done; done >> /tmp/ablation_targets.txt
for r in r0 r1; do for v in default les_off; do echo "$S/water_N7_v-${v}_${r}.json"; done; done >> /tmp/ablation_targets.txt
while read -r t; do
  echo "=== $(date -u +%H:%M:%S) $t"
  snakemake --configfile config/ablation_oils.yaml --cores 1 "$t" > /tmp/ablation_last.log 2>&1 \
    || { echo "failed: $t"; tail -5 /tmp/ablation_last.log; }
done < /tmp/ablation_targets.txt
echo "=== all done $(date -u +%H:%M:%S)"

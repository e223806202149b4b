#!/usr/bin/env bash
# Runs the ablation runs of a config (default config/ablation_oils.yaml) one at a time (one
# thread), the most informative first, so that a stopped session leaves the most useful subset.
# usage: benchmarks/ablation_oils.sh [CONFIG] [VARIANTS...]   (variants default: all, in order)
set -u
cd "$(dirname "$0")/.."
CFG="${1:-config/ablation_oils.yaml}"; shift || true
VARIANTS="${*:-default les_off cs_half support_2.7}"
RES=$(python -c "import yaml,sys; print(yaml.safe_load(open('$CFG'))['results'])")
S=$RES/settings/summaries
T=$(mktemp)
for r in r0 r1; do for v in $VARIANTS; do for l in castor_oil sunflower_oil; do
  echo "$S/${l}_N7_v-${v}_${r}.json"; done; done; done > "$T"
for r in r0 r1; do for v in default les_off; do echo "$S/water_N7_v-${v}_${r}.json"; done; done >> "$T"
while read -r t; do
  echo "=== $(date -u +%H:%M:%S) $t"
  snakemake --configfile "$CFG" --cores 1 "$t" > "$RES.last.log" 2>&1 \
    || { echo "failed: $t"; tail -5 "$RES.last.log"; }
done < "$T"
echo "=== all done $(date -u +%H:%M:%S)"

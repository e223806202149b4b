#!/usr/bin/env bash
# One benchmark sitting against PySPH: sph-slosh's lattice benchmark (benchmarks/bench.py) and the
# PySPH 1.0b2 set-up of the same tank (PEER = the team's run.sh: N, simulated time, threads), each
# twice, interleaved, on a quiet machine; the raw lines with the load averages go to stdout.
#   PEER=/path/to/pysph/run.sh bash benchmarks/peer_sitting.sh > sitting.txt
# PySPH runs with its default (passive) OpenMP wait policy and with active waits; the faster counts.
set -euo pipefail
PEER="${PEER:?set PEER to the PySPH peer script (run.sh N TF THREADS)}"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
stamp() { echo "## $(date -u +%T) load $(cut -d' ' -f1-3 /proc/loadavg) $*"; }
ours() { python "$HERE/bench.py" --N 10 --time 0.5 --repeat 2 "$@" | grep -E '^ *10 ' || true; }
lscpu | grep -E 'Model name|Flags' | sed 's/Flags:.*\(avx512f\).*/vector unit: AVX-512 (avx512f)/; s/Flags:.*avx2.*/vector unit: AVX2/' | sed 's/^/# /'
stamp start
for pass in 1 2; do
  stamp "pass $pass: sph-slosh N=10 2.7dx 2 threads"; ours --support 2.7 --threads 2
  stamp "pass $pass: sph-slosh N=10 default support 2 threads"; ours --threads 2
  stamp "pass $pass: PySPH N=10 0.5 s 2 threads passive"; OMP_WAIT_POLICY=passive bash "$PEER" 10 0.5 2 | python -c 'import json,sys; d=json.load(sys.stdin); print("pysph loop_wall_s", round(d["loop_wall_s"],2), "s per sim s", round(d["loop_wall_s"]/d["t_sim"],2), d["omp_wait_policy"])'
  stamp "pass $pass: PySPH N=10 0.5 s 2 threads active"; OMP_WAIT_POLICY=active bash "$PEER" 10 0.5 2 | python -c 'import json,sys; d=json.load(sys.stdin); print("pysph loop_wall_s", round(d["loop_wall_s"],2), "s per sim s", round(d["loop_wall_s"]/d["t_sim"],2), d["omp_wait_policy"])'
done
stamp "sph-slosh N=10 2.7dx 1 thread"; ours --support 2.7 --threads 1
stamp "sph-slosh N=10 default 1 thread"; ours --threads 1
stamp "PySPH N=10 0.5 s 1 thread"; bash "$PEER" 10 0.5 1 | python -c 'import json,sys; d=json.load(sys.stdin); print("pysph loop_wall_s", round(d["loop_wall_s"],2), "s per sim s", round(d["loop_wall_s"]/d["t_sim"],2))'
stamp end

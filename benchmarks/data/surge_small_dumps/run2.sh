#!/bin/bash
# continuation of run.sh (stopped while its oracle ran, which this waits for): the constants above 1.3 Q_nom
# (the search of run.sh rose to its top end), the best of all on 50 episodes, easy
cd "$(dirname "$0")/../../.."     # the repository root
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
MED='{"dump_size": [5, 20], "dump_interval": [1.0, 2.0]}'
EASY='{"dump_size": [10, 15], "dump_interval": [1.25, 1.75]}'
D=benchmarks/data/surge_small_dumps
while pgrep -f "controllers oracle" > /dev/null; do sleep 10; done
[ -s $D/gates50_oracle.json.tmp ] && mv $D/gates50_oracle.json.tmp $D/gates50_oracle.json
run() {  # tag controllers episodes difficulty options
  out=$D/$1.json
  [ -s $out ] && { echo "skip $out"; return; }
  echo "start $1 $(date +%T)"
  python benchmarks/surge_gates.py --episodes $3 --controllers $2 --difficulty $4 --task-options "$5" --out $out.tmp > $D/log_$1.txt 2>&1 && mv $out.tmp $out
  echo "done $1 $(date +%T): $(tail -1 $D/log_$1.txt)"
}
run gates5_constants_high constantx1.45,constantx1.6,constantx1.8,constantx2.0 5 medium "$MED"
best=$(python -c "
import json
rows = json.load(open('$D/gates5_constants.json')) + json.load(open('$D/gates5_constants_high.json'))
print(max(rows, key=lambda r: r['mean_return'])['controller'])")
echo "best constant of the search: $best"
run gates50_best_constant $best 50 medium "$MED"
run gates4_reference_easy reference 4 easy "$EASY"

#!/bin/bash
# VibroSurge-v1's gates before it is registered: VibroSurge-v0 with every level's dumps half
# the size and twice as frequent (same mean inflow), medium: 5-20 particles every 1-2 s
cd "$(dirname "$0")/../../.."     # the repository root
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
MED='{"dump_size": [5, 20], "dump_interval": [1.0, 2.0]}'
EASY='{"dump_size": [10, 15], "dump_interval": [1.25, 1.75]}'
D=benchmarks/data/surge_small_dumps
run() {  # tag controllers episodes difficulty options
  out=$D/$1.json
  [ -s $out ] && { echo "skip $out"; return; }
  echo "start $1 $(date +%T)"
  python benchmarks/surge_gates.py --episodes $3 --controllers $2 --difficulty $4 --task-options "$5" --out $out.tmp > $D/log_$1.txt 2>&1 && mv $out.tmp $out
  echo "done $1 $(date +%T): $(tail -1 $D/log_$1.txt)"
}
run gates50_reference_random reference,random 50 medium "$MED"
run gates5_constants constant0,constant1,constant2,constant3,constant4 5 medium "$MED"
run gates50_oracle oracle 50 medium "$MED"
best=$(python -c "
import json
rows = json.load(open('$D/gates5_constants.json'))
print(max(rows, key=lambda r: r['mean_return'])['controller'])")
echo "best constant of the search: $best"
run gates50_best_constant $best 50 medium "$MED"
run gates4_reference_easy reference 4 easy "$EASY"
